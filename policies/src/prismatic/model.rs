//! The whole OpenVLA-family model (`PrismaticForConditionalGeneration`): image -> fused
//! DINOv2 + SigLIP patch features -> projector -> Llama-2 with the patches after BOS -> greedy
//! tokens. Loaded once per run and shared by every parallel trial (`&self` everywhere; each
//! generation has its own KV cache).

use std::path::{Path, PathBuf};
use std::time::Instant;

use candle_core::{DType, Device, Tensor};
use tokenizers::Tokenizer;

use super::config::{hint_download, VlaConfig};
use super::error::{ModelError, Result};
use super::kernels::Kernels;
use super::llama::{KvCache, Llama};
use super::preprocess::{resize_rgb, ImageTransform};
use super::projector::Projector;
use super::vit::{Vit, VitConfig};
use super::weights::Weights;

/// Llama-2's `▁` token (id 29871), which OpenVLA's `predict_action` appends to a prompt that
/// does not end with it. Tokenizers without it (sinkbench's word-level ones) append nothing.
pub const SPACE_PIECE: &str = "▁";

/// A loaded checkpoint.
pub struct PrismaticVla {
    /// config.json.
    pub config: VlaConfig,
    /// The checkpoint folder.
    pub dir: PathBuf,
    backbones: Vec<(Vit, ImageTransform)>,
    projector: Projector,
    llm: Llama,
    tokenizer: Tokenizer,
    /// The id of [`SPACE_PIECE`], when the tokenizer has it.
    space_token: Option<u32>,
    device: Device,
    dtype: DType,
}

/// A row of a batch as the model reads it: each backbone's pixels, and the prompt's ids.
type Row<'a> = (&'a [Tensor], &'a [u32]);

/// One generation of a batch: the backbones' pixels ([`PrismaticVla::pixel_values`]) and
/// the prompt's ids ([`PrismaticVla::prompt_ids`]).
#[derive(Clone, Debug)]
pub struct GenerationRequest {
    /// Each backbone's pixels `[1, 3, 224, 224]`.
    pub pixels: Vec<Tensor>,
    /// The prompt's ids, BOS first.
    pub ids: Vec<u32>,
}

/// What one greedy generation produced.
#[derive(Clone, Debug)]
pub struct Generation {
    /// The prompt's ids (BOS first; the patches go after it).
    pub prompt_ids: Vec<u32>,
    /// Generated ids, EOS included when it was reached.
    pub tokens: Vec<u32>,
    /// Seconds spent on the image and the prompt (prefill).
    pub prefill_s: f64,
    /// Seconds spent generating tokens after the first.
    pub decode_s: f64,
    /// Requests in the batch this generation ran in (1: alone).
    pub batch: usize,
}

impl Generation {
    /// Generated tokens per second, prefill included.
    pub fn tokens_per_second(&self) -> f64 {
        self.tokens.len() as f64 / (self.prefill_s + self.decode_s).max(1e-9)
    }
}

impl PrismaticVla {
    /// Loads `dir` (config.json, tokenizer.json, model*.safetensors) onto `device`. Weights
    /// are computed in f32 on the CPU and in bf16 on a GPU.
    pub fn load(dir: &Path, device: &Device) -> Result<Self> {
        let dtype = if device.is_cpu() {
            DType::F32
        } else {
            DType::BF16
        };
        Self::load_with_dtype(dir, device, dtype)
    }

    /// Loads `dir` computing in `dtype`.
    pub fn load_with_dtype(dir: &Path, device: &Device, dtype: DType) -> Result<Self> {
        let config = VlaConfig::load(dir)?;
        let weights = Weights::open(dir, device, dtype)?;
        let tok_path = dir.join("tokenizer.json");
        if !tok_path.exists() {
            return Err(ModelError::MissingFile {
                hint: hint_download(&tok_path),
                path: tok_path,
                what: "the tokenizer",
            });
        }
        let tokenizer = Tokenizer::from_file(&tok_path).map_err(|e| ModelError::Tokenizer {
            path: tok_path.clone(),
            message: e.to_string(),
        })?;
        Self::from_weights(dir, config, &weights, tokenizer, Kernels::Fused)
    }

