//! The expert's motion layer: one pick and place, acting only through Bridge 7-D deltas.
//!
//! It reads the true object state once per control step from the privileged observation and
//! commands end-effector deltas clipped to the bridge_orig q01..q99 box, exactly the range a
//! learned Bridge policy acts in. The object is never moved by anything but the fingers. The
//! physics tests use it to prove that grasps hold by contact and friction.

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

use crate::error::{PolicyError, Result};
use crate::geometry::{euler_to_rotation, rotation_to_euler};
use crate::observation::{Privileged, Proprio};
use crate::openvla::BRIDGE_ORIG;

use super::plan::GraspHint;

/// What the motion layer reads each step: the robot's state and the true object states.
#[derive(Clone, Copy, Debug)]
pub struct View<'a> {
    /// Proprioception (end-effector pose in the base frame).
    pub proprio: &'a Proprio,
    /// Privileged state.
    pub state: &'a Privileged,
}

impl View<'_> {
    fn ee_pose(&self) -> Isometry3<f64> {
        self.proprio.ee_pose
    }
    fn base_pose(&self) -> &Isometry3<f64> {
        &self.state.base_pose
    }
    fn object_pose(&self, name: &str) -> Result<Isometry3<f64>> {
        Ok(self.state.object(name)?.pose)
    }
    fn object_aabb(&self, name: &str) -> Result<(Vector3<f64>, Vector3<f64>)> {
        let o = self.state.object(name)?;
        Ok((o.aabb_lo, o.aabb_hi))
    }
}

/// Height of the fingertips below `ee_gripper_link` plus a clearance over the support (m):
/// the fingertip is 15.6 mm beyond the end-effector point, and stops 3.4 mm above the surface.
const MIN_EE_HEIGHT_OVER_SUPPORT: f64 = 0.019;
/// Largest height of an object's top above the end-effector point that the gripper body clears
/// (m): the finger pads end 27.4 mm above `ee_gripper_link`, where the gripper bar begins.
const MAX_TOP_OVER_EE: f64 = 0.024;
/// Height above the grasp at which the gripper approaches and retreats (m).
const APPROACH_HEIGHT: f64 = 0.08;
/// Height above its resting height at which the object is released (m): low, since a rigid
/// round toy dropped from higher rolls away.
const RELEASE_DROP: f64 = 0.002;
/// Position tolerance for reaching a waypoint (m).
const REACH_TOLERANCE: f64 = 0.003;
/// Orientation tolerance for reaching a waypoint (rad).
const REACH_ANGLE: f64 = 0.03;
/// Cosine of the tilt beyond which an object counts as rolled over (30 degrees).
const ROLLED_COS: f64 = 0.866;
/// Control steps given to closing or opening the gripper (0.8 s at 5 Hz).
const GRIPPER_STEPS: usize = 4;
/// End-effector motion per step under which the arm counts as stopped (m).
const STALL_MOTION: f64 = 0.001;
/// Horizontal distance to a waypoint within which a stopped arm counts as there (m).
const STALL_XY: f64 = 0.006;
/// The same before a grasp, which must start over its point (m).
const STALL_XY_GRASP: f64 = 0.002;
/// Distance to a waypoint within which a stopped arm counts as there (m).
const STALL_REACH: f64 = 0.02;
/// Height above the grasp at which stopped fingers count as blocked (m).
const BLOCKED_ABOVE: f64 = 0.008;
/// Height above the grasp (m) within which a toy touching both open pads is closed on.
const WEDGED_ABOVE: f64 = 0.012;
/// Steps a descent may take (about twice a clear one) before it counts as blocked.
const DESCENT_BUDGET: usize = 14;
/// Steps without motion after which a waypoint the arm cannot quite reach counts as reached.
const SETTLE_STEPS: usize = 5;
/// Turn error (rad) a settled arm may keep: 5 degrees.
const SETTLE_ANGLE: f64 = 0.09;
/// A descent that stops this far (m) beside the grasp point has been pushed off it.
const BLOCKED_ASIDE: f64 = 0.005;
/// Yaw turns of the retries after a blocked descent (rad).
const RETRY_YAWS: [f64; 3] = [0.35, -0.35, 0.7];
/// Steps without both fingers on a held toy after which it counts as lost.
const LOST_STEPS: usize = 2;
/// Times a lost toy is picked up again.
const MAX_REGRASPS: usize = 3;
/// Cosine of the tilt under which a shape's axis counts as upright (25 degrees).
const UPRIGHT_COS: f64 = 0.9;
/// Room from the fixtures beyond which a finger counts as free (m).
const ROOM_ENOUGH: f64 = 0.02;
/// Distance of an open finger's centre from the grasp point (m): half the 62 mm span plus
/// half a pad.
const FINGER_REACH: f64 = 0.036;
/// Half the width of a finger (m).
const FINGER_HALF: f64 = 0.009;
/// Height over the object's bottom above which a fixture is in the fingers' way (m).
const OBSTACLE_RISE: f64 = 0.012;
/// Room traded for a radian of wrist twist (m/rad).
const TWIST_COST: f64 = 0.003;
/// Shifts of a long toy's grasp along it that are tried (m).
const SLIDES: [f64; 7] = [0.0, 0.01, -0.01, 0.02, -0.02, 0.03, -0.03];
/// Room traded for a metre of shift from the catalog's grasp (m/m): a grasp off a light toy's
/// centre of mass lets it pivot between the pads (at 0.2 a banana by the sink, held 3 cm off
/// centre, swung down; at 0.5 about 1 cm off, and held).
const SLIDE_COST: f64 = 0.5;
/// Room traded for a metre of reach beyond the catalog grasp's (m/m): the far edge of the
/// workspace is where top-down grasps stop being reachable.
const REACH_COST: f64 = 0.6;
/// Widest toy whose grasp may shift (m): at 45 mm the 52 mm opening leaves no margin for a
/// profile that widens away from the catalog's grasp (the controller's handles).
const MAX_SLIDE_WIDTH: f64 = 0.045;
/// How far inside the toy's box a shifted grasp must stay (m).
const ON_TOY: f64 = 0.012;
/// Control steps allowed per waypoint before the plan gives up on it.
const WAYPOINT_BUDGET: usize = 40;
/// Steps an arm that has stopped near its waypoint (within [`STALL_REACH`]) but not turned
/// to it may stay still before the plan moves on as it would at [`WAYPOINT_BUDGET`]: at the
/// edge of the workspace a top-down turn is out of reach, and waiting does not bring it.
const STUCK_STEPS: usize = 10;

