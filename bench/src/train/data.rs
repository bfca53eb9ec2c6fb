//! The training frames in memory: each frame's camera image resized to the model's input side
//! exactly as evaluation resizes it (`prismatic::preprocess::resize_rgb`, from the 256x256
//! observation), its texts and its action tokens; split into training and validation by
//! episode; and the batches a step draws, from a random stream that depends only on the seed
//! and the step (so a resumed run draws what an unbroken one would).

use std::collections::BTreeSet;
use std::path::Path;

use anyhow::{bail, Context, Result};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use sinkbench_policies::openvla::{ActionTokenizer, BRIDGE_ORIG};
use sinkbench_policies::prismatic::preprocess::resize_rgb;
use sinkbench_tasks::spec::Axis;

use crate::dataset::read::Dataset;
use crate::dataset::DatasetKind;

/// Every `VALIDATION_EVERY`-th episode (by index, the last of each run of that many) is held
/// out for the validation loss.
pub const VALIDATION_EVERY: usize = 10;

/// One frame as training reads it.
#[derive(Clone, Debug)]
pub struct RawFrame {
    /// RGB bytes at the model's input side.
    pub image: Vec<u8>,
    /// The instruction.
    pub instruction: String,
    /// The chain, `TASK: ...`.
    pub chain: String,
    /// The Bridge action (robot frames).
    pub action: Option<[f32; 7]>,
    /// The gripper's (or the hand's) opening, 1 open, 0 closed: what `--gripper-in-prompt`
    /// writes into the prompt.
    pub opening: f32,
    /// The episode's index in its dataset.
    pub episode: usize,
}

/// Which episodes of a dataset to read.
#[derive(Clone, Debug, Default)]
pub struct Selection {
    /// Only episodes of this axis (RAD-A).
    pub axis: Option<Axis>,
    /// How many frames of each episode's `done` tail to keep ([`trim_done`]); `None` keeps
    /// them all.
    pub done_frames: Option<usize>,
    /// At most so many episodes of some tasks (a data-scaling study).
    pub caps: Vec<EpisodeCap>,
    /// Leave out the robot frames whose action does nothing ([`noops`]).
    pub drop_noops: bool,
}

/// The first `episodes` episodes (by index) of the task `task`: how a data-scaling study
/// gives one task 1x, 2.5x or 6x its human videos.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct EpisodeCap {
    /// The sinkbench task id the episodes were collected as (`human_pick_up_tape`).
    pub task: String,
    /// How many of its episodes to keep.
    pub episodes: usize,
}

/// The SUBTASK of a frame whose task is finished.
pub const DONE_SUBTASK: &str = "done";

/// How many of `subtasks` (one episode's, in order) to keep so that at most `keep` frames
/// follow the first `done` one, that one included. A collected episode runs to its step
/// limit and so ends in an idle tail, the arm at rest and the chain saying `done` (about 40%
/// of the robot frames); an evaluation trial ends at success, so a policy never sees that
/// tail, and a teleoperated Bridge episode ends where its task does. Keeping a couple of
/// frames still teaches the chain its `done`.
pub fn trim_done<S: AsRef<str>>(subtasks: &[S], keep: Option<usize>) -> usize {
    let Some(keep) = keep else {
        return subtasks.len();
    };
    match subtasks.iter().position(|s| s.as_ref() == DONE_SUBTASK) {
        Some(first) => (first + keep).min(subtasks.len()),
        None => subtasks.len(),
    }
}

/// The largest translation (m) or rotation (rad) of an action that still does nothing.
pub const NOOP_EPS: f32 = 1e-3;

