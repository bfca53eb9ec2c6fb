//! The expert's motion layer: one pick and place, acting only through Bridge 7-D deltas.
//!
//! It reads the true object state once per control step from the privileged observation and
//! commands end-effector deltas clipped to the bridge_orig q01..q99 box, exactly the range a
//! learned Bridge policy acts in. The object is never moved by anything but the fingers. The
//! physics tests use it to prove that grasps hold by contact and friction.

use nalgebra::{Isometry3, UnitQuaternion, Vector3};

use crate::error::{PolicyError, Result};
use crate::observation::{Privileged, Proprio};

use super::plan::GraspHint;

mod exit;
mod params;
mod pose;

pub use exit::{waypoint_exit, Progress, WaypointExit, Why};
pub use params::{Miss, MotionParams};
use pose::nearest_mod_pi;
pub use pose::{delta_action, top_down};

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

/// Depth of the fingertips below the end-effector point (m).
const FINGERTIP_BELOW_EE: f64 = 0.0156;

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
    p: MotionParams,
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
    /// The deliberate miss closed on the toy after all (it lifted it).
    miss_caught: bool,
    /// The misaimed first approach ([`MotionParams::misaim`]) has arrived beside the toy.
    misaim_done: bool,
}

impl PickPlace {
    /// Plans a pick and place of `goal.object`, grasped as `grasp` says, at `control_hz`, with
    /// the default tuning.
    pub fn new(grasp: GraspHint, control_hz: f64, goal: PickPlaceGoal) -> Result<Self> {
        Self::with_params(grasp, control_hz, goal, MotionParams::default())
    }

