//! A simulated episode: the Toy Sink, the robot and the scene's objects in one Rapier world.
//!
//! `World::build` inserts everything from a [`SceneSpec`] (the fixtures from [`fixtures`], the
//! toys from [`objects`]); `World::step` takes one action and advances one control period, as
//! its stages: controller (IK and the joint ramp), then per substep drive targets and one
//! physics step, then a stability check. Queries give what scoring, policies and the renderer
//! need: the arm's and the hand's state in [`queries`], the objects' poses and contacts in
//! [`objects`].

mod fixtures;
mod objects;
mod queries;

use std::time::Instant;

use nalgebra::{Isometry3, Vector3};
use rapier3d::prelude::*;

use crate::action::Action;
use crate::assets::SimAssets;
use crate::controller::{ControlInfo, Controller};
use crate::error::{Result, SimError};
use crate::hand::{Embodiment, HandBodies, HandMotion, Pinch};
use crate::robot::physics::insert_robot;
use crate::robot::{GripperGeometry, RobotHandles};
use crate::scene::*;
use crate::settings::SimSettings;

/// Fastest a body may move before the step counts as a physics blow-up (m/s): no toy or link
/// of the arm comes near it in a sound step.
pub const MAX_SPEED: f64 = 20.0;
/// Furthest a body may be from the world's origin before the step counts as a blow-up (m).
pub const MAX_DISTANCE: f64 = 10.0;

/// An object instance in the world.
#[derive(Clone, Debug)]
pub struct ObjectInstance {
    /// Instance name.
    pub name: String,
    /// Catalog id.
    pub id: String,
    /// Its body.
    pub body: RigidBodyHandle,
    /// Its colliders.
    pub colliders: Vec<ColliderHandle>,
}

/// Wall-clock time spent in each stage of a step, in seconds.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StepTimings {
    /// Action to joint targets (IK).
    pub controller: f64,
    /// Drive updates and physics substeps.
    pub physics: f64,
}

/// What happened during one control step.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct StepInfo {
    /// What the controller did with the action.
    pub control: ControlInfo,
    /// Stage timings.
    pub timings: StepTimings,
}

/// Who acts in a world, with its controller.
enum Body {
    Robot {
        robot: RobotHandles,
        controller: Box<Controller>,
    },
    Hand {
        bodies: HandBodies,
        motion: HandMotion,
        pinch: Pinch,
    },
}

/// A running episode.
pub struct World {
    physics: PhysicsWorld,
    fixtures: Vec<(String, ColliderHandle)>,
    body: Body,
    gripper: GripperGeometry,
    base_pose: Isometry3<f64>,
    objects: Vec<ObjectInstance>,
    settings: SimSettings,
    steps: u64,
}

impl World {
    /// Builds the Toy Sink with the robot and the scene's objects.
    pub fn build(assets: &SimAssets, scene: &SceneSpec, settings: &SimSettings) -> Result<Self> {
        let mut physics = PhysicsWorld {
            gravity: Vector::new(0.0, 0.0, -9.81),
            ..Default::default()
        };
        let ip = &mut physics.integration_parameters;
        ip.dt = settings.dt() as Real;
        ip.num_solver_iterations = settings.solver_iterations.max(1);
        ip.num_internal_pgs_iterations = settings.internal_pgs_iterations.max(1);
        ip.contact_softness =
            SpringCoefficients::new(settings.contact_frequency, settings.contact_damping_ratio);
        ip.contact_recycling = settings.contact_recycling;

        let fixtures = fixtures::insert(assets, settings, &mut physics.colliders);

        let base_pose = robot_base_pose();
        if let Some(v) = scene.robot_qpos.iter().find(|v| !v.is_finite()) {
            return Err(SimError::Scene(format!(
                "robot_qpos holds a non-finite value {v}"
            )));
        }
        let mut q0 = [0.0; 6];
        q0.copy_from_slice(&scene.robot_qpos[..6]);
        let gripper = GripperGeometry::from_description(&assets.robot);
        let finger_limits = gripper.finger_limits;
        let open = scene.robot_qpos[6] > 0.5 * (finger_limits[0] + finger_limits[1]);
        let body = match &scene.embodiment {
            Embodiment::Robot => {
                let robot = insert_robot(
                    &assets.robot,
                    settings,
                    &base_pose,
                    &scene.robot_qpos,
                    &mut physics.bodies,
                    &mut physics.colliders,
                    &mut physics.multibody_joints,
                )?;
                let controller =
                    Controller::new(assets.kinematics.clone(), q0, finger_limits, open, settings);
                Body::Robot {
                    robot,
                    controller: Box::new(controller),
                }
            }
            Embodiment::Hand(spec) => {
                spec.validate().map_err(SimError::Scene)?;
                // The hand starts where the robot's gripper would.
                let start = assets.kinematics.forward(&q0);
                let pinch = Pinch::new(open, gripper.open_gap());
                let bodies = HandBodies::insert(
                    spec,
                    &(base_pose * start),
                    pinch.half_gaps(),
                    settings.finger_friction,
                    &mut physics.bodies,
                    &mut physics.colliders,
                );
                Body::Hand {
                    bodies,
                    motion: HandMotion::new(start, spec, open),
                    pinch,
                }
            }
        };

        let objects = objects::insert(assets, scene, &mut physics)?;
        Ok(Self {
            physics,
            fixtures,
            body,
            gripper,
            base_pose,
            objects,
            settings: settings.clone(),
            steps: 0,
        })
    }

