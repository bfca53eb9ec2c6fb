//! The Bridge controller: actions in, joint targets for every physics substep out.
//!
//! `set_action` turns an action into a target end-effector pose, solves IK for it, and plans a
//! linear joint-space ramp from the previous target; `substep_targets` gives the drive targets
//! and feed-forward velocities for substep k. Unreachable or out-of-limit targets are clamped
//! to what IK reaches and flagged.
//!
//! Deltas accumulate on the previous target, as BridgeData V2's real WidowX environment does
//! (widowx_envs' `RobotBaseEnv._next_qpos`: the delta is applied to the previous target
//! transform, not to the measured pose) and SimplerEnv's `ee_target_delta_pose` controller,
//! so gravity sag does not drift the arm. The real arm's target still never runs far ahead
//! of it: its step checks the servos' effort after each move, and an arm pushing against
//! something trips that check, opens the gripper, goes back to neutral and ends the
//! trajectory. Here the arm is not sent home; instead the target's lead over the measured pose
//! is bounded by one action's largest step ([`MAX_LEAD`], [`MAX_LEAD_ROTATION`], the bounds
//! of the real env's action space), so an arm blocked for many steps and then freed moves at
//! most that lead plus the new action, instead of lunging through every step it missed.

use nalgebra::{Isometry3, Translation3, Vector3};

use crate::action::Action;
use crate::error::Result;
use crate::math::euler_to_rotation;
use crate::robot::{IkOptions, Kinematics};
use crate::settings::SimSettings;

/// How far past the closed limit the finger drive aims (m).
const CLOSE_OVERDRIVE: f64 = 0.005;

/// Largest lead of the target position over the measured end-effector position before a new
/// delta is applied (m): the real env's largest translation per action, 0.05 m.
pub const MAX_LEAD: f64 = 0.05;

/// Largest lead of the target orientation over the measured one (rad): the real env's
/// largest rotation per action, 0.25 rad.
pub const MAX_LEAD_ROTATION: f64 = 0.25;

/// The Bridge controller of one robot: turns actions into per-substep joint targets; finger
/// targets come from the URDF limits of `left_finger` (upper = open, lower = closed).
#[derive(Clone, Debug)]
pub struct Controller {
    kin: Kinematics,
    ik: IkOptions,
    target_pose: Isometry3<f64>,
    q_prev: [f64; 6],
    q_target: [f64; 6],
    finger_limits: [f64; 2],
    gripper_open: bool,
    ramp_substeps: usize,
    dt: f64,
}

/// What the controller did with an action.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ControlInfo {
    /// The target was out of reach or out of joint limits and was clamped.
    pub clamped: bool,
    /// Remaining IK position error (m) of the commanded pose.
    pub ik_position_error: f64,
    /// Remaining IK orientation error (rad) of the commanded pose.
    pub ik_rotation_error: f64,
    /// The target had run further ahead of the arm than [`MAX_LEAD`] (a blocked arm) and was
    /// drawn back before the delta was applied.
    pub lead_bounded: bool,
}

/// `target` drawn back to within [`MAX_LEAD`] and [`MAX_LEAD_ROTATION`] of `measured`, or None
/// when it is within both already.
fn bounded_lead(target: &Isometry3<f64>, measured: &Isometry3<f64>) -> Option<Isometry3<f64>> {
    let lead = target.translation.vector - measured.translation.vector;
    let turn = target.rotation * measured.rotation.inverse();
    let (d, a) = (lead.norm(), turn.angle());
    if d <= MAX_LEAD && a <= MAX_LEAD_ROTATION {
        return None;
    }
    let pos = if d > MAX_LEAD {
        measured.translation.vector + lead * (MAX_LEAD / d)
    } else {
        target.translation.vector
    };
    let rot = if a > MAX_LEAD_ROTATION {
        nalgebra::UnitQuaternion::from_scaled_axis(turn.scaled_axis() * (MAX_LEAD_ROTATION / a))
            * measured.rotation
    } else {
        target.rotation
    };
    Some(Isometry3::from_parts(Translation3::from(pos), rot))
}

