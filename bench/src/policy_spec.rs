//! `--policy NAME [--checkpoint PATH] [--url URL]...`: builds one policy per parallel trial.

use std::path::PathBuf;
use std::sync::Arc;

use anyhow::{bail, Context, Result};
use sinkbench_policies::expert::ExpertPolicy;
use sinkbench_policies::fakes::{RandomPolicy, ReplayPolicy, ZeroPolicy};
use sinkbench_policies::prismatic::batcher::DEFAULT_WAIT;
use sinkbench_policies::prismatic::{
    checkpoint_hash, Batcher, Preset, PrismaticVla, VlaOptions, VlaPolicy,
};
use sinkbench_policies::remote::{
    OpenPiClient, OpenPiOptions, OpenPiPolicy, RemoteClient, RemoteOptions, RemotePolicy,
};
use sinkbench_policies::{Policy, PolicyId};

/// How the in-process models (`openvla`, `ecot`, `ecot-gt`, `rad`) and openpi servers run.
#[derive(Clone, Debug, Default)]
pub struct ModelSettings {
    /// `cpu`, `cuda` or `cuda:N` (CUDA needs the `cuda` feature); empty means cpu.
    pub device: String,
    /// Prompting and decoding options.
    pub vla: VlaOptions,
    /// openpi servers: actions played from each chunk before the next request (default all).
    pub replan_every: Option<usize>,
    /// In-process models: the most trials whose steps run as one batch (0 or 1: no batching).
    pub batch: usize,
    /// How long a step waits for other trials' steps to batch with (None: the default, 20 ms).
    pub batch_wait: Option<std::time::Duration>,
    /// The scripted expert's rise per step while it closes or opens the gripper (m; 0: it
    /// stands still, as the suites' scores were measured).
    pub grip_rise: f64,
}

/// The largest `--grip-rise` (m a step): 1 cm, a quarter of the expert's lift speed.
pub const MAX_GRIP_RISE: f64 = 0.01;

/// Checks a `--grip-rise` value.
pub fn check_grip_rise(metres: f64) -> Result<()> {
    if !(0.0..=MAX_GRIP_RISE).contains(&metres) {
        bail!("--grip-rise {metres}: must be between 0 and {MAX_GRIP_RISE} m a step\nhint: 0.002 rises 8 mm over the 4 steps of a close");
    }
    Ok(())
}

/// The candle device a `--device` value names.
pub fn model_device(name: &str) -> Result<candle_core::Device> {
    match name.trim() {
        "" | "cpu" => Ok(candle_core::Device::Cpu),
        cuda if cuda.starts_with("cuda") => {
            let index = match cuda.split_once(':') {
                Some((_, i)) => i
                    .parse()
                    .with_context(|| format!("bad CUDA index in `{cuda}`"))?,
                None => 0,
            };
            candle_core::Device::new_cuda(index).with_context(|| {
                format!("--device {cuda}\nhint: build with `--features sinkbench-policies/cuda` on a machine with CUDA")
            })
        }
        other => bail!("unknown --device `{other}`\nhint: cpu, cuda or cuda:N"),
    }
}

/// A loaded in-process model and how to prompt it.
#[derive(Clone)]
struct InProcess {
    model: Arc<PrismaticVla>,
    /// Shared by every trial's policy when steps are batched.
    batcher: Option<Arc<Batcher>>,
    preset: Preset,
    options: VlaOptions,
    hash: String,
}

/// The policies the command line knows, parsed once from `--policy`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PolicyKind {
    /// The scripted expert.
    Scripted,
    /// Always the zero action.
    Zero,
    /// Uniform random actions.
    Random,
    /// A recorded steps.jsonl played back.
    Replay,
    /// A policy server (OpenVLA's deploy.py over HTTP, or openpi over websockets).
    Remote,
    /// An OpenVLA-family checkpoint in process, with its preset.
    InProcess(Preset),
}

/// Policy names the command line knows.
pub const POLICIES: &[&str] = &[
    "scripted", "zero", "random", "replay", "remote", "openvla", "ecot", "ecot-gt", "rad",
];

impl std::str::FromStr for PolicyKind {
    type Err = anyhow::Error;

    fn from_str(name: &str) -> Result<Self> {
        Ok(match name {
            "scripted" => PolicyKind::Scripted,
            "zero" => PolicyKind::Zero,
            "random" => PolicyKind::Random,
            "replay" => PolicyKind::Replay,
            "remote" => PolicyKind::Remote,
            other => match Preset::from_name(other) {
                Some(p) => PolicyKind::InProcess(p),
                None => bail!(
                    "unknown policy `{other}`\nhint: policies are {}",
                    POLICIES.join(", ")
                ),
            },
        })
    }
}

/// What a policy needs loaded once for all its trials.
#[derive(Clone)]
enum Loaded {
    /// With its grip rise.
    Scripted(f64),
    Zero,
    Random,
    Replay(Arc<ReplayPolicy>),
    Remote(Arc<RemoteClient>),
    OpenPi(Arc<OpenPiClient>),
    InProcess(InProcess),
}

