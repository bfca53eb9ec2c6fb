//! `sinkbench eval`: every task's trials, in parallel on plain threads ([`crate::workers`]),
//! written as they finish.
//!
//! Work is the list of (task, trial) pairs in suite order; `--shard i/n` keeps every n-th from
//! i. Each finished trial is appended and flushed to trials.csv (its steps to steps.jsonl
//! first), so an interrupted run loses nothing; `--resume` skips what trials.csv holds, once it
//! has checked that those trials are this run's ([`crate::results::same_run`]). At the end
//! trials.csv is rewritten in work order, so its content does not depend on `--jobs`.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use anyhow::{bail, Context, Result};
use globset::{Glob, GlobSetBuilder};
use indicatif::ProgressStyle;
use sinkbench_sim::SimAssets;
use sinkbench_tasks::{load_task_sets, Task};

use crate::policy_spec::PolicySpec;
use crate::results::manifest::Manifest;
use crate::results::rows::{
    append_lines, append_rows, drop_partial_line, read_rows, write_rows, TrialRow,
};
use crate::results::{plots, summary, video};
use crate::trial::{run_trial, TrialConfig, TrialOutcome};

/// Options of one evaluation.
#[derive(Clone, Debug)]
pub struct EvalOptions {
    /// Suite files (or folders of them).
    pub suites: Vec<PathBuf>,
    /// Task id globs; empty for all.
    pub tasks: Vec<String>,
    /// Trials per task.
    pub trials: u32,
    /// Run seed.
    pub seed: u64,
    /// Parallel trials.
    pub jobs: usize,
    /// Output folder.
    pub out: PathBuf,
    /// Finish a run that stopped.
    pub resume: bool,
    /// This shard (i, n), 0-based.
    pub shard: Option<(u32, u32)>,
    /// Per-trial settings.
    pub trial: TrialConfig,
    /// The command line, for the manifest.
    pub args: Vec<String>,
}

/// What a run did.
#[derive(Debug)]
pub struct EvalReport {
    /// All rows now in trials.csv, in work order.
    pub rows: Vec<TrialRow>,
    /// Trials run by this invocation.
    pub ran: usize,
    /// Trials skipped because they were done.
    pub skipped: usize,
    /// Trials that failed (policy or simulation error), in all rows.
    pub failed: usize,
}

/// Loads the suites and keeps the tasks whose id matches one of `globs` (all when empty).
pub fn select_tasks(suites: &[PathBuf], globs: &[String], assets: &SimAssets) -> Result<Vec<Task>> {
    let mut tasks: Vec<Task> = load_task_sets(suites, assets)?;
    if !globs.is_empty() {
        let mut b = GlobSetBuilder::new();
        for g in globs {
            b.add(Glob::new(g).with_context(|| format!("bad --task pattern `{g}`"))?);
        }
        let set = b.build()?;
        tasks.retain(|t| set.is_match(&t.id));
        if tasks.is_empty() {
            bail!(
                "no task matches {}\nhint: `sinkbench tasks ls` lists the task ids",
                globs.join(", ")
            );
        }
    }
    Ok(tasks)
}

/// The (task index, trial) pairs of a run, in order, for one shard.
pub fn work(tasks: &[Task], trials: u32, shard: Option<(u32, u32)>) -> Vec<(usize, u32)> {
    let all = (0..tasks.len()).flat_map(|t| (0..trials).map(move |k| (t, k)));
    all.enumerate()
        .filter(|(i, _)| shard.map(|(s, n)| *i as u32 % n == s).unwrap_or(true))
        .map(|(_, w)| w)
        .collect()
}

/// Sorts rows as the work list runs: by task in suite order, then by trial.
pub fn sort_in_work_order(rows: &mut [TrialRow], tasks: &[Task]) {
    rows.sort_by_key(|r| {
        (
            tasks
                .iter()
                .position(|t| t.id == r.task)
                .unwrap_or(usize::MAX),
            r.trial,
        )
    });
}

