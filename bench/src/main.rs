//! The `sinkbench` command line. Until the evaluation runner exists its main job is `sim-demo`:
//! a scripted pick and place through the Bridge 7-D controller, printed stage by stage.

use anyhow::{Context, Result};
use clap::{Parser, Subcommand};

mod demo;
mod render_cmd;
mod tasks_cmd;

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
    /// Pick an object from the counter and put it on the plate or in the sink, and report.
    SimDemo(demo::DemoArgs),
    /// Render the policy's view of a sampled episode, with depth, segmentation and truth.
    Render(render_cmd::RenderArgs),
    /// Task-suite authoring tools.
    #[command(subcommand)]
    Tasks(tasks_cmd::TasksCmd),
}

fn main() -> Result<()> {
    let cli = Cli::parse();
    match cli
        .command
        .unwrap_or(Command::SimDemo(demo::DemoArgs::default()))
    {
        Command::SimDemo(args) => demo::run(&args).context("sim-demo failed"),
        Command::Tasks(cmd) => tasks_cmd::run(&cmd),
        Command::Render(args) => render_cmd::run(&args),
    }
}