/// The stages of a pick and place, in order.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Stage {
    /// Move above the grasp point, gripper open, top-down.
    Approach,
    /// Descend to the grasp height.
    Descend,
    /// Close the gripper.
    Close,
    /// Lift by the lift height.
    Lift,
    /// Hold still for the hold time (only when asked for).
    Hold,
    /// Carry above the place point.
    Carry,
    /// Lower to the release height.
    Lower,
    /// Open the gripper.
    Release,
    /// Move back up.
    Retreat,
    /// Finished.
    Done,
}

/// Where to put the object and how.
#[derive(Clone, Debug)]
pub struct PickPlaceGoal {
    /// Instance name of the object to pick.
    pub object: String,
    /// World position over which to release: x, y, and the height of the surface it goes on;
    /// None to lift the object and hold it until the episode ends.
    pub place: Option<[f64; 3]>,
    /// How high to lift above the grasp (m).
    pub lift: f64,
    /// How long to hold after lifting (s).
    pub hold: f64,
    /// Height (world z) the carried object's bottom must clear on the way.
    pub clearance: f64,
    /// Fixture boxes `[x0, y0, z0, x1, y1, z1]` (world) the fingers must clear at the grasp
    /// (the sink's walls): where a grasp can go anywhere round an object (a ring), it goes
    /// where the fingers have the most room.
    pub obstacles: Vec<[f64; 6]>,
}

