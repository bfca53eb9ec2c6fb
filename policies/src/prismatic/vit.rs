//! One timm `VisionTransformer` as Prismatic uses it: patch embedding, class and register
//! tokens, absolute position embeddings, pre-norm blocks (with LayerScale for DINOv2), and the
//! patch features of the second-to-last block (`get_intermediate_layers(n={depth - 2})`), prefix
//! tokens dropped, no final norm. The blocks after that one are never run, so they are not read.
//!
//! The shapes (width, depth, MLP width, register tokens, LayerScale) are read off the
//! checkpoint's tensors; only the head count, which no tensor shows, comes from the timm id
//! (or from config.json's `sinkbench_timm_num_heads` for the tiny test fixtures).

use candle_core::{Module, Tensor, D};
use candle_nn::{LayerNorm, Linear};

use super::error::{ModelError, Result};
use super::kernels::Kernels;
use super::weights::Scope;

/// timm's LayerNorm epsilon for ViTs.
const LN_EPS: f64 = 1e-6;

/// A ViT's shape, as read from the checkpoint.
#[derive(Clone, Debug, PartialEq)]
pub struct VitConfig {
    /// Width.
    pub dim: usize,
    /// Blocks in the checkpoint.
    pub depth: usize,
    /// Attention heads.
    pub heads: usize,
    /// MLP hidden width.
    pub mlp_hidden: usize,
    /// Patch side (14).
    pub patch: usize,
    /// Input side (224).
    pub image: usize,
    /// Whether there is a class token.
    pub class_token: bool,
    /// Register tokens (4 for DINOv2-reg4).
    pub registers: usize,
    /// Whether position embeddings cover the patches only (`no_embed_class`).
    pub no_embed_class: bool,
    /// Whether blocks have LayerScale (`ls1`/`ls2`).
    pub layer_scale: bool,
}

impl VitConfig {
    /// Reads the shape of the ViT under `s` for a `image`-pixel input.
    pub fn infer(s: &Scope<'_>, timm_id: &str, image: usize, heads: Option<usize>) -> Result<Self> {
        let w = s.shape("patch_embed.proj.weight")?;
        if w.len() != 4 || w[1] != 3 || w[2] != w[3] {
            return Err(ModelError::ShapeMismatch {
                key: s.key("patch_embed.proj.weight"),
                expected: vec![0, 3, 14, 14],
                found: w,
            });
        }
        let (dim, patch) = (w[0], w[2]);
        let depth = (0..)
            .take_while(|i| s.has(&format!("blocks.{i}.norm1.weight")))
            .count();
        if depth < 2 {
            return Err(ModelError::Backbone {
                id: timm_id.into(),
                message: format!("{depth} blocks under `{}`; features come from the second-to-last, so at least 2 are needed", s.key("blocks")),
            });
        }
        let mlp_hidden = s.shape("blocks.0.mlp.fc1.weight")?[0];
        let registers = if s.has("reg_token") {
            s.shape("reg_token")?[1]
        } else {
            0
        };
        let class_token = s.has("cls_token");
        let prefix = registers + usize::from(class_token);
        let patches = (image / patch) * (image / patch);
        let pos = s.shape("pos_embed")?;
        let no_embed_class = match pos.get(1) {
            Some(&n) if n == patches => true,
            Some(&n) if n == patches + prefix => false,
            _ => {
                return Err(ModelError::ShapeMismatch {
                    key: s.key("pos_embed"),
                    expected: vec![1, patches, dim],
                    found: pos,
                })
            }
        };
        let heads = match heads {
            Some(h) => h,
            None => known_heads(timm_id).ok_or_else(|| ModelError::Backbone {
                id: timm_id.into(),
                message: "unknown head count\nhint: sinkbench knows vit_large_patch14_reg4_dinov2 and vit_so400m_patch14_siglip; for other sizes set config.json's `sinkbench_timm_num_heads`".into(),
            })?,
        };
        if heads == 0 || !dim.is_multiple_of(heads) {
            return Err(ModelError::Backbone {
                id: timm_id.into(),
                message: format!("width {dim} is not a multiple of {heads} heads"),
            });
        }
        Ok(VitConfig {
            dim,
            depth,
            heads,
            mlp_hidden,
            patch,
            image,
            class_token,
            registers,
            no_embed_class,
            layer_scale: s.has("blocks.0.ls1.scale_factor"),
        })
    }

