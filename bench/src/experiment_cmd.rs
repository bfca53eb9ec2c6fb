//! `sinkbench experiment rad`: the command line of [`sinkbench_bench::experiment`].

use std::path::PathBuf;

use anyhow::Result;
use clap::{Args, Subcommand};
use sinkbench_bench::experiment::{report, run, ExperimentOptions, Scaling};
use sinkbench_bench::train::ModelSize;
use sinkbench_policies::ecot::ChainTags;
use sinkbench_sim::assets::SimAssets;
use sinkbench_tasks::spec::Axis;

/// Experiments.
#[derive(Subcommand, Debug)]
pub enum ExperimentCmd {
    /// The RAD paper's experiment: data, every arm trained and evaluated, the report.
    Rad(RadArgs),
}

/// `sinkbench experiment rad` options.
#[derive(Args, Debug)]
pub struct RadArgs {
    /// Small outputs (stages.jsonl, evals/, report.md, plots): commit them.
    #[arg(long, default_value = "results/rad")]
    pub out: PathBuf,
    /// Where the datasets go (regenerated from the seeds, never committed).
    #[arg(long, default_value = "data")]
    pub data: PathBuf,
    /// Where the checkpoints go (regenerated, never committed).
    #[arg(long, default_value = "checkpoints/rad")]
    pub checkpoints: PathBuf,
    /// Model size.
    #[arg(long = "config", value_enum, default_value = "small")]
    pub size: ModelSize,
    /// Training steps per model. 300 is chosen from the 600-step run's measured stages, on
    /// the machine at its slowest, so that the whole plan fits the 6-hour budget on a 2-core
    /// machine without a GPU (docs/experiment-rad.md, "The 6-hour run").
    #[arg(long, default_value_t = 300)]
    pub steps: usize,
    /// Frames per batch.
    #[arg(long, default_value_t = 16)]
    pub batch: usize,
    /// Model seeds of ecot, ecot-gt and rad (openvla and rad-a use the first).
    #[arg(long, value_delimiter = ',', default_value = "0,1")]
    pub seeds: Vec<u64>,
    /// Episodes per task of each dataset.
    #[arg(long, default_value_t = 20)]
    pub episodes_per_task: u32,
    /// Evaluation suites (default: the three axes).
    #[arg(long = "suite")]
    pub suites: Vec<PathBuf>,
    /// Evaluation task globs (default: all).
    #[arg(long = "task")]
    pub tasks: Vec<String>,
    /// Robot-suite task globs to collect (default: all).
    #[arg(long)]
    pub robot_tasks: Vec<String>,
    /// Human-suite task globs to collect (default: all).
    #[arg(long)]
    pub human_tasks: Vec<String>,
    /// Axes with a RAD-A model.
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "compositional,new_object,new_scene"
    )]
    pub rad_a_axes: Vec<Axis>,
    /// Trials per task per model.
    #[arg(long, default_value_t = 20)]
    pub trials: u32,
    /// Evaluation run seed (checked against every collected episode's).
    #[arg(long, default_value_t = 0)]
    pub eval_seed: u64,
    /// ECoT's reasoning freezing at evaluation (0: off).
    #[arg(long, default_value_t = 5)]
    pub freeze_every: u32,
    /// Cap on generated tokens at evaluation.
    #[arg(long)]
    pub max_new_tokens: Option<usize>,
    /// Parallel trials, batched into one model call a step (collection runs at most one job
    /// per core). 32 at once cost a third less than 8 here (docs/experiment-rad.md).
    #[arg(long, default_value_t = 32)]
    pub jobs: usize,
    /// cpu or cuda[:N].
    #[arg(long, default_value = "cpu")]
    pub device: String,
    /// The data-scaling study's factors over 1x for "pick up the tape" (the paper's Table
    /// II): ecot-gt and rad retrained with that many times its human videos; `none` skips it.
    #[arg(long, value_delimiter = ',', default_value = "2.5,6")]
    pub scaling: Vec<String>,
    /// The reasoning arms' chain (`train --chain`): the tags kept, or `full` for ECoT's
    /// eight. The default drops the plan and the REASONING sentences: fewer tokens to train
    /// on and to generate at every step (docs/experiment-rad.md).
    #[arg(
        long,
        value_parser = ChainTags::parse_list,
        default_value = "task,objects,subtask,move,gripper"
    )]
    pub chain: ChainTags,
    /// Train each model while the one before it is evaluated, two stages at once. No result
    /// changes. On a 2-core machine it does not pay: training alone keeps about 1.4 of the 2
    /// cores busy, but with both running each went at about half its own speed
    /// (docs/experiment-rad.md), so the default is one stage at a time.
    #[arg(long)]
    pub overlap: bool,
    /// Only rewrite OUT/report.md (an interim one while evaluations are still to run) from
    /// the evaluations in OUT: no data, training or evaluation.
    #[arg(long)]
    pub report_only: bool,
}

/// Runs `sinkbench experiment`.
pub fn run_cmd(cmd: &ExperimentCmd) -> Result<()> {
    let ExperimentCmd::Rad(a) = cmd;
    let dir = sinkbench_tasks::default_dir();
    let suites = if a.suites.is_empty() {
        crate::eval_cmd::default_suites()
    } else {
        a.suites.clone()
    };
    let opts = ExperimentOptions {
        out: a.out.clone(),
        data: a.data.clone(),
        checkpoints: a.checkpoints.clone(),
        robot_suite: dir.join("train/robot.yaml"),
        human_suite: dir.join("train/human.yaml"),
        collect_tasks: (a.robot_tasks.clone(), a.human_tasks.clone()),
        episodes_per_task: a.episodes_per_task,
        collect_seeds: (1000, 2000),
        size: a.size,
        steps: a.steps,
        batch: a.batch,
        seeds: a.seeds.clone(),
        suites,
        tasks: a.tasks.clone(),
        trials: a.trials,
        eval_seed: a.eval_seed,
        freeze_every: (a.freeze_every > 0).then_some(a.freeze_every),
        max_new_tokens: a.max_new_tokens,
        rad_a_axes: a.rad_a_axes.clone(),
        jobs: a.jobs,
        device: a.device.clone(),
        scaling: scaling(&a.scaling)?,
        chain: a.chain.recorded(),
        overlap: a.overlap,
    };
    if a.report_only {
        sinkbench_bench::experiment_plan::check_or_record(&opts)?;
        report(&opts, &SimAssets::load_default()?)?;
    } else {
        run(&opts, &SimAssets::load_default()?, true)?;
    }
    eprintln!("wrote {}", opts.out.join("report.md").display());
    Ok(())
}

/// `--scaling 2.5,6` or `none`.
fn scaling(words: &[String]) -> Result<Option<Scaling>> {
    if words.iter().any(|w| w == "none") {
        return Ok(None);
    }
    let factors = words
        .iter()
        .map(|w| match w.parse::<f64>() {
            Ok(f) if f > 1.0 && f.is_finite() => Ok(f),
            _ => Err(anyhow::anyhow!(
                "--scaling: `{w}` is not a factor above 1 (e.g. 2.5,6), nor `none`"
            )),
        })
        .collect::<Result<Vec<_>>>()?;
    Ok(Some(Scaling {
        factors,
        ..Scaling::tape()
    }))
}
