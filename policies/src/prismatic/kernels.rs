//! The few operations whose fast candle kernels have no backward pass (layer and RMS norm,
//! softmax over the last axis, RoPE), and the activations whose backward candle builds from
//! many small ops (SiLU, exact GELU), in two versions: the fused kernels, for evaluation, and
//! differentiable ones for training (`sinkbench train`): on the CPU in f32 the custom ops of
//! [`super::grad_ops`], with fused backward passes; elsewhere candle's compositions of
//! differentiable ops. All compute the same function; they differ by float rounding only.

use candle_core::{Module, Tensor};
use candle_nn::{LayerNorm, RmsNorm};

use super::error::Result;
use super::grad_ops;

/// Whether the custom training ops apply to `x` (f32 on the CPU).
fn custom(x: &Tensor) -> bool {
    x.device().is_cpu() && x.dtype() == candle_core::DType::F32
}

/// Which implementation a model runs.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Kernels {
    /// candle's fused kernels (no gradients).
    #[default]
    Fused,
    /// Compositions of differentiable ops, so that gradients flow.
    Differentiable,
}

impl Kernels {
    /// A layer norm with weight and bias.
    pub fn layer_norm(self, ln: &LayerNorm, x: &Tensor) -> Result<Tensor> {
        match (self, ln.bias()) {
            (Kernels::Differentiable, Some(bias)) if custom(x) => {
                Ok(grad_ops::layer_norm(x, ln.weight(), bias, ln.eps() as f32)?)
            }
            (Kernels::Differentiable, Some(bias)) => Ok(candle_nn::ops::layer_norm_slow(
                x,
                ln.weight(),
                bias,
                ln.eps() as f32,
            )?),
            _ => Ok(ln.forward(x)?),
        }
    }

    /// An RMS norm.
    pub fn rms_norm(self, n: &RmsNorm, x: &Tensor) -> Result<Tensor> {
        Ok(match self {
            Kernels::Fused => n.forward(x)?,
            Kernels::Differentiable if custom(x) => {
                let ln = n.clone().into_inner();
                grad_ops::rms_norm(x, ln.weight(), ln.eps() as f32)?
            }
            Kernels::Differentiable => n.forward_diff(x)?,
        })
    }

    /// Softmax over the last axis.
    pub fn softmax_last_dim(self, x: &Tensor) -> Result<Tensor> {
        Ok(match self {
            Kernels::Fused => candle_nn::ops::softmax_last_dim(x)?,
            Kernels::Differentiable if custom(x) => grad_ops::softmax_last_dim(x)?,
            Kernels::Differentiable => candle_nn::ops::softmax(x, candle_core::D::Minus1)?,
        })
    }

    /// SiLU.
    pub fn silu(self, x: &Tensor) -> Result<Tensor> {
        Ok(match self {
            Kernels::Differentiable if custom(x) => grad_ops::silu(x)?,
            _ => candle_nn::ops::silu(x)?,
        })
    }

    /// Exact (erf) GELU.
    pub fn gelu_erf(self, x: &Tensor) -> Result<Tensor> {
        Ok(match self {
            Kernels::Differentiable if custom(x) => grad_ops::gelu_erf(x)?,
            _ => x.gelu_erf()?,
        })
    }

    /// Rotate-half RoPE.
    pub fn rope(self, x: &Tensor, cos: &Tensor, sin: &Tensor) -> Result<Tensor> {
        Ok(match self {
            Kernels::Fused => candle_nn::rotary_emb::rope(x, cos, sin)?,
            Kernels::Differentiable if custom(x) && cos.rank() == 2 => grad_ops::rope(x, cos, sin)?,
            Kernels::Differentiable => candle_nn::rotary_emb::rope_slow(x, cos, sin)?,
        })
    }
}
