//! What a renderer is asked for and what it gives back: the graphics backend and options,
//! the frame with its ground truth, and the errors.
//!
//! Where it sits in the data flow: callers build [`RenderOptions`] (the runner from its
//! command line), [`super::Renderer`] returns a [`Frame`] or a [`RenderError`].

use std::collections::BTreeMap;

/// Which graphics API to use.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Backend {
    /// Vulkan if an adapter exists (lavapipe on CPU-only machines), else GL.
    #[default]
    Auto,
    /// Vulkan only.
    Vulkan,
    /// GL (EGL, llvmpipe on CPU-only machines) only.
    Gl,
}

impl std::str::FromStr for Backend {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "auto" => Ok(Backend::Auto),
            "vulkan" => Ok(Backend::Vulkan),
            "gl" => Ok(Backend::Gl),
            other => Err(format!("unknown backend `{other}` (auto, vulkan, gl)")),
        }
    }
}

/// Renderer options with documented defaults.
#[derive(Clone, Debug, PartialEq)]
pub struct RenderOptions {
    /// Graphics API (default auto).
    pub backend: Backend,
    /// Side of the square image policies get (default 256, bridge_orig).
    pub policy_size: u32,
    /// Whether the light casts shadows (default true; a shadow pass per frame).
    pub shadows: bool,
}

impl Default for RenderOptions {
    fn default() -> Self {
        Self {
            backend: Backend::Auto,
            policy_size: 256,
            shadows: true,
        }
    }
}

/// Rendering errors.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    /// No adapter for the requested backend.
    #[error("no {backend:?} graphics adapter found\nhint: on a machine without a GPU, install Mesa's software drivers: `apt-get install mesa-vulkan-drivers` (Vulkan, lavapipe) or `libegl-mesa0 libgl1-mesa-dri` (GL, llvmpipe)")]
    NoAdapter {
        /// The backend asked for.
        backend: Backend,
    },
    /// The device could not be created.
    #[error("cannot open the graphics device {adapter}: {message}")]
    Device {
        /// Adapter name.
        adapter: String,
        /// The cause.
        message: String,
    },
    /// Reading the frame back failed.
    #[error("frame readback failed: {0}")]
    Readback(String),
    /// A surface texture could not be read.
    #[error("cannot read the texture {path}: {message}")]
    Texture {
        /// The file.
        path: std::path::PathBuf,
        /// The cause.
        message: String,
    },
    /// A background photograph could not be read.
    #[error("cannot read the overlay photograph {path}: {message}")]
    Overlay {
        /// The file.
        path: std::path::PathBuf,
        /// The cause.
        message: String,
    },
    /// Assets for drawing failed to load.
    #[error(transparent)]
    Sim(#[from] crate::SimError),
}

/// One rendered view with its ground truth.
#[derive(Clone, Debug)]
pub struct Frame {
    /// Full-size width and height (the camera's).
    pub width: u32,
    /// See `width`.
    pub height: u32,
    /// RGB, row-major, full size.
    pub rgb: Vec<u8>,
    /// Depth along the optical axis in metres, full size; infinity where nothing is.
    pub depth: Vec<f32>,
    /// Segmentation ids, full size: 0 background, [`super::ROBOT_ID`], [`super::FIXTURE_ID`],
    /// objects from [`super::OBJECT_ID0`] in world order.
    pub segmentation: Vec<u32>,
    /// Pixel count of each object drawn alone (same camera), for visible fractions.
    pub unoccluded: BTreeMap<u32, u32>,
}
