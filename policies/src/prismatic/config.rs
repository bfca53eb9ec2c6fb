//! config.json of an OpenVLA-family Hugging Face checkpoint (`OpenVLAConfig` of
//! `prismatic/extern/hf/configuration_prismatic.py`), read with serde.
//!
//! `text_config` is saved by transformers as a diff against `LlamaConfig`'s defaults, so every
//! field missing from the file takes LlamaConfig's default (the 7B shape), as transformers does.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::Deserialize;

use super::error::{ModelError, Result};
use crate::ecot::ChainTags;
use crate::openvla::ActionStats;

/// The Llama language model's configuration (`text_config`).
#[derive(Clone, Debug, Deserialize)]
pub struct LlamaConfig {
    /// Width of the residual stream.
    #[serde(default = "d_hidden")]
    pub hidden_size: usize,
    /// Width of the SwiGLU MLP.
    #[serde(default = "d_intermediate")]
    pub intermediate_size: usize,
    /// Decoder layers.
    #[serde(default = "d_layers")]
    pub num_hidden_layers: usize,
    /// Attention heads.
    #[serde(default = "d_heads")]
    pub num_attention_heads: usize,
    /// Key/value heads (grouped-query attention); `num_attention_heads` when absent.
    #[serde(default)]
    pub num_key_value_heads: Option<usize>,
    /// Context length.
    #[serde(default = "d_positions")]
    pub max_position_embeddings: usize,
    /// RMSNorm epsilon.
    #[serde(default = "d_eps")]
    pub rms_norm_eps: f64,
    /// RoPE base.
    #[serde(default = "d_theta")]
    pub rope_theta: f64,
    /// Embedding rows (32064 for OpenVLA: 32000 padded to a multiple of 64).
    #[serde(default = "d_vocab")]
    pub vocab_size: usize,
    /// Begin-of-sequence id.
    #[serde(default = "d_bos")]
    pub bos_token_id: u32,
    /// End-of-sequence id.
    #[serde(default = "d_eos")]
    pub eos_token_id: u32,
}

fn d_hidden() -> usize {
    4096
}
fn d_intermediate() -> usize {
    11008
}
fn d_layers() -> usize {
    32
}
fn d_heads() -> usize {
    32
}
fn d_positions() -> usize {
    2048
}
fn d_eps() -> f64 {
    1e-6
}
fn d_theta() -> f64 {
    10000.0
}
fn d_vocab() -> usize {
    32000
}
fn d_bos() -> u32 {
    1
}
fn d_eos() -> u32 {
    2
}
fn d_pad_to() -> usize {
    64
}
fn d_bins() -> usize {
    256
}

impl LlamaConfig {
    /// Key/value heads.
    pub fn kv_heads(&self) -> usize {
        self.num_key_value_heads.unwrap_or(self.num_attention_heads)
    }

    /// Width of one attention head.
    pub fn head_dim(&self) -> usize {
        self.hidden_size / self.num_attention_heads
    }
}

/// One dataset's action statistics as config.json's `norm_stats` (and dataset_statistics.json)
/// carry them.
#[derive(Clone, Debug, Deserialize)]
pub struct NormStats {
    /// Action statistics.
    pub action: ActionNormStats,
}

/// The per-dimension quantiles and mask of one dataset's actions.
#[derive(Clone, Debug, Deserialize)]
pub struct ActionNormStats {
    /// 1st percentiles.
    pub q01: Vec<f64>,
    /// 99th percentiles.
    pub q99: Vec<f64>,
    /// Which dimensions are normalized (all but the gripper when absent, as OpenVLA does).
    #[serde(default)]
    pub mask: Option<Vec<bool>>,
}

/// The checkpoint's configuration.
#[derive(Clone, Debug, Deserialize)]
pub struct VlaConfig {
    /// Whether two vision backbones are fused (DINOv2 + SigLIP).
    pub use_fused_vision_backbone: bool,
    /// timm ids of the vision backbones, in featurizer order.
    pub timm_model_ids: Vec<String>,
    /// Input resolution of each backbone.
    pub image_sizes: Vec<usize>,
    /// Prismatic's resize strategy (`resize-naive` for the Bridge checkpoints).
    #[serde(default)]
    pub image_resize_strategy: Option<String>,
    /// The language model.
    pub text_config: LlamaConfig,
    /// Vocabulary padding (64): the unpadded vocabulary is `vocab_size - pad_to_multiple_of`.
    #[serde(default = "d_pad_to")]
    pub pad_to_multiple_of: usize,
    /// Action statistics by dataset (`bridge_orig`, ...).
    #[serde(default)]
    pub norm_stats: BTreeMap<String, NormStats>,
    /// Number of action bins (256).
    #[serde(default = "d_bins")]
    pub n_action_bins: usize,
    /// sinkbench's extension for checkpoints whose backbones are not the size their timm ids
    /// name (the tiny test fixtures): the attention head count of each backbone.
    #[serde(default)]
    pub sinkbench_timm_num_heads: Option<Vec<usize>>,
    /// sinkbench's extension for in-tree models trained with `--gripper-in-prompt`: the
    /// prompt tells the gripper's opening ([`crate::ecot::prompt::gripper_note`]).
    #[serde(default)]
    pub sinkbench_gripper_in_prompt: bool,
    /// sinkbench's extension for in-tree models trained on a shorter chain (`--chain`): the
    /// names of the tags it writes ([`crate::ecot::ChainTags`]); absent, all eight.
    #[serde(default)]
    pub sinkbench_chain: Option<Vec<String>>,
}