/// Which of an episode's frames (in order, with their actions and SUBTASKs) are no-ops: an
/// action whose translation and rotation are all under [`NOOP_EPS`] and whose gripper command
/// is the previous frame's. The scripted expert holds still for a few frames after it closes
/// or opens the gripper, waiting for the fingers; those frames look like the ones before and
/// after them, so a policy that sees one image learns to wait there for ever (the
/// pipeline OpenVLA used for LIBERO drops them for the same reason). A frame without an
/// action, the first frame, a gripper change and the `done` frames [`trim_done`] keeps are
/// never no-ops.
pub fn noops<S: AsRef<str>>(actions: &[Option<[f32; 7]>], subtasks: &[S]) -> Vec<bool> {
    let mut out = vec![false; actions.len()];
    for i in 1..actions.len() {
        let (Some(a), Some(prev)) = (actions[i], actions[i - 1]) else {
            continue;
        };
        let still = a[..6].iter().all(|x| x.abs() < NOOP_EPS);
        let same_grip = (a[6] - prev[6]).abs() < 0.5;
        let done = subtasks.get(i).is_some_and(|s| s.as_ref() == DONE_SUBTASK);
        out[i] = still && same_grip && !done;
    }
    out
}

/// Reads the frames of the dataset at `root`, images resized to `side`.
pub fn load(
    root: &Path,
    side: usize,
    selection: &Selection,
) -> Result<(DatasetKind, Vec<RawFrame>)> {
    let ds = Dataset::open(root)?;
    let mut episodes: Vec<usize> = ds
        .episodes
        .iter()
        .filter(|e| selection.axis.is_none_or(|a| e.axis == a.as_str()))
        .map(|e| e.episode_index)
        .collect();
    // A cap counts its task's episodes in the whole dataset: one that the axis leaves out
    // (`human_pick_up_tape` for a compositional RAD-A) has nothing to cap, and is no error.
    for cap in &selection.caps {
        let of = |i: &usize| ds.episodes[*i].sinkbench_task == cap.task;
        let have = ds
            .episodes
            .iter()
            .filter(|e| e.sinkbench_task == cap.task)
            .count();
        if have < cap.episodes {
            bail!(
                "{}: {} episodes of `{}` asked for, {have} there\nhint: collect more with `sinkbench collect --task-episodes {}=N`",
                root.display(),
                cap.episodes,
                cap.task,
                cap.task
            );
        }
        let mut seen = 0;
        episodes.retain(|i| {
            if !of(i) {
                return true;
            }
            seen += 1;
            seen <= cap.episodes
        });
    }
    if episodes.is_empty() {
        bail!(
            "{}: no episodes{}",
            root.display(),
            selection
                .axis
                .as_ref()
                .map(|a| format!(" of axis `{a}`"))
                .unwrap_or_default()
        );
    }
    let per_episode: Vec<Vec<RawFrame>> = episodes
        .par_iter()
        .map(|&index| -> Result<Vec<RawFrame>> {
            let mut ep = ds.episode(index)?;
            let subtasks: Vec<&str> = ep.frames.iter().map(|f| f.subtask.as_str()).collect();
            let kept = trim_done(&subtasks, selection.done_frames);
            let noop = if selection.drop_noops {
                let actions: Vec<Option<[f32; 7]>> = ep.frames.iter().map(|f| f.action).collect();
                noops(&actions, &subtasks)
            } else {
                Vec::new()
            };
            ep.frames.truncate(kept);
            ep.frames
                .into_iter()
                .enumerate()
                .filter(|(i, _)| !noop.get(*i).copied().unwrap_or(false))
                .map(|(_, f)| {
                    let img = image::load_from_memory(&f.image_png)
                        .with_context(|| format!("episode {index}: a frame's PNG"))?
                        .to_rgb8();
                    let (w, h) = img.dimensions();
                    let image = resize_rgb(img.as_raw(), w, h, side as u32)?;
                    Ok(RawFrame {
                        image,
                        instruction: f.instruction,
                        chain: f.reasoning,
                        action: f.action,
                        opening: f.state[6],
                        episode: index,
                    })
                })
                .collect()
        })
        .collect::<Result<_>>()?;
    Ok((ds.kind, per_episode.into_iter().flatten().collect()))
}

