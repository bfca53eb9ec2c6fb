//! The training kernels (`prismatic::grad_ops`): each custom op's value and gradient against
//! candle's composition of differentiable ops, on random inputs, so that training through the
//! fused backward passes trains the same function the evaluation kernels run.

use candle_core::{DType, Device, Tensor, Var, D};
use sinkbench_policies::prismatic::grad_ops;

/// Random normal values, seeded.
fn randn(shape: &[usize], seed: u64, scale: f32) -> Tensor {
    // A small LCG + Box-Muller keeps this independent of candle's RNG.
    let n: usize = shape.iter().product();
    let mut s = seed
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    let mut next = || {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((s >> 11) as f64 / (1u64 << 53) as f64).max(1e-12)
    };
    let v: Vec<f32> = (0..n)
        .map(|_| {
            let (a, b) = (next(), next());
            ((-2.0 * a.ln()).sqrt() * (2.0 * std::f64::consts::PI * b).cos()) as f32 * scale
        })
        .collect();
    Tensor::from_vec(v, shape, &Device::Cpu).unwrap()
}

fn max_abs_diff(a: &Tensor, b: &Tensor) -> f32 {
    max_abs(&(a - b).unwrap())
}

fn max_abs(a: &Tensor) -> f32 {
    a.abs()
        .unwrap()
        .flatten_all()
        .unwrap()
        .max(0)
        .unwrap()
        .to_scalar::<f32>()
        .unwrap()
}

/// Runs `custom` and `reference` on the same variables, and checks the values and the
/// gradients of `sum(y * r)` (a random cotangent `r`) with respect to every variable agree.
fn check(
    name: &str,
    inputs: &[Tensor],
    custom: impl Fn(&[Tensor]) -> Tensor,
    reference: impl Fn(&[Tensor]) -> Tensor,
) {
    let vars: Vec<Var> = inputs
        .iter()
        .map(|t| Var::from_tensor(t).unwrap())
        .collect();
    let xs: Vec<Tensor> = vars.iter().map(|v| v.as_tensor().clone()).collect();
    let (yc, yr) = (custom(&xs), reference(&xs));
    assert_eq!(yc.dims(), yr.dims(), "{name}: shape");
    let scale = max_abs(&yr).max(1.0);
    let d = max_abs_diff(&yc, &yr);
    assert!(d <= 1e-5 * scale, "{name}: values differ by {d}");
    let r = randn(yr.dims(), 99, 1.0);
    let (gc, gr) = (
        (&yc * &r).unwrap().sum_all().unwrap().backward().unwrap(),
        (&yr * &r).unwrap().sum_all().unwrap().backward().unwrap(),
    );
    for (k, v) in vars.iter().enumerate() {
        let (Some(a), Some(b)) = (gc.get(v), gr.get(v)) else {
            panic!("{name}: input {k} has no gradient");
        };
        let scale = max_abs(b).max(1.0);
        let d = max_abs_diff(a, b);
        assert!(
            d <= 2e-4 * scale,
            "{name}: gradient {k} differs by {d} (scale {scale})"
        );
        assert!(max_abs(b) > 0.0, "{name}: gradient {k} is not all zero");
    }
}

#[test]
fn softmax_matches_candles_composition() {
    // Attention-like scores with a causal mask's -inf.
    let x = randn(&[2, 3, 5, 7], 1, 3.0);
    let mask: Vec<f32> = (0..5 * 7)
        .map(|k| {
            if k % 7 > k / 7 + 2 {
                f32::NEG_INFINITY
            } else {
                0.0
            }
        })
        .collect();
    let mask = Tensor::from_vec(mask, (5, 7), &Device::Cpu).unwrap();
    check(
        "softmax",
        &[x],
        |v| grad_ops::softmax_last_dim(&v[0].broadcast_add(&mask).unwrap()).unwrap(),
        |v| candle_nn::ops::softmax(&v[0].broadcast_add(&mask).unwrap(), D::Minus1).unwrap(),
    );
}

#[test]
fn activations_match_candles() {
    let x = randn(&[4, 9, 33], 2, 2.5);
    check(
        "silu",
        std::slice::from_ref(&x),
        |v| grad_ops::silu(&v[0]).unwrap(),
        |v| v[0].silu().unwrap(),
    );
    check(
        "gelu_erf",
        &[x],
        |v| grad_ops::gelu_erf(&v[0]).unwrap(),
        |v| v[0].gelu_erf().unwrap(),
    );
}

#[test]
fn norms_match_candles_compositions() {
    let x = randn(&[3, 11, 24], 3, 2.0);
    let w = (randn(&[24], 4, 0.3) + 1.0).unwrap();
    let b = randn(&[24], 5, 0.3);
    check(
        "rms_norm",
        &[x.clone(), w.clone()],
        |v| grad_ops::rms_norm(&v[0], &v[1], 1e-6).unwrap(),
        |v| {
            candle_nn::RmsNorm::new(v[1].clone(), 1e-6)
                .forward_diff(&v[0])
                .unwrap()
        },
    );
    check(
        "layer_norm",
        &[x, w, b],
        |v| grad_ops::layer_norm(&v[0], &v[1], &v[2], 1e-6).unwrap(),
        |v| candle_nn::ops::layer_norm_slow(&v[0], &v[1], &v[2], 1e-6).unwrap(),
    );
}

#[test]
fn rope_matches_candles_composition_and_its_fused_kernel() {
    let x = randn(&[2, 4, 6, 8], 6, 1.0);
    let angles = randn(&[6, 4], 7, 2.0);
    let (cos, sin) = (angles.cos().unwrap(), angles.sin().unwrap());
    let fused = candle_nn::rotary_emb::rope(&x, &cos, &sin).unwrap();
    let ours = grad_ops::rope(&x, &cos, &sin).unwrap();
    assert!(max_abs_diff(&fused, &ours) < 1e-6);
    check(
        "rope",
        &[x],
        |v| grad_ops::rope(&v[0], &cos, &sin).unwrap(),
        |v| candle_nn::rotary_emb::rope_slow(&v[0], &cos, &sin).unwrap(),
    );
}

#[test]
fn non_f32_or_non_cpu_inputs_are_refused_by_the_ops_not_mangled() {
    let x = randn(&[2, 3], 8, 1.0).to_dtype(DType::F64).unwrap();
    let e = grad_ops::silu(&x).unwrap_err().to_string();
    assert!(e.contains("f32 only"), "{e}");
}
