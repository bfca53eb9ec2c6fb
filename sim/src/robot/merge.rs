//! Folding fixed-joint links into their parents before the robot becomes a multibody.
//!
//! The WidowX URDF has five fixed joints (ee_arm, gripper, gripper_bar, ee_bar, ee_gripper):
//! as multibody links they cost solver time and carry no motion. Merging each fixed child into
//! its parent (colliders and visuals moved by the joint origin, masses and inertias combined by
//! the parallel-axis theorem) leaves the nine links that actually move. Every inertia is also
//! rotated into its link's axes, since rapier3d-urdf reads an inertial's position but not its
//! `rpy`.

use std::collections::BTreeMap;

use nalgebra::{Isometry3, Matrix3, Point3, Vector3};

use crate::math::{rotation_to_euler, urdf_origin};

/// Where a merged link went: the surviving ancestor and the merged link's pose in it.
#[derive(Clone, Debug)]
pub struct MergedLink {
    /// Name of the link it was folded into.
    pub into: String,
    /// Pose of the merged link's frame in that link's frame.
    pub offset: Isometry3<f64>,
}

/// The merged robot, and for every link that disappeared, where it went.
pub fn merge_fixed_links(robot: &urdf_rs::Robot) -> (urdf_rs::Robot, BTreeMap<String, MergedLink>) {
    let mut links: Vec<urdf_rs::Link> = robot.links.clone();
    for l in &mut links {
        normalise_inertial(&mut l.inertial);
    }
    let mut joints: Vec<urdf_rs::Joint> = robot.joints.clone();
    let mut merged: BTreeMap<String, MergedLink> = BTreeMap::new();
    while let Some(ji) = joints
        .iter()
        .position(|j| matches!(j.joint_type, urdf_rs::JointType::Fixed))
    {
        let j = joints.remove(ji);
        let t = urdf_origin(*j.origin.xyz, *j.origin.rpy);
        let (parent, child) = (j.parent.link.clone(), j.child.link.clone());
        let Some(ci) = links.iter().position(|l| l.name == child) else {
            continue;
        };
        let child_link = links.remove(ci);
        let is_frame = child_link.collision.is_empty() && child_link.visual.is_empty();
        let Some(parent_link) = links.iter_mut().find(|l| l.name == parent) else {
            continue;
        };
        for mut c in child_link.collision {
            c.origin = compose(&t, &c.origin);
            parent_link.collision.push(c);
        }
        for mut v in child_link.visual {
            v.origin = compose(&t, &v.origin);
            parent_link.visual.push(v);
        }
        // A link with no geometry is a named frame; its URDF inertia (1 g with 1e-3 kg m^2,
        // a radius of gyration of 1 m) is a placeholder, so only its mass is kept.
        let mut child_inertial = child_link.inertial.clone();
        if is_frame {
            set_tensor(&mut child_inertial.inertia, &Matrix3::zeros());
        }
        parent_link.inertial = combine(&parent_link.inertial, &child_inertial, &t);
        // Joints hanging from the child now hang from the parent.
        for other in &mut joints {
            if other.parent.link == child {
                other.parent.link = parent.clone();
                other.origin = compose(&t, &other.origin);
            }
        }
        // Links merged into the child earlier follow it.
        for m in merged.values_mut() {
            if m.into == child {
                m.into = parent.clone();
                m.offset = t * m.offset;
            }
        }
        merged.insert(
            child,
            MergedLink {
                into: parent,
                offset: t,
            },
        );
    }
    let out = urdf_rs::Robot {
        name: robot.name.clone(),
        links,
        joints,
        materials: robot.materials.clone(),
    };
    (out, merged)
}

fn compose(t: &Isometry3<f64>, o: &urdf_rs::Pose) -> urdf_rs::Pose {
    let p = t * urdf_origin(*o.xyz, *o.rpy);
    let v = p.translation.vector;
    urdf_rs::Pose {
        xyz: urdf_rs::Vec3([v.x, v.y, v.z]),
        rpy: urdf_rs::Vec3(rotation_to_euler(&p.rotation)),
    }
}

fn tensor(i: &urdf_rs::Inertia) -> Matrix3<f64> {
    Matrix3::new(
        i.ixx, i.ixy, i.ixz, i.ixy, i.iyy, i.iyz, i.ixz, i.iyz, i.izz,
    )
}

fn set_tensor(i: &mut urdf_rs::Inertia, m: &Matrix3<f64>) {
    i.ixx = m[(0, 0)];
    i.iyy = m[(1, 1)];
    i.izz = m[(2, 2)];
    i.ixy = m[(0, 1)];
    i.ixz = m[(0, 2)];
    i.iyz = m[(1, 2)];
}

/// Rotates the inertia into the link's axes and zeroes the inertial `rpy`.
fn normalise_inertial(inertial: &mut urdf_rs::Inertial) {
    let r = urdf_origin([0.0; 3], *inertial.origin.rpy)
        .rotation
        .to_rotation_matrix();
    let m = r.matrix() * tensor(&inertial.inertia) * r.matrix().transpose();
    set_tensor(&mut inertial.inertia, &m);
    inertial.origin.rpy = urdf_rs::Vec3([0.0; 3]);
}

