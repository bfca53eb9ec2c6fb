//! One trial: build the episode from the task and trial seed, then at 5 Hz render, ask the
//! policy, apply the action through the controller, step physics and score; stop at success
//! (when the task judges at first achievement), at max_steps, or on error. Each stage is timed.
//!
//! A failure of the policy or the simulation (an error, a non-finite action, a physics
//! blow-up, a panic) ends the trial with its reason; it never ends the run.

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::Arc;
use std::time::Instant;

use anyhow::Result;
use serde::Serialize;
use sinkbench_policies::ecot::{format_chain, label_primitives, parse_chain, Reasoning};
use sinkbench_policies::expert::{SubtaskTracker, TaskPlan};
use sinkbench_policies::reasoning_score::{
    score_step, score_trial, StepReasoningScore, StepTruth, TrialReasoningScore,
};
use sinkbench_policies::{EpisodeInfo, FrameTruth, Policy};
use sinkbench_sim::hand::{Embodiment, HandEntry, HandSpec};
use sinkbench_sim::render::{Backend, Camera, Overlay, RenderOptions, RenderPool};
use sinkbench_sim::{Action, SimAssets, SimSettings, World};
use sinkbench_tasks::{sample_episode, Scorer, Task, TrialScore};

use crate::expert::plan::task_plan;
use crate::observe;

/// How frames are rendered for policies.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum RenderMode {
    /// Render when the policy looks or reasons.
    Auto,
    /// Always render.
    Always,
    /// Never render (privileged policies only; no reasoning truth).
    Never,
}

/// Who acts in a run's trials.
#[derive(
    Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum, Serialize, serde::Deserialize,
)]
#[serde(rename_all = "snake_case")]
pub enum EmbodimentKind {
    /// The WidowX 250 S.
    #[default]
    Robot,
    /// A human hand, its look and motion style drawn from the trial seed ([`hand_spec`]).
    Hand,
}

/// The hand of trial seed `seed`: skin tone, sleeve colour, the side it enters from, and
/// its path's curvature, drawn from their own stream of the seed (the layout's draws are not
/// disturbed).
pub fn hand_spec(seed: u64) -> HandSpec {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed ^ 0x68616e64); // "hand"
                                                                             // Skin tones from light to dark (sRGB), blended between two neighbours.
    const SKIN: [[f64; 3]; 5] = [
        [0.93, 0.76, 0.65],
        [0.85, 0.64, 0.50],
        [0.72, 0.52, 0.38],
        [0.55, 0.37, 0.25],
        [0.36, 0.24, 0.17],
    ];
    let k = rng.random_range(0..SKIN.len() - 1);
    let t: f64 = rng.random();
    let skin = std::array::from_fn(|i| SKIN[k][i] * (1.0 - t) + SKIN[k + 1][i] * t);
    let sleeve = std::array::from_fn(|_| rng.random_range(0.08..0.75));
    let entry = [HandEntry::Front, HandEntry::Left, HandEntry::Right][rng.random_range(0..3)];
    HandSpec {
        skin,
        sleeve,
        entry,
        wobble: rng.random_range(0.006..0.018),
        wobble_phase: std::array::from_fn(|_| rng.random_range(0.0..std::f64::consts::TAU)),
        lag: rng.random_range(0.04..0.06),
    }
}

/// What every trial of a run shares.
#[derive(Clone, Debug)]
pub struct TrialConfig {
    /// Physics settings.
    pub settings: SimSettings,
    /// Who acts: the robot, or a human hand for action-free demonstrations.
    pub embodiment: EmbodimentKind,
    /// Rendering.
    pub render: RenderMode,
    /// Graphics backend.
    pub backend: Backend,
    /// Whether the light casts shadows (a shadow pass per frame).
    pub shadows: bool,
    /// Whether to keep per-step records.
    pub keep_steps: bool,
    /// Whether to keep each step's policy image (for demonstration datasets).
    pub keep_images: bool,
    /// Whether to write a captioned GIF per trial (keeps images in memory, not as PNGs).
    pub videos: bool,
    /// Renderers shared by the run's trials (one device per worker, not one per trial).
    pub renderers: Arc<RenderPool>,
    /// SimplerEnv's visual matching: this photograph behind the robot and objects in the sink
    /// camera's view (`--visual-matching`).
    pub overlay: Option<Arc<Overlay>>,
}

