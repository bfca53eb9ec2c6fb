//! Malformed task files give errors that name the file, line, column and field, with a hint.
//! Each message is an insta snapshot (tests/snapshots/), so any change to it is reviewed.

mod common;

use std::path::{Path, PathBuf};

use common::assets;
use sinkbench_tasks::{load_tasks, sample_episode, TaskError};

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../tests/fixtures/tasks")
        .join(name)
}

/// The error for a fixture, with the checkout's path made relative.
fn error_of(name: &str) -> String {
    let err = match load_tasks(&fixture(name), assets()) {
        Err(e) => e,
        Ok(tasks) => match tasks
            .iter()
            .find_map(|t| sample_episode(t, assets(), 0, 0).err())
        {
            Some(e) => e,
            None => panic!("{name} loaded and sampled without error"),
        },
    };
    let dir = fixture("");
    let dir = dir.to_string_lossy();
    err.to_string()
        .replace(dir.trim_end_matches('/'), "tests/fixtures/tasks")
}

macro_rules! snapshot_error {
    ($test:ident, $file:literal) => {
        #[test]
        fn $test() {
            insta::assert_snapshot!(stringify!($test), error_of($file));
        }
    };
}

snapshot_error!(bad_yaml_names_line_and_column, "bad_yaml.yaml");
snapshot_error!(
    unknown_field_suggests_the_right_one,
    "bad_unknown_field.yaml"
);
snapshot_error!(
    unknown_object_suggests_a_catalog_id,
    "bad_unknown_object.yaml"
);
snapshot_error!(unknown_region_suggests_a_region, "bad_unknown_region.yaml");
snapshot_error!(empty_rectangle_is_rejected, "bad_empty_rect.yaml");
snapshot_error!(
    impossible_placement_names_the_constraint,
    "bad_impossible_placement.yaml"
);
snapshot_error!(
    unknown_predicate_lists_the_predicates,
    "bad_unknown_predicate.yaml"
);
snapshot_error!(
    unknown_template_suggests_a_template,
    "bad_unknown_template.yaml"
);
snapshot_error!(credits_must_rise_to_one, "bad_credit_order.yaml");
snapshot_error!(predicate_on_unknown_object, "bad_predicate_object.yaml");
snapshot_error!(missing_axis_says_where_to_add_it, "bad_missing_axis.yaml");
snapshot_error!(misspelt_axis_value_suggests_the_axis, "bad_axis_value.yaml");
snapshot_error!(standing_on_an_unknown_object, "bad_on_unknown.yaml");
snapshot_error!(missing_include_is_named, "bad_include.yaml");
snapshot_error!(template_without_its_roles, "bad_template_roles.yaml");

#[test]
fn errors_are_typed_and_located() {
    let e = load_tasks(&fixture("bad_unknown_field.yaml"), assets()).unwrap_err();
    match e {
        TaskError::Parse { at, .. } => {
            assert_eq!(at.line, Some(7), "the misspelt field is on line 7");
            assert!(at.path.ends_with("bad_unknown_field.yaml"));
        }
        other => panic!("expected a parse error, got {other:?}"),
    }
}

#[test]
fn includes_and_defaults_apply() {
    let tasks = load_tasks(&fixture("ok_include.yaml"), assets()).unwrap();
    let ids: Vec<&str> = tasks.iter().map(|t| t.id.as_str()).collect();
    assert_eq!(
        ids,
        [
            "fixture_cube_on_plate",
            "fixture_pick_cube",
            "fixture_pick_cube_polygon"
        ],
        "included tasks come first"
    );
    // The included file's own defaults hold for its task; the including file's override its own.
    assert_eq!(tasks[0].axis.as_str(), "compositional");
    assert_eq!(tasks[0].max_steps, 40);
    assert_eq!(tasks[0].version, 3);
    assert_eq!(tasks[1].axis.as_str(), "new_object");
    assert_eq!(
        tasks[1].max_steps, 40,
        "max_steps flows from the included defaults"
    );
    assert_eq!(tasks[1].yaw_range_deg(), [-45.0, 45.0]);
}

trait YawDeg {
    fn yaw_range_deg(&self) -> [f64; 2];
}

impl YawDeg for sinkbench_tasks::Task {
    fn yaw_range_deg(&self) -> [f64; 2] {
        let y = self.objects[0].yaw;
        [y[0].to_degrees().round(), y[1].to_degrees().round()]
    }
}