/// A Bridge delta `a` applied to the previous `target` (drawn back first to within the
/// bounded lead of `measured`, which `info` records): the new target pose. Both embodiments
/// compose their deltas here, so one plan means the same motion for the robot and the hand.
pub(crate) fn compose_delta(
    target: &mut Isometry3<f64>,
    measured: &Isometry3<f64>,
    a: &[f64; 7],
    info: &mut ControlInfo,
) -> Isometry3<f64> {
    if let Some(bounded) = bounded_lead(target, measured) {
        *target = bounded;
        info.lead_bounded = true;
    }
    let rot = euler_to_rotation(a[3], a[4], a[5]) * target.rotation;
    let pos = target.translation.vector + Vector3::new(a[0], a[1], a[2]);
    Isometry3::from_parts(Translation3::from(pos), rot)
}

impl Controller {
    /// A controller holding joint configuration `q0` with the gripper open or closed.
    pub fn new(
        kin: Kinematics,
        q0: [f64; 6],
        finger_limits: [f64; 2],
        gripper_open: bool,
        settings: &SimSettings,
    ) -> Self {
        let target_pose = kin.forward(&q0);
        let n = settings.substeps();
        Self {
            kin,
            ik: IkOptions::default(),
            target_pose,
            q_prev: q0,
            q_target: q0,
            finger_limits,
            gripper_open,
            ramp_substeps: ((n as f64 * settings.interpolation_fraction).round() as usize)
                .clamp(1, n),
            dt: settings.dt(),
        }
    }

    /// The kinematics model.
    pub fn kinematics(&self) -> &Kinematics {
        &self.kin
    }

    /// The current target end-effector pose in the base frame.
    pub fn target_pose(&self) -> &Isometry3<f64> {
        &self.target_pose
    }

    /// The current joint target.
    pub fn joint_target(&self) -> &[f64; 6] {
        &self.q_target
    }

    /// Whether the gripper is commanded open.
    pub fn gripper_open(&self) -> bool {
        self.gripper_open
    }

    /// Takes one action for the coming control step; `measured` is the end-effector pose the
    /// arm is at now (base frame), which bounds how far a delta's target may run ahead.
    pub fn set_action(
        &mut self,
        action: &Action,
        measured: &Isometry3<f64>,
    ) -> Result<ControlInfo> {
        action.validate()?;
        self.q_prev = self.q_target;
        self.gripper_open = action.gripper_open();
        let mut info = ControlInfo::default();
        let desired = match action {
            Action::EeDelta(a) => {
                Some(compose_delta(&mut self.target_pose, measured, a, &mut info))
            }
            Action::EePose { position, rpy, .. } => Some(Isometry3::from_parts(
                Translation3::new(position[0], position[1], position[2]),
                euler_to_rotation(rpy[0], rpy[1], rpy[2]),
            )),
            Action::Joints { q, .. } => {
                let mut q = *q;
                info.clamped = self.kin.clamp(&mut q);
                self.q_target = q;
                self.target_pose = self.kin.forward(&q);
                None
            }
        };
        if let Some(desired) = desired {
            let sol = self.kin.solve_ik(&desired, &self.q_target, &self.ik);
            info.ik_position_error = sol.position_error;
            info.ik_rotation_error = sol.rotation_error;
            self.q_target = sol.q;
            if sol.converged {
                self.target_pose = desired;
            } else {
                info.clamped = true;
                self.target_pose = self.kin.forward(&sol.q);
            }
        }
        Ok(info)
    }

    /// Drive targets for substep `k` (0-based) of the current control step: joint positions,
    /// feed-forward joint velocities, and the finger position target.
    pub fn substep_targets(&self, k: usize) -> ([f64; 6], [f64; 6], f64) {
        let n = self.ramp_substeps;
        let alpha = ((k + 1) as f64 / n as f64).min(1.0);
        let mut q = [0.0; 6];
        let mut qd = [0.0; 6];
        for i in 0..6 {
            let d = self.q_target[i] - self.q_prev[i];
            q[i] = self.q_prev[i] + alpha * d;
            if k + 1 < n {
                qd[i] = d / (n as f64 * self.dt);
            }
        }
        // Closing drives 5 mm past the closed limit, so the grip force saturates at the URDF
        // effort on any object, thin or thick, as the real gripper's current limit does; the
        // joint limit stops the fingers when nothing is between them.
        let finger = if self.gripper_open {
            self.finger_limits[1]
        } else {
            self.finger_limits[0] - CLOSE_OVERDRIVE
        };
        (q, qd, finger)
    }
}