/// The driver's state.
#[derive(Clone, Debug)]
pub struct PickPlace {
    goal: PickPlaceGoal,
    grasp: GraspHint,
    stage: Stage,
    steps_in_stage: usize,
    /// Base-frame gripper yaw chosen for the grasp.
    yaw: f64,
    /// Base-frame end-effector target of the current waypoint.
    target: Option<Isometry3<f64>>,
    /// Grasp height (world z of the end-effector at the grasp).
    grasp_z: f64,
    /// Height of the end-effector above the object's bottom at the grasp.
    ee_over_bottom: f64,
    hold_steps: usize,
    /// Horizontal offset of the object's centre from the end-effector while carried.
    carry_offset: nalgebra::Vector2<f64>,
    /// End-effector position at the previous step of this stage.
    last_ee: Option<Vector3<f64>>,
    /// Consecutive steps of this stage in which the end-effector did not move.
    still_steps: usize,
    /// Descents retried after being blocked.
    retries: usize,
    /// Consecutive held steps without both fingers on the toy.
    misses: usize,
    /// Times the toy was picked up again.
    regrasps: usize,
    /// Turn of a symmetric grasp about the object's axis (rad), chosen per approach.
    spin: f64,
    /// Shift of the grasp along the object's long axis (m), chosen per approach.
    slide: f64,
}

impl PickPlace {
    /// Plans a pick and place of `goal.object`, grasped as `grasp` says, at `control_hz`.
    pub fn new(grasp: GraspHint, control_hz: f64, goal: PickPlaceGoal) -> Result<Self> {
        let hold_steps = if goal.place.is_none() {
            usize::MAX
        } else {
            (goal.hold * control_hz).round() as usize
        };
        Ok(Self {
            goal,
            grasp,
            stage: Stage::Approach,
            steps_in_stage: 0,
            yaw: 0.0,
            target: None,
            grasp_z: 0.0,
            ee_over_bottom: 0.0,
            hold_steps,
            carry_offset: nalgebra::Vector2::zeros(),
            last_ee: None,
            still_steps: 0,
            retries: 0,
            misses: 0,
            regrasps: 0,
            spin: 0.0,
            slide: 0.0,
        })
    }

    /// The current stage.
    pub fn stage(&self) -> Stage {
        self.stage
    }

    /// The base-frame end-effector target of the current waypoint, if any.
    pub fn target(&self) -> Option<Isometry3<f64>> {
        self.target
    }

    /// The object it moves.
    pub fn object(&self) -> &str {
        &self.goal.object
    }

    /// The next action, or None when done.
    pub fn act(&mut self, world: View<'_>) -> Result<Option<[f64; 7]>> {
        loop {
            let before = self.stage;
            let action = self.act_in_stage(world)?;
            if self.stage == before || action.is_some() {
                return Ok(action);
            }
        }
    }

    fn advance(&mut self) {
        let next = match self.stage {
            Stage::Approach => Stage::Descend,
            Stage::Descend => Stage::Close,
            Stage::Close => Stage::Lift,
            Stage::Lift if self.hold_steps > 0 => Stage::Hold,
            Stage::Lift | Stage::Hold => Stage::Carry,
            Stage::Carry => Stage::Lower,
            Stage::Lower => Stage::Release,
            Stage::Release => Stage::Retreat,
            Stage::Retreat | Stage::Done => Stage::Done,
        };
        self.enter(next);
    }

    /// Starts `stage` afresh: no waypoint yet, no steps taken in it.
    fn enter(&mut self, stage: Stage) {
        self.stage = stage;
        self.steps_in_stage = 0;
        self.target = None;
        self.last_ee = None;
        self.still_steps = 0;
    }

