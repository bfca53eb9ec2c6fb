//! Loaded, checked assets shared by every world: the robot description, the object catalog with
//! its built collision shapes, and the Toy Sink fixture shapes.
//!
//! Loading parses files and builds convex hulls once; a `SimAssets` is then shared (it is
//! `Send + Sync`) by all the trials that run in parallel.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use rapier3d::prelude::*;

use crate::catalog::{Catalog, ObjectEntry};
use crate::error::Result;
use crate::robot::{Kinematics, RobotDescription};
use crate::shapes::{build_parts, load_obj_hulls, normalise_bottom_centre};

/// Path of the WidowX URDF under the assets folder.
pub const ROBOT_URDF: &str = "widowx250s/wx250s.urdf";
/// Path of the sink collision mesh under the assets folder.
pub const SINK_MESH: &str = "simpler_bridge/models/sink/collision.obj";

/// A catalog object with its collision shape built.
#[derive(Clone, Debug)]
pub struct ObjectModel {
    /// The catalog entry.
    pub entry: ObjectEntry,
    /// Convex parts in the normalised object frame (origin at the bottom centre).
    pub parts: Vec<(Pose, SharedShape)>,
    /// Shift applied to the spec's frame to normalise it (add to rotated spec-frame points).
    pub frame_shift: Vector,
    /// Rotation from the spec's frame to the object frame: the tilt at which the toy comes to
    /// rest on a flat surface (identity for toys that rest as written).
    pub rest: Rotation,
    /// Height of the object's bounding box (m).
    pub height: f64,
}

/// A top-down grasp in the object frame.
#[derive(Clone, Copy, Debug)]
pub struct Grasp {
    /// Where the fingers close, in the normalised object frame (m).
    pub point: nalgebra::Vector3<f64>,
    /// Yaw of the closing direction about the object's z (0 = along the object's y).
    pub yaw: f64,
    /// Object width between the pads (m).
    pub width: f64,
    /// Rotation from the shape spec's frame to the object frame (see [`ObjectModel::rest`]).
    pub rest: nalgebra::UnitQuaternion<f64>,
    /// The angle by which the grasp may turn about the shape's z axis and stay the same grasp
    /// (its symmetry): any angle for a ring (reported as 15 degrees, the step worth trying),
    /// 90 degrees for a square block (45 for a small one); None otherwise.
    pub turn_step: Option<f64>,
}

/// Widest diagonal of a square block that the open fingers (52 mm apart) close over from its
/// corners (m).
const DIAGONAL_FIT: f64 = 0.046;

/// The symmetry step of a catalog shape about its z axis (see [`Grasp::turn_step`]).
fn turn_step(shape: &crate::catalog::ShapeSpec) -> Option<f64> {
    use crate::catalog::ShapeSpec;
    let any = std::f64::consts::PI / 12.0;
    match shape {
        // Bottles and cans turn only the wrist: measured no better on the suites, so left
        // to the catalog's grasp.
        ShapeSpec::Ring { .. } => Some(any),
        // A square block: every quarter turn, and every eighth where its diagonal still fits
        // between the open fingers with a margin (a corner grasp squares itself on closing).
        ShapeSpec::Box { size } if (size[0] - size[1]).abs() < 0.002 => {
            if size[0] * std::f64::consts::SQRT_2 < DIAGONAL_FIT {
                Some(std::f64::consts::FRAC_PI_4)
            } else {
                Some(std::f64::consts::FRAC_PI_2)
            }
        }
        _ => None,
    }
}

impl ObjectModel {
    /// The grasp hint in the normalised object frame, for objects that fit the gripper.
    pub fn grasp(&self) -> Option<Grasp> {
        let rest = crate::math::pose_to_iso(&Pose::from_rotation(self.rest)).rotation;
        self.entry.grasp.as_ref().map(|g| {
            let p = rest * nalgebra::Vector3::new(g.point[0], g.point[1], g.point[2]);
            Grasp {
                point: p + nalgebra::Vector3::new(
                    self.frame_shift.x as f64,
                    self.frame_shift.y as f64,
                    self.frame_shift.z as f64,
                ),
                yaw: g.yaw,
                width: g.width,
                rest,
                turn_step: turn_step(&self.entry.shape),
            }
        })
    }
}

