//! What a world tells of its state: time, the arm's or the hand's pose, joints and gripper,
//! and what the renderer draws of the fixtures and the robot.

use nalgebra::{Isometry3, Vector3};
use rapier3d::prelude::*;

use super::fixtures::FLOOR;
use super::{Body, World};
use crate::controller::Controller;
use crate::hand::HandPart;
use crate::math::pose_to_iso;
use crate::robot::GripperGeometry;
use crate::settings::SimSettings;

impl World {
    /// Control steps taken so far.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// Simulated time (s).
    pub fn time(&self) -> f64 {
        self.steps as f64 / self.settings.control_hz
    }

    /// The settings this world runs with.
    pub fn settings(&self) -> &SimSettings {
        &self.settings
    }

    /// The robot's controller (target pose, joint targets, kinematics); None for a hand.
    pub fn controller(&self) -> Option<&Controller> {
        match &self.body {
            Body::Robot { controller, .. } => Some(controller),
            Body::Hand { .. } => None,
        }
    }

    /// Whether a human hand acts here instead of the robot.
    pub fn is_hand(&self) -> bool {
        matches!(self.body, Body::Hand { .. })
    }

    /// Robot base pose in the world (for a hand, the frame its actions are given in).
    pub fn base_pose(&self) -> &Isometry3<f64> {
        &self.base_pose
    }

    /// Measured end-effector (`ee_gripper_link`, or the hand's pinch point) pose in the robot
    /// base frame.
    pub fn ee_pose(&self) -> Isometry3<f64> {
        self.base_pose.inverse() * self.ee_world_pose()
    }

    /// Measured joint positions: six arm joints, then left and right finger; None for a hand.
    pub fn joint_positions(&self) -> Option<[f64; 8]> {
        match &self.body {
            Body::Robot { robot, .. } => {
                Some(robot.joint_positions(&self.physics.multibody_joints))
            }
            Body::Hand { .. } => None,
        }
    }

    /// The gripper's geometry (the hand's pinch opens as wide).
    pub fn gripper_geometry(&self) -> &GripperGeometry {
        &self.gripper
    }

    /// Gap between the finger pads (m).
    pub fn gripper_gap(&self) -> f64 {
        match &self.body {
            Body::Robot { robot, .. } => {
                let q = robot.joint_positions(&self.physics.multibody_joints);
                self.gripper.gap(q[6], q[7])
            }
            Body::Hand { pinch, .. } => pinch.gap(),
        }
    }

    /// The finger pads' colliders (left, right), the robot's or the hand's.
    pub(super) fn pads(&self) -> [ColliderHandle; 2] {
        match &self.body {
            Body::Robot { robot, .. } => robot.pads,
            Body::Hand { bodies, .. } => bodies.pads,
        }
    }

    /// The hand's drawn parts, posed in the world (empty for the robot).
    pub fn hand_parts(&self) -> Vec<HandPart> {
        match &self.body {
            Body::Robot { .. } => Vec::new(),
            Body::Hand { bodies, pinch, .. } => {
                bodies.visual_parts(&self.physics.bodies, pinch.half_gaps())
            }
        }
    }

    /// Centre of the finger pads in the end-effector frame (m): where a grasp closes.
    pub fn pad_centre_in_ee(&self) -> Vector3<f64> {
        let robot = match &self.body {
            Body::Robot { robot, .. } => robot,
            Body::Hand { bodies, .. } => return bodies.pad_centre(),
        };
        let ee = robot.ee_world_pose(&self.physics.bodies);
        let mut c = Vector3::zeros();
        for pad in robot.pads {
            let col = &self.physics.colliders[pad];
            let parent = col.parent().map(|h| *self.physics.bodies[h].position());
            let pose = parent.unwrap_or(Pose::IDENTITY)
                * col.position_wrt_parent().copied().unwrap_or(Pose::IDENTITY);
            c += pose_to_iso(&pose).translation.vector;
        }
        ee.inverse_transform_point(&(c / 2.0).into()).coords
    }

    /// Fixture shapes with their world poses, keyed `fixture/...` (for the renderer; the floor,
    /// which no camera sees, is left out).
    pub fn fixture_shapes(&self) -> Vec<(String, SharedShape, Pose)> {
        self.fixtures
            .iter()
            .filter(|(k, _)| k != FLOOR)
            .map(|(k, h)| {
                let c = &self.physics.colliders[*h];
                (k.clone(), c.shared_shape().clone(), *c.position())
            })
            .collect()
    }

    /// World AABBs `[x0, y0, z0, x1, y1, z1]` of the fixture colliders (counter, sink parts,
    /// stove, walls; not the floor): the obstacles a privileged planner steers fingers clear of.
    pub fn fixture_aabbs(&self) -> Vec<[f64; 6]> {
        self.fixtures
            .iter()
            .filter(|(k, _)| k != FLOOR)
            .map(|(_, h)| {
                let c = &self.physics.colliders[*h];
                let a = c.shape().compute_aabb(c.position());
                let (mn, mx) = (a.mins, a.maxs);
                [mn.x, mn.y, mn.z, mx.x, mx.y, mx.z].map(f64::from)
            })
            .collect()
    }

    /// Visual meshes of each robot link: (link name, [(OBJ path, scale, pose in the link)]).
    pub fn robot_visuals(&self) -> Vec<(String, Vec<crate::robot::physics::LinkVisual>)> {
        let Body::Robot { robot, .. } = &self.body else {
            return Vec::new();
        };
        robot
            .link_names
            .iter()
            .cloned()
            .zip(robot.link_visuals.iter().cloned())
            .collect()
    }

    /// World pose of each robot link.
    pub fn robot_link_poses(&self) -> Vec<(String, Isometry3<f64>)> {
        let Body::Robot { robot, .. } = &self.body else {
            return Vec::new();
        };
        robot
            .link_names
            .iter()
            .zip(&robot.link_bodies)
            .map(|(n, b)| (n.clone(), pose_to_iso(self.physics.bodies[*b].position())))
            .collect()
    }

    /// World pose of the end-effector frame (`ee_gripper_link`).
    pub fn ee_world_pose(&self) -> Isometry3<f64> {
        match &self.body {
            Body::Robot { robot, .. } => robot.ee_world_pose(&self.physics.bodies),
            Body::Hand { bodies, .. } => bodies.pinch_pose(&self.physics.bodies),
        }
    }

    /// World position of the end-effector point (`ee_gripper_link`).
    pub fn ee_world_position(&self) -> Vector3<f64> {
        self.ee_world_pose().translation.vector
    }

    /// Poses of every body, in insertion order: the world's full state for determinism checks.
    pub fn body_poses(&self) -> Vec<[f32; 7]> {
        self.physics
            .bodies
            .iter()
            .map(|(_, b)| {
                let p = b.position();
                let (t, r) = (p.translation, p.rotation);
                [t.x, t.y, t.z, r.x, r.y, r.z, r.w]
            })
            .collect()
    }
}
