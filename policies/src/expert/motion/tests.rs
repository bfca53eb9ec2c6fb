//! The recovery rules on synthetic states: regrasp, retry on a blocked descent, settling
//! at the workspace edge, and rising before the carry.

use super::*;
use crate::observation::ObjectState;

fn pick(place: Option<[f64; 3]>) -> PickPlace {
    let grasp = GraspHint {
        point: Vector3::new(0.0, 0.0, 0.02),
        yaw: 0.0,
        width: 0.03,
        rest: UnitQuaternion::identity(),
        turn_step: None,
    };
    let goal = PickPlaceGoal {
        object: "toy".into(),
        place,
        lift: 0.10,
        hold: 0.0,
        clearance: 1.0,
        obstacles: Vec::new(),
    };
    PickPlace::new(grasp, 5.0, goal).unwrap()
}

fn progress(stage: Stage, dp: [f64; 3]) -> Progress {
    Progress {
        stage,
        dp: Vector3::from(dp),
        ang: 0.0,
        stopped: false,
        still_steps: 0,
        steps_in_stage: 5,
        retries: 0,
        toy_bottom: None,
        surface: None,
    }
}

#[test]
fn a_toy_lost_for_two_held_steps_is_picked_up_again_three_times_at_most() {
    let mut pp = pick(None);
    let p = MotionParams::default();
    // One missed step is noise; a touch in between resets the count.
    assert!(!pp.regrasp_after(false));
    assert!(!pp.regrasp_after(true));
    assert!(!pp.regrasp_after(false));
    assert!(pp.regrasp_after(false), "lost for {} steps", p.lost_steps);
    for _ in 1..p.max_regrasps {
        assert!(!pp.regrasp_after(false));
        assert!(pp.regrasp_after(false));
    }
    assert!(
        !pp.regrasp_after(false) && !pp.regrasp_after(false),
        "no fourth regrasp"
    );
}

#[test]
fn a_descent_stopped_above_the_grasp_retries_turned_until_its_retries_are_spent() {
    let p = MotionParams::default();
    // Stopped 2 cm above the grasp point: landed on the toy or a wall.
    let mut s = progress(Stage::Descend, [0.0, 0.0, -0.02]);
    s.stopped = true;
    assert_eq!(waypoint_exit(&p, &s, false), WaypointExit::RetryDescent);
    // Pushed 8 mm aside and stopped: the same.
    let mut aside = progress(Stage::Descend, [0.008, 0.0, 0.0]);
    aside.stopped = true;
    assert_eq!(waypoint_exit(&p, &aside, false), WaypointExit::RetryDescent);
    // Retries spent: no more retries; the descent goes on until its budget.
    s.retries = p.retry_yaws.len();
    assert_eq!(waypoint_exit(&p, &s, false), WaypointExit::Continue);
    s.steps_in_stage = p.waypoint_budget + 1;
    assert_eq!(
        waypoint_exit(&p, &s, false),
        WaypointExit::Advance(Why::OutOfSteps)
    );
    // A toy wedged between the pads ends the descent rather than backing up with it.
    assert_eq!(
        waypoint_exit(&p, &aside, true),
        WaypointExit::Advance(Why::Wedged)
    );
    // Still moving down: no retry.
    let moving = progress(Stage::Descend, [0.0, 0.0, -0.02]);
    assert_eq!(waypoint_exit(&p, &moving, false), WaypointExit::Continue);
}

#[test]
fn an_arm_still_near_a_waypoint_at_the_workspace_edge_settles_there() {
    let p = MotionParams::default();
    // 1 cm short and 8 mm off to the side (too far aside to count as stalled over it),
    // turned to within 5 degrees: after `settle_steps` still, near enough.
    let mut s = progress(Stage::Carry, [0.008, 0.0, 0.006]);
    s.stopped = true;
    s.ang = 0.05;
    s.still_steps = p.settle_steps - 1;
    assert_eq!(waypoint_exit(&p, &s, false), WaypointExit::Continue);
    s.still_steps = p.settle_steps;
    assert_eq!(
        waypoint_exit(&p, &s, false),
        WaypointExit::Advance(Why::Settled)
    );
    // Lowering never settles short: it ends when the toy is down, or rests.
    let mut lower = s;
    lower.stage = Stage::Lower;
    lower.surface = Some(0.90);
    lower.toy_bottom = Some(0.95);
    lower.still_steps = p.settle_steps - 1;
    assert_eq!(waypoint_exit(&p, &lower, false), WaypointExit::Continue);
    lower.toy_bottom = Some(0.9035);
    assert_eq!(
        waypoint_exit(&p, &lower, false),
        WaypointExit::Advance(Why::ToyDown)
    );
    // A far waypoint is not settled on, however long the arm is still.
    let mut far = progress(Stage::Carry, [0.05, 0.0, 0.0]);
    far.stopped = true;
    far.still_steps = 20;
    assert_eq!(waypoint_exit(&p, &far, false), WaypointExit::Continue);
}

#[test]
fn the_lift_rises_until_the_hanging_toy_clears_the_rim_before_the_carry() {
    let mut pp = pick(Some([0.3, 0.0, 0.90]));
    pp.enter(Stage::Lift);
    pp.grasp_z = 0.92;
    pp.ee_over_bottom = 0.02;
    pp.goal.clearance = 1.0;
    let base = Isometry3::identity();
    let ee = top_down(Vector3::new(0.3, 0.0, 0.95), 0.0);
    // The toy hangs 6 cm below the fingers (held off its centre, it swung down).
    let toy = ObjectState {
        name: "toy".into(),
        pose: Isometry3::translation(0.3, 0.0, 0.90),
        aabb_lo: Vector3::new(0.28, -0.02, 0.89),
        aabb_hi: Vector3::new(0.32, 0.02, 0.93),
        grasped: true,
    };
    let state = Privileged {
        base_pose: base,
        objects: vec![toy],
        truth: None,
    };
    let proprio = Proprio {
        ee_pose: ee,
        gripper: 0.5,
    };
    let view = View {
        proprio: &proprio,
        state: &state,
    };
    let t = pp.waypoint(view, &|p| p).unwrap();
    // Not grasp height + lift (1.02): the rim's clearance plus the 6 cm the toy hangs.
    assert!((t.translation.z - 1.06).abs() < 1e-9, "{}", t.translation.z);
    assert!((t.translation.x - 0.3).abs() < 1e-9, "straight up");
    // A hold (no place) rises by the lift alone.
    let mut hold = pick(None);
    hold.enter(Stage::Lift);
    hold.grasp_z = 0.92;
    let t = hold.waypoint(view, &|p| p).unwrap();
    assert!((t.translation.z - 1.02).abs() < 1e-9, "{}", t.translation.z);
}
