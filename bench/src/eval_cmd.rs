//! `sinkbench eval`, `compare`, `merge` and `report`: the command-line face of the runner.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::Arc;

use anyhow::{bail, Context, Result};
use clap::Args;
use sinkbench_bench::compare::{compare_runs, render, Verdict};
use sinkbench_bench::policy_spec::{ModelSettings, PolicySpec};
use sinkbench_bench::results::rows::{read_rows, TrialRow};
use sinkbench_bench::results::{agreement, plots, summary};
use sinkbench_bench::runner::{evaluate, select_tasks, EvalOptions};
use sinkbench_bench::trial::{RenderMode, TrialConfig};
use sinkbench_policies::prismatic::VlaOptions;
use sinkbench_sim::render::{Backend, Overlay};
use sinkbench_sim::SimAssets;
use sinkbench_tasks::spec::Reference;

/// Options of `sinkbench eval`.
#[derive(Args, Debug, Clone)]
pub struct EvalArgs {
    /// Suite file or folder (repeatable); default: the three suites under tasks/.
    #[arg(long = "suite")]
    pub suites: Vec<PathBuf>,
    /// Only tasks whose id matches (repeatable, globs allowed).
    #[arg(long = "task")]
    pub tasks: Vec<String>,
    /// Policy: scripted, zero, random, replay, remote, or an in-process checkpoint: openvla,
    /// ecot, ecot-gt, rad.
    #[arg(long, default_value = "scripted")]
    pub policy: String,
    /// Checkpoint: a Hugging Face checkpoint folder for openvla/ecot/ecot-gt/rad, a replay
    /// file for `replay`.
    #[arg(long)]
    pub checkpoint: Option<PathBuf>,
    /// Where in-process models run: cpu, cuda or cuda:N (CUDA needs the `cuda` feature).
    #[arg(long, default_value = "cpu")]
    pub device: String,
    /// Dataset statistics that un-normalize in-process models' actions.
    #[arg(long, default_value = "bridge_orig")]
    pub unnorm_key: String,
    /// ECoT's reasoning freezing: regenerate the whole chain every N steps (ECoT used 5).
    #[arg(long)]
    pub freeze_every: Option<u32>,
    /// Generation budget of in-process models (default: 7 for openvla, 1024 for the others).
    #[arg(long)]
    pub max_new_tokens: Option<usize>,
    /// In-process models: run the steps of up to N trials at once as one batch (pays on a GPU;
    /// set it to --jobs). Results do not depend on it on the CPU.
    #[arg(long, default_value_t = 1)]
    pub batch: usize,
    /// With --batch: milliseconds a step waits for other trials' steps (default 20).
    #[arg(long)]
    pub batch_wait_ms: Option<u64>,
    /// The scripted expert rises this far each step while it closes or opens the gripper,
    /// instead of standing still (m; at most 0.01): the expert `collect --grip-rise` records.
    #[arg(long, default_value_t = 0.0)]
    pub grip_rise: f64,
    /// openpi servers: actions played from each returned chunk before asking again (default:
    /// the whole chunk).
    #[arg(long)]
    pub replan_every: Option<usize>,
    /// Policy server URL for `remote` (repeatable; trials are spread over them):
    /// `http://HOST:8000/act` for OpenVLA's deploy.py, `ws://HOST:8000` for openpi servers.
    #[arg(long = "url")]
    pub urls: Vec<String>,
    /// Seconds a remote policy may take per step before the try fails.
    #[arg(long, default_value_t = 30.0)]
    pub timeout: f64,
    /// Trials per task.
    #[arg(long, default_value_t = 10)]
    pub trials: u32,
    /// Run seed: the trial layouts follow from it.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Trials run at once (default: the number of cores).
    #[arg(long)]
    pub jobs: Option<usize>,
    /// Output folder (default results/<policy>-seed<seed>).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Finish a run in --out, skipping the trials it holds.
    #[arg(long)]
    pub resume: bool,
    /// Run shard i of n (`--shard 0/4`); join shards with `sinkbench merge`.
    #[arg(long, value_parser = parse_shard)]
    pub shard: Option<(u32, u32)>,
    /// Do not write steps.jsonl.
    #[arg(long)]
    pub no_steps: bool,
    /// Also write each step's policy image to images/TASK/trialK/stepS.png (with steps.jsonl,
    /// a demonstration dataset).
    #[arg(long)]
    pub save_images: bool,
    /// Also write a captioned GIF per trial to videos/TASK/trialK.gif (the policy's view with
    /// its reasoning, at 5 Hz).
    #[arg(long)]
    pub video: bool,
    /// When to render: auto (when the policy looks or reasons), always, never.
    #[arg(long, default_value = "auto")]
    pub render: RenderMode,
    /// Graphics backend: auto, vulkan or gl.
    #[arg(long, default_value = "auto")]
    pub backend: Backend,
    /// SimplerEnv's visual matching: the real Toy Sink photograph
    /// (assets/simpler_bridge/overlays/bridge_sink.png) behind the robot and objects in the
    /// sink camera's view, for policies trained on real Bridge images.
    #[arg(long)]
    pub visual_matching: bool,
    /// Draw without shadows (one render pass a frame instead of two; faster on a CPU).
    #[arg(long)]
    pub no_shadows: bool,
}

