//! `sinkbench collect`: the command line of [`sinkbench_bench::collect`].

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Args;
use sinkbench_bench::collect::{collect, CollectOptions};
use sinkbench_bench::trial::EmbodimentKind;
use sinkbench_sim::SimAssets;

/// Options of `collect`.
#[derive(Args, Debug, Clone)]
pub struct CollectArgs {
    /// Task suite files (YAML); several may be given.
    #[arg(long, required = true, num_args = 1..)]
    pub suite: Vec<PathBuf>,
    /// Only tasks whose id matches one of these globs.
    #[arg(long)]
    pub tasks: Vec<String>,
    /// Who demonstrates: the robot (with actions) or a human hand (action-free).
    #[arg(long, value_enum, default_value = "robot")]
    pub embodiment: EmbodimentKind,
    /// Successful episodes kept per task.
    #[arg(long, default_value_t = 10)]
    pub episodes_per_task: u32,
    /// A task with its own episode count, `TASK_ID=N` (repeatable): a data-scaling study's.
    #[arg(long, value_parser = parse_task_episodes)]
    pub task_episodes: Vec<(String, u32)>,
    /// Most trials run per task (default: twice the episodes wanted, plus 2).
    #[arg(long)]
    pub max_attempts: Option<u32>,
    /// Run seed of the trials' layouts. Keep it apart from evaluation seeds (0, 1, 2...).
    #[arg(long, default_value_t = 1000)]
    pub seed: u64,
    /// Trials at once.
    #[arg(long, default_value_t = std::thread::available_parallelism().map_or(1, |n| n.get()))]
    pub jobs: usize,
    /// Tracking noise on the gripper pixel (standard deviation, pixels of the 256 frame).
    #[arg(long, default_value_t = 0.0)]
    pub track_noise_px: f64,
    /// Tracking noise on the 3-D hand positions MOVE is labelled from (standard deviation, m).
    #[arg(long, default_value_t = 0.0)]
    pub track_noise_m: f64,
    /// The expert rises this far each step while it closes or opens the gripper, instead
    /// of standing still (m; at most 0.01).
    #[arg(long, default_value_t = 0.0)]
    pub grip_rise: f64,
    /// Robot only: noise on each executed step's translation (m, standard deviation; at most
    /// 0.01), the expert's clean action recorded as the label (DART), so that the episodes
    /// show the expert correcting small errors a learner makes.
    #[arg(long, default_value_t = 0.0)]
    pub action_noise: f64,
    /// Robot only: the chance (0 to 1) that an episode's first grasp misses on purpose,
    /// closing over the toy, and the expert reopens and grasps again; the miss is left out of
    /// the episode, the recovery kept, so that a learner sees what undoes a missed grasp.
    #[arg(long, default_value_t = 0.0)]
    pub deliberate_miss: f64,
    /// Robot only: the chance (0 to 1) that an episode's first approach heads 15 to 40 mm
    /// beside the toy, and the expert then moves over the toy at the approach height and
    /// grasps; the misaimed approach is left out of the episode, the correction kept, so that
    /// a learner sees what brings a gripper that is off the toy back over it.
    #[arg(long, default_value_t = 0.0)]
    pub misaim: f64,
    /// Stop after this many trials (rerun the same command to resume); the dataset is written
    /// when every task is done.
    #[arg(long)]
    pub max_trials: Option<usize>,
    /// The dataset folder.
    #[arg(long)]
    pub out: PathBuf,
}

/// Runs the collection and prints its summary.
pub fn run(args: &CollectArgs) -> Result<()> {
    anyhow::ensure!(
        args.track_noise_px.is_finite() && args.track_noise_px >= 0.0,
        "--track-noise-px must be a non-negative number"
    );
    anyhow::ensure!(
        args.track_noise_m.is_finite() && args.track_noise_m >= 0.0,
        "--track-noise-m must be a non-negative number"
    );
    sinkbench_bench::policy_spec::check_grip_rise(args.grip_rise)?;
    sinkbench_bench::action_noise::check(args.action_noise)?;
    anyhow::ensure!(
        args.action_noise == 0.0 || args.embodiment == EmbodimentKind::Robot,
        "--action-noise is for robot demonstrations: a human video has no actions to label\nhint: leave it out with --embodiment hand"
    );
    check_robot_chance(
        "--deliberate-miss",
        args.deliberate_miss,
        args.embodiment,
        "a missed first grasp",
        "a hand has no gripper to miss with",
    )?;
    check_robot_chance(
        "--misaim",
        args.misaim,
        args.embodiment,
        "a misaimed first approach",
        "the hand's videos show no corrections",
    )?;
    let assets = SimAssets::load_default().context("loading assets")?;
    let opts = CollectOptions {
        suites: args.suite.clone(),
        tasks: args.tasks.clone(),
        embodiment: args.embodiment,
        episodes_per_task: args.episodes_per_task,
        max_attempts: args.max_attempts.unwrap_or(2 * args.episodes_per_task + 2),
        seed: args.seed,
        track_noise_px: args.track_noise_px,
        track_noise_m: args.track_noise_m,
        task_episodes: args.task_episodes.iter().cloned().collect(),
        grip_rise: args.grip_rise,
        action_noise: args.action_noise,
        deliberate_miss: args.deliberate_miss,
        misaim: args.misaim,
    };
    let t0 = std::time::Instant::now();
    let s = collect(&opts, &assets, args.jobs, args.max_trials, &args.out)?;
    let secs = t0.elapsed().as_secs_f64();
    println!(
        "{:<40} {:>5} {:>8} {:>7}",
        "task", "kept", "dropped", "frames"
    );
    for (id, c) in &s.tasks {
        println!("{id:<40} {:>5} {:>8} {:>7}", c.kept, c.dropped, c.frames);
    }
    if !s.complete {
        println!("stopped after --max-trials; rerun the same command to resume");
    }
    println!(
        "{} episodes, {} frames in {}; {} trials run in {secs:.0} s ({:.1} trials/min)",
        s.episodes,
        s.frames,
        args.out.display(),
        s.trials_run,
        s.trials_run as f64 / secs * 60.0
    );
    Ok(())
}

