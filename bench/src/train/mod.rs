//! `sinkbench train`: small OpenVLA-architecture models trained from scratch, in-tree, on the
//! datasets `sinkbench collect` writes, by the RAD paper's recipes.
//!
//! Where it sits in the data flow: [`checks`] refuses options that make no run; [`data`]
//! reads the robot (and human-hand) datasets into memory; [`vocab`] builds a tokenizer from
//! their texts; [`recipe`] turns each frame into a training sequence and its loss mask, which
//! [`sequences`] splits into training and validation episodes; [`size`] and
//! `prismatic::init` give the architecture's tensors, which [`params`] makes into candle
//! `Var`s; the model is the very `prismatic::PrismaticVla` that evaluation loads, built over
//! those `Var`s; [`draw`] picks each step's batch ([`augment`] shifts it), [`batch`] runs it
//! teacher-forced, [`optim`] updates, [`validate`] scores the held-out frames, [`ckpt`] saves
//! and resumes, [`run`] loops, and [`curves`] draws the losses. The output folder is a
//! checkpoint: `sinkbench eval --policy ecot --checkpoint DIR`.

pub mod augment;
pub mod batch;
pub mod checks;
pub mod ckpt;
pub mod curves;
pub mod data;
pub mod draw;
pub mod init_from;
pub mod optim;
pub mod params;
pub mod recipe;
pub mod run;
pub mod sequences;
pub mod size;
pub mod validate;
pub mod vocab;

use std::path::PathBuf;

use sinkbench_policies::ecot::ChainTags;

pub use optim::OptimSettings;
pub use recipe::Recipe;
pub use run::{train, TrainSummary};
pub use size::ModelSize;

/// Everything that decides a training run (and must match when it resumes).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TrainOptions {
    /// The recipe.
    pub recipe: Recipe,
    /// The robot dataset.
    pub robot: PathBuf,
    /// The human-hand dataset (recipes `ecot-gt`, `rad`, `rad-a`).
    pub human: Option<PathBuf>,
    /// RAD-A's axis: only human episodes of it are used.
    pub axis: Option<sinkbench_tasks::spec::Axis>,
    /// The model size.
    pub size: ModelSize,
    /// Seed of the initialisation and of the batches.
    pub seed: u64,
    /// Optimizer updates in all.
    pub steps: usize,
    /// Frames per batch.
    pub batch: usize,
    /// Share of each batch drawn from the human videos, for recipes that use them.
    pub human_fraction: f64,
    /// The optimizer.
    pub optim: OptimSettings,
    /// Steps between validation losses.
    pub eval_every: usize,
    /// Steps between saved checkpoints (and at the last step).
    pub save_every: usize,
    /// Validation frames (robot, and as many human).
    pub val_frames: usize,
    /// Frames kept of each episode's idle `done` tail (`data::trim_done`); `None` (what runs
    /// made before this option recorded) keeps them all.
    #[serde(default)]
    pub done_frames: Option<usize>,
    /// The largest random translation of a training frame, in model-input pixels, its chain's
    /// coordinates moved with it ([`augment`]); 0 (what runs made before this option
    /// recorded) shifts nothing.
    #[serde(default)]
    pub shift_px: usize,
    /// At most so many human-video episodes of some tasks (the data-scaling study); empty
    /// keeps them all.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub human_caps: Vec<data::EpisodeCap>,
    /// How evenly the robot frames are drawn over their SUBTASK phases
    /// ([`data::phase_weights`]): 0 (what runs made before this option recorded) draws frames
    /// uniformly, 1 each phase equally often.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub phase_balance: f64,
    /// The loss weight of a robot frame's seven action tokens, the chain's tokens weighing 1
    /// ([`recipe::SequenceBuilder::with_action_weight`]); 1 is what runs made before this
    /// option recorded.
    #[serde(default = "one", skip_serializing_if = "is_one")]
    pub action_weight: f64,
    /// Leave out the robot frames whose action does nothing ([`data::noops`]); false is what
    /// runs made before this option recorded.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub drop_noops: bool,
    /// Write each frame's gripper opening into its prompt
    /// ([`sinkbench_policies::ecot::prompt::gripper_note`]), and mark the checkpoint so that
    /// evaluation does the same from the arm's proprioception: an in-tree variant, neither
    /// OpenVLA nor ECoT has it. False is what runs made before this option recorded.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub gripper_in_prompt: bool,
    /// Start from this checkpoint's weights instead of a fresh initialisation (fine-tuning);
    /// its config.json and tokenizer.json must be the ones this run would write. The optimizer
    /// and the schedule start afresh. `None` is what runs made before this option recorded.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub init: Option<PathBuf>,
    /// Train on a shorter chain: the names of the tags kept
    /// ([`sinkbench_policies::ecot::ChainTags`]), in training order; `None` (what runs made
    /// before this option recorded) keeps all eight.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub chain: Option<Vec<String>>,
    /// Slices of each batch run side by side ([`batch::loss_and_grads`]): the same gradient,
    /// summed in a fixed order. 1 (one pass, what runs made before this option recorded)
    /// gives the bytes those runs gave.
    #[serde(default = "one_part", skip_serializing_if = "is_one_part")]
    pub batch_parts: usize,
}

fn one_part() -> usize {
    1
}

fn is_one_part(n: &usize) -> bool {
    *n == 1
}

fn is_zero(x: &f64) -> bool {
    *x == 0.0
}

fn one() -> f64 {
    1.0
}

fn is_one(x: &f64) -> bool {
    *x == 1.0
}

/// How many frames of an episode's `done` tail training keeps by default.
pub const DONE_FRAMES: usize = 2;

impl TrainOptions {
    /// The tags of the chain this run trains on.
    pub fn chain_tags(&self) -> anyhow::Result<ChainTags> {
        match &self.chain {
            Some(names) => {
                ChainTags::from_names(names).map_err(|e| anyhow::anyhow!("--chain: {e}"))
            }
            None => Ok(ChainTags::full()),
        }
    }

    /// The defaults for a recipe and size (what `sinkbench train` uses unless told).
    pub fn new(recipe: Recipe, robot: PathBuf, size: ModelSize) -> Self {
        TrainOptions {
            recipe,
            robot,
            human: None,
            axis: None,
            size,
            seed: 0,
            steps: 1000,
            batch: 16,
            human_fraction: 0.25,
            optim: OptimSettings::default(),
            eval_every: 50,
            save_every: 100,
            val_frames: 64,
            done_frames: Some(DONE_FRAMES),
            shift_px: 0,
            human_caps: Vec::new(),
            phase_balance: 0.0,
            action_weight: 1.0,
            batch_parts: 1,
            drop_noops: false,
            gripper_in_prompt: false,
            init: None,
            chain: None,
        }
    }
}
