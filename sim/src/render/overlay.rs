//! SimplerEnv's "visual matching": the real Toy Sink photograph behind the robot and objects.
//!
//! Where it sits in the data flow: after a frame of the sink camera is read back, every pixel
//! whose segmentation is background or a fixture (counter, sink, stove, wall) takes the
//! photograph's colour instead, so a policy trained on real Bridge images sees the real kitchen
//! with the simulated robot and toys drawn over it. Segmentation, depth and annotations are
//! unchanged: they stay the simulator's truth. The photograph
//! (`assets/simpler_bridge/overlays/bridge_sink.png`, SimplerEnv's `bridge_sink.png`, taken by
//! the Bridge over-the-shoulder camera with the robot inpainted away) matches the sink camera
//! of [`super::Camera::bridge_sink`], whose pose and intrinsics are SimplerEnv's for it.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

use image::imageops::FilterType;
use image::RgbImage;

use super::geometry::FIXTURE_ID;
use super::options::{Frame, RenderError};

/// A background photograph, resized once per frame size it is composited at.
pub struct Overlay {
    path: PathBuf,
    image: RgbImage,
    resized: Mutex<BTreeMap<(u32, u32), Arc<RgbImage>>>,
}

impl std::fmt::Debug for Overlay {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Overlay")
            .field("path", &self.path)
            .field("size", &self.image.dimensions())
            .finish()
    }
}

impl PartialEq for Overlay {
    fn eq(&self, other: &Self) -> bool {
        self.path == other.path && self.image == other.image
    }
}

/// Where SimplerEnv's sink photograph lies under an asset root.
pub const BRIDGE_SINK_OVERLAY: &str = "simpler_bridge/overlays/bridge_sink.png";

impl Overlay {
    /// Reads a photograph (any format the image crate reads; alpha is dropped).
    pub fn load(path: &Path) -> Result<Self, RenderError> {
        let image = image::open(path)
            .map_err(|e| RenderError::Overlay {
                path: path.to_path_buf(),
                message: e.to_string(),
            })?
            .to_rgb8();
        Ok(Self {
            path: path.to_path_buf(),
            image,
            resized: Mutex::default(),
        })
    }

    /// SimplerEnv's Bridge sink photograph under `asset_root` (the project's `assets/`).
    pub fn bridge_sink(asset_root: &Path) -> Result<Self, RenderError> {
        Self::load(&asset_root.join(BRIDGE_SINK_OVERLAY))
    }

    /// The photograph's file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    fn at_size(&self, w: u32, h: u32) -> Arc<RgbImage> {
        let mut cache = match self.resized.lock() {
            Ok(c) => c,
            Err(poisoned) => poisoned.into_inner(),
        };
        cache
            .entry((w, h))
            .or_insert_with(|| {
                Arc::new(if self.image.dimensions() == (w, h) {
                    self.image.clone()
                } else {
                    // The same resize a camera image gets on its way to the policy.
                    image::imageops::resize(&self.image, w, h, FilterType::Triangle)
                })
            })
            .clone()
    }

    /// Replaces the background and fixture pixels of `frame` with the photograph, resized to
    /// the frame (the photograph is the camera's full 640x480 view; a 256x256 frame gets it
    /// resized as bridge_orig resizes camera images).
    pub fn composite(&self, frame: &mut Frame) {
        let photo = self.at_size(frame.width, frame.height);
        let raw = photo.as_raw();
        for (k, s) in frame.segmentation.iter().enumerate() {
            if *s == 0 || *s == FIXTURE_ID {
                frame.rgb[3 * k..3 * k + 3].copy_from_slice(&raw[3 * k..3 * k + 3]);
            }
        }
    }
}
