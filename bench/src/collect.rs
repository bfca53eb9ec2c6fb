//! `sinkbench collect`: demonstrations for training, as LeRobot datasets.
//!
//! The scripted expert runs every task of the suites with the robot or the human hand; only
//! successful trials are kept, as teleoperated datasets keep only successful demonstrations.
//! A task gets trials 0, 1, 2... until it has `--episodes-per-task` successes or has used
//! [`CollectOptions::max_attempts`] trials, so the kept set depends only on the trials'
//! outcomes, never on `--jobs`.
//!
//! Resumable: each finished trial is staged (its parquet file, written atomically, then a line
//! in `staging/ledger.jsonl`), and a rerun skips every trial in the ledger. When all tasks are
//! done, the staged episodes are written into the dataset in task and trial order with their
//! indices ([`crate::dataset::write`]), and staging is removed.
//!
//! Hand episodes are labelled as RAD labels human video: no action; GRIPPER POSITION is the
//! pixel between the fingertips and MOVE the primitive of the tracked hand's 3-D motion, both
//! with optional tracking noise. Robot episodes get MOVE from the executed motion too (ECoT's
//! rule on proprioception), so the two label the same way.

use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use anyhow::{bail, Context, Result};
use indicatif::ProgressStyle;
use nalgebra::{Isometry3, Translation3};
use rand::SeedableRng;
pub(crate) use rand_distr_free::gaussian;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use sinkbench_policies::ecot::{format_chain, label_primitives};
use sinkbench_policies::expert::{ExpertPolicy, DELIBERATE_MISS_KEY, MISAIM_KEY, MISS_CAUGHT_KEY};
use sinkbench_policies::geometry::euler_to_rotation;
use sinkbench_sim::SimAssets;
use sinkbench_tasks::Task;

use crate::action_noise::{label_of, NoisyDemonstrator};
use crate::dataset::stats::episode_stats;
use crate::dataset::write::{episode_batch, episode_path, write_meta, write_parquet};
use crate::dataset::{read, DatasetKind, Episode, EpisodeMeta, FrameRow, IMAGE_SIDE};
use crate::results::rows::drop_partial_line;
use crate::runner::select_tasks;
use crate::trial::{run_trial, EmbodimentKind, RenderMode, StepRecord, TrialConfig, TrialOutcome};

/// Gaussian draws without another dependency: Box-Muller on the seeded stream.
mod rand_distr_free {
    use rand::Rng;

    /// One standard normal draw.
    pub fn gaussian(rng: &mut impl Rng) -> f64 {
        let u: f64 = rng.random_range(f64::EPSILON..1.0);
        let v: f64 = rng.random();
        (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
    }
}

/// What a collection is: everything that decides its episodes.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CollectOptions {
    /// The suites whose tasks are demonstrated.
    pub suites: Vec<PathBuf>,
    /// Task-id globs (empty: every task).
    pub tasks: Vec<String>,
    /// Robot or hand.
    pub embodiment: EmbodimentKind,
    /// Successful episodes wanted per task.
    pub episodes_per_task: u32,
    /// Most trials run per task.
    pub max_attempts: u32,
    /// The run seed trial seeds derive from (keep it apart from evaluation seeds).
    pub seed: u64,
    /// Tracking noise on the gripper pixel (pixels, standard deviation).
    pub track_noise_px: f64,
    /// Tracking noise on the 3-D positions MOVE is labelled from (m, standard deviation).
    pub track_noise_m: f64,
    /// Tasks (by id) that get their own episode count instead of `episodes_per_task` (a
    /// data-scaling study's task); absent from collect.json when empty, so collections made
    /// before it existed still resume.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub task_episodes: BTreeMap<String, u32>,
    /// The expert's rise per step while it closes or opens the gripper (m;
    /// `MotionParams::grip_rise`); absent from collect.json when 0, so earlier collections
    /// still resume.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub grip_rise: f64,
    /// Noise on the executed translation of each robot step (m, standard deviation), the
    /// expert's clean action kept as the label ([`crate::action_noise`]); absent from
    /// collect.json when 0, so earlier collections still resume.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub action_noise: f64,
    /// Chance that a robot episode's first grasp misses on purpose and the expert recovers
    /// (`ExpertPolicy::with_deliberate_miss`); the miss's steps are left out of the episode,
    /// the recovery kept. Absent from collect.json when 0, so earlier collections still
    /// resume.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub deliberate_miss: f64,
    /// Chance that a robot episode's first approach aims beside the toy and the expert
    /// corrects it above the toy (`ExpertPolicy::with_misaim`); the misaimed approach's steps
    /// are left out of the episode, the correction kept. Absent from collect.json when 0, so
    /// earlier collections still resume.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub misaim: f64,
}

