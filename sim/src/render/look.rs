//! How a frame looks: the colours, light and backdrop that the new-scene axis varies.
//!
//! Where it sits in the data flow: the task sampler draws a [`Look`] per trial (re-exported
//! there as `Appearance`); the renderer reads it for every frame.

/// Appearance of a frame: the new-scene axis varies these.
#[derive(Clone, Debug, PartialEq)]
pub struct Look {
    /// Counter colour, sRGB 0..1.
    pub counter_colour: [f64; 3],
    /// Wall colour.
    pub wall_colour: [f64; 3],
    /// Light intensity (1 = default).
    pub light_intensity: f64,
    /// Light azimuth in degrees (about world z).
    pub light_azimuth: f64,
    /// A photograph composited behind the robot and objects (SimplerEnv's visual matching);
    /// the counter and wall colours are then hidden under it.
    pub overlay: Option<std::sync::Arc<super::overlay::Overlay>>,
    /// An image the counter top is painted with, tiled every [`super::PLANAR_TILE`] metres,
    /// instead of its colour.
    pub counter_texture: Option<std::path::PathBuf>,
    /// An image for the back wall, likewise.
    pub wall_texture: Option<std::path::PathBuf>,
    /// The sink camera's drift from its Bridge pose, in the camera's own frame: x, y, z (m),
    /// then turns about x, y, z (rad). Zero unless the task jitters the camera.
    pub camera_offset: [f64; 6],
}

impl Default for Look {
    fn default() -> Self {
        Self {
            counter_colour: [0.76, 0.60, 0.42],
            wall_colour: [0.85, 0.85, 0.82],
            light_intensity: 1.0,
            light_azimuth: 30.0,
            overlay: None,
            counter_texture: None,
            wall_texture: None,
            camera_offset: [0.0; 6],
        }
    }
}

impl Look {
    /// Direction the light travels: from 50 degrees above the horizon at the azimuth.
    pub fn light_direction(&self) -> [f64; 3] {
        let (az, el) = (self.light_azimuth.to_radians(), 50f64.to_radians());
        [-az.cos() * el.cos(), -az.sin() * el.cos(), -el.sin()]
    }
}
