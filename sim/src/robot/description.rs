//! The WidowX 250 S as described by its URDF, before anything touches a physics world.
//!
//! `RobotDescription::load` parses the URDF with urdf-rs, checks every mesh it references, and
//! extracts what the controller and the physics need: the kinematic chain from `base_link` to the
//! end-effector link, and joint limits, efforts and the finger mimic. Nothing here is typed in
//! by hand: joints, limits, masses and origins all come from the file.

use std::path::{Path, PathBuf};

use nalgebra::{Isometry3, Vector3};

use crate::error::{Result, SimError};
use crate::math::urdf_origin;

/// The six arm joints in the order of Bridge's joint-position actions and of `qpos`.
pub const ARM_JOINTS: [&str; 6] = [
    "waist",
    "shoulder",
    "elbow",
    "forearm_roll",
    "wrist_angle",
    "wrist_rotate",
];
/// The driven finger joint; the right finger mimics it.
pub const LEFT_FINGER: &str = "left_finger";
/// The mimicking finger joint.
pub const RIGHT_FINGER: &str = "right_finger";
/// The end-effector link of the Bridge setup (SimplerEnv `ee_gripper_link`).
pub const EE_LINK: &str = "ee_gripper_link";
/// The root link.
pub const BASE_LINK: &str = "base_link";

/// One joint of the URDF, as much of it as sinkbench uses.
#[derive(Clone, Debug)]
pub struct JointInfo {
    /// URDF joint name.
    pub name: String,
    /// Index in the URDF's joint list.
    pub urdf_index: usize,
    /// Revolute, prismatic or fixed (others are rejected on the arm chain).
    pub kind: JointKind,
    /// Pose of the joint frame in the parent link frame.
    pub origin: Isometry3<f64>,
    /// Joint axis in the joint frame (unit).
    pub axis: Vector3<f64>,
    /// Lower and upper position limit.
    pub limits: [f64; 2],
    /// Maximum effort (N·m or N) from `<limit effort>`.
    pub effort: f64,
    /// Maximum velocity from `<limit velocity>`.
    pub velocity: f64,
    /// Parent link name.
    pub parent: String,
    /// Child link name.
    pub child: String,
    /// `<mimic>`: (joint name, multiplier, offset).
    pub mimic: Option<(String, f64, f64)>,
}

/// The kind of a joint.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JointKind {
    /// Rotation about the axis.
    Revolute,
    /// Translation along the axis.
    Prismatic,
    /// No motion.
    Fixed,
}

/// The parsed, checked robot description.
#[derive(Clone, Debug)]
pub struct RobotDescription {
    /// The URDF file.
    pub urdf_path: PathBuf,
    /// The directory meshes are resolved against.
    pub mesh_dir: PathBuf,
    /// The raw urdf-rs robot (for the physics loader).
    pub robot: urdf_rs::Robot,
    /// Joints from `base_link` to [`EE_LINK`], in order (fixed joints included).
    pub ee_chain: Vec<JointInfo>,
    /// The six arm joints in [`ARM_JOINTS`] order.
    pub arm: Vec<JointInfo>,
    /// The left (driven) finger joint.
    pub left_finger: JointInfo,
    /// The right (mimicking) finger joint.
    pub right_finger: JointInfo,
    /// Total mass of all links (kg), from the URDF inertials.
    pub total_mass: f64,
}

impl RobotDescription {
    /// Parses and checks a URDF; meshes are resolved relative to the URDF's folder.
    pub fn load(urdf_path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(urdf_path).map_err(|source| SimError::Io {
            path: urdf_path.to_path_buf(),
            source,
        })?;
        let mesh_dir = urdf_path.parent().unwrap_or(Path::new(".")).to_path_buf();
        Self::from_str(&text, urdf_path, &mesh_dir)
    }

    /// Parses and checks URDF text; `urdf_path` is only used in messages.
    pub fn from_str(text: &str, urdf_path: &Path, mesh_dir: &Path) -> Result<Self> {
        let robot = urdf_rs::read_from_string(text).map_err(|e| SimError::Urdf {
            path: urdf_path.to_path_buf(),
            message: e.to_string(),
        })?;
        check_meshes(&robot, urdf_path, mesh_dir)?;
        let joint = |name: &str| -> Result<JointInfo> {
            let (i, j) = robot
                .joints
                .iter()
                .enumerate()
                .find(|(_, j)| j.name == name)
                .ok_or_else(|| SimError::UrdfMissing {
                    path: urdf_path.to_path_buf(),
                    kind: "joint",
                    name: name.to_string(),
                })?;
            joint_info(i, j, urdf_path)
        };
        let arm = ARM_JOINTS
            .iter()
            .map(|n| joint(n))
            .collect::<Result<Vec<_>>>()?;
        let left_finger = joint(LEFT_FINGER)?;
        let right_finger = joint(RIGHT_FINGER)?;
        let ee_chain = chain_to(&robot, EE_LINK, urdf_path)?
            .into_iter()
            .map(|i| joint_info(i, &robot.joints[i], urdf_path))
            .collect::<Result<Vec<_>>>()?;
        let total_mass = robot.links.iter().map(|l| l.inertial.mass.value).sum();
        Ok(Self {
            urdf_path: urdf_path.to_path_buf(),
            mesh_dir: mesh_dir.to_path_buf(),
            robot,
            ee_chain,
            arm,
            left_finger,
            right_finger,
            total_mass,
        })
    }