/// A row from a trial's outcome.
pub fn row_of(task: &Task, spec: &PolicySpec, o: &TrialOutcome) -> TrialRow {
    let id = spec.id();
    let r = o.reasoning.as_ref();
    TrialRow {
        suite: task.suite.clone(),
        axis: task.axis.as_str().into(),
        split: task.split.as_str().into(),
        task: task.id.clone(),
        task_version: task.version,
        trial: o.trial,
        seed: o.seed,
        policy: id.name,
        checkpoint: id.checkpoint.unwrap_or_default(),
        score: o.score.score,
        success: o.score.success,
        stage_reached: o.score.stage_reached.clone().unwrap_or_default(),
        steps: o.steps,
        termination: o.termination.reason(),
        parse_rate: r.map(|r| round(r.parse_rate)),
        gripper_error_px: r.and_then(|r| r.gripper_error_px).map(round),
        box_precision: r.and_then(|r| r.box_precision).map(round),
        box_recall: r.and_then(|r| r.box_recall).map(round),
        move_agreement: r.and_then(|r| r.move_agreement).map(round),
        subtask_agreement: r.and_then(|r| r.subtask_agreement).map(round),
        wall_s: round(o.timings.wall),
        policy_s: round(o.timings.policy),
        sim_s: round(o.timings.sim),
        render_s: round(o.timings.render),
        score_s: round(o.timings.score),
    }
}

fn round(v: f64) -> f64 {
    (v * 1e4).round() / 1e4
}

