//! In-tree policies for tests and baselines: zero (hold still), random (seeded, inside the
//! bridge_orig q01..q99 box), and replay (actions from a JSON-lines file, e.g. a previous run's
//! steps.jsonl).

use std::path::Path;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use sha2::{Digest, Sha256};

use crate::error::{PolicyError, Result};
use crate::observation::Observation;
use crate::openvla::BRIDGE_ORIG;
use crate::policy::{EpisodeInfo, Policy, PolicyId, Step};

/// Holds still with the gripper open.
#[derive(Clone, Debug, Default)]
pub struct ZeroPolicy;

impl Policy for ZeroPolicy {
    fn id(&self) -> PolicyId {
        PolicyId {
            name: "zero".into(),
            checkpoint: None,
        }
    }
    fn reset(&mut self, _: &EpisodeInfo) -> Result<()> {
        Ok(())
    }
    fn act(&mut self, _: &Observation) -> Result<Step> {
        Ok(Step::action([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0]))
    }
}

/// Uniform random actions in the q01..q99 box and a random gripper, seeded by the trial seed.
#[derive(Clone, Debug)]
pub struct RandomPolicy {
    rng: ChaCha8Rng,
}

impl Default for RandomPolicy {
    fn default() -> Self {
        Self {
            rng: ChaCha8Rng::seed_from_u64(0),
        }
    }
}

impl Policy for RandomPolicy {
    fn id(&self) -> PolicyId {
        PolicyId {
            name: "random".into(),
            checkpoint: None,
        }
    }
    fn reset(&mut self, ep: &EpisodeInfo) -> Result<()> {
        self.rng = ChaCha8Rng::seed_from_u64(ep.trial_seed ^ 0x5241_4e44);
        Ok(())
    }
    fn act(&mut self, _: &Observation) -> Result<Step> {
        let mut a = [0.0; 7];
        for (i, v) in a.iter_mut().enumerate().take(6) {
            *v = self
                .rng
                .random_range(BRIDGE_ORIG.q01[i]..BRIDGE_ORIG.q99[i]);
        }
        a[6] = if self.rng.random_bool(0.5) { 1.0 } else { 0.0 };
        Ok(Step::action(a))
    }
}

/// One recorded action.
#[derive(Clone, Debug, serde::Deserialize)]
struct ReplayLine {
    task: Option<String>,
    trial: Option<u32>,
    action: [f64; 7],
}

/// Replays actions from a JSON-lines file, one `{"action": [7 floats]}` per line. Lines that
/// carry `task` and `trial` (as the runner's steps.jsonl does) replay per trial; others replay
/// for every trial. Past the end it holds still.
#[derive(Clone, Debug)]
pub struct ReplayPolicy {
    lines: Vec<ReplayLine>,
    current: Vec<[f64; 7]>,
    hash: String,
}

impl ReplayPolicy {
    /// Loads a replay file.
    pub fn load(path: &Path) -> Result<Self> {
        let bad = |message: String| PolicyError::Replay {
            path: path.display().to_string(),
            message,
        };
        let bytes = std::fs::read(path).map_err(|e| bad(e.to_string()))?;
        let text = String::from_utf8(bytes.clone()).map_err(|e| bad(e.to_string()))?;
        let mut lines = Vec::new();
        for (k, line) in text.lines().enumerate() {
            if line.trim().is_empty() {
                continue;
            }
            let l: ReplayLine =
                serde_json::from_str(line).map_err(|e| bad(format!("line {}: {e}", k + 1)))?;
            if l.action.iter().any(|v| !v.is_finite()) {
                return Err(bad(format!("line {}: non-finite action", k + 1)));
            }
            lines.push(l);
        }
        Ok(Self {
            lines,
            current: Vec::new(),
            hash: content_hash(&bytes),
        })
    }
}

impl Policy for ReplayPolicy {
    fn id(&self) -> PolicyId {
        PolicyId {
            name: "replay".into(),
            checkpoint: Some(self.hash.clone()),
        }
    }
    fn reset(&mut self, ep: &EpisodeInfo) -> Result<()> {
        self.current = self
            .lines
            .iter()
            .filter(|l| {
                l.task.as_deref().map(|t| t == ep.task).unwrap_or(true)
                    && l.trial.map(|t| t == ep.trial).unwrap_or(true)
            })
            .map(|l| l.action)
            .collect();
        Ok(())
    }
    fn act(&mut self, obs: &Observation) -> Result<Step> {
        Ok(Step::action(
            self.current
                .get(obs.step as usize)
                .copied()
                .unwrap_or([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0]),
        ))
    }
}

/// A short content hash (`sha256:` and the first 16 hex digits) for checkpoint ids.
pub fn content_hash(bytes: &[u8]) -> String {
    short_digest(&Sha256::digest(bytes))
}

/// `sha256:` and the first 16 hex digits of a sha256 digest.
pub fn short_digest(digest: &[u8]) -> String {
    let hex: String = digest.iter().take(8).map(|b| format!("{b:02x}")).collect();
    format!("sha256:{hex}")
}
