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

/// The expert's tuning: every threshold and distance of its motion, with its unit. The
/// defaults are the values the suites' scores were measured with; `finger_reach` is the
/// gripper's (the bench fills it from the URDF-derived geometry).
#[derive(Clone, Debug, PartialEq)]
pub struct MotionParams {
    /// Height of the fingertips below `ee_gripper_link` plus a clearance over the support (m):
    /// the fingertip is 15.6 mm beyond the end-effector point, and stops 3.4 mm above the surface.
    pub min_ee_height_over_support: f64,
    /// Largest height of an object's top above the end-effector point that the gripper body clears
    /// (m): the finger pads end 27.4 mm above `ee_gripper_link`, where the gripper bar begins.
    pub max_top_over_ee: f64,
    /// Height above the grasp at which the gripper approaches and retreats (m).
    pub approach_height: f64,
    /// Height above its resting height at which the object is released (m): low, since a rigid
    /// round toy dropped from higher rolls away.
    pub release_drop: f64,
    /// Position tolerance for reaching a waypoint (m).
    pub reach_tolerance: f64,
    /// Orientation tolerance for reaching a waypoint (rad).
    pub reach_angle: f64,
    /// Cosine of the tilt beyond which an object counts as rolled over (30 degrees).
    pub rolled_cos: f64,
    /// Control steps given to closing or opening the gripper (0.8 s at 5 Hz).
    pub gripper_steps: usize,
    /// Rise of the end effector per step while the gripper closes or opens (m; 0: it stands
    /// still). A demonstrator that stands still there shows one image (the arm at the grasp)
    /// with two actions, the close and, the fingers shut, the lift: a policy that sees one
    /// image cannot tell them apart and may repeat the close for ever.
    pub grip_rise: f64,
    /// End-effector motion per step under which the arm counts as stopped (m).
    pub stall_motion: f64,
    /// Horizontal distance to a waypoint within which a stopped arm counts as there (m).
    pub stall_xy: f64,
    /// The same before a grasp, which must start over its point (m).
    pub stall_xy_grasp: f64,
    /// Distance to a waypoint within which a stopped arm counts as there (m).
    pub stall_reach: f64,
    /// Height above the grasp at which stopped fingers count as blocked (m).
    pub blocked_above: f64,
    /// Height above the grasp (m) within which a toy touching both open pads is closed on.
    pub wedged_above: f64,
    /// Steps a descent may take (about twice a clear one) before it counts as blocked.
    pub descent_budget: usize,
    /// Steps without motion after which a waypoint the arm cannot quite reach counts as reached.
    pub settle_steps: usize,
    /// Turn error (rad) a settled arm may keep: 5 degrees.
    pub settle_angle: f64,
    /// A descent that stops this far (m) beside the grasp point has been pushed off it.
    pub blocked_aside: f64,
    /// Yaw turns of the retries after a blocked descent (rad).
    pub retry_yaws: [f64; 3],
    /// Steps without both fingers on a held toy after which it counts as lost.
    pub lost_steps: usize,
    /// Times a lost toy is picked up again.
    pub max_regrasps: usize,
    /// Cosine of the tilt under which a shape's axis counts as upright (25 degrees).
    pub upright_cos: f64,
    /// Room from the fixtures beyond which a finger counts as free (m).
    pub room_enough: f64,
    /// Distance of an open finger's centre from the grasp point (m): half the 62 mm span plus
    /// half a pad.
    pub finger_reach: f64,
    /// Half the width of a finger (m).
    pub finger_half: f64,
    /// Height over the object's bottom above which a fixture is in the fingers' way (m).
    pub obstacle_rise: f64,
    /// Room traded for a radian of wrist twist (m/rad).
    pub twist_cost: f64,
    /// Shifts of a long toy's grasp along it that are tried (m).
    pub slides: [f64; 7],
    /// Room traded for a metre of shift from the catalog's grasp (m/m): a grasp off a light toy's
    /// centre of mass lets it pivot between the pads (at 0.2 a banana by the sink, held 3 cm off
    /// centre, swung down; at 0.5 about 1 cm off, and held).
    pub slide_cost: f64,
    /// Room traded for a metre of reach beyond the catalog grasp's (m/m): the far edge of the
    /// workspace is where top-down grasps stop being reachable.
    pub reach_cost: f64,
    /// Widest toy whose grasp may shift (m): at 45 mm the 52 mm opening leaves no margin for a
    /// profile that widens away from the catalog's grasp (the controller's handles).
    pub max_slide_width: f64,
    /// How far inside the toy's box a shifted grasp must stay (m).
    pub on_toy: f64,
    /// Control steps allowed per waypoint before the plan gives up on it.
    pub waypoint_budget: usize,
    /// Steps an arm that has stopped near its waypoint (within [`STALL_REACH`]) but not turned
    /// to it may stay still before the plan moves on as it would at [`WAYPOINT_BUDGET`]: at the
    /// edge of the workspace a top-down turn is out of reach, and waiting does not bring it.
    pub stuck_steps: usize,
    /// A first grasp aimed to miss, for recovery demonstrations (None: every grasp aims true).
    pub miss: Option<Miss>,
    /// A first approach aimed this far beside the grasp point (world x and y, m), for
    /// correction demonstrations: the arm arrives above the wrong spot, then moves over the
    /// toy at the approach height and descends (None: every approach aims true).
    pub misaim: Option<[f64; 2]>,
}

/// A deliberate miss of the first grasp: the fingers close clear of the toy's top, the lift
/// finds them empty, and the regrasp rule then shows the recovery (reopen, rise, approach and
/// grasp again). `collect --deliberate-miss` records the recovery and leaves the miss out.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Miss {
    /// Horizontal offset of the missed grasp from the true one (world x and y, m).
    pub aside: [f64; 2],
    /// Height of the fingertips above the toy's top when they close (m).
    pub above_top: f64,
}

/// Depth of the fingertips below the end-effector point (m).
const FINGERTIP_BELOW_EE: f64 = 0.0156;

impl Default for MotionParams {
    fn default() -> Self {
        Self {
            min_ee_height_over_support: 0.019,
            max_top_over_ee: 0.024,
            approach_height: 0.08,
            release_drop: 0.002,
            reach_tolerance: 0.003,
            reach_angle: 0.03,
            rolled_cos: 0.866,
            gripper_steps: 4,
            grip_rise: 0.0,
            stall_motion: 0.001,
            stall_xy: 0.006,
            stall_xy_grasp: 0.002,
            stall_reach: 0.02,
            blocked_above: 0.008,
            wedged_above: 0.012,
            descent_budget: 14,
            settle_steps: 5,
            settle_angle: 0.09,
            blocked_aside: 0.005,
            retry_yaws: [0.35, -0.35, 0.7],
            lost_steps: 2,
            max_regrasps: 3,
            upright_cos: 0.9,
            room_enough: 0.02,
            finger_reach: 0.036,
            finger_half: 0.009,
            obstacle_rise: 0.012,
            twist_cost: 0.003,
            slides: [0.0, 0.01, -0.01, 0.02, -0.02, 0.03, -0.03],
            slide_cost: 0.5,
            reach_cost: 0.6,
            max_slide_width: 0.045,
            on_toy: 0.012,
            waypoint_budget: 40,
            stuck_steps: 10,
            miss: None,
            misaim: None,
        }
    }
}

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

#[cfg(test)]
mod tests {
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
}
