//! Results that do not depend on how a run was cut up: any --jobs, shards merged, a killed run
//! resumed; and the folders a run refuses to add to.

use std::path::PathBuf;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use sinkbench_bench::policy_spec::{ModelSettings, PolicySpec};
use sinkbench_bench::results::rows::read_rows;
use sinkbench_bench::runner::{evaluate, EvalOptions};
use sinkbench_bench::trial::EmbodimentKind;

use crate::common::assets;
use crate::{fixture, options, sorted_lines, timeless, tmp};

#[test]
fn shards_of_a_custom_suite_merge_in_its_work_order() {
    let zero = PolicySpec::new("zero", None, &[], 30.0).unwrap();
    let whole = tmp("merge-whole");
    evaluate(&options(whole.clone(), 2, 3), &zero, assets()).unwrap();
    let shards: Vec<PathBuf> = (0..2)
        .map(|i| {
            let out = tmp(&format!("merge-shard{i}"));
            let mut o = options(out.clone(), 1, 3);
            o.shard = Some((i, 2));
            evaluate(&o, &zero, assets()).unwrap();
            out
        })
        .collect();
    let merged = tmp("merge-merged");
    let n = sinkbench_bench::merge::merge_runs(&merged, &shards, &[], assets()).unwrap();
    assert_eq!(n, read_rows(&whole.join("trials.csv")).unwrap().len());
    assert_eq!(
        timeless(&merged),
        timeless(&whole),
        "merged rows out of work order"
    );
    // The fixture's tasks are in no default suite: without the manifest, no order is known.
    let tasks: Vec<String> = read_rows(&merged.join("trials.csv"))
        .unwrap()
        .iter()
        .map(|r| r.task.clone())
        .collect();
    let mut firsts: Vec<&String> = Vec::new();
    for t in &tasks {
        if firsts.last() != Some(&t) {
            firsts.push(t);
        }
    }
    assert!(firsts.len() > 1, "one task only: the test shows nothing");
    let distinct: std::collections::BTreeSet<_> = firsts.iter().collect();
    assert_eq!(
        distinct.len(),
        firsts.len(),
        "a task's trials are split: {firsts:?}"
    );
}

#[test]
fn results_are_identical_for_any_number_of_jobs() {
    let scripted = PolicySpec::new("scripted", None, &[], 30.0).unwrap();
    let (a, b) = (tmp("jobs1"), tmp("jobs2"));
    let ra = evaluate(&options(a.clone(), 1, 2), &scripted, assets()).unwrap();
    evaluate(&options(b.clone(), 2, 2), &scripted, assets()).unwrap();
    assert_eq!(timeless(&a), timeless(&b));
    assert_eq!(
        sorted_lines(&a.join("steps.jsonl")),
        sorted_lines(&b.join("steps.jsonl"))
    );
    assert_eq!(ra.rows.len(), 6);
    // The expert solves these; the trial seeds differ, so the layouts do.
    for r in &ra.rows {
        assert_eq!(r.score, 1.0, "{r:?}");
    }
    assert_ne!(ra.rows[0].seed, ra.rows[1].seed);
    assert_eq!(
        ra.rows[0].termination, "success",
        "judge: first stops at success"
    );
    for f in ["summary.md", "summary.csv", "manifest.json"] {
        assert!(a.join(f).exists(), "{f}");
    }
    // A finished run resumed changes nothing.
    let before = std::fs::read_to_string(a.join("trials.csv")).unwrap();
    let mut again = options(a.clone(), 2, 2);
    again.resume = true;
    let r = evaluate(&again, &scripted, assets()).unwrap();
    assert_eq!((r.ran, r.skipped), (0, 6));
    assert_eq!(
        std::fs::read_to_string(a.join("trials.csv")).unwrap(),
        before
    );
}

