//! `cargo bench --bench suites`: evaluates the default policy (the scripted expert) on the three
//! suites and prints criterion-style success tables; `--save-baseline NAME` keeps the trials
//! in results/baselines/NAME, `--baseline NAME` compares against them, paired by seed.
//!
//! Under `cargo test` (no `--bench`) it only runs one trial of one task. Options after `--`:
//! `--trials N` (default 10), `--jobs N`, `--render auto|always|never`
//! (default never: success only), `--save-baseline NAME`, `--baseline NAME`, and task-id
//! globs to narrow the run.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use sinkbench_bench::compare::bench_table;
use sinkbench_bench::policy_spec::PolicySpec;
use sinkbench_bench::results::rows::{read_rows, write_rows};
use sinkbench_bench::runner::{evaluate, EvalOptions};
use sinkbench_bench::trial::{RenderMode, TrialConfig};
use sinkbench_sim::SimAssets;

fn main() -> Result<()> {
    // As the sinkbench binary does.
    sinkbench_sim::render::keep_freed_memory();
    // `cargo test` runs bench targets without `--bench`: then, as criterion does, only check
    // that the benchmark works (one trial of one task), not the whole evaluation.
    let benching = std::env::args().any(|a| a == "--bench");
    let mut args = std::env::args().skip(1);
    let (mut trials, mut jobs, mut render) =
        (if benching { 10u32 } else { 1 }, None, RenderMode::Never);
    let (mut save, mut baseline, mut globs) = (None, None, Vec::new());
    while let Some(a) = args.next() {
        let mut value = || args.next().with_context(|| format!("{a} needs a value"));
        match a.as_str() {
            "--bench" => {}
            "--trials" => trials = value()?.parse()?,
            "--jobs" => jobs = Some(value()?.parse()?),
            "--render" => {
                render = match value()?.as_str() {
                    "auto" => RenderMode::Auto,
                    "always" => RenderMode::Always,
                    "never" => RenderMode::Never,
                    other => bail!("--render {other}: use auto, always or never"),
                }
            }
            "--save-baseline" => save = Some(value()?),
            "--baseline" => baseline = Some(value()?),
            other if other.starts_with("--") => bail!("unknown option {other}"),
            glob => globs.push(glob.to_string()),
        }
    }
    if !benching && globs.is_empty() {
        globs.push("put_bottle_on_plate".into());
    }
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let tasks = root.join("tasks");
    let out = root.join("target").join("sinkbench-bench");
    let _ = std::fs::remove_dir_all(&out);
    let opts = EvalOptions {
        suites: ["compositional.yaml", "new_object.yaml", "new_scene.yaml"]
            .iter()
            .map(|f| tasks.join(f))
            .collect(),
        tasks: globs,
        trials,
        seed: 0,
        jobs: jobs.unwrap_or_else(|| {
            std::thread::available_parallelism()
                .map(|n| n.get())
                .unwrap_or(1)
        }),
        out: out.clone(),
        resume: false,
        shard: None,
        trial: TrialConfig {
            render,
            ..Default::default()
        },
        args: std::env::args().collect(),
    };
    let assets = SimAssets::load_default()?;
    let spec = PolicySpec::new("scripted", None, &[], 30.0)?;
    let t = std::time::Instant::now();
    let report = evaluate(&opts, &spec, &assets)?;
    let baselines = root.join("results").join("baselines");
    let base_rows = match &baseline {
        Some(name) => {
            let p: PathBuf = baselines.join(name).join("trials.csv");
            if !p.exists() {
                bail!(
                    "no baseline `{name}` in {}\nhint: make one with --save-baseline {name}",
                    baselines.display()
                );
            }
            Some(read_rows(&p)?)
        }
        None => None,
    };
    print!("{}", bench_table(&report.rows, base_rows.as_deref()));
    println!(
        "\n{} trials in {:.1} s ({:.2} trials/s on {} jobs)",
        report.rows.len(),
        t.elapsed().as_secs_f64(),
        report.rows.len() as f64 / t.elapsed().as_secs_f64(),
        opts.jobs
    );
    if let Some(name) = save {
        let dir = baselines.join(&name);
        std::fs::create_dir_all(&dir)?;
        write_rows(&dir.join("trials.csv"), &report.rows)?;
        println!("saved baseline `{name}` in {}", dir.display());
    }
    Ok(())
}
