//! Headless rendering of the Bridge camera views, with ground truth: the only module that
//! knows wgpu.
//!
//! Where it sits in the data flow: after each control step a [`Renderer`] draws the [`crate::World`]
//! from a [`Camera`] into colour, object-id and depth targets, reads them back, and returns a
//! [`Frame`]: the policy's 256x256 RGB view (640x480 resized, as bridge_orig images are),
//! depth in metres, per-object segmentation, and the ECoT-frame annotations (gripper pixel,
//! object boxes with their visible fraction). No window and no display are needed: on machines
//! without a GPU wgpu runs on Mesa's lavapipe (Vulkan) or llvmpipe (GL via EGL).

mod annotate;
mod camera;
mod geometry;
mod gpu;

pub use annotate::{Annotations, ObjectBox};
pub use camera::Camera;
pub use geometry::{Drawable, Mesh, FIXTURE_ID, OBJECT_ID0, ROBOT_ID};
pub use gpu::{Backend, Frame, Look, RenderError, RenderOptions, Renderer};
