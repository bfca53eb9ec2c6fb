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
    /// Shift applied to the spec's frame to normalise it (add to spec-frame points).
    pub frame_shift: Vector,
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
}

impl ObjectModel {
    /// The grasp hint in the normalised object frame, for objects that fit the gripper.
    pub fn grasp(&self) -> Option<Grasp> {
        self.entry.grasp.as_ref().map(|g| Grasp {
            point: nalgebra::Vector3::new(
                g.point[0] + self.frame_shift.x as f64,
                g.point[1] + self.frame_shift.y as f64,
                g.point[2] + self.frame_shift.z as f64,
            ),
            yaw: g.yaw,
            width: g.width,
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
            let frame_shift = normalise_bottom_centre(&mut parts);
            let (lo, hi) = crate::shapes::parts_aabb(&parts);
            objects.insert(
                entry.id.clone(),
                ObjectModel {
                    entry: entry.clone(),
                    parts,
                    frame_shift,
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
