//! Training kernels for the CPU: softmax over the last axis, SiLU, exact GELU, RMS norm, layer
//! norm and rotate-half RoPE as candle custom ops, each with its backward pass written out as
//! one loop instead of the chain of element-wise ops that candle's compositions backpropagate
//! through (a softmax is five ops forward and a dozen backward; an exact GELU's backward alone
//! is eight). `Kernels::Differentiable` runs them for f32 tensors on the CPU, the training
//! device of `sinkbench train`, and candle's compositions elsewhere.
//!
//! They compute the same functions as candle's kernels (the GELU with candle's own `erf`), up
//! to float rounding; tests/train_kernels.rs checks values and gradients against the
//! compositions. Every output element is computed by one thread from its own row, so results
//! do not depend on the thread count.

use candle_core::{bail, CpuStorage, CustomOp1, CustomOp2, CustomOp3, Layout, Shape, Tensor};
use rayon::prelude::*;

/// Rows per rayon task: big enough that scheduling costs nothing, small enough to share out.
const GRAIN: usize = 4096;

fn slice<'a>(s: &'a CpuStorage, l: &Layout, op: &str) -> candle_core::Result<&'a [f32]> {
    let CpuStorage::F32(v) = s else {
        bail!("{op}: f32 only")
    };
    match l.contiguous_offsets() {
        Some((a, b)) => Ok(&v[a..b]),
        None => bail!("{op}: contiguous input only"),
    }
}

fn last_dim(l: &Layout) -> usize {
    l.shape().dims().last().copied().unwrap_or(1).max(1)
}

/// Maps rows of `width` of `a` (and the same rows of `b`) to rows of the output; `f` gets the
/// row's index too.
fn rows2(
    a: &[f32],
    b: &[f32],
    width: usize,
    f: impl Fn(usize, &[f32], &[f32], &mut [f32]) + Sync,
) -> Vec<f32> {
    let mut out = vec![0f32; a.len()];
    let rows_per_task = (GRAIN / width).max(1);
    out.par_chunks_mut(width * rows_per_task)
        .zip(a.par_chunks(width * rows_per_task))
        .zip(b.par_chunks(width * rows_per_task))
        .enumerate()
        .for_each(|(task, ((o, a), b))| {
            let rows = o
                .chunks_mut(width)
                .zip(a.chunks(width))
                .zip(b.chunks(width));
            for (k, ((o, a), b)) in rows.enumerate() {
                f(task * rows_per_task + k, a, b, o);
            }
        });
    out
}

/// Maps rows of `width` of `a` to rows of the output.
fn rows(a: &[f32], width: usize, f: impl Fn(&[f32], &mut [f32]) + Sync) -> Vec<f32> {
    rows2(a, a, width, |_, a, _, o| f(a, o))
}

/// The three inputs of a three-argument op, as f32 slices.
fn slices3<'a>(
    (s1, l1): (&'a CpuStorage, &Layout),
    (s2, l2): (&'a CpuStorage, &Layout),
    (s3, l3): (&'a CpuStorage, &Layout),
    op: &str,
) -> candle_core::Result<(&'a [f32], &'a [f32], &'a [f32])> {
    Ok((slice(s1, l1, op)?, slice(s2, l2, op)?, slice(s3, l3, op)?))
}

fn elementwise(a: &[f32], f: impl Fn(f32) -> f32 + Sync) -> Vec<f32> {
    let mut out = vec![0f32; a.len()];
    out.par_chunks_mut(GRAIN)
        .zip(a.par_chunks(GRAIN))
        .for_each(|(o, a)| o.iter_mut().zip(a).for_each(|(o, &x)| *o = f(x)));
    out
}

fn elementwise2(a: &[f32], b: &[f32], f: impl Fn(f32, f32) -> f32 + Sync) -> Vec<f32> {
    let mut out = vec![0f32; a.len()];
    out.par_chunks_mut(GRAIN)
        .zip(a.par_chunks(GRAIN))
        .zip(b.par_chunks(GRAIN))
        .for_each(|((o, a), b)| {
            for ((o, &x), &y) in o.iter_mut().zip(a).zip(b) {
                *o = f(x, y);
            }
        });
    out
}

fn storage(v: Vec<f32>, l: &Layout) -> (CpuStorage, Shape) {
    (CpuStorage::F32(v), l.shape().clone())
}

fn host(t: &Tensor) -> candle_core::Result<Vec<f32>> {
    t.contiguous()?.flatten_all()?.to_vec1::<f32>()
}

// ---- softmax over the last axis --------------------------------------------------------

struct Softmax;
struct SoftmaxGrad;

impl CustomOp1 for Softmax {
    fn name(&self) -> &'static str {
        "softmax-last-dim"
    }
    fn cpu_fwd(&self, s: &CpuStorage, l: &Layout) -> candle_core::Result<(CpuStorage, Shape)> {
        let x = slice(s, l, self.name())?;
        let out = rows(x, last_dim(l), |x, o| {
            let max = x.iter().copied().fold(f32::NEG_INFINITY, f32::max);
            let mut sum = 0f32;
            for (o, &v) in o.iter_mut().zip(x) {
                *o = (v - max).exp();
                sum += *o;
            }
            o.iter_mut().for_each(|o| *o /= sum);
        });
        Ok(storage(out, l))
    }
    fn bwd(&self, _: &Tensor, res: &Tensor, grad: &Tensor) -> candle_core::Result<Option<Tensor>> {
        Ok(Some(
            res.contiguous()?
                .apply_op2_no_bwd(&grad.contiguous()?, &SoftmaxGrad)?,
        ))
    }
}

impl CustomOp2 for SoftmaxGrad {
    fn name(&self) -> &'static str {
        "softmax-last-dim-grad"
    }
    fn cpu_fwd(
        &self,
        s1: &CpuStorage,
        l1: &Layout,
        s2: &CpuStorage,
        l2: &Layout,
    ) -> candle_core::Result<(CpuStorage, Shape)> {
        let (y, g) = (slice(s1, l1, self.name())?, slice(s2, l2, self.name())?);
        let out = rows2(y, g, last_dim(l1), |_, y, g, o| {
            let dot: f32 = y.iter().zip(g).map(|(a, b)| a * b).sum();
            for ((o, &y), &g) in o.iter_mut().zip(y).zip(g) {
                *o = y * (g - dot);
            }
        });
        Ok(storage(out, l1))
    }
}

