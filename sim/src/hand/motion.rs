//! The hand's controller: Bridge deltas in, a smooth human reach out.
//!
//! Deltas compose on the previous target exactly as the robot's [`crate::controller`] composes
//! them (same base frame, same bounded lead), so one plan drives either embodiment. Where the
//! robot ramps its joints, the hand pursues its target as a critically damped second-order
//! system (a reach that starts and stops without jerks, lagging by [`crate::hand::HandSpec::lag`]),
//! and bends the path sideways by a slow deviation that fades to nothing near the target,
//! so each episode's reach curves its own way while grasps still land where planned. A hand
//! that pushes into something with more than [`BLOCK_FORCE`] stops advancing into it, as an
//! arm's compliance does; the pinch's own squeeze cancels between the fingers and never
//! counts.

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

use crate::action::Action;
use crate::controller::{compose_delta, ControlInfo};
use crate::error::{Result, SimError};
use crate::math::euler_to_rotation;

use super::spec::HandSpec;

/// Net contact force against the motion above which the hand stops pushing on (N).
pub const BLOCK_FORCE: f64 = 6.0;
/// Fastest hand speed (m/s): a quick human reach.
const MAX_SPEED: f64 = 0.8;
/// Distance to the target over which the path's deviation grows to its full size (m).
const WOBBLE_RANGE: f64 = 0.08;
/// Time constant of the deviation's fading in and out (s).
const WOBBLE_FADE: f64 = 0.2;
/// Frequencies of the deviation's three components (Hz).
const WOBBLE_HZ: [f64; 3] = [0.7, 0.9, 0.5];

/// The hand's pose controller, in the (absent) robot's base frame.
#[derive(Clone, Debug)]
pub struct HandMotion {
    target: Isometry3<f64>,
    /// The smoothed pose, before the path deviation.
    pose: Isometry3<f64>,
    velocity: Vector3<f64>,
    wobble_gain: f64,
    time: f64,
    open: bool,
    spec: HandSpec,
}

impl HandMotion {
    /// A hand resting at `start` (base frame), open or closed.
    pub fn new(start: Isometry3<f64>, spec: &HandSpec, open: bool) -> Self {
        Self {
            target: start,
            pose: start,
            velocity: Vector3::zeros(),
            wobble_gain: 0.0,
            time: 0.0,
            open,
            spec: spec.clone(),
        }
    }

    /// The target pose (base frame).
    pub fn target_pose(&self) -> &Isometry3<f64> {
        &self.target
    }

    /// Whether the fingers are commanded open.
    pub fn open(&self) -> bool {
        self.open
    }

    /// Takes one action; `measured` is where the hand is now (base frame).
    pub fn set_action(
        &mut self,
        action: &Action,
        measured: &Isometry3<f64>,
    ) -> Result<ControlInfo> {
        action.validate()?;
        self.open = action.gripper_open();
        let mut info = ControlInfo::default();
        match action {
            Action::EeDelta(a) => {
                self.target = compose_delta(&mut self.target, measured, a, &mut info);
            }
            Action::EePose { position, rpy, .. } => {
                self.target = Isometry3::from_parts(
                    Translation3::new(position[0], position[1], position[2]),
                    euler_to_rotation(rpy[0], rpy[1], rpy[2]),
                );
            }
            Action::Joints { .. } => {
                return Err(SimError::Embodiment(
                    "a hand takes end-effector actions, not joint positions".into(),
                ))
            }
        }
        Ok(info)
    }

    /// Advances `dt` seconds; `resist` is the net contact force on the hand (N, base frame)
    /// from the last substep. Gives the hand's pose (base frame) for this substep.
    pub fn substep(&mut self, dt: f64, resist: Vector3<f64>) -> Isometry3<f64> {
        self.time += dt;
        let lag = self.spec.lag.max(dt);
        let omega = 1.0 / lag;
        let error = self.target.translation.vector - self.pose.translation.vector;
        let accel = error * omega * omega - self.velocity * (2.0 * omega);
        self.velocity += accel * dt;
        let speed = self.velocity.norm();
        if speed > MAX_SPEED {
            self.velocity *= MAX_SPEED / speed;
        }
        let r = resist.norm();
        if r > BLOCK_FORCE {
            let into = self.velocity.dot(&(resist / r));
            if into < 0.0 {
                self.velocity -= (resist / r) * into;
            }
        }
        self.pose.translation.vector += self.velocity * dt;
        let k = 1.0 - (-dt / lag).exp();
        self.pose.rotation = self
            .pose
            .rotation
            .try_slerp(&self.target.rotation, k, 1e-9)
            .unwrap_or(self.target.rotation);

        let far = (error.norm() / WOBBLE_RANGE).min(1.0);
        self.wobble_gain += (far - self.wobble_gain) * (1.0 - (-dt / WOBBLE_FADE).exp());
        let mut w = Vector3::zeros();
        for i in 0..3 {
            let phase =
                std::f64::consts::TAU * WOBBLE_HZ[i] * self.time + self.spec.wobble_phase[i];
            w[i] = phase.sin() * if i == 2 { 0.5 } else { 1.0 };
        }
        let mut out = self.pose;
        out.translation.vector += w * (self.spec.wobble * self.wobble_gain);
        out
    }

    /// The smoothed pose's orientation (for tests).
    pub fn rotation(&self) -> UnitQuaternion<f64> {
        self.pose.rotation
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(m: &mut HandMotion, seconds: f64) -> Vec<Isometry3<f64>> {
        let dt = 0.004;
        (0..(seconds / dt) as usize)
            .map(|_| m.substep(dt, Vector3::zeros()))
            .collect()
    }

    #[test]
    fn a_reach_arrives_smoothly_and_curves_only_on_the_way() {
        let spec = HandSpec {
            wobble_phase: [0.3, 1.1, 2.0],
            ..Default::default()
        };
        let start = Isometry3::identity();
        let mut m = HandMotion::new(start, &spec, true);
        m.set_action(
            &Action::EeDelta([0.05, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0]),
            &start,
        )
        .unwrap();
        let path = run(&mut m, 1.5);
        let end = path.last().unwrap().translation.vector;
        assert!(
            (end - Vector3::new(0.05, 0.0, 0.0)).norm() < 1e-3,
            "{end:?}"
        );
        let aside = path
            .iter()
            .map(|p| p.translation.vector.yz().norm())
            .fold(0.0, f64::max);
        assert!(aside > 1e-3, "the path bends sideways: {aside}");
        // No jumps: consecutive substeps are at most the top speed apart.
        for w in path.windows(2) {
            let d = (w[1].translation.vector - w[0].translation.vector).norm();
            assert!(d <= MAX_SPEED * 0.004 * 1.5 + 1e-4, "jump of {d} m");
        }
    }

    #[test]
    fn a_hand_pushed_back_stops_advancing_into_the_push() {
        let spec = HandSpec {
            wobble: 0.0,
            ..Default::default()
        };
        let start = Isometry3::identity();
        let mut m = HandMotion::new(start, &spec, true);
        m.set_action(
            &Action::EeDelta([0.0, 0.0, -0.05, 0.0, 0.0, 0.0, 1.0]),
            &start,
        )
        .unwrap();
        let mut last = start;
        for _ in 0..100 {
            last = m.substep(0.004, Vector3::new(0.0, 0.0, 2.0 * BLOCK_FORCE));
        }
        assert!(last.translation.vector.z.abs() < 1e-6, "{last:?}");
        assert!(m
            .set_action(
                &Action::Joints {
                    q: [0.0; 6],
                    gripper: 1.0
                },
                &start
            )
            .is_err());
    }
}
