//! Scoring on scripted outcomes, all physical: the scripted driver acts through 7-D deltas and
//! the scorer only reads the world. Placed scores 1, picked but misplaced 0.5, dropped and
//! pushed 0 (0.5 for a slip where the task grants it), held above the target unreleased 0.5.

mod common;

use std::path::Path;

use common::assets;
use nalgebra::Vector3;
use sinkbench_bench::expert::drive;
use sinkbench_policies::expert::motion::{PickPlaceGoal, Stage};
use sinkbench_sim::math::top_down;
use sinkbench_sim::scene::COUNTER_HEIGHT;
use sinkbench_sim::{Action, SimSettings, World};
use sinkbench_tasks::{load_tasks, sample_episode, Scorer, Task, TrialScore};

fn task(id: &str) -> Task {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/fixtures/tasks/ok_scoring.yaml");
    load_tasks(&p, assets())
        .unwrap()
        .into_iter()
        .find(|t| t.id == id)
        .unwrap()
}

fn world_for(t: &Task) -> World {
    let ep = sample_episode(t, assets(), 0, 0).unwrap();
    let mut w = World::build(assets(), &ep.scene, &SimSettings::default()).unwrap();
    w.settle(0.4).unwrap();
    w
}

/// Runs the scripted pick and place to `place` until `stop_at` (exclusive), then holds
/// still for `hold_steps`, scoring every step. Returns the score and whether the scorer asked
/// to stop early.
fn run(t: &Task, place: [f64; 3], stop_at: Stage, hold_steps: usize) -> (TrialScore, bool) {
    let mut w = world_for(t);
    let mut scorer = Scorer::new(t, &w).unwrap();
    let mut pp = drive::pick_place(
        &w,
        assets(),
        PickPlaceGoal {
            object: "block".into(),
            place: Some(place),
            lift: 0.08,
            hold: 0.0,
            clearance: 0.0,
            obstacles: Vec::new(), // drive::pick_place knows the scene's
        },
    )
    .unwrap();
    let mut early = false;
    let mut last = Action::HOLD_OPEN;
    while let Some(a) = drive::next_action(&mut pp, &w).unwrap() {
        if pp.stage() >= stop_at {
            break;
        }
        w.step(&a).unwrap();
        last = a;
        if scorer.update(&w).unwrap() {
            early = true;
            break;
        }
    }
    let gripper = if last.gripper_open() { 1.0 } else { 0.0 };
    for _ in 0..hold_steps {
        w.step(&Action::EeDelta([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, gripper]))
            .unwrap();
        if scorer.update(&w).unwrap() {
            early = true;
        }
    }
    (scorer.finish(), early)
}

fn plate_top() -> f64 {
    COUNTER_HEIGHT + assets().object("plate").unwrap().height
}

#[test]
fn placed_on_the_plate_scores_one() {
    let (s, _) = run(
        &task("score_cube_on_plate"),
        [-0.04, -0.22, plate_top()],
        Stage::Done,
        8,
    );
    assert_eq!(s.score, 1.0, "{s:?}");
    assert!(s.success);
    assert_eq!(s.stage_reached.as_deref(), Some("placed"));
    let (picked, placed) = (
        s.stages[0].first_step.unwrap(),
        s.stages[1].first_step.unwrap(),
    );
    assert!(
        picked < placed,
        "picked at step {picked}, placed at {placed}"
    );
}

#[test]
fn picked_but_placed_elsewhere_scores_half() {
    let (s, _) = run(
        &task("score_cube_on_plate"),
        [0.06, -0.16, COUNTER_HEIGHT],
        Stage::Done,
        8,
    );
    assert_eq!(s.score, 0.5, "{s:?}");
    assert!(!s.success);
    assert_eq!(s.stage_reached.as_deref(), Some("picked"));
}

#[test]
fn held_above_the_plate_without_release_is_not_placed() {
    // Carried over the plate and lowered to release height, but the fingers never open.
    let (s, _) = run(
        &task("score_cube_on_plate"),
        [-0.04, -0.22, plate_top()],
        Stage::Release,
        8,
    );
    assert_eq!(s.score, 0.5, "{s:?}");
    assert!(!s.stages[1].held_at_end && s.stages[1].first_step.is_none());
}

#[test]
fn dropped_from_the_air_fails_a_pick_but_earns_the_slip_credit() {
    // "Place" 12 cm above the counter: the gripper opens in the air and the block falls.
    let drop = [0.02, -0.16, COUNTER_HEIGHT + 0.12];
    let (pick, _) = run(&task("score_pick_cube"), drop, Stage::Done, 6);
    assert_eq!(
        pick.score, 0.0,
        "a pick task wants the block held at the end: {pick:?}"
    );
    assert!(
        pick.stages[0].first_step.is_some(),
        "it was lifted on the way"
    );
    let (slip, _) = run(&task("score_pick_or_slip_cube"), drop, Stage::Done, 6);
    assert_eq!(slip.score, 0.5, "{slip:?}");
}

#[test]
fn pushed_but_never_picked_scores_zero() {
    let t = task("score_cube_on_plate");
    let mut w = world_for(&t);
    let mut scorer = Scorer::new(&t, &w).unwrap();
    let start = w.object_pose("block").unwrap().translation.vector;
    let base = *w.base_pose();
    let to_base = |p: Vector3<f64>| base.inverse_transform_point(&p.into()).coords;
    // Fingertips 1 cm above the counter, 6 cm to the block's +x side, then sweep through it.
    let z = COUNTER_HEIGHT + 0.01 + 0.0156;
    let mut path = vec![
        Vector3::new(start.x + 0.06, start.y, z + 0.10),
        Vector3::new(start.x + 0.06, start.y, z),
    ];
    for k in 1..=6 {
        path.push(Vector3::new(start.x + 0.06 - 0.02 * k as f64, start.y, z));
    }
    for p in path {
        let b = to_base(p);
        let target = top_down(b, b.y.atan2(b.x));
        let (r, pch, y) = target.rotation.euler_angles();
        let a = Action::EePose {
            position: [b.x, b.y, b.z],
            rpy: [r, pch, y],
            gripper: 0.0,
        };
        for _ in 0..2 {
            w.step(&a).unwrap();
            scorer.update(&w).unwrap();
        }
    }
    let moved = (w.object_pose("block").unwrap().translation.vector - start).norm();
    assert!(
        moved > 0.02,
        "the push moved the block only {:.1} mm",
        moved * 1e3
    );
    let s = scorer.finish();
    assert_eq!(s.score, 0.0, "{s:?}");
    assert_eq!(s.stage_reached, None);
}

#[test]
fn success_at_first_achievement_stops_early() {
    let (s, early) = run(
        &task("score_cube_on_plate_first"),
        [-0.04, -0.22, plate_top()],
        Stage::Done,
        8,
    );
    assert!(early, "judge: first asks to stop once placed");
    assert_eq!(s.score, 1.0, "{s:?}");
}
