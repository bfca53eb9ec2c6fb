//! The scripted expert on the bench side: everything that turns the simulator's and the
//! task's knowledge into what the expert (`sinkbench_policies::expert`) plans with.
//!
//! - [`plan`]: a task's scoring stages to the expert's plan;
//! - [`drive`]: the expert's motion layer driving a [`sinkbench_sim::World`] directly, for
//!   `sim-demo` and the physics tests;
//! - [`grasp_hint`]: the catalog's grasp in the policies' terms.

pub mod drive;
pub mod plan;

use sinkbench_policies::expert::GraspHint;
use sinkbench_sim::assets::ObjectModel;

/// The catalog's grasp hint in the policies' terms.
pub fn grasp_hint(model: &ObjectModel) -> Option<GraspHint> {
    model.grasp().map(|g| GraspHint {
        point: g.point,
        yaw: g.yaw,
        width: g.width,
        rest: g.rest,
        turn_step: g.turn_step,
    })
}
