//! Typed errors of policies. A policy error fails the trial it happened in, never the run: the
//! runner records the message as the trial's termination reason.

use thiserror::Error;

/// What can go wrong when asking a policy for an action.
#[derive(Debug, Error)]
pub enum PolicyError {
    /// The policy needs privileged state the observation lacks.
    #[error("policy `{policy}` needs privileged state, but the observation has none")]
    NeedsPrivileged {
        /// Policy id.
        policy: String,
    },
    /// An object the policy refers to is not in the scene.
    #[error("object `{0}` is not in the scene")]
    UnknownObject(String),
    /// The expert cannot solve the task as stated.
    #[error("the scripted expert cannot plan this task: {0}")]
    Plan(String),
    /// A remote server could not be reached, or did not answer in time.
    #[error("policy server {url}: {message}")]
    Transport {
        /// Server URL.
        url: String,
        /// What failed, after retries.
        message: String,
    },
    /// A server answered something that is not a valid action.
    #[error("policy server {url} replied with an invalid action: {message}")]
    BadReply {
        /// Server URL.
        url: String,
        /// What is wrong with it.
        message: String,
    },
    /// The policy produced a non-finite or out-of-shape action.
    #[error("invalid action: {0}")]
    InvalidAction(String),
    /// A replay file could not be read.
    #[error("replay {path}: {message}")]
    Replay {
        /// File.
        path: String,
        /// Why.
        message: String,
    },
    /// An in-process model failed to load or run.
    #[error("model: {0}")]
    Model(String),
    /// A policy name the command line does not know.
    #[error("unknown policy `{name}`\nhint: {hint}")]
    UnknownPolicy {
        /// The name given.
        name: String,
        /// The names known.
        hint: String,
    },
}

/// Shorthand for results of this crate.
pub type Result<T, E = PolicyError> = std::result::Result<T, E>;
