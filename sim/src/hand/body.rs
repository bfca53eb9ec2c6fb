//! The hand's rigid bodies and its drawn parts.
//!
//! Three kinematic bodies move through the world: the palm, and the thumb and index finger,
//! each carrying a flat pad (the robot's pads are flat for the same reason: a rounded pad
//! touches a toy at one point and lets it pivot). Frames: the pinch frame is the robot's
//! end-effector convention (x towards the fingertips, y from the index finger to the thumb),
//! with its origin between the fingertips, where the WidowX's `ee_gripper_link` sits between
//! its pads. The forearm, sleeve and curled fingers are drawn, not simulated: they stay above
//! the palm, where the robot's wrist would be.

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use rapier3d::prelude::*;

use super::spec::HandSpec;
use crate::math::{iso_to_pose, pose_to_iso};
use crate::robot::physics::{ROBOT_GROUP, SCENE_GROUP};

/// Half extents of a finger pad (m): along the finger, across the pinch, across the finger.
const PAD_HALF: [f64; 3] = [0.0215, 0.005, 0.009];
/// Centre of a pad along the finger (pinch frame x, m): its tip 15.5 mm beyond the pinch
/// point, like the WidowX's fingertips beyond `ee_gripper_link`.
const PAD_X: f64 = -0.006;
/// Half extents of the palm (m), and its centre along x: it begins 33 mm behind the pinch
/// point, beyond the 27 mm the robot's pads leave under its gripper bar.
const PALM_HALF: [f64; 3] = [0.032, 0.040, 0.013];
const PALM_X: f64 = -0.065;
/// Radius of a drawn finger (m).
const FINGER_RADIUS: f64 = 0.0085;
/// Where the wrist is, along the pinch frame's x (m).
const WRIST_X: f64 = -0.10;
/// Radius and drawn length of the bare forearm, and of the sleeve over the rest (m).
const FOREARM: (f64, f64) = (0.028, 0.10);
const SLEEVE: (f64, f64) = (0.036, 0.34);

/// One drawn part of the hand.
#[derive(Clone, Debug)]
pub struct HandPart {
    /// Mesh key (the shapes never change, so one mesh per key).
    pub key: &'static str,
    /// The part's shape, in its own frame.
    pub shape: SharedShape,
    /// World pose of that frame.
    pub pose: Isometry3<f64>,
    /// Colour, sRGB 0..1.
    pub colour: [f64; 3],
}

/// Handles of the hand's bodies in a world.
#[derive(Clone, Debug)]
pub struct HandBodies {
    palm: RigidBodyHandle,
    fingers: [RigidBodyHandle; 2],
    /// The thumb's and the index finger's pad colliders.
    pub pads: [ColliderHandle; 2],
    /// The palm's collider.
    pub palm_collider: ColliderHandle,
    spec: HandSpec,
}

fn finger_offset(i: usize, half: f64) -> Isometry3<f64> {
    let side = if i == 0 { 1.0 } else { -1.0 };
    Isometry3::translation(0.0, side * half, 0.0)
}

fn cuboid(h: [f64; 3]) -> SharedShape {
    SharedShape::cuboid(h[0] as Real, h[1] as Real, h[2] as Real)
}

impl HandBodies {
    /// Inserts the hand with its pinch frame at `pose` (world) and the pads `half` apart from
    /// the pinch centre.
    pub fn insert(
        spec: &HandSpec,
        pose: &Isometry3<f64>,
        half: [f64; 2],
        friction: f32,
        bodies: &mut RigidBodySet,
        colliders: &mut ColliderSet,
    ) -> Self {
        let groups = InteractionGroups::new(ROBOT_GROUP, SCENE_GROUP, InteractionTestMode::And);
        let kinematic = |bodies: &mut RigidBodySet, p: &Isometry3<f64>| {
            bodies.insert(RigidBodyBuilder::kinematic_position_based().pose(iso_to_pose(p)))
        };
        let palm = kinematic(bodies, pose);
        let palm_collider = colliders.insert_with_parent(
            ColliderBuilder::new(cuboid(PALM_HALF))
                .position(Pose::from_translation(Vector::new(
                    PALM_X as Real,
                    0.0,
                    0.0,
                )))
                .friction(friction)
                .collision_groups(groups)
                .density(1000.0),
            palm,
            bodies,
        );
        let mut fingers = [palm; 2];
        let mut pads = [palm_collider; 2];
        for i in 0..2 {
            fingers[i] = kinematic(bodies, &(pose * finger_offset(i, half[i])));
            let side = if i == 0 { 1.0 } else { -1.0 };
            pads[i] = colliders.insert_with_parent(
                ColliderBuilder::new(cuboid(PAD_HALF))
                    .position(Pose::from_translation(Vector::new(
                        PAD_X as Real,
                        (side * PAD_HALF[1]) as Real,
                        0.0,
                    )))
                    .friction(friction)
                    .collision_groups(groups)
                    .density(1000.0),
                fingers[i],
                bodies,
            );
        }
        Self {
            palm,
            fingers,
            pads,
            palm_collider,
            spec: spec.clone(),
        }
    }

