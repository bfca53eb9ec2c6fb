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

use std::collections::{BTreeMap, BTreeSet};
use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use candle_core::Device;
use sinkbench_sim::assets::SimAssets;
use sinkbench_tasks::sample::trial_seed;
use sinkbench_tasks::spec::{Axis, Reference};

use crate::collect::{collect, CollectOptions};
use crate::dataset::read::Dataset;
use crate::policy_spec::{ModelSettings, PolicySpec};
use crate::results::arms::{self, ArmRuns};
use crate::results::rows::{read_rows, TrialRow};
use crate::results::scaling::{scaling_markdown, ScalingRun};
use crate::results::{agreement, plots, reasoning, summary};
use crate::runner::{evaluate, select_tasks, EvalOptions};
use crate::stage_clock::{Carried, Lanes, StageClock};
use crate::train::data::EpisodeCap;
use crate::train::{train, ModelSize, Recipe, TrainOptions};
use crate::trial::{EmbodimentKind, TrialConfig};

/// What the experiment runs.
#[derive(Clone, Debug)]
pub struct ExperimentOptions {
    /// Small outputs: stages.jsonl, evals/, report.md, plots.
    pub out: PathBuf,
    /// Where the datasets go.
    pub data: PathBuf,
    /// Where the checkpoints go.
    pub checkpoints: PathBuf,
    /// The robot training suite and the human-video suite.
    pub robot_suite: PathBuf,
    /// The human-video suite.
    pub human_suite: PathBuf,
    /// Task globs of the two collection suites (empty: all).
    pub collect_tasks: (Vec<String>, Vec<String>),
    /// Episodes per task of each dataset.
    pub episodes_per_task: u32,
    /// Collection seeds (robot, hand).
    pub collect_seeds: (u64, u64),
    /// Model size.
    pub size: ModelSize,
    /// Training steps and batch.
    pub steps: usize,
    /// Frames per batch.
    pub batch: usize,
    /// Model seeds of the main arms (ecot, ecot-gt, rad); openvla and rad-a use the first.
    pub seeds: Vec<u64>,
    /// Evaluation suites.
    pub suites: Vec<PathBuf>,
    /// Task globs of the evaluation suites (empty: all).
    pub tasks: Vec<String>,
    /// Trials per task per model.
    pub trials: u32,
    /// The evaluation run seed (every arm's trials use it: paired).
    pub eval_seed: u64,
    /// ECoT's reasoning freezing at evaluation.
    pub freeze_every: Option<u32>,
    /// A cap on generated tokens at evaluation (None: the preset's).
    pub max_new_tokens: Option<usize>,
    /// The axes that get a RAD-A model.
    pub rad_a_axes: Vec<Axis>,
    /// Parallel trials.
    pub jobs: usize,
    /// Training and evaluation device.
    pub device: String,
    /// The data-scaling study (the paper's Table II), when run.
    pub scaling: Option<Scaling>,
    /// The reasoning arms' chain, when shorter than ECoT's eight tags (`train --chain`):
    /// fewer tokens to train and to generate at every step.
    pub chain: Option<Vec<String>>,
    /// Train each model while the one before it is evaluated (two stages at once); off, one
    /// stage at a time. The results are the same.
    pub overlap: bool,
}

/// The data-scaling study: `ecot-gt` and `rad` (first seed) trained again with more human
/// videos of one task, scored on that task's evaluation tasks. The hand collection gets the
/// largest factor's episodes of the scaled human tasks; every other model trains on the
/// first `episodes_per_task` of them (1x), as if the collection had stopped there.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Scaling {
    /// The instruction, for the report (`pick up the tape`).
    pub instruction: String,
    /// The human-suite tasks whose videos are scaled.
    pub human_tasks: Vec<String>,
    /// The evaluation task globs the scaled models are scored on.
    pub eval_tasks: Vec<String>,
    /// Factors over 1x (the main arms), each a model per recipe: 2.5 and 6.
    pub factors: Vec<f64>,
}

impl Scaling {
    /// The paper's: "pick up the tape" at 1x, 2.5x and 6x.
    pub fn tape() -> Self {
        Scaling {
            instruction: "pick up the tape".into(),
            human_tasks: vec![
                "human_pick_up_tape".into(),
                "human_pick_up_tape_new_scene".into(),
            ],
            eval_tasks: vec!["pick_up_tape*".into()],
            factors: vec![2.5, 6.0],
        }
    }

    /// Episodes of each scaled task at `factor` (1x: `per_task`).
    pub fn episodes(&self, per_task: u32, factor: f64) -> u32 {
        (factor * f64::from(per_task)).round() as u32
    }

