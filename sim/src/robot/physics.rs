//! Inserting the WidowX into a Rapier world, and driving its joints.
//!
//! The description is turned into bodies and colliders by rapier3d-urdf (convex hulls of the
//! collision meshes), then adjusted where the URDF is not enough for stable grasps: the finger
//! hulls are replaced by flat box pads (the hull's tapered inner face touches objects at a single
//! point and lets them pivot), the `<mimic>` the loader ignores becomes a multibody DoF coupling,
//! and the joint drives get their force limits from the URDF `effort`. Fixed-joint links are
//! merged into their parents first (robot/merge.rs).

use nalgebra::Isometry3;
use rapier3d::prelude::*;
use rapier3d_urdf::{UrdfLoaderOptions, UrdfMultibodyOptions, UrdfRobot};

use super::description::{RobotDescription, EE_LINK};
use super::gripper;
use super::merge::merge_fixed_links;
use crate::error::{Result, SimError};
use crate::math::iso_to_pose;
use crate::settings::SimSettings;
use crate::shapes::simplified_hull;

/// Collision group of the robot's links.
pub const ROBOT_GROUP: Group = Group::GROUP_1;
/// Collision group of fixtures and objects.
pub const SCENE_GROUP: Group = Group::GROUP_2;

// The pads' size, as f32 for Rapier; the geometry lives in robot/gripper.rs.
const PAD_THICKNESS: f32 = gripper::PAD_THICKNESS as f32;
const PAD_LENGTH: f32 = gripper::PAD_LENGTH as f32;
const PAD_HEIGHT: f32 = gripper::PAD_HEIGHT as f32;
const PAD_INNER_FACE: f32 = gripper::PAD_INNER_FACE as f32;

/// A link's visual mesh: (OBJ path, scale, pose in the link frame).
pub type LinkVisual = (std::path::PathBuf, [f64; 3], Isometry3<f64>);

/// Handles of the robot inside a world.
#[derive(Clone, Debug)]
pub struct RobotHandles {
    /// Body of every moving link (fixed-joint links are merged into their parents).
    pub link_bodies: Vec<RigidBodyHandle>,
    /// Link names, parallel to `link_bodies`.
    pub link_names: Vec<String>,
    /// Visual meshes per link, parallel to `link_bodies`: (OBJ path, scale, pose in the link).
    pub link_visuals: Vec<Vec<LinkVisual>>,
    /// The six arm joints.
    pub arm: [MultibodyJointHandle; 6],
    /// Left (driven) and right finger joints.
    pub fingers: [MultibodyJointHandle; 2],
    /// The finger pad colliders (left, right).
    pub pads: [ColliderHandle; 2],
    /// The body carrying the end-effector frame (gripper_link once fixed links are merged).
    pub ee_body: RigidBodyHandle,
    /// Pose of `ee_gripper_link` in that body's frame.
    pub ee_offset: Isometry3<f64>,
    /// Pose of base_link in the world.
    pub base_pose: Isometry3<f64>,
    /// Per arm joint: (stiffness, damping, max force).
    arm_drive: [(f32, f32, f32); 6],
    /// Finger drive (stiffness, damping, max force).
    finger_drive: (f32, f32, f32),
}

