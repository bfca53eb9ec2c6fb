//! Distractors: every shipped task shows toys besides its own, none that the instruction could
//! name, drawn reproducibly per seed; the new-scene axis adds clutter that no other suite shows.

mod common;

use std::collections::BTreeSet;

use common::assets;
use sinkbench_tasks::regions::{instruction_names, DISTRACTOR_SETS, EVERYDAY_DISTRACTORS};
use sinkbench_tasks::spec::Axis;
use sinkbench_tasks::{load_tasks, sample_episode, Task};

fn shipped() -> Vec<Task> {
    load_tasks(&sinkbench_tasks::default_dir(), assets()).expect("shipped suites load")
}

/// The catalog ids of an episode's distractors.
fn distractor_ids(task: &Task, seed: u64, trial: u32) -> Vec<String> {
    let ep = sample_episode(task, assets(), seed, trial).unwrap();
    let own: BTreeSet<&str> = task.objects.iter().map(|o| o.name.as_str()).collect();
    ep.scene
        .objects
        .iter()
        .filter(|o| !own.contains(o.name.as_str()))
        .map(|o| o.id.clone())
        .collect()
}

fn clutter_ids() -> BTreeSet<&'static str> {
    DISTRACTOR_SETS
        .iter()
        .flat_map(|(_, ids, _)| ids.iter().copied())
        .collect()
}

#[test]
fn instructions_name_what_they_could_mean() {
    let name = |id: &str| assets().catalog.get(id).unwrap().name.clone();
    let names = |instr: &str, id: &str| instruction_names(instr, id, &name(id));
    assert!(names("pick up the cup", "cup_large"), "any cup is a cup");
    assert!(names("put the bottle on the plate", "green_bottle"));
    assert!(names("put the vegetables in the sink", "potato"));
    assert!(
        names("pick up the green block", "yellow_cube"),
        "a block is a block"
    );
    assert!(names("put the salt on the pizza", "salt"));
    assert!(!names("put the potato on the plate", "carrot"));
    assert!(!names("pick up the tape", "sponge"));
    assert!(!names("put the carrot on the plate", "cupcake"));
}

#[test]
fn every_shipped_task_has_distractors_it_does_not_name() {
    let clutter = clutter_ids();
    for task in shipped() {
        for seed in [0, 1, 2] {
            for trial in 0..3 {
                let ids = distractor_ids(&task, seed, trial);
                // What the task asks for: its everyday toys plus, in a new scene, clutter.
                let v = &task.variation;
                let clutter_range = v.distractor_count.unwrap_or([0, 0]);
                let (lo, hi) = (
                    (task.distractors.count[0] + clutter_range[0]) as usize,
                    (task.distractors.count[1] + clutter_range[1]) as usize,
                );
                assert!(lo >= 1, "{} asks for no distractors", task.id);
                // Fewer than asked only where the view is full (a layout's last try).
                let lo = lo.min(1);
                assert!(
                    (lo..=hi).contains(&ids.len()),
                    "{} seed {seed} trial {trial}: {} distractors {ids:?}, expected {lo} to {hi}",
                    task.id,
                    ids.len()
                );
                for id in &ids {
                    let e = assets().catalog.get(id).unwrap();
                    assert!(
                        !instruction_names(&task.instruction, id, &e.name),
                        "{}: \"{}\" could name distractor {id}",
                        task.id,
                        task.instruction
                    );
                    assert!(
                        !task.objects.iter().any(|o| &o.id == id),
                        "{}: distractor {id} is one of its own toys",
                        task.id
                    );
                    if task.axis != Axis::NewScene {
                        assert!(
                            !clutter.contains(id.as_str()),
                            "{}: new-scene clutter {id} in another suite",
                            task.id
                        );
                    }
                }
                if task.axis == Axis::NewScene {
                    assert!(
                        ids.iter().any(|id| clutter.contains(id.as_str())),
                        "{} seed {seed} trial {trial}: no new-scene clutter in {ids:?}",
                        task.id
                    );
                }
            }
        }
    }
}

