//! Driving a [`World`] directly with the expert's motion layer, without the trial loop: what
//! `sinkbench sim-demo` and the physics tests use to move a toy by contact and friction alone.

use anyhow::{anyhow, Result};
use sinkbench_policies::expert::motion::{MotionParams, PickPlace, PickPlaceGoal, View};
use sinkbench_sim::{Action, SimAssets, World};

use super::grasp_hint;
use crate::observe::{privileged, proprio};

/// A pick and place of `goal.object` planned for `world`.
/// The goal's obstacles are the world's fixtures, whatever the caller set.
pub fn pick_place(world: &World, assets: &SimAssets, mut goal: PickPlaceGoal) -> Result<PickPlace> {
    goal.obstacles = world.fixture_aabbs();
    let inst = world
        .objects()
        .iter()
        .find(|o| o.name == goal.object)
        .ok_or_else(|| anyhow!("object `{}` is not in the scene", goal.object))?;
    let grasp = grasp_hint(assets.object(&inst.id)?).ok_or_else(|| {
        anyhow!(
            "object `{}` has no grasp hint: it does not fit the gripper",
            inst.id
        )
    })?;
    let params = MotionParams {
        finger_reach: world.gripper_geometry().finger_reach(),
        ..Default::default()
    };
    Ok(PickPlace::with_params(
        grasp,
        world.settings().control_hz,
        goal,
        params,
    )?)
}

/// The driver's next action in `world`, or None when it is done.
pub fn next_action(pp: &mut PickPlace, world: &World) -> Result<Option<Action>> {
    let p = proprio(world);
    let s = privileged(world)?;
    Ok(pp
        .act(View {
            proprio: &p,
            state: &s,
        })?
        .map(Action::EeDelta))
}