    /// Builds the model from `weights` (a checkpoint's, or a training run's `Var`s), read
    /// under the checkpoint's key names, to run `kernels` (differentiable ones to train);
    /// `dir` names it in errors.
    pub fn from_weights(
        dir: &Path,
        config: VlaConfig,
        weights: &Weights,
        tokenizer: Tokenizer,
        kernels: Kernels,
    ) -> Result<Self> {
        let (device, dtype) = (weights.device().clone(), weights.dtype());
        let vb = weights.scope("vision_backbone");
        let names = ["featurizer", "fused_featurizer"];
        let mut backbones = Vec::new();
        for (i, id) in config.timm_model_ids.iter().enumerate() {
            let s = vb.pp(names[i]);
            let heads = config
                .sinkbench_timm_num_heads
                .as_ref()
                .and_then(|h| h.get(i).copied());
            let vit_config = VitConfig::infer(&s, id, config.image_sizes[i], heads)?;
            let transform = ImageTransform::for_timm_id(id, config.image_sizes[i])?;
            backbones.push((Vit::load(&s, vit_config, kernels)?, transform));
        }
        let grids: Vec<usize> = backbones.iter().map(|(v, _)| v.config.grid()).collect();
        if grids.windows(2).any(|w| w[0] != w[1]) {
            return Err(ModelError::Config {
                path: dir.join("config.json"),
                message: format!(
                    "the backbones' patch grids differ ({grids:?}); they cannot be fused"
                ),
            });
        }
        let vision_dim = backbones.iter().map(|(v, _)| v.config.dim).sum();
        let projector = Projector::load(
            &weights.scope("projector"),
            config.use_fused_vision_backbone,
            vision_dim,
            config.text_config.hidden_size,
        )?;
        let llm = Llama::load(
            &weights.scope("language_model"),
            &config.text_config,
            &device,
            dtype,
            kernels,
        )?;
        let space_token = tokenizer.token_to_id(SPACE_PIECE);
        Ok(PrismaticVla {
            config,
            dir: dir.to_path_buf(),
            backbones,
            projector,
            llm,
            tokenizer,
            space_token,
            device,
            dtype,
        })
    }

    /// The compute device.
    pub fn device(&self) -> &Device {
        &self.device
    }

    /// Each backbone's normalized pixels `[1, 3, 224, 224]` of an RGB image of any size.
    pub fn pixel_values(&self, rgb: &[u8], width: u32, height: u32) -> Result<Vec<Tensor>> {
        // Both backbones take 224x224: resize once per size, not once per backbone.
        let mut resized: Vec<(usize, Vec<u8>)> = Vec::new();
        self.backbones
            .iter()
            .map(|(_, t)| {
                if !resized.iter().any(|(s, _)| *s == t.size) {
                    resized.push((t.size, resize_rgb(rgb, width, height, t.size as u32)?));
                }
                let (_, img) = resized.iter().find(|(s, _)| *s == t.size).expect("resized");
                t.apply(img, &self.device, self.dtype)
            })
            .collect()
    }

    /// Each backbone's patch features `[1, patches, dim]`.
    pub fn backbone_features(&self, pixels: &[Tensor]) -> Result<Vec<Tensor>> {
        self.backbones
            .iter()
            .zip(pixels)
            .map(|((vit, _), p)| vit.features(p))
            .collect()
    }

    /// The projected patches `[1, patches, hidden]` the language model sees.
    pub fn projected_patches(&self, pixels: &[Tensor]) -> Result<Tensor> {
        let features = self.backbone_features(pixels)?;
        self.projector.forward(&Tensor::cat(&features, 2)?)
    }

    /// The prompt's ids as the processor and `predict_action` make them: BOS, the text, and
    /// `▁` appended when the text does not end with it.
    pub fn prompt_ids(&self, prompt: &str) -> Result<Vec<u32>> {
        let enc = self
            .tokenizer
            .encode(prompt, true)
            .map_err(|e| self.tok_err(e))?;
        let mut ids = enc.get_ids().to_vec();
        if let Some(space) = self.space_token {
            if ids.last() != Some(&space) {
                ids.push(space);
            }
        }
        Ok(ids)
    }