#[test]
fn a_killed_run_resumes_to_the_same_results() {
    let scripted = PolicySpec::new("scripted", None, &[], 30.0).unwrap();
    let whole = tmp("whole");
    evaluate(&options(whole.clone(), 1, 2), &scripted, assets()).unwrap();

    let killed = tmp("killed");
    let bin = env!("CARGO_BIN_EXE_sinkbench");
    let args = |extra: &[&str]| {
        let mut v: Vec<String> = [
            "eval",
            "--suite",
            fixture("runner.yaml").to_str().unwrap(),
            "--trials",
            "2",
            "--seed",
            "3",
            "--jobs",
            "1",
            "--render",
            "never",
            "--out",
            killed.to_str().unwrap(),
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        v.extend(extra.iter().map(|s| s.to_string()));
        v
    };
    let mut child = Command::new(bin)
        .args(args(&[]))
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let csv = killed.join("trials.csv");
    let t0 = Instant::now();
    while read_rows(&csv).map(|r| r.len()).unwrap_or(0) < 2 {
        assert!(t0.elapsed() < Duration::from_secs(120), "no trial finished");
        std::thread::sleep(Duration::from_millis(20));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    let done = read_rows(&csv).unwrap().len();
    assert!(
        done < 6,
        "killed after {done} trials: too late to test a resume"
    );
    let status = Command::new(bin)
        .args(args(&["--resume"]))
        .stdout(Stdio::null())
        .status()
        .unwrap();
    assert!(status.success());
    assert_eq!(timeless(&whole), timeless(&killed));
    assert_eq!(
        sorted_lines(&whole.join("steps.jsonl")),
        sorted_lines(&killed.join("steps.jsonl"))
    );
}

#[test]
fn resuming_another_runs_folder_is_refused_and_leaves_it_as_it_was() {
    let scripted = PolicySpec::new("scripted", None, &[], 30.0).unwrap();
    let out = tmp("refusals");
    let mut run = options(out.clone(), 2, 1);
    evaluate(&run, &scripted, assets()).unwrap();
    let files =
        || ["trials.csv", "manifest.json"].map(|f| std::fs::read_to_string(out.join(f)).unwrap());
    let before = files();
    let refused = |opts: &EvalOptions, spec: &PolicySpec| {
        format!("{:#}", evaluate(opts, spec, assets()).unwrap_err())
    };
    // Without --resume an existing run is refused, not overwritten.
    assert!(refused(&run, &scripted).contains("--resume"));
    run.resume = true;
    // Another policy, another checkpoint of it (the expert's grip-rise variant), another run
    // seed.
    let zero = PolicySpec::new("zero", None, &[], 30.0).unwrap();
    let e = refused(&run, &zero);
    assert!(e.contains("policy `scripted`, not `zero`"), "{e}");
    let rising = ModelSettings {
        grip_rise: 0.002,
        ..ModelSettings::default()
    };
    let variant = PolicySpec::with_model("scripted", None, &[], 30.0, &rising).unwrap();
    let e = refused(&run, &variant);
    assert!(e.contains("grip-rise 0.002 m"), "{e}");
    let mut seed4 = run.clone();
    seed4.seed = 4;
    let e = refused(&seed4, &scripted);
    assert!(e.contains("--seed 4"), "{e}");
    // Other trial settings: physics, embodiment, shadows, each named with both values.
    let mut physics = run.clone();
    physics.trial.settings.physics_hz = 500.0;
    let e = refused(&physics, &scripted);
    assert!(e.contains("physics_hz: 250.0 -> 500.0"), "{e}");
    let mut hand = run.clone();
    hand.trial.embodiment = EmbodimentKind::Hand;
    hand.trial.shadows = false;
    let e = refused(&hand, &scripted);
    assert!(
        e.contains(r#"embodiment: "robot" -> "hand""#) && e.contains("shadows: true -> false"),
        "{e}"
    );
    assert!(!e.contains("physics_hz"), "only what differs is named: {e}");
    assert_eq!(files(), before, "a refused resume leaves the run as it was");
    // The run's own resume is accepted, and has nothing left to do.
    let r = evaluate(&run, &scripted, assets()).unwrap();
    assert_eq!((r.ran, r.skipped), (0, 3));
}

#[test]
fn a_folder_another_run_is_writing_is_refused_and_left_alone() {
    let scripted = PolicySpec::new("scripted", None, &[], 30.0).unwrap();
    let out = tmp("locked");
    std::fs::create_dir_all(&out).unwrap();
    // Another run holds the folder.
    let held = sinkbench_bench::folder_lock::FolderLock::acquire(&out, "eval").unwrap();
    let e = format!(
        "{:#}",
        evaluate(&options(out.clone(), 1, 1), &scripted, assets()).unwrap_err()
    );
    assert!(e.contains("in use") && e.contains("hint"), "{e}");
    assert!(!out.join("trials.csv").exists(), "nothing was written");
    // Once it is done, the folder is free. The lock goes with the last descriptor of its
    // open file: a child that another test's thread is starting at this instant holds a copy
    // until its exec closes it, so the folder may take a moment to come free.
    drop(held);
    let deadline = Instant::now() + Duration::from_secs(10);
    let r = loop {
        match evaluate(&options(out.clone(), 1, 1), &scripted, assets()) {
            Ok(r) => break r,
            Err(e) if Instant::now() < deadline && format!("{e:#}").contains("in use") => {
                std::thread::sleep(Duration::from_millis(50))
            }
            Err(e) => panic!("the folder stays locked after its holder let go: {e:#}"),
        }
    };
    assert!(!r.rows.is_empty());
    let _ = std::fs::remove_dir_all(&out);
}
