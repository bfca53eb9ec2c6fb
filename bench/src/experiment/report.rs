//! report.md: every evaluated arm's scores, agreement with the paper, paired comparisons,
//! reasoning, power, the scaling table and the stages' wall times.

use std::collections::{BTreeMap, BTreeSet};

use anyhow::Result;
use sinkbench_sim::assets::SimAssets;
use sinkbench_tasks::spec::Reference;

use super::stages::{finished, records, run_wall_s};
use super::{Arm, ExperimentOptions, Scaling};
use crate::results::arms::{self, ArmRuns};
use crate::results::rows::{read_rows, TrialRow};
use crate::results::scaling::{scaling_markdown, ScalingRun};
use crate::results::{agreement, plots, reasoning, summary};
use crate::runner::select_tasks;
use crate::train::Recipe;

/// report.md (and its plots) over every arm's evaluation; while some are still to run, an
/// interim one over those recorded as done (not one in flight, whose trials.csv is partial),
/// saying which are missing.
pub fn report(opts: &ExperimentOptions, assets: &SimAssets) -> Result<()> {
    let mut runs: Vec<(String, Vec<TrialRow>)> = Vec::new();
    let mut grouped: Vec<ArmRuns> = Vec::new();
    let mut missing = Vec::new();
    let arms = opts.arms();
    let done = finished(&opts.out)?;
    for arm in &arms {
        if !done.contains_key(&arm.eval_stage()) {
            missing.push(arm.name());
            continue;
        }
        let rows = read_rows(&opts.out.join("evals").join(arm.name()).join("trials.csv"))?;
        let group = arm.group();
        match grouped.iter_mut().find(|g| g.name == group) {
            Some(g) => g.seeds.push((arm.seed, rows.clone())),
            None => grouped.push(ArmRuns {
                name: group,
                seeds: vec![(arm.seed, rows.clone())],
            }),
        }
        runs.push((arm.name(), rows));
    }
    let tasks = select_tasks(&opts.suites, &opts.tasks, assets)?;
    let refs: BTreeMap<String, Reference> = tasks
        .iter()
        .filter_map(|t| t.reference.clone().map(|r| (t.id.clone(), r)))
        .collect();
    let keys: Vec<Option<String>> = runs
        .iter()
        .map(|(label, rows)| agreement::reference_key(label, rows, None))
        .collect();
    let mut md = String::from("# The RAD experiment in simulation\n\n");
    if !missing.is_empty() {
        md.push_str(&format!(
            "**Interim report**: {} of {} models evaluated; still to run: {}. Every section covers the evaluated ones only.\n\n",
            runs.len(),
            arms.len(),
            missing.join(", ")
        ));
    }
    md.push_str(&summary::markdown(&runs, &refs));
    md.push_str(&agreement::agreement_markdown(&runs, &keys, &refs));
    let owned = opts.comparisons();
    let pairs: Vec<(&str, &str)> = owned
        .iter()
        .map(|(b, a)| (b.as_str(), a.as_str()))
        .collect();
    md.push_str(&arms::comparisons_markdown(&grouped, &pairs));
    md.push_str(&reasoning::reasoning_markdown(&grouped));
    md.push_str(&reasoning::reasoning_comparisons_markdown(&grouped, &pairs));
    // Power and the plot take each arm's seeds pooled (their trials together): power's trial
    // counts are per arm over its seeds, and the plot, like the paper's figures, has one bar
    // per arm.
    let pooled = pooled(&grouped);
    md.push_str(&agreement::power_markdown_for(&pooled, &pairs));
    if let Some(s) = &opts.scaling {
        md.push_str(&scaling_section(opts, s, &runs, assets)?);
    }
    md.push_str("\n## Stages\n\nIn the order they ended; a regenerated dataset or model was made again, from the same seeds, on a machine that lacked it; a stage run by several processes (each resuming the last: a sitting's end, or a restart) counts them all, and says how many. A model trains while the one before it is evaluated: each stage's time beside another is in both their wall times.\n\n| stage | wall time (s) | beside another stage (s) | machine |\n|---|---|---|---|\n");
    let all = records(&opts.out)?;
    for r in &all {
        let again = if r.regenerated { " (regenerated)" } else { "" };
        let processes = match r.sittings {
            1 => String::new(),
            n => format!(" ({n} processes)"),
        };
        md.push_str(&format!(
            "| {}{again} | {:.0}{processes} | {:.0} | {} |\n",
            r.stage, r.wall_s, r.shared_s, r.machine
        ));
    }
    let (sum, wall) = run_wall_s(&all);
    md.push_str(&format!(
        "\nThe stages' wall times add up to {sum:.0} s; the run's wall time, with the time two stages ran at once counted once, is {wall:.0} s ({:.2} h), regenerated stages left out.\n",
        wall / 3600.0
    ));
    std::fs::write(opts.out.join("report.md"), md)?;
    plots::write_axis_plots(&opts.out, "report-axes", &pooled)?;
    Ok(())
}

/// Each arm's trials, its model seeds' together.
fn pooled(grouped: &[ArmRuns]) -> Vec<(String, Vec<TrialRow>)> {
    grouped
        .iter()
        .map(|g| {
            let rows = g
                .seeds
                .iter()
                .flat_map(|(_, r)| r.iter().cloned())
                .collect();
            (g.name.clone(), rows)
        })
        .collect()
}

/// The scaling table: `ecot-gt` and `rad` of the first seed at 1x (the main arms) and at each
/// factor, on the scaled task's evaluation tasks.
fn scaling_section(
    opts: &ExperimentOptions,
    s: &Scaling,
    runs: &[(String, Vec<TrialRow>)],
    assets: &SimAssets,
) -> Result<String> {
    let tasks: BTreeSet<String> = select_tasks(&opts.suites, &s.eval_tasks, assets)?
        .into_iter()
        .map(|t| t.id)
        .collect();
    let first = opts.seeds.first().copied().unwrap_or(0);
    let mut cells = Vec::new();
    for factor in std::iter::once(None).chain(s.factors.iter().copied().map(Some)) {
        for recipe in [Recipe::EcotGt, Recipe::Rad] {
            let arm = Arm {
                recipe,
                axis: None,
                seed: first,
                scale: factor,
            };
            if let Some((_, rows)) = runs.iter().find(|(n, _)| *n == arm.name()) {
                let f = factor.unwrap_or(1.0);
                cells.push(ScalingRun {
                    recipe: recipe.to_string(),
                    factor: f,
                    videos: s.episodes(opts.episodes_per_task, f) as usize * s.human_tasks.len(),
                    rows,
                });
            }
        }
    }
    Ok(scaling_markdown(&s.instruction, &tasks, &cells))
}
