//! A resolved task: what the sampler places and the scorer judges, checked against the catalog,
//! the regions and the predicate set.

use std::path::PathBuf;

use crate::spec::*;

/// Where an object starts, resolved.
#[derive(Clone, Debug, PartialEq)]
pub enum StartPlace {
    /// Somewhere in a named region.
    Region(String),
    /// In a counter rectangle [x0, y0, x1, y1].
    Rect([f64; 4]),
    /// In a convex counter polygon (counter-clockwise corners).
    Polygon(Vec<[f64; 2]>),
    /// On top of another object of the task.
    On(String),
}

/// An object of a resolved task.
#[derive(Clone, Debug)]
pub struct TaskObject {
    /// Task-local name (the scene instance name).
    pub name: String,
    /// Catalog id.
    pub id: String,
    /// Role.
    pub role: Role,
    /// Start place.
    pub place: StartPlace,
    /// Yaw range (rad).
    pub yaw: [f64; 2],
}

/// One scoring stage, resolved.
#[derive(Clone, Debug, PartialEq)]
pub struct Stage {
    /// Name for reports.
    pub name: String,
    /// All of these must hold.
    pub all: Vec<Predicate>,
    /// Credit when reached.
    pub credit: f64,
}

/// A checked task, ready to sample and score.
#[derive(Clone, Debug)]
pub struct Task {
    /// Suite name.
    pub suite: String,
    /// Stable id.
    pub id: String,
    /// Version.
    pub version: u32,
    /// Axis.
    pub axis: Axis,
    /// Split.
    pub split: Split,
    /// Instruction.
    pub instruction: String,
    /// Paraphrases.
    pub paraphrases: Vec<String>,
    /// Objects in placement order (bases before what stands on them).
    pub objects: Vec<TaskObject>,
    /// Stages in order; the last one is success.
    pub stages: Vec<Stage>,
    /// Control steps allowed.
    pub max_steps: u32,
    /// When the last stage is judged.
    pub judge: Judge,
    /// Minimum gap between sampled objects (m).
    pub min_separation: f64,
    /// Scene variations.
    pub variation: SceneVariation,
    /// Views after the sink camera's.
    pub cameras: Vec<ExtraCamera>,
    /// Everyday toys drawn into the view per trial.
    pub distractors: Distractors,
    /// Literature results.
    pub reference: Option<Reference>,
    /// The file it came from.
    pub path: PathBuf,
}

/// Most distractors of one kind a task may ask for.
pub const MAX_DISTRACTORS: u32 = 6;

/// A task's distractors, resolved: how many per trial, from which toys, into which regions.
#[derive(Clone, Debug, PartialEq)]
pub struct Distractors {
    /// How many per trial, [min, max]; [0, 0] for none.
    pub count: [u32; 2],
    /// Catalog ids to draw from, none of which the instruction could name.
    pub pool: Vec<String>,
    /// Regions they go in.
    pub regions: Vec<String>,
}
