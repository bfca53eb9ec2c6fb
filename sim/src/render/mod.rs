//! Headless rendering of the Bridge camera views, with ground truth: the only module that
//! knows wgpu.
//!
//! Where it sits in the data flow: after each control step a [`Renderer`] (taken from a
//! [`RenderPool`] shared by the trials running at once) draws the [`crate::World`] from a
//! [`Camera`]: a shadow map from the light, then colour and the ground-truth target (object id,
//! depth; or the truth alone, for frames nobody looks at), read back as a [`Frame`]: the policy's 256x256 RGB view (the 640x480 camera's
//! intrinsics scaled, as bridge_orig resizes its images), depth in metres, per-object
//! segmentation, and the ECoT-frame annotations (gripper pixel, object boxes with their
//! visible fraction). Optionally the real sink photograph replaces the background
//! ([`Overlay`], SimplerEnv's visual matching). Besides the sink camera there are the wrist
//! and behind-the-gripper views tasks may add. No window and no display are needed: on
//! machines without a GPU wgpu runs on Mesa's lavapipe (Vulkan) or llvmpipe (GL via EGL).

mod allocator;
mod annotate;
mod camera;
mod collada;
mod geometry;
mod gpu;
mod look;
mod options;
mod overlay;
mod pipelines;
mod pool;
mod shadow;
mod targets;
mod texture;
mod visual;

pub use allocator::keep_freed_memory;
pub use annotate::{Annotations, ObjectBox};
pub use camera::Camera;
pub use collada::{load_dae, ColladaError, TexturedMesh};
pub use geometry::{Drawable, FIXTURE_ID, OBJECT_ID0, PLANAR_TILE, ROBOT_ID};
pub use gpu::Renderer;
pub use look::Look;
pub use options::{Backend, Frame, RenderError, RenderOptions};
pub use overlay::{Overlay, BRIDGE_SINK_OVERLAY};
pub use pool::{Pooled, RenderPool};
pub use shadow::{light_view_proj, LIGHT_HALF_EXTENT, SHADOW_MAP_SIZE};
pub use texture::MAX_TEXTURE_SIDE;
