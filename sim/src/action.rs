//! The actions a policy can send: Bridge's 7-D end-effector delta, plus absolute poses and joint
//! positions for scripted policies and replays.

use crate::error::{Result, SimError};

/// One control-step command.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Action {
    /// Bridge / OpenVLA action `[dx, dy, dz, droll, dpitch, dyaw, gripper]`: a metric delta of
    /// the end-effector in the robot base frame (x forward, y left, z up); the rotation
    /// `Rz·Ry·Rx` is applied about the end-effector position with base-frame axes; gripper is
    /// absolute, 1 = open, 0 = closed, thresholded at 0.5.
    EeDelta([f64; 7]),
    /// Absolute end-effector pose in the base frame: position, Bridge Euler angles, gripper.
    EePose {
        /// Position (m).
        position: [f64; 3],
        /// Roll, pitch, yaw (rad), R = Rz·Ry·Rx.
        rpy: [f64; 3],
        /// 1 = open, 0 = closed.
        gripper: f64,
    },
    /// Absolute joint positions of the six arm joints, plus gripper.
    Joints {
        /// Waist, shoulder, elbow, forearm_roll, wrist_angle, wrist_rotate (rad).
        q: [f64; 6],
        /// 1 = open, 0 = closed.
        gripper: f64,
    },
}

impl Action {
    /// Hold still with the gripper open.
    pub const HOLD_OPEN: Action = Action::EeDelta([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0]);

    /// Rejects NaN and infinite components.
    pub fn validate(&self) -> Result<()> {
        let (values, kind): (Vec<f64>, &'static str) = match self {
            Action::EeDelta(a) => (a.to_vec(), "ee_delta"),
            Action::EePose {
                position,
                rpy,
                gripper,
            } => (
                position
                    .iter()
                    .chain(rpy)
                    .chain([gripper])
                    .copied()
                    .collect(),
                "ee_pose",
            ),
            Action::Joints { q, gripper } => {
                (q.iter().chain([gripper]).copied().collect(), "joints")
            }
        };
        match values.iter().position(|v| !v.is_finite()) {
            Some(index) => Err(SimError::NonFiniteAction {
                index,
                value: values[index],
                action: kind,
            }),
            None => Ok(()),
        }
    }

    /// The gripper command, thresholded: true = open.
    pub fn gripper_open(&self) -> bool {
        let g = match self {
            Action::EeDelta(a) => a[6],
            Action::EePose { gripper, .. } | Action::Joints { gripper, .. } => *gripper,
        };
        g >= 0.5
    }
}
