//! json_numpy's wire format (Crimson-Crow/json-numpy v2): an array is
//! `{"__numpy__": base64 of the raw C-order bytes, "dtype": numpy descr, "shape": [...]}`.
//! OpenVLA's `deploy.py` patches both sides with it.

use base64::engine::general_purpose::STANDARD;
use base64::Engine;
use serde_json::{json, Value};

/// Encodes an HxWx3 uint8 image.
pub fn encode_image(rgb: &[u8], width: u32, height: u32) -> Value {
    json!({
        "__numpy__": STANDARD.encode(rgb),
        "dtype": "|u1",
        "shape": [height, width, 3],
    })
}

/// Decodes a numeric array (json_numpy object or plain JSON list) into f64 values.
pub fn decode_f64(v: &Value) -> Result<Vec<f64>, String> {
    match v {
        Value::Array(items) => items
            .iter()
            .map(|x| x.as_f64().ok_or_else(|| format!("`{x}` is not a number")))
            .collect(),
        Value::Object(m) if m.contains_key("__numpy__") => {
            let data = m["__numpy__"]
                .as_str()
                .ok_or("`__numpy__` is not a string")?;
            let bytes = STANDARD
                .decode(data)
                .map_err(|e| format!("bad base64: {e}"))?;
            let dtype = m.get("dtype").and_then(|d| d.as_str()).unwrap_or("");
            let values: Vec<f64> = match dtype {
                "<f8" | "float64" => bytes
                    .chunks_exact(8)
                    .map(|c| f64::from_le_bytes(c.try_into().unwrap_or([0; 8])))
                    .collect(),
                "<f4" | "float32" => bytes
                    .chunks_exact(4)
                    .map(|c| f32::from_le_bytes(c.try_into().unwrap_or([0; 4])) as f64)
                    .collect(),
                other => return Err(format!("unsupported dtype `{other}`")),
            };
            let width = if dtype.contains('8') { 8 } else { 4 };
            if bytes.len() % width != 0 {
                return Err(format!(
                    "{} bytes is not a whole number of values",
                    bytes.len()
                ));
            }
            let shape: Vec<u64> = m
                .get("shape")
                .and_then(|s| s.as_array())
                .map(|a| a.iter().filter_map(|x| x.as_u64()).collect())
                .unwrap_or_default();
            let n: u64 = shape.iter().product();
            if n as usize != values.len() {
                return Err(format!(
                    "shape {shape:?} holds {n} values, the data {}",
                    values.len()
                ));
            }
            Ok(values)
        }
        other => Err(format!(
            "expected an array, got `{}`",
            truncate(&other.to_string())
        )),
    }
}

/// Encodes f64 values as a json_numpy `<f8` array of shape `[n]` (what a server replies).
pub fn encode_f64(values: &[f64]) -> Value {
    let bytes: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
    json!({"__numpy__": STANDARD.encode(bytes), "dtype": "<f8", "shape": [values.len()]})
}

/// Decodes a uint8 image (for test servers): the bytes and the shape.
pub fn decode_image(v: &Value) -> Result<(Vec<u8>, Vec<u64>), String> {
    let data = v["__numpy__"].as_str().ok_or("not a json_numpy array")?;
    if v["dtype"].as_str() != Some("|u1") {
        return Err(format!("dtype {} is not |u1", v["dtype"]));
    }
    let bytes = STANDARD.decode(data).map_err(|e| e.to_string())?;
    let shape: Vec<u64> = v["shape"]
        .as_array()
        .map(|a| a.iter().filter_map(|x| x.as_u64()).collect())
        .unwrap_or_default();
    if shape.iter().product::<u64>() as usize != bytes.len() {
        return Err(format!(
            "shape {shape:?} does not match {} bytes",
            bytes.len()
        ));
    }
    Ok((bytes, shape))
}

fn truncate(s: &str) -> String {
    s.chars().take(80).collect()
}
