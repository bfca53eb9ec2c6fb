//! `sinkbench tasks ls | validate | schema`: authoring tools for task suites.

use std::path::PathBuf;

use anyhow::{bail, Result};
use clap::Subcommand;
use sinkbench_sim::SimAssets;
use sinkbench_tasks::{load_tasks, validate};

/// Task authoring commands.
#[derive(Subcommand, Debug, Clone)]
pub enum TasksCmd {
    /// List suites and their tasks.
    Ls {
        /// Suite files or folders (default: the tasks/ folder).
        paths: Vec<PathBuf>,
    },
    /// Parse, resolve, sample 20 layouts per task and settle each for 1 s in physics.
    Validate {
        /// Suite files or folders (default: the tasks/ folder).
        paths: Vec<PathBuf>,
        /// Layouts sampled per task.
        #[arg(long, default_value_t = validate::LAYOUTS)]
        layouts: u32,
    },
    /// Print the JSON Schema of suite files (tasks/schema.json).
    Schema,
}

fn paths_or_default(paths: &[PathBuf]) -> Vec<PathBuf> {
    if paths.is_empty() {
        vec![sinkbench_tasks::default_dir()]
    } else {
        paths.to_vec()
    }
}

/// Runs a tasks subcommand.
pub fn run(cmd: &TasksCmd) -> Result<()> {
    match cmd {
        TasksCmd::Schema => {
            print!("{}", sinkbench_tasks::schema::suite_schema_json());
            Ok(())
        }
        TasksCmd::Ls { paths } => {
            let assets = SimAssets::load_default()?;
            for p in paths_or_default(paths) {
                let tasks = load_tasks(&p, &assets)?;
                let mut suite = String::new();
                for t in tasks {
                    if t.suite != suite {
                        suite = t.suite.clone();
                        println!("{suite}  ({})", t.path.display());
                    }
                    println!(
                        "  {:<34} v{:<2} {:<13} {:<18} {:>3} steps  \"{}\"",
                        t.id,
                        t.version,
                        t.axis.as_str(),
                        t.split.as_str(),
                        t.max_steps,
                        t.instruction
                    );
                }
            }
            Ok(())
        }
        TasksCmd::Validate { paths, layouts } => {
            let assets = SimAssets::load_default()?;
            let mut bad = 0;
            let mut total = 0;
            for p in paths_or_default(paths) {
                let tasks = load_tasks(&p, &assets)?;
                for r in validate::validate(&tasks, &assets, *layouts) {
                    total += 1;
                    if r.problems.is_empty() {
                        println!("ok    {}", r.task);
                    } else {
                        bad += 1;
                        println!("FAIL  {}", r.task);
                        for pr in r.problems.iter().take(5) {
                            println!("        {pr}");
                        }
                    }
                }
            }
            println!("{} passed, {bad} failed", total - bad);
            if bad > 0 {
                bail!("{bad} task(s) failed validation");
            }
            Ok(())
        }
    }
}
