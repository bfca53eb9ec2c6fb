//! A stage's wall clock that outlives its process. The experiment's stages run across sittings
//! (the end of a sitting kills the process; the next one resumes the stage from its last saved
//! step or trial), and stages.jsonl should hold what the stage cost in all, not its last
//! sitting. While a stage runs, a thread writes its seconds so far (those carried from earlier
//! processes plus this one's) to `stage-clock/STAGE.json` beside stages.jsonl every [`TICK`]; a
//! process that starts the same stage carries them on, so a kill loses at most one tick. Each
//! stage has its own file: a later process may run other stages first (regenerating the data a
//! killed evaluation needs) before it comes back to the killed one.
//!
//! An evaluation's file is committed with its trials (`.gitignore` lets `stage-clock/eval/`
//! through): on another machine the evaluation resumes from its committed trials, and its clock
//! from the time they took. A dataset's or a training's file stays local to its machine: its
//! progress (episodes, steps) does not travel, so on another machine the stage starts over from
//! nothing, and so does its clock.
//!
//! Two stages of one run may run at once (the next model's training beside the last one's
//! evaluation, [`crate::experiment`]), so a stage's wall time is no longer its own: each clock
//! also counts the seconds during which another clock of the same [`Lanes`] ran
//! (`shared_s`). With at most two at once, the run's wall time is the sum of its stages'
//! `wall_s` less half the sum of their `shared_s`.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::mpsc::{self, RecvTimeoutError, Sender};
use std::sync::{Arc, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use anyhow::Result;
use serde::{Deserialize, Serialize};

/// How often the running clock is written.
pub const TICK: Duration = Duration::from_secs(20);

/// The clocks' folder, beside stages.jsonl.
pub const DIR: &str = "stage-clock";

/// The clock file of `stage` under `dir`.
pub fn file(dir: &Path, stage: &str) -> PathBuf {
    dir.join(DIR).join(format!("{stage}.json"))
}

/// What the file holds.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Carried {
    /// The stage that runs.
    pub stage: String,
    /// Its wall seconds so far, over every process that ran it.
    pub wall_s: f64,
    /// How many processes ran it (this one included).
    pub sittings: u32,
    /// Of `wall_s`, the seconds another stage of the run ran beside it.
    #[serde(default)]
    pub shared_s: f64,
}

/// The stages of one run that are running now, in this process: what tells each clock how
/// long another ran beside it. Clones share one set.
#[derive(Clone, Debug, Default)]
pub struct Lanes(Arc<Mutex<LaneState>>);

#[derive(Debug, Default)]
struct LaneState {
    next: u64,
    /// When the set last changed (or was last read).
    since: Option<Instant>,
    /// Each running clock's seconds beside another, up to `since`.
    running: BTreeMap<u64, f64>,
}

impl LaneState {
    /// Credits the time since the last change to every running clock, if more than one ran.
    fn settle(&mut self, now: Instant) {
        if let (Some(t), true) = (self.since, self.running.len() >= 2) {
            let d = now.saturating_duration_since(t).as_secs_f64();
            for s in self.running.values_mut() {
                *s += d;
            }
        }
        self.since = Some(now);
    }
}

impl Lanes {
    fn state(&self) -> MutexGuard<'_, LaneState> {
        // The state is a few numbers, consistent after every statement: a panic elsewhere
        // leaves nothing half-changed.
        self.0.lock().unwrap_or_else(|e| e.into_inner())
    }

    fn enter(&self) -> u64 {
        let mut s = self.state();
        s.settle(Instant::now());
        let id = s.next;
        s.next += 1;
        s.running.insert(id, 0.0);
        id
    }

    /// Seconds clock `id` has run beside another so far.
    fn shared_s(&self, id: u64) -> f64 {
        let mut s = self.state();
        s.settle(Instant::now());
        s.running.get(&id).copied().unwrap_or(0.0)
    }

    fn leave(&self, id: u64) -> f64 {
        let mut s = self.state();
        s.settle(Instant::now());
        s.running.remove(&id).unwrap_or(0.0)
    }

    /// How many clocks run now.
    pub fn running(&self) -> usize {
        self.state().running.len()
    }
}

/// The clock of a running stage; [`StageClock::stop`] gives its whole time.
pub struct StageClock {
    path: PathBuf,
    carried: Carried,
    lanes: Lanes,
    id: u64,
    t0: Instant,
    stop: Sender<()>,
    ticker: JoinHandle<()>,
}

/// What an earlier process left for `stage` in `dir`, if it was running that stage.
pub fn carried(dir: &Path, stage: &str) -> Option<Carried> {
    let text = std::fs::read_to_string(file(dir, stage)).ok()?;
    let c: Carried = serde_json::from_str(&text).ok()?;
    (c.stage == stage && c.wall_s.is_finite() && c.wall_s >= 0.0).then_some(c)
}

fn write(path: &Path, c: &Carried) -> Result<()> {
    let tmp = path.with_extension("json.tmp");
    std::fs::write(&tmp, serde_json::to_string(c)?)?;
    std::fs::rename(tmp, path)?;
    Ok(())
}