    /// Sets where the kinematic bodies are at the end of the next physics step.
    pub fn drive(&self, bodies: &mut RigidBodySet, pose: &Isometry3<f64>, half: [f64; 2]) {
        bodies[self.palm].set_next_kinematic_position(iso_to_pose(pose));
        for i in 0..2 {
            let p = pose * finger_offset(i, half[i]);
            bodies[self.fingers[i]].set_next_kinematic_position(iso_to_pose(&p));
        }
    }

    /// The pinch frame's world pose.
    pub fn pinch_pose(&self, bodies: &RigidBodySet) -> Isometry3<f64> {
        pose_to_iso(bodies[self.palm].position())
    }

    /// Every body of the hand.
    pub fn bodies(&self) -> [RigidBodyHandle; 3] {
        [self.palm, self.fingers[0], self.fingers[1]]
    }

    /// The centre of the two pads in the pinch frame (m).
    pub fn pad_centre(&self) -> Vector3<f64> {
        Vector3::new(PAD_X, 0.0, 0.0)
    }

    /// What the renderer draws, posed in the world: palm, thumb and index finger, the curled
    /// fingers, the bare forearm and the sleeve, pointing back to the entry's shoulder.
    pub fn visual_parts(&self, bodies: &RigidBodySet, half: [f64; 2]) -> Vec<HandPart> {
        let pinch = self.pinch_pose(bodies);
        let skin = self.spec.skin;
        let mut parts = vec![HandPart {
            key: "hand/palm",
            shape: cuboid(PALM_HALF),
            pose: pinch * Isometry3::translation(PALM_X, 0.0, 0.0),
            colour: skin,
        }];
        // Fingers from the fingertip (15.5 mm beyond the pinch point) back into the palm.
        let (tip, root) = (0.0155 - FINGER_RADIUS, -0.05);
        let finger = SharedShape::capsule_x(((tip - root) / 2.0) as Real, FINGER_RADIUS as Real);
        for (i, h) in half.iter().enumerate() {
            let side = if i == 0 { 1.0 } else { -1.0 };
            parts.push(HandPart {
                key: "hand/finger",
                shape: finger.clone(),
                pose: pinch
                    * Isometry3::translation((tip + root) / 2.0, side * (h + FINGER_RADIUS), 0.0),
                colour: skin,
            });
        }
        let curled = SharedShape::capsule_x(0.017, 0.0078);
        for k in 0..3 {
            parts.push(HandPart {
                key: "hand/curled",
                shape: curled.clone(),
                pose: pinch * Isometry3::translation(-0.052, -0.014 - 0.015 * k as f64, 0.008),
                colour: skin,
            });
        }
        let wrist = pinch * Point3::new(WRIST_X, 0.0, 0.0);
        let shoulder = Point3::from(self.spec.entry.shoulder());
        let dir = (shoulder - wrist)
            .try_normalize(1e-9)
            .unwrap_or_else(Vector3::z);
        let turn = UnitQuaternion::rotation_between(&Vector3::y(), &dir)
            .unwrap_or_else(UnitQuaternion::identity);
        let along = |from: f64, len: f64| {
            Isometry3::from_parts(
                Translation3::from(wrist.coords + dir * (from + len / 2.0)),
                turn,
            )
        };
        parts.push(HandPart {
            key: "hand/forearm",
            shape: SharedShape::capsule_y((FOREARM.1 / 2.0) as Real, FOREARM.0 as Real),
            pose: along(0.0, FOREARM.1),
            colour: skin,
        });
        parts.push(HandPart {
            key: "hand/sleeve",
            shape: SharedShape::capsule_y((SLEEVE.1 / 2.0) as Real, SLEEVE.0 as Real),
            pose: along(FOREARM.1 * 0.8, SLEEVE.1),
            colour: self.spec.sleeve,
        });
        parts
    }
}
