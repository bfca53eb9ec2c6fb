//! sinkbench's simulation core: a WidowX 250 S loaded from its URDF, driven through the Bridge
//! action space, in a Rapier model of the BridgeData V2 Toy Sink.
//!
//! Where it sits in the data flow: a task sampler produces a [`SceneSpec`]; [`World::build`]
//! turns it into physics; each control step a policy's [`Action`] goes through the
//! [`controller`] (IK, joint ramp) into the physics substeps; scoring reads object poses and
//! finger contacts back from the [`World`]. Rendering (a later module) reads the same state.

pub mod action;
pub mod asset_path;
pub mod assets;
pub mod catalog;
pub mod controller;
pub mod error;
pub mod hand;
pub mod math;
pub mod mesh;
pub mod render;
pub mod robot;
pub mod scene;
pub mod settings;
pub mod shapes;
pub mod world;

pub use action::Action;
pub use assets::SimAssets;
pub use error::{Result, SimError};
pub use scene::{PlacedObject, SceneSpec};
pub use settings::SimSettings;
pub use world::{StepInfo, World};
