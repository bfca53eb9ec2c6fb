//! When a waypoint stage ends: the exit rules [`super::PickPlace`] applies to each step's
//! [`Progress`] (the toy down, a wedged toy, a blocked descent to retry, arrival).

use nalgebra::Vector3;

use super::{MotionParams, Stage};

/// A waypoint stage's progress this step: what its exit rules read.
#[derive(Clone, Copy, Debug)]
pub struct Progress {
    /// The stage.
    pub stage: Stage,
    /// Target minus end-effector position (base frame, m).
    pub dp: Vector3<f64>,
    /// Angle from the end-effector's orientation to the target's (rad).
    pub ang: f64,
    /// Whether the end-effector has stopped (moved less than `stall_motion` this step, after
    /// the stage's first three steps).
    pub stopped: bool,
    /// Consecutive stopped steps.
    pub still_steps: usize,
    /// Steps taken in the stage.
    pub steps_in_stage: usize,
    /// Descents retried so far.
    pub retries: usize,
    /// The held toy's lowest point (world z), while lowering.
    pub toy_bottom: Option<f64>,
    /// Height of the surface the toy goes on (world z), when there is a place.
    pub surface: Option<f64>,
}

/// Why a waypoint stage ends.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Why {
    /// Lowering: the toy is down on its surface.
    ToyDown,
    /// Lowering: the toy rests on something above the surface; lowering further only presses.
    Resting,
    /// Descent: the toy is already between both pads.
    Wedged,
    /// The waypoint is reached within tolerance.
    Reached,
    /// The arm stopped close to the waypoint, over its point and turned.
    Stalled,
    /// The arm stopped for a while at the edge of the workspace, near enough.
    Settled,
    /// The stage used its step budget.
    OutOfSteps,
}

/// What a waypoint stage does next.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum WaypointExit {
    /// Keep moving to the waypoint.
    Continue,
    /// Go to the next stage.
    Advance(Why),
    /// The descent was blocked: back up and come down again, turned.
    RetryDescent,
}

/// Lowering ends when the toy is down, whatever the arm's height (pressing a toy into the
/// floor only launches it), or when it has rested on something above that surface (a toy put
/// there before) for `settle_steps`.
fn lowering_exit(p: &MotionParams, s: &Progress) -> Option<Why> {
    if let (Some(bottom), Some(surface)) = (s.toy_bottom, s.surface) {
        if bottom < surface + p.release_drop + 0.003 {
            return Some(Why::ToyDown);
        }
    }
    (s.still_steps >= p.settle_steps).then_some(Why::Resting)
}

/// Fingers that stop above the grasp have landed on the toy or a wall; fingers that stop
/// beside it are pressed against the toy's flank or the floor (a tilted toy deflected them);
/// a descent still short after many steps creeps along the toy's flank. Each is blocked.
fn descent_blocked(p: &MotionParams, s: &Progress) -> bool {
    let aside = s.dp.xy().norm() > p.blocked_aside;
    (s.stopped && (s.dp.z < -p.blocked_above || aside))
        || (s.steps_in_stage > p.descent_budget && aside)
}

/// Whether the waypoint counts as reached: within tolerance; stopped close to it (over its
/// point where that matters: a grasp must start over its point and turned, a carry must stop
/// over its place); settled near it at the edge of the workspace, where IK clamps; or out of
/// steps.
fn arrival(p: &MotionParams, s: &Progress) -> Option<Why> {
    let aside = s.dp.xy().norm() > p.blocked_aside;
    let over = match s.stage {
        Stage::Lift | Stage::Carry => p.stall_xy,
        Stage::Approach => p.stall_xy_grasp,
        _ => -1.0,
    };
    let turned = s.ang < p.reach_angle || s.stage != Stage::Approach;
    let stalled = s.stopped && turned && s.dp.norm() < p.stall_reach && s.dp.xy().norm() < over;
    let turned_enough = s.still_steps >= p.settle_steps && s.ang < p.settle_angle;
    let settled = s.dp.norm() < p.stall_reach
        && match s.stage {
            // Fingers resting over the grasp point, a few millimetres high (on a floor
            // higher than planned): close there.
            Stage::Descend => turned_enough && !aside && s.dp.z > -p.blocked_above,
            Stage::Lower => false,
            _ => turned_enough || s.still_steps >= p.stuck_steps,
        };
    if s.dp.norm() < p.reach_tolerance && s.ang < p.reach_angle {
        Some(Why::Reached)
    } else if stalled {
        Some(Why::Stalled)
    } else if settled {
        Some(Why::Settled)
    } else if s.steps_in_stage > p.waypoint_budget {
        Some(Why::OutOfSteps)
    } else {
        None
    }
}

/// The exit rules of a waypoint stage, in order: lowering's own ends, a wedged toy, a blocked
/// descent's retry (while retries remain), then arrival.
pub fn waypoint_exit(p: &MotionParams, s: &Progress, wedged: bool) -> WaypointExit {
    if s.stage == Stage::Lower {
        if let Some(why) = lowering_exit(p, s) {
            return WaypointExit::Advance(why);
        }
    }
    if wedged {
        return WaypointExit::Advance(Why::Wedged);
    }
    if s.stage == Stage::Descend && descent_blocked(p, s) && s.retries < p.retry_yaws.len() {
        return WaypointExit::RetryDescent;
    }
    match arrival(p, s) {
        Some(why) => WaypointExit::Advance(why),
        None => WaypointExit::Continue,
    }
}
