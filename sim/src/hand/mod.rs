//! The human hand: a second embodiment for the same scenes, whose episodes stand in for the
//! action-free human videos RAD learns reasoning from.
//!
//! Where it sits: a [`crate::SceneSpec`] whose `embodiment` is [`Embodiment::Hand`] makes
//! [`crate::World::build`] insert a hand instead of the WidowX. `World::step` takes the same
//! Bridge 7-D deltas (the scripted expert's plan drives both), but through the hand's own
//! controller: [`motion`] turns the deltas into a smooth, slightly curved human reach, and
//! [`pinch`] closes thumb and index finger until each presses with a grip force. The bodies
//! ([`body`]) are kinematic: they move toys only by contact and friction, nothing is attached.
//! The renderer draws the parts [`body::HandBodies::visual_parts`] lists (skin, sleeve),
//! and the truth's gripper pixel is the point between the fingertips.

pub mod body;
pub mod motion;
pub mod pinch;
pub mod spec;

pub use body::{HandBodies, HandPart};
pub use motion::HandMotion;
pub use pinch::Pinch;
pub use spec::{Embodiment, HandEntry, HandSpec};
