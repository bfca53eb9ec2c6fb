//! The Toy Sink's fixed colliders: the counter, SimplerEnv's sink basin, the stove, the back
//! wall and the floor below the counter, each keyed `fixture/...` for the renderer.

use rapier3d::prelude::*;

use crate::assets::SimAssets;
use crate::robot::physics::{ROBOT_GROUP, SCENE_GROUP};
use crate::scene::*;
use crate::settings::SimSettings;

/// Key of the floor fixture.
pub(super) const FLOOR: &str = "fixture/floor";

/// Inserts the Toy Sink's fixed colliders, each with its key.
pub(super) fn insert(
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
