//! The policy interface the runner drives: `reset` at the start of each trial, `act` once per
//! 5 Hz control step. One policy value serves one trial at a time; the runner builds a fresh
//! one for each parallel trial.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use crate::ecot::{ChainTags, Reasoning};
use crate::error::Result;
use crate::observation::Observation;
use crate::task::TaskPlan;

/// A policy's stable identity, written into every result row.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct PolicyId {
    /// Stable name, e.g. `scripted`, `random`, `remote`, `ecot`.
    pub name: String,
    /// Content hash of the checkpoint (or configuration) that makes the policy what it is.
    pub checkpoint: Option<String>,
}

/// What a policy learns at the start of a trial.
#[derive(Clone, Debug)]
pub struct EpisodeInfo {
    /// Task id.
    pub task: String,
    /// The instruction, as the task states it.
    pub instruction: String,
    /// Run seed.
    pub seed: u64,
    /// Trial index.
    pub trial: u32,
    /// The trial's own seed (what a random policy seeds from).
    pub trial_seed: u64,
    /// Control frequency (Hz).
    pub control_hz: f64,
    /// The task's plan, for privileged policies only.
    pub plan: Option<TaskPlan>,
}

/// A policy's answer for one control step.
#[derive(Clone, Debug, Default)]
pub struct Step {
    /// Bridge action `[dx, dy, dz, droll, dpitch, dyaw, gripper]` (metres, radians; gripper
    /// 1 = open, 0 = closed).
    pub action: [f64; 7],
    /// The reasoning chain, for reasoning policies.
    pub reasoning: Option<Reasoning>,
    /// The raw text the policy generated, when it generates text.
    pub raw_text: Option<String>,
    /// Anything else worth recording (latency, plan stage...).
    pub info: BTreeMap<String, serde_json::Value>,
}

impl Step {
    /// A step with this action and nothing else.
    pub fn action(action: [f64; 7]) -> Self {
        Step {
            action,
            ..Default::default()
        }
    }

    /// Rejects non-finite actions.
    pub fn validate(&self) -> Result<()> {
        match self.action.iter().position(|v| !v.is_finite()) {
            Some(i) => Err(crate::PolicyError::InvalidAction(format!(
                "component {i} is {}",
                self.action[i]
            ))),
            None => Ok(()),
        }
    }
}

/// A policy: maps observations to Bridge actions, optionally with reasoning.
pub trait Policy: Send {
    /// The policy's identity.
    fn id(&self) -> PolicyId;

    /// Whether observations must carry [`crate::Privileged`] state and the episode a plan.
    fn needs_privileged(&self) -> bool {
        false
    }

    /// Whether the policy looks at the camera images (default: unless it reads privileged
    /// state). The runner draws colour only for policies that look, or when images are kept.
    fn looks(&self) -> bool {
        !self.needs_privileged()
    }

    /// Whether the policy reasons (its steps go to steps.jsonl by default).
    fn reasons(&self) -> bool {
        false
    }

    /// The tags of the chain the policy writes, against which its parse rate is scored
    /// (default: all eight of ECoT's; an in-tree model trained on a shorter chain says which).
    fn chain_tags(&self) -> ChainTags {
        ChainTags::full()
    }

    /// Starts a trial.
    fn reset(&mut self, episode: &EpisodeInfo) -> Result<()>;

    /// The next step.
    fn act(&mut self, obs: &Observation) -> Result<Step>;
}