/// `eval` as clap parses it, for [`EvalArgs::default`].
#[derive(clap::Parser)]
struct EvalOnly {
    #[command(flatten)]
    args: EvalArgs,
}

impl Default for EvalArgs {
    /// Clap's defaults: the one source of every default above.
    fn default() -> Self {
        use clap::Parser;
        EvalOnly::parse_from(["eval"]).args
    }
}

fn parse_shard(s: &str) -> Result<(u32, u32), String> {
    let (i, n) = s
        .split_once('/')
        .ok_or_else(|| format!("`{s}` is not i/n (e.g. 0/4)"))?;
    let (i, n): (u32, u32) = (
        i.trim()
            .parse()
            .map_err(|_| format!("bad shard index `{i}`"))?,
        n.trim()
            .parse()
            .map_err(|_| format!("bad shard count `{n}`"))?,
    );
    if n == 0 || i >= n {
        return Err(format!("shard {i}/{n}: it needs 0 <= i < n"));
    }
    Ok((i, n))
}

/// The three evaluation suites shipped in tasks/.
pub(crate) fn default_suites() -> Vec<PathBuf> {
    let dir = sinkbench_tasks::default_dir();
    ["compositional.yaml", "new_object.yaml", "new_scene.yaml"]
        .iter()
        .map(|f| dir.join(f))
        .collect()
}

/// Runs `sinkbench eval`; exits non-zero when a trial failed.
pub fn run(args: &EvalArgs) -> Result<()> {
    let assets = SimAssets::load_default()?;
    let model = ModelSettings {
        device: args.device.clone(),
        vla: VlaOptions {
            unnorm_key: args.unnorm_key.clone(),
            max_new_tokens: args.max_new_tokens,
            freeze_every: args.freeze_every,
            prompt_template: None,
        },
        replan_every: args.replan_every,
        batch: args.batch,
        batch_wait: args.batch_wait_ms.map(std::time::Duration::from_millis),
        grip_rise: args.grip_rise,
    };
    let spec = PolicySpec::with_model(
        &args.policy,
        args.checkpoint.as_ref(),
        &args.urls,
        args.timeout,
        &model,
    )?;
    let suites = if args.suites.is_empty() {
        default_suites()
    } else {
        args.suites.clone()
    };
    let out = args.out.clone().unwrap_or_else(|| {
        let mut name = format!("{}-seed{}", args.policy, args.seed);
        if let Some((i, n)) = args.shard {
            name.push_str(&format!("-shard{i}of{n}"));
        }
        PathBuf::from("results").join(name)
    });
    if (args.video || args.save_images) && args.render == RenderMode::Never {
        bail!("--video and --save-images need the camera images\nhint: drop `--render never`");
    }
    let jobs = args.jobs.unwrap_or_else(|| {
        std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1)
    });
    let opts = EvalOptions {
        suites,
        tasks: args.tasks.clone(),
        trials: args.trials,
        seed: args.seed,
        jobs,
        out: out.clone(),
        resume: args.resume,
        shard: args.shard,
        trial: TrialConfig {
            render: args.render,
            backend: args.backend,
            shadows: !args.no_shadows,
            keep_steps: !args.no_steps || args.save_images || args.video,
            keep_images: args.save_images,
            videos: args.video,
            overlay: if args.visual_matching {
                Some(Arc::new(Overlay::bridge_sink(&assets.dir)?))
            } else {
                None
            },
            ..Default::default()
        },
        args: sinkbench_bench::results::manifest::command_line(),
    };
    let report = evaluate(&opts, &spec, &assets)?;
    print!("{}", std::fs::read_to_string(out.join("summary.md"))?);
    let t = |f: fn(&TrialRow) -> f64| report.rows.iter().map(f).sum::<f64>();
    let steps: f64 = report
        .rows
        .iter()
        .map(|r| r.steps as f64)
        .sum::<f64>()
        .max(1.0);
    println!(
        "\n{} trials ({} run now, {} already done) -> {}\nper control step: physics {:.1} ms, render {:.1} ms, policy {:.1} ms, scoring {:.1} ms",
        report.rows.len(),
        report.ran,
        report.skipped,
        out.display(),
        t(|r| r.sim_s) * 1e3 / steps,
        t(|r| r.render_s) * 1e3 / steps,
        t(|r| r.policy_s) * 1e3 / steps,
        t(|r| r.score_s) * 1e3 / steps,
    );
    if report.failed > 0 {
        let first = report
            .rows
            .iter()
            .find(|r| r.failed())
            .map(|r| r.termination.clone())
            .unwrap_or_default();
        bail!(
            "{} of {} trials failed (first: {first}); see {}",
            report.failed,
            report.rows.len(),
            out.join("trials.csv").display()
        );
    }
    Ok(())
}

