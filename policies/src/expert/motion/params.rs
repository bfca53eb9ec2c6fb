//! The expert's tuning: [`MotionParams`], every threshold and distance the motion layer
//! reads, and the deliberate [`Miss`] that `collect --deliberate-miss` records the recovery of.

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
