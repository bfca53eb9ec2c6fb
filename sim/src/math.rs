//! Small math helpers shared by kinematics and the controller: the Bridge Euler convention and
//! conversions between rapier's glam types (f32) and nalgebra (f64, used for kinematics).

use nalgebra::{Isometry3, Rotation3, Translation3, UnitQuaternion, Vector3};
use rapier3d::math::{Pose, Rotation, Vector};

/// Rotation from Bridge Euler angles: `R = Rz(yaw)·Ry(pitch)·Rx(roll)`
/// (bridge_data_robot `transformation_utils.py:eulerAnglesToRotationMatrix`).
pub fn euler_to_rotation(roll: f64, pitch: f64, yaw: f64) -> UnitQuaternion<f64> {
    UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw)
        * UnitQuaternion::from_axis_angle(&Vector3::y_axis(), pitch)
        * UnitQuaternion::from_axis_angle(&Vector3::x_axis(), roll)
}

/// Inverse of [`euler_to_rotation`]: `(roll, pitch, yaw)`.
pub fn rotation_to_euler(q: &UnitQuaternion<f64>) -> [f64; 3] {
    // nalgebra's euler_angles uses the same extrinsic x-y-z (= R = Rz Ry Rx) convention.
    let (r, p, y) = q.euler_angles();
    [r, p, y]
}

/// Top-down gripper (fingers pointing at -z) with the given yaw, at `p` (base frame).
pub fn top_down(p: Vector3<f64>, yaw: f64) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::from(p),
        euler_to_rotation(0.0, std::f64::consts::FRAC_PI_2, yaw),
    )
}

/// A glam pose as a nalgebra isometry.
pub fn pose_to_iso(p: &Pose) -> Isometry3<f64> {
    let t = p.translation;
    let r = p.rotation;
    Isometry3::from_parts(
        Translation3::new(t.x as f64, t.y as f64, t.z as f64),
        UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
            r.w as f64, r.x as f64, r.y as f64, r.z as f64,
        )),
    )
}

/// A nalgebra isometry as a glam pose.
pub fn iso_to_pose(i: &Isometry3<f64>) -> Pose {
    let t = i.translation.vector;
    let q = i.rotation.quaternion();
    Pose::from_parts(
        Vector::new(t.x as f32, t.y as f32, t.z as f32),
        Rotation::from_xyzw(q.i as f32, q.j as f32, q.k as f32, q.w as f32).normalize(),
    )
}

/// URDF `<origin xyz rpy>` as an isometry (rpy fixed-axis: `Rz·Ry·Rx`).
pub fn urdf_origin(xyz: [f64; 3], rpy: [f64; 3]) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(xyz[0], xyz[1], xyz[2]),
        euler_to_rotation(rpy[0], rpy[1], rpy[2]),
    )
}

/// Angle in radians between two orientations.
pub fn angle_between(a: &UnitQuaternion<f64>, b: &UnitQuaternion<f64>) -> f64 {
    a.angle_to(b)
}

/// The rotation vector (axis·angle) taking `from` to `to`, expressed in the common frame.
pub fn rotation_error(from: &UnitQuaternion<f64>, to: &UnitQuaternion<f64>) -> Vector3<f64> {
    (to * from.inverse()).scaled_axis()
}

/// Rotation about `axis` by `angle`, as a matrix (used by forward kinematics).
pub fn axis_rotation(axis: &Vector3<f64>, angle: f64) -> Rotation3<f64> {
    Rotation3::from_axis_angle(&nalgebra::Unit::new_normalize(*axis), angle)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn euler_round_trip_matches_bridge_convention() {
        let q = euler_to_rotation(0.1, -0.2, 0.3);
        let m = q.to_rotation_matrix();
        // Rz·Ry·Rx written out for the (2,0) entry: -sin(pitch).
        assert!((m[(2, 0)] + (-0.2f64).sin()).abs() < 1e-12);
        let [r, p, y] = rotation_to_euler(&q);
        assert!((r - 0.1).abs() < 1e-12 && (p + 0.2).abs() < 1e-12 && (y - 0.3).abs() < 1e-12);
    }

    #[test]
    fn pose_conversion_round_trips() {
        let iso = urdf_origin([0.1, -0.2, 0.3], [0.4, 0.5, -0.6]);
        let back = pose_to_iso(&iso_to_pose(&iso));
        assert!((back.translation.vector - iso.translation.vector).norm() < 1e-6);
        assert!(back.rotation.angle_to(&iso.rotation) < 1e-6);
    }
}
