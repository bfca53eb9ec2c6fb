//! Demonstration datasets in LeRobot's layout (codebase v2.1): what `sinkbench collect` writes
//! and what training reads back.
//!
//! Where it sits: `collect` runs trials ([`crate::trial`]) with images and per-step records
//! kept, turns each kept trial into an [`Episode`] of [`FrameRow`]s, stages it as a parquet
//! file, and at the end writes the dataset ([`write`]): `meta/info.json`, `meta/tasks.jsonl`,
//! `meta/episodes.jsonl`, `meta/episodes_stats.jsonl` and
//! `data/chunk-000/episode_000000.parquet`, images as PNG bytes in HF `Image` structs (no
//! video codec). [`read`] loads it again. docs/datasets.md describes every column.

pub mod read;
pub mod stats;
pub mod view;
pub mod write;

use serde::{Deserialize, Serialize};

/// LeRobot's dataset codebase version this layout follows.
pub const CODEBASE_VERSION: &str = "v2.1";
/// Frames per second: the Bridge control rate.
pub const FPS: u32 = 5;
/// Episodes per chunk folder.
pub const CHUNK_SIZE: usize = 1000;
/// Side of the square camera image (pixels).
pub const IMAGE_SIDE: u32 = 256;
/// Column of the sink camera's image.
pub const IMAGE_KEY: &str = "observation.images.image_0";
/// Names of the state's (and action's) seven numbers.
pub const STATE_NAMES: [&str; 7] = ["x", "y", "z", "roll", "pitch", "yaw", "gripper"];

/// Who the demonstrations show.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DatasetKind {
    /// The WidowX, with Bridge 7-D actions.
    Robot,
    /// A human hand: no actions, only what a hand tracker and a VLM would label.
    Hand,
}

impl DatasetKind {
    /// LeRobot's `robot_type`.
    pub fn robot_type(self) -> &'static str {
        match self {
            DatasetKind::Robot => "widowx_250s",
            DatasetKind::Hand => "human_hand",
        }
    }

    /// Whether frames carry an action.
    pub fn has_action(self) -> bool {
        self == DatasetKind::Robot
    }
}

/// One frame: the observation, what was done, and its reasoning labels.
#[derive(Clone, Debug, PartialEq)]
pub struct FrameRow {
    /// The sink camera's 256x256 RGB image, PNG-encoded.
    pub image_png: Vec<u8>,
    /// End-effector (or tracked hand) state: base-frame position (m), Bridge roll, pitch,
    /// yaw (rad), gripper opening (1 open, 0 closed).
    pub state: [f32; 7],
    /// The Bridge 7-D action taken (robot data only).
    pub action: Option<[f32; 7]>,
    /// The instruction.
    pub instruction: String,
    /// The whole chain in ECoT's training format.
    pub reasoning: String,
    /// GRIPPER POSITION: the gripper's (or the point between the hand's fingertips) pixel in
    /// the 256-pixel frame; `[-1, -1]` when it is outside the image.
    pub gripper_px: [i32; 2],
    /// VISIBLE OBJECTS as JSON: `[{"name": .., "bbox": [x0, y0, x1, y1]}, ..]`.
    pub bboxes: String,
    /// MOVE: the primitive of the motion from this frame to three frames on.
    pub movement: String,
    /// SUBTASK.
    pub subtask: String,
}

/// One episode before it gets its index in a dataset.
#[derive(Clone, Debug, PartialEq)]
pub struct Episode {
    /// The sinkbench task id.
    pub task_id: String,
    /// The trial index it came from, and that trial's seed.
    pub trial: u32,
    /// The trial seed.
    pub seed: u64,
    /// Its frames, in order.
    pub frames: Vec<FrameRow>,
}

/// One line of `meta/episodes.jsonl`, with sinkbench's provenance beside LeRobot's fields.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EpisodeMeta {
    /// Index in the dataset.
    pub episode_index: usize,
    /// Its instructions (one).
    pub tasks: Vec<String>,
    /// Frames.
    pub length: usize,
    /// The sinkbench task id.
    pub sinkbench_task: String,
    /// The task's generalization axis (`compositional`, `new_object`, `new_scene`): how
    /// RAD-A selects one axis's human videos.
    pub axis: String,
    /// The trial index it was collected as.
    pub trial: u32,
    /// The trial seed.
    pub seed: u64,
}
