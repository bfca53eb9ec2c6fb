//! What a task author sees: the contact sheet shows every row's toys, `render --suite` draws a
//! task being written, and every shipped task's distractors are in the sink camera's view.

mod common;

use std::path::{Path, PathBuf};

use sinkbench_bench::render_cmd::{self, RenderArgs};
use sinkbench_bench::tasks_cmd::preview_tiles;
use sinkbench_sim::render::Backend;

fn tasks_dir() -> PathBuf {
    sinkbench_tasks::default_dir()
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("sinkbench-authoring-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Pixels object `name` covers when drawn alone: zero when the renderer never drew it (as
/// from the second row on, when the sheet's renderer knew only the first task's toys).
fn pixels(tile: &sinkbench_bench::tasks_cmd::PreviewTile, name: &str) -> u32 {
    let id = tile
        .objects
        .iter()
        .find(|(_, n)| n == name)
        .map(|(id, _)| *id)
        .unwrap_or_else(|| panic!("{}: no object {name}", tile.task));
    *tile.frame.unoccluded.get(&id).unwrap_or(&0)
}

#[test]
fn every_row_of_a_preview_shows_its_own_toys() {
    let suite = tasks_dir().join("compositional.yaml");
    let assets = common::assets();
    let tasks = sinkbench_tasks::load_tasks(&suite, assets).unwrap();
    let tiles = preview_tiles(&suite, 2, 0).unwrap();
    assert_eq!(tiles.len(), tasks.len() * 2);
    for (i, tile) in tiles.iter().enumerate() {
        let task = &tasks[i / 2];
        assert_eq!(tile.task, task.id, "tiles come row by row");
        for o in &task.objects {
            assert!(
                pixels(tile, &o.name) > 20,
                "row {} ({}), trial {}: `{}` is not drawn",
                i / 2,
                task.id,
                tile.trial,
                o.name
            );
        }
    }
}

#[test]
fn distractors_of_every_shipped_task_are_in_view() {
    // Visible fraction = pixels seen over pixels it covers when drawn alone. A toy behind the
    // sink's wall shows a tenth of itself; every distractor here shows at least 30% in the
    // first frame (another toy in front of it, or the arm, may hide the rest).
    let tiles = preview_tiles(&tasks_dir(), 2, 0).unwrap();
    let assets = common::assets();
    let tasks = sinkbench_tasks::load_tasks(&tasks_dir(), assets).unwrap();
    let mut seen = 0;
    for tile in &tiles {
        let task = tasks.iter().find(|t| t.id == tile.task).unwrap();
        let distractors: Vec<&(u32, String)> = tile
            .objects
            .iter()
            .filter(|(_, n)| !task.objects.iter().any(|o| &o.name == n))
            .collect();
        assert!(
            !distractors.is_empty(),
            "{} trial {}: no distractors",
            tile.task,
            tile.trial
        );
        for (id, name) in distractors {
            let visible = tile.frame.segmentation.iter().filter(|s| *s == id).count() as f64;
            let alone = *tile.frame.unoccluded.get(id).unwrap_or(&0) as f64;
            assert!(
                alone > 0.0 && visible / alone >= 0.3,
                "{} trial {}: `{name}` shows {visible} of {alone} pixels",
                tile.task,
                tile.trial
            );
            seen += 1;
        }
    }
    assert!(seen >= tiles.len(), "every tile has a distractor");
}

#[test]
fn render_draws_a_task_from_a_suite_being_written() {
    let dir = tmp("render");
    let suite = dir.join("draft.yaml");
    std::fs::write(
        &suite,
        "suite: draft\ndefaults: { axis: compositional, split: unseen }\ntasks:\n  - id: draft_salt_on_plate\n    version: 1\n    instruction: put the salt on the plate\n    objects:\n      salt: { id: salt, role: source, at: sink_front }\n      plate: { id: plate, role: target, at: sink }\n    scoring: pick_and_place\n",
    )
    .unwrap();
    let out = dir.join("frame.png");
    let args = |suite: Option<PathBuf>| RenderArgs {
        task: "draft_salt_on_plate".into(),
        suite,
        seed: 0,
        trial: 0,
        out: out.clone(),
        backend: Backend::Auto,
        visual_matching: false,
        no_shadows: false,
    };
    // Without --suite the draft is unknown; with it, it is drawn.
    let e = render_cmd::run(&args(None)).unwrap_err().to_string();
    assert!(e.contains("no task `draft_salt_on_plate`"), "{e}");
    render_cmd::run(&args(Some(suite))).unwrap();
    let truth: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("frame-truth.json")).unwrap())
            .unwrap();
    assert_eq!(truth["task"], "draft_salt_on_plate");
    let names: Vec<&str> = truth["objects"]
        .as_array()
        .unwrap()
        .iter()
        .map(|o| o["name"].as_str().unwrap())
        .collect();
    assert!(
        names.contains(&"salt") && names.contains(&"plate"),
        "{names:?}"
    );
    assert!(image::open(Path::new(&out)).is_ok());
    std::fs::remove_dir_all(&dir).unwrap();
}