/// Options of `sinkbench compare`.
#[derive(Args, Debug, Clone)]
pub struct CompareArgs {
    /// The baseline run folder.
    pub a: PathBuf,
    /// The new run folder.
    pub b: PathBuf,
    /// Exit non-zero when B is significantly worse anywhere.
    #[arg(long)]
    pub fail_on_regression: bool,
    /// Change in score you want to be able to detect; smaller tests warn.
    #[arg(long, default_value_t = 0.3)]
    pub min_effect: f64,
}

/// Runs `sinkbench compare`.
pub fn compare(args: &CompareArgs) -> Result<()> {
    let a = read_rows(&args.a.join("trials.csv"))?;
    let b = read_rows(&args.b.join("trials.csv"))?;
    if a.is_empty() || b.is_empty() {
        bail!("both runs need a trials.csv with trials");
    }
    let cmp = compare_runs(&a, &b);
    if cmp.last().map(|c| c.n).unwrap_or(0) == 0 {
        bail!("the runs share no (task, trial, seed)\nhint: compare runs made with the same --seed and tasks");
    }
    print!("{}", render(&cmp, args.min_effect));
    let regressed: Vec<&str> = cmp
        .iter()
        .filter(|c| c.verdict == Verdict::Regressed)
        .map(|c| c.name.as_str())
        .collect();
    if args.fail_on_regression && !regressed.is_empty() {
        bail!("regressed: {}", regressed.join(", "));
    }
    Ok(())
}

/// Options of `sinkbench merge`.
#[derive(Args, Debug, Clone)]
pub struct MergeArgs {
    /// Output run folder.
    #[arg(long)]
    pub out: PathBuf,
    /// Shard run folders.
    pub shards: Vec<PathBuf>,
}

/// Joins shard outputs into one run.
pub fn merge(args: &MergeArgs) -> Result<()> {
    let assets = SimAssets::load_default()?;
    let n =
        sinkbench_bench::merge::merge_runs(&args.out, &args.shards, &default_suites(), &assets)?;
    println!(
        "merged {n} trials from {} shards into {}",
        args.shards.len(),
        args.out.display()
    );
    Ok(())
}

/// Options of `sinkbench report`.
#[derive(Args, Debug, Clone)]
pub struct ReportArgs {
    /// Run folders, one column each.
    pub runs: Vec<PathBuf>,
    /// Where to write report.md and the plots (default: the first run).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// The paper's policy name each run is compared with (`ECoT`, `ECoT-GT`, `RAD`, `RAD-A`),
    /// one per run in order; by default from the run's policy (`rad-a*` folders: RAD-A).
    #[arg(long, value_delimiter = ',')]
    pub references: Vec<String>,
    /// Add, for each pair of runs, the trials per task a difference of the observed size
    /// needs for p < 0.05 at 80% power.
    #[arg(long)]
    pub power: bool,
}

/// Tables (and plots) for several runs side by side.
pub fn report(args: &ReportArgs) -> Result<()> {
    if args.runs.is_empty() {
        bail!("name at least one run folder");
    }
    let assets = SimAssets::load_default()?;
    let mut runs = Vec::new();
    for r in &args.runs {
        let rows = read_rows(&r.join("trials.csv"))?;
        if rows.is_empty() {
            bail!(
                "{} holds no trials (no trials.csv, or an empty one)\nhint: name the folder `sinkbench eval --out` wrote",
                r.display()
            );
        }
        let label = r
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_else(|| "run".into());
        runs.push((label, rows));
    }
    let tasks = select_tasks(&default_suites(), &[], &assets)?;
    let refs: BTreeMap<String, Reference> = tasks
        .iter()
        .filter_map(|t| t.reference.clone().map(|r| (t.id.clone(), r)))
        .collect();
    if !args.references.is_empty() && args.references.len() != runs.len() {
        bail!(
            "--references names {} policies for {} runs: give one per run, in order",
            args.references.len(),
            runs.len()
        );
    }
    let keys: Vec<Option<String>> = runs
        .iter()
        .enumerate()
        .map(|(i, (label, rows))| {
            agreement::reference_key(label, rows, args.references.get(i).map(String::as_str))
        })
        .collect();
    let mut md = summary::markdown(&runs, &refs);
    md.push_str(&agreement::agreement_markdown(&runs, &keys, &refs));
    if args.power {
        md.push_str(&agreement::power_markdown(&runs));
    }
    let out = args.out.clone().unwrap_or_else(|| args.runs[0].clone());
    std::fs::create_dir_all(&out)?;
    std::fs::write(out.join("report.md"), &md)
        .with_context(|| format!("writing {}", out.display()))?;
    let plots = plots::write_axis_plots(&out, "report-axes", &runs)?;
    print!("{md}");
    for p in plots {
        eprintln!("wrote {}", p.display());
    }
    Ok(())
}
