//! The tensors an architecture has, for a model that starts from nothing: every key the
//! loaders ([`super::vit`], [`super::projector`], [`super::llama`]) read, at the shape they
//! read it, with how it is initialised. Training (`sinkbench train`) makes a `Var` of each,
//! and what it saves under these keys loads back through [`super::PrismaticVla::load`].

use super::config::VlaConfig;
use super::vit::VitConfig;

/// How a tensor starts.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Init {
    /// Normal with mean 0 and this standard deviation (weights, embeddings, tokens).
    Normal(f64),
    /// Every entry this value (biases 0, norm gains 1, LayerScale).
    Constant(f64),
}

/// One tensor of the architecture.
#[derive(Clone, Debug, PartialEq)]
pub struct ParamSpec {
    /// The checkpoint key.
    pub key: String,
    /// Its shape.
    pub shape: Vec<usize>,
    /// Its initialisation.
    pub init: Init,
}

/// Standard deviation of linear weights and embeddings (timm's and transformers' 0.02).
pub const WEIGHT_STD: f64 = 0.02;

/// LayerScale's starting gain. timm starts DINOv2's at 1e-5, which suits fine-tuning a
/// pretrained trunk; from scratch a block that starts near identity learns slowly, so
/// sinkbench starts it at 0.1.
pub const LAYER_SCALE_INIT: f64 = 0.1;

struct Specs(Vec<ParamSpec>);

impl Specs {
    fn push(&mut self, key: String, shape: Vec<usize>, init: Init) {
        self.0.push(ParamSpec { key, shape, init });
    }

    fn linear(&mut self, prefix: &str, input: usize, output: usize, bias: bool) {
        self.push(
            format!("{prefix}.weight"),
            vec![output, input],
            Init::Normal(WEIGHT_STD),
        );
        if bias {
            self.push(format!("{prefix}.bias"), vec![output], Init::Constant(0.0));
        }
    }

    fn layer_norm(&mut self, prefix: &str, dim: usize) {
        self.push(format!("{prefix}.weight"), vec![dim], Init::Constant(1.0));
        self.push(format!("{prefix}.bias"), vec![dim], Init::Constant(0.0));
    }

    fn vit(&mut self, prefix: &str, c: &VitConfig) {
        let p = c.patch;
        self.push(
            format!("{prefix}.patch_embed.proj.weight"),
            vec![c.dim, 3, p, p],
            Init::Normal(WEIGHT_STD),
        );
        self.push(
            format!("{prefix}.patch_embed.proj.bias"),
            vec![c.dim],
            Init::Constant(0.0),
        );
        if c.class_token {
            self.push(
                format!("{prefix}.cls_token"),
                vec![1, 1, c.dim],
                Init::Normal(WEIGHT_STD),
            );
        }
        if c.registers > 0 {
            self.push(
                format!("{prefix}.reg_token"),
                vec![1, c.registers, c.dim],
                Init::Normal(WEIGHT_STD),
            );
        }
        let patches = c.grid() * c.grid();
        let rows = if c.no_embed_class {
            patches
        } else {
            patches + c.prefix_tokens()
        };
        self.push(
            format!("{prefix}.pos_embed"),
            vec![1, rows, c.dim],
            Init::Normal(WEIGHT_STD),
        );
        for i in 0..c.depth {
            let b = format!("{prefix}.blocks.{i}");
            self.layer_norm(&format!("{b}.norm1"), c.dim);
            self.linear(&format!("{b}.attn.qkv"), c.dim, 3 * c.dim, true);
            self.linear(&format!("{b}.attn.proj"), c.dim, c.dim, true);
            self.layer_norm(&format!("{b}.norm2"), c.dim);
            self.linear(&format!("{b}.mlp.fc1"), c.dim, c.mlp_hidden, true);
            self.linear(&format!("{b}.mlp.fc2"), c.mlp_hidden, c.dim, true);
            if c.layer_scale {
                for ls in ["ls1", "ls2"] {
                    self.push(
                        format!("{b}.{ls}.scale_factor"),
                        vec![c.dim],
                        Init::Constant(LAYER_SCALE_INIT),
                    );
                }
            }
        }
    }
}

/// Every tensor of the model `config` describes, with `vits` the shape of each vision
/// backbone (in featurizer order). The last block of each ViT is included, as checkpoints
/// have it, though features come from the one before and it is never run.
pub fn param_specs(config: &VlaConfig, vits: &[VitConfig]) -> Vec<ParamSpec> {
    let mut s = Specs(Vec::new());
    let names = ["featurizer", "fused_featurizer"];
    for (name, vit) in names.iter().zip(vits) {
        s.vit(&format!("vision_backbone.{name}"), vit);
    }
    let vision: usize = vits.iter().map(|v| v.dim).sum();
    let t = &config.text_config;
    let h = t.hidden_size;
    if config.use_fused_vision_backbone {
        s.linear("projector.fc1", vision, 4 * vision, true);
        s.linear("projector.fc2", 4 * vision, h, true);
        s.linear("projector.fc3", h, h, true);
    } else {
        s.linear("projector.fc1", vision, h, true);
        s.linear("projector.fc2", h, h, true);
    }
    let m = "language_model.model";
    s.push(
        format!("{m}.embed_tokens.weight"),
        vec![t.vocab_size, h],
        Init::Normal(WEIGHT_STD),
    );
    let kv = t.kv_heads() * t.head_dim();
    for i in 0..t.num_hidden_layers {
        let l = format!("{m}.layers.{i}");
        s.push(
            format!("{l}.input_layernorm.weight"),
            vec![h],
            Init::Constant(1.0),
        );
        s.linear(&format!("{l}.self_attn.q_proj"), h, h, false);
        s.linear(&format!("{l}.self_attn.k_proj"), h, kv, false);
        s.linear(&format!("{l}.self_attn.v_proj"), h, kv, false);
        s.linear(&format!("{l}.self_attn.o_proj"), h, h, false);
        s.push(
            format!("{l}.post_attention_layernorm.weight"),
            vec![h],
            Init::Constant(1.0),
        );
        s.linear(&format!("{l}.mlp.gate_proj"), h, t.intermediate_size, false);
        s.linear(&format!("{l}.mlp.up_proj"), h, t.intermediate_size, false);
        s.linear(&format!("{l}.mlp.down_proj"), t.intermediate_size, h, false);
    }
    s.push(format!("{m}.norm.weight"), vec![h], Init::Constant(1.0));
    s.linear("language_model.lm_head", h, t.vocab_size, false);
    s.0
}

/// Parameters in `specs`.
pub fn count(specs: &[ParamSpec]) -> usize {
    specs
        .iter()
        .map(|p| p.shape.iter().product::<usize>())
        .sum()
}
