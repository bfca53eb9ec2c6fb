//! The Llama-2 language model as transformers' `LlamaForCausalLM` computes it (RMSNorm,
//! rotate-half RoPE, causal attention with optional grouped key/value heads, SwiGLU MLP,
//! untied LM head), reading `language_model.*`. It takes input embeddings, not ids, so that the
//! projected image patches can sit after BOS; a [`KvCache`] makes each generated token cost one
//! position.

use candle_core::{DType, Device, Module, Tensor};
use candle_nn::{Embedding, Linear, RmsNorm};

use super::config::LlamaConfig;
use super::error::{ModelError, Result};
use super::kernels::Kernels;
use super::weights::Scope;

struct Attention {
    q: Linear,
    k: Linear,
    v: Linear,
    o: Linear,
}

struct Layer {
    input_norm: RmsNorm,
    attn: Attention,
    post_norm: RmsNorm,
    gate: Linear,
    up: Linear,
    down: Linear,
}

/// Keys and values of the positions seen so far, per layer.
pub struct KvCache {
    layers: Vec<Option<(Tensor, Tensor)>>,
    len: usize,
}

impl KvCache {
    /// Positions cached.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether nothing is cached yet.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The cache of a batch of `rows` sequences as one cache per row, each the one that row
    /// would have had alone (the batch's keys and values are row-independent).
    pub fn into_rows(self, rows: usize) -> Result<Vec<KvCache>> {
        (0..rows)
            .map(|i| {
                let layers = self
                    .layers
                    .iter()
                    .map(|slot| {
                        slot.as_ref()
                            .map(|(k, v)| Ok((k.narrow(0, i, 1)?, v.narrow(0, i, 1)?)))
                            .transpose()
                    })
                    .collect::<Result<Vec<_>>>()?;
                Ok(KvCache {
                    layers,
                    len: self.len,
                })
            })
            .collect()
    }
}

/// The language model.
pub struct Llama {
    /// Its configuration.
    pub config: LlamaConfig,
    embed: Embedding,
    layers: Vec<Layer>,
    norm: RmsNorm,
    lm_head: Linear,
    cos: Tensor,
    sin: Tensor,
    kernels: Kernels,
}