impl Default for TrialConfig {
    fn default() -> Self {
        Self {
            settings: SimSettings::default(),
            embodiment: EmbodimentKind::Robot,
            render: RenderMode::Auto,
            backend: Backend::Auto,
            shadows: true,
            keep_steps: true,
            keep_images: false,
            videos: false,
            renderers: Arc::default(),
            overlay: None,
        }
    }
}

/// One step's record, for steps.jsonl.
#[derive(Clone, Debug, Serialize)]
pub struct StepRecord {
    /// Control step.
    pub step: u32,
    /// The action sent.
    pub action: [f64; 7],
    /// The end-effector (or hand pinch) state the policy saw: base-frame position (m),
    /// Bridge roll, pitch, yaw (rad), gripper opening (1 open, 0 closed).
    pub state: [f64; 7],
    /// Raw reasoning text.
    pub text: Option<String>,
    /// The parsed chain.
    pub reasoning: Option<Reasoning>,
    /// Ground truth of the frame the policy saw.
    pub truth: Option<FrameTruth>,
    /// The subtask the state was in.
    pub subtask: Option<String>,
    /// The primitive the executed motion implies.
    pub executed_move: Option<String>,
    /// Reasoning scores.
    pub scores: Option<StepReasoningScore>,
    /// Policy info (latency, stage...).
    pub info: std::collections::BTreeMap<String, serde_json::Value>,
    /// The policy image (256x256 RGB), when kept; written as PNG files, not JSON.
    #[serde(skip)]
    pub image: Option<Vec<u8>>,
}

/// Seconds spent per stage.
#[derive(Clone, Copy, Debug, Default, Serialize)]
pub struct Timings {
    /// Whole trial.
    pub wall: f64,
    /// In the policy.
    pub policy: f64,
    /// Controller and physics.
    pub sim: f64,
    /// Rendering and truth.
    pub render: f64,
    /// Scoring.
    pub score: f64,
}

/// How a trial ended.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Termination {
    /// The task succeeded and judged at first achievement.
    Success,
    /// Ran all its steps.
    MaxSteps,
    /// The policy failed.
    PolicyError(String),
    /// The simulation failed.
    SimError(String),
}

impl Termination {
    /// The reason column: `success`, `max_steps`, `policy_error: ...`, `sim_error: ...`.
    pub fn reason(&self) -> String {
        match self {
            Termination::Success => "success".into(),
            Termination::MaxSteps => "max_steps".into(),
            Termination::PolicyError(m) => format!("policy_error: {}", one_line(m)),
            Termination::SimError(m) => format!("sim_error: {}", one_line(m)),
        }
    }

    /// Whether the trial failed rather than ran its course.
    pub fn is_failure(&self) -> bool {
        matches!(self, Termination::PolicyError(_) | Termination::SimError(_))
    }
}

fn one_line(s: &str) -> String {
    s.split_whitespace().collect::<Vec<_>>().join(" ")
}

/// The outcome of one trial.
#[derive(Clone, Debug)]
pub struct TrialOutcome {
    /// Trial index.
    pub trial: u32,
    /// Trial seed.
    pub seed: u64,
    /// The instruction the policy was given.
    pub instruction: String,
    /// The score.
    pub score: TrialScore,
    /// Control steps taken.
    pub steps: u32,
    /// How it ended.
    pub termination: Termination,
    /// Time per stage.
    pub timings: Timings,
    /// Reasoning scores over the trial, for policies that reason.
    pub reasoning: Option<TrialReasoningScore>,
    /// Per-step records (when kept).
    pub records: Vec<StepRecord>,
    /// The adapter that rendered, if any.
    pub adapter: Option<String>,
}