#[test]
fn polygon_placements_stay_inside_their_polygon() {
    let tasks = load_tasks(&fixture("ok_include.yaml"), assets()).unwrap();
    let t = tasks
        .iter()
        .find(|t| t.id == "fixture_pick_cube_polygon")
        .unwrap();
    let tri = sinkbench_tasks::regions::Region {
        name: "tri",
        polygon: vec![[-0.02, -0.20], [0.10, -0.20], [0.04, -0.10]],
        surface: 0.88,
    };
    for trial in 0..10 {
        let ep = sample_episode(t, assets(), 0, trial).unwrap();
        let p = ep.scene.objects[0].position;
        assert!(
            tri.contains([p[0], p[1]]),
            "trial {trial} at {p:?} is outside the triangle"
        );
    }
}
snapshot_error!(clockwise_polygon_is_rejected, "bad_polygon.yaml");
snapshot_error!(unknown_camera_lists_the_cameras, "bad_camera.yaml");

snapshot_error!(
    texture_outside_assets_is_refused,
    "bad_texture_outside.yaml"
);
snapshot_error!(missing_texture_fails_at_load, "bad_texture_missing.yaml");
snapshot_error!(
    texture_that_is_no_image_fails_at_load,
    "bad_texture_not_image.yaml"
);
snapshot_error!(duplicate_id_in_one_file_names_both, "bad_duplicate_id.yaml");
snapshot_error!(nan_colour_is_located, "bad_nan_colour.yaml");
snapshot_error!(infinite_light_is_located, "bad_light_range.yaml");
snapshot_error!(nan_lift_height_is_located, "bad_lift_height.yaml");
snapshot_error!(
    distractor_the_instruction_names,
    "bad_distractor_named.yaml"
);
snapshot_error!(backwards_distractor_count, "bad_distractor_count.yaml");
snapshot_error!(misspelt_distractor_keyword, "bad_distractor_keyword.yaml");
snapshot_error!(camera_jitter_out_of_range, "bad_camera_jitter.yaml");

#[test]
fn ids_are_unique_across_loaded_suites() {
    // One folder of two files, and the same two files named one by one: both places named.
    let dir = fixture("dup_across");
    let paths = [
        vec![dir.clone()],
        vec![dir.join("a.yaml"), dir.join("b.yaml")],
    ];
    for p in paths {
        let e = sinkbench_tasks::load_task_sets(&p, assets()).unwrap_err();
        match &e {
            TaskError::Invalid {
                at,
                task,
                field,
                message,
                ..
            } => {
                assert_eq!(task, "shared_id");
                assert_eq!(field, "id");
                assert!(at.path.ends_with("b.yaml"), "{e}");
                assert_eq!(at.line, Some(11), "{e}");
                assert!(message.contains("a.yaml:4"), "{e}");
            }
            other => panic!("expected an Invalid error, got {other:?}"),
        }
    }
    // A file named twice is one suite, not a clash.
    let a = dir.join("a.yaml");
    let tasks = sinkbench_tasks::load_task_sets(&[a.clone(), a], assets()).unwrap();
    assert_eq!(tasks.len(), 1);
}

#[test]
fn a_symlink_out_of_assets_is_refused() {
    // A link inside assets/ that points outside it is refused like a `..` path.
    let dir = std::env::temp_dir().join(format!("sinkbench-symlink-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let assets_dir = dir.join("assets");
    std::fs::create_dir_all(assets_dir.join("textures")).unwrap();
    let outside = dir.join("secret.png");
    image::RgbImage::new(2, 2).save(&outside).unwrap();
    std::os::unix::fs::symlink(&outside, assets_dir.join("textures/link.png")).unwrap();
    let e = sinkbench_sim::asset_path::resolve_image(&assets_dir, "textures/link.png").unwrap_err();
    assert!(
        matches!(e, sinkbench_sim::asset_path::AssetPathError::Outside { .. }),
        "{e}"
    );
    // The same image inside the folder is fine.
    image::RgbImage::new(2, 2)
        .save(assets_dir.join("textures/real.png"))
        .unwrap();
    assert!(sinkbench_sim::asset_path::resolve_image(&assets_dir, "textures/real.png").is_ok());
    std::fs::remove_dir_all(&dir).unwrap();
}
