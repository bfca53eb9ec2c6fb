//! sinkbench's policies: what decides the next action, and how its reasoning is read.
//!
//! Where it sits in the data flow: the runner (bench) renders the world into a plain
//! [`Observation`] and asks a [`Policy`] for a [`Step`]: a Bridge 7-D action and, for
//! reasoning policies, an ECoT [`Reasoning`] chain. This crate never depends on the simulator:
//! the privileged state the scripted expert plans with arrives as plain data too.
//!
//! - [`policy`]: the trait, episode info and steps; [`fakes`]: zero, random, replay.
//! - [`ecot`]: ECoT's reasoning chain, its formatter and tolerant parser, movement primitives,
//!   and the prompt templates.
//! - [`openvla`]: OpenVLA's action tokens and bridge_orig un-normalization.
//! - [`expert`]: the scripted expert that solves the suites and reasons from the truth.
//! - [`prismatic`]: OpenVLA-family checkpoints (ECoT, ECoT-GT, RAD) run in-process with candle.
//! - [`remote`]: clients for policy servers (OpenVLA's deploy.py protocol).
//! - [`reasoning_score`]: scores of a chain against the ground truth.
//! - [`task`]: the task as a privileged policy is told it (plan, grasps, subtask kinds), shared
//!   by the interface, the expert and the scores.

pub mod ecot;
pub mod error;
pub mod expert;
pub mod fakes;
pub mod geometry;
pub mod observation;
pub mod openvla;
pub mod policy;
pub mod prismatic;
pub mod reasoning_score;
pub mod remote;
pub mod task;

pub use ecot::Reasoning;
pub use error::PolicyError;
pub use observation::{CameraImage, FrameTruth, Observation, Privileged, Proprio};
pub use policy::{EpisodeInfo, Policy, PolicyId, Step};