impl StageClock {
    /// Starts (or carries on) `stage`'s clock in `dir`, one of the run's `lanes`.
    pub fn start(dir: &Path, stage: &str, lanes: &Lanes) -> Result<Self> {
        let path = file(dir, stage);
        std::fs::create_dir_all(path.parent().expect("a clock file has a folder"))?;
        let before = carried(dir, stage);
        let carried = Carried {
            stage: stage.to_string(),
            wall_s: before.as_ref().map_or(0.0, |c| c.wall_s),
            sittings: before.as_ref().map_or(1, |c| c.sittings + 1),
            shared_s: before.map_or(0.0, |c| c.shared_s),
        };
        write(&path, &carried)?;
        // The clock starts before it joins the lanes, and each reading takes the shared time
        // before the wall time: a stage's shared seconds never exceed its own.
        let t0 = Instant::now();
        let id = lanes.enter();
        let (stop, stopped) = mpsc::channel::<()>();
        let ticker = {
            let (path, mut c, lanes) = (path.clone(), carried.clone(), lanes.clone());
            let (base, base_shared) = (carried.wall_s, carried.shared_s);
            std::thread::spawn(move || loop {
                match stopped.recv_timeout(TICK) {
                    Err(RecvTimeoutError::Timeout) => {
                        c.shared_s = base_shared + lanes.shared_s(id);
                        c.wall_s = base + t0.elapsed().as_secs_f64();
                        // A failed write costs at most this tick on a later carry.
                        let _ = write(&path, &c);
                    }
                    _ => return,
                }
            })
        };
        Ok(StageClock {
            path,
            carried,
            lanes: lanes.clone(),
            id,
            t0,
            stop,
            ticker,
        })
    }

    /// Stops the clock and removes its file: the stage's whole wall seconds, its sittings
    /// and its seconds beside another stage.
    pub fn stop(self) -> Result<Carried> {
        let shared = self.lanes.leave(self.id);
        let wall = self.t0.elapsed().as_secs_f64();
        let _ = self.stop.send(());
        let _ = self.ticker.join();
        std::fs::remove_file(&self.path)?;
        Ok(Carried {
            wall_s: self.carried.wall_s + wall,
            shared_s: self.carried.shared_s + shared,
            ..self.carried
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let dir =
            std::env::temp_dir().join(format!("sinkbench-clock-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    #[test]
    fn a_stage_carries_the_time_an_earlier_process_left_and_no_other_does() {
        let dir = scratch("carry");
        // A process that ran train/x for 100 s and was killed left this.
        let left = Carried {
            stage: "train/x".into(),
            wall_s: 100.0,
            sittings: 1,
            shared_s: 40.0,
        };
        std::fs::create_dir_all(dir.join(DIR).join("train")).unwrap();
        write(&file(&dir, "train/x"), &left).unwrap();
        assert_eq!(carried(&dir, "eval/x"), None);

        let lanes = Lanes::default();
        let c = StageClock::start(&dir, "train/x", &lanes)
            .unwrap()
            .stop()
            .unwrap();
        assert_eq!((c.stage.as_str(), c.sittings), ("train/x", 2));
        assert!((100.0..101.0).contains(&c.wall_s), "{c:?}");
        assert_eq!(
            c.shared_s, 40.0,
            "alone now, it carries what it shared before"
        );
        assert!(
            !file(&dir, "train/x").exists(),
            "a stopped clock leaves no file"
        );

        // Another stage starts from nothing, and leaves the first's clock be.
        write(&file(&dir, "train/x"), &left).unwrap();
        let c = StageClock::start(&dir, "eval/x", &lanes)
            .unwrap()
            .stop()
            .unwrap();
        assert!(c.wall_s < 1.0, "{c:?}");
        assert_eq!(c.sittings, 1);
        assert_eq!(carried(&dir, "train/x"), Some(left));
        std::fs::remove_dir_all(dir).unwrap();
    }

    #[test]
    fn a_running_clock_is_on_disk_from_its_start() {
        let dir = scratch("start");
        let clock = StageClock::start(&dir, "data/robot", &Lanes::default()).unwrap();
        let c = carried(&dir, "data/robot").expect("written at start");
        assert_eq!((c.wall_s, c.sittings, c.shared_s), (0.0, 1, 0.0));
        clock.stop().unwrap();
        std::fs::remove_dir_all(dir).unwrap();
    }

    #[test]
    fn two_clocks_at_once_share_the_time_they_overlap_and_the_run_counts_it_once() {
        let dir = scratch("lanes");
        let lanes = Lanes::default();
        let t0 = Instant::now();
        let a = StageClock::start(&dir, "eval/a", &lanes).unwrap();
        std::thread::sleep(Duration::from_millis(60));
        let b = StageClock::start(&dir, "train/b", &lanes).unwrap();
        assert_eq!(lanes.running(), 2);
        std::thread::sleep(Duration::from_millis(120));
        let a = a.stop().unwrap();
        std::thread::sleep(Duration::from_millis(60));
        let b = b.stop().unwrap();
        let whole = t0.elapsed().as_secs_f64();
        assert_eq!(lanes.running(), 0);
        // Both were credited the one interval they ran together, from the same instants.
        assert_eq!(a.shared_s, b.shared_s);
        assert!(
            a.shared_s >= 0.12 && a.shared_s < a.wall_s.min(b.wall_s),
            "{a:?} {b:?}"
        );
        // The stages' sum less the overlap counted once is the span they covered.
        let union = a.wall_s + b.wall_s - (a.shared_s + b.shared_s) / 2.0;
        assert!(union <= whole && union > whole - 0.05, "{union} of {whole}");
        // A clock alone shares nothing.
        let c = StageClock::start(&dir, "report", &lanes)
            .unwrap()
            .stop()
            .unwrap();
        assert_eq!(c.shared_s, 0.0);
        std::fs::remove_dir_all(dir).unwrap();
    }
}