/// Runs one trial of `task` with `policy`; errors only when the episode cannot be built.
pub fn run_trial(
    task: &Task,
    assets: &SimAssets,
    config: &TrialConfig,
    run_seed: u64,
    trial: u32,
    policy: &mut dyn Policy,
) -> Result<TrialOutcome> {
    let t0 = Instant::now();
    let mut ep = sample_episode(task, assets, run_seed, trial)?;
    if config.embodiment == EmbodimentKind::Hand {
        ep.scene.embodiment = Embodiment::Hand(hand_spec(ep.seed));
    }
    let mut world = World::build(assets, &ep.scene, &config.settings)?;
    world.settle(0.4)?;
    let plan = task_plan(task, assets, &world)?;
    let mut out = TrialOutcome {
        trial,
        seed: ep.seed,
        instruction: ep.instruction.clone(),
        score: Scorer::new(task, &world)?.finish(),
        steps: 0,
        termination: Termination::MaxSteps,
        timings: Timings::default(),
        reasoning: None,
        records: Vec::new(),
        adapter: None,
    };
    let result = catch_unwind(AssertUnwindSafe(|| {
        trial_loop(
            task, assets, config, run_seed, &ep, &mut world, &plan, policy, &mut out,
        )
    }));
    match result {
        Ok(Ok(())) => {}
        Ok(Err(e)) => out.termination = e,
        Err(panic) => {
            let msg = panic
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| panic.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_else(|| "panic".into());
            out.termination = Termination::SimError(format!("panicked: {msg}"));
        }
    }
    out.timings.wall = t0.elapsed().as_secs_f64();
    Ok(out)
}