/// Runs (or resumes) an evaluation.
pub fn evaluate(opts: &EvalOptions, spec: &PolicySpec, assets: &SimAssets) -> Result<EvalReport> {
    let tasks = select_tasks(&opts.suites, &opts.tasks, assets)?;
    let items = work(&tasks, opts.trials, opts.shard);
    std::fs::create_dir_all(&opts.out)
        .with_context(|| format!("creating {}", opts.out.display()))?;
    let _lock = crate::folder_lock::FolderLock::acquire(&opts.out, "eval")?;
    let csv_path = opts.out.join("trials.csv");
    let steps_path = opts.out.join("steps.jsonl");
    if opts.resume {
        drop_partial_line(&csv_path)?;
        drop_partial_line(&steps_path)?;
    }
    let existing = read_rows(&csv_path)?;
    if !existing.is_empty() && !opts.resume {
        bail!(
            "{} already holds {} trials\nhint: add --resume to finish that run, or choose another --out",
            opts.out.display(),
            existing.len()
        );
    }
    let id = spec.id();
    crate::results::same_run::check(&existing, &tasks, opts, &id)?;
    let done: BTreeSet<(String, u32)> = existing.iter().map(|r| r.key()).collect();
    drop_unfinished_steps(&steps_path, &done)?;
    let todo: Vec<(usize, u32)> = items
        .iter()
        .copied()
        .filter(|(t, k)| !done.contains(&(tasks[*t].id.clone(), *k)))
        .collect();
    let skipped = items.len() - todo.len();

    let mut manifest = Manifest::start(opts, &tasks, &id);
    manifest.write(&opts.out)?;

    let bar = crate::progress::bar(items.len() as u64);
    bar.set_style(
        ProgressStyle::with_template(
            "{bar:30} {pos}/{len} trials  {msg}  [{elapsed_precise} < {eta_precise}]",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    bar.set_position(skipped as u64);
    let tally = Mutex::new((
        existing.iter().map(|r| r.score).sum::<f64>(),
        existing.len(),
    ));
    let writer = Mutex::new(());
    let adapter: Mutex<Option<String>> = Mutex::new(None);
    // Plain threads, not a rayon pool: a trial blocks on the batcher (crate::workers).
    let results: Vec<Result<()>> =
        crate::workers::run_on_threads(&todo, opts.jobs.max(1), |&(t, k)| -> Result<()> {
            let task = &tasks[t];
            let mut policy = spec.build();
            let outcome = run_trial(task, assets, &opts.trial, opts.seed, k, policy.as_mut());
            let (row, lines) = match &outcome {
                Ok(o) => {
                    if let (Some(a), Ok(mut slot)) = (&o.adapter, adapter.lock()) {
                        slot.get_or_insert_with(|| a.clone());
                    }
                    let lines = o
                        .records
                        .iter()
                        .map(|r| {
                            serde_json::json!({"task": task.id, "trial": k, "record": r})
                                .to_string()
                        })
                        .collect::<Vec<_>>();
                    (row_of(task, spec, o), lines)
                }
                Err(e) => (
                    failed_row(task, spec, opts.seed, k, &format!("{e:#}")),
                    Vec::new(),
                ),
            };
            if let Ok(o) = &outcome {
                if opts.trial.keep_images {
                    save_images(&opts.out, &task.id, k, &o.records)?;
                }
                if opts.trial.videos {
                    video::write_trial_gif(&opts.out, &task.id, k, &o.records)?;
                }
            }
            let _guard = writer
                .lock()
                .map_err(|_| anyhow::anyhow!("writer poisoned"))?;
            if opts.trial.keep_steps {
                append_lines(&steps_path, &lines)?;
            }
            append_rows(&csv_path, std::slice::from_ref(&row))?;
            if let Ok(mut t) = tally.lock() {
                t.0 += row.score;
                t.1 += 1;
                bar.set_message(format!("mean score {:.2}", t.0 / t.1 as f64));
            }
            bar.inc(1);
            Ok(())
        });
    bar.finish_and_clear();
    for r in results {
        r?;
    }

    // Rewrite in work order: the file's content is then independent of --jobs.
    let mut rows = read_rows(&csv_path)?;
    sort_in_work_order(&mut rows, &tasks);
    rows.dedup_by_key(|r| r.key());
    write_rows(&csv_path, &rows)?;
    summary::write(&opts.out, &rows, &tasks)?;
    if !rows.is_empty() {
        let label = rows[0].policy.clone();
        plots::write_axis_plots(&opts.out, "axes", &[(label, rows.clone())])?;
    }
    manifest.adapter = adapter.into_inner().unwrap_or(None);
    manifest.finish(&rows);
    manifest.write(&opts.out)?;
    let failed = rows.iter().filter(|r| r.failed()).count();
    Ok(EvalReport {
        ran: todo.len(),
        skipped,
        failed,
        rows,
    })
}

fn failed_row(task: &Task, spec: &PolicySpec, seed: u64, trial: u32, msg: &str) -> TrialRow {
    let o = TrialOutcome {
        trial,
        seed: sinkbench_tasks::trial_seed(seed, &task.id, task.version, trial),
        instruction: String::new(),
        score: sinkbench_tasks::TrialScore {
            score: 0.0,
            success: false,
            stage_reached: None,
            stages: Vec::new(),
        },
        steps: 0,
        termination: crate::trial::Termination::SimError(msg.to_string()),
        timings: Default::default(),
        reasoning: None,
        records: Vec::new(),
        adapter: None,
    };
    row_of(task, spec, &o)
}

/// Writes a trial's policy images as `images/TASK/trialK/stepS.png` (256x256 RGB).
fn save_images(
    out: &Path,
    task: &str,
    trial: u32,
    records: &[crate::trial::StepRecord],
) -> Result<()> {
    let dir = out
        .join("images")
        .join(task)
        .join(format!("trial{trial:03}"));
    std::fs::create_dir_all(&dir)?;
    for r in records {
        if let Some(rgb) = &r.image {
            let img = image::RgbImage::from_raw(256, 256, rgb.clone())
                .context("a kept image is not 256x256 RGB")?;
            img.save(dir.join(format!("step{:03}.png", r.step)))?;
        }
    }
    Ok(())
}

/// Keeps only the steps.jsonl lines of trials that trials.csv holds (a trial killed after its
/// steps but before its row is run again).
fn drop_unfinished_steps(path: &Path, done: &BTreeSet<(String, u32)>) -> Result<()> {
    if !path.exists() {
        return Ok(());
    }
    let text = std::fs::read_to_string(path)?;
    let keep: Vec<&str> = text
        .lines()
        .filter(|l| {
            serde_json::from_str::<serde_json::Value>(l)
                .ok()
                .and_then(|v| Some((v["task"].as_str()?.to_string(), v["trial"].as_u64()? as u32)))
                .map(|k| done.contains(&k))
                .unwrap_or(false)
        })
        .collect();
    let tmp = path.with_extension("jsonl.tmp");
    std::fs::write(
        &tmp,
        keep.iter().map(|l| format!("{l}\n")).collect::<String>(),
    )?;
    std::fs::rename(&tmp, path)?;
    Ok(())
}
