//! The WidowX 250 S: its URDF description, kinematics, and its bodies in a physics world.

pub mod description;
pub mod gripper;
pub mod kinematics;
pub mod merge;
pub mod physics;

pub use description::RobotDescription;
pub use gripper::GripperGeometry;
pub use kinematics::{IkOptions, IkSolution, Kinematics};
pub use physics::RobotHandles;