    fn act_in_stage(&mut self, world: View<'_>) -> Result<Option<[f64; 7]>> {
        let base = *world.base_pose();
        let to_base = |p: Vector3<f64>| base.inverse_transform_point(&p.into()).coords;
        let open = !matches!(
            self.stage,
            Stage::Lift | Stage::Hold | Stage::Carry | Stage::Lower
        ) && self.stage != Stage::Close;
        let gripper = if open { 1.0 } else { 0.0 };
        self.steps_in_stage += 1;
        let ee = world.ee_pose();
        // A toy lost from the fingers while held is picked up again, a few times.
        if matches!(
            self.stage,
            Stage::Lift | Stage::Hold | Stage::Carry | Stage::Lower
        ) && self.steps_in_stage > 1
        {
            let held = world.state.object(&self.goal.object)?.grasped;
            self.misses = if held { 0 } else { self.misses + 1 };
            if self.misses >= LOST_STEPS && self.regrasps < MAX_REGRASPS {
                self.regrasps += 1;
                self.misses = 0;
                self.enter(Stage::Approach);
                return Ok(Some([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0]));
            }
        }
        match self.stage {
            Stage::Done => Ok(None),
            Stage::Close | Stage::Release => {
                if self.steps_in_stage > GRIPPER_STEPS {
                    self.advance();
                    return Ok(None);
                }
                Ok(Some([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, gripper]))
            }
            Stage::Hold => {
                if self.steps_in_stage > self.hold_steps {
                    self.advance();
                    return Ok(None);
                }
                Ok(Some([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, gripper]))
            }
            _ => {
                // Approach and descent follow the object (a toy may still be rolling); the
                // other waypoints are fixed when their stage begins.
                if self.target.is_none() || matches!(self.stage, Stage::Approach | Stage::Descend) {
                    let t = self.waypoint(world, &to_base)?;
                    self.target = Some(t);
                }
                let target = self.target.unwrap_or(ee);
                let dp = target.translation.vector - ee.translation.vector;
                let ang = ee.rotation.angle_to(&target.rotation);
                // A waypoint at the edge of the workspace is reached as nearly as the arm
                // can: once the end-effector has stopped close to it, move on.
                let moved = self
                    .last_ee
                    .map(|p| (p - ee.translation.vector).norm())
                    .unwrap_or(f64::MAX);
                self.last_ee = Some(ee.translation.vector);
                let stopped = self.steps_in_stage > 3 && moved < STALL_MOTION;
                self.still_steps = if stopped { self.still_steps + 1 } else { 0 };
                // Lowering ends when the toy is down, whatever the arm's height: pressing a toy
                // into the floor only launches it.
                if self.stage == Stage::Lower {
                    if let Some([_, _, surface]) = self.goal.place {
                        let (lo, _) = world.object_aabb(&self.goal.object)?;
                        if lo.z < surface + RELEASE_DROP + 0.003 {
                            self.advance();
                            return Ok(None);
                        }
                    }
                    // Or when it rests on something above that surface (a toy put there
                    // before): lowering further only presses.
                    if self.still_steps >= SETTLE_STEPS {
                        self.advance();
                        return Ok(None);
                    }
                }
                // Fingers that stop above the grasp have landed on the toy or a wall: back up
                // and come down again turned, a few times, before closing on whatever is there.
                // Fingers that stop beside it are pressed against the toy's flank or the floor
                // (a tilted toy deflected them on the way down): closing there misses, so they
                // come down again too.
                // A descent still short after many steps is creeping along the toy's flank:
                // the same.
                let aside = dp.xy().norm() > BLOCKED_ASIDE;
                // A toy already between both pads near the grasp height (a carrot wedged in
                // the open fingers, pushed up as they descend) is as grasped as it will get:
                // close (backing up would drag it along).
                if self.stage == Stage::Descend
                    && dp.z > -WEDGED_ABOVE
                    && world.state.object(&self.goal.object)?.grasped
                {
                    self.advance();
                    return Ok(None);
                }
                let blocked = (stopped && (dp.z < -BLOCKED_ABOVE || aside))
                    || (self.steps_in_stage > DESCENT_BUDGET && aside);
                if self.stage == Stage::Descend && blocked && self.retries < RETRY_YAWS.len() {
                    self.retries += 1;
                    self.enter(Stage::Approach);
                    return Ok(None);
                }
                // Not in a descent or a lowering: a grasp must start over its point and turned
                // (an approach a few millimetres or degrees off closes on a ring's rim), one
                // that stops
                // has touched something (handled above), and a retreat runs its course, which
                // shakes off a toy caught on a pad. Where the toy goes down matters, so a
                // stopped carry must be over its point.
                let over = match self.stage {
                    Stage::Lift | Stage::Carry => STALL_XY,
                    Stage::Approach => STALL_XY_GRASP,
                    _ => -1.0,
                };
                let turned = ang < REACH_ANGLE || self.stage != Stage::Approach;
                let stalled = stopped && turned && dp.norm() < STALL_REACH && dp.xy().norm() < over;
                // At the edge of the workspace the arm stops a little short of a waypoint,
                // position or turn (its IK clamps): once it has not moved for a while, near
                // enough is as near as it gets.
                let turned_enough = self.still_steps >= SETTLE_STEPS && ang < SETTLE_ANGLE;
                let settled = dp.norm() < STALL_REACH
                    && match self.stage {
                        // Fingers resting over the grasp point, a few millimetres high (on a
                        // floor higher than planned): close there.
                        Stage::Descend => turned_enough && !aside && dp.z > -BLOCKED_ABOVE,
                        Stage::Lower => false,
                        _ => turned_enough || self.still_steps >= STUCK_STEPS,
                    };
                if (dp.norm() < REACH_TOLERANCE && ang < REACH_ANGLE)
                    || stalled
                    || settled
                    || self.steps_in_stage > WAYPOINT_BUDGET
                {
                    self.advance();
                    return Ok(None);
                }
                Ok(Some(delta_action(&ee, &target, gripper)))
            }
        }
    }

