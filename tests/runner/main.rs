//! The evaluation runner: results independent of --jobs, a killed run resumed equals an
//! uninterrupted one and another run's folder is refused, a failing policy fails only its
//! trials, remote policies lose no trial under injected faults, in-process models run batched
//! or not to the same steps, and reasoning scores, views and outputs mean what they say.

#[path = "../common.rs"]
mod common;
#[path = "../loopback.rs"]
mod loopback;
#[path = "../ws_loopback.rs"]
mod ws_loopback;

mod grip_rise;
mod models;
mod outputs;
mod reasoning;
mod remote;
mod resume;
mod views;

use std::path::{Path, PathBuf};

use sinkbench_bench::results::rows::TIME_COLUMNS;
use sinkbench_bench::runner::EvalOptions;
use sinkbench_bench::trial::{RenderMode, TrialConfig};

pub(crate) fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../tests/fixtures/tasks")
        .join(name)
}

pub(crate) fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("sinkbench-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

pub(crate) fn options(out: PathBuf, jobs: usize, trials: u32) -> EvalOptions {
    EvalOptions {
        suites: vec![fixture("runner.yaml")],
        tasks: vec![],
        trials,
        seed: 3,
        jobs,
        out,
        resume: false,
        shard: None,
        trial: TrialConfig {
            render: RenderMode::Never,
            ..Default::default()
        },
        args: vec![],
    }
}

/// trials.csv without its time columns.
pub(crate) fn timeless(path: &Path) -> String {
    std::fs::read_to_string(path.join("trials.csv"))
        .unwrap()
        .lines()
        .map(|l| {
            let cols: Vec<&str> = l.split(',').collect();
            cols[..cols.len() - TIME_COLUMNS].join(",")
        })
        .collect::<Vec<_>>()
        .join("\n")
}

pub(crate) fn sorted_lines(path: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .map(String::from)
        .collect();
    v.sort();
    v
}