/// Inserts the robot, fixed at `base_pose` (world frame), at joint configuration `qpos`
/// (6 arm joints then the two fingers).
pub fn insert_robot(
    desc: &RobotDescription,
    settings: &SimSettings,
    base_pose: &Isometry3<f64>,
    qpos: &[f64; 8],
    bodies: &mut RigidBodySet,
    colliders: &mut ColliderSet,
    multibodies: &mut MultibodyJointSet,
) -> Result<RobotHandles> {
    let options = UrdfLoaderOptions {
        create_colliders_from_collision_shapes: true,
        create_colliders_from_visual_shapes: false,
        apply_imported_mass_props: true,
        enable_joint_collisions: false,
        make_roots_fixed: true,
        mesh_converter: Some(MeshConverter::ConvexHull),
        shift: iso_to_pose(base_pose),
        collider_blueprint: ColliderBuilder::default()
            .density(0.0)
            .friction(0.5)
            .collision_groups(InteractionGroups::new(
                ROBOT_GROUP,
                SCENE_GROUP,
                InteractionTestMode::And,
            )),
        rigid_body_blueprint: RigidBodyBuilder::dynamic().can_sleep(false),
        squeeze_empty_fixed_links: false,
        ..Default::default()
    };
    let (robot, merged) = merge_fixed_links(&desc.robot);
    let mut urdf = UrdfRobot::from_robot(&robot, options, &desc.mesh_dir);

    // rapier3d-urdf drops a collider silently when its mesh fails to load.
    for (link, ul) in robot.links.iter().zip(&urdf.links) {
        if !link.collision.is_empty() && ul.colliders.is_empty() {
            return Err(SimError::Mesh {
                mesh: format!("collision mesh of link `{}`", link.name).into(),
                referenced_by: desc.urdf_path.clone(),
                message: "the mesh loader produced no shape (malformed or unsupported mesh)".into(),
            });
        }
    }

    // Fewer hull corners, the same shape within a fraction of a millimetre: the links move
    // every substep, and their bounding boxes and contact queries cost in proportion to the
    // corners. (Objects and the sink keep their hulls as they are: simplifying those too was
    // tried, and changed which trials the expert wins, for 1-2 ms a step.)
    for ul in &mut urdf.links {
        for c in &mut ul.colliders {
            let simpler = simplified_hull(c.collider.shared_shape().clone());
            c.collider.set_shape(simpler);
        }
    }

    let link_index = |name: &str| robot.links.iter().position(|l| l.name == name);
    let finger_links = [
        link_index(&desc.left_finger.child),
        link_index(&desc.right_finger.child),
    ];
    for (side, li) in finger_links.iter().enumerate() {
        let li = li.ok_or_else(|| SimError::UrdfMissing {
            path: desc.urdf_path.clone(),
            kind: "link",
            name: [&desc.left_finger.child, &desc.right_finger.child][side].clone(),
        })?;
        let hull = &urdf.links[li].colliders[0].collider;
        // Not yet attached to a body: `position()` is the pose in the link frame.
        let aabb = hull.shape().compute_aabb(hull.position());
        // Left finger slides along +y, so its inner face looks toward -y; the right mirrors it.
        let sign = if side == 0 { -1.0 } else { 1.0 };
        let center = Vector::new(
            aabb.maxs.x - PAD_LENGTH / 2.0,
            sign * (PAD_INNER_FACE - PAD_THICKNESS / 2.0),
            (aabb.mins.z + aabb.maxs.z) / 2.0,
        );
        let pad = ColliderBuilder::cuboid(PAD_LENGTH / 2.0, PAD_THICKNESS / 2.0, PAD_HEIGHT / 2.0)
            .position(Pose::from_translation(center))
            .density(0.0)
            .friction(settings.finger_friction)
            .collision_groups(InteractionGroups::new(
                ROBOT_GROUP,
                SCENE_GROUP,
                InteractionTestMode::And,
            ))
            .build();
        urdf.links[li].colliders.truncate(1);
        urdf.links[li].colliders[0].collider = pad;
    }

    let handles = urdf.insert_using_multibody_joints(
        bodies,
        colliders,
        multibodies,
        UrdfMultibodyOptions::DISABLE_SELF_CONTACTS,
    );
    let joint_handle = |name: &str| -> Result<MultibodyJointHandle> {
        robot
            .joints
            .iter()
            .position(|j| j.name == name)
            .and_then(|i| handles.joints[i].joint)
            .ok_or_else(|| SimError::Urdf {
                path: desc.urdf_path.clone(),
                message: format!("joint `{name}` could not be inserted as a multibody joint"),
            })
    };
    let arm: [MultibodyJointHandle; 6] = {
        let v = desc
            .arm
            .iter()
            .map(|j| joint_handle(&j.name))
            .collect::<Result<Vec<_>>>()?;
        [v[0], v[1], v[2], v[3], v[4], v[5]]
    };
    let fingers = [
        joint_handle(&desc.left_finger.name)?,
        joint_handle(&desc.right_finger.name)?,
    ];
    let pads = [
        handles.links[finger_links[0].unwrap_or_default()].colliders[0].handle,
        handles.links[finger_links[1].unwrap_or_default()].colliders[0].handle,
    ];
    // The end-effector frame link was folded into the gripper: keep its offset there.
    let (ee_link, ee_offset) = match merged.get(EE_LINK) {
        Some(m) => (m.into.as_str(), m.offset),
        None => (EE_LINK, Isometry3::identity()),
    };
    let ee = link_index(ee_link).ok_or_else(|| SimError::UrdfMissing {
        path: desc.urdf_path.clone(),
        kind: "link",
        name: EE_LINK.into(),
    })?;

    let arm_drive = std::array::from_fn(|i| {
        (
            settings.arm_stiffness[i] as f32,
            settings.arm_damping[i] as f32,
            desc.arm[i].effort as f32,
        )
    });
    let finger_drive = (
        settings.finger_stiffness as f32,
        settings.finger_damping as f32,
        desc.left_finger.effort as f32,
    );
    let robot = RobotHandles {
        link_bodies: handles.links.iter().map(|l| l.body).collect(),
        link_names: robot.links.iter().map(|l| l.name.clone()).collect(),
        link_visuals: robot
            .links
            .iter()
            .map(|l| {
                l.visual
                    .iter()
                    .filter_map(|v| match &v.geometry {
                        urdf_rs::Geometry::Mesh { filename, scale } => Some((
                            desc.mesh_dir.join(filename),
                            scale.map(|s| *s).unwrap_or([1.0; 3]),
                            crate::math::urdf_origin(*v.origin.xyz, *v.origin.rpy),
                        )),
                        _ => None,
                    })
                    .collect()
            })
            .collect(),
        arm,
        fingers,
        pads,
        ee_body: handles.links[ee].body,
        ee_offset,
        base_pose: *base_pose,
        arm_drive,
        finger_drive,
    };

    // The mimic tag: right finger = multiplier · left + offset, as a DoF coupling.
    let (mult, offset) = desc
        .right_finger
        .mimic
        .as_ref()
        .map(|(_, m, o)| (*m, *o))
        .unwrap_or((1.0, 0.0));
    let (_, left_link) = multibodies
        .get(fingers[0])
        .ok_or_else(|| missing_multibody(desc))?;
    let (mb, right_link) = multibodies
        .get_mut(fingers[1])
        .ok_or_else(|| missing_multibody(desc))?;
    mb.add_dof_coupling(MultibodyDofCoupling {
        link1: left_link,
        dof1: 0,
        axis1: 0,
        link2: right_link,
        dof2: 0,
        axis2: 0,
        coeff: mult as Real,
        offset: offset as Real,
    });

    // Insertion puts every joint at coordinate 0; move to the start configuration.
    let mut disp = vec![0.0; mb.ndofs()];
    let all: Vec<MultibodyJointHandle> = arm.iter().chain(fingers.iter()).copied().collect();
    for (k, h) in all.iter().enumerate() {
        let (_, link_id) = multibodies.get(*h).ok_or_else(|| missing_multibody(desc))?;
        let (mb, _) = multibodies
            .get_mut(*h)
            .ok_or_else(|| missing_multibody(desc))?;
        let link = mb.link(link_id).ok_or_else(|| missing_multibody(desc))?;
        disp.resize(mb.ndofs(), 0.0);
        disp[link.assembly_id()] = qpos[k] as Real;
    }
    let (mb, _) = multibodies
        .get_mut(arm[0])
        .ok_or_else(|| missing_multibody(desc))?;
    mb.apply_displacements(&disp);
    mb.forward_kinematics(bodies, true);
    mb.update_rigid_bodies(bodies, false);

    let q0: [f64; 6] = std::array::from_fn(|i| qpos[i]);
    robot.set_targets(multibodies, &q0, &[0.0; 6], qpos[6]);
    Ok(robot)
}