#[test]
fn distractors_are_reproducible_per_seed_and_vary_across_trials() {
    let tasks = shipped();
    let t = tasks
        .iter()
        .find(|t| t.id == "put_potato_on_plate")
        .unwrap();
    let a: Vec<_> = (0..8)
        .map(|k| sample_episode(t, assets(), 5, k).unwrap().scene)
        .collect();
    let b: Vec<_> = (0..8)
        .map(|k| sample_episode(t, assets(), 5, k).unwrap().scene)
        .collect();
    assert_eq!(a, b, "the same seed gives the same scenes");
    let distinct: BTreeSet<Vec<String>> = (0..8).map(|k| distractor_ids(t, 5, k)).collect();
    assert!(
        distinct.len() > 2,
        "trials draw different distractors: {distinct:?}"
    );
}

#[test]
fn new_scene_clutter_is_its_own() {
    // No toy of the clutter sets is a toy of any task, nor an everyday distractor, so clutter
    // seen in a new scene is seen nowhere else; the new scene's textures are its own too.
    let tasks = shipped();
    let clutter = clutter_ids();
    for t in tasks.iter().filter(|t| t.axis != Axis::NewScene) {
        for o in &t.objects {
            assert!(
                !clutter.contains(o.id.as_str()),
                "{} uses clutter toy {}",
                t.id,
                o.id
            );
        }
    }
    for id in EVERYDAY_DISTRACTORS {
        assert!(!clutter.contains(id), "{id} is both everyday and clutter");
    }
    let textures = |axis_is_new: bool| -> BTreeSet<String> {
        tasks
            .iter()
            .filter(|t| (t.axis == Axis::NewScene) == axis_is_new)
            .flat_map(|t| {
                t.variation
                    .counter_textures
                    .iter()
                    .chain(&t.variation.wall_textures)
                    .cloned()
            })
            .collect()
    };
    let (new, other) = (textures(true), textures(false));
    assert!(!new.is_empty(), "the new-scene suite paints its surfaces");
    assert!(new.is_disjoint(&other), "{new:?} also in {other:?}");
    // Nor do the catalog's own textures (a toy's look) appear among them.
    for e in assets().catalog.iter() {
        if let Some(t) = &e.look.texture {
            assert!(!new.contains(t), "{t} is also {}'s texture", e.id);
        }
    }
}

#[test]
fn a_task_sets_its_own_distractors() {
    let dir = std::env::temp_dir().join(format!("sinkbench-distr-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("own.yaml");
    std::fs::write(
        &file,
        r#"suite: own
defaults: { axis: compositional, split: unseen }
tasks:
  - id: bare
    version: 1
    instruction: put the potato on the plate
    objects:
      potato: { id: potato, role: source, at: sink_front }
      plate: { id: plate, role: target, at: sink }
    scoring: pick_and_place
    distractors: none
  - id: two
    version: 1
    instruction: pick up the potato
    objects:
      potato: { id: potato, role: source, at: sink_front }
    scoring: pick
    distractors: 2
  - id: chosen
    version: 1
    instruction: put the potato on the plate
    objects:
      potato: { id: potato, role: source, at: sink_front }
      plate: { id: plate, role: target, at: sink }
    scoring: pick_and_place
    distractors: { count: [1, 1], objects: [salt], regions: [counter_front] }
"#,
    )
    .unwrap();
    let tasks = load_tasks(&file, assets()).unwrap();
    for k in 0..4 {
        assert!(distractor_ids(&tasks[0], 0, k).is_empty());
        assert_eq!(distractor_ids(&tasks[1], 0, k).len(), 2);
        assert_eq!(distractor_ids(&tasks[2], 0, k), ["salt"]);
        let ep = sample_episode(&tasks[2], assets(), 0, k).unwrap();
        let salt = ep.scene.objects.iter().find(|o| o.id == "salt").unwrap();
        let r = sinkbench_tasks::regions::region("counter_front").unwrap();
        assert!(r.contains([salt.position[0], salt.position[1]]));
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
