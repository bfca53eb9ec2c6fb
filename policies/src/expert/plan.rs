//! What the scripted expert is told about a task: which object goes where, in order, and how
//! each object is grasped. The runner derives it from the task's scoring stages; the expert
//! turns each destination into a release point from the live state.

use nalgebra::{UnitQuaternion, Vector3};

use crate::error::Result;
use crate::observation::Privileged;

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

/// Objects lower than this (m) are flat: another can be set down on them.
const FLAT: f64 = 0.02;

/// The release point `[x, y, surface height]` of moving `object` to `to`, from the live state;
/// None for a hold.
pub fn release_point(
    state: &Privileged,
    plan: &TaskPlan,
    object: &str,
    to: &Destination,
) -> Result<Option<[f64; 3]>> {
    Ok(match to {
        Destination::Hold => None,
        Destination::On(t) => {
            let o = state.object(t)?;
            let c = (o.aabb_lo + o.aabb_hi) / 2.0;
            Some([c.x, c.y, o.aabb_hi.z])
        }
        Destination::Inside(t) => {
            let o = state.object(t)?;
            let c = (o.aabb_lo + o.aabb_hi) / 2.0;
            // A container's floor is a few millimetres above its lowest point.
            Some([c.x, c.y, o.aabb_lo.z + 0.006])
        }
        Destination::Area { centre, floor, .. } => Some([centre[0], centre[1], *floor]),
        Destination::NextTo {
            reference,
            max_dist,
        } => {
            let r = state.object(reference)?;
            let m = state.object(object)?;
            let rc = (r.aabb_lo + r.aabb_hi) / 2.0;
            // Beside the reference, the gap a third of the allowed distance, on the free side
            // nearest the robot (the robot stands at +x): free of fixtures and other objects.
            let rh = (r.aabb_hi - r.aabb_lo) / 2.0;
            let mh = (m.aabb_hi - m.aabb_lo) / 2.0;
            let gap = max_dist / 3.0;
            let sides = [
                [rc.x + rh.x + mh.x + gap, rc.y],
                [rc.x, rc.y - rh.y - mh.y - gap],
                [rc.x, rc.y + rh.y + mh.y + gap],
                [rc.x - rh.x - mh.x - gap, rc.y],
            ];
            let free = |p: &[f64; 2]| {
                let (lo, hi) = ([p[0] - mh.x, p[1] - mh.y], [p[0] + mh.x, p[1] + mh.y]);
                let overlaps =
                    |a: [f64; 4]| lo[0] < a[2] && hi[0] > a[0] && lo[1] < a[3] && hi[1] > a[1];
                !plan.keep_out.iter().any(|k| overlaps(*k))
                    && !state
                        .objects
                        .iter()
                        // Flat things (a cloth, a towel) can be set down on.
                        .filter(|o| {
                            o.name != object && o.name != r.name && o.aabb_hi.z - o.aabb_lo.z > FLAT
                        })
                        .any(|o| overlaps([o.aabb_lo.x, o.aabb_lo.y, o.aabb_hi.x, o.aabb_hi.y]))
            };
            let base = state.base_pose.translation.vector.xy();
            let mut order: Vec<&[f64; 2]> = sides.iter().collect();
            order.sort_by(|a, b| {
                let d = |p: &[f64; 2]| (nalgebra::Vector2::new(p[0], p[1]) - base).norm();
                d(a).total_cmp(&d(b))
            });
            let p = *order.iter().find(|p| free(p)).copied().unwrap_or(order[0]);
            Some([p[0], p[1], r.aabb_lo.z])
        }
    })
}
