//! One batch through the model: the frames' pixels for each backbone, their sequences padded
//! to one length, the teacher-forced logits, and the loss, a mean over the supervised tokens
//! (`recipe::Sequence::weights`), with the per-token losses kept for the validation figures.

use anyhow::{anyhow, Result};
use candle_core::backprop::GradStore;
use candle_core::{Tensor, Var, D};
use rayon::prelude::*;
use sinkbench_policies::prismatic::PrismaticVla;

use super::recipe::Sequence;

/// One training example: an image (at the model's input side) and its sequence.
pub struct Example<'a> {
    /// RGB bytes.
    pub image: &'a [u8],
    /// The sequence.
    pub seq: &'a Sequence,
}

/// The forward pass of one batch.
pub struct Forward {
    /// Mean negative log-likelihood over the supervised tokens (a scalar with its graph).
    pub loss: Tensor,
    /// Per-token negative log-likelihoods `[B, L-1]` (padding included, weight 0).
    pub nll: Tensor,
    /// The targets' weights `[B, L-1]`, padded.
    pub weights: Vec<Vec<f32>>,
    /// The padded targets.
    pub targets: Vec<Vec<u32>>,
}

/// Runs `batch` through `model`, teacher-forced.
pub fn forward(model: &PrismaticVla, batch: &[Example<'_>], side: usize) -> Result<Forward> {
    forward_part(model, batch, side, supervised_weight(batch)?)
}

/// The batch's supervised weight, the denominator of its loss; an error when it has none.
fn supervised_weight(batch: &[Example<'_>]) -> Result<f32> {
    if batch.is_empty() {
        return Err(anyhow!("an empty batch"));
    }
    let total: f32 = batch.iter().flat_map(|e| &e.seq.weights).sum();
    if total <= 0.0 {
        return Err(anyhow!("a batch with no supervised token"));
    }
    Ok(total)
}

/// A batch's loss and the gradients of its parameters, computed as `parts` slices of it side
/// by side (rayon): each slice's weighted loss is divided by the whole batch's supervised
/// weight, so that the slices' losses and gradients add up to the whole batch's. A small
/// model's matrix products leave the cores idle much of a step; the slices fill them.
pub fn loss_and_grads(
    model: &PrismaticVla,
    batch: &[Example<'_>],
    side: usize,
    parts: usize,
    vars: &[(String, Var)],
) -> Result<(f64, GradStore)> {
    let total = supervised_weight(batch)?;
    let size = batch.len().div_ceil(parts.max(1)).max(1);
    let run = |slice: &[Example<'_>]| -> Result<(f64, GradStore)> {
        let f = forward_part(model, slice, side, total)?;
        let loss = f.loss.to_scalar::<f32>()? as f64;
        Ok((loss, f.loss.backward()?))
    };
    let mut done: Vec<(f64, GradStore)> = batch.par_chunks(size).map(run).collect::<Result<_>>()?;
    let (mut loss, mut grads) = done.remove(0);
    // In slice order, so that the sums are the same whatever thread ran which slice.
    for (l, mut g) in done {
        loss += l;
        for (_, v) in vars {
            if let Some(b) = g.remove(v.as_tensor()) {
                let sum = match grads.get(v.as_tensor()) {
                    Some(a) => (a + &b)?,
                    None => b,
                };
                grads.insert(v.as_tensor(), sum);
            }
        }
    }
    Ok((loss, grads))
}

/// [`forward`] of a batch that is not empty, with the weighted loss divided by `total`: the
/// batch's supervised weight, or for a slice the whole batch's (a slice's own may be 0).
fn forward_part(
    model: &PrismaticVla,
    batch: &[Example<'_>],
    side: usize,
    total: f32,
) -> Result<Forward> {
    let per_image: Vec<Vec<Tensor>> = batch
        .iter()
        .map(|e| model.pixel_values(e.image, side as u32, side as u32))
        .collect::<std::result::Result<_, _>>()?;
    let backbones = per_image[0].len();
    let pixels = (0..backbones)
        .map(|b| {
            let each: Vec<&Tensor> = per_image.iter().map(|p| &p[b]).collect();
            Tensor::cat(&each, 0)
        })
        .collect::<std::result::Result<Vec<_>, _>>()?;
    let Padded {
        ids,
        targets,
        weights,
    } = pad(batch.iter().map(|e| e.seq), model.eos());
    let rows: Vec<&[u32]> = ids.iter().map(Vec::as_slice).collect();
    let logits = model.sequence_logits(&pixels, &rows)?;
    let (sum, nll) = weighted_nll_sum(&logits, &targets, &weights)?;
    let loss = (sum / f64::from(total))?;
    Ok(Forward {
        loss,
        nll,
        weights,
        targets,
    })
}

/// Sequences padded to one length.
pub struct Padded {
    /// The ids `[B][L]`, padded with the pad id.
    pub ids: Vec<Vec<u32>>,
    /// The ids each position predicts (`ids[1..]`) `[B][L-1]`.
    pub targets: Vec<Vec<u32>>,
    /// The targets' weights `[B][L-1]`, 0 on padding.
    pub weights: Vec<Vec<f32>>,
}

/// Pads `seqs` with `pad_id` to the longest one's length.
pub fn pad<'s>(seqs: impl Iterator<Item = &'s Sequence> + Clone, pad_id: u32) -> Padded {
    let len = seqs.clone().map(|s| s.ids.len()).max().unwrap_or(1);
    let mut out = Padded {
        ids: Vec::new(),
        targets: Vec::new(),
        weights: Vec::new(),
    };
    for s in seqs {
        let mut row = s.ids.clone();
        row.resize(len, pad_id);
        out.targets.push(row[1..].to_vec());
        let mut w = s.weights.clone();
        w.resize(len - 1, 0.0);
        out.weights.push(w);
        out.ids.push(row);
    }
    out
}

/// The loss of logits `[B, L-1, vocab]` against `targets` `[B][L-1]`: the mean negative
/// log-likelihood over the positions with weight > 0, weighted; and the per-position
/// negative log-likelihoods `[B, L-1]`. Positions of weight 0 get no gradient.
pub fn weighted_nll(
    logits: &Tensor,
    targets: &[Vec<u32>],
    weights: &[Vec<f32>],
) -> Result<(Tensor, Tensor)> {
    let total: f32 = weights.iter().flatten().sum();
    if total <= 0.0 {
        return Err(anyhow!("a batch with no supervised token"));
    }
    let (sum, nll) = weighted_nll_sum(logits, targets, weights)?;
    Ok(((sum / f64::from(total))?, nll))
}

/// The weighted sum of the negative log-likelihoods (a scalar with its graph), and the
/// per-position ones, of [`weighted_nll`].
fn weighted_nll_sum(
    logits: &Tensor,
    targets: &[Vec<u32>],
    weights: &[Vec<f32>],
) -> Result<(Tensor, Tensor)> {
    let (b, l, _) = logits.dims3()?;
    let device = logits.device();
    let logp = candle_nn::ops::log_softmax(logits, D::Minus1)?;
    let flat_t: Vec<u32> = targets.iter().flatten().copied().collect();
    let t = Tensor::from_vec(flat_t, (b, l, 1), device)?;
    let nll = logp.gather(&t, 2)?.squeeze(2)?.neg()?;
    let flat_w: Vec<f32> = weights.iter().flatten().copied().collect();
    let w = Tensor::from_vec(flat_w, (b, l), device)?.to_dtype(nll.dtype())?;
    Ok(((&nll * &w)?.sum_all()?, nll))
}

impl Forward {
    /// The loss summed over the tokens `pick(target, position)` selects among the supervised
    /// ones, and their count, each counted once whatever its training weight (so validation
    /// losses mean the same under any `--action-weight`); `None` when it selects none.
    pub fn mean_where(&self, pick: impl Fn(&[u32], usize) -> bool) -> Result<Option<(f64, f64)>> {
        let nll = self
            .nll
            .to_dtype(candle_core::DType::F32)?
            .to_vec2::<f32>()?;
        let (mut sum, mut n) = (0f64, 0f64);
        for ((row, w), t) in nll.iter().zip(&self.weights).zip(&self.targets) {
            for (j, (&l, &wj)) in row.iter().zip(w).enumerate() {
                if wj > 0.0 && pick(t, j) {
                    sum += f64::from(l);
                    n += 1.0;
                }
            }
        }
        Ok((n > 0.0).then_some((sum, n)))
    }
}
