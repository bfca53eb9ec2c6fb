//! The task language as written: serde types that mirror the YAML, nothing resolved yet.
//!
//! `load` parses files into these; `resolve` checks what they mean. Unknown fields are errors
//! everywhere, and the JSON Schema in tasks/schema.json is generated from these types.

use std::collections::BTreeMap;

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// One suite file.
#[derive(Clone, Debug, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SuiteFile {
    /// Suite name (`compositional`, `new_object`, `new_scene`, or your own).
    pub suite: String,
    /// Other files whose `defaults` and `tasks` this file takes first (paths relative to it).
    #[serde(default)]
    pub include: Vec<String>,
    /// Values every task of this file starts from.
    #[serde(default)]
    pub defaults: Defaults,
    /// The tasks.
    #[serde(default)]
    pub tasks: Vec<TaskSpec>,
}

/// Shared defaults; a task's own value wins.
#[derive(Clone, Debug, Default, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Defaults {
    /// Generalization axis.
    #[serde(default)]
    pub axis: Option<Axis>,
    /// Whether the task appears in the human video data.
    #[serde(default)]
    pub split: Option<Split>,
    /// Control steps allowed (Bridge: 60 for table tasks, 120 for sink tasks).
    #[serde(default)]
    pub max_steps: Option<u32>,
    /// When success is judged.
    #[serde(default)]
    pub judge: Option<Judge>,
    /// Minimum gap between sampled objects (m).
    #[serde(default)]
    pub min_separation: Option<f64>,
    /// Scene variations.
    #[serde(default)]
    pub scene: Option<SceneVariation>,
    /// Views the policy gets after the sink camera's.
    #[serde(default)]
    pub cameras: Option<Vec<ExtraCamera>>,
    /// Toys drawn per trial into the sink camera's view, besides the task's own.
    #[serde(default)]
    pub distractors: Option<DistractorSpec>,
}

/// Views a task can add after the sink camera's, which is always the policy's first image and
/// the frame of the ground truth.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum ExtraCamera {
    /// Bridge's wide-angle wrist camera, riding on the gripper behind the fingers.
    Wrist,
    /// Behind the gripper and above it, looking at the fingers, as the RAD paper's human
    /// videos see a hand; it follows the gripper's position, not its turn.
    BehindGripper,
}

impl ExtraCamera {
    /// The name images carry (`wrist`, `behind_gripper`).
    pub fn name(self) -> &'static str {
        match self {
            ExtraCamera::Wrist => "wrist",
            ExtraCamera::BehindGripper => "behind_gripper",
        }
    }
}

/// One task.
#[derive(Clone, Debug, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct TaskSpec {
    /// Stable id, unique across suites (`put_bottle_on_plate`).
    pub id: String,
    /// Bump on any change to scene, placement, scoring or limits; recorded with every result.
    pub version: u32,
    /// Generalization axis (else the file's default).
    #[serde(default)]
    pub axis: Option<Axis>,
    /// Seen in the human video data or not (else the file's default).
    #[serde(default)]
    pub split: Option<Split>,
    /// The instruction given to the policy.
    pub instruction: String,
    /// Other phrasings of the same instruction.
    #[serde(default)]
    pub paraphrases: Vec<String>,
    /// Objects by task-local name.
    pub objects: BTreeMap<String, ObjectSpec>,
    /// How the trial is scored.
    pub scoring: ScoringSpec,
    /// Control steps allowed (else the file's default).
    #[serde(default)]
    pub max_steps: Option<u32>,
    /// When success is judged (else the file's default, else `end`).
    #[serde(default)]
    pub judge: Option<Judge>,
    /// Minimum gap between sampled objects (m, default 0.02).
    #[serde(default)]
    pub min_separation: Option<f64>,
    /// Scene variations (new-scene axis).
    #[serde(default)]
    pub scene: Option<SceneVariation>,
    /// Views the policy gets after the sink camera's (else the file's default, else none).
    #[serde(default)]
    pub cameras: Option<Vec<ExtraCamera>>,
    /// Toys drawn per trial into the sink camera's view besides the task's own (else the
    /// file's default, else 1 to 3 from the everyday set). `none`, a count, `[min, max]`, or
    /// a set: `{ count: [1, 2], objects: [carrot, salt], regions: [sink, counter_front] }`.
    #[serde(default)]
    pub distractors: Option<DistractorSpec>,
    /// Real-robot results from the literature, to set beside simulated ones.
    #[serde(default)]
    pub reference: Option<Reference>,
}

