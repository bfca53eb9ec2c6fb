//! stages.jsonl: the record of each finished stage (wall time, processes, machine), and
//! running a stage only when it is not recorded as done, or when its regenerable output is
//! missing here and still needed.

use std::collections::BTreeMap;
use std::io::Write;
use std::path::Path;

use anyhow::{bail, Context, Result};

use crate::stage_clock::{Carried, Lanes, StageClock};

/// One line of stages.jsonl.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct StageRecord {
    /// `data/robot`, `train/ecot-s0`, `eval/ecot-s0`, `report`.
    pub stage: String,
    /// Wall seconds, over every sitting that ran it (see [`crate::stage_clock`]).
    pub wall_s: f64,
    /// How many processes ran it: more than one when a sitting ended within it and the next
    /// resumed it.
    #[serde(default = "one", skip_serializing_if = "is_one")]
    pub sittings: u32,
    /// Where it ran.
    pub machine: String,
    /// A dataset or a model made again on a machine that lacked it (same seeds, same bytes);
    /// the stage's first record keeps its cost.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub regenerated: bool,
    /// Of `wall_s`, the seconds another stage ran beside it (the next model's training beside
    /// this evaluation, or the other way round).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub shared_s: f64,
}

fn is_zero(x: &f64) -> bool {
    *x == 0.0
}

/// The wall seconds of the stages in `records`, and of the run they make: their sum less the
/// time two ran at once, counted once (at most two run at once, and each such second is in
/// both their records). Regenerated stages are left out: they are a fresh machine's extra
/// work, not the run's.
pub fn run_wall_s(records: &[StageRecord]) -> (f64, f64) {
    let first: Vec<&StageRecord> = records.iter().filter(|r| !r.regenerated).collect();
    let sum: f64 = first.iter().map(|r| r.wall_s).sum();
    let shared: f64 = first.iter().map(|r| r.shared_s).sum();
    (sum, sum - shared / 2.0)
}

fn one() -> u32 {
    1
}

fn is_one(n: &u32) -> bool {
    *n == 1
}

/// Every record of stages.jsonl, in order.
pub fn records(out: &Path) -> Result<Vec<StageRecord>> {
    let path = out.join("stages.jsonl");
    if !path.exists() {
        return Ok(Vec::new());
    }
    let text = std::fs::read_to_string(&path)?;
    let mut all = Vec::new();
    for (k, line) in text.lines().enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        match serde_json::from_str::<StageRecord>(line) {
            Ok(r) => all.push(r),
            // A line cut by a kill: the stage is redone (each resumes itself).
            Err(_) if k + 1 == text.lines().count() => {}
            Err(e) => bail!("{}:{}: {e}", path.display(), k + 1),
        }
    }
    Ok(all)
}

/// The stages done, each with its first record (what it cost).
pub(super) fn finished(out: &Path) -> Result<BTreeMap<String, StageRecord>> {
    let mut map = BTreeMap::new();
    for r in records(out)? {
        map.entry(r.stage.clone()).or_insert(r);
    }
    Ok(map)
}

/// Appends a stage's line to stages.jsonl: one write of the whole line, one writer at a
/// time, so that two stages ending together cannot interleave (a reader meanwhile sees at
/// worst a cut last line, which [`records`] skips).
fn record(out: &Path, clock: Carried, regenerated: bool) -> Result<()> {
    static WRITER: std::sync::Mutex<()> = std::sync::Mutex::new(());
    let machine = format!(
        "{} cores, {}",
        std::thread::available_parallelism().map_or(1, |n| n.get()),
        std::env::consts::ARCH
    );
    let line = serde_json::to_string(&StageRecord {
        stage: clock.stage,
        wall_s: clock.wall_s,
        sittings: clock.sittings,
        machine,
        regenerated,
        shared_s: clock.shared_s,
    })? + "\n";
    let _one = WRITER.lock().unwrap_or_else(|e| e.into_inner());
    let mut f = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(out.join("stages.jsonl"))?;
    f.write_all(line.as_bytes())?;
    f.sync_all()?;
    Ok(())
}

/// Runs `stage` unless stages.jsonl says it is done; whether it ran.
pub(super) fn stage(
    out: &Path,
    name: &str,
    lanes: &Lanes,
    log: bool,
    f: impl FnOnce() -> Result<()>,
) -> Result<bool> {
    regenerable(out, name, true, false, lanes, log, f)
}

/// Runs `stage` whose output (a dataset, a checkpoint) regenerates from its seeds: when it is
/// not recorded as done, or when it is but its output is not `present` on this machine and a
/// stage still to run `needed`s it. Whether it ran.
pub(super) fn regenerable(
    out: &Path,
    name: &str,
    present: bool,
    needed: bool,
    lanes: &Lanes,
    log: bool,
    f: impl FnOnce() -> Result<()>,
) -> Result<bool> {
    let done = finished(out)?.contains_key(name);
    if done && (present || !needed) {
        return Ok(false);
    }
    if log {
        let again = if done { " (regenerating)" } else { "" };
        crate::progress::println(&format!("experiment: {name}{again} ..."));
    }
    let clock = StageClock::start(out, name, lanes)?;
    f().with_context(|| format!("stage {name}"))?;
    record(out, clock.stop()?, done)?;
    Ok(true)
}
