//! `sinkbench train`: the command line of [`sinkbench_bench::train`].

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Args;
use sinkbench_bench::policy_spec::model_device;
use sinkbench_bench::train::data::EpisodeCap;
use sinkbench_bench::train::{train, ModelSize, OptimSettings, Recipe, TrainOptions};
use sinkbench_policies::ecot::ChainTags;
use sinkbench_tasks::spec::Axis;

/// `sinkbench train` options.
#[derive(Args, Debug)]
pub struct TrainArgs {
    /// The recipe: openvla (actions only), ecot (chain then action), ecot-gt (+ the human
    /// videos' hand location), rad (+ their whole chain), rad-a (rad, one axis's videos).
    #[arg(long, value_enum)]
    pub recipe: Recipe,
    /// The robot dataset (`sinkbench collect --embodiment robot`).
    #[arg(long)]
    pub robot: PathBuf,
    /// The human-hand dataset (`sinkbench collect --embodiment hand`): ecot-gt, rad, rad-a.
    #[arg(long)]
    pub human: Option<PathBuf>,
    /// rad-a: the axis whose human videos it trains on.
    #[arg(long)]
    pub axis: Option<Axis>,
    /// Model size: tiny (tests, seconds) or small (the experiment's).
    #[arg(long = "config", value_enum, default_value = "small")]
    pub size: ModelSize,
    /// Seed of the initialisation and the batches.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Optimizer steps.
    #[arg(long, default_value_t = 1000)]
    pub steps: usize,
    /// Frames per batch.
    #[arg(long, default_value_t = 16)]
    pub batch: usize,
    /// Share of each batch drawn from the human videos (recipes that use them).
    #[arg(long, default_value_t = 0.25)]
    pub human_fraction: f64,
    /// Frames kept of each episode's idle tail once its chain says `done` (the collection runs
    /// episodes to their step limit; a trial ends at success); `all` keeps every frame.
    #[arg(long, default_value = "2", value_parser = parse_done_frames)]
    pub done_frames: DoneFrames,
    /// At most N human-video episodes of a task, `TASK_ID=N`, repeatable (the data-scaling
    /// study: `--human-episodes human_pick_up_tape=50`); the first N by episode index.
    #[arg(long, value_parser = parse_cap)]
    pub human_episodes: Vec<EpisodeCap>,
    /// How evenly robot frames are drawn over their SUBTASK phases: 0 draws frames uniformly,
    /// 1 each phase (reach, grasp, lift, ...) equally often.
    #[arg(long, default_value_t = 0.0)]
    pub phase_balance: f64,
    /// Loss weight of a robot frame's seven action tokens, the chain's tokens weighing 1
    /// (a chain of about a hundred tokens otherwise outweighs the action's seven).
    #[arg(long, default_value_t = 1.0)]
    pub action_weight: f64,
    /// Leave out the robot frames whose action does nothing (no translation or rotation, the
    /// gripper unchanged): the expert's waits for its fingers, which a one-image policy would
    /// learn to repeat for ever.
    #[arg(long)]
    pub drop_noops: bool,

