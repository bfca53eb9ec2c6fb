//! What a run is asked, checked before anything is read: the option combinations a recipe
//! refuses, and, on a folder that already holds a run, that the options are that run's (a
//! resumed run must be the run that stopped).

use std::path::Path;

use anyhow::{bail, Context, Result};
use sinkbench_policies::ecot::Tag;

use super::{init_from, Recipe, TrainOptions};

/// Refuses options that do not make a run, each with what to change.
pub fn check(opts: &TrainOptions) -> Result<()> {
    let r = opts.recipe;
    if r.uses_human() && opts.human.is_none() {
        bail!("recipe {r} trains on human videos: pass --human DATASET");
    }
    if !r.uses_human() && opts.human.is_some() {
        bail!(
            "recipe {r} does not use human videos: drop --human (ecot-gt, rad and rad-a use them)"
        );
    }
    if !opts.human_caps.is_empty() && !r.uses_human() {
        bail!("--human-episodes caps human videos, which recipe {r} does not use");
    }
    match (r, opts.axis) {
        (Recipe::RadA, None) => {
            bail!("recipe rad-a needs --axis compositional|new_object|new_scene")
        }
        (Recipe::RadA, Some(_)) | (_, None) => {}
        (_, Some(_)) => bail!("--axis is for recipe rad-a only"),
    }
    if opts.batch == 0 || opts.steps == 0 || opts.eval_every == 0 || opts.save_every == 0 {
        bail!("--batch, --steps, --eval-every and --save-every must be at least 1");
    }
    if opts.batch_parts == 0 || opts.batch_parts > opts.batch {
        bail!(
            "--batch-parts must be from 1 to --batch ({}): each slice holds at least one frame",
            opts.batch
        );
    }
    if let Some(init) = &opts.init {
        init_from::check_weights(init)?;
    }
    if !(0.0..=1.0).contains(&opts.phase_balance) {
        bail!("--phase-balance must be in [0, 1] (0: frames uniformly, 1: phases uniformly)");
    }
    if !(opts.action_weight.is_finite() && opts.action_weight > 0.0) {
        bail!(
            "--action-weight must be a positive number (1: the action tokens weigh as the chain's)"
        );
    }
    if !(0.0..1.0).contains(&opts.human_fraction) {
        bail!("--human-fraction must be in [0, 1)");
    }
    let tags = opts.chain_tags()?;
    if !tags.is_full() {
        let has = |t: Tag| tags.tags().contains(&t);
        if r == Recipe::Openvla {
            bail!("recipe openvla trains on no chain: drop --chain");
        }
        if r == Recipe::EcotGt && !has(Tag::GripperPosition) {
            bail!("recipe ecot-gt supervises the human videos' GRIPPER POSITION: --chain must keep `gripper`");
        }
        if opts.phase_balance > 0.0 && !has(Tag::Subtask) {
            bail!("--phase-balance draws frames by their SUBTASK: --chain must keep `subtask`");
        }
    }
    Ok(())
}

/// Records `opts` in `out/train/options.json`; when the folder already holds a run, refuses
/// other options, naming each that differs.
pub fn same_options(out: &Path, opts: &TrainOptions) -> Result<()> {
    let path = out.join("train/options.json");
    if path.exists() {
        let before: TrainOptions = serde_json::from_str(&std::fs::read_to_string(&path)?)
            .with_context(|| format!("reading {}", path.display()))?;
        if &before != opts {
            bail!(
                "{} was trained with other options:\n{}\nhint: pass the same options to resume, or another --out",
                out.display(),
                differences(&before, opts)
            );
        }
    }
    std::fs::write(&path, serde_json::to_string_pretty(opts)?)
        .with_context(|| format!("writing {}", path.display()))
}

/// The options that differ, one per line.
fn differences(a: &TrainOptions, b: &TrainOptions) -> String {
    let (a, b) = (
        serde_json::to_value(a).unwrap_or_default(),
        serde_json::to_value(b).unwrap_or_default(),
    );
    let (Some(a), Some(b)) = (a.as_object(), b.as_object()) else {
        return String::new();
    };
    a.iter()
        .filter(|(k, v)| b.get(*k) != Some(v))
        .map(|(k, v)| {
            format!(
                "  {k}: was {v}, now {}",
                b.get(k).cloned().unwrap_or_default()
            )
        })
        .collect::<Vec<_>>()
        .join("\n")
}
