//! The tables users read: summary.md and the cargo-bench output, as insta snapshots of fixed
//! trial rows, and the comparison verdicts on known differences.

use std::collections::BTreeMap;

use sinkbench_bench::compare::{bench_table, compare_runs, Verdict};
use sinkbench_bench::policy_spec::PolicySpec;
use sinkbench_bench::results::rows::TrialRow;
use sinkbench_bench::results::summary::markdown;
use sinkbench_tasks::spec::Reference;

fn row(axis: &str, task: &str, trial: u32, score: f64) -> TrialRow {
    TrialRow {
        suite: axis.into(),
        axis: axis.into(),
        split: "unseen".into(),
        task: task.into(),
        task_version: 2,
        trial,
        seed: 1000 + trial as u64,
        policy: "scripted".into(),
        checkpoint: String::new(),
        score,
        success: score == 1.0,
        stage_reached: if score > 0.0 {
            "picked".into()
        } else {
            String::new()
        },
        steps: 60,
        termination: "max_steps".into(),
        parse_rate: None,
        gripper_error_px: None,
        box_precision: None,
        box_recall: None,
        move_agreement: None,
        subtask_agreement: None,
        wall_s: 1.0,
        policy_s: 0.0,
        sim_s: 0.5,
        render_s: 0.4,
        score_s: 0.0,
    }
}

/// Ten trials of two tasks on two axes, with given scores.
fn run(a: [f64; 10], b: [f64; 10]) -> Vec<TrialRow> {
    let mut rows = Vec::new();
    for (k, s) in a.iter().enumerate() {
        rows.push(row("compositional", "put_carrot_on_plate", k as u32, *s));
    }
    for (k, s) in b.iter().enumerate() {
        rows.push(row("new_object", "pick_up_cup", k as u32, *s));
    }
    rows
}

const GOOD: [f64; 10] = [1.0; 10];
const MIXED: [f64; 10] = [1.0, 0.5, 1.0, 0.0, 1.0, 1.0, 0.5, 1.0, 1.0, 0.0];
const BAD: [f64; 10] = [0.0, 0.0, 0.5, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];

#[test]
fn summary_table_snapshot() {
    let mut refs = BTreeMap::new();
    refs.insert(
        "put_carrot_on_plate".to_string(),
        Reference {
            source: "RAD paper".into(),
            trials: 10,
            scores: [("ECoT".to_string(), 4.0), ("RAD".to_string(), 6.5)]
                .into_iter()
                .collect(),
        },
    );
    let runs = vec![
        ("scripted".to_string(), run(GOOD, MIXED)),
        ("random".to_string(), run(BAD, BAD)),
    ];
    insta::assert_snapshot!(markdown(&runs, &refs));
}

#[test]
fn a_run_scored_on_part_of_the_tasks_has_no_mean_over_the_rest() {
    use sinkbench_bench::results::summary::cells;
    // A RAD-A model scored on its axis alone beside a model scored on both.
    let full = run(MIXED, BAD);
    let one_axis: Vec<TrialRow> = run(GOOD, GOOD)
        .into_iter()
        .filter(|r| r.axis == "compositional")
        .collect();
    let runs = vec![("full".to_string(), full), ("rad-a".to_string(), one_axis)];
    let c = cells(&runs);
    let get = |level: &str, axis: &str, run: &str| {
        c.iter()
            .find(|c| c.level == level && c.axis == axis && c.run == run)
            .unwrap()
            .clone()
    };
    let own = get("axis", "compositional", "rad-a");
    assert_eq!((own.n, own.mean), (10, 1.0));
    assert_eq!(get("axis", "new_object", "rad-a").n, 0);
    assert_eq!(
        get("all", "", "rad-a").n,
        0,
        "its mean would be over its axis only"
    );
    let all = get("all", "", "full");
    assert_eq!(all.n, 20);
    assert!((all.mean - (7.0 + 0.5) / 20.0).abs() < 1e-12, "{all:?}");
    let md = markdown(&runs, &BTreeMap::new());
    let all_row = md.lines().find(|l| l.starts_with("| **all** |")).unwrap();
    assert!(all_row.trim_end().ends_with("| - |  |"), "{all_row}");
    // Nor do the power figures compare a mean it lacks.
    let power =
        sinkbench_bench::results::agreement::power_markdown_for(&runs, &[("rad-a", "full")]);
    assert!(
        power.contains("| **compositional** | **all tasks** | 1.00 | 0.70 |"),
        "{power}"
    );
    assert!(
        !power.contains("new_object") && !power.contains("| **all** |"),
        "{power}"
    );
}