    /// Patches per side.
    pub fn grid(&self) -> usize {
        self.image / self.patch
    }

    /// Class and register tokens.
    pub fn prefix_tokens(&self) -> usize {
        self.registers + usize::from(self.class_token)
    }
}

/// Head counts of the backbones OpenVLA-family checkpoints use.
fn known_heads(timm_id: &str) -> Option<usize> {
    let base = timm_id.split('.').next().unwrap_or(timm_id);
    match base {
        "vit_large_patch14_reg4_dinov2" | "vit_large_patch14_dinov2" => Some(16),
        "vit_so400m_patch14_siglip_224" | "vit_so400m_patch14_siglip_384" => Some(16),
        "vit_base_patch16_siglip_224" | "vit_base_patch14_dinov2" => Some(12),
        _ => None,
    }
}

struct Block {
    norm1: LayerNorm,
    qkv: Linear,
    proj: Linear,
    ls1: Option<Tensor>,
    norm2: LayerNorm,
    fc1: Linear,
    fc2: Linear,
    ls2: Option<Tensor>,
    heads: usize,
    kernels: Kernels,
}

impl Block {
    fn load(s: &Scope<'_>, c: &VitConfig, kernels: Kernels) -> Result<Self> {
        let ls = |name: &str| -> Result<Option<Tensor>> {
            if c.layer_scale {
                Ok(Some(s.get(&format!("{name}.scale_factor"), &[c.dim])?))
            } else {
                Ok(None)
            }
        };
        Ok(Block {
            norm1: s.layer_norm("norm1", c.dim, LN_EPS)?,
            qkv: s.linear("attn.qkv", c.dim, 3 * c.dim, true)?,
            proj: s.linear("attn.proj", c.dim, c.dim, true)?,
            ls1: ls("ls1")?,
            norm2: s.layer_norm("norm2", c.dim, LN_EPS)?,
            fc1: s.linear("mlp.fc1", c.dim, c.mlp_hidden, true)?,
            fc2: s.linear("mlp.fc2", c.mlp_hidden, c.dim, true)?,
            ls2: ls("ls2")?,
            heads: c.heads,
            kernels,
        })
    }

    fn attention(&self, x: &Tensor) -> Result<Tensor> {
        let (b, n, dim) = x.dims3()?;
        let hd = dim / self.heads;
        let qkv = self
            .qkv
            .forward(x)?
            .reshape((b, n, 3, self.heads, hd))?
            .permute((2, 0, 3, 1, 4))?;
        let q = qkv.get(0)?.contiguous()?;
        let k = qkv.get(1)?.contiguous()?;
        let v = qkv.get(2)?.contiguous()?;
        let scores = (q.matmul(&k.t()?)? * (hd as f64).powf(-0.5))?;
        let attn = self.kernels.softmax_last_dim(&scores)?;
        let out = attn.matmul(&v)?.transpose(1, 2)?.reshape((b, n, dim))?;
        Ok(self.proj.forward(&out)?)
    }

    fn forward(&self, x: &Tensor) -> Result<Tensor> {
        let scale = |y: Tensor, ls: &Option<Tensor>| -> Result<Tensor> {
            Ok(match ls {
                Some(g) => y.broadcast_mul(g)?,
                None => y,
            })
        };
        let k = self.kernels;
        let a = scale(self.attention(&k.layer_norm(&self.norm1, x)?)?, &self.ls1)?;
        let x = (x + a)?;
        let h = k.gelu_erf(&self.fc1.forward(&k.layer_norm(&self.norm2, &x)?)?)?;
        let m = scale(self.fc2.forward(&h)?, &self.ls2)?;
        Ok((x + m)?)
    }
}

