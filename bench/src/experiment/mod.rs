//! `sinkbench experiment rad`: the RAD paper's experiment from nothing, stage by stage. Collect
//! the robot and human-hand datasets, train every arm (`ecot`, `ecot-gt`, `rad` on several
//! seeds; `openvla` and one `rad-a` per axis on the first), evaluate each on the evaluation
//! suites with the same trial seeds (paired; a `rad-a` model on its axis's tasks, a scaled one
//! on the scaled task's), and write the report.
//!
//! Every stage resumes (collect, train and eval each do), and a finished stage is recorded in
//! `OUT/stages.jsonl` with its wall time, so a later sitting, on this machine or another,
//! redoes only what is missing. Datasets and checkpoints go under `--data` and
//! `--checkpoints`; the small outputs (each evaluation's trials.csv and summaries, the report,
//! the plots, each model's loss curves under `OUT/train/`) under `OUT`, to be committed as
//! they finish. On a fresh machine, with OUT committed and `--data`, `--checkpoints` empty, a
//! dataset or a model that is recorded as done is regenerated (bit for bit, from its seeds)
//! only where an evaluation still to run needs it, and the regeneration is recorded as such.
//! A folder holds one run: `OUT/plan.json` ([`crate::experiment_plan`]) records its options,
//! and a command asking for another plan stops before it runs anything.
//!
//! Unless [`ExperimentOptions::overlap`] is off, each model trains while the one before it is
//! evaluated, on a thread of its own: training leaves part of the cores idle (its elementwise
//! ops run on one thread) and an evaluation fills them. No result depends on it (a model's
//! weights and a trial's steps do not depend on what else runs), and each stage's record says
//! how long another ran beside it ([`crate::stage_clock::Lanes`]), so the run's wall time is
//! still read off stages.jsonl ([`run_wall_s`]).

use std::collections::BTreeMap;
use std::path::Path;

use anyhow::{bail, Context, Result};
use candle_core::Device;
use sinkbench_sim::assets::SimAssets;

use crate::collect::{collect, CollectOptions};
use crate::policy_spec::{ModelSettings, PolicySpec};
use crate::runner::{evaluate, EvalOptions};
use crate::stage_clock::Lanes;
use crate::train::data::EpisodeCap;
use crate::train::{train, TrainOptions};
use crate::trial::{EmbodimentKind, TrialConfig};
use stages::{finished, regenerable, stage};

mod layouts;
mod options;
mod report;
mod stages;

pub use layouts::{check_layouts_distinct, eval_tasks};
pub use options::{Arm, ExperimentOptions, Scaling};
pub use report::report;
pub use stages::{records, run_wall_s, StageRecord};

/// Runs the whole experiment (what is not done yet).
pub fn run(opts: &ExperimentOptions, assets: &SimAssets, progress: bool) -> Result<()> {
    crate::experiment_plan::check_or_record(opts)?;
    let robot = opts.data.join("robot");
    let hand = opts.data.join("hand");
    let done = finished(&opts.out)?;
    let arms = opts.arms();
    // An arm whose evaluation is still to run needs its model, and so the data.
    let pending = |a: &Arm| !done.contains_key(&a.eval_stage());
    let any_pending = arms.iter().any(pending);
    let lanes = Lanes::default();
    for (name, embodiment, suite, tasks, seed, dir) in [
        (
            "data/robot",
            EmbodimentKind::Robot,
            &opts.robot_suite,
            &opts.collect_tasks.0,
            opts.collect_seeds.0,
            &robot,
        ),
        (
            "data/hand",
            EmbodimentKind::Hand,
            &opts.human_suite,
            &opts.collect_tasks.1,
            opts.collect_seeds.1,
            &hand,
        ),
    ] {
        let task_episodes = match (&opts.scaling, embodiment) {
            (Some(s), EmbodimentKind::Hand) => s
                .human_tasks
                .iter()
                .map(|t| (t.clone(), s.collected(opts.episodes_per_task)))
                .collect(),
            _ => BTreeMap::new(),
        };
        regenerable(
            &opts.out,
            name,
            dir.exists(),
            any_pending,
            &lanes,
            progress,
            || {
                let c = CollectOptions {
                    suites: vec![suite.clone()],
                    tasks: tasks.clone(),
                    embodiment,
                    episodes_per_task: opts.episodes_per_task,
                    max_attempts: 2 * opts.episodes_per_task + 2,
                    seed,
                    track_noise_px: 2.0,
                    track_noise_m: 0.003,
                    grip_rise: 0.0,
                    action_noise: 0.0,
                    deliberate_miss: 0.0,
                    misaim: 0.0,
                    task_episodes,
                };
                let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
                let s = collect(&c, assets, opts.jobs.min(cores), None, dir)?;
                if !s.complete {
                    bail!("{}: the collection did not finish", dir.display());
                }
                Ok(())
            },
        )?;
    }
    if any_pending {
        check_layouts_distinct(opts, assets, &[&robot, &hand])?;
    }
    let device = crate::policy_spec::model_device(&opts.device)?;
    let evaluate_arm = |arm: &Arm| -> Result<()> {
        let ckpt = opts.checkpoints.join(arm.name());
        let evaluated = stage(&opts.out, &arm.eval_stage(), &lanes, progress, || {
            eval_arm(opts, arm, &ckpt, assets)
        })?;
        // An interim report over the arms evaluated so far, committed with each evaluation.
        if evaluated {
            report(opts, assets)?;
        }
        Ok(())
    };
    std::thread::scope(|scope| -> Result<()> {
        // The evaluation running beside this thread's training, when overlapping.
        let mut evaluating = None;
        for arm in &arms {
            let ckpt = opts.checkpoints.join(arm.name());
            regenerable(
                &opts.out,
                &format!("train/{}", arm.name()),
                ckpt.join("model.safetensors").exists(),
                pending(arm),
                &lanes,
                progress,
                || train_arm(opts, arm, &robot, &hand, &ckpt, &device, progress),
            )?;
            keep_curves(&ckpt, &opts.out.join("train").join(arm.name()))?;
            if let Some(last) = evaluating.take() {
                joined(last)?;
            }
            if opts.overlap {
                let evaluate_arm = &evaluate_arm;
                evaluating = Some(scope.spawn(move || evaluate_arm(arm)));
            } else {
                evaluate_arm(arm)?;
            }
        }
        if let Some(last) = evaluating.take() {
            joined(last)?;
        }
        Ok(())
    })?;
    stage(&opts.out, "report", &lanes, progress, || {
        report(opts, assets)
    })?;
    Ok(())
}

