//! Helpers shared by the integration tests: loading assets once, and the standard pick scene.

#![allow(dead_code)]

use std::sync::OnceLock;

use sinkbench_sim::scene::COUNTER_HEIGHT;
use sinkbench_sim::*;

/// Assets, loaded once per test binary.
pub fn assets() -> &'static SimAssets {
    static ASSETS: OnceLock<SimAssets> = OnceLock::new();
    ASSETS.get_or_init(|| SimAssets::load_default().expect("the repository's assets load"))
}

/// Where the test picks from: in front of the robot, clear of the sink (world frame).
pub const PICK_XY: [f64; 2] = [0.0, -0.13];
/// Where the plate stands.
pub const PLATE_XY: [f64; 2] = [-0.04, -0.22];

/// A scene with `id` at the pick spot (yawed) and the plate.
pub fn pick_scene(id: &str, yaw: f64) -> SceneSpec {
    SceneSpec::with_objects(vec![
        PlacedObject::on_counter(id, PICK_XY[0], PICK_XY[1], yaw),
        PlacedObject::on_counter("plate", PLATE_XY[0], PLATE_XY[1], 0.0),
    ])
}

/// Counter height, for readability.
pub const COUNTER: f64 = COUNTER_HEIGHT;
