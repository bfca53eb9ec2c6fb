//! The training suites keep every evaluation axis unseen where it must be, checked from the
//! YAML so that a later edit cannot leak an evaluation task into the training data:
//! - tasks/train/robot.yaml shows no object the new-object or new-scene suites introduce, none
//!   of the compositional suite's object-target pairs, and only the plain scene;
//! - tasks/train/human.yaml covers every seen_in_human_data task and no unseen one, and its
//!   new-object tasks show none of the unseen new-object tasks' objects.
//!
//! A deliberately leaky suite proves each check can fail.

mod common;

use std::collections::BTreeSet;
use std::path::PathBuf;

use common::assets;
use sinkbench_tasks::spec::Predicate;
use sinkbench_tasks::{load_tasks, validate, Task};

fn suite(name: &str) -> Vec<Task> {
    load_tasks(&sinkbench_tasks::default_dir().join(name), assets()).unwrap()
}

fn fixture() -> Vec<Task> {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../tests/fixtures/train/leaky.yaml");
    load_tasks(&p, assets()).unwrap()
}

fn catalog_id(task: &Task, name: &str) -> String {
    task.objects
        .iter()
        .find(|o| o.name == name)
        .map(|o| o.id.clone())
        .unwrap_or_else(|| name.to_string())
}

fn ids(task: &Task) -> BTreeSet<String> {
    task.objects.iter().map(|o| o.id.clone()).collect()
}

/// The (moved object, where it goes) pairs of a task's stages, as catalog ids (`sink` for
/// the sink).
fn pairs(task: &Task) -> BTreeSet<(String, String)> {
    let mut out = BTreeSet::new();
    for s in &task.stages {
        for p in &s.all {
            let (o, t) = match p {
                Predicate::On { object, target } => (object, target),
                Predicate::In { object, container } => (object, container),
                Predicate::NextTo {
                    object, reference, ..
                } => (object, reference),
                _ => continue,
            };
            out.insert((catalog_id(task, o), catalog_id(task, t)));
        }
    }
    out
}

/// What a task asks: its instruction and its objects.
fn signature(task: &Task) -> (String, BTreeSet<String>) {
    (task.instruction.clone(), ids(task))
}

fn eval() -> Vec<Task> {
    load_tasks(&sinkbench_tasks::default_dir(), assets()).unwrap()
}

/// Objects the evaluation introduces beyond the compositional suite's known toys: the
/// new-object suite's, the new-scene suite's, and the new-scene clutter sets'.
fn forbidden_for_robot(eval: &[Task]) -> BTreeSet<String> {
    let known: BTreeSet<String> = eval
        .iter()
        .filter(|t| t.suite == "compositional")
        .flat_map(ids)
        .collect();
    let mut out: BTreeSet<String> = eval
        .iter()
        .filter(|t| t.suite != "compositional")
        .flat_map(ids)
        .filter(|id| !known.contains(id))
        .collect();
    for t in eval.iter().filter(|t| t.suite == "new_scene") {
        out.extend(t.distractors.pool.iter().cloned());
        for set in &t.variation.distractors {
            for (name, members, _) in sinkbench_tasks::regions::DISTRACTOR_SETS {
                if name == set {
                    out.extend(members.iter().map(|m| m.to_string()));
                }
            }
        }
    }
    out.retain(|id| !known.contains(id));
    out
}

/// Why a robot training task would leak an evaluation axis.
fn robot_leaks(train: &[Task], eval: &[Task]) -> Vec<String> {
    let forbidden = forbidden_for_robot(eval);
    let comp_pairs: BTreeSet<(String, String)> = eval
        .iter()
        .filter(|t| t.suite == "compositional")
        .flat_map(pairs)
        .collect();
    let mut out = Vec::new();
    for t in train {
        for id in ids(t).iter().chain(&t.distractors.pool) {
            if forbidden.contains(id) {
                out.push(format!("{}: shows `{id}`, an evaluation-only object", t.id));
            }
        }
        for p in pairs(t).intersection(&comp_pairs) {
            out.push(format!("{}: the compositional pair {p:?}", t.id));
        }
        let v = &t.variation;
        if !(v.distractors.is_empty()
            && v.distractor_count.is_none()
            && v.counter_colours.is_empty()
            && v.wall_colours.is_empty()
            && v.counter_textures.is_empty()
            && v.wall_textures.is_empty()
            && v.light_intensity.is_none()
            && v.light_azimuth.is_none()
            && v.camera_jitter.is_none())
        {
            out.push(format!("{}: not the plain scene", t.id));
        }
    }
    out
}