/// The three generalization axes of the RAD paper.
#[derive(
    Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize, JsonSchema,
)]
#[serde(rename_all = "snake_case")]
pub enum Axis {
    /// Known objects in new combinations.
    Compositional,
    /// Objects never seen in robot data.
    NewObject,
    /// New distractors, backgrounds, lighting.
    NewScene,
}

impl Axis {
    /// All three, in the order the suites list them.
    pub const ALL: [Axis; 3] = [Axis::Compositional, Axis::NewObject, Axis::NewScene];

    /// The name used in task files.
    pub fn as_str(&self) -> &'static str {
        match self {
            Axis::Compositional => "compositional",
            Axis::NewObject => "new_object",
            Axis::NewScene => "new_scene",
        }
    }
}

impl std::fmt::Display for Axis {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

impl std::str::FromStr for Axis {
    type Err = String;

    /// An axis by its task-file name.
    fn from_str(s: &str) -> Result<Self, String> {
        Axis::ALL
            .into_iter()
            .find(|a| a.as_str() == s)
            .ok_or_else(|| {
                let names: Vec<&str> = Axis::ALL.iter().map(Axis::as_str).collect();
                format!("unknown axis `{s}` (axes: {})", names.join(", "))
            })
    }
}

impl Split {
    /// The name used in task files.
    pub fn as_str(&self) -> &'static str {
        match self {
            Split::SeenInHumanData => "seen_in_human_data",
            Split::Unseen => "unseen",
        }
    }
}

/// Whether a task appears in the human video data (RAD's two evaluation splits).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum Split {
    /// Seen in human video, unseen in robot data.
    SeenInHumanData,
    /// Seen in neither.
    Unseen,
}

/// When the final stage is judged.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum Judge {
    /// At the episode's end (default).
    #[default]
    End,
    /// The first time it holds (the episode may stop there).
    First,
}

/// The role an object plays.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum Role {
    /// What the robot must move.
    Source,
    /// Where it must go.
    Target,
    /// A reference for relations like next_to.
    Reference,
    /// Clutter.
    Distractor,
}

/// An object of a task.
#[derive(Clone, Debug, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ObjectSpec {
    /// Catalog id (assets/catalog/objects.yaml).
    pub id: String,
    /// Its role.
    pub role: Role,
    /// Where it starts.
    pub at: Placement,
}

/// Where an object starts.
#[derive(Clone, Debug, Serialize, JsonSchema)]
#[serde(untagged)]
pub enum Placement {
    /// A named region, any yaw.
    Region(String),
    /// A detailed placement.
    Detailed(PlacementSpec),
}

/// A detailed placement: one of `region`, `rect`, `polygon` or `on`.
#[derive(Clone, Debug, Default, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct PlacementSpec {
    /// A named region of the Toy Sink.
    #[serde(default)]
    pub region: Option<String>,
    /// A rectangle on the counter, world frame: [x0, y0, x1, y1] (m).
    #[serde(default)]
    pub rect: Option<[f64; 4]>,
    /// A convex polygon on the counter, world frame: corners [x, y] in counter-clockwise order.
    #[serde(default)]
    pub polygon: Option<Vec<[f64; 2]>>,
    /// On top of another object of the task (by task-local name).
    #[serde(default)]
    pub on: Option<String>,
    /// Yaw range in degrees, [min, max] (default all around).
    #[serde(default)]
    pub yaw: Option<[f64; 2]>,
}