    /// Write each frame's gripper opening into its prompt, and have evaluation do the same
    /// from the arm's state (an in-tree variant: neither OpenVLA nor ECoT has it), so that the
    /// model can tell shut fingers from open ones.
    #[arg(long)]
    pub gripper_in_prompt: bool,
    /// Train on a shorter chain: the tags kept, comma-separated, from `task`, `plan`,
    /// `objects`, `subtask-reasoning`, `subtask`, `move-reasoning`, `move`, `gripper` (`task`
    /// always; `full`, the default, keeps all eight). Fewer tokens to learn and to generate
    /// at every step; the checkpoint records the tags, and its parse rate is scored on them.
    #[arg(long, value_parser = ChainTags::parse_list, default_value = "full")]
    pub chain: ChainTags,
    /// Largest random translation of a training image, in model-input pixels, with the
    /// chain's boxes and gripper points moved to match (0: none).
    #[arg(long, default_value_t = 0)]
    pub shift_px: usize,
    /// Start from this checkpoint's weights (a `sinkbench train` folder with the config and
    /// tokenizer this run would build) instead of a fresh initialisation: fine-tuning. The
    /// optimizer and the learning-rate schedule start afresh.
    #[arg(long)]
    pub init: Option<PathBuf>,
    /// Slices of each batch computed side by side, one per core (the same gradient, summed in
    /// a fixed order): faster on a CPU whose cores a small model's products leave idle.
    #[arg(long, default_value_t = 1)]
    pub batch_parts: usize,
    /// Peak learning rate (AdamW).
    #[arg(long, default_value_t = 1e-3)]
    pub lr: f64,
    /// Linear warmup steps (then cosine decay to a tenth).
    #[arg(long, default_value_t = 100)]
    pub warmup: usize,
    /// Steps between validation losses.
    #[arg(long, default_value_t = 50)]
    pub eval_every: usize,
    /// Steps between saved checkpoints (a rerun resumes from the last).
    #[arg(long, default_value_t = 100)]
    pub save_every: usize,
    /// Where the checkpoint goes (`sinkbench eval --checkpoint DIR`).
    #[arg(long)]
    pub out: PathBuf,
    /// cpu, or cuda[:N] when built with the cuda feature.
    #[arg(long, default_value = "cpu")]
    pub device: String,
    /// Stop this sitting after this step (saved); a rerun with the same options goes on.
    #[arg(long)]
    pub stop_after: Option<usize>,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

/// `--done-frames`: a count, or `all` (`None`).
#[derive(Clone, Copy, Debug)]
pub struct DoneFrames(pub Option<usize>);

fn parse_done_frames(s: &str) -> Result<DoneFrames, String> {
    if s == "all" {
        return Ok(DoneFrames(None));
    }
    s.parse()
        .map(|n| DoneFrames(Some(n)))
        .map_err(|_| format!("`{s}` is not a frame count\nhint: a number such as 2, or `all`"))
}

/// Runs `sinkbench train`.
pub fn run(a: &TrainArgs) -> Result<()> {
    let mut opts = TrainOptions::new(a.recipe, a.robot.clone(), a.size);
    opts.human = a.human.clone();
    opts.axis = a.axis;
    opts.seed = a.seed;
    opts.steps = a.steps;
    opts.batch = a.batch;
    opts.human_fraction = a.human_fraction;
    opts.optim = OptimSettings {
        lr: a.lr,
        warmup: a.warmup,
        ..OptimSettings::default()
    };
    opts.done_frames = a.done_frames.0;
    opts.shift_px = a.shift_px;
    opts.phase_balance = a.phase_balance;
    opts.action_weight = a.action_weight;
    opts.drop_noops = a.drop_noops;
    opts.batch_parts = a.batch_parts;
    opts.gripper_in_prompt = a.gripper_in_prompt;
    opts.chain = a.chain.recorded();
    opts.init = a.init.clone();
    opts.human_caps = a.human_episodes.clone();
    opts.eval_every = a.eval_every;
    opts.save_every = a.save_every;
    let device = model_device(&a.device)?;
    let s = train(&opts, &a.out, &device, !a.quiet, a.stop_after).context("train failed")?;
    println!(
        "{}: {} {} seed {}: {} of {} steps{} · {:.2} M parameters · vocabulary {} · frames robot {}+{} human {}+{} (train+validation)",
        s.out.display(),
        a.recipe,
        a.size.name(),
        a.seed,
        s.steps,
        a.steps,
        if s.resumed_from > 0 { format!(" (resumed at {})", s.resumed_from) } else { String::new() },
        s.params as f64 / 1e6,
        s.vocab,
        s.frames[0],
        s.frames[1],
        s.frames[2],
        s.frames[3],
    );
    let f = |v: Option<f64>| v.map(|v| format!("{v:.3}")).unwrap_or_else(|| "-".into());
    println!(
        "loss {:.3} (last 20 steps) · validation {} (actions {}, human {}) · {:.0} s · evaluate: sinkbench eval --policy {} --checkpoint {}",
        s.final_loss,
        f(s.final_val[0]),
        f(s.final_val[1]),
        f(s.final_val[2]),
        s.seconds,
        a.recipe.policy(),
        s.out.display()
    );
    Ok(())
}

/// `--human-episodes TASK_ID=N`.
fn parse_cap(s: &str) -> Result<EpisodeCap, String> {
    let (task, n) = s
        .split_once('=')
        .ok_or_else(|| format!("`{s}`: expected TASK_ID=N, e.g. human_pick_up_tape=50"))?;
    let episodes = n
        .trim()
        .parse()
        .map_err(|_| format!("`{s}`: the count `{n}` is not a whole number"))?;
    Ok(EpisodeCap {
        task: task.to_string(),
        episodes,
    })
}