fn missing_multibody(desc: &RobotDescription) -> SimError {
    SimError::Urdf {
        path: desc.urdf_path.clone(),
        message: "the robot's multibody disappeared after insertion".into(),
    }
}

impl RobotHandles {
    /// World pose of `ee_gripper_link`.
    pub fn ee_world_pose(&self, bodies: &RigidBodySet) -> Isometry3<f64> {
        crate::math::pose_to_iso(bodies[self.ee_body].position()) * self.ee_offset
    }

    /// Sets the arm drives to `q` with feed-forward velocity `qd`, and the finger drive to `finger`.
    pub fn set_targets(
        &self,
        multibodies: &mut MultibodyJointSet,
        q: &[f64; 6],
        qd: &[f64; 6],
        finger: f64,
    ) {
        for (i, h) in self.arm.iter().enumerate() {
            if let Some((mb, link)) = multibodies.get_mut_internal(*h) {
                if let Some(l) = mb.link_mut(link) {
                    let (kp, kd, fmax) = self.arm_drive[i];
                    l.joint
                        .data
                        .set_motor(JointAxis::AngX, q[i] as Real, qd[i] as Real, kp, kd)
                        .set_motor_max_force(JointAxis::AngX, fmax)
                        .set_motor_model(JointAxis::AngX, MotorModel::ForceBased);
                }
            }
        }
        let (kp, kd, fmax) = self.finger_drive;
        if let Some((mb, link)) = multibodies.get_mut_internal(self.fingers[0]) {
            if let Some(l) = mb.link_mut(link) {
                l.joint
                    .data
                    .set_motor(JointAxis::LinX, finger as Real, 0.0, kp, kd)
                    .set_motor_max_force(JointAxis::LinX, fmax)
                    .set_motor_model(JointAxis::LinX, MotorModel::ForceBased);
            }
        }
    }

    /// Current joint positions: six arm joints, then left and right finger.
    pub fn joint_positions(&self, multibodies: &MultibodyJointSet) -> [f64; 8] {
        let mut q = [0.0; 8];
        for (k, h) in self.arm.iter().chain(self.fingers.iter()).enumerate() {
            if let Some((mb, link)) = multibodies.get(*h) {
                if let Some(l) = mb.link(link) {
                    // Revolute joints keep their angle in the angular part, prismatic in the
                    // linear part of the spatial coordinates.
                    let c = l.joint.coords();
                    q[k] = if k < 6 { c[3] as f64 } else { c[0] as f64 };
                }
            }
        }
        q
    }
}