/// A ViT featurizer returning the second-to-last block's patch features.
pub struct Vit {
    /// Its shape.
    pub config: VitConfig,
    patch_embed: Linear,
    cls_token: Option<Tensor>,
    reg_token: Option<Tensor>,
    pos_embed: Tensor,
    blocks: Vec<Block>,
}

impl Vit {
    /// Reads the featurizer under `s` (e.g. `vision_backbone.featurizer`), to run `kernels`.
    pub fn load(s: &Scope<'_>, config: VitConfig, kernels: Kernels) -> Result<Self> {
        let c = &config;
        let p = c.patch;
        let w = s.get("patch_embed.proj.weight", &[c.dim, 3, p, p])?;
        let patch_embed = Linear::new(
            w.reshape((c.dim, 3 * p * p))?,
            Some(s.get("patch_embed.proj.bias", &[c.dim])?),
        );
        let patches = c.grid() * c.grid();
        let pos_rows = if c.no_embed_class {
            patches
        } else {
            patches + c.prefix_tokens()
        };
        let cls_token = if c.class_token {
            Some(s.get("cls_token", &[1, 1, c.dim])?)
        } else {
            None
        };
        let reg_token = if c.registers > 0 {
            Some(s.get("reg_token", &[1, c.registers, c.dim])?)
        } else {
            None
        };
        // Features are taken after block depth-2: the last block is never run.
        let blocks = (0..c.depth - 1)
            .map(|i| Block::load(&s.pp(format!("blocks.{i}")), c, kernels))
            .collect::<Result<Vec<_>>>()?;
        Ok(Vit {
            pos_embed: s.get("pos_embed", &[1, pos_rows, c.dim])?,
            config,
            patch_embed,
            cls_token,
            reg_token,
            blocks,
        })
    }

    /// Patch features `[B, patches, dim]` of normalized pixels `[B, 3, image, image]`.
    pub fn features(&self, pixels: &Tensor) -> Result<Tensor> {
        let c = &self.config;
        let (b, ch, h, w) = pixels.dims4()?;
        if ch != 3 || h != c.image || w != c.image {
            return Err(ModelError::Image(format!(
                "the backbone takes [B, 3, {0}, {0}] pixels, got [{b}, {ch}, {h}, {w}]",
                c.image
            )));
        }
        let (g, p) = (c.grid(), c.patch);
        // A stride-p convolution with a p x p kernel is a matmul over flattened patches.
        let patches = pixels
            .reshape((b, 3, g, p, g, p))?
            .permute((0, 2, 4, 1, 3, 5))?
            .contiguous()?
            .reshape((b, g * g, 3 * p * p))?;
        let mut x = self.patch_embed.forward(&patches)?;
        let mut prefix = Vec::new();
        if let Some(t) = &self.cls_token {
            prefix.push(t.broadcast_as((b, 1, c.dim))?.contiguous()?);
        }
        if let Some(t) = &self.reg_token {
            prefix.push(t.broadcast_as((b, c.registers, c.dim))?.contiguous()?);
        }
        let with_prefix = |x: Tensor| -> Result<Tensor> {
            if prefix.is_empty() {
                return Ok(x);
            }
            let mut parts = prefix.clone();
            parts.push(x);
            Ok(Tensor::cat(&parts, 1)?)
        };
        if c.no_embed_class {
            x = with_prefix(x.broadcast_add(&self.pos_embed)?)?;
        } else {
            x = with_prefix(x)?.broadcast_add(&self.pos_embed)?;
        }
        for block in &self.blocks {
            x = block.forward(&x)?;
        }
        let n = x.dim(D::Minus2)?;
        Ok(x.narrow(1, c.prefix_tokens(), n - c.prefix_tokens())?)
    }
}