/// Softmax over the last axis, with a fused backward.
pub fn softmax_last_dim(x: &Tensor) -> candle_core::Result<Tensor> {
    x.contiguous()?.apply_op1(Softmax)
}

// ---- SiLU and exact GELU ---------------------------------------------------------------

#[derive(Clone, Copy)]
enum Act {
    Silu,
    GeluErf,
}

impl Act {
    fn f(self, x: f32) -> f32 {
        match self {
            Act::Silu => x / (1.0 + (-x).exp()),
            Act::GeluErf => {
                (candle_core::cpu::erf::erf_f32(x * std::f32::consts::FRAC_1_SQRT_2) + 1.) * 0.5 * x
            }
        }
    }
    fn df(self, x: f32) -> f32 {
        match self {
            Act::Silu => {
                let s = 1.0 / (1.0 + (-x).exp());
                s * (1.0 + x * (1.0 - s))
            }
            Act::GeluErf => {
                let cdf = 0.5
                    * (1.0 + candle_core::cpu::erf::erf_f32(x * std::f32::consts::FRAC_1_SQRT_2));
                let pdf = (-0.5 * x * x).exp() * 0.398_942_3;
                cdf + x * pdf
            }
        }
    }
    fn name(self) -> &'static str {
        match self {
            Act::Silu => "silu",
            Act::GeluErf => "gelu-erf",
        }
    }
}

struct Activation(Act);
struct ActivationGrad(Act);

impl CustomOp1 for Activation {
    fn name(&self) -> &'static str {
        self.0.name()
    }
    fn cpu_fwd(&self, s: &CpuStorage, l: &Layout) -> candle_core::Result<(CpuStorage, Shape)> {
        let act = self.0;
        Ok(storage(
            elementwise(slice(s, l, act.name())?, |x| act.f(x)),
            l,
        ))
    }
    fn bwd(&self, x: &Tensor, _: &Tensor, grad: &Tensor) -> candle_core::Result<Option<Tensor>> {
        Ok(Some(x.contiguous()?.apply_op2_no_bwd(
            &grad.contiguous()?,
            &ActivationGrad(self.0),
        )?))
    }
}

impl CustomOp2 for ActivationGrad {
    fn name(&self) -> &'static str {
        "activation-grad"
    }
    fn cpu_fwd(
        &self,
        s1: &CpuStorage,
        l1: &Layout,
        s2: &CpuStorage,
        l2: &Layout,
    ) -> candle_core::Result<(CpuStorage, Shape)> {
        let act = self.0;
        let (x, g) = (slice(s1, l1, self.name())?, slice(s2, l2, self.name())?);
        Ok(storage(elementwise2(x, g, |x, g| act.df(x) * g), l1))
    }
}

/// SiLU, with a fused backward.
pub fn silu(x: &Tensor) -> candle_core::Result<Tensor> {
    x.contiguous()?.apply_op1(Activation(Act::Silu))
}