    /// Episodes of each scaled task the hand collection keeps: the largest factor's.
    pub fn collected(&self, per_task: u32) -> u32 {
        let top = self.factors.iter().copied().fold(1.0, f64::max);
        self.episodes(per_task, top)
    }
}

/// One trained model of the experiment.
#[derive(Clone, Debug, PartialEq)]
pub struct Arm {
    /// The recipe.
    pub recipe: Recipe,
    /// RAD-A's axis.
    pub axis: Option<Axis>,
    /// Model seed.
    pub seed: u64,
    /// A scaled model of the data-scaling study: its factor over 1x.
    pub scale: Option<f64>,
}

impl Arm {
    /// Its folder name: `ecot-s0`, `rad-a-new_object-s0`, `rad-x2.5-s0`.
    pub fn name(&self) -> String {
        format!("{}-s{}", self.group(), self.seed)
    }

    /// Its evaluation's stage in stages.jsonl: `eval/ecot-s0`.
    pub fn eval_stage(&self) -> String {
        format!("eval/{}", self.name())
    }

    /// The arm its seeds pool into: `ecot`, `rad-a-new_object`, `rad-x2.5`.
    pub fn group(&self) -> String {
        match (&self.axis, self.scale) {
            (Some(a), _) => format!("{}-{a}", self.recipe),
            (None, Some(f)) => format!("{}-x{f}", self.recipe),
            (None, None) => self.recipe.to_string(),
        }
    }
}

/// The report's fixed paired comparisons, (B, A): B against A.
pub const MAIN_COMPARISONS: &[(&str, &str)] = &[
    ("rad", "ecot"),
    ("rad", "ecot-gt"),
    ("ecot-gt", "ecot"),
    ("ecot", "openvla"),
];

impl ExperimentOptions {
    /// The report's paired comparisons, (B, A): B against A. The main arms'
    /// ([`MAIN_COMPARISONS`]); each RAD-A against RAD on its axis's trials (the paper's
    /// question: do one axis's videos alone do as well?); and for each scaling factor, each
    /// scaled model against its recipe at 1x and RAD against ECoT-GT at that factor, on the
    /// scaled task's trials (does more video help, and which recipe uses it better?).
    pub fn comparisons(&self) -> Vec<(String, String)> {
        let mut out: Vec<(String, String)> = MAIN_COMPARISONS
            .iter()
            .map(|(b, a)| (b.to_string(), a.to_string()))
            .collect();
        let arm = |recipe, axis, scale| Arm {
            recipe,
            axis,
            seed: 0,
            scale,
        };
        let rad = arm(Recipe::Rad, None, None).group();
        for &axis in &self.rad_a_axes {
            out.push((arm(Recipe::RadA, Some(axis), None).group(), rad.clone()));
        }
        for &f in self.scaling.iter().flat_map(|s| &s.factors) {
            let gt = arm(Recipe::EcotGt, None, Some(f)).group();
            let scaled_rad = arm(Recipe::Rad, None, Some(f)).group();
            out.push((gt.clone(), arm(Recipe::EcotGt, None, None).group()));
            out.push((scaled_rad.clone(), rad.clone()));
            out.push((scaled_rad, gt));
        }
        out
    }

    /// The arms, in the order they are trained.
    pub fn arms(&self) -> Vec<Arm> {
        let mut arms = Vec::new();
        for &seed in &self.seeds {
            for recipe in [Recipe::Ecot, Recipe::EcotGt, Recipe::Rad] {
                arms.push(Arm {
                    recipe,
                    axis: None,
                    seed,
                    scale: None,
                });
            }
        }
        let first = self.seeds.first().copied().unwrap_or(0);
        arms.push(Arm {
            recipe: Recipe::Openvla,
            axis: None,
            seed: first,
            scale: None,
        });
        for &axis in &self.rad_a_axes {
            arms.push(Arm {
                recipe: Recipe::RadA,
                axis: Some(axis),
                seed: first,
                scale: None,
            });
        }
        for &f in self.scaling.iter().flat_map(|s| &s.factors) {
            for recipe in [Recipe::EcotGt, Recipe::Rad] {
                arms.push(Arm {
                    recipe,
                    axis: None,
                    seed: first,
                    scale: Some(f),
                });
            }
        }
        arms
    }
}