    /// Applies one action and advances one control period.
    pub fn step(&mut self, action: &Action) -> Result<StepInfo> {
        let t0 = Instant::now();
        let measured = self.ee_pose();
        let substeps = self.settings.substeps();
        let control = match &mut self.body {
            Body::Robot { controller, .. } => controller.set_action(action, &measured)?,
            Body::Hand { motion, .. } => motion.set_action(action, &measured)?,
        };
        let t1 = Instant::now();
        for k in 0..substeps {
            match &mut self.body {
                Body::Robot { robot, controller } => {
                    let (q, qd, finger) = controller.substep_targets(k);
                    robot.set_targets(&mut self.physics.multibody_joints, &q, &qd, finger);
                }
                Body::Hand {
                    bodies,
                    motion,
                    pinch,
                } => {
                    let dt = self.settings.dt();
                    let np = &self.physics.narrow_phase;
                    // Each collider's contact force, read once: the pads' for the pinch, all
                    // three summed for what resists the hand's motion.
                    let pads = bodies.pads.map(|c| contact_force(np, c));
                    let net = (contact_force(np, bodies.palm_collider) + pads[0] + pads[1]) / dt;
                    pinch.update(dt, motion.open(), pads.map(|f| f.norm() / dt));
                    let pose = motion.substep(dt, self.base_pose.inverse_transform_vector(&net));
                    bodies.drive(
                        &mut self.physics.bodies,
                        &(self.base_pose * pose),
                        pinch.half_gaps(),
                    );
                }
            }
            self.physics.step();
        }
        self.check_stable()?;
        self.steps += 1;
        let t2 = Instant::now();
        Ok(StepInfo {
            control,
            timings: StepTimings {
                controller: (t1 - t0).as_secs_f64(),
                physics: (t2 - t1).as_secs_f64(),
            },
        })
    }

    /// Advances `seconds` of simulated time holding the current targets.
    pub fn settle(&mut self, seconds: f64) -> Result<()> {
        let hold = match &self.body {
            Body::Robot { controller, .. } => Action::Joints {
                q: *controller.joint_target(),
                gripper: if controller.gripper_open() { 1.0 } else { 0.0 },
            },
            Body::Hand { motion, .. } => {
                let mut a = [0.0; 7];
                a[6] = if motion.open() { 1.0 } else { 0.0 };
                Action::EeDelta(a)
            }
        };
        let n = (seconds * self.settings.control_hz).round() as usize;
        for _ in 0..n {
            self.step(&hold)?;
        }
        Ok(())
    }

    /// The one blow-up check: a body with a non-finite state, faster than [`MAX_SPEED`] or
    /// further than [`MAX_DISTANCE`] from the world's origin fails the step, naming the object
    /// when it is one.
    fn check_stable(&self) -> Result<()> {
        for (h, b) in self.physics.bodies.iter() {
            let p = b.translation();
            let v = b.linvel();
            let what = || {
                self.objects
                    .iter()
                    .find(|o| o.body == h)
                    .map_or_else(|| "a body".to_string(), |o| format!("`{}`", o.name))
            };
            if !(p.is_finite() && v.is_finite()) {
                return Err(SimError::Unstable(format!(
                    "{} has a non-finite position or velocity",
                    what()
                )));
            }
            if p.length() as f64 > MAX_DISTANCE || v.length() as f64 > MAX_SPEED {
                return Err(SimError::Unstable(format!(
                    "{} at {:?} moving {:.1} m/s",
                    what(),
                    [p.x, p.y, p.z],
                    v.length()
                )));
            }
        }
        Ok(())
    }
}

/// The contact force on collider `c` (N·s over the last substep, world frame): the sum over
/// its contact pairs of the impulse pushing it out.
fn contact_force(np: &NarrowPhase, c: ColliderHandle) -> Vector3<f64> {
    np.contact_pairs_with(c)
        .map(|pair| {
            let i = pair.total_impulse();
            let v = Vector3::new(i.x as f64, i.y as f64, i.z as f64);
            if pair.collider1 == c {
                -v
            } else {
                v
            }
        })
        .sum()
}
