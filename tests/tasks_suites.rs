//! The shipped suites: every task validates (sampled and settled), each axis has at least 10
//! tasks, every task of the RAD paper is there with its reference, and the schema is current.

mod common;

use common::assets;
use sinkbench_tasks::{load_tasks, validate};

#[test]
fn every_shipped_task_validates() {
    let tasks = load_tasks(&sinkbench_tasks::default_dir(), assets()).unwrap();
    let reports = validate::validate(&tasks, assets(), validate::LAYOUTS);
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

#[test]
fn each_axis_has_ten_tasks_and_the_papers_tasks_are_there() {
    let tasks = load_tasks(&sinkbench_tasks::default_dir(), assets()).unwrap();
    for axis in ["compositional", "new_object", "new_scene"] {
        let n = tasks.iter().filter(|t| t.axis.as_str() == axis).count();
        assert!(n >= 10, "axis {axis} has {n} tasks");
    }
    // (instruction, axis) of every task in the RAD paper's result figures.
    let paper = [
        ("put the bottle on the plate", "compositional"),
        ("put the potato on the plate", "compositional"),
        ("put the cupcake on the rack", "compositional"),
        ("put the salt on the pizza", "compositional"),
        ("put the sushi on the rack", "compositional"),
        ("put the green bottle on the plate", "compositional"),
        ("put the vegetables in the sink", "compositional"),
        ("pick up the milk", "new_scene"),
        ("pick up the tape", "new_scene"),
        ("put the potato next to the plushie", "new_scene"),
        ("put the carrot on the plate", "new_scene"),
        ("put the bottle on the book", "new_scene"),
        ("pick up the cup", "new_object"),
        ("pick up the tape", "new_object"),
        ("pick up the bowl", "new_object"),
        ("pick up the plushie", "new_object"),
        ("pick up the tiger", "new_object"),
        ("pick up the controller", "new_object"),
        ("put the sushi on the book", "new_object"),
    ];
    for (instruction, axis) in paper {
        let found = tasks
            .iter()
            .find(|t| t.instruction == instruction && t.axis.as_str() == axis);
        let t = found.unwrap_or_else(|| panic!("missing: {instruction} ({axis})"));
        let r = t
            .reference
            .as_ref()
            .unwrap_or_else(|| panic!("{} has no reference", t.id));
        assert_eq!(r.trials, 10, "{}", t.id);
        assert!(
            r.scores.contains_key("RAD") && r.scores.contains_key("ECoT"),
            "{}",
            t.id
        );
    }
}

#[test]
fn checked_in_schema_is_current() {
    let path = sinkbench_tasks::default_dir().join("schema.json");
    let current = sinkbench_tasks::schema::suite_schema_json();
    let on_disk = std::fs::read_to_string(&path).unwrap_or_default();
    assert!(
        on_disk == current,
        "tasks/schema.json is stale; regenerate it with\n  cargo run --release --bin sinkbench -- tasks schema > tasks/schema.json"
    );
}