/// A policy as the command line names it; builds fresh instances.
#[derive(Clone)]
pub struct PolicySpec {
    name: String,
    loaded: Loaded,
    /// The policies' id, known once the spec is built (every trial row carries it).
    id: Option<PolicyId>,
}

impl std::fmt::Debug for PolicySpec {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "PolicySpec({})", self.name)
    }
}

impl PolicySpec {
    /// Checks the name and loads what the policy needs once (replay file, server list, model).
    pub fn new(
        name: &str,
        checkpoint: Option<&PathBuf>,
        urls: &[String],
        timeout_s: f64,
    ) -> Result<Self> {
        Self::with_model(name, checkpoint, urls, timeout_s, &ModelSettings::default())
    }

    /// [`PolicySpec::new`] with the in-process models' settings.
    pub fn with_model(
        name: &str,
        checkpoint: Option<&PathBuf>,
        urls: &[String],
        timeout_s: f64,
        model: &ModelSettings,
    ) -> Result<Self> {
        let loaded = match name.parse::<PolicyKind>()? {
            PolicyKind::Scripted => {
                check_grip_rise(model.grip_rise)?;
                Loaded::Scripted(model.grip_rise)
            }
            PolicyKind::Zero => Loaded::Zero,
            PolicyKind::Random => Loaded::Random,
            PolicyKind::Replay => {
                let path = checkpoint.context("--policy replay needs --checkpoint FILE.jsonl")?;
                Loaded::Replay(Arc::new(ReplayPolicy::load(path)?))
            }
            PolicyKind::Remote => {
                let timeout = std::time::Duration::from_secs_f64(timeout_s);
                let ws = urls.iter().filter(|u| u.starts_with("ws://")).count();
                if ws > 0 && ws < urls.len() {
                    bail!("--url: mix of ws:// (openpi) and http:// (deploy.py) servers\nhint: one protocol per run");
                }
                if ws > 0 {
                    let client = OpenPiClient::new(
                        urls.to_vec(),
                        OpenPiOptions {
                            timeout,
                            replan_every: model.replan_every,
                            ..Default::default()
                        },
                    )?;
                    Loaded::OpenPi(Arc::new(client))
                } else {
                    let client = RemoteClient::new(
                        urls.to_vec(),
                        RemoteOptions {
                            timeout,
                            ..Default::default()
                        },
                    )?;
                    Loaded::Remote(Arc::new(client))
                }
            }
            PolicyKind::InProcess(preset) => {
                let dir = checkpoint.with_context(|| {
                    format!(
                        "--policy {name} needs --checkpoint DIR, a Hugging Face checkpoint folder\n\
                         hint: e.g. `huggingface-cli download Embodied-CoT/ecot-openvla-7b-bridge --local-dir DIR`, \
                         or serve it with OpenVLA's deploy.py and use `--policy remote --url http://HOST:8000/act`"
                    )
                })?;
                let device = model_device(&model.device)?;
                let loaded = Arc::new(
                    PrismaticVla::load(dir, &device)
                        .with_context(|| format!("loading {}", dir.display()))?,
                );
                let hash =
                    checkpoint_hash(dir).with_context(|| format!("hashing {}", dir.display()))?;
                // Check the options (the unnorm key) once, here, rather than in every trial.
                VlaPolicy::new(loaded.clone(), preset, model.vla.clone(), hash.clone())
                    .map_err(|e| anyhow::anyhow!("{e}"))?;
                let batcher = (model.batch > 1).then(|| {
                    let wait = model.batch_wait.unwrap_or(DEFAULT_WAIT);
                    Arc::new(Batcher::new(loaded.clone(), model.batch, wait))
                });
                Loaded::InProcess(InProcess {
                    model: loaded,
                    batcher,
                    preset,
                    options: model.vla.clone(),
                    hash,
                })
            }
        };
        let mut spec = PolicySpec {
            name: name.to_string(),
            loaded,
            id: None,
        };
        spec.id = Some(spec.build().id());
        Ok(spec)
    }

    /// A fresh instance for one trial.
    pub fn build(&self) -> Box<dyn Policy> {
        match &self.loaded {
            Loaded::Scripted(rise) => Box::new(ExpertPolicy::with_grip_rise(*rise)),
            Loaded::Zero => Box::new(ZeroPolicy),
            Loaded::Random => Box::new(RandomPolicy::default()),
            Loaded::Replay(r) => Box::new(r.as_ref().clone()),
            Loaded::OpenPi(c) => Box::new(OpenPiPolicy::new(c.clone())),
            Loaded::Remote(c) => Box::new(RemotePolicy::new(c.clone())),
            Loaded::InProcess(v) => {
                // The options were checked when the spec was made: the same call cannot fail.
                let policy =
                    VlaPolicy::new(v.model.clone(), v.preset, v.options.clone(), v.hash.clone())
                        .expect("the options were checked when the spec was built");
                match &v.batcher {
                    Some(b) => Box::new(policy.batched(b.clone())),
                    None => Box::new(policy),
                }
            }
        }
    }

    /// The policy's id.
    pub fn id(&self) -> PolicyId {
        self.id.clone().unwrap_or_else(|| self.build().id())
    }
}
