//! The validation losses of `train/loss.csv`: the model teacher-forced on frames of the
//! held-out episodes, every `--eval-every` steps.

use anyhow::Result;
use sinkbench_policies::prismatic::PrismaticVla;

use super::batch::{forward, Example};
use super::data::RawFrame;
use super::sequences::Split;
use super::TrainOptions;

/// Validation losses on `val_frames` frames spread over the held-out episodes: all supervised
/// tokens, and (robot) the seven action tokens.
pub fn validate(
    model: &PrismaticVla,
    split: &Split,
    frames: &[RawFrame],
    opts: &TrainOptions,
    side: usize,
    robot: bool,
) -> Result<(Option<f64>, Option<f64>)> {
    if split.val.is_empty() {
        return Ok((None, None));
    }
    let n = opts.val_frames.min(split.val.len()).max(1);
    let stride = split.val.len() as f64 / n as f64;
    let picks: Vec<usize> = (0..n).map(|k| (k as f64 * stride) as usize).collect();
    let (mut all, mut act) = ((0.0, 0.0), (0.0, 0.0));
    for chunk in picks.chunks(opts.batch) {
        let examples: Vec<Example<'_>> = chunk
            .iter()
            .map(|&k| Example {
                image: &frames[split.val[k].0].image,
                seq: &split.val[k].1,
            })
            .collect();
        let f = forward(model, &examples, side)?;
        if let Some((s, w)) = f.mean_where(|_, _| true)? {
            all.0 += s;
            all.1 += w;
        }
        if robot {
            // The action tokens are the seven before each row's EOS.
            let eos = model.eos();
            if let Some((s, w)) = f.mean_where(|t, j| {
                let end = t.iter().position(|&x| x == eos).unwrap_or(t.len());
                j + 7 >= end && j < end
            })? {
                act.0 += s;
                act.1 += w;
            }
        }
    }
    let mean = |(s, w): (f64, f64)| (w > 0.0).then(|| s / w);
    Ok((mean(all), mean(act)))
}
