//! Which tasks each arm is evaluated on, and the check that no evaluation layout is one the
//! collections trained on.

use std::collections::BTreeSet;
use std::path::Path;

use anyhow::{bail, Result};
use sinkbench_sim::assets::SimAssets;
use sinkbench_tasks::sample::trial_seed;

use super::{Arm, ExperimentOptions};
use crate::dataset::read::Dataset;
use crate::runner::select_tasks;

/// The evaluation task globs of `arm`: a scaled model's are the scaled task's; a RAD-A
/// model's, the tasks of its axis (the paper scores RAD-A, "trained only on human video data
/// for the given axis", on that axis alone); every other model's, all of them.
pub fn eval_tasks(opts: &ExperimentOptions, arm: &Arm, assets: &SimAssets) -> Result<Vec<String>> {
    Ok(match (&opts.scaling, arm.scale, arm.axis) {
        (Some(s), Some(_), _) => s.eval_tasks.clone(),
        (_, _, Some(axis)) => {
            let ids: Vec<String> = select_tasks(&opts.suites, &opts.tasks, assets)?
                .into_iter()
                .filter(|t| t.axis == axis)
                .map(|t| t.id)
                .collect();
            if ids.is_empty() {
                bail!("no evaluation task of axis {axis} for {}", arm.name());
            }
            ids
        }
        _ => opts.tasks.clone(),
    })
}

/// Fails when an evaluation trial's seed is one the collections drew (a layout trained on).
pub fn check_layouts_distinct(
    opts: &ExperimentOptions,
    assets: &SimAssets,
    datasets: &[&Path],
) -> Result<()> {
    let mut collected = BTreeSet::new();
    for d in datasets {
        for e in Dataset::open(d)?.episodes {
            collected.insert(e.seed);
        }
    }
    let mut selections = vec![opts.tasks.clone()];
    selections.extend(opts.scaling.iter().map(|s| s.eval_tasks.clone()));
    let mut tasks = Vec::new();
    for globs in &selections {
        tasks.extend(select_tasks(&opts.suites, globs, assets)?);
    }
    for task in tasks {
        for k in 0..opts.trials {
            let s = trial_seed(opts.eval_seed, &task.id, task.version, k);
            if collected.contains(&s) {
                bail!(
                    "evaluation trial {k} of {} has the seed of a collected episode ({s}): choose another --eval-seed",
                    task.id
                );
            }
        }
    }
    Ok(())
}
