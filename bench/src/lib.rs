//! sinkbench's runner: the evaluation loop and everything a run writes.
//!
//! Where it sits in the data flow: it loads task suites, builds a world per trial, renders it
//! into plain observations for a policy ([`observe`]), applies the policy's actions, scores the
//! trial ([`trial`]), runs trials in parallel and writes results ([`runner`], [`results`]),
//! and compares runs ([`compare`], [`stats`]); [`collect`] records demonstrations and
//! [`train`] trains models on them. The authoring commands ([`tasks_cmd`],
//! [`render_cmd`]) draw tasks for their authors. It is the only crate that writes files.

pub mod action_noise;
pub mod agreement;
#[cfg(not(target_env = "msvc"))]
pub mod allocator;
pub mod collect;
pub mod compare;
pub mod dataset;
pub mod experiment;
pub mod experiment_plan;
pub mod expert;
pub mod folder_lock;
pub mod merge;
pub mod observe;
pub mod policy_spec;
pub mod process;
pub mod progress;
pub mod render_cmd;
pub mod results;
pub mod runner;
pub mod stage_clock;
pub mod stats;
pub mod tasks_cmd;
pub mod train;
pub mod trial;
pub mod workers;
