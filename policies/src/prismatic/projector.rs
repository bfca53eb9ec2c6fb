//! Prismatic's projector from vision features into the language model's width: the fused
//! GELU MLP (`no-align+fused-gelu-mlp`: fc1 D -> 4D, GELU, fc2 4D -> llm, GELU, fc3 llm -> llm),
//! or the two-layer GELU MLP of single-backbone checkpoints.

use candle_core::{Module, Tensor};
use candle_nn::Linear;

use super::error::Result;
use super::weights::Scope;

/// The projector.
pub struct Projector {
    fc1: Linear,
    fc2: Linear,
    fc3: Option<Linear>,
}

impl Projector {
    /// Reads `projector.*` for `vision_dim` features into an `llm_dim` model.
    pub fn load(s: &Scope<'_>, fused: bool, vision_dim: usize, llm_dim: usize) -> Result<Self> {
        if fused {
            Ok(Projector {
                fc1: s.linear("fc1", vision_dim, 4 * vision_dim, true)?,
                fc2: s.linear("fc2", 4 * vision_dim, llm_dim, true)?,
                fc3: Some(s.linear("fc3", llm_dim, llm_dim, true)?),
            })
        } else {
            Ok(Projector {
                fc1: s.linear("fc1", vision_dim, llm_dim, true)?,
                fc2: s.linear("fc2", llm_dim, llm_dim, true)?,
                fc3: None,
            })
        }
    }

    /// Projects `[B, patches, vision_dim]` into `[B, patches, llm_dim]`.
    pub fn forward(&self, x: &Tensor) -> Result<Tensor> {
        let h = self.fc1.forward(x)?.gelu_erf()?;
        let h = self.fc2.forward(&h)?;
        Ok(match &self.fc3 {
            Some(fc3) => fc3.forward(&h.gelu_erf()?)?,
            None => h,
        })
    }
}
