//! Helpers shared by the integration tests: loading assets once and running a scripted
//! pick and place through the 7-D controller while recording what the object did.

#![allow(dead_code)]

use std::sync::OnceLock;

use nalgebra::Vector3;
use sinkbench_sim::pick_place::{PickPlace, PickPlaceGoal, Stage};
use sinkbench_sim::scene::COUNTER_HEIGHT;
use sinkbench_sim::*;

/// Assets, loaded once per test binary.
pub fn assets() -> &'static SimAssets {
    static ASSETS: OnceLock<SimAssets> = OnceLock::new();
    ASSETS.get_or_init(|| SimAssets::load_default().expect("the repository's assets load"))
}

/// Where the test picks from: in front of the robot, clear of the sink (world frame).
pub const PICK_XY: [f64; 2] = [0.0, -0.13];
/// Where the plate stands.
pub const PLATE_XY: [f64; 2] = [-0.04, -0.22];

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
) -> Result<Record> {
    let mut pp = PickPlace::new(
        world,
        assets(),
        PickPlaceGoal {
            object: object.into(),
            place,
            lift: 0.10,
            hold,
        },
    )?;
    let mut rec = Record {
        z_start: world.object_pose(object)?.translation.z,
        held_throughout: true,
        ..Default::default()
    };
    let mut hold_ref: Option<Vector3<f64>> = None;
    while let Some(action) = pp.act(world)? {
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

/// A scene with `id` at the pick spot (yawed) and the plate.
pub fn pick_scene(id: &str, yaw: f64) -> SceneSpec {
    SceneSpec::with_objects(vec![
        PlacedObject::on_counter(id, PICK_XY[0], PICK_XY[1], yaw),
        PlacedObject::on_counter("plate", PLATE_XY[0], PLATE_XY[1], 0.0),
    ])
}

/// Counter height, for readability.
pub const COUNTER: f64 = COUNTER_HEIGHT;