/// Scoring: a named template or explicit stages.
#[derive(Clone, Debug, Serialize, JsonSchema)]
#[serde(untagged)]
pub enum ScoringSpec {
    /// `pick_and_place`, `pick`, `pick_or_slip`, `place_in`, `place_next_to`.
    Template(String),
    /// Explicit ordered stages.
    Stages(StagesSpec),
}

/// Ordered stages: credit is that of the last stage reached.
#[derive(Clone, Debug, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct StagesSpec {
    /// The stages, in order.
    pub stages: Vec<StageSpec>,
}

/// One stage.
#[derive(Clone, Debug, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct StageSpec {
    /// Name for reports (`picked`, `placed`).
    pub name: String,
    /// The predicate that reaches it.
    #[serde(default, with = "serde_yaml::with::singleton_map")]
    #[schemars(with = "Option<Predicate>")]
    pub when: Option<Predicate>,
    /// Several predicates that must all hold (instead of, or with, `when`).
    #[serde(default, with = "serde_yaml::with::singleton_map_recursive")]
    #[schemars(with = "Vec<Predicate>")]
    pub all: Vec<Predicate>,
    /// Credit when reached (0..1).
    pub credit: f64,
}

/// The closed set of predicates. Objects are task-local names.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum Predicate {
    /// Both finger pads touch the object.
    Grasped {
        /// Object.
        object: String,
    },
    /// The object's bottom is at least `height` above where it started.
    Lifted {
        /// Object.
        object: String,
        /// Height (m, default 0.05).
        #[serde(default = "default_lift")]
        height: f64,
    },
    /// Resting on top of `target`: touching it, above it, released, still for some steps.
    On {
        /// Object.
        object: String,
        /// What it rests on.
        target: String,
    },
    /// Inside a container object, or inside the sink (`container: sink`).
    In {
        /// Object.
        object: String,
        /// Container object, or `sink`.
        container: String,
    },
    /// Within `max_dist` of `reference` (gap between their footprints), resting and released.
    NextTo {
        /// Object.
        object: String,
        /// Reference object.
        reference: String,
        /// Largest gap (m, default 0.05).
        #[serde(default = "default_next_to")]
        max_dist: f64,
    },
    /// Standing within 15 degrees of upright.
    Upright {
        /// Object.
        object: String,
    },
    /// Moved more than 2 cm from its start.
    Moved {
        /// Object.
        object: String,
    },
    /// Never touched by the fingers and moved less than 1 cm.
    Untouched {
        /// Object.
        object: String,
    },
}

fn default_lift() -> f64 {
    0.05
}

fn default_next_to() -> f64 {
    0.05
}

/// Scene variations of the new-scene axis, sampled per trial.
#[derive(Clone, Debug, Default, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SceneVariation {
    /// Named distractor sets (built in, see tasks/README.md); one is drawn per trial.
    #[serde(default)]
    pub distractors: Vec<String>,
    /// How many distractors of the drawn set to place, [min, max].
    #[serde(default)]
    pub distractor_count: Option<[u32; 2]>,
    /// Counter colours to draw from (sRGB 0..1).
    #[serde(default)]
    pub counter_colours: Vec<[f64; 3]>,
    /// Wall colours to draw from.
    #[serde(default)]
    pub wall_colours: Vec<[f64; 3]>,
    /// Images under assets/ to draw the counter top with, one drawn per trial (a tablecloth,
    /// a wood grain; tiled every 25 cm). Replaces the counter colour when given.
    #[serde(default)]
    pub counter_textures: Vec<String>,
    /// Images under assets/ for the back wall, likewise.
    #[serde(default)]
    pub wall_textures: Vec<String>,
    /// Light intensity range, [min, max] (1 = the default lighting).
    #[serde(default)]
    pub light_intensity: Option<[f64; 2]>,
    /// Light azimuth range in degrees, [min, max].
    #[serde(default)]
    pub light_azimuth: Option<[f64; 2]>,
    /// A small drift of the sink camera from the Bridge pose per trial, as real set-ups
    /// drift between sessions.
    #[serde(default)]
    pub camera_jitter: Option<CameraJitter>,
}

