//! The motion layer's geometry: top-down gripper poses and the Bridge delta action between
//! two poses, scaled into bridge_orig's q01..q99 box.

use nalgebra::{Isometry3, Translation3, Vector3};

use crate::geometry::{euler_to_rotation, rotation_to_euler};
use crate::openvla::BRIDGE_ORIG;

/// Top-down gripper (fingers pointing at -z) with the given yaw, at `p` (base frame).
pub fn top_down(p: Vector3<f64>, yaw: f64) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::from(p),
        euler_to_rotation(0.0, std::f64::consts::FRAC_PI_2, yaw),
    )
}

/// `angle` plus the multiple of pi that brings it nearest `reference`.
pub(super) fn nearest_mod_pi(angle: f64, reference: f64) -> f64 {
    let pi = std::f64::consts::PI;
    let k = ((reference - angle) / pi).round();
    angle + k * pi
}

/// The Bridge delta action moving `from` toward `to`, scaled to stay inside q01..q99.
pub fn delta_action(from: &Isometry3<f64>, to: &Isometry3<f64>, gripper: f64) -> [f64; 7] {
    let dp = to.translation.vector - from.translation.vector;
    let dr = rotation_to_euler(&(to.rotation * from.rotation.inverse()));
    let mut a = [dp.x, dp.y, dp.z, dr[0], dr[1], dr[2]];
    // One common scale for the translation keeps the direction; rotation likewise.
    for range in [0..3usize, 3..6usize] {
        let mut s: f64 = 1.0;
        for i in range.clone() {
            let lim = if a[i] >= 0.0 {
                BRIDGE_ORIG.q99[i]
            } else {
                -BRIDGE_ORIG.q01[i]
            };
            if a[i].abs() > lim {
                s = s.min(lim / a[i].abs());
            }
        }
        for v in &mut a[range] {
            *v *= s;
        }
    }
    [a[0], a[1], a[2], a[3], a[4], a[5], gripper]
}