/// Exact (erf) GELU, with a fused backward.
pub fn gelu_erf(x: &Tensor) -> candle_core::Result<Tensor> {
    x.contiguous()?.apply_op1(Activation(Act::GeluErf))
}

// ---- RMS norm and layer norm -----------------------------------------------------------

struct RmsNorm(f32);

impl CustomOp2 for RmsNorm {
    fn name(&self) -> &'static str {
        "rms-norm"
    }
    fn cpu_fwd(
        &self,
        s1: &CpuStorage,
        l1: &Layout,
        s2: &CpuStorage,
        l2: &Layout,
    ) -> candle_core::Result<(CpuStorage, Shape)> {
        let (x, w) = (slice(s1, l1, self.name())?, slice(s2, l2, self.name())?);
        let d = last_dim(l1);
        if w.len() != d {
            bail!("rms-norm: weight of {} for rows of {d}", w.len())
        }
        let eps = self.0;
        let out = rows(x, d, |x, o| {
            let r = rms_scale(x, eps);
            for ((o, &x), &w) in o.iter_mut().zip(x).zip(w) {
                *o = x * r * w;
            }
        });
        Ok(storage(out, l1))
    }
    fn bwd(
        &self,
        x: &Tensor,
        w: &Tensor,
        _: &Tensor,
        grad: &Tensor,
    ) -> candle_core::Result<(Option<Tensor>, Option<Tensor>)> {
        let (xs, ws, gs) = (host(x)?, host(w)?, host(grad)?);
        let d = ws.len();
        let eps = self.0;
        let scale: Vec<f32> = xs.par_chunks(d).map(|x| rms_scale(x, eps)).collect();
        let gx = rows2(&xs, &gs, d, |row, x, g, o| {
            let r = scale[row];
            let dot: f32 = x.iter().zip(g).zip(&ws).map(|((x, g), w)| x * g * w).sum();
            let k = r * r * r * dot / d as f32;
            for (((o, &x), &g), &w) in o.iter_mut().zip(x).zip(g).zip(&ws) {
                *o = g * w * r - x * k;
            }
        });
        let mut gw = vec![0f32; d];
        for ((x, g), &r) in xs.chunks(d).zip(gs.chunks(d)).zip(&scale) {
            for ((acc, &x), &g) in gw.iter_mut().zip(x).zip(g) {
                *acc += g * x * r;
            }
        }
        Ok((
            Some(Tensor::from_vec(gx, x.shape(), x.device())?),
            Some(Tensor::from_vec(gw, w.shape(), w.device())?),
        ))
    }
}

/// RMS norm over the last axis with weight `w`, with a fused backward.
pub fn rms_norm(x: &Tensor, w: &Tensor, eps: f32) -> candle_core::Result<Tensor> {
    x.contiguous()?.apply_op2(&w.contiguous()?, RmsNorm(eps))
}

/// A row's RMS norm scale, 1 / sqrt(mean(x²) + eps).
fn rms_scale(x: &[f32], eps: f32) -> f32 {
    1.0 / (x.iter().map(|v| v * v).sum::<f32>() / x.len() as f32 + eps).sqrt()
}

struct LayerNorm(f32);

/// A row's mean and reciprocal standard deviation.
fn moments(x: &[f32], eps: f32) -> (f32, f32) {
    let n = x.len() as f32;
    let mean = x.iter().sum::<f32>() / n;
    let var = x.iter().map(|v| (v - mean) * (v - mean)).sum::<f32>() / n;
    (mean, 1.0 / (var + eps).sqrt())
}

