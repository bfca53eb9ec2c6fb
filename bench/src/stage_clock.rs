//! A stage's wall clock that outlives its process. The experiment's stages run across sittings
//! (the end of a sitting kills the process; the next one resumes the stage from its last saved
//! step or trial), and stages.jsonl should hold what the stage cost in all, not its last
//! sitting. While a stage runs, a thread writes its seconds so far (those carried from earlier
//! processes plus this one's) to `stage-clock/STAGE.json` beside stages.jsonl every [`TICK`]; a
//! process that starts the same stage carries them on, so a kill loses at most one tick. Each
//! stage has its own file: a later process may run other stages first (regenerating the data a
//! killed evaluation needs) before it comes back to the killed one.
//!
//! The file is local to a machine (it is not committed): on another machine the stage starts
//! over from nothing, and so does its clock.

use std::path::{Path, PathBuf};
use std::sync::mpsc::{self, RecvTimeoutError, Sender};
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
}

/// The clock of a running stage; [`StageClock::stop`] gives its whole time.
pub struct StageClock {
    path: PathBuf,
    carried: Carried,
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
    /// Starts (or carries on) `stage`'s clock in `dir`.
    pub fn start(dir: &Path, stage: &str) -> Result<Self> {
        let path = file(dir, stage);
        std::fs::create_dir_all(path.parent().expect("a clock file has a folder"))?;
        let before = carried(dir, stage);
        let carried = Carried {
            stage: stage.to_string(),
            wall_s: before.as_ref().map_or(0.0, |c| c.wall_s),
            sittings: before.map_or(1, |c| c.sittings + 1),
        };
        write(&path, &carried)?;
        let t0 = Instant::now();
        let (stop, stopped) = mpsc::channel::<()>();
        let ticker = {
            let (path, mut c) = (path.clone(), carried.clone());
            let base = carried.wall_s;
            std::thread::spawn(move || loop {
                match stopped.recv_timeout(TICK) {
                    Err(RecvTimeoutError::Timeout) => {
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
            t0,
            stop,
            ticker,
        })
    }

    /// Stops the clock and removes its file: the stage's whole wall seconds and its sittings.
    pub fn stop(self) -> Result<Carried> {
        let _ = self.stop.send(());
        let _ = self.ticker.join();
        std::fs::remove_file(&self.path)?;
        Ok(Carried {
            wall_s: self.carried.wall_s + self.t0.elapsed().as_secs_f64(),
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
        };
        std::fs::create_dir_all(dir.join(DIR).join("train")).unwrap();
        write(&file(&dir, "train/x"), &left).unwrap();
        assert_eq!(carried(&dir, "eval/x"), None);

        let c = StageClock::start(&dir, "train/x").unwrap().stop().unwrap();
        assert_eq!((c.stage.as_str(), c.sittings), ("train/x", 2));
        assert!((100.0..101.0).contains(&c.wall_s), "{c:?}");
        assert!(
            !file(&dir, "train/x").exists(),
            "a stopped clock leaves no file"
        );

        // Another stage starts from nothing, and leaves the first's clock be.
        write(&file(&dir, "train/x"), &left).unwrap();
        let c = StageClock::start(&dir, "eval/x").unwrap().stop().unwrap();
        assert!(c.wall_s < 1.0, "{c:?}");
        assert_eq!(c.sittings, 1);
        assert_eq!(carried(&dir, "train/x"), Some(left));
        std::fs::remove_dir_all(dir).unwrap();
    }

    #[test]
    fn a_running_clock_is_on_disk_from_its_start() {
        let dir = scratch("start");
        let clock = StageClock::start(&dir, "data/robot").unwrap();
        let c = carried(&dir, "data/robot").expect("written at start");
        assert_eq!((c.wall_s, c.sittings), (0.0, 1));
        clock.stop().unwrap();
        std::fs::remove_dir_all(dir).unwrap();
    }
}