/// `sinkbench dataset ...`: looking at a collected dataset.
#[derive(clap::Subcommand, Debug, Clone)]
pub enum DatasetCmd {
    /// Episodes, frames and instructions of a dataset.
    Info {
        /// The dataset folder.
        dir: PathBuf,
    },
    /// A contact sheet: episodes as rows, evenly spaced frames across, gripper pixel marked.
    Sheet {
        /// The dataset folder.
        dir: PathBuf,
        /// Episode indices (default: the first four).
        #[arg(long, value_delimiter = ',')]
        episodes: Vec<usize>,
        /// Frames per row.
        #[arg(long, default_value_t = 6)]
        frames: u32,
        /// Tile side (pixels).
        #[arg(long, default_value_t = 160)]
        tile: u32,
        /// The PNG to write.
        #[arg(long)]
        out: PathBuf,
    },
    /// One episode as an animated GIF with its labels.
    Gif {
        /// The dataset folder.
        dir: PathBuf,
        /// Episode index.
        #[arg(long, default_value_t = 0)]
        episode: usize,
        /// The GIF to write.
        #[arg(long)]
        out: PathBuf,
    },
}

/// Runs a dataset command.
pub fn dataset(cmd: &DatasetCmd) -> Result<()> {
    use sinkbench_bench::dataset::{read::Dataset, view};
    match cmd {
        DatasetCmd::Info { dir } => {
            let ds = Dataset::open(dir)?;
            println!(
                "{}: {} ({}), {} episodes, {} frames, {} instructions",
                dir.display(),
                ds.kind.robot_type(),
                ds.info["codebase_version"].as_str().unwrap_or("?"),
                ds.episodes.len(),
                ds.frames(),
                ds.tasks.len()
            );
            for t in &ds.tasks {
                println!("  {t}");
            }
        }
        DatasetCmd::Sheet {
            dir,
            episodes,
            frames,
            tile,
            out,
        } => {
            let ds = Dataset::open(dir)?;
            let eps: Vec<usize> = if episodes.is_empty() {
                (0..ds.episodes.len().min(4)).collect()
            } else {
                episodes.clone()
            };
            view::sheet(&ds, &eps, *frames, *tile)?.save(out)?;
            println!("wrote {}", out.display());
        }
        DatasetCmd::Gif { dir, episode, out } => {
            let ds = Dataset::open(dir)?;
            view::write_gif(&ds, *episode, out)?;
            println!("wrote {}", out.display());
        }
    }
    Ok(())
}

/// `TASK_ID=N`.
fn parse_task_episodes(s: &str) -> Result<(String, u32), String> {
    let (id, n) = s
        .split_once('=')
        .ok_or_else(|| format!("`{s}`: expected TASK_ID=N, e.g. human_pick_up_tape=120"))?;
    let n = n
        .parse()
        .map_err(|_| format!("`{s}`: the count `{n}` is not a whole number"))?;
    Ok((id.to_string(), n))
}

/// A robot-only chance per episode (`--deliberate-miss`, `--misaim`): between 0 and 1, and 0
/// for hand videos. `what` names what the chance gives an episode; `why_not_hand` says why a
/// hand cannot have it.
fn check_robot_chance(
    flag: &str,
    chance: f64,
    embodiment: EmbodimentKind,
    what: &str,
    why_not_hand: &str,
) -> Result<()> {
    anyhow::ensure!(
        (0.0..=1.0).contains(&chance),
        "{flag} {chance}: must be a chance between 0 and 1\nhint: 0.5 gives half the episodes {what}"
    );
    anyhow::ensure!(
        chance == 0.0 || embodiment == EmbodimentKind::Robot,
        "{flag} is for robot demonstrations: {why_not_hand}\nhint: leave it out with --embodiment hand"
    );
    Ok(())
}