impl CustomOp3 for LayerNorm {
    fn name(&self) -> &'static str {
        "layer-norm"
    }
    fn cpu_fwd(
        &self,
        s1: &CpuStorage,
        l1: &Layout,
        s2: &CpuStorage,
        l2: &Layout,
        s3: &CpuStorage,
        l3: &Layout,
    ) -> candle_core::Result<(CpuStorage, Shape)> {
        let (x, w, b) = slices3((s1, l1), (s2, l2), (s3, l3), self.name())?;
        let d = last_dim(l1);
        if w.len() != d || b.len() != d {
            bail!("layer-norm: weight and bias of {} for rows of {d}", w.len())
        }
        let eps = self.0;
        let out = rows(x, d, |x, o| {
            let (mean, rstd) = moments(x, eps);
            for (((o, &x), &w), &b) in o.iter_mut().zip(x).zip(w).zip(b) {
                *o = (x - mean) * rstd * w + b;
            }
        });
        Ok(storage(out, l1))
    }
    fn bwd(
        &self,
        x: &Tensor,
        w: &Tensor,
        b: &Tensor,
        _: &Tensor,
        grad: &Tensor,
    ) -> candle_core::Result<(Option<Tensor>, Option<Tensor>, Option<Tensor>)> {
        let (xs, ws, gs) = (host(x)?, host(w)?, host(grad)?);
        let d = ws.len();
        let eps = self.0;
        let stats: Vec<(f32, f32)> = xs.par_chunks(d).map(|x| moments(x, eps)).collect();
        let gx = rows2(&xs, &gs, d, |row, x, g, o| {
            let (mean, rstd) = stats[row];
            let (mut m1, mut m2) = (0f32, 0f32);
            for ((&x, &g), &w) in x.iter().zip(g).zip(&ws) {
                let gw = g * w;
                m1 += gw;
                m2 += gw * (x - mean) * rstd;
            }
            let (m1, m2) = (m1 / d as f32, m2 / d as f32);
            for (((o, &x), &g), &w) in o.iter_mut().zip(x).zip(g).zip(&ws) {
                let xhat = (x - mean) * rstd;
                *o = rstd * (g * w - m1 - xhat * m2);
            }
        });
        let (mut gw, mut gb) = (vec![0f32; d], vec![0f32; d]);
        for ((x, g), &(mean, rstd)) in xs.chunks(d).zip(gs.chunks(d)).zip(&stats) {
            for (((aw, ab), &x), &g) in gw.iter_mut().zip(gb.iter_mut()).zip(x).zip(g) {
                *aw += g * (x - mean) * rstd;
                *ab += g;
            }
        }
        Ok((
            Some(Tensor::from_vec(gx, x.shape(), x.device())?),
            Some(Tensor::from_vec(gw, w.shape(), w.device())?),
            Some(Tensor::from_vec(gb, b.shape(), b.device())?),
        ))
    }
}

/// Layer norm over the last axis with weight `w` and bias `b`, with a fused backward.
pub fn layer_norm(x: &Tensor, w: &Tensor, b: &Tensor, eps: f32) -> candle_core::Result<Tensor> {
    x.contiguous()?
        .apply_op3(&w.contiguous()?, &b.contiguous()?, LayerNorm(eps))
}

// ---- rotate-half RoPE ------------------------------------------------------------------

struct Rope;

impl CustomOp3 for Rope {
    fn name(&self) -> &'static str {
        "rope"
    }
    fn cpu_fwd(
        &self,
        s1: &CpuStorage,
        l1: &Layout,
        s2: &CpuStorage,
        l2: &Layout,
        s3: &CpuStorage,
        l3: &Layout,
    ) -> candle_core::Result<(CpuStorage, Shape)> {
        let (x, cos, sin) = slices3((s1, l1), (s2, l2), (s3, l3), self.name())?;
        let dims = l1.shape().dims();
        let (t, d) = match dims {
            [.., t, d] => (*t, *d),
            _ => bail!("rope: needs [.., T, D]"),
        };
        let half = d / 2;
        if d % 2 != 0 || cos.len() != t * half || sin.len() != t * half {
            bail!("rope: cos and sin of [T, D/2] for [.., {t}, {d}]")
        }
        let mut out = vec![0f32; x.len()];
        out.par_chunks_mut(t * d)
            .zip(x.par_chunks(t * d))
            .for_each(|(o, x)| {
                for p in 0..t {
                    let (c, s) = (&cos[p * half..][..half], &sin[p * half..][..half]);
                    let (x, o) = (&x[p * d..][..d], &mut o[p * d..][..d]);
                    for i in 0..half {
                        let (x1, x2) = (x[i], x[i + half]);
                        o[i] = x1 * c[i] - x2 * s[i];
                        o[i + half] = x2 * c[i] + x1 * s[i];
                    }
                }
            });
        Ok(storage(out, l1))
    }
    fn bwd(
        &self,
        _: &Tensor,
        cos: &Tensor,
        sin: &Tensor,
        _: &Tensor,
        grad: &Tensor,
    ) -> candle_core::Result<(Option<Tensor>, Option<Tensor>, Option<Tensor>)> {
        // A rotation by -angle is the transpose of the rotation by angle.
        let g = grad.contiguous()?.apply_op3_no_bwd(
            &cos.contiguous()?,
            &sin.neg()?.contiguous()?,
            &Rope,
        )?;
        Ok((Some(g), None, None))
    }
}

/// Rotate-half RoPE of `x` `[.., T, D]` with `cos`, `sin` `[T, D/2]`, with a fused backward
/// (with respect to `x`; the tables are constants).
pub fn rope(x: &Tensor, cos: &Tensor, sin: &Tensor) -> candle_core::Result<Tensor> {
    x.contiguous()?
        .apply_op3(&cos.contiguous()?, &sin.contiguous()?, Rope)
}