#[test]
fn bench_table_snapshot() {
    let base = run(GOOD, GOOD);
    let new = run(GOOD, BAD);
    insta::assert_snapshot!(bench_table(&new, Some(&base)));
}

#[test]
fn comparison_verdicts() {
    let base = run(GOOD, GOOD);
    // Same results: no change anywhere.
    assert!(compare_runs(&base, &base)
        .iter()
        .all(|c| c.verdict == Verdict::NoChange));
    // Ten successes lost on one task: regressed there (McNemar p = 0.002), and overall.
    let cmp = compare_runs(&base, &run(GOOD, BAD));
    let cup = cmp.iter().find(|c| c.name == "pick_up_cup").unwrap();
    assert_eq!(cup.verdict, Verdict::Regressed);
    assert!((cup.p_mcnemar - 2.0 / 1024.0).abs() < 1e-12);
    let carrot = cmp
        .iter()
        .find(|c| c.name == "put_carrot_on_plate")
        .unwrap();
    assert_eq!(carrot.verdict, Verdict::NoChange);
    // Two of ten lost is within noise for ten trials.
    let mut two = GOOD;
    two[0] = 0.0;
    two[1] = 0.0;
    let cmp = compare_runs(&base, &run(GOOD, two));
    assert_eq!(
        cmp.iter()
            .find(|c| c.name == "pick_up_cup")
            .unwrap()
            .verdict,
        Verdict::NoChange
    );
    // And the reverse is an improvement.
    let cmp = compare_runs(&run(GOOD, BAD), &base);
    assert_eq!(cmp.last().unwrap().verdict, Verdict::Improved);
}

#[test]
fn the_verdict_is_on_the_score_even_where_successes_alone_change() {
    // Ten successes become pick-ups (0.5) on one task; on the other, ten failures become nine
    // pick-ups and a success. Overall the score rises by 0.025 while successes fall from 10
    // to 1: McNemar finds that (p = 0.012), but the score has not changed beyond noise, and
    // the verdict is the score's (taking the smaller p would call this an improvement).
    const PICKS: [f64; 10] = [0.5; 10];
    let mut cup = PICKS;
    cup[9] = 1.0;
    let cmp = compare_runs(&run(GOOD, [0.0; 10]), &run(PICKS, cup));
    let all = cmp.last().unwrap();
    assert_eq!((all.successes_a, all.successes_b), (10, 1));
    assert!(
        (all.p_mcnemar - 24.0 / 2048.0).abs() < 1e-12,
        "{}",
        all.p_mcnemar
    );
    assert!((all.change - 0.025).abs() < 1e-12 && all.p_scores > 0.5);
    assert_eq!(all.verdict, Verdict::NoChange);
    let text = sinkbench_bench::compare::render(&cmp, 0.3);
    assert!(
        text.contains("successes: 10 -> 1 of 20 (McNemar p = 0.012)"),
        "{text}"
    );
    // Per task the score moved, and the verdicts follow it.
    let carrot = cmp
        .iter()
        .find(|c| c.name == "put_carrot_on_plate")
        .unwrap();
    assert_eq!(carrot.verdict, Verdict::Regressed);
    let cup = cmp.iter().find(|c| c.name == "pick_up_cup").unwrap();
    assert_eq!(cup.verdict, Verdict::Improved);
}

#[test]
fn unknown_policies_and_missing_checkpoints_are_clear_errors() {
    let e = PolicySpec::new("ecott", None, &[], 30.0)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("unknown policy `ecott`") && e.contains("scripted, zero, random"),
        "{e}"
    );
    let e = PolicySpec::new("ecot", None, &[], 30.0)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("--checkpoint DIR") && e.contains("--policy remote"),
        "{e}"
    );
    let e = PolicySpec::new("replay", None, &[], 30.0)
        .unwrap_err()
        .to_string();
    assert!(e.contains("--checkpoint"), "{e}");
}