fn is_zero(x: &f64) -> bool {
    *x == 0.0
}

impl CollectOptions {
    /// Successful episodes wanted of the task `id`.
    pub fn episodes_for(&self, id: &str) -> u32 {
        self.task_episodes
            .get(id)
            .copied()
            .unwrap_or(self.episodes_per_task)
    }

    /// Most trials run of the task `id`: `max_attempts`, or for a task with its own count at
    /// least twice that count plus 2.
    pub fn attempts_for(&self, id: &str) -> u32 {
        match self.task_episodes.get(id) {
            Some(&n) => self.max_attempts.max(2 * n + 2),
            None => self.max_attempts,
        }
    }
}

/// One finished trial, as the ledger records it.
#[derive(Clone, Debug, Serialize, Deserialize)]
struct LedgerLine {
    task: String,
    trial: u32,
    seed: u64,
    kept: bool,
    frames: usize,
    score: f64,
    reason: String,
}

/// Per-task counts of a collection.
#[derive(Clone, Debug, Default, Serialize)]
pub struct TaskCount {
    /// Episodes kept.
    pub kept: usize,
    /// Trials dropped (failed).
    pub dropped: usize,
    /// Frames kept.
    pub frames: usize,
}

/// What a collection produced.
#[derive(Clone, Debug, Serialize)]
pub struct CollectSummary {
    /// Per task id.
    pub tasks: BTreeMap<String, TaskCount>,
    /// Episodes in the dataset.
    pub episodes: usize,
    /// Frames in the dataset.
    pub frames: usize,
    /// Trials run by this invocation (not counting resumed ones).
    pub trials_run: usize,
    /// Whether the dataset is written (false: trials remain, rerun to resume).
    pub complete: bool,
}

/// The counts of a collection from its ledger: every trial run, kept or dropped (a task is
/// never given more trials than it lacks successes, so every kept trial is in the dataset).
fn summary(
    tasks: &[Task],
    ledger: &[LedgerLine],
    trials_run: usize,
    complete: bool,
) -> CollectSummary {
    let mut per: BTreeMap<String, TaskCount> = tasks
        .iter()
        .map(|t| (t.id.clone(), TaskCount::default()))
        .collect();
    for l in ledger {
        let c = per.entry(l.task.clone()).or_default();
        if l.kept {
            c.kept += 1;
            c.frames += l.frames;
        } else {
            c.dropped += 1;
        }
    }
    CollectSummary {
        episodes: per.values().map(|c| c.kept).sum(),
        frames: per.values().map(|c| c.frames).sum(),
        tasks: per,
        trials_run,
        complete,
    }
}

fn staged_path(out: &Path, task: &str, trial: u32) -> PathBuf {
    out.join("staging")
        .join(task)
        .join(format!("trial_{trial:05}.parquet"))
}

fn read_ledger(path: &Path) -> Result<Vec<LedgerLine>> {
    let Ok(text) = std::fs::read_to_string(path) else {
        return Ok(Vec::new());
    };
    Ok(text
        .lines()
        .filter_map(|l| serde_json::from_str(l).ok())
        .collect())
}

