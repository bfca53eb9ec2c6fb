//! `sinkbench merge`: the outputs of `eval --shard i/n` runs joined into one run, its rows in
//! the work order of the suites the shards ran (read from their manifest.json), so that a
//! custom suite's merged trials.csv reads as an unsharded run's would.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use sinkbench_sim::SimAssets;

use crate::results::rows::{read_rows, write_rows, TrialRow};
use crate::results::summary;
use crate::runner::{select_tasks, sort_in_work_order};

/// The suites a run loaded and its task ids in work order, from its manifest.json; None when
/// it has none (or one from before suites were recorded).
fn manifest_suites(run: &Path) -> Result<Option<(Vec<PathBuf>, Vec<String>)>> {
    let Ok(text) = std::fs::read_to_string(run.join("manifest.json")) else {
        return Ok(None);
    };
    let v: serde_json::Value = serde_json::from_str(&text)
        .with_context(|| format!("parsing {}", run.join("manifest.json").display()))?;
    let suites: Vec<PathBuf> = v["suites"]
        .as_array()
        .map(|a| {
            a.iter()
                .filter_map(|s| s.as_str().map(PathBuf::from))
                .collect()
        })
        .unwrap_or_default();
    let ids: Vec<String> = v["tasks"]
        .as_array()
        .map(|a| {
            a.iter()
                .filter_map(|t| t["id"].as_str().map(str::to_string))
                .collect()
        })
        .unwrap_or_default();
    Ok((!suites.is_empty()).then_some((suites, ids)))
}

/// Joins `shards` into `out`; `default_suites` order the rows of shards without a manifest.
/// Returns the number of trials merged.
pub fn merge_runs(
    out: &Path,
    shards: &[PathBuf],
    default_suites: &[PathBuf],
    assets: &SimAssets,
) -> Result<usize> {
    let mut rows: Vec<TrialRow> = Vec::new();
    let mut steps = String::new();
    for s in shards {
        for r in read_rows(&s.join("trials.csv"))? {
            match rows.iter().find(|x| x.key() == r.key()) {
                Some(x) if x.seed != r.seed || x.policy != r.policy => bail!(
                    "{} trial {} differs between shards (seed or policy)",
                    r.task,
                    r.trial
                ),
                Some(_) => {}
                None => rows.push(r),
            }
        }
        if let Ok(t) = std::fs::read_to_string(s.join("steps.jsonl")) {
            steps.push_str(&t);
        }
    }
    if rows.is_empty() {
        bail!("no trials in {} shards", shards.len());
    }
    let first = shards.first().map(PathBuf::as_path).unwrap_or(out);
    let tasks = match manifest_suites(first)? {
        Some((suites, ids)) => {
            let mut t = select_tasks(&suites, &[], assets)?;
            if !ids.is_empty() {
                t.retain(|t| ids.contains(&t.id));
            }
            t
        }
        None => select_tasks(default_suites, &[], assets)?,
    };
    sort_in_work_order(&mut rows, &tasks);
    std::fs::create_dir_all(out)?;
    write_rows(&out.join("trials.csv"), &rows)?;
    if !steps.is_empty() {
        std::fs::write(out.join("steps.jsonl"), steps)?;
    }
    summary::write(out, &rows, &tasks)?;
    if let Ok(m) = std::fs::read_to_string(first.join("manifest.json")) {
        let mut v: serde_json::Value = serde_json::from_str(&m)?;
        v["shard"] = serde_json::json!(format!("merged from {}", shards.len()));
        v["n_trials"] = serde_json::json!(rows.len());
        std::fs::write(out.join("manifest.json"), serde_json::to_string_pretty(&v)?)?;
    }
    Ok(rows.len())
}
