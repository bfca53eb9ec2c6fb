//! What a policy sees each control step: plain data, filled in by the runner from the
//! simulator and the renderer.

use nalgebra::{Isometry3, Vector3};
use serde::{Deserialize, Serialize};

/// One camera image, RGB8, row-major, top row first.
#[derive(Clone, Debug, PartialEq)]
pub struct CameraImage {
    /// Camera name (`primary` is the over-the-shoulder view).
    pub name: String,
    /// Width (px).
    pub width: u32,
    /// Height (px).
    pub height: u32,
    /// `width * height * 3` bytes.
    pub rgb: Vec<u8>,
}

/// The robot's own state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Proprio {
    /// End-effector (`ee_gripper_link`) pose in the robot base frame (x forward, y left, z up).
    pub ee_pose: Isometry3<f64>,
    /// Gripper opening, 1 = fully open, 0 = closed.
    pub gripper: f64,
}

/// The true state of one object, world frame.
#[derive(Clone, Debug, PartialEq)]
pub struct ObjectState {
    /// Scene instance name.
    pub name: String,
    /// Pose of the object frame.
    pub pose: Isometry3<f64>,
    /// Axis-aligned bounds, lower corner.
    pub aabb_lo: Vector3<f64>,
    /// Axis-aligned bounds, upper corner.
    pub aabb_hi: Vector3<f64>,
    /// Whether both fingers touch it.
    pub grasped: bool,
}

/// An object's box in the policy image, as ECoT writes it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TruthBox {
    /// Scene instance name.
    pub name: String,
    /// What a person calls it (the catalog's description, e.g. "a yellow banana").
    pub label: String,
    /// `[x0, y0, x1, y1]` in 256x256 pixel integers.
    pub bbox: [i32; 4],
    /// Fraction of the object's projected area that is visible.
    pub visible_fraction: f64,
}

/// The renderer's ground truth for the primary camera, in ECoT's frame (256x256 pixels).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct FrameTruth {
    /// Projected end-effector point `[x, y]`, if in front of the camera.
    pub gripper: Option<[i32; 2]>,
    /// Visible objects.
    pub objects: Vec<TruthBox>,
}

/// State only privileged policies (the scripted expert) may read.
#[derive(Clone, Debug, PartialEq)]
pub struct Privileged {
    /// Robot base pose in the world.
    pub base_pose: Isometry3<f64>,
    /// Every task object.
    pub objects: Vec<ObjectState>,
    /// The renderer's truth for this frame, when rendered.
    pub truth: Option<FrameTruth>,
}

impl Privileged {
    /// The state of object `name`.
    pub fn object(&self, name: &str) -> crate::error::Result<&ObjectState> {
        self.objects
            .iter()
            .find(|o| o.name == name)
            .ok_or_else(|| crate::PolicyError::UnknownObject(name.to_string()))
    }
}

/// Everything a policy is given for one control step.
#[derive(Clone, Debug, PartialEq)]
pub struct Observation {
    /// Control step index, from 0.
    pub step: u32,
    /// The task instruction.
    pub instruction: String,
    /// Camera images; the first is the primary view (256x256 by default).
    pub images: Vec<CameraImage>,
    /// Proprioception.
    pub proprio: Proprio,
    /// Privileged state, present only for policies that ask for it.
    pub privileged: Option<Privileged>,
}

impl Observation {
    /// What a policy that only looks is given: one camera image, the arm at rest (identity
    /// pose, gripper open), no privileged state. For running a model on a stored image.
    pub fn from_camera(step: u32, instruction: &str, image: CameraImage) -> Self {
        Observation {
            step,
            instruction: instruction.to_string(),
            images: vec![image],
            proprio: Proprio {
                ee_pose: Isometry3::identity(),
                gripper: 1.0,
            },
            privileged: None,
        }
    }

    /// The primary camera image.
    pub fn primary(&self) -> Option<&CameraImage> {
        self.images.first()
    }
}