/// The episodes held out for validation among `episodes` (dataset indices): every
/// [`VALIDATION_EVERY`]-th; a dataset with fewer episodes than that but at least two holds
/// out its last.
pub fn validation_episodes(episodes: &[usize]) -> BTreeSet<usize> {
    let all: BTreeSet<usize> = episodes.iter().copied().collect();
    let every: BTreeSet<usize> = all
        .iter()
        .copied()
        .filter(|e| e % VALIDATION_EVERY == VALIDATION_EVERY - 1)
        .collect();
    match (every.is_empty(), all.len(), all.last()) {
        (true, n, Some(&last)) if n >= 2 => BTreeSet::from([last]),
        _ => every,
    }
}

/// The seven action token ids of a metric Bridge action: normalized over bridge_orig's
/// q01..q99 (the gripper as it is), then binned as OpenVLA bins.
pub fn action_ids(tok: &ActionTokenizer, action: &[f32; 7]) -> [u32; 7] {
    let metric: [f64; 7] = std::array::from_fn(|i| f64::from(action[i]));
    let norm = BRIDGE_ORIG.normalize(&metric);
    std::array::from_fn(|i| tok.encode(norm[i]))
}

/// The indices a step trains on: `robot` draws from `0..robot_len` and `human` from
/// `0..human_len`, with replacement, from a stream seeded by (`seed`, `step`) alone.
pub fn draw(
    seed: u64,
    step: usize,
    (robot, robot_len): (usize, usize),
    (human, human_len): (usize, usize),
) -> (Vec<usize>, Vec<usize>) {
    let mut rng = step_rng(seed, step);
    let r = uniform(&mut rng, robot, robot_len);
    let h = uniform(&mut rng, human, human_len);
    (r, h)
}

/// The random stream of step `step`.
fn step_rng(seed: u64, step: usize) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(seed ^ (step as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15))
}

/// `n` indices uniform in `0..len`, with replacement.
fn uniform(rng: &mut ChaCha8Rng, n: usize, len: usize) -> Vec<usize> {
    (0..n).map(|_| rng.random_range(0..len.max(1))).collect()
}

/// The phase of a frame, for balanced sampling: the first word of its chain's SUBTASK
/// (`reach`, `grasp`, `lift`, `put`, `release`, `done`...), empty when it has none.
pub fn phase(chain: &str) -> String {
    sinkbench_policies::ecot::parse_chain(chain)
        .reasoning
        .subtask
        .and_then(|s| s.split_whitespace().next().map(str::to_string))
        .unwrap_or_default()
}

/// Cumulative sampling weights over frames of the given phases: each frame weighs
/// `count(its phase)^-power`, so `power` 0 draws frames uniformly and 1 draws each phase
/// equally often. In the robot set the approach (`reach`) is 18% of the frames and `lift`
/// 35%; a model that follows that marginal says the toy is held before it is reached.
pub fn phase_weights<S: AsRef<str>>(phases: &[S], power: f64) -> Vec<f64> {
    let mut counts: std::collections::BTreeMap<&str, usize> = Default::default();
    for p in phases {
        *counts.entry(p.as_ref()).or_default() += 1;
    }
    let mut total = 0.0;
    phases
        .iter()
        .map(|p| {
            total += (counts[p.as_ref()] as f64).powf(-power);
            total
        })
        .collect()
}

/// [`draw`] with the robot indices drawn by the cumulative weights `robot` (from
/// [`phase_weights`]) instead of uniformly; the human ones as `draw` draws them.
pub fn draw_weighted(
    seed: u64,
    step: usize,
    (robot, cumulative): (usize, &[f64]),
    (human, human_len): (usize, usize),
) -> (Vec<usize>, Vec<usize>) {
    let mut rng = step_rng(seed, step);
    let total = cumulative.last().copied().unwrap_or(0.0);
    let last = cumulative.len().saturating_sub(1);
    let r = (0..robot)
        .map(|_| {
            let u = rng.random::<f64>() * total;
            cumulative.partition_point(|&c| c <= u).min(last)
        })
        .collect();
    let h = uniform(&mut rng, human, human_len);
    (r, h)
}