    /// Lower and upper limits of the six arm joints.
    pub fn arm_limits(&self) -> [[f64; 2]; 6] {
        std::array::from_fn(|i| self.arm[i].limits)
    }
}

fn joint_info(urdf_index: usize, j: &urdf_rs::Joint, path: &Path) -> Result<JointInfo> {
    let kind = match j.joint_type {
        urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous => JointKind::Revolute,
        urdf_rs::JointType::Prismatic => JointKind::Prismatic,
        urdf_rs::JointType::Fixed => JointKind::Fixed,
        ref other => {
            return Err(SimError::Urdf {
                path: path.to_path_buf(),
                message: format!("joint `{}` has unsupported type {other:?}", j.name),
            })
        }
    };
    let axis = Vector3::new(j.axis.xyz[0], j.axis.xyz[1], j.axis.xyz[2]);
    let axis = if kind == JointKind::Fixed {
        Vector3::x()
    } else if axis.norm() > 1e-9 {
        axis.normalize()
    } else {
        return Err(SimError::Urdf {
            path: path.to_path_buf(),
            message: format!("joint `{}` has a zero axis", j.name),
        });
    };
    Ok(JointInfo {
        name: j.name.clone(),
        urdf_index,
        kind,
        origin: urdf_origin(*j.origin.xyz, *j.origin.rpy),
        axis,
        limits: [j.limit.lower, j.limit.upper],
        effort: j.limit.effort,
        velocity: j.limit.velocity,
        parent: j.parent.link.clone(),
        child: j.child.link.clone(),
        mimic: j.mimic.as_ref().map(|m| {
            (
                m.joint.clone(),
                m.multiplier.unwrap_or(1.0),
                m.offset.unwrap_or(0.0),
            )
        }),
    })
}

/// Joint indices from the root to `link`, root first.
fn chain_to(robot: &urdf_rs::Robot, link: &str, path: &Path) -> Result<Vec<usize>> {
    if !robot.links.iter().any(|l| l.name == link) {
        return Err(SimError::UrdfMissing {
            path: path.to_path_buf(),
            kind: "link",
            name: link.to_string(),
        });
    }
    let mut chain = Vec::new();
    let mut current = link.to_string();
    while let Some((i, j)) = robot
        .joints
        .iter()
        .enumerate()
        .find(|(_, j)| j.child.link == current)
    {
        chain.push(i);
        current = j.parent.link.clone();
        if chain.len() > robot.joints.len() {
            return Err(SimError::Urdf {
                path: path.to_path_buf(),
                message: "the joint graph has a cycle".into(),
            });
        }
    }
    if current != BASE_LINK {
        return Err(SimError::UrdfMissing {
            path: path.to_path_buf(),
            kind: "link",
            name: BASE_LINK.into(),
        });
    }
    chain.reverse();
    Ok(chain)
}

/// rapier3d-urdf silently drops colliders whose mesh fails to load; check them first.
fn check_meshes(robot: &urdf_rs::Robot, urdf_path: &Path, mesh_dir: &Path) -> Result<()> {
    for link in &robot.links {
        let geoms = link
            .collision
            .iter()
            .map(|c| &c.geometry)
            .chain(link.visual.iter().map(|v| &v.geometry));
        for g in geoms {
            if let urdf_rs::Geometry::Mesh { filename, .. } = g {
                if filename.contains("://") {
                    return Err(SimError::Mesh {
                        mesh: filename.into(),
                        referenced_by: urdf_path.to_path_buf(),
                        message: "URI mesh paths (package://, file://) are not supported; use \
                                  paths relative to the URDF"
                            .into(),
                    });
                }
                let full = mesh_dir.join(filename);
                let meta = std::fs::metadata(&full).map_err(|e| SimError::Mesh {
                    mesh: full.clone(),
                    referenced_by: urdf_path.to_path_buf(),
                    message: e.to_string(),
                })?;
                if meta.len() == 0 {
                    return Err(SimError::Mesh {
                        mesh: full,
                        referenced_by: urdf_path.to_path_buf(),
                        message: "file is empty".into(),
                    });
                }
            }
        }
    }
    Ok(())
}