/// The result of a stage's thread; its panic, if it panicked, goes on here.
fn joined(h: std::thread::ScopedJoinHandle<'_, Result<()>>) -> Result<()> {
    match h.join() {
        Ok(r) => r,
        Err(panic) => std::panic::resume_unwind(panic),
    }
}

/// Copies a trained model's loss curves and options (small files) from its checkpoint,
/// when this machine has it, into `dir` under OUT, to be committed with the evaluations.
fn keep_curves(ckpt: &Path, dir: &Path) -> Result<()> {
    for name in ["loss.csv", "loss.png", "options.json"] {
        let from = ckpt.join("train").join(name);
        if from.exists() {
            std::fs::create_dir_all(dir)?;
            std::fs::copy(&from, dir.join(name))
                .with_context(|| format!("copying {}", from.display()))?;
        }
    }
    Ok(())
}

fn train_arm(
    opts: &ExperimentOptions,
    arm: &Arm,
    robot: &Path,
    hand: &Path,
    ckpt: &Path,
    device: &Device,
    progress: bool,
) -> Result<()> {
    let mut t = TrainOptions::new(arm.recipe, robot.to_path_buf(), opts.size);
    if arm.recipe.uses_human() {
        t.human = Some(hand.to_path_buf());
    }
    t.axis = arm.axis;
    t.seed = arm.seed;
    if let (Some(s), true) = (&opts.scaling, arm.recipe.uses_human()) {
        let n = s.episodes(opts.episodes_per_task, arm.scale.unwrap_or(1.0)) as usize;
        t.human_caps = s
            .human_tasks
            .iter()
            .map(|task| EpisodeCap {
                task: task.clone(),
                episodes: n,
            })
            .collect();
    }
    // Every arm trains on the recipe that scored best on the training tasks
    // (docs/training.md): robot frames that do nothing left out, the gripper's opening in
    // the prompt.
    t.drop_noops = true;
    t.gripper_in_prompt = true;
    if arm.recipe.reasons() {
        t.chain = opts.chain.clone();
    }
    t.steps = opts.steps;
    t.batch = opts.batch;
    t.eval_every = (opts.steps / 9).max(1);
    t.save_every = (opts.steps / 9).max(1);
    train(&t, ckpt, device, progress, None)?;
    Ok(())
}

fn eval_arm(opts: &ExperimentOptions, arm: &Arm, ckpt: &Path, assets: &SimAssets) -> Result<()> {
    let model = ModelSettings {
        device: opts.device.clone(),
        vla: sinkbench_policies::prismatic::VlaOptions {
            freeze_every: if arm.recipe.reasons() {
                opts.freeze_every
            } else {
                None
            },
            max_new_tokens: opts.max_new_tokens,
            ..Default::default()
        },
        batch: opts.jobs,
        ..Default::default()
    };
    let spec = PolicySpec::with_model(
        arm.recipe.policy(),
        Some(&ckpt.to_path_buf()),
        &[],
        30.0,
        &model,
    )?;
    let e = EvalOptions {
        suites: opts.suites.clone(),
        tasks: eval_tasks(opts, arm, assets)?,
        trials: opts.trials,
        seed: opts.eval_seed,
        jobs: opts.jobs,
        out: opts.out.join("evals").join(arm.name()),
        resume: true,
        shard: None,
        trial: TrialConfig {
            keep_steps: false,
            ..TrialConfig::default()
        },
        args: crate::results::manifest::command_line(),
    };
    evaluate(&e, &spec, assets)?;
    Ok(())
}