/// Everything loaded from the assets folder.
#[derive(Clone, Debug)]
pub struct SimAssets {
    /// The assets folder.
    pub dir: PathBuf,
    /// The robot description.
    pub robot: RobotDescription,
    /// Its kinematics.
    pub kinematics: Kinematics,
    /// The object catalog.
    pub catalog: Catalog,
    /// Built object models by id.
    pub objects: BTreeMap<String, ObjectModel>,
    /// Sink hulls in the sink model's frame.
    pub sink: Vec<(Pose, SharedShape)>,
}

impl SimAssets {
    /// The assets folder of this checkout: `$SINKBENCH_ASSETS`, else `assets/` at the workspace
    /// root.
    pub fn default_dir() -> PathBuf {
        std::env::var_os("SINKBENCH_ASSETS")
            .map(PathBuf::from)
            .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets"))
    }

    /// Loads the default assets folder.
    pub fn load_default() -> Result<Self> {
        Self::load(&Self::default_dir())
    }

    /// Loads and checks everything under `dir`.
    pub fn load(dir: &Path) -> Result<Self> {
        let robot = RobotDescription::load(&dir.join(ROBOT_URDF))?;
        let kinematics = Kinematics::new(&robot);
        let catalog = Catalog::load_default(dir)?;
        let mut objects = BTreeMap::new();
        for entry in catalog.iter() {
            let mut parts = build_parts(&entry.shape, dir, &catalog.path)?;
            let first = normalise_bottom_centre(&mut parts);
            let rest = resting_tilt(&parts, entry.mass);
            for (p, _) in parts.iter_mut() {
                *p = Pose::from_rotation(rest) * *p;
            }
            // A spec-frame point x lands at rest * (x + first) + second.
            let frame_shift = rest * first + normalise_bottom_centre(&mut parts);
            let (lo, hi) = crate::shapes::parts_aabb(&parts);
            objects.insert(
                entry.id.clone(),
                ObjectModel {
                    entry: entry.clone(),
                    parts,
                    frame_shift,
                    rest,
                    height: (hi.z - lo.z) as f64,
                },
            );
        }
        let sink_path = dir.join(SINK_MESH);
        let sink = load_obj_hulls(&sink_path, 1.0, &sink_path)?;
        Ok(Self {
            dir: dir.to_path_buf(),
            robot,
            kinematics,
            catalog,
            objects,
            sink,
        })
    }

    /// The built model of object `id`.
    pub fn object(&self, id: &str) -> Result<&ObjectModel> {
        let entry = self.catalog.get(id)?;
        Ok(&self.objects[&entry.id])
    }
}

/// The tilt at which a toy comes to rest when set down on a flat surface as written: dropped
/// 1 mm onto a plane in a world of its own for 1.5 s. Round toys (the eggplant) roll off the
/// pose their mesh was authored in; starting them in their resting tilt keeps sampled layouts
/// still. Yaw is removed: only the tilt is kept.
fn resting_tilt(parts: &[(Pose, SharedShape)], mass: f64) -> Rotation {
    let mut w = PhysicsWorld {
        gravity: Vector::new(0.0, 0.0, -9.81),
        ..Default::default()
    };
    w.integration_parameters.dt = 1.0 / 500.0;
    w.colliders.insert(
        ColliderBuilder::cuboid(1.0, 1.0, 0.05)
            .translation(Vector::new(0.0, 0.0, -0.05))
            .friction(0.5)
            .build(),
    );
    let body = w.bodies.insert(
        RigidBodyBuilder::dynamic()
            .translation(Vector::new(0.0, 0.0, 0.001))
            .angular_damping(0.3)
            .build(),
    );
    let volume: Real = parts
        .iter()
        .map(|(_, s)| s.mass_properties(1.0).mass())
        .sum();
    for (p, s) in parts {
        let c = ColliderBuilder::new(s.clone())
            .position(*p)
            .density(mass as Real / volume.max(1e-9))
            .friction(0.5)
            .build();
        w.colliders.insert_with_parent(c, body, &mut w.bodies);
    }
    for _ in 0..750 {
        w.step();
    }
    let r = w.bodies[body].position().rotation;
    let (_, _, yaw) = crate::math::pose_to_iso(&Pose::from_rotation(r))
        .rotation
        .euler_angles();
    let tilt = Rotation::from_axis_angle(Vector::Z, -yaw as Real) * r;
    // Toys that stay as written keep the identity exactly.
    if tilt.angle_between(Rotation::IDENTITY) < 2f32.to_radians() {
        Rotation::IDENTITY
    } else {
        tilt.normalize()
    }
}