/// Why a human training task would show an unseen evaluation task.
fn human_leaks(train: &[Task], eval: &[Task]) -> Vec<String> {
    let seen: BTreeSet<_> = eval
        .iter()
        .filter(|t| t.split.as_str() == "seen_in_human_data")
        .map(signature)
        .collect();
    let unseen: BTreeSet<_> = eval
        .iter()
        .filter(|t| t.split.as_str() == "unseen")
        .map(signature)
        .filter(|s| !seen.contains(s))
        .collect();
    let new_object_seen: BTreeSet<String> = eval
        .iter()
        .filter(|t| t.suite == "new_object" && t.split.as_str() == "seen_in_human_data")
        .flat_map(ids)
        .collect();
    let new_object_unseen: BTreeSet<String> = eval
        .iter()
        .filter(|t| t.suite == "new_object" && t.split.as_str() == "unseen")
        .flat_map(ids)
        .filter(|id| !new_object_seen.contains(id))
        .filter(|id| {
            // Objects the compositional suite knows are not new.
            !eval
                .iter()
                .any(|t| t.suite == "compositional" && ids(t).contains(id))
        })
        .collect();
    let mut out = Vec::new();
    for t in train {
        if unseen.contains(&signature(t)) {
            out.push(format!("{}: is the unseen task `{}`", t.id, t.instruction));
        }
        for id in ids(t).intersection(&new_object_unseen) {
            out.push(format!("{}: shows `{id}`, an unseen new object", t.id));
        }
    }
    out
}

#[test]
fn the_robot_training_set_leaves_every_evaluation_axis_unseen() {
    let (train, eval) = (suite("train/robot.yaml"), eval());
    assert!(
        train.len() >= 30,
        "only {} robot training tasks",
        train.len()
    );
    let leaks = robot_leaks(&train, &eval);
    assert!(leaks.is_empty(), "leaks:\n{}", leaks.join("\n"));
    // Many tasks over the known toys: every compositional source is moved somewhere.
    let moved: BTreeSet<String> = train.iter().flat_map(pairs).map(|(o, _)| o).collect();
    for t in eval.iter().filter(|t| t.suite == "compositional") {
        for o in t
            .objects
            .iter()
            .filter(|o| o.role == sinkbench_tasks::spec::Role::Source)
        {
            assert!(
                moved.contains(&o.id) || train.iter().any(|t| ids(t).contains(&o.id)),
                "{} never in robot data",
                o.id
            );
        }
    }
}

#[test]
fn the_human_videos_cover_the_seen_tasks_and_no_unseen_one() {
    let (train, eval) = (suite("train/human.yaml"), eval());
    let leaks = human_leaks(&train, &eval);
    assert!(leaks.is_empty(), "leaks:\n{}", leaks.join("\n"));
    let have: BTreeSet<_> = train
        .iter()
        .map(|t| (t.axis.as_str(), signature(t)))
        .collect();
    for t in eval
        .iter()
        .filter(|t| t.split.as_str() == "seen_in_human_data")
    {
        assert!(
            have.contains(&(t.axis.as_str(), signature(t))),
            "seen_in_human_data task {} has no human videos",
            t.id
        );
    }
    for axis in ["compositional", "new_object", "new_scene"] {
        let n = train.iter().filter(|t| t.axis.as_str() == axis).count();
        assert!(n >= 4, "axis {axis}: {n} human tasks");
    }
}

#[test]
fn a_leaky_training_suite_is_caught_on_every_axis() {
    let (bad, eval) = (fixture(), eval());
    let robot = robot_leaks(&bad, &eval);
    for (task, what) in [
        ("leak_compositional_pair", "compositional pair"),
        ("leak_new_object", "evaluation-only object"),
        ("leak_new_scene_look", "plain scene"),
    ] {
        assert!(
            robot
                .iter()
                .any(|l| l.starts_with(task) && l.contains(what)),
            "{task} not caught: {robot:?}"
        );
    }
    let human = human_leaks(&bad, &eval);
    assert!(
        human.iter().any(|l| l.starts_with("leak_unseen_task")),
        "{human:?}"
    );
}

/// Layouts per training task: fewer than the shipped suites' check, since collection itself
/// drops any episode that fails.
const TRAIN_LAYOUTS: u32 = 4;

#[test]
fn every_training_task_validates() {
    let mut tasks = suite("train/robot.yaml");
    tasks.extend(suite("train/human.yaml"));
    let reports = validate::validate(&tasks, assets(), TRAIN_LAYOUTS);
    let bad: Vec<String> = reports
        .iter()
        .filter(|r| !r.problems.is_empty())
        .map(|r| format!("{}: {}", r.task, r.problems.join("; ")))
        .collect();
    assert!(
        bad.is_empty(),
        "tasks failing validation:\n{}",
        bad.join("\n")
    );
}
