//! `sinkbench experiment rad` end to end on the tiny config: two small datasets, every arm
//! trained and evaluated on two tasks (paired seeds), the report with its agreement and power
//! sections, stage records that make a rerun redo nothing, and the check that refuses an
//! evaluation layout equal to a collected one.

mod common;

use std::path::PathBuf;

use common::assets;
use sinkbench_bench::experiment::{self, check_layouts_distinct, run, ExperimentOptions, Scaling};
use sinkbench_bench::results::rows::read_rows;
use sinkbench_bench::train::ModelSize;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn options(dir: &std::path::Path) -> ExperimentOptions {
    ExperimentOptions {
        out: dir.join("results"),
        data: dir.join("data"),
        checkpoints: dir.join("checkpoints"),
        robot_suite: root().join("tasks/train/robot.yaml"),
        human_suite: root().join("tasks/train/human.yaml"),
        collect_tasks: (
            vec!["train_put_carrot_on_plate".into()],
            vec!["human_put_bottle_on_plate".into()],
        ),
        episodes_per_task: 2,
        collect_seeds: (1000, 2000),
        size: ModelSize::Tiny,
        steps: 6,
        batch: 4,
        seeds: vec![0],
        suites: vec![root().join("tasks/compositional.yaml")],
        tasks: vec!["put_bottle_on_plate".into(), "put_eggplant_in_sink".into()],
        trials: 1,
        eval_seed: 0,
        freeze_every: Some(5),
        max_new_tokens: Some(12),
        rad_a_axes: vec![sinkbench_tasks::spec::Axis::Compositional],
        jobs: 2,
        device: "cpu".into(),
        scaling: Some(Scaling {
            instruction: "put the bottle on the plate".into(),
            human_tasks: vec!["human_put_bottle_on_plate".into()],
            eval_tasks: vec!["put_bottle_on_plate".into()],
            factors: vec![2.0],
        }),
        chain: Some(
            ["task", "subtask", "move", "gripper"]
                .map(String::from)
                .to_vec(),
        ),
        overlap: true,
    }
}

