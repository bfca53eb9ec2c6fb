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

/// What went wrong with a pick and place onto the plate at `plate_xy`, whose bottom stood at
/// `plate_bottom`, after the world settled: a lift short of 9 cm, a grip lost or slipping in
/// the hold, or a toy not resting on the plate near its centre.
pub fn plate_problems(
    world: &World,
    object: &str,
    rec: &Record,
    plate_xy: [f64; 2],
    plate_bottom: f64,
) -> anyhow::Result<Vec<String>> {
    let lifted = rec.z_after_lift - rec.z_start;
    let p = world.object_pose(object)?.translation;
    let off_centre = ((p.x - plate_xy[0]).powi(2) + (p.y - plate_xy[1]).powi(2)).sqrt();
    let mut problems = Vec::new();
    if lifted < 0.09 {
        problems.push(format!("lifted only {:.1} mm", lifted * 1e3));
    }
    if !rec.held_throughout {
        problems.push("lost finger contact during the hold".into());
    }
    if rec.hold_slip > 0.01 {
        problems.push(format!(
            "slipped {:.1} mm during the 2 s hold",
            rec.hold_slip * 1e3
        ));
    }
    if !world.objects_touch(object, "plate")? || off_centre > 0.05 || p.z < plate_bottom {
        problems.push(format!(
            "not on the plate: at ({:.3}, {:.3}, {:.3}), {:.1} mm off centre",
            p.x,
            p.y,
            p.z,
            off_centre * 1e3
        ));
    }
    Ok(problems)
}