    /// [`PickPlace::new`] with its tuning.
    pub fn with_params(
        grasp: GraspHint,
        control_hz: f64,
        goal: PickPlaceGoal,
        p: MotionParams,
    ) -> Result<Self> {
        let hold_steps = if goal.place.is_none() {
            usize::MAX
        } else {
            (goal.hold * control_hz).round() as usize
        };
        Ok(Self {
            p,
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
            miss_caught: false,
            misaim_done: false,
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

    /// Whether the current attempt is the deliberate miss ([`MotionParams::miss`]): true from
    /// the start until the regrasp that follows it.
    pub fn missing(&self) -> bool {
        self.p.miss.is_some() && self.regrasps == 0 && !self.miss_caught
    }

    /// Whether the current approach is the misaimed one ([`MotionParams::misaim`]): true from
    /// the start until the arm arrives above the wrong spot.
    pub fn misaiming(&self) -> bool {
        self.p.misaim.is_some() && !self.misaim_done
    }

    /// Whether the deliberate miss lifted the toy after all, so that no recovery follows.
    pub fn miss_caught(&self) -> bool {
        self.miss_caught
    }

    /// The next action, or None when done.
    pub fn act(&mut self, world: View<'_>) -> Result<Option<[f64; 7]>> {
        loop {
            let before = self.stage;
            let action = self.act_in_stage(world)?;
            // A stage entered afresh (a new one, or the approach again after a misaim) acts
            // this step; one that stays put has finished the move.
            let entered = self.stage != before || self.steps_in_stage == 0;
            if action.is_some() || !entered {
                return Ok(action);
            }
        }
    }

    fn advance(&mut self) {
        // Arrived above the wrong spot: approach again, over the toy this time.
        if self.stage == Stage::Approach && self.misaiming() {
            self.misaim_done = true;
            self.enter(Stage::Approach);
            return;
        }
        if self.stage == Stage::Lift && self.missing() {
            self.miss_caught = true;
        }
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
            if self.regrasp_after(held) {
                self.enter(Stage::Approach);
                return Ok(Some([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0]));
            }
        }
        match self.stage {
            Stage::Done => Ok(None),
            Stage::Close | Stage::Release => {
                if self.steps_in_stage > self.p.gripper_steps {
                    self.advance();
                    return Ok(None);
                }
                Ok(Some([0.0, 0.0, self.p.grip_rise, 0.0, 0.0, 0.0, gripper]))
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
                let stopped = self.steps_in_stage > 3 && moved < self.p.stall_motion;
                self.still_steps = if stopped { self.still_steps + 1 } else { 0 };
                // What the stage's progress says, from the state read for it.
                let toy_bottom = match (self.stage, self.goal.place) {
                    (Stage::Lower, Some(_)) => Some(world.object_aabb(&self.goal.object)?.0.z),
                    _ => None,
                };
                let progress = Progress {
                    stage: self.stage,
                    dp,
                    ang,
                    stopped,
                    still_steps: self.still_steps,
                    steps_in_stage: self.steps_in_stage,
                    retries: self.retries,
                    toy_bottom,
                    surface: self.goal.place.map(|[_, _, z]| z),
                };
                // A toy wedged between the open pads near the grasp height ends the descent;
                // whether it is held is read only when it could be.
                let wedged = self.stage == Stage::Descend
                    && dp.z > -self.p.wedged_above
                    && world.state.object(&self.goal.object)?.grasped;
                match waypoint_exit(&self.p, &progress, wedged) {
                    WaypointExit::Continue => {}
                    WaypointExit::RetryDescent => {
                        self.retries += 1;
                        self.enter(Stage::Approach);
                        return Ok(None);
                    }
                    WaypointExit::Advance(_) => {
                        self.advance();
                        return Ok(None);
                    }
                }
                Ok(Some(delta_action(&ee, &target, gripper)))
            }
        }
    }

    /// The regrasp rule: a toy missing from the fingers for `lost_steps` held steps in a row
    /// is picked up again, at most `max_regrasps` times. Counts `held` for this step; true
    /// when the plan must start over from the approach.
    fn regrasp_after(&mut self, held: bool) -> bool {
        self.misses = if held { 0 } else { self.misses + 1 };
        if self.misses >= self.p.lost_steps && self.regrasps < self.p.max_regrasps {
            self.regrasps += 1;
            self.misses = 0;
            return true;
        }
        false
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
        if (obj.rotation * Vector3::z()).z < self.p.rolled_cos {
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
        let upright = (obj.rotation * self.grasp.rest * Vector3::z()).z > self.p.upright_cos;
        let turn_step = self.grasp.turn_step.filter(|_| upright);
        let candidates: Vec<(f64, f64)> = if let Some(step) = turn_step {
            let n = (std::f64::consts::TAU / step).round().max(1.0) as usize;
            (0..n).map(|k| (k as f64 * step, 0.0)).collect()
        } else if self.grasp.width < self.p.max_slide_width {
            self.p.slides.iter().map(|&t| (0.0, t)).collect()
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
                && (p.x < lo.x + self.p.on_toy
                    || p.x > hi.x - self.p.on_toy
                    || p.y < lo.y + self.p.on_toy
                    || p.y > hi.y - self.p.on_toy)
            {
                continue;
            }
            let d = (base.rotation * dir).xy().normalize();
            let mut room = self.p.room_enough;
            for f in [
                p.xy() + d * self.p.finger_reach,
                p.xy() - d * self.p.finger_reach,
            ] {
                for o in &self.goal.obstacles {
                    if o[5] > lo.z + self.p.obstacle_rise {
                        let dx = (o[0] - f.x).max(f.x - o[3]).max(0.0);
                        let dy = (o[1] - f.y).max(f.y - o[4]).max(0.0);
                        room = room.min((dx * dx + dy * dy).sqrt() - self.p.finger_half);
                    }
                }
            }
            let pb = base.inverse_transform_point(&p);
            let natural = pb.y.atan2(pb.x);
            let raw = dir.y.atan2(dir.x) - std::f64::consts::FRAC_PI_2;
            let twist = (nearest_mod_pi(raw, natural) - natural).abs();
            let farther = (reach(&p) - nominal).max(0.0);
            let score = room
                - self.p.twist_cost * twist
                - self.p.slide_cost * slide.abs()
                - self.p.reach_cost * farther;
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
                    k => self.p.retry_yaws[k - 1],
                };
                let raw = dir.y.atan2(dir.x) - std::f64::consts::FRAC_PI_2 + turn;
                self.yaw = nearest_mod_pi(raw, natural);
                // The toy's actual extent: one that rolled has its frame origin on its side.
                let (lo, hi) = world.object_aabb(&self.goal.object)?;
                let (bottom, top) = (lo.z, hi.z);
                self.grasp_z = point_world
                    .z
                    .max(top - self.p.max_top_over_ee)
                    .max(bottom + self.p.min_ee_height_over_support);
                self.ee_over_bottom = self.grasp_z - bottom;
                let z_world = if self.stage == Stage::Approach {
                    // High enough that the way there clears the sink's rim.
                    (self.grasp_z + self.p.approach_height).max(self.goal.clearance + 0.02)
                } else {
                    self.grasp_z
                };
                let (mut x, mut y, mut z_world) = (point_world.x, point_world.y, z_world);
                if let Some(o) = self.p.misaim.filter(|_| self.misaiming()) {
                    x += o[0];
                    y += o[1];
                }
                if let Some(m) = self.p.miss.filter(|_| self.missing()) {
                    x += m.aside[0];
                    y += m.aside[1];
                    if self.stage == Stage::Descend {
                        z_world = z_world.max(top + FINGERTIP_BELOW_EE + m.above_top);
                    }
                }
                let target = to_base(Vector3::new(x, y, z_world));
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
                let release = surface + self.ee_over_bottom + self.p.release_drop;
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
                current + Vector3::new(0.0, 0.0, self.p.approach_height),
                self.yaw,
            )),
            _ => Ok(ee),
        }
    }
}

#[cfg(test)]
mod tests;
