//! Geometry conventions shared by policies: Bridge's Euler angles (`R = Rz·Ry·Rx`, the same
//! extrinsic x-y-z convention as nalgebra's `euler_angles`) and the 7-D proprio state.

use nalgebra::{Isometry3, UnitQuaternion, Vector3};

/// Rotation from Bridge Euler angles `(roll, pitch, yaw)`.
pub fn euler_to_rotation(roll: f64, pitch: f64, yaw: f64) -> UnitQuaternion<f64> {
    UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw)
        * UnitQuaternion::from_axis_angle(&Vector3::y_axis(), pitch)
        * UnitQuaternion::from_axis_angle(&Vector3::x_axis(), roll)
}

/// Inverse of [`euler_to_rotation`].
pub fn rotation_to_euler(q: &UnitQuaternion<f64>) -> [f64; 3] {
    let (r, p, y) = q.euler_angles();
    [r, p, y]
}

/// Bridge's 7-D proprio state `[x, y, z, roll, pitch, yaw, gripper]` of an end-effector pose
/// (base frame) and a gripper opening (1 = open, 0 = closed).
pub fn bridge_state(ee: &Isometry3<f64>, gripper: f64) -> [f64; 7] {
    let t = ee.translation.vector;
    let [r, p, y] = rotation_to_euler(&ee.rotation);
    [t.x, t.y, t.z, r, p, y, gripper]
}
