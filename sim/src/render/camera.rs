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

    /// The same camera moved by `offset` in its own frame: x, y, z (m), then turns about
    /// x, y, z (rad), as a real set-up drifts; all zeros leave it as it is.
    pub fn jittered(mut self, offset: &[f64; 6]) -> Self {
        if offset.iter().any(|v| *v != 0.0) {
            let [x, y, z, rx, ry, rz] = *offset;
            let d = Isometry3::from_parts(
                Translation3::new(x, y, z),
                UnitQuaternion::from_euler_angles(rx, ry, rz),
            );
            self.pose *= d;
        }
        self
    }

    /// Bridge's wrist camera: wide-angle (100 degrees across 640x480), riding on the gripper
    /// 9 cm behind and 6 cm above the end-effector point, looking along the approach axis at
    /// a point 5 cm past the fingertips' centre; `ee` is the world pose of `ee_gripper_link`
    /// (x toward the fingertips, z up from the gripper's top).
    pub fn wrist(ee: &Isometry3<f64>) -> Self {
        let eye = ee * Point3::new(-0.09, 0.0, 0.06);
        let target = ee * Point3::new(0.05, 0.0, 0.0);
        let up = ee.rotation * nalgebra::Vector3::z();
        Self::wide("wrist", eye, target, up)
    }

    /// A view from behind the gripper, as the RAD paper's human videos see a hand: 25 cm
    /// behind the end-effector point (horizontally, on the side of the robot's base) and 15 cm
    /// above it, looking at it; it follows the gripper's position but not its turn.
    pub fn behind_gripper(base: &Isometry3<f64>, ee: &Point3<f64>) -> Self {
        let b = base.translation.vector;
        let mut back = nalgebra::Vector3::new(b.x - ee.x, b.y - ee.y, 0.0);
        if back.norm() < 1e-6 {
            back = base.rotation * -nalgebra::Vector3::x();
        }
        let eye = ee + back.normalize() * 0.25 + nalgebra::Vector3::new(0.0, 0.0, 0.15);
        Self::wide("behind_gripper", eye, *ee, nalgebra::Vector3::z())
    }

    /// A 640x480 camera with a 100-degree horizontal field of view at `eye` looking at
    /// `target`, with `up` pointing up in the image.
    fn wide(name: &str, eye: Point3<f64>, target: Point3<f64>, up: nalgebra::Vector3<f64>) -> Self {
        let f = 320.0 / 50f64.to_radians().tan();
        Self {
            name: name.into(),
            fx: f,
            fy: f,
            cx: 319.5,
            cy: 239.5,
            width: 640,
            height: 480,
            pose: look_at(eye, target, up),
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

/// Camera-to-world pose in OpenCV axes (z toward `target`, y down in the image, so `up` is
/// -y) for a camera at `eye`.
pub fn look_at(
    eye: Point3<f64>,
    target: Point3<f64>,
    up: nalgebra::Vector3<f64>,
) -> Isometry3<f64> {
    let z = (target - eye).normalize();
    let mut x = z.cross(&up);
    if x.norm() < 1e-9 {
        // Looking along `up`: any sideways axis will do.
        x = z.cross(&nalgebra::Vector3::x());
    }
    let x = x.normalize();
    let y = z.cross(&x);
    let r = Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[x, y, z]));
    Isometry3::from_parts(
        Translation3::from(eye.coords),
        UnitQuaternion::from_rotation_matrix(&r),
    )
}

/// SAPIEN camera axes (x forward, y left, z up) to OpenCV's (x right, y down, z forward).
fn sapien_to_opencv() -> Isometry3<f64> {
    let m = Matrix3::new(0.0, 0.0, 1.0, -1.0, 0.0, 0.0, 0.0, -1.0, 0.0);
    Isometry3::from_parts(
        Translation3::identity(),
        UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(m)),
    )
}
