//! trials.csv: one row per trial, with a stable, documented header (docs/results.md). The
//! columns after `subtask_agreement` are times, which vary between runs; everything before
//! them is a function of (task version, policy, seed) alone.

use std::fs::OpenOptions;
use std::io::Write;
use std::path::Path;

use anyhow::{Context, Result};
use serde::{Deserialize, Serialize};

/// One trial.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrialRow {
    /// Suite name.
    pub suite: String,
    /// Generalization axis.
    pub axis: String,
    /// Split (seen_in_human_data or unseen).
    pub split: String,
    /// Task id.
    pub task: String,
    /// Task version.
    pub task_version: u32,
    /// Trial index.
    pub trial: u32,
    /// Trial seed (from the run seed, the task and the trial).
    pub seed: u64,
    /// Policy name.
    pub policy: String,
    /// Checkpoint id (content hash), empty for none.
    pub checkpoint: String,
    /// Score with partial credit.
    pub score: f64,
    /// Whether the last stage was reached.
    pub success: bool,
    /// The last stage reached, empty for none.
    pub stage_reached: String,
    /// Control steps taken.
    pub steps: u32,
    /// `success`, `max_steps`, `policy_error: ...` or `sim_error: ...`.
    pub termination: String,
    /// Fraction of steps whose reasoning parsed (empty for policies that do not reason).
    pub parse_rate: Option<f64>,
    /// Mean GRIPPER POSITION error (px).
    pub gripper_error_px: Option<f64>,
    /// Mean VISIBLE OBJECTS precision.
    pub box_precision: Option<f64>,
    /// Mean VISIBLE OBJECTS recall.
    pub box_recall: Option<f64>,
    /// MOVE agreement.
    pub move_agreement: Option<f64>,
    /// SUBTASK agreement.
    pub subtask_agreement: Option<f64>,
    /// Wall time (s).
    pub wall_s: f64,
    /// Time in the policy (s).
    pub policy_s: f64,
    /// Time in the controller and physics (s).
    pub sim_s: f64,
    /// Time rendering (s).
    pub render_s: f64,
    /// Time scoring (s).
    pub score_s: f64,
}

/// Number of time columns at the end of a row.
pub const TIME_COLUMNS: usize = 5;

impl TrialRow {
    /// The key a trial is known by across runs and shards.
    pub fn key(&self) -> (String, u32) {
        (self.task.clone(), self.trial)
    }

    /// Whether the trial failed (policy or simulation error) rather than ran its course.
    pub fn failed(&self) -> bool {
        self.termination.starts_with("policy_error") || self.termination.starts_with("sim_error")
    }
}

/// Reads a trials.csv (empty when the file does not exist).
pub fn read_rows(path: &Path) -> Result<Vec<TrialRow>> {
    if !path.exists() {
        return Ok(Vec::new());
    }
    let mut r =
        csv::Reader::from_path(path).with_context(|| format!("reading {}", path.display()))?;
    let mut rows = Vec::new();
    for (k, row) in r.deserialize().enumerate() {
        let row: TrialRow = row.with_context(|| format!("{}: row {}", path.display(), k + 2))?;
        rows.push(row);
    }
    Ok(rows)
}

/// Cuts a partly written last line (a run killed while writing it) off a results file.
pub fn drop_partial_line(path: &Path) -> Result<()> {
    if !path.exists() {
        return Ok(());
    }
    let bytes = std::fs::read(path)?;
    if bytes.is_empty() || bytes.ends_with(b"\n") {
        return Ok(());
    }
    let keep = bytes
        .iter()
        .rposition(|b| *b == b'\n')
        .map(|i| i + 1)
        .unwrap_or(0);
    let f = OpenOptions::new().write(true).open(path)?;
    f.set_len(keep as u64)?;
    Ok(())
}

/// Appends rows to a trials.csv, writing the header if the file is new, and flushes.
pub fn append_rows(path: &Path, rows: &[TrialRow]) -> Result<()> {
    let new = !path.exists() || std::fs::metadata(path)?.len() == 0;
    let file = OpenOptions::new()
        .create(true)
        .append(true)
        .open(path)
        .with_context(|| format!("opening {}", path.display()))?;
    let mut w = csv::WriterBuilder::new().has_headers(new).from_writer(file);
    for r in rows {
        w.serialize(r)?;
    }
    w.flush()?;
    Ok(())
}

/// Rewrites a trials.csv with these rows (atomically: a temporary file, then a rename).
pub fn write_rows(path: &Path, rows: &[TrialRow]) -> Result<()> {
    let tmp = path.with_extension("csv.tmp");
    {
        let mut w = csv::Writer::from_path(&tmp)?;
        for r in rows {
            w.serialize(r)?;
        }
        w.flush()?;
    }
    std::fs::rename(&tmp, path)?;
    Ok(())
}

/// Appends JSON lines and flushes.
pub fn append_lines(path: &Path, lines: &[String]) -> Result<()> {
    let mut f = OpenOptions::new().create(true).append(true).open(path)?;
    for l in lines {
        writeln!(f, "{l}")?;
    }
    f.flush()?;
    Ok(())
}
