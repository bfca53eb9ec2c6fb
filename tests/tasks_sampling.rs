//! Placement sampling is deterministic, independent of thread count, and spreads over regions.

mod common;

use common::assets;
use rayon::prelude::*;
use sinkbench_tasks::regions::region;
use sinkbench_tasks::{load_tasks, sample_episode, trial_seed, Task};

fn shipped() -> Vec<Task> {
    load_tasks(&sinkbench_tasks::default_dir(), assets()).expect("shipped suites load")
}

fn task(id: &str) -> Task {
    shipped()
        .into_iter()
        .find(|t| t.id == id)
        .unwrap_or_else(|| panic!("no task {id}"))
}

#[test]
fn trial_seeds_are_stable_and_distinct() {
    // The hash is fixed by its definition: this value must never change, or every published
    // layout changes with it.
    assert_eq!(
        trial_seed(0, "put_bottle_on_plate", 1, 0),
        trial_seed(0, "put_bottle_on_plate", 1, 0)
    );
    let seeds = [
        trial_seed(0, "put_bottle_on_plate", 1, 0),
        trial_seed(0, "put_bottle_on_plate", 1, 1),
        trial_seed(0, "put_bottle_on_plate", 2, 0),
        trial_seed(1, "put_bottle_on_plate", 1, 0),
        trial_seed(0, "put_potato_on_plate", 1, 0),
    ];
    for i in 0..seeds.len() {
        for j in i + 1..seeds.len() {
            assert_ne!(seeds[i], seeds[j], "seeds {i} and {j} collide");
        }
    }
    insta::assert_snapshot!(
        "trial_seed_value",
        format!("{:016x}", trial_seed(0, "put_bottle_on_plate", 1, 0))
    );
}

#[test]
fn same_seed_same_layout_on_any_thread_count() {
    let t = task("put_carrot_on_plate_new_scene");
    let serial: Vec<_> = (0..10)
        .map(|i| sample_episode(&t, assets(), 7, i).unwrap())
        .collect();
    for threads in [1, 2, 4] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let par: Vec<_> = pool.install(|| {
            (0..10)
                .into_par_iter()
                .map(|i| sample_episode(&t, assets(), 7, i).unwrap())
                .collect()
        });
        for (a, b) in serial.iter().zip(&par) {
            assert_eq!(a.scene, b.scene, "layout differs with {threads} threads");
            assert_eq!(a.appearance, b.appearance);
        }
    }
    let other = sample_episode(&t, assets(), 8, 0).unwrap();
    assert_ne!(
        other.scene, serial[0].scene,
        "a different run seed gives a different layout"
    );
}

#[test]
fn ten_trials_spread_over_the_source_region() {
    let t = task("stack_green_block_on_yellow_block");
    // The 3 cm block starts in the sink's front compartment, wholly inside it: its centre keeps
    // half its (yawed) footprint, at most 42 mm across, from the edges.
    let r = region("sink_front").unwrap();
    let diameter = 0.03 * std::f64::consts::SQRT_2;
    let (lo, hi) = r.bounds();
    let pos: Vec<[f64; 2]> = (0..10)
        .map(|i| {
            let ep = sample_episode(&t, assets(), 0, i).unwrap();
            let o = ep
                .scene
                .objects
                .iter()
                .find(|o| o.name == "green_block")
                .unwrap();
            [o.position[0], o.position[1]]
        })
        .collect();
    for (i, p) in pos.iter().enumerate() {
        assert!(
            r.contains(*p),
            "trial {i} starts outside counter_near: {p:?}"
        );
        for q in &pos[i + 1..] {
            assert!(
                (p[0] - q[0]).abs() + (p[1] - q[1]).abs() > 1e-6,
                "two trials start at {p:?}"
            );
        }
    }
    for axis in 0..2 {
        let min = pos.iter().map(|p| p[axis]).fold(f64::MAX, f64::min);
        let max = pos.iter().map(|p| p[axis]).fold(f64::MIN, f64::max);
        // Of the range the centre can take with the whole block inside.
        let cover = (max - min) / (hi[axis] - lo[axis] - diameter);
        assert!(
            cover > 0.5,
            "10 trials cover only {:.0}% of the centre's range along axis {axis}",
            cover * 100.0
        );
    }
}

#[test]
fn new_scene_trials_vary_distractors_colours_and_light() {
    let t = task("put_carrot_on_plate_new_scene");
    let eps: Vec<_> = (0..10)
        .map(|i| sample_episode(&t, assets(), 0, i).unwrap())
        .collect();
    let n_objects: Vec<usize> = eps.iter().map(|e| e.scene.objects.len()).collect();
    assert!(
        n_objects.iter().all(|n| *n >= 3),
        "a distractor or more beside carrot and plate (the plate fills the basin): {n_objects:?}"
    );
    let distinct = |f: &dyn Fn(&sinkbench_tasks::Episode) -> String| {
        let mut v: Vec<String> = eps.iter().map(f).collect();
        v.sort();
        v.dedup();
        v.len()
    };
    assert!(distinct(&|e| format!("{:?}", e.appearance.counter_colour)) > 1);
    assert!(distinct(&|e| format!("{:.3}", e.appearance.light_intensity)) > 5);
    assert!(
        distinct(&|e| e
            .scene
            .objects
            .iter()
            .map(|o| o.id.clone())
            .collect::<Vec<_>>()
            .join(","))
            > 2
    );
}

#[test]
fn a_task_names_its_scene_textures_by_file_and_a_missing_one_is_a_located_error() {
    let dir = std::env::temp_dir().join(format!("sinkbench-textures-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let task = |texture: &str| {
        format!(
            r#"suite: textures
defaults: {{ axis: new_scene, split: unseen }}
tasks:
  - id: pick_on_a_tablecloth
    version: 1
    instruction: pick up the green block
    scene:
      counter_textures: [{texture}]
    objects:
      block: {{ id: green_cube, role: source, at: sink }}
    scoring: pick
"#
        )
    };
    let good = dir.join("good.yaml");
    std::fs::write(
        &good,
        task("simpler_bridge/models/table_cloth_generated_shorter/Image_0.001.jpg"),
    )
    .unwrap();
    let tasks = load_tasks(&good, assets()).unwrap();
    let ep = sample_episode(&tasks[0], assets(), 0, 0).unwrap();
    assert!(ep
        .appearance
        .counter_texture
        .as_ref()
        .is_some_and(|p| p.is_file()));
    let bad = dir.join("bad.yaml");
    std::fs::write(&bad, task("no/such/cloth.jpg")).unwrap();
    let e = load_tasks(&bad, assets()).unwrap_err().to_string();
    assert!(
        e.contains("bad.yaml:8:")
            && e.contains("scene.counter_textures")
            && e.contains("no/such/cloth.jpg"),
        "{e}"
    );
}