/// Runs (or resumes) a collection into `out`, running at most `budget` trials in this call
/// when one is given (a collection spread over several sittings); the dataset is written
/// once every task is done.
pub fn collect(
    opts: &CollectOptions,
    assets: &SimAssets,
    jobs: usize,
    budget: Option<usize>,
    out: &Path,
) -> Result<CollectSummary> {
    let tasks = select_tasks(&opts.suites, &opts.tasks, assets)?;
    if let Some(id) = opts
        .task_episodes
        .keys()
        .find(|id| !tasks.iter().any(|t| &t.id == *id))
    {
        bail!("--task-episodes names `{id}`, which is not among the collected tasks\nhint: `sinkbench tasks` lists the suites' task ids");
    }
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let _lock = crate::folder_lock::FolderLock::acquire(out, "collect")?;
    let opts_path = out.join("collect.json");
    if let Ok(text) = std::fs::read_to_string(&opts_path) {
        let before: CollectOptions = serde_json::from_str(&text)
            .with_context(|| format!("parsing {}", opts_path.display()))?;
        if before != *opts {
            bail!(
                "{} holds a collection with other settings ({})\nhint: rerun with the same options to resume it, or choose another --out",
                out.display(),
                opts_path.display()
            );
        }
        if out.join("meta/info.json").exists() && !out.join("staging").exists() {
            let ledger = read_ledger(&out.join("meta/collection_ledger.jsonl"))?;
            return Ok(summary(&tasks, &ledger, 0, true));
        }
    } else {
        if out.join("meta/info.json").exists() {
            bail!(
                "{} already holds a dataset\nhint: choose another --out",
                out.display()
            );
        }
        std::fs::write(&opts_path, serde_json::to_string_pretty(opts)? + "\n")?;
    }
    let ledger_path = out.join("staging/ledger.jsonl");
    std::fs::create_dir_all(out.join("staging"))?;
    // A line cut by an interruption goes; its trial runs again.
    drop_partial_line(&ledger_path)?;
    let mut ledger = read_ledger(&ledger_path)?;
    let file = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(&ledger_path)?;
    let writer = Mutex::new(file);
    let config = TrialConfig {
        embodiment: opts.embodiment,
        render: RenderMode::Always,
        keep_steps: true,
        keep_images: true,
        ..Default::default()
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(jobs.max(1))
        .build()?;
    let bar = crate::progress::bar(0);
    bar.set_style(
        ProgressStyle::with_template(
            "{bar:30} {pos}/{len} trials  {msg}  [{elapsed_precise} < {eta_precise}]",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let mut trials_run = 0;
    loop {
        // Each round asks every short task for as many more trials as it lacks successes.
        let mut todo: Vec<(usize, u32)> = Vec::new();
        for (t, task) in tasks.iter().enumerate() {
            let lines: Vec<&LedgerLine> = ledger.iter().filter(|l| l.task == task.id).collect();
            let kept = lines.iter().filter(|l| l.kept).count() as u32;
            let next = lines.iter().map(|l| l.trial + 1).max().unwrap_or(0);
            let want = opts.episodes_for(&task.id).saturating_sub(kept);
            let room = opts.attempts_for(&task.id).saturating_sub(next);
            todo.extend((next..next + want.min(room)).map(|k| (t, k)));
        }
        if todo.is_empty() {
            break;
        }
        if let Some(b) = budget {
            let left = b.saturating_sub(trials_run);
            if left == 0 {
                bar.finish_and_clear();
                return Ok(summary(&tasks, &ledger, trials_run, false));
            }
            todo.truncate(left);
        }
        bar.inc_length(todo.len() as u64);
        let done: Vec<Result<LedgerLine>> = pool.install(|| {
            todo.par_iter()
                .map(|&(t, k)| -> Result<LedgerLine> {
                    let task = &tasks[t];
                    let expert = ExpertPolicy::with_grip_rise(opts.grip_rise)
                        .with_deliberate_miss(opts.deliberate_miss)
                        .with_misaim(opts.misaim);
                    let mut policy = NoisyDemonstrator::new(expert, opts.action_noise);
                    let line = match run_trial(task, assets, &config, opts.seed, k, &mut policy) {
                        Ok(o) => {
                            // A deliberate miss that lifted the toy after all shows no
                            // recovery: the trial is dropped like a failed one.
                            let caught = o
                                .records
                                .iter()
                                .any(|r| r.info.contains_key(MISS_CAUGHT_KEY));
                            let kept = o.score.success && !o.termination.is_failure() && !caught;
                            let mut frames = 0;
                            if kept {
                                let ep = episode_of(task, &o, opts)?;
                                frames = ep.frames.len();
                                let batch = episode_batch(kind(opts), &ep, 0, 0, 0)?;
                                write_parquet(&staged_path(out, &task.id, k), &batch)?;
                            }
                            LedgerLine {
                                task: task.id.clone(),
                                trial: k,
                                seed: o.seed,
                                kept,
                                frames,
                                score: o.score.score,
                                reason: if caught && o.score.success {
                                    "deliberate miss caught the toy".into()
                                } else {
                                    o.termination.reason()
                                },
                            }
                        }
                        Err(e) => LedgerLine {
                            task: task.id.clone(),
                            trial: k,
                            seed: 0,
                            kept: false,
                            frames: 0,
                            score: 0.0,
                            reason: format!("episode error: {e:#}"),
                        },
                    };
                    if let Ok(mut f) = writer.lock() {
                        writeln!(f, "{}", serde_json::to_string(&line)?)?;
                        f.flush()?;
                    }
                    bar.inc(1);
                    Ok(line)
                })
                .collect()
        });
        for d in done {
            ledger.push(d?);
            trials_run += 1;
        }
        let kept = ledger.iter().filter(|l| l.kept).count();
        bar.set_message(format!("{kept} kept, {} dropped", ledger.len() - kept));
    }
    bar.finish_and_clear();
    finalize(opts, &tasks, &ledger, out)?;
    Ok(summary(&tasks, &ledger, trials_run, true))
}

fn kind(opts: &CollectOptions) -> DatasetKind {
    match opts.embodiment {
        EmbodimentKind::Robot => DatasetKind::Robot,
        EmbodimentKind::Hand => DatasetKind::Hand,
    }
}

/// Writes the dataset from the staged episodes, then removes staging.
fn finalize(
    opts: &CollectOptions,
    tasks: &[Task],
    ledger: &[LedgerLine],
    out: &Path,
) -> Result<()> {
    let kind = kind(opts);
    let mut instructions: Vec<String> = Vec::new();
    let mut metas = Vec::new();
    let mut stats = Vec::new();
    let mut first = 0usize;
    for task in tasks {
        let mut kept: Vec<&LedgerLine> = ledger
            .iter()
            .filter(|l| l.task == task.id && l.kept)
            .collect();
        kept.sort_by_key(|l| l.trial);
        for l in kept.into_iter().take(opts.episodes_for(&task.id) as usize) {
            let ep = read::read_episode(&staged_path(out, &task.id, l.trial))?;
            let instruction = ep
                .frames
                .first()
                .map(|f| f.instruction.clone())
                .unwrap_or_default();
            let task_index = match instructions.iter().position(|i| *i == instruction) {
                Some(i) => i,
                None => {
                    instructions.push(instruction.clone());
                    instructions.len() - 1
                }
            };
            let index = metas.len();
            let batch = episode_batch(kind, &ep, index as i64, task_index as i64, first as i64)?;
            write_parquet(&out.join(episode_path(index)), &batch)?;
            stats.push(episode_stats(kind, &ep, index, task_index, first)?);
            metas.push(EpisodeMeta {
                episode_index: index,
                tasks: vec![instruction],
                length: ep.frames.len(),
                sinkbench_task: task.id.clone(),
                axis: task.axis.as_str().to_string(),
                trial: l.trial,
                seed: l.seed,
            });
            first += ep.frames.len();
        }
    }
    write_meta(out, kind, &instructions, &metas, &stats)?;
    // The ledger stays, in task and trial order (the summary reads it); staging goes.
    let order = |id: &str| tasks.iter().position(|t| t.id == id).unwrap_or(usize::MAX);
    let mut lines: Vec<&LedgerLine> = ledger.iter().collect();
    lines.sort_by_key(|l| (order(&l.task), l.trial));
    let mut text = String::new();
    for l in lines {
        text.push_str(&serde_json::to_string(l)?);
        text.push('\n');
    }
    std::fs::write(out.join("meta/collection_ledger.jsonl"), text)?;
    std::fs::remove_dir_all(out.join("staging"))?;
    Ok(())
}

/// A kept trial as an episode: each step's image, state, action and relabelled chain.
pub fn episode_of(task: &Task, o: &TrialOutcome, opts: &CollectOptions) -> Result<Episode> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(o.seed ^ 0x747261636b); // "track"
    let noise_m = opts.track_noise_m;
    let noise_px = opts.track_noise_px;
    // The tracked states: the true ones, with tracking noise on the position.
    let states: Vec<[f64; 7]> = o
        .records
        .iter()
        .map(|r| {
            let mut s = r.state;
            if noise_m > 0.0 {
                for v in &mut s[..3] {
                    *v += noise_m * gaussian(&mut rng);
                }
            }
            s
        })
        .collect();
    let mut poses: Vec<(Isometry3<f64>, f64)> = states
        .iter()
        .map(|s| {
            (
                Isometry3::from_parts(
                    Translation3::new(s[0], s[1], s[2]),
                    euler_to_rotation(s[3], s[4], s[5]),
                ),
                s[6],
            )
        })
        .collect();
    if let Some(last) = poses.last().copied() {
        poses.push(last);
    }
    let moves = label_primitives(&poses);
    let hand = opts.embodiment == EmbodimentKind::Hand;
    let mut frames = Vec::new();
    for (k, r) in o.records.iter().enumerate() {
        // A deliberate miss is not shown; the recovery from it is (MOVE above is labelled
        // from the whole motion, so the kept frames' labels do not change).
        // Nor is a misaimed approach; the correction that follows it is.
        if r.info.contains_key(DELIBERATE_MISS_KEY) || r.info.contains_key(MISAIM_KEY) {
            continue;
        }
        frames.push(frame_of(
            task,
            &o.instruction,
            r,
            &states[k],
            &moves[k].describe(),
            hand,
            noise_px,
            &mut rng,
        )?);
    }
    Ok(Episode {
        task_id: task.id.clone(),
        trial: o.trial,
        seed: o.seed,
        frames,
    })
}

#[allow(clippy::too_many_arguments)]
fn frame_of(
    task: &Task,
    instruction: &str,
    r: &StepRecord,
    state: &[f64; 7],
    movement: &str,
    hand: bool,
    noise_px: f64,
    rng: &mut rand_chacha::ChaCha8Rng,
) -> Result<FrameRow> {
    let Some(rgb) = &r.image else {
        bail!("task `{}` step {}: no image kept", task.id, r.step);
    };
    let img = image::RgbImage::from_raw(IMAGE_SIDE, IMAGE_SIDE, rgb.clone()).ok_or_else(|| {
        anyhow::anyhow!("step {}: image is not {IMAGE_SIDE}x{IMAGE_SIDE}", r.step)
    })?;
    let mut png = Vec::new();
    img.write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)?;
    let mut chain = r.reasoning.clone().unwrap_or_default();
    let mut px = r.truth.as_ref().and_then(|t| t.gripper);
    if let (Some(p), true) = (px.as_mut(), noise_px > 0.0) {
        for c in p.iter_mut() {
            *c = (*c as f64 + noise_px * gaussian(rng))
                .round()
                .clamp(0.0, 255.0) as i32;
        }
    }
    chain.gripper = px.map(|p| vec![p]);
    chain.movement = Some(movement.to_string());
    let boxes: Vec<serde_json::Value> = chain
        .visible_objects
        .iter()
        .flatten()
        .map(|b| serde_json::json!({"name": b.name, "bbox": b.bbox}))
        .collect();
    Ok(FrameRow {
        image_png: png,
        state: state.map(|v| v as f32),
        action: (!hand).then(|| label_of(&r.action, &r.info).map(|v| v as f32)),
        instruction: instruction.to_string(),
        reasoning: format_chain(&chain),
        gripper_px: px.unwrap_or([-1, -1]),
        bboxes: serde_json::Value::Array(boxes).to_string(),
        movement: movement.to_string(),
        subtask: chain.subtask.clone().unwrap_or_default(),
    })
}
