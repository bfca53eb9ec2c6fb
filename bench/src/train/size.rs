//! The model sizes `sinkbench train --config` offers: the OpenVLA architecture (DINOv2 +
//! SigLIP fused per patch, the fused GELU projector, a Llama decoder) at laptop scale, written
//! as the config.json the loader reads.

use anyhow::{Context, Result};
use serde_json::json;
use sinkbench_policies::openvla::BRIDGE_ORIG;
use sinkbench_policies::prismatic::vit::VitConfig;
use sinkbench_policies::prismatic::VlaConfig;

/// A model size.
#[derive(
    Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "kebab-case")]
pub enum ModelSize {
    /// For tests: trains in seconds.
    Tiny,
    /// The experiment's size: trains in tens of minutes on two cores.
    Small,
    /// `small` with 8-pixel patches: 14x14 patches of the 112-pixel image instead of 8x8, so
    /// that a patch covers 18 camera pixels instead of 32 (slower: a longer sequence).
    SmallP8,
}

/// Everything a size fixes.
#[derive(Clone, Debug)]
pub struct SizeSpec {
    /// Input side of both backbones (the 256x256 camera image is resized to it).
    pub image: usize,
    /// ViT patch side.
    pub patch: usize,
    /// ViT width, blocks (the last is never run), heads and MLP width, both backbones.
    pub vit: (usize, usize, usize, usize),
    /// Llama width, layers, heads and MLP width.
    pub llm: (usize, usize, usize, usize),
    /// Context length.
    pub context: usize,
}

impl ModelSize {
    /// The command-line name.
    pub fn name(self) -> &'static str {
        match self {
            ModelSize::Tiny => "tiny",
            ModelSize::Small => "small",
            ModelSize::SmallP8 => "small-p8",
        }
    }

    /// The size's numbers.
    pub fn spec(self) -> SizeSpec {
        match self {
            ModelSize::Tiny => SizeSpec {
                image: 32,
                patch: 8,
                vit: (16, 2, 2, 32),
                llm: (32, 1, 2, 64),
                context: 512,
            },
            ModelSize::Small => SizeSpec {
                image: 112,
                patch: 14,
                vit: (96, 3, 4, 192),
                llm: (192, 3, 4, 512),
                context: 512,
            },
            ModelSize::SmallP8 => SizeSpec {
                patch: 8,
                ..ModelSize::Small.spec()
            },
        }
    }
}

/// The timm ids of the two backbones (their normalizations are read from the ids; their
/// shapes from the tensors).
pub const TIMM_IDS: [&str; 2] = [
    "vit_large_patch14_reg4_dinov2.lvd142m",
    "vit_so400m_patch14_siglip_224",
];

/// Padding rows after the tokenizer's vocabulary, as OpenVLA pads 32000 to 32064.
pub const PAD_TO: usize = 64;

impl SizeSpec {
    /// config.json for a tokenizer of `vocab` ids (action bins last).
    pub fn config_json(&self, vocab: usize) -> serde_json::Value {
        let (h, layers, heads, mlp) = self.llm;
        let s = BRIDGE_ORIG;
        json!({
            "architectures": ["OpenVLAForActionPrediction"],
            "model_type": "openvla",
            "use_fused_vision_backbone": true,
            "timm_model_ids": TIMM_IDS,
            "image_sizes": [self.image, self.image],
            "image_resize_strategy": "resize-naive",
            "pad_to_multiple_of": PAD_TO,
            "n_action_bins": 256,
            "sinkbench_timm_num_heads": [self.vit.2, self.vit.2],
            "norm_stats": {"bridge_orig": {"action": {
                "q01": s.q01, "q99": s.q99, "mask": s.mask,
            }}},
            "text_config": {
                "hidden_size": h,
                "intermediate_size": mlp,
                "num_hidden_layers": layers,
                "num_attention_heads": heads,
                "num_key_value_heads": heads,
                "max_position_embeddings": self.context,
                "rms_norm_eps": 1e-6,
                "rope_theta": 10000.0,
                "vocab_size": vocab + PAD_TO,
                "bos_token_id": 1,
                "eos_token_id": 2,
            },
        })
    }

    /// The parsed configuration, as the loader reads it.
    pub fn config(&self, vocab: usize) -> Result<VlaConfig> {
        serde_json::from_value(self.config_json(vocab)).context("the size's config.json")
    }

    /// The two backbones' shapes: DINOv2 with a class token, 4 registers and LayerScale;
    /// SigLIP with neither. Position embeddings cover the patches only.
    pub fn vits(&self) -> Vec<VitConfig> {
        let (dim, depth, heads, mlp) = self.vit;
        let base = VitConfig {
            dim,
            depth,
            heads,
            mlp_hidden: mlp,
            patch: self.patch,
            image: self.image,
            class_token: true,
            registers: 4,
            no_embed_class: true,
            layer_scale: true,
        };
        let siglip = VitConfig {
            class_token: false,
            registers: 0,
            layer_scale: false,
            ..base.clone()
        };
        vec![base, siglip]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::train::vocab::VocabBuilder;
    use candle_core::{DType, Device};
    use sinkbench_policies::prismatic::init::param_specs;
    use sinkbench_policies::prismatic::weights::Weights;
    use sinkbench_policies::prismatic::{Kernels, PrismaticVla};

    /// The patches the language model sees from a 256x256 camera image, for a fresh model of
    /// this size.
    fn patches(size: ModelSize) -> Vec<usize> {
        let spec = size.spec();
        let mut vb = VocabBuilder::default();
        vb.add("a chain").unwrap();
        let (tokenizer, _) = vb.build().unwrap();
        let config = spec.config(100).unwrap();
        let params = crate::train::params::Params::init(
            &param_specs(&config, &spec.vits()),
            0,
            &Device::Cpu,
        )
        .unwrap();
        let weights = Weights::from_tensors(params.tensors(), &Device::Cpu, DType::F32);
        let m = PrismaticVla::from_weights(
            std::path::Path::new("size-test"),
            config,
            &weights,
            tokenizer,
            Kernels::Fused,
        )
        .unwrap();
        let px = m.pixel_values(&vec![128; 256 * 256 * 3], 256, 256).unwrap();
        m.projected_patches(&px).unwrap().dims().to_vec()
    }

    #[test]
    fn eight_pixel_patches_give_the_small_model_196_patches_of_the_same_width() {
        assert_eq!(patches(ModelSize::Small), [1, 64, 192]);
        assert_eq!(patches(ModelSize::SmallP8), [1, 196, 192]);
        assert_eq!(ModelSize::SmallP8.name(), "small-p8");
        // Room after the patches for a prompt and a whole chain (about 180 ids).
        assert!(ModelSize::SmallP8.spec().context > 196 + 250);
    }
}
