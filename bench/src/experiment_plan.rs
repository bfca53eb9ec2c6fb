//! The experiment's plan, kept beside its stages: `OUT/plan.json`.
//!
//! [`crate::experiment::run`] skips every stage that `OUT/stages.jsonl` records as done, so a
//! folder holds one run only if every sitting asks for the same run. The plan is what makes
//! a run what it is (datasets, model size and steps, seeds, suites, trials, the scaling study,
//! the chain), not where it writes nor how many trials run at once. The first command on a
//! folder writes it; every later one, `--report-only` included, must ask for the same plan,
//! or stops before touching anything and names each option that differs.

use std::collections::BTreeMap;
use std::path::Path;

use anyhow::{bail, Context, Result};
use serde_json::Value;

use crate::experiment::ExperimentOptions;

/// The file, under OUT.
pub const PLAN_FILE: &str = "plan.json";

/// The plan of `opts`, as recorded: one JSON value per option. Suite paths are recorded
/// relative to the task suites' folder when under it, so a plan reads the same on every
/// machine.
pub fn plan(opts: &ExperimentOptions) -> BTreeMap<String, Value> {
    let real = |p: &Path| std::fs::canonicalize(p).unwrap_or_else(|_| p.to_path_buf());
    let tasks_dir = real(&sinkbench_tasks::default_dir());
    let path = |p: &Path| -> Value {
        let p = real(p);
        let shown = p.strip_prefix(&tasks_dir).unwrap_or(&p);
        Value::String(shown.display().to_string())
    };
    let entries = [
        ("robot_suite", path(&opts.robot_suite)),
        ("human_suite", path(&opts.human_suite)),
        ("robot_tasks", serde_json::json!(opts.collect_tasks.0)),
        ("human_tasks", serde_json::json!(opts.collect_tasks.1)),
        (
            "episodes_per_task",
            serde_json::json!(opts.episodes_per_task),
        ),
        ("collect_seeds", serde_json::json!(opts.collect_seeds)),
        ("config", serde_json::json!(opts.size)),
        ("steps", serde_json::json!(opts.steps)),
        ("batch", serde_json::json!(opts.batch)),
        ("seeds", serde_json::json!(opts.seeds)),
        (
            "suites",
            Value::Array(opts.suites.iter().map(|p| path(p)).collect()),
        ),
        ("tasks", serde_json::json!(opts.tasks)),
        ("trials", serde_json::json!(opts.trials)),
        ("eval_seed", serde_json::json!(opts.eval_seed)),
        ("freeze_every", serde_json::json!(opts.freeze_every)),
        ("max_new_tokens", serde_json::json!(opts.max_new_tokens)),
        ("rad_a_axes", serde_json::json!(opts.rad_a_axes)),
        ("scaling", serde_json::json!(opts.scaling)),
        ("chain", serde_json::json!(opts.chain)),
    ];
    entries
        .into_iter()
        .map(|(k, v)| (k.to_string(), v))
        .collect()
}

/// Writes OUT/plan.json if the folder has none; otherwise checks that `opts` asks for the
/// plan it records, and fails naming every option that differs (with the recorded value and
/// the asked one) and what to do.
pub fn check_or_record(opts: &ExperimentOptions) -> Result<()> {
    let file = opts.out.join(PLAN_FILE);
    let asked = plan(opts);
    if !file.exists() {
        std::fs::create_dir_all(&opts.out)?;
        let text = serde_json::to_string_pretty(&asked)? + "\n";
        std::fs::write(&file, text).with_context(|| format!("writing {}", file.display()))?;
        return Ok(());
    }
    let text =
        std::fs::read_to_string(&file).with_context(|| format!("reading {}", file.display()))?;
    let recorded: BTreeMap<String, Value> =
        serde_json::from_str(&text).with_context(|| format!("{}: not a plan", file.display()))?;
    let mut diffs = Vec::new();
    for (key, want) in &asked {
        match recorded.get(key) {
            Some(have) if have == want => {}
            Some(have) => diffs.push(format!("{key}: the run has {have}, this command {want}")),
            None => diffs.push(format!("{key}: the run has none, this command {want}")),
        }
    }
    for key in recorded.keys().filter(|k| !asked.contains_key(*k)) {
        diffs.push(format!(
            "{key}: recorded, but not an option of this version"
        ));
    }
    if !diffs.is_empty() {
        bail!(
            "{} holds a run with another plan ({}):\n  {}\nhint: give the options of that run, \
             or another --out for a new one",
            opts.out.display(),
            file.display(),
            diffs.join("\n  ")
        );
    }
    Ok(())
}
