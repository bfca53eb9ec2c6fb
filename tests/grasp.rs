//! Every catalog object that fits the gripper is picked through the 7-D controller, lifted
//! 10 cm, held for 2 s, and placed on the plate and in the sink, by contact and friction alone.

mod common;
mod drive;

use anyhow::Result;
use common::*;
use drive::*;
use rayon::prelude::*;
use sinkbench_sim::scene::{SINK_BASIN_CENTER, SINK_BASIN_FLOOR, SINK_BASIN_HALF, SINK_RIM};
use sinkbench_sim::{SimSettings, World};

fn graspable() -> Vec<String> {
    assets()
        .catalog
        .iter()
        .filter(|e| e.grasp.is_some())
        .map(|e| e.id.clone())
        .collect()
}

#[test]
fn every_graspable_object_is_lifted_held_and_placed_on_the_plate() {
    let ids = graspable();
    assert!(
        ids.len() >= 20,
        "catalog has only {} graspable objects",
        ids.len()
    );
    let failures: Vec<String> = ids
        .par_iter()
        .filter_map(|id| {
            let check = || -> Result<Option<String>> {
                let mut w = World::build(assets(), &pick_scene(id, 0.3), &SimSettings::default())?;
                w.settle(0.4)?;
                let plate_bottom = w.object_pose("plate")?.translation.z;
                let plate_top = plate_bottom + assets().object("plate")?.height;
                let rec = pick_and_place(&mut w, id, [PLATE_XY[0], PLATE_XY[1], plate_top], 2.0)?;
                w.settle(1.0)?;
                let problems = plate_problems(&w, id, &rec, PLATE_XY, plate_bottom)?;
                Ok((!problems.is_empty()).then(|| format!("{id}: {}", problems.join("; "))))
            };
            match check() {
                Ok(r) => r,
                Err(e) => Some(format!("{id}: error {e}")),
            }
        })
        .collect();
    assert!(failures.is_empty(), "failures:\n{}", failures.join("\n"));
}

#[test]
fn every_graspable_object_is_placed_in_the_sink() {
    let failures: Vec<String> = graspable()
        .par_iter()
        .filter_map(|id| {
            let check = || -> Result<Option<String>> {
                let mut w = World::build(assets(), &pick_scene(id, -0.4), &SimSettings::default())?;
                w.settle(0.4)?;
                // Release over the basin, 2 cm clear of the rim.
                let [bx, by] = SINK_BASIN_CENTER;
                pick_and_place(&mut w, id, [bx, by, SINK_RIM + 0.02], 0.0)?;
                w.settle(1.5)?;
                let p = w.object_pose(id)?.translation;
                // In the basin: over its floor (long toys lean on its walls) and below the rim.
                let inside_x = (p.x - bx).abs() < SINK_BASIN_HALF[0] + 0.02;
                let inside_y = (p.y - by).abs() < SINK_BASIN_HALF[1] + 0.02;
                let below_rim = p.z > SINK_BASIN_FLOOR - 0.01 && p.z < SINK_RIM - 0.015;
                let resting = w.object_speed(id)? < 0.02;
                Ok((!(inside_x && inside_y && below_rim && resting)).then(|| {
                    format!(
                        "{id}: not resting in the sink: at ({:.3}, {:.3}, {:.3})",
                        p.x, p.y, p.z
                    )
                }))
            };
            match check() {
                Ok(r) => r,
                Err(e) => Some(format!("{id}: error {e}")),
            }
        })
        .collect();
    assert!(failures.is_empty(), "failures:\n{}", failures.join("\n"));
}

/// A roll of tape against one of the sink's walls: the catalog grasp would put a finger on the
/// wall, so the expert turns the grasp round the ring to where the fingers have room, and
/// picks it up (before it knew the fixtures, it failed these trials).
#[test]
fn a_ring_against_a_sink_wall_is_grasped_from_its_free_side() {
    use sinkbench_bench::runner::select_tasks;
    use sinkbench_bench::trial::{run_trial, RenderMode, TrialConfig};
    use sinkbench_policies::expert::ExpertPolicy;
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../tasks");
    let cases = [("pick_up_tape", 9), ("pick_up_tape_new_scene", 2)];
    let ids: Vec<String> = cases.iter().map(|(t, _)| t.to_string()).collect();
    let tasks = select_tasks(&[dir], &ids, assets()).unwrap();
    let config = TrialConfig {
        render: RenderMode::Never,
        ..Default::default()
    };
    for (id, trial) in cases {
        let task = tasks.iter().find(|t| t.id == id).unwrap();
        // The layout: a wall rising above the roll's bottom stands within 3 cm of it, inside
        // the 3.7 cm by which the outer open finger of a grasp on the roll's wall reaches
        // beyond the roll.
        let ep = sinkbench_tasks::sample_episode(task, assets(), 0, trial).unwrap();
        let mut w = World::build(assets(), &ep.scene, &SimSettings::default()).unwrap();
        w.settle(0.4).unwrap();
        let (lo, hi) = w.object_aabb("tape").unwrap();
        let near = w.fixture_aabbs().into_iter().any(|b| {
            let dx = (b[0] - hi.x).max(lo.x - b[3]).max(0.0);
            let dy = (b[1] - hi.y).max(lo.y - b[4]).max(0.0);
            b[5] > lo.z + 0.012 && (dx * dx + dy * dy).sqrt() < 0.03
        });
        assert!(near, "{id} trial {trial}: the roll is not against a wall");
        let mut expert = ExpertPolicy::default();
        let out = run_trial(task, assets(), &config, 0, trial, &mut expert).unwrap();
        assert_eq!(out.score.score, 1.0, "{id} trial {trial}: {:?}", out.score);
    }
}