/// One line of stages.jsonl.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct StageRecord {
    /// `data/robot`, `train/ecot-s0`, `eval/ecot-s0`, `report`.
    pub stage: String,
    /// Wall seconds, over every sitting that ran it (see [`crate::stage_clock`]).
    pub wall_s: f64,
    /// How many processes ran it: more than one when a sitting ended within it and the next
    /// resumed it.
    #[serde(default = "one", skip_serializing_if = "is_one")]
    pub sittings: u32,
    /// Where it ran.
    pub machine: String,
    /// A dataset or a model made again on a machine that lacked it (same seeds, same bytes);
    /// the stage's first record keeps its cost.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub regenerated: bool,
    /// Of `wall_s`, the seconds another stage ran beside it (the next model's training beside
    /// this evaluation, or the other way round).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub shared_s: f64,
}

fn is_zero(x: &f64) -> bool {
    *x == 0.0
}

/// The wall seconds of the stages in `records`, and of the run they make: their sum less the
/// time two ran at once, counted once (at most two run at once, and each such second is in
/// both their records). Regenerated stages are left out: they are a fresh machine's extra
/// work, not the run's.
pub fn run_wall_s(records: &[StageRecord]) -> (f64, f64) {
    let first: Vec<&StageRecord> = records.iter().filter(|r| !r.regenerated).collect();
    let sum: f64 = first.iter().map(|r| r.wall_s).sum();
    let shared: f64 = first.iter().map(|r| r.shared_s).sum();
    (sum, sum - shared / 2.0)
}

fn one() -> u32 {
    1
}

fn is_one(n: &u32) -> bool {
    *n == 1
}

/// Every record of stages.jsonl, in order.
pub fn records(out: &Path) -> Result<Vec<StageRecord>> {
    let path = out.join("stages.jsonl");
    if !path.exists() {
        return Ok(Vec::new());
    }
    let text = std::fs::read_to_string(&path)?;
    let mut all = Vec::new();
    for (k, line) in text.lines().enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        match serde_json::from_str::<StageRecord>(line) {
            Ok(r) => all.push(r),
            // A line cut by a kill: the stage is redone (each resumes itself).
            Err(_) if k + 1 == text.lines().count() => {}
            Err(e) => bail!("{}:{}: {e}", path.display(), k + 1),
        }
    }
    Ok(all)
}

/// The stages done, each with its first record (what it cost).
fn finished(out: &Path) -> Result<BTreeMap<String, StageRecord>> {
    let mut map = BTreeMap::new();
    for r in records(out)? {
        map.entry(r.stage.clone()).or_insert(r);
    }
    Ok(map)
}

/// Appends a stage's line to stages.jsonl: one write of the whole line, one writer at a
/// time, so that two stages ending together cannot interleave (a reader meanwhile sees at
/// worst a cut last line, which [`records`] skips).
fn record(out: &Path, clock: Carried, regenerated: bool) -> Result<()> {
    static WRITER: std::sync::Mutex<()> = std::sync::Mutex::new(());
    let machine = format!(
        "{} cores, {}",
        std::thread::available_parallelism().map_or(1, |n| n.get()),
        std::env::consts::ARCH
    );
    let line = serde_json::to_string(&StageRecord {
        stage: clock.stage,
        wall_s: clock.wall_s,
        sittings: clock.sittings,
        machine,
        regenerated,
        shared_s: clock.shared_s,
    })? + "\n";
    let _one = WRITER.lock().unwrap_or_else(|e| e.into_inner());
    let mut f = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(out.join("stages.jsonl"))?;
    f.write_all(line.as_bytes())?;
    f.sync_all()?;
    Ok(())
}

/// Runs `stage` unless stages.jsonl says it is done; whether it ran.
fn stage(
    out: &Path,
    name: &str,
    lanes: &Lanes,
    log: bool,
    f: impl FnOnce() -> Result<()>,
) -> Result<bool> {
    regenerable(out, name, true, false, lanes, log, f)
}

/// Runs `stage` whose output (a dataset, a checkpoint) regenerates from its seeds: when it is
/// not recorded as done, or when it is but its output is not `present` on this machine and a
/// stage still to run `needed`s it. Whether it ran.
fn regenerable(
    out: &Path,
    name: &str,
    present: bool,
    needed: bool,
    lanes: &Lanes,
    log: bool,
    f: impl FnOnce() -> Result<()>,
) -> Result<bool> {
    let done = finished(out)?.contains_key(name);
    if done && (present || !needed) {
        return Ok(false);
    }
    if log {
        let again = if done { " (regenerating)" } else { "" };
        eprintln!("experiment: {name}{again} ...");
    }
    let clock = StageClock::start(out, name, lanes)?;
    f().with_context(|| format!("stage {name}"))?;
    record(out, clock.stop()?, done)?;
    Ok(true)
}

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