impl Llama {
    /// Reads `language_model.model.*` and `language_model.lm_head`, to run `kernels`.
    pub fn load(
        s: &Scope<'_>,
        config: &LlamaConfig,
        device: &Device,
        dtype: DType,
        kernels: Kernels,
    ) -> Result<Self> {
        let c = config;
        let (h, hd) = (c.hidden_size, c.head_dim());
        let kv = c.kv_heads() * hd;
        let m = s.pp("model");
        let rms = |s: &Scope<'_>, name: &str| -> Result<RmsNorm> {
            Ok(RmsNorm::new(
                s.get(&format!("{name}.weight"), &[h])?,
                c.rms_norm_eps,
            ))
        };
        let layers = (0..c.num_hidden_layers)
            .map(|i| {
                let l = m.pp(format!("layers.{i}"));
                let a = l.pp("self_attn");
                let mlp = l.pp("mlp");
                Ok(Layer {
                    input_norm: rms(&l, "input_layernorm")?,
                    attn: Attention {
                        q: a.linear("q_proj", h, h, false)?,
                        k: a.linear("k_proj", h, kv, false)?,
                        v: a.linear("v_proj", h, kv, false)?,
                        o: a.linear("o_proj", h, h, false)?,
                    },
                    post_norm: rms(&l, "post_attention_layernorm")?,
                    gate: mlp.linear("gate_proj", h, c.intermediate_size, false)?,
                    up: mlp.linear("up_proj", h, c.intermediate_size, false)?,
                    down: mlp.linear("down_proj", c.intermediate_size, h, false)?,
                })
            })
            .collect::<Result<Vec<_>>>()?;
        // RoPE tables in f32, as transformers computes them: inv_freq = theta^(-2i/d).
        let inv: Vec<f32> = (0..hd / 2)
            .map(|i| 1.0 / (c.rope_theta as f32).powf(2.0 * i as f32 / hd as f32))
            .collect();
        let inv = Tensor::from_vec(inv, (1, hd / 2), device)?;
        let t = Tensor::arange(0u32, c.max_position_embeddings as u32, device)?
            .to_dtype(DType::F32)?
            .reshape((c.max_position_embeddings, 1))?;
        let freqs = t.broadcast_mul(&inv)?;
        Ok(Llama {
            embed: Embedding::new(m.get("embed_tokens.weight", &[c.vocab_size, h])?, h),
            norm: rms(&m, "norm")?,
            lm_head: s.linear("lm_head", h, c.vocab_size, false)?,
            cos: freqs.cos()?.to_dtype(dtype)?,
            sin: freqs.sin()?.to_dtype(dtype)?,
            layers,
            config: c.clone(),
            kernels,
        })
    }

    /// An empty cache.
    pub fn cache(&self) -> KvCache {
        KvCache {
            layers: (0..self.layers.len()).map(|_| None).collect(),
            len: 0,
        }
    }

    /// Embeddings `[B, T, hidden]` of `B` id sequences of one length `T`.
    pub fn embed_batch(&self, ids: &[&[u32]]) -> Result<Tensor> {
        let t = ids.first().map_or(0, |s| s.len());
        if let Some(s) = ids.iter().find(|s| s.len() != t) {
            return Err(ModelError::Batch(format!(
                "sequences of {t} and {} ids in one batch",
                s.len()
            )));
        }
        let flat: Vec<u32> = ids.iter().flat_map(|s| s.iter().copied()).collect();
        let ids = Tensor::from_vec(flat, (ids.len(), t), self.cos.device())?;
        Ok(self.embed.forward(&ids)?)
    }

    /// Runs `[B, T, hidden]` embeddings (`B` sequences at the same positions) after the cached
    /// positions and returns each sequence's last-position logits, `[B, vocab]` in f32.
    pub fn forward_batch(&self, embeds: &Tensor, cache: &mut KvCache) -> Result<Tensor> {
        let x = self.hidden_states(embeds, cache)?;
        self.last_logits(&x)
    }

    /// The logits `[B, vocab]` (f32) of the last position of the decoder's output `x`.
    fn last_logits(&self, x: &Tensor) -> Result<Tensor> {
        let t = x.dim(1)?;
        let last = self.kernels.rms_norm(&self.norm, &x.narrow(1, t - 1, 1)?)?;
        Ok(self
            .lm_head
            .forward(&last)?
            .squeeze(1)?
            .to_dtype(DType::F32)?)
    }

    /// One decoding step of `B` sequences at different positions: `embeds` `[B, 1, hidden]`,
    /// row `i` after `caches[i]`'s positions; returns `[B, vocab]` in f32. The norms, the
    /// projections and the MLP run on all rows at once; the attention runs once per group of
    /// rows at one position, on their caches, so each row's logits are bit for bit those of
    /// [`Llama::forward_batch`] on that row alone (on the CPU, whose matrix products are
    /// row-independent). This is what lets trials whose prompts differ in length share a
    /// batch.
    pub fn forward_ragged(&self, embeds: &Tensor, caches: &mut [&mut KvCache]) -> Result<Tensor> {
        let (b, t, h) = embeds.dims3()?;
        if t != 1 || b != caches.len() {
            return Err(ModelError::Batch(format!(
                "a ragged step takes one position of each of its {} rows, not [{b}, {t}]",
                caches.len()
            )));
        }
        let max = self.config.max_position_embeddings;
        let mut tables = Vec::with_capacity(b);
        for c in caches.iter() {
            if c.len + 1 > max {
                return Err(ModelError::Context {
                    len: c.len + 1,
                    max,
                });
            }
            tables.push((self.cos.narrow(0, c.len, 1)?, self.sin.narrow(0, c.len, 1)?));
        }
        // Rows at one position attend as one batch (fewer ops, the same bits).
        let mut groups: Vec<Vec<usize>> = Vec::new();
        for (i, c) in caches.iter().enumerate() {
            match groups.iter_mut().find(|g| caches[g[0]].len == c.len) {
                Some(g) => g.push(i),
                None => groups.push(vec![i]),
            }
        }
        let mut x = embeds.clone();
        for (l, layer) in self.layers.iter().enumerate() {
            let (q, k, v) = self.project(layer, &self.kernels.rms_norm(&layer.input_norm, &x)?)?;
            let mut rows: Vec<Option<Tensor>> = vec![None; b];
            for g in &groups {
                let pick = |y: &Tensor| -> Result<Tensor> {
                    let parts = g
                        .iter()
                        .map(|&i| y.narrow(0, i, 1))
                        .collect::<candle_core::Result<Vec<_>>>()?;
                    Ok(Tensor::cat(&parts, 0)?.contiguous()?)
                };
                let cached: Option<Vec<&(Tensor, Tensor)>> =
                    g.iter().map(|&i| caches[i].layers[l].as_ref()).collect();
                let mut slot = match cached {
                    Some(kv) => {
                        let ks: Vec<&Tensor> = kv.iter().map(|(k, _)| k).collect();
                        let vs: Vec<&Tensor> = kv.iter().map(|(_, v)| v).collect();
                        Some((Tensor::cat(&ks, 0)?, Tensor::cat(&vs, 0)?))
                    }
                    None => None,
                };
                let (cos, sin) = &tables[g[0]];
                let out =
                    self.attend(pick(&q)?, pick(&k)?, pick(&v)?, cos, sin, None, &mut slot)?;
                let (nk, nv) =
                    slot.ok_or_else(|| ModelError::Batch("attention kept no cache".into()))?;
                for (j, &i) in g.iter().enumerate() {
                    caches[i].layers[l] = Some((nk.narrow(0, j, 1)?, nv.narrow(0, j, 1)?));
                    rows[i] = Some(out.narrow(0, j, 1)?);
                }
            }
            let rows: Vec<Tensor> = rows.into_iter().flatten().collect();
            let out = Tensor::cat(&rows, 0)?.transpose(1, 2)?.reshape((b, 1, h))?;
            x = (x + layer.attn.o.forward(&out)?)?;
            x = (&x + self.mlp(layer, &x)?)?;
        }
        for c in caches.iter_mut() {
            c.len += 1;
        }
        self.last_logits(&x)
    }

    /// The logits `[B, T, vocab]` of every position of `[B, T, hidden]` embeddings seen from
    /// the start (teacher forcing, for training: gradients flow back through everything).
    pub fn forward_all(&self, embeds: &Tensor) -> Result<Tensor> {
        let mut cache = self.cache();
        let x = self.hidden_states(embeds, &mut cache)?;
        Ok(self
            .lm_head
            .forward(&self.kernels.rms_norm(&self.norm, &x)?)?)
    }

    /// The decoder layers' output `[B, T, hidden]`, before the final norm.
    fn hidden_states(&self, embeds: &Tensor, cache: &mut KvCache) -> Result<Tensor> {
        let (_, t, _) = embeds.dims3()?;
        let start = cache.len;
        let max = self.config.max_position_embeddings;
        if start + t > max {
            return Err(ModelError::Context {
                len: start + t,
                max,
            });
        }
        let cos = self.cos.narrow(0, start, t)?;
        let sin = self.sin.narrow(0, start, t)?;
        let mask = causal_mask(t, start, embeds.device(), embeds.dtype())?;
        let mut x = embeds.clone();
        for (layer, slot) in self.layers.iter().zip(cache.layers.iter_mut()) {
            let a = self.attention(
                layer,
                &self.kernels.rms_norm(&layer.input_norm, &x)?,
                &cos,
                &sin,
                mask.as_ref(),
                slot,
            )?;
            x = (x + a)?;
            x = (&x + self.mlp(layer, &x)?)?;
        }
        cache.len = start + t;
        Ok(x)
    }

    /// A layer's SwiGLU MLP of its post-attention norm of `x`.
    fn mlp(&self, layer: &Layer, x: &Tensor) -> Result<Tensor> {
        let h = self.kernels.rms_norm(&layer.post_norm, x)?;
        let g = self.kernels.silu(&layer.gate.forward(&h)?)?;
        Ok(layer.down.forward(&(g * layer.up.forward(&h)?)?)?)
    }

    /// The queries, keys and values `[B, heads, T, head_dim]` of normed `x` `[B, T, hidden]`.
    fn project(&self, layer: &Layer, x: &Tensor) -> Result<(Tensor, Tensor, Tensor)> {
        let c = &self.config;
        let (b, t, _) = x.dims3()?;
        let (heads, kv_heads, hd) = (c.num_attention_heads, c.kv_heads(), c.head_dim());
        let split = |y: Tensor, n: usize| -> Result<Tensor> {
            Ok(y.reshape((b, t, n, hd))?.transpose(1, 2)?.contiguous()?)
        };
        Ok((
            split(layer.attn.q.forward(x)?, heads)?,
            split(layer.attn.k.forward(x)?, kv_heads)?,
            split(layer.attn.v.forward(x)?, kv_heads)?,
        ))
    }

    fn attention(
        &self,
        layer: &Layer,
        x: &Tensor,
        cos: &Tensor,
        sin: &Tensor,
        mask: Option<&Tensor>,
        slot: &mut Option<(Tensor, Tensor)>,
    ) -> Result<Tensor> {
        let (b, t, h) = x.dims3()?;
        let (q, k, v) = self.project(layer, x)?;
        let out = self
            .attend(q, k, v, cos, sin, mask, slot)?
            .transpose(1, 2)?
            .reshape((b, t, h))?;
        Ok(layer.attn.o.forward(&out)?)
    }

    /// Causal attention of projected `q`, `k`, `v` (`[B, heads, T, head_dim]`, RoPE'd here at
    /// the positions `cos` and `sin` give) after the keys and values cached in `slot`, which
    /// then holds these too. Returns `[B, heads, T, head_dim]`.
    #[allow(clippy::too_many_arguments)]
    fn attend(
        &self,
        q: Tensor,
        k: Tensor,
        v: Tensor,
        cos: &Tensor,
        sin: &Tensor,
        mask: Option<&Tensor>,
        slot: &mut Option<(Tensor, Tensor)>,
    ) -> Result<Tensor> {
        let c = &self.config;
        let (heads, kv_heads, hd) = (c.num_attention_heads, c.kv_heads(), c.head_dim());
        let q = self.kernels.rope(&q, cos, sin)?;
        let k = self.kernels.rope(&k, cos, sin)?;
        let (k, v) = match slot.take() {
            Some((pk, pv)) => (Tensor::cat(&[&pk, &k], 2)?, Tensor::cat(&[&pv, &v], 2)?),
            None => (k, v),
        };
        *slot = Some((k.clone(), v.clone()));
        let (k, v) = (
            repeat_kv(k, heads / kv_heads)?,
            repeat_kv(v, heads / kv_heads)?,
        );
        let mut scores = (q.matmul(&k.t()?)? / (hd as f64).sqrt())?;
        if let Some(m) = mask {
            scores = scores.broadcast_add(m)?;
        }
        let attn = self.kernels.softmax_last_dim(&scores)?;
        Ok(attn.matmul(&v.contiguous()?)?)
    }
}

/// `[t, start + t]` additive mask: position `start + i` sees positions up to itself.
fn causal_mask(t: usize, start: usize, device: &Device, dtype: DType) -> Result<Option<Tensor>> {
    if t == 1 {
        return Ok(None);
    }
    let total = start + t;
    let mask: Vec<f32> = (0..t)
        .flat_map(|i| {
            (0..total).map(move |j| {
                if j > start + i {
                    f32::NEG_INFINITY
                } else {
                    0.0
                }
            })
        })
        .collect();
    Ok(Some(
        Tensor::from_vec(mask, (t, total), device)?.to_dtype(dtype)?,
    ))
}

/// Repeats grouped key/value heads to the query head count.
fn repeat_kv(x: Tensor, n: usize) -> Result<Tensor> {
    if n == 1 {
        return Ok(x);
    }
    let (b, kv, t, hd) = x.dims4()?;
    Ok(x.unsqueeze(2)?
        .broadcast_as((b, kv, n, t, hd))?
        .reshape((b, kv * n, t, hd))?)
}
