//! The last saved step of a run, `train/ckpt/`: the weights, the optimizer's moments and the
//! step, written to `train/next/` and renamed into place (the previous one kept in
//! `train/old/` between the two renames), so that a kill at any moment leaves a whole one; and
//! the checkpoint evaluation loads, `model.safetensors`, a copy of its weights.

use std::path::Path;

use anyhow::Result;
use candle_core::Device;

use super::optim::AdamW;
use super::params::{save_tensors, Params};

/// The saved step's number.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
struct SavedState {
    step: usize,
}

/// Loads the last saved step of `out` into `params` and `opt` and returns it; `None` (nothing
/// loaded) on a folder with no saved step.
pub fn resume(
    out: &Path,
    params: &Params,
    opt: &mut AdamW,
    device: &Device,
) -> Result<Option<usize>> {
    let train = out.join("train");
    let ckpt = train.join("ckpt");
    if !ckpt.join("state.json").exists() && train.join("old/state.json").exists() {
        // A kill between the two renames of a save: the previous step is whole.
        std::fs::rename(train.join("old"), &ckpt)?;
    }
    if !ckpt.join("state.json").exists() {
        return Ok(None);
    }
    let state: SavedState =
        serde_json::from_str(&std::fs::read_to_string(ckpt.join("state.json"))?)?;
    params.load(&ckpt.join("model.safetensors"), device)?;
    let moments = candle_core::safetensors::load(ckpt.join("optimizer.safetensors"), device)?;
    opt.restore(&moments.into_iter().collect(), state.step)?;
    Ok(Some(state.step))
}

/// Saves step `step`: the weights and the optimizer, whole or not at all, then the
/// checkpoint's weights.
pub fn save(out: &Path, params: &Params, opt: &AdamW, step: usize) -> Result<()> {
    let train = out.join("train");
    let next = train.join("next");
    if next.exists() {
        std::fs::remove_dir_all(&next)?;
    }
    std::fs::create_dir_all(&next)?;
    params.save(&next.join("model.safetensors"))?;
    save_tensors(&opt.state(), &next.join("optimizer.safetensors"))?;
    std::fs::write(
        next.join("state.json"),
        serde_json::to_string(&SavedState { step })?,
    )?;
    let ckpt = train.join("ckpt");
    let old = train.join("old");
    if old.exists() {
        std::fs::remove_dir_all(&old)?;
    }
    if ckpt.exists() {
        std::fs::rename(&ckpt, &old)?;
    }
    std::fs::rename(&next, &ckpt)?;
    if old.exists() {
        std::fs::remove_dir_all(&old)?;
    }
    // The checkpoint evaluation loads: a copy of the saved weights, renamed into place.
    let tmp = out.join("model.safetensors.tmp");
    std::fs::copy(ckpt.join("model.safetensors"), &tmp)?;
    std::fs::rename(&tmp, out.join("model.safetensors"))?;
    Ok(())
}