/// How far the sink camera may drift from its Bridge pose in a trial.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct CameraJitter {
    /// Largest offset along each axis (m, at most 0.02).
    pub position: f64,
    /// Largest turn about each axis (degrees, at most 5).
    pub rotation: f64,
}

/// The distractors of a task, as written.
#[derive(Clone, Debug, PartialEq, Serialize, JsonSchema)]
#[serde(untagged)]
pub enum DistractorSpec {
    /// `none` (the task's own objects only) or `default` (1 to 3 everyday toys).
    Keyword(String),
    /// Exactly this many everyday toys.
    Count(u32),
    /// Between min and max everyday toys, [min, max].
    Range([u32; 2]),
    /// Your own set.
    Set(DistractorSetSpec),
}

/// A task's own distractor set: how many, drawn from which toys, into which regions.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct DistractorSetSpec {
    /// How many per trial, [min, max] (default [1, 3]).
    #[serde(default)]
    pub count: Option<[u32; 2]>,
    /// Catalog ids to draw from (default: the everyday set). Toys the instruction could name
    /// are an error here.
    #[serde(default)]
    pub objects: Vec<String>,
    /// Regions they go in (default: the regions in the sink camera's view).
    #[serde(default)]
    pub regions: Vec<String>,
}

/// Real-robot results from a paper.
#[derive(Clone, Debug, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Reference {
    /// Where the numbers come from.
    pub source: String,
    /// Trials per policy.
    pub trials: u32,
    /// Successes (with 0.5 partial credit) per policy.
    pub scores: BTreeMap<String, f64>,
}

// A string or a map, decided by hand rather than by `#[serde(untagged)]`, so that an error
// inside the map (a misspelt predicate or field) is reported as itself, not as "data did not
// match any variant".
impl<'de> Deserialize<'de> for Placement {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        use serde::de::Error;
        match serde_yaml::Value::deserialize(d)? {
            serde_yaml::Value::String(s) => Ok(Placement::Region(s)),
            v => PlacementSpec::deserialize(v)
                .map(Placement::Detailed)
                .map_err(|e| D::Error::custom(format!("at: {e}"))),
        }
    }
}

impl<'de> Deserialize<'de> for DistractorSpec {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        use serde::de::Error;
        let v = serde_yaml::Value::deserialize(d)?;
        match &v {
            serde_yaml::Value::String(s) => Ok(DistractorSpec::Keyword(s.clone())),
            serde_yaml::Value::Number(_) => u32::deserialize(v)
                .map(DistractorSpec::Count)
                .map_err(|e| D::Error::custom(format!("distractors: {e}"))),
            serde_yaml::Value::Sequence(_) => <[u32; 2]>::deserialize(v)
                .map(DistractorSpec::Range)
                .map_err(|e| D::Error::custom(format!("distractors: [min, max]: {e}"))),
            _ => DistractorSetSpec::deserialize(v)
                .map(DistractorSpec::Set)
                .map_err(|e| D::Error::custom(format!("distractors: {e}"))),
        }
    }
}

impl<'de> Deserialize<'de> for ScoringSpec {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        use serde::de::Error;
        match serde_yaml::Value::deserialize(d)? {
            serde_yaml::Value::String(s) => Ok(ScoringSpec::Template(s)),
            v => StagesSpec::deserialize(v)
                .map(ScoringSpec::Stages)
                .map_err(|e| D::Error::custom(format!("scoring: {e}"))),
        }
    }
}
