//! The gripper's geometry, derived once: the finger travel from the URDF's `left_finger`
//! limits, and the flat pads sinkbench puts on the fingers (robot/physics.rs explains why).
//! Everything else that needs the open gap or where the fingers reach reads it from here:
//! the world's gripper gap, the observation's gripper opening, the hand's pinch, and the
//! expert's plan (through the task plan's [`GripperGeometry::finger_reach`]).

use super::description::RobotDescription;

/// Thickness of a finger pad (m).
pub const PAD_THICKNESS: f64 = 0.005;
/// Length of a finger pad along the finger (m), from the fingertip back.
pub const PAD_LENGTH: f64 = 0.043;
/// Height of a finger pad (m).
pub const PAD_HEIGHT: f64 = 0.024;
/// Distance of the pad's inner face from the finger link origin (m): the finger hull's inner
/// face, so that the closed gap is 2q - 0.022 m as with the mesh.
pub const PAD_INNER_FACE: f64 = 0.011;

/// The gripper's geometry.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GripperGeometry {
    /// Finger joint travel `[closed, open]` (m), the URDF limits of `left_finger`.
    pub finger_limits: [f64; 2],
}

impl GripperGeometry {
    /// The geometry of the described robot.
    pub fn from_description(desc: &RobotDescription) -> Self {
        Self {
            finger_limits: desc.left_finger.limits,
        }
    }

    /// Gap between the pads at finger positions `left` and `right` (m).
    pub fn gap(&self, left: f64, right: f64) -> f64 {
        left + right - 2.0 * PAD_INNER_FACE
    }

    /// Gap between the pads when fully open (m): 52 mm on the WidowX 250 S.
    pub fn open_gap(&self) -> f64 {
        self.gap(self.finger_limits[1], self.finger_limits[1])
    }

    /// Outer span of the open fingers' pads (m): 62 mm.
    pub fn open_span(&self) -> f64 {
        self.open_gap() + 2.0 * PAD_THICKNESS
    }

    /// Distance of an open finger's centre from the grasp point (m), as the expert keeps
    /// fixtures and toys clear of it: half the open span plus a pad's thickness, 36 mm.
    pub fn finger_reach(&self) -> f64 {
        self.open_span() / 2.0 + PAD_THICKNESS
    }
}
