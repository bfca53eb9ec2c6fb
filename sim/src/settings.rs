//! Simulation settings with documented defaults: rates, solver, contacts, drives.
//!
//! Defaults are the grasp-stable settings found for this arm (see docs/physics.md for the
//! measurements behind each one). Everything a task or a benchmark may want to vary lives here,
//! so that a world is fully determined by (settings, scene).

use serde::{Deserialize, Serialize};

/// Physics and control settings of a world.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SimSettings {
    /// Physics rate in Hz (default 250: 50 substeps per 5 Hz step. SimplerEnv's Bridge runs
    /// PhysX at `--sim-freq 500`; here 500 Hz costs twice as much and the grasp tests pass at
    /// both, with two internal PGS iterations at 250 Hz; docs/physics.md).
    pub physics_hz: f64,
    /// Control rate in Hz (default 5, BridgeData V2 and SimplerEnv `--control-freq 5`).
    pub control_hz: f64,
    /// Rapier solver iterations per substep (default 4).
    pub solver_iterations: usize,
    /// Internal PGS iterations per solver iteration (default 2: at 250 Hz with 1, a bowl held
    /// by its rim slips 11 mm in a 2 s hold; with 2, 0.2 mm, for 5% more time).
    pub internal_pgs_iterations: usize,
    /// Contact spring natural frequency in Hz (default 60: a 5 N grip compresses about 1.5 mm
    /// per finger, like a rubber pad, which gives round toys a contact patch instead of a point
    /// they pivot about; at 120 Hz a held potato turned 30 degrees in 2 s, and rapier's default
    /// 30 Hz lets the grip sink 8-16 mm into a 3 cm cube).
    pub contact_frequency: f32,
    /// Contact spring damping ratio (default 5).
    pub contact_damping_ratio: f32,
    /// Rapier contact recycling (default off: stale recycled contacts push objects before the
    /// fingers touch them).
    pub contact_recycling: bool,
    /// Fraction of the control period over which joint targets are interpolated before being
    /// held (default 0.7).
    pub interpolation_fraction: f64,
    /// Arm position-drive stiffness per joint, N·m/rad (default 2000 each).
    pub arm_stiffness: [f64; 6],
    /// Arm position-drive damping per joint, N·m·s/rad (default 40 each).
    pub arm_damping: [f64; 6],
    /// Finger drive stiffness, N/m (default 1000); the force is capped by the URDF effort (5 N).
    pub finger_stiffness: f64,
    /// Finger drive damping, N·s/m (default 20).
    pub finger_damping: f64,
    /// Friction coefficient of the finger pads (default 2.0, SimplerEnv's finger material).
    pub finger_friction: f32,
    /// Friction coefficient of the fixtures (counter, sink, stove; default 0.5).
    pub fixture_friction: f32,
}

impl Default for SimSettings {
    fn default() -> Self {
        Self {
            physics_hz: 250.0,
            control_hz: 5.0,
            solver_iterations: 4,
            internal_pgs_iterations: 2,
            contact_frequency: 60.0,
            contact_damping_ratio: 5.0,
            contact_recycling: false,
            interpolation_fraction: 0.7,
            arm_stiffness: [2000.0; 6],
            arm_damping: [40.0; 6],
            finger_stiffness: 1000.0,
            finger_damping: 20.0,
            finger_friction: 2.0,
            fixture_friction: 0.5,
        }
    }
}

impl SimSettings {
    /// Physics substeps per control step (default 50).
    pub fn substeps(&self) -> usize {
        (self.physics_hz / self.control_hz).round().max(1.0) as usize
    }

    /// Physics timestep in seconds.
    pub fn dt(&self) -> f64 {
        1.0 / self.physics_hz
    }
}
