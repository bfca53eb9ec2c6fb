//! summary.md and summary.csv: per task and per axis, the mean score with its 95% interval
//! (Wilson for success rates, bootstrap for partial-credit means), n, and the paper's
//! real-robot reference beside it. Tasks are rows grouped by axis; runs (policies) are columns.

use std::collections::{BTreeMap, BTreeSet};
use std::fmt::Write as _;
use std::path::Path;

use anyhow::Result;
use serde::Serialize;
use sinkbench_tasks::spec::Reference;
use sinkbench_tasks::Task;

use super::rows::TrialRow;
use crate::stats::score_interval;

/// One cell of the table: a run's trials of a task or an axis.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct Cell {
    /// Row level: `task`, `axis` or `all`.
    pub level: String,
    /// Axis (empty for all).
    pub axis: String,
    /// Task id (empty above task level).
    pub task: String,
    /// Run label (policy or folder).
    pub run: String,
    /// Trials.
    pub n: usize,
    /// Mean score.
    pub mean: f64,
    /// 95% interval, low.
    pub lo: f64,
    /// 95% interval, high.
    pub hi: f64,
    /// Success rate (last stage reached).
    pub success_rate: f64,
    /// Trials that failed (policy or simulation error).
    pub failed: usize,
}

fn cell(level: &str, axis: &str, task: &str, run: &str, rows: &[&TrialRow]) -> Cell {
    let scores: Vec<f64> = rows.iter().map(|r| r.score).collect();
    let (mean, lo, hi) = score_interval(&scores);
    let n = rows.len();
    Cell {
        level: level.into(),
        axis: axis.into(),
        task: task.into(),
        run: run.into(),
        n,
        mean,
        lo,
        hi,
        success_rate: if n == 0 {
            0.0
        } else {
            rows.iter().filter(|r| r.success).count() as f64 / n as f64
        },
        failed: rows.iter().filter(|r| r.failed()).count(),
    }
}

/// Every cell for several runs: per task, per axis and overall.
pub fn cells(runs: &[(String, Vec<TrialRow>)]) -> Vec<Cell> {
    let mut order: Vec<(String, String)> = Vec::new();
    for (_, rows) in runs {
        for r in rows {
            let k = (r.axis.clone(), r.task.clone());
            if !order.contains(&k) {
                order.push(k);
            }
        }
    }
    let mut axes: Vec<String> = Vec::new();
    for (a, _) in &order {
        if !axes.contains(a) {
            axes.push(a.clone());
        }
    }
    // An aggregate of a run that lacks some of its tasks (a RAD-A model scored on its own
    // axis, a scaled one on one task) would be a mean over other tasks than its
    // neighbours': it is left empty.
    let has: Vec<BTreeSet<&str>> = runs
        .iter()
        .map(|(_, rows)| rows.iter().map(|r| r.task.as_str()).collect())
        .collect();
    let covers = |k: usize, axis: Option<&String>| {
        order
            .iter()
            .filter(|(a, _)| axis.is_none_or(|x| a == x))
            .all(|(_, task)| has[k].contains(task.as_str()))
    };
    let mut out = Vec::new();
    for axis in &axes {
        for (a, task) in order.iter().filter(|(a, _)| a == axis) {
            for (run, rows) in runs {
                let rs: Vec<&TrialRow> = rows.iter().filter(|r| &r.task == task).collect();
                out.push(cell("task", a, task, run, &rs));
            }
        }
        for (k, (run, rows)) in runs.iter().enumerate() {
            let whole = covers(k, Some(axis));
            let rs: Vec<&TrialRow> = rows.iter().filter(|r| whole && &r.axis == axis).collect();
            out.push(cell("axis", axis, "", run, &rs));
        }
    }
    for (k, (run, rows)) in runs.iter().enumerate() {
        let whole = covers(k, None);
        let rs: Vec<&TrialRow> = rows.iter().filter(|_| whole).collect();
        out.push(cell("all", "", "", run, &rs));
    }
    out
}

fn reference_text(r: Option<&Reference>) -> String {
    match r {
        None => String::new(),
        Some(r) => r
            .scores
            .iter()
            .map(|(k, v)| format!("{k} {:.2}", v / r.trials.max(1) as f64))
            .collect::<Vec<_>>()
            .join(", "),
    }
}

fn fmt_cell(c: &Cell) -> String {
    if c.n == 0 {
        return "-".into();
    }
    let failed = if c.failed > 0 {
        format!(" ({} failed)", c.failed)
    } else {
        String::new()
    };
    format!("{:.2} [{:.2}, {:.2}]{failed}", c.mean, c.lo, c.hi)
}

/// The markdown table for several runs; `references` maps task ids to the paper's results.
pub fn markdown(
    runs: &[(String, Vec<TrialRow>)],
    references: &BTreeMap<String, Reference>,
) -> String {
    let cells = cells(runs);
    let mut s = String::new();
    let names: Vec<&str> = runs.iter().map(|(n, _)| n.as_str()).collect();
    let _ = writeln!(
        s,
        "Mean score with partial credit and its 95% interval (Wilson for 0/1 scores, bootstrap otherwise).\n"
    );
    let _ = writeln!(
        s,
        "| axis | task | n | {} | paper, real robot |",
        names.join(" | ")
    );
    let _ = writeln!(s, "|---|---|---|{}---|", "---|".repeat(names.len()));
    let mut i = 0;
    while i < cells.len() {
        let group = &cells[i..i + runs.len()];
        let c0 = &group[0];
        let values: Vec<String> = group.iter().map(fmt_cell).collect();
        let n = group.iter().map(|c| c.n).max().unwrap_or(0);
        let (axis, task, paper) = match c0.level.as_str() {
            "task" => (
                c0.axis.clone(),
                c0.task.clone(),
                reference_text(references.get(&c0.task)),
            ),
            "axis" => (
                format!("**{}**", c0.axis),
                "**all tasks**".into(),
                String::new(),
            ),
            _ => ("**all**".into(), String::new(), String::new()),
        };
        let _ = writeln!(
            s,
            "| {axis} | {task} | {n} | {} | {paper} |",
            values.join(" | ")
        );
        i += runs.len();
    }
    s
}

/// Writes summary.md and summary.csv for one run.
pub fn write(out: &Path, rows: &[TrialRow], tasks: &[Task]) -> Result<()> {
    let label = rows
        .first()
        .map(|r| r.policy.clone())
        .unwrap_or_else(|| "policy".into());
    let runs = vec![(label, rows.to_vec())];
    let refs: BTreeMap<String, Reference> = tasks
        .iter()
        .filter_map(|t| t.reference.clone().map(|r| (t.id.clone(), r)))
        .collect();
    std::fs::write(out.join("summary.md"), markdown(&runs, &refs))?;
    let mut w = csv::Writer::from_path(out.join("summary.csv"))?;
    for c in cells(&runs) {
        w.serialize(c)?;
    }
    w.flush()?;
    Ok(())
}
