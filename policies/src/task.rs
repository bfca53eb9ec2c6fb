//! The task as a privileged policy is told it: which object goes where, in order, how each
//! object is grasped, and which stage of a pick and place a state is in. Shared by the policy
//! interface (an episode may carry a plan), the scripted expert (which plans from it) and the
//! reasoning scores (which judge every policy's SUBTASK by [`SubtaskKind`]); it belongs to
//! none of them.

use nalgebra::{UnitQuaternion, Vector3};

use crate::error::Result;

/// How the gripper closes on an object (from the catalog's grasp hints).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GraspHint {
    /// Where the fingers close, in the object frame (m).
    pub point: Vector3<f64>,
    /// Yaw of the closing direction about the object's z (0 = along the object's y).
    pub yaw: f64,
    /// Object width between the pads (m).
    pub width: f64,
    /// Rotation from the catalog shape's frame to the object frame (its resting tilt).
    pub rest: UnitQuaternion<f64>,
    /// The angle by which the grasp may turn about the shape's axis and stay the same grasp:
    /// a step of 15 degrees for rings, 90 for square blocks.
    pub turn_step: Option<f64>,
}

/// An object of the task, as the expert knows it.
#[derive(Clone, Debug, PartialEq)]
pub struct ObjectInfo {
    /// Scene instance name.
    pub name: String,
    /// What a person calls it ("the bottle"), for the reasoning text.
    pub label: String,
    /// Grasp hint, for objects that fit the gripper.
    pub grasp: Option<GraspHint>,
}

/// Where a moved object must end up.
#[derive(Clone, Debug, PartialEq)]
pub enum Destination {
    /// On top of another object.
    On(String),
    /// Inside another object (a pot, a basket).
    Inside(String),
    /// In a fixed area of the scene (the sink basin): centre, and the height of its floor.
    Area {
        /// Name for the reasoning text.
        name: String,
        /// Centre (world x, y).
        centre: [f64; 2],
        /// Half its size along x and y (m).
        half: [f64; 2],
        /// Floor height (world z).
        floor: f64,
    },
    /// Beside a reference object, within `max_dist`.
    NextTo {
        /// The reference object.
        reference: String,
        /// Largest allowed gap (m).
        max_dist: f64,
    },
    /// Lifted and held until the end.
    Hold,
}

/// One object moved to one destination.
#[derive(Clone, Debug, PartialEq)]
pub struct PlannedMove {
    /// The object to move.
    pub object: String,
    /// Where it goes.
    pub to: Destination,
}

/// The whole task as the expert sees it.
#[derive(Clone, Debug, PartialEq)]
pub struct TaskPlan {
    /// Moves, in order.
    pub moves: Vec<PlannedMove>,
    /// Every object of the task.
    pub objects: Vec<ObjectInfo>,
    /// Height (world z) a carried object's bottom must clear: the tallest fixture between
    /// places (the sink's rim) plus a margin.
    pub carry_clearance: f64,
    /// Fixture footprints `[x0, y0, x1, y1]` (world) where nothing can be set down beside
    /// a reference: the sink, the stove.
    pub keep_out: Vec<[f64; 4]>,
    /// Fixture boxes `[x0, y0, z0, x1, y1, z1]` (world): the sink's parts and the rest, which
    /// open fingers must clear.
    pub obstacles: Vec<[f64; 6]>,
    /// Distance of an open finger's centre from the grasp point (m): the gripper's geometry,
    /// derived from its URDF by the simulator.
    pub finger_reach: f64,
}

impl TaskPlan {
    /// Information on object `name`.
    pub fn object(&self, name: &str) -> Result<&ObjectInfo> {
        self.objects
            .iter()
            .find(|o| o.name == name)
            .ok_or_else(|| crate::PolicyError::UnknownObject(name.to_string()))
    }

    /// The label of object `name`, or its name.
    pub fn label(&self, name: &str) -> String {
        self.object(name)
            .map(|o| o.label.clone())
            .unwrap_or_else(|_| name.replace('_', " "))
    }

    /// What a destination is called in the reasoning text ("on the plate").
    pub fn describe(&self, to: &Destination) -> String {
        match to {
            Destination::On(t) => format!("on the {}", self.label(t)),
            Destination::Inside(c) => format!("in the {}", self.label(c)),
            Destination::Area { name, .. } => format!("in the {name}"),
            Destination::NextTo { reference, .. } => {
                format!("next to the {}", self.label(reference))
            }
            Destination::Hold => "up".into(),
        }
    }
}

/// Kinds of subtask, in the order a pick and place goes through them.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum SubtaskKind {
    /// Move the open gripper to the object.
    Reach,
    /// Close on it.
    Grasp,
    /// Lift it (and hold it, for a pick).
    Lift,
    /// Carry it to the destination.
    Carry,
    /// Lower it onto or into the destination.
    Place,
    /// Open the gripper.
    Release,
    /// Move away.
    Retreat,
    /// Nothing left to do.
    Done,
}

impl SubtaskKind {
    /// Reads the kind from free text by its verb; None when no verb is recognised.
    pub fn parse(text: &str) -> Option<SubtaskKind> {
        let t = text.to_lowercase();
        let words: Vec<&str> = t
            .split(|c: char| !c.is_alphanumeric())
            .filter(|w| !w.is_empty())
            .collect();
        let first = |ws: &[&str]| words.iter().position(|w| ws.contains(w));
        // The earliest verb decides ("move to the bowl and pick it up" is a reach).
        let table: [(&[&str], SubtaskKind); 8] = [
            (&["approach", "reach", "go"], SubtaskKind::Reach),
            (&["grasp", "grab", "pick", "close"], SubtaskKind::Grasp),
            (&["lift", "raise", "hold"], SubtaskKind::Lift),
            (&["move", "carry", "bring", "transport"], SubtaskKind::Carry),
            (
                &["place", "put", "lower", "set", "drop"],
                SubtaskKind::Place,
            ),
            (&["release", "open", "let"], SubtaskKind::Release),
            (&["retreat", "withdraw", "away"], SubtaskKind::Retreat),
            (&["done", "finished", "complete", "stop"], SubtaskKind::Done),
        ];
        table
            .iter()
            .filter_map(|(ws, k)| first(ws).map(|i| (i, *k)))
            .min_by_key(|(i, _)| *i)
            .map(|(_, k)| k)
    }
}