#[test]
fn the_experiment_runs_end_to_end_and_resumes_without_redoing() {
    let dir = std::env::temp_dir().join(format!("sinkbench-experiment-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let opts = options(&dir);
    run(&opts, assets(), false).unwrap();
    let arms: Vec<String> = opts.arms().iter().map(|a| a.name()).collect();
    assert_eq!(
        arms,
        [
            "ecot-s0",
            "ecot-gt-s0",
            "rad-s0",
            "openvla-s0",
            "rad-a-compositional-s0",
            "ecot-gt-x2-s0",
            "rad-x2-s0"
        ]
    );
    let mut seeds = None;
    for arm in &arms[..5] {
        let rows = read_rows(&opts.out.join("evals").join(arm).join("trials.csv")).unwrap();
        assert_eq!(rows.len(), 2, "{arm}: one trial of each of the two tasks");
        // Paired: every arm plays the same layouts.
        let s: Vec<u64> = rows.iter().map(|r| r.seed).collect();
        assert_eq!(seeds.get_or_insert(s.clone()), &s, "{arm}");
        assert!(opts
            .checkpoints
            .join(arm)
            .join("model.safetensors")
            .exists());
    }
    // The scaled models: trained on twice the bottle videos (the collection kept 4 of that
    // task, the other models 2), scored on its task alone, on the main arms' trials.
    let hand = sinkbench_bench::dataset::read::Dataset::open(&opts.data.join("hand")).unwrap();
    assert_eq!(hand.episodes.len(), 4);
    for arm in &arms[5..] {
        let rows = read_rows(&opts.out.join("evals").join(arm).join("trials.csv")).unwrap();
        assert_eq!(rows.len(), 1, "{arm}");
        assert_eq!(rows[0].task, "put_bottle_on_plate");
        assert!(
            seeds.as_ref().unwrap().contains(&rows[0].seed),
            "{arm}: paired"
        );
    }
    let frames = |arm: &str| -> usize {
        let o: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(opts.checkpoints.join(arm).join("train/options.json"))
                .unwrap(),
        )
        .unwrap();
        o["human_caps"][0]["episodes"].as_u64().unwrap() as usize
    };
    assert_eq!((frames("rad-s0"), frames("rad-x2-s0")), (2, 4));
    // Every arm trains on the best recipe: no-op frames left out, the gripper in the prompt.
    for arm in &arms {
        let o: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(opts.checkpoints.join(arm).join("train/options.json"))
                .unwrap(),
        )
        .unwrap();
        assert_eq!(
            (o["drop_noops"].as_bool(), o["gripper_in_prompt"].as_bool()),
            (Some(true), Some(true)),
            "{arm}"
        );
        // The reasoning arms train on the plan's shorter chain; openvla writes none.
        let chain = o["chain"].as_array().map(|v| v.len());
        if arm.starts_with("openvla") {
            assert_eq!(chain, None, "{arm}");
        } else {
            assert_eq!(chain, Some(4), "{arm}");
        }
    }
    // Each model's curves are kept beside the evaluations, as the checkpoint has them.
    for arm in &arms {
        let kept = opts.out.join("train").join(arm);
        assert_eq!(
            std::fs::read(kept.join("loss.csv")).unwrap(),
            std::fs::read(opts.checkpoints.join(arm).join("train/loss.csv")).unwrap(),
            "{arm}"
        );
        assert!(kept.join("loss.png").exists() && kept.join("options.json").exists());
    }
    let report = std::fs::read_to_string(opts.out.join("report.md")).unwrap();
    for arm in &arms {
        assert!(report.contains(arm.as_str()), "{arm} in the report");
    }
    for section in [
        "## Agreement",
        "## Paired comparisons",
        "**rad** against **ecot**",
        "**rad-a-compositional** against **rad**",
        "## Reasoning",
        "## Reasoning compared",
        "## Power",
        "## Data scaling: \"put the bottle on the plate\"",
        "| recipe | 1x | 2x |",
        "## Stages",
        "| data/robot |",
        "| eval/rad-s0 |",
    ] {
        assert!(report.contains(section), "{section} in:\n{report}");
    }
    assert!(!report.contains("Interim"), "{report}");
    // Each scaled model against its recipe at 1x, and RAD against ECoT-GT at that factor, on
    // the scaled task's trials only (one here); the main arms on every task's (two).
    let pairs_overall = |b: &str, a: &str| {
        let head = format!("**{b}** against **{a}**\n");
        let at = report
            .find(&head)
            .unwrap_or_else(|| panic!("{head} in:\n{report}"));
        let section = &report[at..];
        let row = section
            .lines()
            .find(|l| l.starts_with("| all | **all** |"))
            .unwrap();
        row.split('|')
            .nth(3)
            .unwrap()
            .trim()
            .parse::<usize>()
            .unwrap()
    };
    assert_eq!(pairs_overall("rad", "ecot"), 2);
    assert_eq!(pairs_overall("rad-x2", "rad"), 1);
    assert_eq!(pairs_overall("ecot-gt-x2", "ecot-gt"), 1);
    assert_eq!(pairs_overall("rad-x2", "ecot-gt-x2"), 1);
    // Power is for the report's comparisons, each arm's seeds pooled, not for every pair of
    // models.
    assert!(
        report.contains("| axis | task | rad | ecot | difference | trials needed |"),
        "{report}"
    );
    assert!(!report.contains("| axis | task | ecot-s0 |"), "{report}");
    assert!(opts.out.join("report-axes.png").exists() && opts.out.join("report-axes.svg").exists());
    // A rerun finds every stage done and redoes none.
    let stages = std::fs::read_to_string(opts.out.join("stages.jsonl")).unwrap();
    assert_eq!(stages.lines().count(), 2 + 2 * arms.len() + 1);
    // Each model trained while the one before it was evaluated: both stages' records count
    // the time they ran together, and the run's wall time counts it once.
    let records = experiment::records(&opts.out).unwrap();
    let shared: f64 = records.iter().map(|r| r.shared_s).sum();
    assert!(shared > 0.0, "{stages}");
    for r in &records {
        assert!(r.shared_s <= r.wall_s, "{r:?}");
        if r.stage.starts_with("data/") || r.stage == "report" || r.stage == "train/ecot-s0" {
            assert_eq!(r.shared_s, 0.0, "nothing runs beside {}", r.stage);
        }
    }
    let (sum, wall) = experiment::run_wall_s(&records);
    assert!((sum - wall - shared / 2.0).abs() < 1e-9 && wall < sum);
    // The report was written by the last stage, before its own record.
    let (_, reported) = experiment::run_wall_s(&records[..records.len() - 1]);
    assert!(
        report.contains("| stage | wall time (s) | beside another stage (s) | machine |")
            && report.contains(&format!(
                "the run's wall time, with the time two stages ran at once counted once, is {reported:.0} s"
            )),
        "{report}"
    );
    let t0 = std::time::Instant::now();
    run(&opts, assets(), false).unwrap();
    assert_eq!(
        std::fs::read_to_string(opts.out.join("stages.jsonl")).unwrap(),
        stages
    );
    assert!(t0.elapsed().as_secs_f64() < 20.0, "nothing was redone");

    // Evaluating on the collected layouts themselves is refused.
    let mut leaky = opts.clone();
    leaky.suites = vec![root().join("tasks/train/robot.yaml")];
    leaky.tasks = vec!["train_put_carrot_on_plate".into()];
    leaky.eval_seed = 1000;
    leaky.scaling = None;
    let err = check_layouts_distinct(
        &leaky,
        assets(),
        &[&opts.data.join("robot"), &opts.data.join("hand")],
    )
    .unwrap_err()
    .to_string();
    assert!(err.contains("seed of a collected episode"), "{err}");

    // A fresh machine with the committed results and no data or checkpoints: with every
    // evaluation done, nothing is regenerated.
    std::fs::remove_dir_all(&opts.data).unwrap();
    std::fs::remove_dir_all(&opts.checkpoints).unwrap();
    run(&opts, assets(), false).unwrap();
    assert_eq!(
        std::fs::read_to_string(opts.out.join("stages.jsonl")).unwrap(),
        stages
    );
    assert!(!opts.data.exists() && !opts.checkpoints.exists());

    // Two evaluations still to run there: the data and those arms' models are made again, bit
    // for bit (the same checkpoint hash, the same trials), and no other model is. This time
    // one stage at a time: what ran beside a stage before changes none of its bits.
    let key = |r: &sinkbench_bench::results::rows::TrialRow| {
        (r.seed, r.checkpoint.clone(), r.score.to_bits(), r.steps)
    };
    let again = ["rad-s0", "openvla-s0"];
    let trials = |arm: &str| -> Vec<_> {
        read_rows(&opts.out.join("evals").join(arm).join("trials.csv"))
            .unwrap()
            .iter()
            .map(key)
            .collect()
    };
    let before: Vec<Vec<_>> = again.iter().map(|a| trials(a)).collect();
    let kept: String = stages
        .lines()
        .filter(|l| {
            !again.iter().any(|a| l.contains(&format!("\"eval/{a}\""))) && !l.contains("\"report\"")
        })
        .map(|l| format!("{l}\n"))
        .collect();
    std::fs::write(opts.out.join("stages.jsonl"), &kept).unwrap();
    // Meanwhile the report is an interim one, over the models evaluated, naming the missing:
    // an evaluation not recorded as done is missing even with trials on disk (one in flight).
    experiment::report(&opts, assets()).unwrap();
    let interim = std::fs::read_to_string(opts.out.join("report.md")).unwrap();
    assert!(
        interim.contains(
            "**Interim report**: 5 of 7 models evaluated; still to run: rad-s0, openvla-s0."
        ),
        "{interim}"
    );
    assert!(!interim.contains("**rad** against **ecot**"), "{interim}");
    assert!(
        interim.contains("**ecot-gt** against **ecot**"),
        "{interim}"
    );
    for arm in again {
        std::fs::remove_dir_all(opts.out.join("evals").join(arm)).unwrap();
    }
    let mut opts = opts.clone();
    opts.overlap = false;
    // As if an earlier process had run eval/rad-s0 for 5,000 s before a kill: its clock carries.
    // The data and the model it needs are made again first, each on its own clock.
    let clock = sinkbench_bench::stage_clock::file(&opts.out, "eval/rad-s0");
    std::fs::create_dir_all(clock.parent().unwrap()).unwrap();
    std::fs::write(
        &clock,
        r#"{"stage":"eval/rad-s0","wall_s":5000.0,"sittings":1}"#,
    )
    .unwrap();
    run(&opts, assets(), false).unwrap();
    assert!(!clock.exists());
    let after: Vec<Vec<_>> = again.iter().map(|a| trials(a)).collect();
    assert_eq!(after, before);
    let text = std::fs::read_to_string(opts.out.join("stages.jsonl")).unwrap();
    let added: Vec<serde_json::Value> = text[kept.len()..]
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    let names: Vec<(&str, bool)> = added
        .iter()
        .map(|v| {
            (
                v["stage"].as_str().unwrap(),
                v["regenerated"].as_bool().unwrap_or(false),
            )
        })
        .collect();
    assert_eq!(
        names,
        [
            ("data/robot", true),
            ("data/hand", true),
            ("train/rad-s0", true),
            ("eval/rad-s0", false),
            ("train/openvla-s0", true),
            ("eval/openvla-s0", false),
            ("report", false)
        ]
    );
    assert!(
        added.iter().all(|v| v.get("shared_s").is_none()),
        "one at a time, nothing ran beside another: {added:?}"
    );
    let eval = &added[3];
    assert!(eval["wall_s"].as_f64().unwrap() >= 5000.0, "{eval}");
    assert_eq!(eval["sittings"], 2, "{eval}");
    assert_eq!(added[2].get("sittings"), None, "one sitting is not written");
    assert!(!opts.checkpoints.join("ecot-s0").exists());
    let report = std::fs::read_to_string(opts.out.join("report.md")).unwrap();
    assert!(!report.contains("Interim"), "{report}");
    assert!(
        report.contains("| train/rad-s0 (regenerated) |"),
        "{report}"
    );
    assert!(report.contains(" (2 processes) |"), "{report}");
}