/// Mass properties of `a` (in its link frame) plus `b` (in a frame placed at `t` in it).
fn combine(a: &urdf_rs::Inertial, b: &urdf_rs::Inertial, t: &Isometry3<f64>) -> urdf_rs::Inertial {
    let (ma, mb) = (a.mass.value, b.mass.value);
    let ca = Vector3::from(*a.origin.xyz);
    let cb = (t * Point3::from(Vector3::from(*b.origin.xyz))).coords;
    let rb = t.rotation.to_rotation_matrix();
    let ib = rb.matrix() * tensor(&b.inertia) * rb.matrix().transpose();
    let m = ma + mb;
    let c = if m > 0.0 { (ca * ma + cb * mb) / m } else { ca };
    let shift =
        |mass: f64, d: Vector3<f64>| (Matrix3::identity() * d.dot(&d) - d * d.transpose()) * mass;
    let total = tensor(&a.inertia) + shift(ma, ca - c) + ib + shift(mb, cb - c);
    let mut out = a.clone();
    out.mass.value = m;
    out.origin.xyz = urdf_rs::Vec3([c.x, c.y, c.z]);
    set_tensor(&mut out.inertia, &total);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn inertial(m: f64, c: [f64; 3], d: f64) -> urdf_rs::Inertial {
        urdf_rs::Inertial {
            origin: urdf_rs::Pose {
                xyz: urdf_rs::Vec3(c),
                rpy: urdf_rs::Vec3([0.0; 3]),
            },
            mass: urdf_rs::Mass { value: m },
            inertia: urdf_rs::Inertia {
                ixx: d,
                ixy: 0.0,
                ixz: 0.0,
                iyy: d,
                iyz: 0.0,
                izz: d,
            },
        }
    }

    #[test]
    fn two_point_masses_combine_by_the_parallel_axis_theorem() {
        // Two 1 kg points 0.2 m apart on x: COM in the middle, Iyy = Izz = 2 * 1 * 0.1^2.
        let a = inertial(1.0, [0.0; 3], 0.0);
        let b = inertial(1.0, [0.0; 3], 0.0);
        let t = Isometry3::translation(0.2, 0.0, 0.0);
        let c = combine(&a, &b, &t);
        assert!((c.mass.value - 2.0).abs() < 1e-12);
        assert!((c.origin.xyz[0] - 0.1).abs() < 1e-12);
        assert!(c.inertia.ixx.abs() < 1e-12);
        assert!((c.inertia.iyy - 0.02).abs() < 1e-12 && (c.inertia.izz - 0.02).abs() < 1e-12);
    }
}

#[cfg(test)]
mod widowx_tests {
    use super::*;
    use crate::robot::description::{RobotDescription, EE_LINK};
    use crate::robot::Kinematics;

    fn widowx() -> RobotDescription {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/widowx250s");
        RobotDescription::load(&dir.join("wx250s.urdf")).expect("URDF loads")
    }

    #[test]
    fn merging_keeps_the_moving_links_and_the_geometry_mass() {
        let desc = widowx();
        let (robot, merged) = merge_fixed_links(&desc.robot);
        assert_eq!(
            robot.links.len(),
            9,
            "links: {:?}",
            robot.links.iter().map(|l| &l.name).collect::<Vec<_>>()
        );
        assert!(robot
            .joints
            .iter()
            .all(|j| !matches!(j.joint_type, urdf_rs::JointType::Fixed)));
        let total: f64 = robot.links.iter().map(|l| l.inertial.mass.value).sum();
        assert!(
            (total - desc.total_mass).abs() < 1e-9,
            "mass {total} vs {}",
            desc.total_mass
        );
        let colliders: usize = robot.links.iter().map(|l| l.collision.len()).sum();
        let before: usize = desc.robot.links.iter().map(|l| l.collision.len()).sum();
        assert_eq!(colliders, before);
        assert_eq!(merged[EE_LINK].into, "gripper_link");
    }

    #[test]
    fn merged_end_effector_offset_matches_the_chain() {
        // FK at q = 0 to ee_gripper_link equals FK to gripper_link times the merged offset.
        let desc = widowx();
        let (_, merged) = merge_fixed_links(&desc.robot);
        let kin = Kinematics::new(&desc);
        let ee = kin.forward(&[0.0; 6]);
        // gripper_link sits at the wrist_rotate joint; the chain after it is fixed joints only.
        let wrist = desc
            .ee_chain
            .iter()
            .take_while(|j| j.name != "ee_arm")
            .fold(Isometry3::identity(), |t, j| t * j.origin);
        let via_merge = wrist * merged[EE_LINK].offset;
        assert!((via_merge.translation.vector - ee.translation.vector).norm() < 1e-12);
        assert!(via_merge.rotation.angle_to(&ee.rotation) < 1e-12);
    }
}
