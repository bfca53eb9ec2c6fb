//! Pinhole cameras in OpenCV convention (x right, y down, z forward) and the Bridge views.

use nalgebra::{
    Isometry3, Matrix3, Matrix4, Point3, Quaternion, Rotation3, Translation3, UnitQuaternion,
};

/// A pinhole camera.
#[derive(Clone, Debug, PartialEq)]
pub struct Camera {
    /// Name used in file names and manifests.
    pub name: String,
    /// Focal lengths and principal point (pixels, OpenCV convention: pixel centres at integers).
    pub fx: f64,
    /// See `fx`.
    pub fy: f64,
    /// See `fx`.
    pub cx: f64,
    /// See `fx`.
    pub cy: f64,
    /// Image size (pixels).
    pub width: u32,
    /// See `width`.
    pub height: u32,
    /// Camera-to-world pose, OpenCV axes.
    pub pose: Isometry3<f64>,
}

/// Near and far clip distances (m).
pub const NEAR: f64 = 0.02;
/// See [`NEAR`].
pub const FAR: f64 = 5.0;

impl Camera {
    /// SimplerEnv's Bridge sink camera (`WidowXSinkCameraSetupConfig`: Logitech C920 intrinsics
    /// fx = fy = 623.588, cx = 319.501, cy = 239.545 at 640x480; pose relative to base_link
    /// p = [-0.003, -0.21, 0.39], q (w, x, y, z) = [-0.907313, 0.0782, -0.36434, -0.194741] in
    /// SAPIEN's camera axes, x forward, y left, z up), placed with the robot base `base`.
    pub fn bridge_sink(base: &Isometry3<f64>) -> Self {
        let q = UnitQuaternion::from_quaternion(Quaternion::new(
            -0.907313, 0.0782, -0.36434, -0.194741,
        ));
        let sapien = Isometry3::from_parts(Translation3::new(-0.00300001, -0.21, 0.39), q);
        Self {
            name: "sink".into(),
            fx: 623.588,
            fy: 623.588,
            cx: 319.501,
            cy: 239.545,
            width: 640,
            height: 480,
            pose: base * sapien * sapien_to_opencv(),
        }
    }

    /// The same view at another resolution: intrinsics scaled per axis, as resizing the image
    /// would (640x480 to 256x256 gives non-square pixels, like bridge_orig's resize).
    pub fn scaled(&self, width: u32, height: u32) -> Self {
        let (sx, sy) = (
            width as f64 / self.width as f64,
            height as f64 / self.height as f64,
        );
        Self {
            fx: self.fx * sx,
            fy: self.fy * sy,
            // Pixel centres: continuous coordinate u + 0.5 scales.
            cx: (self.cx + 0.5) * sx - 0.5,
            cy: (self.cy + 0.5) * sy - 0.5,
            width,
            height,
            ..self.clone()
        }
    }

    /// World-to-clip matrix (wgpu NDC: x right, y up, depth 0..1).
    pub fn view_proj(&self) -> Matrix4<f64> {
        let (w, h) = (self.width as f64, self.height as f64);
        let (n, f) = (NEAR, FAR);
        // Continuous pixel coordinate u + 0.5 spans 0..w.
        let p = Matrix4::new(
            2.0 * self.fx / w,
            0.0,
            2.0 * (self.cx + 0.5) / w - 1.0,
            0.0,
            0.0,
            -2.0 * self.fy / h,
            1.0 - 2.0 * (self.cy + 0.5) / h,
            0.0,
            0.0,
            0.0,
            f / (f - n),
            -f * n / (f - n),
            0.0,
            0.0,
            1.0,
            0.0,
        );
        p * self.pose.inverse().to_homogeneous()
    }

    /// Pixel (u, v) of a world point, and its depth along the optical axis.
    pub fn project(&self, p: &Point3<f64>) -> Option<([f64; 2], f64)> {
        let c = self.pose.inverse() * p;
        (c.z > NEAR).then(|| {
            (
                [self.fx * c.x / c.z + self.cx, self.fy * c.y / c.z + self.cy],
                c.z,
            )
        })
    }
}

/// SAPIEN camera axes (x forward, y left, z up) to OpenCV's (x right, y down, z forward).
fn sapien_to_opencv() -> Isometry3<f64> {
    let m = Matrix3::new(0.0, 0.0, 1.0, -1.0, 0.0, 0.0, 0.0, -1.0, 0.0);
    Isometry3::from_parts(
        Translation3::identity(),
        UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(m)),
    )
}
