//! The few operations whose fast candle kernels have no backward pass (layer and RMS norm,
//! softmax over the last axis, RoPE), in two versions: the fused kernels, for evaluation, and
//! candle's compositions of differentiable ops, for training (`sinkbench train`). Both compute
//! the same function; they differ by float rounding only.

use candle_core::{Module, Tensor};
use candle_nn::{LayerNorm, RmsNorm};

use super::error::Result;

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
            Kernels::Differentiable => n.forward_diff(x)?,
        })
    }

    /// Softmax over the last axis.
    pub fn softmax_last_dim(self, x: &Tensor) -> Result<Tensor> {
        Ok(match self {
            Kernels::Fused => candle_nn::ops::softmax_last_dim(x)?,
            Kernels::Differentiable => candle_nn::ops::softmax(x, candle_core::D::Minus1)?,
        })
    }

    /// Rotate-half RoPE.
    pub fn rope(self, x: &Tensor, cos: &Tensor, sin: &Tensor) -> Result<Tensor> {
        Ok(match self {
            Kernels::Fused => candle_nn::rotary_emb::rope(x, cos, sin)?,
            Kernels::Differentiable => candle_nn::rotary_emb::rope_slow(x, cos, sin)?,
        })
    }
}