#[test]
fn a_rad_a_model_is_scored_on_its_axis_and_the_others_on_every_task() {
    use sinkbench_tasks::spec::Axis;
    let mut opts = options(std::path::Path::new("/nonexistent"));
    opts.suites = ["compositional", "new_object", "new_scene"]
        .map(|s| root().join(format!("tasks/{s}.yaml")))
        .to_vec();
    opts.tasks = Vec::new();
    opts.rad_a_axes = vec![Axis::NewObject, Axis::NewScene];
    let all = sinkbench_bench::runner::select_tasks(&opts.suites, &[], assets()).unwrap();
    let arms = opts.arms();
    for arm in &arms {
        let globs = experiment::eval_tasks(&opts, arm, assets()).unwrap();
        let tasks = sinkbench_bench::runner::select_tasks(&opts.suites, &globs, assets()).unwrap();
        match (arm.axis, arm.scale) {
            (Some(axis), _) => {
                let want: Vec<&str> = all
                    .iter()
                    .filter(|t| t.axis == axis)
                    .map(|t| t.id.as_str())
                    .collect();
                let got: Vec<&str> = tasks.iter().map(|t| t.id.as_str()).collect();
                assert_eq!(got, want, "{}", arm.name());
                assert!(!want.is_empty() && want.len() < all.len());
            }
            (None, Some(_)) => assert_eq!(globs, ["put_bottle_on_plate"], "{}", arm.name()),
            (None, None) => assert_eq!(tasks.len(), all.len(), "{}", arm.name()),
        }
    }
    assert!(arms.iter().filter(|a| a.axis.is_some()).count() == 2);
}

