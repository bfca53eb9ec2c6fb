//! A simulated episode: the Toy Sink, the robot and the scene's objects in one Rapier world.
//!
//! `World::build` inserts everything from a [`SceneSpec`]; `World::step` takes one action and
//! advances one control period, as its stages: controller (IK and the joint ramp), then per
//! substep drive targets and one physics step, then a stability check. Queries give what
//! scoring and policies need: end-effector pose, object poses, finger contacts.

use std::time::Instant;

use nalgebra::{Isometry3, Translation3, Vector3};
use rapier3d::prelude::*;

use crate::action::Action;
use crate::assets::SimAssets;
use crate::controller::{ControlInfo, Controller};
use crate::error::{Result, SimError};
use crate::hand::{Embodiment, HandBodies, HandMotion, HandPart, Pinch};
use crate::math::{euler_to_rotation, iso_to_pose, pose_to_iso};
use crate::robot::physics::{insert_robot, ROBOT_GROUP, SCENE_GROUP};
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

        let fixtures = insert_fixtures(assets, settings, &mut physics.colliders);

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

        let mut objects = Vec::new();
        for placed in &scene.objects {
            let name = if placed.name.is_empty() {
                placed.id.clone()
            } else {
                placed.name.clone()
            };
            if objects.iter().any(|o: &ObjectInstance| o.name == name) {
                return Err(SimError::Scene(format!("two objects are named `{name}`")));
            }
            if placed
                .position
                .iter()
                .chain(&placed.rpy)
                .any(|v| !v.is_finite())
            {
                return Err(SimError::Scene(format!(
                    "object `{name}` has a non-finite pose"
                )));
            }
            let model = assets.object(&placed.id)?;
            let pose = Isometry3::from_parts(
                Translation3::new(placed.position[0], placed.position[1], placed.position[2]),
                euler_to_rotation(placed.rpy[0], placed.rpy[1], placed.rpy[2]),
            );
            let body = physics.bodies.insert(
                RigidBodyBuilder::dynamic()
                    .pose(iso_to_pose(&pose))
                    // Stands in for rolling resistance, which Rapier does not model: without it
                    // round toys (corn, bottles on their side) roll off surfaces forever.
                    .angular_damping(model.entry.angular_damping as Real)
                    .build(),
            );
            let volume: Real = model
                .parts
                .iter()
                .map(|(_, s)| s.mass_properties(1.0).mass())
                .sum();
            let density = model.entry.mass as Real / volume.max(1e-9);
            let colliders = model
                .parts
                .iter()
                .map(|(p, s)| {
                    let c = ColliderBuilder::new(s.clone())
                        .position(*p)
                        .density(density)
                        .friction(model.entry.friction as Real)
                        .restitution(0.0)
                        .collision_groups(InteractionGroups::new(
                            SCENE_GROUP,
                            ROBOT_GROUP | SCENE_GROUP,
                            InteractionTestMode::And,
                        ))
                        .build();
                    physics
                        .colliders
                        .insert_with_parent(c, body, &mut physics.bodies)
                })
                .collect();
            objects.push(ObjectInstance {
                name,
                id: placed.id.clone(),
                body,
                colliders,
            });
        }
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

    /// Control steps taken so far.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// Simulated time (s).
    pub fn time(&self) -> f64 {
        self.steps as f64 / self.settings.control_hz
    }

    /// The settings this world runs with.
    pub fn settings(&self) -> &SimSettings {
        &self.settings
    }

    /// The robot's controller (target pose, joint targets, kinematics); None for a hand.
    pub fn controller(&self) -> Option<&Controller> {
        match &self.body {
            Body::Robot { controller, .. } => Some(controller),
            Body::Hand { .. } => None,
        }
    }

    /// Whether a human hand acts here instead of the robot.
    pub fn is_hand(&self) -> bool {
        matches!(self.body, Body::Hand { .. })
    }

    /// Robot base pose in the world (for a hand, the frame its actions are given in).
    pub fn base_pose(&self) -> &Isometry3<f64> {
        &self.base_pose
    }

    /// Measured end-effector (`ee_gripper_link`, or the hand's pinch point) pose in the robot
    /// base frame.
    pub fn ee_pose(&self) -> Isometry3<f64> {
        self.base_pose.inverse() * self.ee_world_pose()
    }

    /// Measured joint positions: six arm joints, then left and right finger; None for a hand.
    pub fn joint_positions(&self) -> Option<[f64; 8]> {
        match &self.body {
            Body::Robot { robot, .. } => {
                Some(robot.joint_positions(&self.physics.multibody_joints))
            }
            Body::Hand { .. } => None,
        }
    }

    /// The gripper's geometry (the hand's pinch opens as wide).
    pub fn gripper_geometry(&self) -> &GripperGeometry {
        &self.gripper
    }

    /// Gap between the finger pads (m).
    pub fn gripper_gap(&self) -> f64 {
        match &self.body {
            Body::Robot { robot, .. } => {
                let q = robot.joint_positions(&self.physics.multibody_joints);
                self.gripper.gap(q[6], q[7])
            }
            Body::Hand { pinch, .. } => pinch.gap(),
        }
    }

    fn pads(&self) -> [ColliderHandle; 2] {
        match &self.body {
            Body::Robot { robot, .. } => robot.pads,
            Body::Hand { bodies, .. } => bodies.pads,
        }
    }

    /// The hand's drawn parts, posed in the world (empty for the robot).
    pub fn hand_parts(&self) -> Vec<HandPart> {
        match &self.body {
            Body::Robot { .. } => Vec::new(),
            Body::Hand { bodies, pinch, .. } => {
                bodies.visual_parts(&self.physics.bodies, pinch.half_gaps())
            }
        }
    }

    /// The object instances.
    pub fn objects(&self) -> &[ObjectInstance] {
        &self.objects
    }

    fn object(&self, name: &str) -> Result<&ObjectInstance> {
        self.objects
            .iter()
            .find(|o| o.name == name)
            .ok_or_else(|| SimError::UnknownObject {
                id: name.to_string(),
                hint: format!(
                    " (objects in this scene: {})",
                    self.objects
                        .iter()
                        .map(|o| o.name.as_str())
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            })
    }

    /// World pose of an object's frame (bottom centre).
    pub fn object_pose(&self, name: &str) -> Result<Isometry3<f64>> {
        let o = self.object(name)?;
        Ok(pose_to_iso(self.physics.bodies[o.body].position()))
    }

    /// World-frame bounding box of an object's colliders: (mins, maxs).
    pub fn object_aabb(&self, name: &str) -> Result<(Vector3<f64>, Vector3<f64>)> {
        let o = self.object(name)?;
        let body = *self.physics.bodies[o.body].position();
        let mut lo = Vector3::repeat(f64::MAX);
        let mut hi = Vector3::repeat(f64::MIN);
        for c in &o.colliders {
            let col = &self.physics.colliders[*c];
            let pose = body * col.position_wrt_parent().copied().unwrap_or(Pose::IDENTITY);
            let a = col.shape().compute_aabb(&pose);
            let (mn, mx) = (a.mins, a.maxs);
            lo = lo.inf(&Vector3::new(mn.x as f64, mn.y as f64, mn.z as f64));
            hi = hi.sup(&Vector3::new(mx.x as f64, mx.y as f64, mx.z as f64));
        }
        Ok((lo, hi))
    }

    /// Linear speed of an object (m/s).
    pub fn object_speed(&self, name: &str) -> Result<f64> {
        let o = self.object(name)?;
        Ok(self.physics.bodies[o.body].linvel().length() as f64)
    }

    /// Whether the left and right finger pads touch the object.
    pub fn finger_contacts(&self, name: &str) -> Result<[bool; 2]> {
        let o = self.object(name)?;
        let np = &self.physics.narrow_phase;
        let touch = |pad: ColliderHandle| {
            o.colliders.iter().any(|c| {
                np.contact_pair(pad, *c)
                    .is_some_and(|p| p.has_any_active_contact())
            })
        };
        let [a, b] = self.pads();
        Ok([touch(a), touch(b)])
    }

    /// Whether two objects touch.
    pub fn objects_touch(&self, a: &str, b: &str) -> Result<bool> {
        let (a, b) = (self.object(a)?, self.object(b)?);
        let np = &self.physics.narrow_phase;
        Ok(a.colliders.iter().any(|ca| {
            b.colliders.iter().any(|cb| {
                np.contact_pair(*ca, *cb)
                    .is_some_and(|p| p.has_any_active_contact())
            })
        }))
    }

    /// Centre of the finger pads in the end-effector frame (m): where a grasp closes.
    pub fn pad_centre_in_ee(&self) -> Vector3<f64> {
        let robot = match &self.body {
            Body::Robot { robot, .. } => robot,
            Body::Hand { bodies, .. } => return bodies.pad_centre(),
        };
        let ee = robot.ee_world_pose(&self.physics.bodies);
        let mut c = Vector3::zeros();
        for pad in robot.pads {
            let col = &self.physics.colliders[pad];
            let parent = col.parent().map(|h| *self.physics.bodies[h].position());
            let pose = parent.unwrap_or(Pose::IDENTITY)
                * col.position_wrt_parent().copied().unwrap_or(Pose::IDENTITY);
            c += pose_to_iso(&pose).translation.vector;
        }
        ee.inverse_transform_point(&(c / 2.0).into()).coords
    }

    /// Fixture shapes with their world poses, keyed `fixture/...` (for the renderer; the floor,
    /// which no camera sees, is left out).
    pub fn fixture_shapes(&self) -> Vec<(String, SharedShape, Pose)> {
        self.fixtures
            .iter()
            .filter(|(k, _)| k != FLOOR)
            .map(|(k, h)| {
                let c = &self.physics.colliders[*h];
                (k.clone(), c.shared_shape().clone(), *c.position())
            })
            .collect()
    }

    /// World AABBs `[x0, y0, z0, x1, y1, z1]` of the fixture colliders (counter, sink parts,
    /// stove, walls; not the floor): the obstacles a privileged planner steers fingers clear of.
    pub fn fixture_aabbs(&self) -> Vec<[f64; 6]> {
        self.fixtures
            .iter()
            .filter(|(k, _)| k != FLOOR)
            .map(|(_, h)| {
                let c = &self.physics.colliders[*h];
                let a = c.shape().compute_aabb(c.position());
                let (mn, mx) = (a.mins, a.maxs);
                [mn.x, mn.y, mn.z, mx.x, mx.y, mx.z].map(f64::from)
            })
            .collect()
    }

    /// Visual meshes of each robot link: (link name, [(OBJ path, scale, pose in the link)]).
    pub fn robot_visuals(&self) -> Vec<(String, Vec<crate::robot::physics::LinkVisual>)> {
        let Body::Robot { robot, .. } = &self.body else {
            return Vec::new();
        };
        robot
            .link_names
            .iter()
            .cloned()
            .zip(robot.link_visuals.iter().cloned())
            .collect()
    }

    /// World pose of each robot link.
    pub fn robot_link_poses(&self) -> Vec<(String, Isometry3<f64>)> {
        let Body::Robot { robot, .. } = &self.body else {
            return Vec::new();
        };
        robot
            .link_names
            .iter()
            .zip(&robot.link_bodies)
            .map(|(n, b)| (n.clone(), pose_to_iso(self.physics.bodies[*b].position())))
            .collect()
    }

    /// World pose of the end-effector frame (`ee_gripper_link`).
    pub fn ee_world_pose(&self) -> Isometry3<f64> {
        match &self.body {
            Body::Robot { robot, .. } => robot.ee_world_pose(&self.physics.bodies),
            Body::Hand { bodies, .. } => bodies.pinch_pose(&self.physics.bodies),
        }
    }

    /// World position of the end-effector point (`ee_gripper_link`).
    pub fn ee_world_position(&self) -> Vector3<f64> {
        self.ee_world_pose().translation.vector
    }

    /// Poses of every body, in insertion order: the world's full state for determinism checks.
    pub fn body_poses(&self) -> Vec<[f32; 7]> {
        self.physics
            .bodies
            .iter()
            .map(|(_, b)| {
                let p = b.position();
                let (t, r) = (p.translation, p.rotation);
                [t.x, t.y, t.z, r.x, r.y, r.z, r.w]
            })
            .collect()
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

/// Key of the floor fixture.
const FLOOR: &str = "fixture/floor";

fn insert_fixtures(
    assets: &SimAssets,
    settings: &SimSettings,
    colliders: &mut ColliderSet,
) -> Vec<(String, ColliderHandle)> {
    let mut out = Vec::new();
    let fixture = |shape: SharedShape, pose: Pose| {
        ColliderBuilder::new(shape)
            .position(pose)
            .friction(settings.fixture_friction)
            .collision_groups(InteractionGroups::new(
                SCENE_GROUP,
                ROBOT_GROUP | SCENE_GROUP,
                InteractionTestMode::And,
            ))
            .build()
    };
    let f = |x: f64| x as Real;
    // Counter top: 1.2 x 2.4 m, 5 cm thick, well beyond the arm's reach on every side (the far
    // end, out of reach, is a parking area for tests and distractors).
    let counter_half = Vector::new(0.6, 1.2, 0.025);
    out.push((
        "fixture/counter".to_string(),
        colliders.insert(fixture(
            SharedShape::cuboid(counter_half.x, counter_half.y, counter_half.z),
            Pose::from_translation(Vector::new(
                -0.10,
                -0.60,
                f(COUNTER_HEIGHT) - counter_half.z,
            )),
        )),
    ));
    // Sink basin: SimplerEnv's 82 convex parts.
    let sink_pose = Pose::from_translation(Vector::new(
        f(SINK_POSITION[0]),
        f(SINK_POSITION[1]),
        f(SINK_POSITION[2]),
    ));
    for (k, (p, s)) in assets.sink.iter().enumerate() {
        out.push((
            format!("fixture/sink/{k}"),
            colliders.insert(fixture(s.clone(), sink_pose * *p)),
        ));
    }
    // Stove plate with its burners.
    let sp = Vector::new(
        f(STOVE_POSITION[0]),
        f(STOVE_POSITION[1]),
        f(STOVE_POSITION[2]),
    );
    out.push((
        "fixture/stove".to_string(),
        colliders.insert(fixture(
            SharedShape::cuboid(
                f(STOVE_SIZE[0] / 2.0),
                f(STOVE_SIZE[1] / 2.0),
                f(STOVE_SIZE[2] / 2.0),
            ),
            Pose::from_translation(sp + Vector::new(0.0, 0.0, f(STOVE_SIZE[2] / 2.0))),
        )),
    ));
    // The kitchen floor, 0.88 m below the counter top: a toy that rolls off the counter lands
    // there, a failed trial rather than a body lost from the scene. Physics only: it lies under
    // the counter, outside the cameras' views, and the renderer does not draw it.
    out.push((
        FLOOR.to_string(),
        colliders.insert(fixture(
            SharedShape::cuboid(5.0, 5.0, 0.05),
            Pose::from_translation(Vector::new(0.0, 0.0, -0.05)),
        )),
    ));
    // Back wall.
    out.push((
        "fixture/wall".to_string(),
        colliders.insert(fixture(
            SharedShape::cuboid(0.01, 1.2, 0.3),
            Pose::from_translation(Vector::new(
                f(BACK_WALL_X) - 0.01,
                -0.60,
                f(COUNTER_HEIGHT) + 0.3,
            )),
        )),
    ));
    out
}