#[allow(clippy::too_many_arguments)]
fn trial_loop(
    task: &Task,
    assets: &SimAssets,
    config: &TrialConfig,
    run_seed: u64,
    ep: &sinkbench_tasks::Episode,
    world: &mut World,
    plan: &TaskPlan,
    policy: &mut dyn Policy,
    out: &mut TrialOutcome,
) -> std::result::Result<(), Termination> {
    let sim_err = |e: &dyn std::fmt::Display| Termination::SimError(e.to_string());
    let pol_err = |e: &dyn std::fmt::Display| Termination::PolicyError(e.to_string());
    let mut scorer = Scorer::new(task, world).map_err(|e| sim_err(&e))?;
    let privileged = policy.needs_privileged();
    let reasons = policy.reasons();
    let chain_tags = policy.chain_tags();
    let render = match config.render {
        RenderMode::Always => true,
        RenderMode::Never => false,
        RenderMode::Auto => policy.looks() || reasons,
    };
    // Whether anyone sees the pictures: a policy that does not look (the expert) needs only the
    // frames' truth (ids, depth) for its reasoning scores, drawn without colour or shadows.
    let seen = policy.looks() || config.keep_images || config.videos;
    let renderer = if render {
        let options = RenderOptions {
            backend: config.backend,
            shadows: config.shadows && seen,
            ..Default::default()
        };
        let r = config
            .renderers
            .take(assets, world, &options)
            .map_err(|e| sim_err(&e))?;
        out.adapter = Some(r.adapter.clone());
        Some(r)
    } else {
        None
    };
    let camera = Camera::bridge_sink(world.base_pose())
        .jittered(&ep.appearance.camera_offset)
        .scaled(256, 256);
    let mut look = ep.appearance.clone();
    if let Some(o) = &config.overlay {
        look.overlay = Some(o.clone());
    }
    policy
        .reset(&EpisodeInfo {
            task: task.id.clone(),
            instruction: ep.instruction.clone(),
            seed: run_seed,
            trial: out.trial,
            trial_seed: ep.seed,
            control_hz: config.settings.control_hz,
            plan: privileged.then(|| plan.clone()),
        })
        .map_err(|e| pol_err(&e))?;
    let mut tracker = SubtaskTracker::default();
    let mut states = vec![state_of(world)];
    let mut parsed_steps = Vec::new();
    for step in 0..task.max_steps {
        // Render and observe.
        let t = Instant::now();
        let mut obs =
            observe::observation(world, step, &ep.instruction, true).map_err(|e| sim_err(&e))?;
        let mut truth = None;
        let mut image = None;
        if let Some(r) = &renderer {
            let frame = if seen {
                r.render_with(assets, world, &camera, &look, false)
            } else {
                r.render_truth(assets, world, &camera)
            }
            .map_err(|e| sim_err(&e))?;
            let ft = observe::frame_truth(assets, world, &frame, &camera);
            if seen {
                obs.images.push(observe::camera_image(&frame));
            }
            for extra in task.cameras.iter().filter(|_| seen) {
                let cam = observe::extra_camera(world, *extra).scaled(256, 256);
                let view = r
                    .render_with(assets, world, &cam, &ep.appearance, false)
                    .map_err(|e| sim_err(&e))?;
                obs.images.push(observe::named_image(&view, extra.name()));
            }
            if config.keep_images || config.videos {
                image = Some(frame.rgb.clone());
            }
            if let Some(p) = obs.privileged.as_mut() {
                p.truth = Some(ft.clone());
            }
            truth = Some(ft);
        }
        out.timings.render += t.elapsed().as_secs_f64();
        let (move_index, kind) = tracker.update(plan, &obs);
        if !privileged {
            obs.privileged = None;
        }

        // Ask the policy.
        let t = Instant::now();
        let answer = policy.act(&obs).and_then(|s| s.validate().map(|_| s));
        out.timings.policy += t.elapsed().as_secs_f64();
        let answer = answer.map_err(|e| pol_err(&e))?;

        // Act.
        let t = Instant::now();
        world
            .step(&Action::EeDelta(answer.action))
            .map_err(|e| sim_err(&e))?;
        out.timings.sim += t.elapsed().as_secs_f64();
        out.steps = step + 1;
        states.push(state_of(world));

        // Score.
        let t = Instant::now();
        let done = scorer.update(world).map_err(|e| sim_err(&e))?;
        out.score = scorer.finish();
        out.timings.score += t.elapsed().as_secs_f64();

        if reasons || config.keep_steps {
            // A chain given as a value is scored through its text, as a generated one would be.
            let text = answer
                .raw_text
                .clone()
                .or_else(|| answer.reasoning.as_ref().map(format_chain));
            let parsed = text.as_deref().map(parse_chain);
            parsed_steps.push((parsed.clone(), truth.clone(), kind));
            if config.keep_steps {
                out.records.push(StepRecord {
                    step,
                    action: answer.action,
                    state: state_vector(&obs.proprio),
                    text,
                    reasoning: parsed.map(|p| p.reasoning).or(answer.reasoning.clone()),
                    truth,
                    subtask: Some(sinkbench_policies::expert::subtask::subtask_text(
                        plan, move_index, kind,
                    )),
                    executed_move: None,
                    scores: None,
                    info: answer.info.clone(),
                    image: image.take(),
                });
            }
        }
        if done {
            out.termination = Termination::Success;
            break;
        }
    }
    // Reasoning scores, now that the executed motion is known.
    if reasons {
        let labels = label_primitives(&states);
        let mut scores = Vec::new();
        for (k, (parsed, truth, kind)) in parsed_steps.iter().enumerate() {
            let (Some(parsed), Some(frame)) = (parsed, truth) else {
                scores.push(StepReasoningScore::default());
                continue;
            };
            let s = score_step(
                parsed,
                &StepTruth {
                    frame,
                    executed_move: labels.get(k).copied(),
                    subtask: Some(*kind),
                },
                &chain_tags,
            );
            if let Some(r) = out.records.get_mut(k) {
                r.scores = Some(s.clone());
            }
            scores.push(s);
        }
        out.reasoning = Some(score_trial(&scores));
    }
    let labels = label_primitives(&states);
    for (r, l) in out.records.iter_mut().zip(&labels) {
        r.executed_move = Some(l.describe());
    }
    Ok(())
}

/// A proprio state as the dataset's 7 numbers: position, Bridge Euler angles, gripper.
pub fn state_vector(p: &sinkbench_policies::Proprio) -> [f64; 7] {
    let t = p.ee_pose.translation.vector;
    let (r, pi, y) = p.ee_pose.rotation.euler_angles();
    [t.x, t.y, t.z, r, pi, y, p.gripper]
}

fn state_of(world: &World) -> (nalgebra::Isometry3<f64>, f64) {
    let p = observe::proprio(world);
    (p.ee_pose, p.gripper)
}
