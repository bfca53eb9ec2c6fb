//! `--policy NAME [--checkpoint PATH] [--url URL]...`: builds one policy per parallel trial.

use std::path::PathBuf;
use std::sync::Arc;

use anyhow::{bail, Context, Result};
use sinkbench_policies::expert::ExpertPolicy;
use sinkbench_policies::fakes::{RandomPolicy, ReplayPolicy, ZeroPolicy};
use sinkbench_policies::remote::{RemoteClient, RemoteOptions, RemotePolicy};
use sinkbench_policies::{Policy, PolicyId};

/// Policy names the command line knows.
pub const POLICIES: &[&str] = &[
    "scripted", "zero", "random", "replay", "remote", "openvla", "ecot", "ecot-gt", "rad",
];

/// A policy as the command line names it; builds fresh instances.
#[derive(Clone)]
pub struct PolicySpec {
    name: String,
    replay: Option<Arc<ReplayPolicy>>,
    remote: Option<Arc<RemoteClient>>,
    /// The policies' id, known once the spec is built (every trial row carries it).
    id: Option<PolicyId>,
}

impl std::fmt::Debug for PolicySpec {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "PolicySpec({})", self.name)
    }
}

impl PolicySpec {
    /// Checks the name and loads what the policy needs once (replay file, server list).
    pub fn new(
        name: &str,
        checkpoint: Option<&PathBuf>,
        urls: &[String],
        timeout_s: f64,
    ) -> Result<Self> {
        let mut spec = PolicySpec {
            name: name.to_string(),
            replay: None,
            remote: None,
            id: None,
        };
        match name {
            "scripted" | "zero" | "random" => {}
            "replay" => {
                let path = checkpoint.context("--policy replay needs --checkpoint FILE.jsonl")?;
                spec.replay = Some(Arc::new(ReplayPolicy::load(path)?));
            }
            "remote" => {
                let client = RemoteClient::new(
                    urls.to_vec(),
                    RemoteOptions {
                        timeout: std::time::Duration::from_secs_f64(timeout_s),
                        ..Default::default()
                    },
                )?;
                spec.remote = Some(Arc::new(client));
            }
            "openvla" | "ecot" | "ecot-gt" | "rad" => bail!(
                "`--policy {name}` runs the 7B model in-process, which is not built yet (issue 7)\n\
                 hint: serve the checkpoint with OpenVLA's vla-scripts/deploy.py and evaluate it \
                 with `--policy remote --url http://HOST:8000/act`"
            ),
            other => bail!(
                "unknown policy `{other}`\nhint: policies are {}",
                POLICIES.join(", ")
            ),
        }
        spec.id = Some(spec.build().id());
        Ok(spec)
    }

    /// A fresh instance for one trial.
    pub fn build(&self) -> Box<dyn Policy> {
        match self.name.as_str() {
            "zero" => Box::new(ZeroPolicy),
            "random" => Box::new(RandomPolicy::default()),
            "replay" => Box::new(self.replay.as_deref().cloned().expect("checked in new")),
            "remote" => Box::new(RemotePolicy::new(
                self.remote.clone().expect("checked in new"),
            )),
            _ => Box::new(ExpertPolicy::default()),
        }
    }

    /// The policy's id.
    pub fn id(&self) -> PolicyId {
        self.id.clone().unwrap_or_else(|| self.build().id())
    }
}
