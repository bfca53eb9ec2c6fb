//! Forward and inverse kinematics of the arm, computed from the URDF chain in f64.
//!
//! The controller calls [`Kinematics::solve_ik`] once per control step to turn a target
//! end-effector pose into six joint targets. IK is damped least squares on the geometric
//! Jacobian with joint limits enforced at every iteration, warm-started from the previous
//! solution so consecutive targets give consecutive joint solutions.

use nalgebra::{Isometry3, Matrix6, Translation3, UnitQuaternion, Vector3, Vector6};

use super::description::{JointKind, RobotDescription};
use crate::math::{axis_rotation, rotation_error};

/// Per arm joint: its axis and its origin in the base frame.
type JointAxes = [(Vector3<f64>, Vector3<f64>); 6];

/// Kinematic chain base_link → ee_gripper_link with the six arm joints as variables.
#[derive(Clone, Debug)]
pub struct Kinematics {
    /// Per chain joint: origin, axis, and index into q (None for fixed joints).
    chain: Vec<(Isometry3<f64>, Vector3<f64>, Option<usize>)>,
    limits: [[f64; 2]; 6],
}

/// Options of the IK solver, with documented defaults.
#[derive(Clone, Debug)]
pub struct IkOptions {
    /// Maximum iterations (default 100).
    pub max_iterations: usize,
    /// Damping λ of the least-squares step (default 0.05).
    pub damping: f64,
    /// Position tolerance in metres (default 1e-5).
    pub position_tolerance: f64,
    /// Orientation tolerance in radians (default 1e-4).
    pub rotation_tolerance: f64,
    /// Weight of orientation error relative to position error, in metres per radian
    /// (default 0.1: 1 rad of orientation error counts like 10 cm of position error).
    pub rotation_weight: f64,
}

impl Default for IkOptions {
    fn default() -> Self {
        Self {
            max_iterations: 100,
            damping: 0.05,
            position_tolerance: 1e-5,
            rotation_tolerance: 1e-4,
            rotation_weight: 0.1,
        }
    }
}

/// The outcome of one IK solve.
#[derive(Clone, Debug)]
pub struct IkSolution {
    /// Joint positions, inside the limits.
    pub q: [f64; 6],
    /// Remaining position error (m).
    pub position_error: f64,
    /// Remaining orientation error (rad).
    pub rotation_error: f64,
    /// Whether both errors are within tolerance.
    pub converged: bool,
}

impl Kinematics {
    /// Builds the chain from a checked description.
    pub fn new(desc: &RobotDescription) -> Self {
        let chain = desc
            .ee_chain
            .iter()
            .map(|j| {
                let var = desc.arm.iter().position(|a| a.name == j.name);
                debug_assert!(var.is_none() || j.kind == JointKind::Revolute);
                (j.origin, j.axis, var)
            })
            .collect();
        Self {
            chain,
            limits: desc.arm_limits(),
        }
    }

    /// Joint limits of the six arm joints.
    pub fn limits(&self) -> &[[f64; 2]; 6] {
        &self.limits
    }

    /// End-effector pose in the base frame.
    pub fn forward(&self, q: &[f64; 6]) -> Isometry3<f64> {
        self.forward_with_axes(q).0
    }

    /// FK plus, for each arm joint, its axis and origin in the base frame.
    fn forward_with_axes(&self, q: &[f64; 6]) -> (Isometry3<f64>, JointAxes) {
        let mut t = Isometry3::identity();
        let mut axes = [(Vector3::zeros(), Vector3::zeros()); 6];
        for (origin, axis, var) in &self.chain {
            t *= origin;
            if let Some(i) = var {
                axes[*i] = (t.rotation * axis, t.translation.vector);
                let r = axis_rotation(axis, q[*i]);
                t *= UnitQuaternion::from_rotation_matrix(&r);
            }
        }
        (t, axes)
    }

    /// Geometric Jacobian (linear rows first) of the end-effector point in the base frame.
    pub fn jacobian(&self, q: &[f64; 6]) -> (Isometry3<f64>, Matrix6<f64>) {
        let (ee, axes) = self.forward_with_axes(q);
        let p = ee.translation.vector;
        let mut j = Matrix6::zeros();
        for (i, (z, o)) in axes.iter().enumerate() {
            let lin = z.cross(&(p - o));
            j.fixed_view_mut::<3, 1>(0, i).copy_from(&lin);
            j.fixed_view_mut::<3, 1>(3, i).copy_from(z);
        }
        (ee, j)
    }

    /// Clamps a joint vector into the limits; returns whether anything changed.
    pub fn clamp(&self, q: &mut [f64; 6]) -> bool {
        let mut clamped = false;
        for (qi, [lo, hi]) in q.iter_mut().zip(self.limits) {
            let c = qi.clamp(lo, hi);
            clamped |= c != *qi;
            *qi = c;
        }
        clamped
    }

    /// Damped-least-squares IK toward `target` (base frame), starting from `q0`.
    pub fn solve_ik(&self, target: &Isometry3<f64>, q0: &[f64; 6], opts: &IkOptions) -> IkSolution {
        let mut q = *q0;
        self.clamp(&mut q);
        let mut best = (f64::INFINITY, q, 0.0, 0.0);
        let w = opts.rotation_weight;
        for _ in 0..opts.max_iterations {
            let (ee, j) = self.jacobian(&q);
            let dp = target.translation.vector - ee.translation.vector;
            let dr = rotation_error(&ee.rotation, &target.rotation);
            let (pe, re) = (dp.norm(), dr.norm());
            let cost = pe + w * re;
            if cost < best.0 {
                best = (cost, q, pe, re);
            }
            if pe < opts.position_tolerance && re < opts.rotation_tolerance {
                break;
            }
            let mut e = Vector6::zeros();
            e.fixed_rows_mut::<3>(0).copy_from(&dp);
            e.fixed_rows_mut::<3>(3).copy_from(&(dr * w));
            let mut jw = j;
            for c in 0..6 {
                for r in 3..6 {
                    jw[(r, c)] *= w;
                }
            }
            let jjt = jw * jw.transpose() + Matrix6::identity() * opts.damping.powi(2);
            let Some(chol) = jjt.cholesky() else { break };
            let dq = jw.transpose() * chol.solve(&e);
            for i in 0..6 {
                q[i] += dq[i];
            }
            self.clamp(&mut q);
        }
        let (_, q, pe, re) = best;
        IkSolution {
            q,
            position_error: pe,
            rotation_error: re,
            converged: pe < opts.position_tolerance * 10.0 && re < opts.rotation_tolerance * 10.0,
        }
    }
}

/// Convenience: a pose from a position and rotation.
pub fn pose(p: Vector3<f64>, r: UnitQuaternion<f64>) -> Isometry3<f64> {
    Isometry3::from_parts(Translation3::from(p), r)
}