    /// Runs the image and the prompt; returns the next-token logits `[vocab]` and the cache.
    pub fn prefill(&self, pixels: &[Tensor], ids: &[u32]) -> Result<(Tensor, KvCache)> {
        let (logits, cache) = self.prefill_rows(&[(pixels, ids)])?;
        Ok((logits.flatten_all()?, cache))
    }

    /// [`PrismaticVla::prefill`] of rows whose prompts are equally long, as one batch: each
    /// row's image and prompt (BOS, the projected patches, the rest of the prompt); returns
    /// the next-token logits `[rows, vocab]` and the shared cache.
    fn prefill_rows(&self, rows: &[Row<'_>]) -> Result<(Tensor, KvCache)> {
        let pixels = (0..self.backbones.len())
            .map(|b| {
                let each: Vec<&Tensor> = rows.iter().map(|r| &r.0[b]).collect();
                Ok(Tensor::cat(&each, 0)?)
            })
            .collect::<Result<Vec<_>>>()?;
        let patches = self.projected_patches(&pixels)?;
        let ids: Vec<&[u32]> = rows.iter().map(|r| r.1).collect();
        let text = self.llm.embed_batch(&ids)?;
        let rest = text.dim(1)? - 1;
        let embeds = Tensor::cat(
            &[&text.narrow(1, 0, 1)?, &patches, &text.narrow(1, 1, rest)?],
            1,
        )?;
        let mut cache = self.llm.cache();
        let logits = self.llm.forward_batch(&embeds, &mut cache)?;
        Ok((logits, cache))
    }

    /// Teacher-forced logits for training: each row's sequence of ids (BOS first, all rows
    /// one length, padded by the caller) with the row's image after BOS, exactly as
    /// [`PrismaticVla::generate`] composes them. Returns `[B, len - 1, vocab]`: entry `j`
    /// predicts `ids[j + 1]`.
    pub fn sequence_logits(&self, pixels: &[Tensor], ids: &[&[u32]]) -> Result<Tensor> {
        let patches = self.projected_patches(pixels)?;
        let text = self.llm.embed_batch(ids)?;
        let (p, len) = (patches.dim(1)?, text.dim(1)?);
        if len < 2 {
            return Err(ModelError::Batch(
                "a training sequence needs BOS and at least one more id".into(),
            ));
        }
        let embeds = Tensor::cat(
            &[
                &text.narrow(1, 0, 1)?,
                &patches,
                &text.narrow(1, 1, len - 1)?,
            ],
            1,
        )?;
        // Position p (the last patch) predicts ids[1]; position p + j - 1 predicts ids[j].
        Ok(self.llm.forward_all(&embeds)?.narrow(1, p, len - 1)?)
    }

    /// The tokenizer.
    pub fn tokenizer(&self) -> &Tokenizer {
        &self.tokenizer
    }

    /// The compute dtype.
    pub fn dtype(&self) -> DType {
        self.dtype
    }

    /// Greedy decoding of up to `max_new` tokens after the prompt, stopping at EOS.
    pub fn generate(&self, pixels: &[Tensor], ids: &[u32], max_new: usize) -> Result<Generation> {
        let request = GenerationRequest {
            pixels: pixels.to_vec(),
            ids: ids.to_vec(),
        };
        self.generate_batch(std::slice::from_ref(&request), max_new)?
            .pop()
            .ok_or_else(|| ModelError::Batch("a request got no generation".into()))
    }

    /// Greedy generations of several requests at once, each up to `max_new` tokens. The
    /// prompts of one length are prefilled as one batch; then every request decodes in one
    /// batch, whatever its prompt's length ([`super::llama::Llama::forward_ragged`]): one
    /// forward pass per token for all of them, which is what makes batching pay (on a GPU, and
    /// on the CPU for small models, whose passes cost little more for eight rows than for
    /// one). Each result is its request's own [`PrismaticVla::generate`] (on the CPU the same
    /// bits: tests/policies_golden.rs); a request that reaches EOS leaves the batch. The times
    /// of a batch are given to each of its rows.
    pub fn generate_batch(
        &self,
        requests: &[GenerationRequest],
        max_new: usize,
    ) -> Result<Vec<Generation>> {
        let n = requests.len();
        let t0 = Instant::now();
        let mut prefilled: Vec<Option<(Tensor, KvCache)>> = (0..n).map(|_| None).collect();
        let mut lengths: Vec<usize> = requests.iter().map(|r| r.ids.len()).collect();
        lengths.sort_unstable();
        lengths.dedup();
        for len in lengths {
            let (indices, rows): (Vec<usize>, Vec<Row<'_>>) = requests
                .iter()
                .enumerate()
                .filter(|(_, r)| r.ids.len() == len)
                .map(|(k, r)| (k, (r.pixels.as_slice(), r.ids.as_slice())))
                .unzip();
            let (l, cache) = self.prefill_rows(&rows)?;
            for (j, (k, c)) in indices.iter().zip(cache.into_rows(rows.len())?).enumerate() {
                prefilled[*k] = Some((l.narrow(0, j, 1)?, c));
            }
        }
        let (mut logits, mut caches): (Vec<Tensor>, Vec<KvCache>) = prefilled
            .into_iter()
            .map(|p| p.ok_or_else(|| ModelError::Batch("a request got no prefill".into())))
            .collect::<Result<Vec<_>>>()?
            .into_iter()
            .unzip();
        let prefill_s = t0.elapsed().as_secs_f64();
        let eos = self.llm.config.eos_token_id;
        // Each token after the first takes one more position: stop at the context's end.
        let limit: Vec<usize> = caches
            .iter()
            .map(|c| {
                max_new.min((self.llm.config.max_position_embeddings + 1).saturating_sub(c.len()))
            })
            .collect();
        let t1 = Instant::now();
        let mut tokens: Vec<Vec<u32>> = vec![Vec::new(); n];
        let mut done: Vec<bool> = limit.iter().map(|&m| m == 0).collect();
        loop {
            for k in 0..n {
                if done[k] {
                    continue;
                }
                let t = logits[k].argmax(1)?.to_vec1::<u32>()?[0];
                tokens[k].push(t);
                done[k] = t == eos || tokens[k].len() == limit[k];
            }
            let active: Vec<usize> = (0..n).filter(|&k| !done[k]).collect();
            if active.is_empty() {
                break;
            }
            let feed: Vec<[u32; 1]> = active
                .iter()
                .map(|&k| [*tokens[k].last().unwrap_or(&eos)])
                .collect();
            let feed: Vec<&[u32]> = feed.iter().map(|t| t.as_slice()).collect();
            let mut rows: Vec<&mut KvCache> = caches
                .iter_mut()
                .zip(&done)
                .filter(|(_, d)| !**d)
                .map(|(c, _)| c)
                .collect();
            let next = self
                .llm
                .forward_ragged(&self.llm.embed_batch(&feed)?, &mut rows)?;
            for (j, &k) in active.iter().enumerate() {
                logits[k] = next.narrow(0, j, 1)?;
            }
        }
        let decode_s = t1.elapsed().as_secs_f64();
        Ok(requests
            .iter()
            .zip(tokens)
            .map(|(r, tokens)| Generation {
                prompt_ids: r.ids.clone(),
                tokens,
                prefill_s,
                decode_s,
                batch: n,
            })
            .collect())
    }

    /// The text of `tokens`, special tokens skipped.
    pub fn decode(&self, tokens: &[u32]) -> Result<String> {
        self.tokenizer
            .decode(tokens, true)
            .map_err(|e| self.tok_err(e))
    }

    /// End-of-sequence id.
    pub fn eos(&self) -> u32 {
        self.llm.config.eos_token_id
    }

    fn tok_err(&self, e: tokenizers::Error) -> ModelError {
        ModelError::Tokenizer {
            path: self.dir.join("tokenizer.json"),
            message: e.to_string(),
        }
    }
}