    /// The grasp point (world) and the base-frame closing direction for the grasp turned by
    /// `spin` about the object's symmetry axis and moved by `slide` along its long axis.
    fn grasp_at(
        &self,
        world: View<'_>,
        obj: &Isometry3<f64>,
        spin: f64,
        slide: f64,
    ) -> Result<(nalgebra::Point3<f64>, Vector3<f64>)> {
        let axis = nalgebra::Unit::new_normalize(self.grasp.rest * Vector3::z());
        let turn = UnitQuaternion::from_axis_angle(&axis, spin);
        let long_obj = self.grasp.rest
            * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), self.grasp.yaw)
            * Vector3::x();
        let point = turn * self.grasp.point + long_obj * slide;
        let mut point_world = obj * nalgebra::Point3::from(point);
        // A toy that rolled over carries its grasp point to its side: close on the
        // middle of what is there instead.
        if (obj.rotation * Vector3::z()).z < ROLLED_COS {
            let (lo, hi) = world.object_aabb(&self.goal.object)?;
            let c = (lo + hi) / 2.0;
            point_world.x = c.x;
            point_world.y = c.y;
        }
        // Closing direction in the base frame: horizontal and perpendicular to the
        // object's (yawed) x axis, so that a toy that rolled about its long axis is
        // still closed across; for an object standing on end, its y axis projected.
        let in_base = world.base_pose().rotation.inverse()
            * obj.rotation
            * turn
            * self.grasp.rest
            * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), self.grasp.yaw);
        let long = in_base * Vector3::x();
        let dir = if long.xy().norm() > 0.3 {
            Vector3::new(-long.y, long.x, 0.0)
        } else {
            in_base * Vector3::y()
        };
        Ok((point_world, dir))
    }

    /// Where to close: the catalog's grasp unless its open fingers come near a fixture (the
    /// sink's walls); then, turned by the toy's symmetry (a ring, a block) or along a long toy (a few centimetres
    /// each way, staying on it), the grasp with the most room for the fingers, trading a
    /// little room for less wrist twist, a grasp nearer the catalog's, or a shorter reach.
    fn roomiest_grasp(&self, world: View<'_>, obj: &Isometry3<f64>) -> Result<(f64, f64)> {
        let (lo, hi) = world.object_aabb(&self.goal.object)?;
        let base = *world.base_pose();
        // Turns are about the shape's axis, which must stand upright (a bottle on its side is
        // not symmetric about the vertical).
        let upright = (obj.rotation * self.grasp.rest * Vector3::z()).z > UPRIGHT_COS;
        let turn_step = self.grasp.turn_step.filter(|_| upright);
        let candidates: Vec<(f64, f64)> = if let Some(step) = turn_step {
            let n = (std::f64::consts::TAU / step).round().max(1.0) as usize;
            (0..n).map(|k| (k as f64 * step, 0.0)).collect()
        } else if self.grasp.width < MAX_SLIDE_WIDTH {
            SLIDES.iter().map(|&t| (0.0, t)).collect()
        } else {
            vec![(0.0, 0.0)]
        };
        let reach = |p: &nalgebra::Point3<f64>| base.inverse_transform_point(p).coords.xy().norm();
        let nominal = reach(&self.grasp_at(world, obj, 0.0, 0.0)?.0);
        let mut best = (f64::MIN, 0.0, 0.0);
        for (spin, slide) in candidates {
            let (p, dir) = self.grasp_at(world, obj, spin, slide)?;
            // A slid grasp must stay on the toy.
            if slide != 0.0
                && (p.x < lo.x + ON_TOY
                    || p.x > hi.x - ON_TOY
                    || p.y < lo.y + ON_TOY
                    || p.y > hi.y - ON_TOY)
            {
                continue;
            }
            let d = (base.rotation * dir).xy().normalize();
            let mut room = ROOM_ENOUGH;
            for f in [p.xy() + d * FINGER_REACH, p.xy() - d * FINGER_REACH] {
                for o in &self.goal.obstacles {
                    if o[5] > lo.z + OBSTACLE_RISE {
                        let dx = (o[0] - f.x).max(f.x - o[3]).max(0.0);
                        let dy = (o[1] - f.y).max(f.y - o[4]).max(0.0);
                        room = room.min((dx * dx + dy * dy).sqrt() - FINGER_HALF);
                    }
                }
            }
            let pb = base.inverse_transform_point(&p);
            let natural = pb.y.atan2(pb.x);
            let raw = dir.y.atan2(dir.x) - std::f64::consts::FRAC_PI_2;
            let twist = (nearest_mod_pi(raw, natural) - natural).abs();
            let farther = (reach(&p) - nominal).max(0.0);
            let score = room - TWIST_COST * twist - SLIDE_COST * slide.abs() - REACH_COST * farther;
            if score > best.0 {
                best = (score, spin, slide);
            }
        }
        Ok((best.1, best.2))
    }

    /// The base-frame end-effector target of the current stage.
    fn waypoint(
        &mut self,
        world: View<'_>,
        to_base: &dyn Fn(Vector3<f64>) -> Vector3<f64>,
    ) -> Result<Isometry3<f64>> {
        let ee = world.ee_pose();
        let current = ee.translation.vector;
        match self.stage {
            Stage::Approach | Stage::Descend => {
                let obj = world.object_pose(&self.goal.object)?;
                let first = self.stage == Stage::Approach && self.steps_in_stage == 1;
                if first {
                    (self.spin, self.slide) = self.roomiest_grasp(world, &obj)?;
                }
                let (point_world, dir) = self.grasp_at(world, &obj, self.spin, self.slide)?;
                let p = to_base(point_world.coords);
                // Keep the yaw chosen when the approach began, so that re-planning each step
                // never flips the wrist by half a turn.
                let natural = if self.stage == Stage::Approach && self.steps_in_stage == 1 {
                    p.y.atan2(p.x)
                } else {
                    self.yaw
                };
                let turn = match self.retries {
                    0 => 0.0,
                    k => RETRY_YAWS[k - 1],
                };
                let raw = dir.y.atan2(dir.x) - std::f64::consts::FRAC_PI_2 + turn;
                self.yaw = nearest_mod_pi(raw, natural);
                // The toy's actual extent: one that rolled has its frame origin on its side.
                let (lo, hi) = world.object_aabb(&self.goal.object)?;
                let (bottom, top) = (lo.z, hi.z);
                self.grasp_z = point_world
                    .z
                    .max(top - MAX_TOP_OVER_EE)
                    .max(bottom + MIN_EE_HEIGHT_OVER_SUPPORT);
                self.ee_over_bottom = self.grasp_z - bottom;
                let z_world = if self.stage == Stage::Approach {
                    // High enough that the way there clears the sink's rim.
                    (self.grasp_z + APPROACH_HEIGHT).max(self.goal.clearance + 0.02)
                } else {
                    self.grasp_z
                };
                let target = to_base(Vector3::new(point_world.x, point_world.y, z_world));
                Ok(top_down(target, self.yaw))
            }
            Stage::Lift => {
                // Straight up until the toy clears the tallest fixture on the way (the sink's
                // rim): a carry that rose while it moved would knock the toy against the rim.
                let mut z_world = self.grasp_z + self.goal.lift;
                if self.goal.place.is_some() {
                    // From the held toy's lowest point now: one held off its centre swings
                    // down as it rises, and must clear the rim (and the other toys) hanging.
                    let (lo, _) = world.object_aabb(&self.goal.object)?;
                    let ee_world = (world.base_pose() * ee).translation.vector;
                    let hang = (ee_world.z - lo.z).max(self.ee_over_bottom);
                    z_world = z_world.max(self.goal.clearance + hang);
                }
                let z = to_base(Vector3::new(0.0, 0.0, z_world)).z;
                Ok(top_down(Vector3::new(current.x, current.y, z), self.yaw))
            }
            Stage::Carry | Stage::Lower => {
                // Put the object's centre, not the grasp point, over the place point.
                let obj = world.object_pose(&self.goal.object)?.translation.vector;
                let ee_world = (world.base_pose() * ee).translation.vector;
                if self.stage == Stage::Carry {
                    self.carry_offset = (obj - ee_world).xy();
                }
                let [x, y, surface] = self
                    .goal
                    .place
                    .ok_or_else(|| PolicyError::Plan("a hold has no place to carry to".into()))?;
                let (x, y) = (x - self.carry_offset.x, y - self.carry_offset.y);
                // The held toy's current lowest point, not the one at the grasp: it may have
                // turned in the fingers.
                let (lo, _) = world.object_aabb(&self.goal.object)?;
                if self.stage == Stage::Carry {
                    self.ee_over_bottom = ee_world.z - lo.z;
                }
                let release = surface + self.ee_over_bottom + RELEASE_DROP;
                let z = if self.stage == Stage::Carry {
                    release
                        .max(self.grasp_z + self.goal.lift)
                        .max(self.goal.clearance + self.ee_over_bottom)
                } else {
                    release
                };
                Ok(top_down(to_base(Vector3::new(x, y, z)), self.yaw))
            }
            Stage::Retreat => Ok(top_down(
                current + Vector3::new(0.0, 0.0, APPROACH_HEIGHT),
                self.yaw,
            )),
            _ => Ok(ee),
        }
    }
}

