//! The scripted pick and place of the physics tests: the expert's motion layer acting through
//! 7-D deltas, recording what the object did.

#![allow(dead_code)]

use nalgebra::Vector3;
use sinkbench_bench::expert::drive;
use sinkbench_policies::expert::motion::{PickPlaceGoal, Stage};
use sinkbench_sim::World;

use crate::common::assets;

/// What happened to the object during a pick and place.
#[derive(Debug, Default)]
pub struct Record {
    /// Object bottom height when the lift finished (world z).
    pub z_after_lift: f64,
    /// Object height at the start.
    pub z_start: f64,
    /// Largest displacement of the object relative to the end-effector during the hold (m).
    pub hold_slip: f64,
    /// Whether both fingers touched the object through the whole hold.
    pub held_throughout: bool,
    /// Control steps taken.
    pub steps: usize,
}

/// Runs a full pick and place of `object` in `world` to `place`.
pub fn pick_and_place(
    world: &mut World,
    object: &str,
    place: [f64; 3],
    hold: f64,
) -> anyhow::Result<Record> {
    let mut pp = drive::pick_place(
        world,
        assets(),
        PickPlaceGoal {
            object: object.into(),
            place: Some(place),
            lift: 0.10,
            hold,
            clearance: 0.0,
            obstacles: Vec::new(), // drive::pick_place knows the scene's
        },
    )?;
    let mut rec = Record {
        z_start: world.object_pose(object)?.translation.z,
        held_throughout: true,
        ..Default::default()
    };
    let mut hold_ref: Option<Vector3<f64>> = None;
    while let Some(action) = drive::next_action(&mut pp, world)? {
        world.step(&action)?;
        rec.steps += 1;
        assert!(rec.steps < 400, "pick and place of {object} did not finish");
        let ee_world = world.base_pose() * world.ee_pose();
        let rel = ee_world.inverse() * world.object_pose(object)?;
        match pp.stage() {
            Stage::Hold => {
                let r = rel.translation.vector;
                let r0 = *hold_ref.get_or_insert(r);
                rec.hold_slip = rec.hold_slip.max((r - r0).norm());
                rec.held_throughout &= world.finger_contacts(object)? == [true, true];
            }
            Stage::Carry if rec.z_after_lift == 0.0 => {
                rec.z_after_lift = world.object_pose(object)?.translation.z;
            }
            _ => {}
        }
    }
    Ok(rec)
}
