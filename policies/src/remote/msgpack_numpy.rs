//! openpi's wire format (`openpi_client/msgpack_numpy.py`): msgpack, with a NumPy array packed
//! as a map of **binary** keys `__ndarray__: true, data: <raw C-order bytes>, dtype: "<f4",
//! shape: [..]` (in that order) and a NumPy scalar as `__npgeneric__: true, data, dtype`. Codec
//! only: the client ([`super::openpi`]) owns the transport.

use rmpv::Value;

/// A NumPy array as it travels: dtype descr (`|u1`, `<f4`, `<f8`...), shape, raw bytes.
#[derive(Clone, Debug, PartialEq)]
pub struct NdArray {
    /// NumPy's `dtype.str`.
    pub dtype: String,
    /// Shape.
    pub shape: Vec<usize>,
    /// Raw little-endian C-order bytes.
    pub data: Vec<u8>,
}

impl NdArray {
    /// An `HxWx3` uint8 image.
    pub fn image(rgb: &[u8], width: u32, height: u32) -> Self {
        NdArray {
            dtype: "|u1".into(),
            shape: vec![height as usize, width as usize, 3],
            data: rgb.to_vec(),
        }
    }

    /// A float32 vector.
    pub fn f32s(values: &[f32]) -> Self {
        NdArray {
            dtype: "<f4".into(),
            shape: vec![values.len()],
            data: values.iter().flat_map(|v| v.to_le_bytes()).collect(),
        }
    }

    /// Elements as f64, for the numeric dtypes a policy server returns.
    pub fn to_f64(&self) -> Result<Vec<f64>, String> {
        // One decoder per dtype, with its element width.
        let decode: (usize, fn(&[u8]) -> f64) = match self.dtype.as_str() {
            "<f8" => (8, |b| f64::from_le_bytes(b.try_into().expect("8"))),
            "<f4" => (4, |b| f32::from_le_bytes(b.try_into().expect("4")) as f64),
            "<f2" => (2, |b| half_to_f64(u16::from_le_bytes([b[0], b[1]]))),
            "<i8" => (8, |b| i64::from_le_bytes(b.try_into().expect("8")) as f64),
            "<u8" => (8, |b| u64::from_le_bytes(b.try_into().expect("8")) as f64),
            "<i4" => (4, |b| i32::from_le_bytes(b.try_into().expect("4")) as f64),
            "<u4" => (4, |b| u32::from_le_bytes(b.try_into().expect("4")) as f64),
            "<i2" => (2, |b| i16::from_le_bytes([b[0], b[1]]) as f64),
            "<u2" => (2, |b| u16::from_le_bytes([b[0], b[1]]) as f64),
            "|i1" => (1, |b| b[0] as i8 as f64),
            "|u1" | "|b1" => (1, |b| b[0] as f64),
            other => return Err(format!("dtype `{other}` is not a little-endian number")),
        };
        let (width, value) = decode;
        let n: usize = self.shape.iter().product();
        if self.data.len() != n * width {
            return Err(format!(
                "{} bytes for shape {:?} of {}",
                self.data.len(),
                self.shape,
                self.dtype
            ));
        }
        Ok(self.data.chunks_exact(width).map(value).collect())
    }
}

/// IEEE half to f64.
fn half_to_f64(h: u16) -> f64 {
    let sign = if h >> 15 == 1 { -1.0 } else { 1.0 };
    let exp = ((h >> 10) & 0x1f) as i32;
    let frac = (h & 0x3ff) as f64;
    sign * match exp {
        0 => frac * 2f64.powi(-24),
        31 if frac == 0.0 => f64::INFINITY,
        31 => f64::NAN,
        e => (1.0 + frac / 1024.0) * 2f64.powi(e - 15),
    }
}

fn key(name: &str) -> Value {
    Value::Binary(name.as_bytes().to_vec())
}

/// An array as openpi packs it.
pub fn encode_array(a: &NdArray) -> Value {
    Value::Map(vec![
        (key("__ndarray__"), Value::Boolean(true)),
        (key("data"), Value::Binary(a.data.clone())),
        (key("dtype"), Value::from(a.dtype.as_str())),
        (
            key("shape"),
            Value::Array(a.shape.iter().map(|&d| Value::from(d as u64)).collect()),
        ),
    ])
}

/// The value under a binary (or, leniently, string) key of a map.
pub fn get<'a>(map: &'a [(Value, Value)], name: &str) -> Option<&'a Value> {
    map.iter()
        .find(|(k, _)| match k {
            Value::Binary(b) => b == name.as_bytes(),
            Value::String(s) => s.as_str() == Some(name),
            _ => false,
        })
        .map(|(_, v)| v)
}

/// Reads an array or a NumPy scalar (as a one-element array); `None` when `v` is neither.
pub fn decode_array(v: &Value) -> Option<Result<NdArray, String>> {
    let Value::Map(m) = v else { return None };
    let dtype = || -> Result<String, String> {
        get(m, "dtype")
            .and_then(|d| d.as_str())
            .map(str::to_string)
            .ok_or_else(|| "an array without a string `dtype`".to_string())
    };
    if get(m, "__ndarray__").is_some() {
        return Some((|| {
            let data = match get(m, "data") {
                Some(Value::Binary(b)) => b.clone(),
                _ => return Err("an array without binary `data`".to_string()),
            };
            let shape = match get(m, "shape") {
                Some(Value::Array(dims)) => dims
                    .iter()
                    .map(|d| d.as_u64().map(|d| d as usize))
                    .collect::<Option<Vec<_>>>()
                    .ok_or_else(|| "a non-integer dimension in `shape`".to_string())?,
                _ => return Err("an array without a `shape` list".to_string()),
            };
            Ok(NdArray {
                dtype: dtype()?,
                shape,
                data,
            })
        })());
    }
    if get(m, "__npgeneric__").is_some() {
        return Some((|| {
            let x = match get(m, "data") {
                Some(Value::F64(x)) => *x,
                Some(Value::F32(x)) => *x as f64,
                Some(Value::Integer(i)) => i.as_f64().ok_or("an integer out of range")?,
                Some(Value::Boolean(b)) => f64::from(u8::from(*b)),
                _ => return Err("a scalar without numeric `data`".to_string()),
            };
            let _ = dtype()?;
            Ok(NdArray {
                dtype: "<f8".into(),
                shape: vec![],
                data: x.to_le_bytes().to_vec(),
            })
        })());
    }
    None
}

/// msgpack bytes of a value.
pub fn pack(v: &Value) -> Vec<u8> {
    let mut out = Vec::new();
    rmpv::encode::write_value(&mut out, v).expect("writing to a Vec cannot fail");
    out
}

/// The value of msgpack bytes.
pub fn unpack(bytes: &[u8]) -> Result<Value, String> {
    if bytes.first() == Some(&0xc1) {
        return Err("not msgpack: it starts with the reserved byte 0xc1".into());
    }
    let mut rd = bytes;
    let v = rmpv::decode::read_value(&mut rd).map_err(|e| format!("not msgpack: {e}"))?;
    if !rd.is_empty() {
        return Err(format!(
            "not msgpack: {} bytes after the first value",
            rd.len()
        ));
    }
    Ok(v)
}