impl VlaConfig {
    /// Reads `DIR/config.json`.
    pub fn load(dir: &Path) -> Result<Self> {
        let path = dir.join("config.json");
        let text = read(&path, "the model configuration")?;
        let cfg: VlaConfig = serde_json::from_str(&text).map_err(|e| ModelError::Config {
            path: path.clone(),
            message: format!("line {}, column {}: {e}", e.line(), e.column()),
        })?;
        cfg.check(&path)?;
        Ok(cfg)
    }

    fn check(&self, path: &Path) -> Result<()> {
        let bad = |message: String| {
            Err(ModelError::Config {
                path: path.to_path_buf(),
                message,
            })
        };
        let want = if self.use_fused_vision_backbone { 2 } else { 1 };
        if self.timm_model_ids.len() != want || self.image_sizes.len() != want {
            return bad(format!(
                "use_fused_vision_backbone = {} needs {want} timm_model_ids and image_sizes, found {} and {}",
                self.use_fused_vision_backbone,
                self.timm_model_ids.len(),
                self.image_sizes.len()
            ));
        }
        if let Some(strategy) = &self.image_resize_strategy {
            if strategy != "resize-naive" {
                return bad(format!(
                    "image_resize_strategy `{strategy}` is not supported (the Bridge checkpoints use `resize-naive`)"
                ));
            }
        }
        let t = &self.text_config;
        if t.num_attention_heads == 0 || !t.hidden_size.is_multiple_of(t.num_attention_heads) {
            return bad(format!(
                "text_config: hidden_size {} is not a multiple of num_attention_heads {}",
                t.hidden_size, t.num_attention_heads
            ));
        }
        if !t.head_dim().is_multiple_of(2)
            || t.kv_heads() == 0
            || !t.num_attention_heads.is_multiple_of(t.kv_heads())
        {
            return bad(format!(
                "text_config: head width {} must be even and {} heads a multiple of {} key/value heads",
                t.head_dim(),
                t.num_attention_heads,
                t.kv_heads()
            ));
        }
        if t.vocab_size <= self.pad_to_multiple_of + self.n_action_bins {
            return bad(format!(
                "text_config.vocab_size {} leaves no room for {} action bins after padding {}",
                t.vocab_size, self.n_action_bins, self.pad_to_multiple_of
            ));
        }
        if let Err(e) = self.chain_tags() {
            return bad(format!("sinkbench_chain: {e}"));
        }
        Ok(())
    }

    /// The tags of the chain this checkpoint writes: `sinkbench_chain`'s, or all eight.
    pub fn chain_tags(&self) -> std::result::Result<ChainTags, String> {
        match &self.sinkbench_chain {
            Some(names) => ChainTags::from_names(names),
            None => Ok(ChainTags::full()),
        }
    }

    /// The vocabulary the action tokens are counted back from (32000 for Llama-2).
    pub fn unpadded_vocab(&self) -> u32 {
        (self.text_config.vocab_size - self.pad_to_multiple_of) as u32
    }

    /// The action statistics of `key` (e.g. `bridge_orig`), as un-normalization needs them.
    pub fn action_stats(&self, key: &str) -> std::result::Result<ActionStats, String> {
        let known = || {
            self.norm_stats
                .keys()
                .cloned()
                .collect::<Vec<_>>()
                .join(", ")
        };
        let stats = self.norm_stats.get(key).ok_or_else(|| {
            format!(
                "no norm_stats for `{key}` (the checkpoint has: {})",
                known()
            )
        })?;
        let a = &stats.action;
        let mask = a
            .mask
            .clone()
            .unwrap_or_else(|| vec![true, true, true, true, true, true, false]);
        let seven = |v: &[f64], what: &str| -> std::result::Result<[f64; 7], String> {
            v.try_into().map_err(|_| {
                format!(
                    "norm_stats.{key}.action.{what} has {} values, not 7",
                    v.len()
                )
            })
        };
        let mask: [bool; 7] = mask.as_slice().try_into().map_err(|_| {
            format!(
                "norm_stats.{key}.action.mask has {} values, not 7",
                mask.len()
            )
        })?;
        Ok(ActionStats {
            q01: seven(&a.q01, "q01")?,
            q99: seven(&a.q99, "q99")?,
            mask,
        })
    }
}

/// Reads a text file of the checkpoint, naming it when it is missing.
pub(crate) fn read(path: &Path, what: &'static str) -> Result<String> {
    if !path.exists() {
        return Err(ModelError::MissingFile {
            path: path.to_path_buf(),
            what,
            hint: hint_download(path),
        });
    }
    std::fs::read_to_string(path).map_err(|source| ModelError::Io {
        path: path.to_path_buf(),
        source,
    })
}

/// The hint for a missing file of a Hugging Face checkpoint folder.
pub(crate) fn hint_download(path: &Path) -> String {
    let dir: PathBuf = path.parent().map(Path::to_path_buf).unwrap_or_default();
    format!(
        "point --checkpoint at a complete Hugging Face checkpoint folder, e.g. `huggingface-cli download Embodied-CoT/ecot-openvla-7b-bridge --local-dir {}`",
        dir.display()
    )
}