/// Top-down gripper (fingers pointing at -z) with the given yaw, at `p` (base frame).
pub fn top_down(p: Vector3<f64>, yaw: f64) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::from(p),
        euler_to_rotation(0.0, std::f64::consts::FRAC_PI_2, yaw),
    )
}

fn nearest_mod_pi(angle: f64, reference: f64) -> f64 {
    let pi = std::f64::consts::PI;
    let k = ((reference - angle) / pi).round();
    angle + k * pi
}

/// The Bridge delta action moving `from` toward `to`, scaled to stay inside q01..q99.
pub fn delta_action(from: &Isometry3<f64>, to: &Isometry3<f64>, gripper: f64) -> [f64; 7] {
    let dp = to.translation.vector - from.translation.vector;
    let dr = rotation_to_euler(&(to.rotation * from.rotation.inverse()));
    let mut a = [dp.x, dp.y, dp.z, dr[0], dr[1], dr[2]];
    // One common scale for the translation keeps the direction; rotation likewise.
    for range in [0..3usize, 3..6usize] {
        let mut s: f64 = 1.0;
        for i in range.clone() {
            let lim = if a[i] >= 0.0 {
                BRIDGE_ORIG.q99[i]
            } else {
                -BRIDGE_ORIG.q01[i]
            };
            if a[i].abs() > lim {
                s = s.min(lim / a[i].abs());
            }
        }
        for v in &mut a[range] {
            *v *= s;
        }
    }
    [a[0], a[1], a[2], a[3], a[4], a[5], gripper]
}