#[test]
fn a_folder_refuses_a_command_that_asks_for_another_plan() {
    let dir = std::env::temp_dir().join(format!("sinkbench-plan-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let opts = options(&dir);
    // The first command records its plan; the same plan again passes, whatever the jobs and
    // whether stages overlap.
    sinkbench_bench::experiment_plan::check_or_record(&opts).unwrap();
    let plan = std::fs::read_to_string(opts.out.join("plan.json")).unwrap();
    assert!(plan.contains("\"steps\": 6"), "{plan}");
    assert!(
        plan.contains("\"suites\": [\n    \"compositional.yaml\""),
        "{plan}"
    );
    let mut same = opts.clone();
    same.jobs = 7;
    same.overlap = !opts.overlap;
    sinkbench_bench::experiment_plan::check_or_record(&same).unwrap();
    // Another step count and seed list: refused, naming both, before anything runs.
    let mut other = opts.clone();
    other.steps = 900;
    other.seeds = vec![0, 1];
    let err = format!("{:#}", run(&other, assets(), false).unwrap_err());
    assert!(
        err.contains("steps: the run has 6, this command 900"),
        "{err}"
    );
    assert!(
        err.contains("seeds: the run has [0], this command [0,1]"),
        "{err}"
    );
    assert!(err.contains("hint:"), "{err}");
    assert!(!opts.data.exists(), "nothing ran");
    assert_eq!(
        std::fs::read_to_string(opts.out.join("plan.json")).unwrap(),
        plan
    );
    let _ = std::fs::remove_dir_all(&dir);
}
