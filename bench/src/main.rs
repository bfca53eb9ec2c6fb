//! The `sinkbench` command line. Its main job, with no arguments, is `eval`: the default policy
//! (the scripted expert) on all three suites, 10 trials per task, into results/.

use anyhow::{Context, Result};
use clap::{Parser, Subcommand};

mod collect_cmd;
mod demo;
mod eval_cmd;
mod experiment_cmd;
mod train_cmd;
mod vla_cmd;

use sinkbench_bench::{render_cmd, tasks_cmd};

/// mimalloc keeps freed pages for reuse; glibc's malloc hands a training step's large buffers
/// back to the kernel and faults them in again on the next step (docs/training.md, Speed).
#[cfg(not(target_env = "msvc"))]
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

#[derive(Parser)]
#[command(
    name = "sinkbench",
    version,
    about = "Physics-simulated benchmark for robot reasoning policies"
)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand)]
enum Command {
    /// Evaluate a policy on task suites: trials in parallel, results in results/RUN.
    Eval(eval_cmd::EvalArgs),
    /// Compare two runs trial by trial (paired by seed), with a verdict per task and axis.
    Compare(eval_cmd::CompareArgs),
    /// Join the outputs of `eval --shard` runs.
    Merge(eval_cmd::MergeArgs),
    /// Record the scripted expert's demonstrations (robot or human hand) as a LeRobot dataset.
    Collect(collect_cmd::CollectArgs),
    /// Train a small OpenVLA-architecture model (openvla, ecot, ecot-gt, rad, rad-a recipes)
    /// on collected datasets, into a checkpoint `eval` runs.
    Train(train_cmd::TrainArgs),
    /// Run an experiment end to end, resumably (`experiment rad`: the RAD paper's).
    #[command(subcommand)]
    Experiment(experiment_cmd::ExperimentCmd),
    /// Look at a collected dataset: info, contact sheet, GIF.
    #[command(subcommand)]
    Dataset(collect_cmd::DatasetCmd),
    /// Tables for one or several runs side by side.
    Report(eval_cmd::ReportArgs),
    /// Pick an object from the counter and put it on the plate or in the sink, and report.
    SimDemo(demo::DemoArgs),
    /// Render the policy's view of a sampled episode, with depth, segmentation and truth.
    Render(render_cmd::RenderArgs),
    /// Run an OpenVLA-family checkpoint (openvla, ecot, ecot-gt, rad) on one image.
    Vla(vla_cmd::VlaArgs),
    /// Task-suite authoring tools.
    #[command(subcommand)]
    Tasks(tasks_cmd::TasksCmd),
}

/// Mesa's software drivers complain on every device when XDG_RUNTIME_DIR is unset (as on a
/// fresh machine or in CI); give them a private one, before any thread starts.
fn private_runtime_dir() {
    let set = std::env::var_os("XDG_RUNTIME_DIR")
        .map(|d| std::path::Path::new(&d).is_dir())
        .unwrap_or(false);
    if !set {
        let dir = std::env::temp_dir().join("sinkbench-xdg");
        if std::fs::create_dir_all(&dir).is_ok() {
            #[cfg(unix)]
            {
                use std::os::unix::fs::PermissionsExt;
                let _ = std::fs::set_permissions(&dir, std::fs::Permissions::from_mode(0o700));
            }
            std::env::set_var("XDG_RUNTIME_DIR", &dir);
        }
    }
}

fn main() -> Result<()> {
    // Before any thread starts: rendering and training free and refault large blocks
    // otherwise, and candle counts cores at every matrix product.
    sinkbench_bench::process::prepare();
    private_runtime_dir();
    let cli = Cli::parse();
    // The main job with no arguments finishes (or leaves alone) its previous run.
    let main_job = eval_cmd::EvalArgs {
        resume: true,
        ..Default::default()
    };
    match cli.command.unwrap_or(Command::Eval(main_job)) {
        Command::Eval(args) => eval_cmd::run(&args),
        Command::Compare(args) => eval_cmd::compare(&args),
        Command::Merge(args) => eval_cmd::merge(&args),
        Command::Report(args) => eval_cmd::report(&args),
        Command::Collect(args) => collect_cmd::run(&args),
        Command::Train(args) => train_cmd::run(&args),
        Command::Experiment(cmd) => experiment_cmd::run_cmd(&cmd),
        Command::Dataset(cmd) => collect_cmd::dataset(&cmd),
        Command::SimDemo(args) => demo::run(&args).context("sim-demo failed"),
        Command::Tasks(cmd) => tasks_cmd::run(&cmd),
        Command::Render(args) => render_cmd::run(&args),
        Command::Vla(args) => vla_cmd::run(&args),
    }
}