#[test]
fn a_report_on_a_folder_without_trials_is_refused_naming_it() {
    let dir = std::env::temp_dir().join(format!("sinkbench-no-trials-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_sinkbench"))
        .arg("report")
        .arg(&dir)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{err}");
    assert!(
        err.contains(&*dir.to_string_lossy()) && err.contains("holds no trials"),
        "{err}"
    );
    assert!(
        !dir.join("report.md").exists(),
        "an empty report was written"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// x columns of the pixels of one colour, split into clusters where a gap of 20 px or more
/// separates them; each cluster's pixel count.
fn colour_clusters(img: &image::RgbImage, colour: [u8; 3]) -> Vec<(u32, usize)> {
    let mut columns = vec![0usize; img.width() as usize];
    for (x, _, p) in img.enumerate_pixels() {
        if p.0 == colour {
            columns[x as usize] += 1;
        }
    }
    let mut clusters: Vec<(u32, usize)> = Vec::new();
    let mut last: Option<u32> = None;
    for (x, &n) in columns.iter().enumerate() {
        if n == 0 {
            continue;
        }
        match last {
            Some(l) if x as u32 - l < 20 => clusters.last_mut().unwrap().1 += n,
            _ => clusters.push((x as u32, n)),
        }
        last = Some(x as u32);
    }
    clusters
}

#[test]
fn axis_plots_draw_each_runs_mean_as_a_bar_with_its_interval() {
    let dir = std::env::temp_dir().join(format!("sinkbench-plots-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let runs = vec![
        ("good".to_string(), run(GOOD, BAD)),
        ("bad".to_string(), run(BAD, GOOD)),
    ];
    let files = sinkbench_bench::results::plots::write_axis_plots(&dir, "axes", &runs).unwrap();
    assert_eq!(files.len(), 2);
    let png = image::open(&files[0]).unwrap().to_rgb8();
    // The first run's bars are blue, the second's orange; groups run compositional, new
    // object, all from left to right. A bar's pixel count follows its height.
    let blue = colour_clusters(&png, [0, 114, 178]);
    let orange = colour_clusters(&png, [230, 159, 0]);
    assert!(blue.len() >= 3 && orange.len() >= 3, "{blue:?} {orange:?}");
    assert!(
        blue[0].1 > 8 * blue[1].1,
        "good: 1.0 on compositional, 0.05 on new_object: {blue:?}"
    );
    assert!(
        orange[1].1 > 8 * orange[0].1,
        "bad: the reverse: {orange:?}"
    );
    assert!(
        blue[0].0 < orange[0].0 && orange[0].0 < blue[1].0,
        "bars side by side per group"
    );
    let svg = std::fs::read_to_string(&files[1]).unwrap();
    for label in [
        "compositional",
        "new object",
        "all",
        "good",
        "bad",
        "95% interval",
    ] {
        assert!(svg.contains(label), "the SVG lacks `{label}`");
    }
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn the_score_axis_fits_low_scores_and_a_run_without_aggregates_gets_no_bar() {
    let dir = std::env::temp_dir().join(format!("sinkbench-plots-low-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let blue_pixels = |stem: &str, runs: &[(String, Vec<TrialRow>)]| {
        let files = sinkbench_bench::results::plots::write_axis_plots(&dir, stem, runs).unwrap();
        let png = image::open(&files[0]).unwrap().to_rgb8();
        let svg = std::fs::read_to_string(&files[1]).unwrap();
        let n: usize = colour_clusters(&png, [0, 114, 178])
            .iter()
            .map(|c| c.1)
            .sum();
        (n, svg)
    };
    let low = ("low".to_string(), run(BAD, BAD));
    let (alone, _) = blue_pixels("alone", std::slice::from_ref(&low));
    let (beside, _) = blue_pixels("beside", &[low.clone(), ("good".into(), run(GOOD, GOOD))]);
    assert!(
        alone > 2 * beside,
        "a 0.05 bar fills more of a 0.3 axis than of 1.2: {alone} {beside}"
    );
    // A model scored on one of an axis's tasks (the scaling study's) has no axis mean, so no
    // bar or legend.
    let spoon = |s: f64| (0..10).map(move |k| row("compositional", "put_spoon_on_towel", k, s));
    let mut two_tasks = low.1.clone();
    two_tasks.extend(spoon(0.0));
    let one_task: Vec<TrialRow> = spoon(1.0).collect();
    let (_, svg) = blue_pixels(
        "scaled",
        &[("low".into(), two_tasks), ("scaled-x2".into(), one_task)],
    );
    assert!(svg.contains("low") && !svg.contains("scaled-x2"), "{svg}");
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn the_report_scores_agreement_with_the_paper_and_the_trials_a_difference_needs() {
    use sinkbench_bench::results::agreement::{
        agreement_markdown, paired_scores, power_markdown, reference_key,
    };
    let mut ecot = run(MIXED, BAD);
    for r in &mut ecot {
        r.policy = "ecot".into();
    }
    let runs = vec![
        ("ecot-s0".to_string(), ecot),
        ("rad-a-s0".to_string(), run(GOOD, BAD)),
    ];
    let keys: Vec<Option<String>> = runs
        .iter()
        .map(|(l, rows)| reference_key(l, rows, None))
        .collect();
    assert_eq!(keys, [Some("ECoT".to_string()), Some("RAD-A".to_string())]);
    let reference = |ecot: f64, rad_a: f64| Reference {
        source: "test".into(),
        trials: 10,
        scores: BTreeMap::from([("ECoT".to_string(), ecot), ("RAD-A".to_string(), rad_a)]),
    };
    let refs = BTreeMap::from([
        ("put_carrot_on_plate".to_string(), reference(6.0, 9.0)),
        ("pick_up_cup".to_string(), reference(2.0, 3.0)),
    ]);
    let pairs = paired_scores(&runs, &keys, &refs);
    // ECoT: sim 0.70 and 0.05 against the paper's 0.6 and 0.2, in the same order.
    assert_eq!(pairs[0].tasks.len(), 2);
    let carrot = pairs[0]
        .tasks
        .iter()
        .find(|p| p.task == "put_carrot_on_plate")
        .unwrap();
    assert!(
        (carrot.sim - 0.7).abs() < 1e-12 && (carrot.real - 0.6).abs() < 1e-12,
        "{carrot:?}"
    );
    let md = agreement_markdown(&runs, &keys, &refs);
    assert!(md.contains("| ecot-s0 | ECoT | 2 | 1.00 | 0.000 |"), "{md}");
    let power = power_markdown(&runs);
    // 0.70 against 1.00 on the carrot: 0.3 apart; 0.05 and 0.05 on the cup: no difference.
    let n = sinkbench_bench::stats::trials_for_power(0.7, 1.0).unwrap();
    assert!(
        power.contains(&format!("| 0.70 | 1.00 | -0.30 | {n} |")),
        "{power}"
    );
    assert!(power.contains("| 0.05 | 0.05 | +0.00 | - |"), "{power}");
}

#[test]
fn arms_are_compared_seed_by_seed_on_the_same_trials_and_their_reasoning_averaged() {
    use sinkbench_bench::results::arms::{
        compare_arms, comparisons_markdown, pooled_pairs, ArmRuns,
    };
    use sinkbench_bench::results::reasoning::{reasoning_comparisons_markdown, reasoning_markdown};
    let reasoning = |mut rows: Vec<TrialRow>, px: f64| {
        for r in &mut rows {
            r.parse_rate = Some(1.0);
            r.gripper_error_px = Some(px);
        }
        rows
    };
    // ECoT: seeds 0 and 1; RAD: seeds 0, 1 and 2 (seed 2 has no ECoT partner).
    let mut ecot = ArmRuns {
        name: "ecot".into(),
        seeds: vec![
            (0, reasoning(run(MIXED, BAD), 20.0)),
            (1, reasoning(run(BAD, BAD), 40.0)),
        ],
    };
    let rad = ArmRuns {
        name: "rad".into(),
        seeds: vec![
            (0, reasoning(run(GOOD, BAD), 10.0)),
            (1, reasoning(run(GOOD, MIXED), 10.0)),
            (2, reasoning(run(BAD, BAD), 10.0)),
        ],
    };
    // One ECoT trial's gripper 5,000 px off (a point far outside the frame): the median
    // over trials stays 30 px where the mean would be 154.
    ecot.seeds[1].1[0].gripper_error_px = Some(5000.0);
    let pairs = pooled_pairs(&ecot, &rad);
    assert_eq!(pairs.len(), 40, "2 shared seeds x 2 tasks x 10 trials");
    assert!(pairs
        .iter()
        .all(|(a, b)| a.task == b.task && a.trial == b.trial && a.seed == b.seed));
    let cmp = compare_arms(&ecot, &rad);
    let all = cmp.iter().find(|c| c.level == "all").unwrap();
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let (m, b, g) = (mean(&MIXED), mean(&BAD), mean(&GOOD));
    assert!(
        (all.mean_a - (m + b + b + b) / 4.0).abs() < 1e-12,
        "{all:?}"
    );
    assert!(
        (all.mean_b - (g + b + g + m) / 4.0).abs() < 1e-12,
        "{all:?}"
    );
    // The carrot task: ten pairs 1.0 against BAD's scores on seed 1, and against MIXED's on
    // seed 0: RAD wins clearly.
    let carrot = cmp
        .iter()
        .find(|c| c.name == "compositional · put_carrot_on_plate")
        .unwrap();
    assert_eq!(carrot.n, 20);
    assert!(carrot.p_scores < 0.01 && carrot.change > 0.0, "{carrot:?}");
    // The cup task: one seed ties, the other favours RAD by MIXED's 0.65 over 0.05.
    assert!(cmp
        .iter()
        .any(|c| c.level == "axis" && c.name == "new_object · unseen"));
    let md = comparisons_markdown(&[ecot.clone(), rad.clone()], &[("rad", "ecot")]);
    assert!(md.contains("**rad** against **ecot**"), "{md}");
    let r = reasoning_markdown(&[ecot.clone(), rad.clone()]);
    // ECoT's gripper error over its 40 trials: half at 20 px, half at 40 px (one far off).
    assert!(r.contains("| ecot | **all** | 40 | 1.00 | 30.0 |"), "{r}");
    assert!(r.contains("| rad | **all** | 60 | 1.00 | 10.0 |"), "{r}");
    // Compared on the 40 shared trials (RAD's seed 2 has no partner): medians 30 px against
    // 10, RAD closer on every pair (sign test); the same parse rate, no difference; no MOVE scores. An
    // arm that does not reason is left out of the comparisons.
    let openvla = ArmRuns {
        name: "openvla".into(),
        seeds: vec![(0, run(MIXED, BAD))],
    };
    let rc = reasoning_comparisons_markdown(
        &[ecot, rad, openvla],
        &[("rad", "ecot"), ("ecot", "openvla")],
    );
    assert!(
        rc.contains("| **all** | 40 | 1.00 → 1.00 (p 1.000) | 30.0 → 10.0 (p 0.000) | - | - |"),
        "{rc}"
    );
    assert!(
        rc.contains("| compositional · unseen | 20 | 1.00 → 1.00 (p 1.000) | 30.0 → 10.0 (p 0.000) | - | - |"),
        "{rc}"
    );
    assert!(!rc.contains("**ecot** against **openvla**"), "{rc}");
}

#[test]
fn the_scaling_table_scores_each_model_on_the_scaled_tasks_trials_only() {
    use sinkbench_bench::results::scaling::{scaling_markdown, ScalingRun};
    // The 1x model was evaluated on every task; only the tape task's trials count.
    let mut main: Vec<TrialRow> = (0..4)
        .map(|k| row("new_object", "pick_up_tape", k, 0.0))
        .collect();
    main.extend((0..4).map(|k| row("new_object", "pick_up_cup", k, 1.0)));
    main[0].score = 1.0;
    let scaled: Vec<TrialRow> = (0..4)
        .map(|k| {
            row(
                "new_object",
                "pick_up_tape",
                k,
                [1.0, 1.0, 0.5, 0.0][k as usize],
            )
        })
        .collect();
    // A trial whose policy failed scored nothing, and is counted: the columns stay paired.
    let mut scaled = scaled;
    scaled[3].termination = "policy_error: invalid action".into();
    let tasks = ["pick_up_tape".to_string()].into_iter().collect();
    let md = scaling_markdown(
        "pick up the tape",
        &tasks,
        &[
            ScalingRun {
                recipe: "rad".into(),
                factor: 6.0,
                videos: 240,
                rows: &scaled,
            },
            ScalingRun {
                recipe: "rad".into(),
                factor: 1.0,
                videos: 40,
                rows: &main,
            },
        ],
    );
    assert!(md.contains("| recipe | 1x | 6x |"), "{md}");
    // 1x: one success in 4 (Wilson interval); 6x: mean 0.625 (bootstrap).
    let (lo, hi) = sinkbench_bench::stats::wilson(1.0, 4, 1.959964);
    assert!(
        md.contains(&format!(
            "| rad | 0.25 [{lo:.2}, {hi:.2}], n=4, 40 videos | 0.62"
        )),
        "{md}"
    );
    assert!(md.contains("n=4 (1 failed), 240 videos |"), "{md}");
}
