//! Scene descriptions: what a task sampler hands the simulator, with no Rapier in sight.
//!
//! A [`SceneSpec`] lists catalog objects at poses in the world frame, plus the robot's start
//! configuration. The Toy Sink fixtures (counter, sink basin, stove, back wall) and the robot
//! base are always present at the layout of SimplerEnv's Bridge sink scene.

use serde::{Deserialize, Serialize};

/// Robot base position in the world (SimplerEnv `widowx_sink_camera_setup`: init xy
/// [0.127, 0.06], height 0.85).
pub const ROBOT_BASE_POSITION: [f64; 3] = [0.127, 0.06, 0.85];
/// Robot base yaw in the world: quaternion wxyz [0, 0, 0, 1] is a half turn about z, so the
/// robot faces the world's -x.
pub const ROBOT_BASE_YAW: f64 = std::f64::consts::PI;
/// The robot base's pose in the world, from [`ROBOT_BASE_POSITION`] and [`ROBOT_BASE_YAW`].
pub fn robot_base_pose() -> nalgebra::Isometry3<f64> {
    let [x, y, z] = ROBOT_BASE_POSITION;
    nalgebra::Isometry3::from_parts(
        nalgebra::Translation3::new(x, y, z),
        nalgebra::UnitQuaternion::from_axis_angle(&nalgebra::Vector3::z_axis(), ROBOT_BASE_YAW),
    )
}

/// Initial joint configuration of the Bridge sink setup (6 arm joints, 2 fingers).
pub const SINK_INIT_QPOS: [f64; 8] = [
    -0.2600599,
    -0.12875618,
    0.04461369,
    -0.00652761,
    1.7033415,
    -0.26983038,
    0.037,
    0.037,
];
/// Height of the counter top the sink stands on (SimplerEnv's sink pose z = 0.88).
pub const COUNTER_HEIGHT: f64 = 0.88;
/// Sink model pose in the world (SimplerEnv `PutEggplantInBasketScene`: [-0.16, 0.13, 0.88]).
pub const SINK_POSITION: [f64; 3] = [-0.16, 0.13, 0.88];
/// Sink outer size (m), from its model's bounding box.
pub const SINK_SIZE: [f64; 3] = [0.269, 0.393, 0.115];
/// Centre of the sink's main basin in the world (ray-cast from the sink model: its floor is
/// flat at 0.040-0.043 m above the model's base over sink-frame x -0.05..0.09, y 0..0.14).
pub const SINK_BASIN_CENTER: [f64; 2] = [-0.14, 0.20];
/// Half extents of the basin floor (m).
pub const SINK_BASIN_HALF: [f64; 2] = [0.07, 0.07];
/// World height of the basin floor.
pub const SINK_BASIN_FLOOR: f64 = 0.88 + 0.042;
/// World height of the sink's rim (0.093-0.116 m above its base).
pub const SINK_RIM: f64 = 0.88 + 0.10;
/// Centre of the stove's burner plate in the world, on the robot's left of the sink.
pub const STOVE_POSITION: [f64; 3] = [-0.22, -0.33, 0.88];
/// Stove plate size (m).
pub const STOVE_SIZE: [f64; 3] = [0.24, 0.20, 0.02];
/// The back wall's inner face, world x.
pub const BACK_WALL_X: f64 = -0.48;

/// One object instance placed in a scene.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlacedObject {
    /// Instance name, unique within the scene (the catalog id if omitted).
    #[serde(default)]
    pub name: String,
    /// Catalog id.
    pub id: String,
    /// World position of the object's bottom centre (m).
    pub position: [f64; 3],
    /// Roll, pitch, yaw (rad), R = Rz·Ry·Rx.
    #[serde(default)]
    pub rpy: [f64; 3],
}

impl PlacedObject {
    /// An object resting on the counter at world (x, y) with the given yaw.
    pub fn on_counter(id: &str, x: f64, y: f64, yaw: f64) -> Self {
        Self {
            name: id.to_string(),
            id: id.to_string(),
            position: [x, y, COUNTER_HEIGHT],
            rpy: [0.0, 0.0, yaw],
        }
    }

    /// Sets the instance name.
    pub fn named(mut self, name: &str) -> Self {
        self.name = name.to_string();
        self
    }
}

/// A scene: objects and the robot's start configuration.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneSpec {
    /// Objects to place.
    #[serde(default)]
    pub objects: Vec<PlacedObject>,
    /// Robot start configuration (6 arm joints, 2 fingers).
    #[serde(default = "default_qpos")]
    pub robot_qpos: [f64; 8],
    /// Who acts: the robot (default) or a human hand, which starts where the robot's gripper
    /// would be at `robot_qpos`.
    #[serde(default)]
    pub embodiment: crate::hand::Embodiment,
}

fn default_qpos() -> [f64; 8] {
    SINK_INIT_QPOS
}

impl Default for SceneSpec {
    fn default() -> Self {
        Self {
            objects: Vec::new(),
            robot_qpos: SINK_INIT_QPOS,
            embodiment: crate::hand::Embodiment::Robot,
        }
    }
}

impl SceneSpec {
    /// A scene with these objects and the Bridge sink start pose.
    pub fn with_objects(objects: Vec<PlacedObject>) -> Self {
        Self {
            objects,
            ..Self::default()
        }
    }
}
