//! `sinkbench collect`: robot and hand datasets in LeRobot's layout, read back by pyarrow (as
//! Python loaders read them) and by the project's reader; the same seed gives the same bytes
//! on any number of jobs, and an interrupted collection resumes to the same dataset.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use common::assets;
use sinkbench_bench::collect::{collect, CollectOptions};
use sinkbench_bench::dataset::read::Dataset;
use sinkbench_bench::dataset::DatasetKind;
use sinkbench_bench::trial::EmbodimentKind;
use sinkbench_policies::ecot::parse_chain;

fn options(embodiment: EmbodimentKind, tasks: &[&str]) -> CollectOptions {
    CollectOptions {
        suites: vec![PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../tasks/train/robot.yaml")],
        tasks: tasks.iter().map(|t| t.to_string()).collect(),
        embodiment,
        episodes_per_task: 2,
        max_attempts: 4,
        seed: 1000,
        track_noise_px: 1.5,
        track_noise_m: 0.002,
        grip_rise: 0.0,
        action_noise: 0.0,
        deliberate_miss: 0.0,
        misaim: 0.0,
        task_episodes: Default::default(),
    }
}

/// One robot episode of picking up the carrot, without tracking noise: the recorded states
/// are the arm's own.
fn one_untracked_carrot() -> CollectOptions {
    CollectOptions {
        episodes_per_task: 1,
        track_noise_m: 0.0,
        track_noise_px: 0.0,
        ..options(EmbodimentKind::Robot, &["train_pick_up_carrot"])
    }
}

fn out(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("sinkbench-datasets-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// Every file under `root`, with its bytes, sorted by path.
fn files(root: &Path) -> Vec<(PathBuf, Vec<u8>)> {
    let mut out = Vec::new();
    let mut stack = vec![root.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                out.push((
                    p.strip_prefix(root).unwrap().to_path_buf(),
                    std::fs::read(&p).unwrap(),
                ));
            }
        }
    }
    out.sort();
    out
}

/// Fails naming the files that differ between two folders.
fn assert_same(a: &Path, b: &Path, what: &str) {
    let (fa, fb) = (files(a), files(b));
    let names = |f: &[(PathBuf, Vec<u8>)]| f.iter().map(|(p, _)| p.clone()).collect::<Vec<_>>();
    assert_eq!(names(&fa), names(&fb), "{what}: other files");
    let differ: Vec<_> = fa
        .iter()
        .zip(&fb)
        .filter(|(x, y)| x.1 != y.1)
        .map(|(x, _)| x.0.display().to_string())
        .collect();
    assert!(differ.is_empty(), "{what}: {differ:?} differ");
}

fn pyarrow_check(dir: &Path, kind: &str) {
    let script = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../tests/python/check_dataset.py");
    let o = Command::new("python3")
        .arg(&script)
        .arg(dir)
        .arg(kind)
        .output()
        .expect("python3 runs (scripts/test.sh installs pyarrow)");
    assert!(
        o.status.success() && String::from_utf8_lossy(&o.stdout).trim() == "ok",
        "pyarrow check failed:\n{}\n{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
}

#[test]
fn a_robot_dataset_reads_back_is_deterministic_and_resumes_to_the_same_bytes() {
    let opts = options(
        EmbodimentKind::Robot,
        &["train_pick_up_carrot", "train_put_salt_on_plate"],
    );
    let a = out("robot-a");
    let s = collect(&opts, assets(), 2, None, &a).unwrap();
    assert!(s.complete);
    assert_eq!(s.episodes, 4, "{s:?}");
    pyarrow_check(&a, "robot");

    let ds = Dataset::open(&a).unwrap();
    assert_eq!(ds.kind, DatasetKind::Robot);
    assert_eq!(ds.tasks.len(), 2);
    let carrot = ds
        .episodes
        .iter()
        .position(|e| e.sinkbench_task == "train_pick_up_carrot")
        .unwrap();
    let ep = ds.episode(carrot).unwrap();
    assert_eq!(ep.task_id, "train_pick_up_carrot");
    assert_eq!(ep.frames.len(), ds.episodes[0].length);
    for f in &ep.frames {
        assert!(f.action.is_some());
        let chain = parse_chain(&f.reasoning).reasoning;
        assert_eq!(chain.movement.as_deref(), Some(f.movement.as_str()));
        if f.gripper_px != [-1, -1] {
            assert_eq!(chain.gripper, Some(vec![f.gripper_px]));
        }
    }
    // The expert closes its gripper and lifts: the actions say so.
    assert!(ep.frames.iter().any(|f| f.action.unwrap()[6] == 0.0));
    assert!(ep.frames.iter().any(|f| f.action.unwrap()[2] > 0.005));

    // Interrupted after one trial on one job, then resumed: the same bytes.
    let b = out("robot-b");
    let first = collect(&opts, assets(), 1, Some(1), &b).unwrap();
    assert!(!first.complete && first.trials_run == 1);
    assert!(!b.join("meta/info.json").exists());
    let rest = collect(&opts, assets(), 1, None, &b).unwrap();
    assert!(rest.complete);
    assert_eq!(rest.trials_run + 1, s.trials_run);
    assert_same(&a, &b, "the resumed collection on 1 job");
    // Run again: nothing to do, nothing changed.
    let again = collect(&opts, assets(), 2, None, &b).unwrap();
    assert_eq!(again.trials_run, 0);
    assert_same(&a, &b, "a collection run again");
    // Other settings on the same folder are refused, not mixed in.
    let mut other = opts.clone();
    other.seed = 7;
    let err = collect(&other, assets(), 1, None, &b).unwrap_err();
    assert!(format!("{err:#}").contains("other settings"), "{err:#}");
    let _ = std::fs::remove_dir_all(&a);
    let _ = std::fs::remove_dir_all(&b);
}

#[test]
fn a_hand_dataset_has_no_actions_and_labels_from_the_tracked_hand() {
    let opts = options(EmbodimentKind::Hand, &["train_put_potato_on_towel"]);
    let d = out("hand");
    let s = collect(&opts, assets(), 2, None, &d).unwrap();
    assert!(s.complete && s.episodes == 2, "{s:?}");
    pyarrow_check(&d, "hand");
    let ds = Dataset::open(&d).unwrap();
    assert_eq!(ds.kind, DatasetKind::Hand);
    assert!(ds.info["features"].get("action").is_none());
    let ep = ds.episode(1).unwrap();
    assert!(ep.frames.iter().all(|f| f.action.is_none()));
    // The pinch closes on the potato and the hand rises: the tracked state shows both, and
    // MOVE says so somewhere.
    assert!(ep.frames.iter().any(|f| f.state[6] < 0.9));
    assert!(ep.frames.iter().any(|f| f.movement.contains("up")));
    assert!(
        ep.frames
            .iter()
            .filter(|f| f.gripper_px != [-1, -1])
            .count()
            > ep.frames.len() / 2
    );
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_task_given_its_own_count_gets_that_many_episodes() {
    let mut opts = options(
        EmbodimentKind::Hand,
        &["train_put_potato_on_towel", "train_pick_up_carrot"],
    );
    opts.episodes_per_task = 1;
    opts.max_attempts = 3;
    // A task outside the collection is refused before anything runs.
    let mut bad = opts.clone();
    bad.task_episodes.insert("train_no_such_task".into(), 3);
    let d = out("counts");
    let err = collect(&bad, assets(), 2, None, &d)
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("train_no_such_task") && err.contains("hint"),
        "{err}"
    );
    assert!(!d.join("collect.json").exists());
    // Without counts, collect.json reads as it did before the option existed.
    let plain = out("counts-plain");
    collect(&opts, assets(), 2, Some(0), &plain).unwrap();
    let text = std::fs::read_to_string(plain.join("collect.json")).unwrap();
    assert!(!text.contains("task_episodes"), "{text}");

    opts.task_episodes.insert("train_pick_up_carrot".into(), 3);
    assert_eq!(opts.attempts_for("train_pick_up_carrot"), 8);
    assert_eq!(opts.attempts_for("train_put_potato_on_towel"), 3);
    let s = collect(&opts, assets(), 2, None, &d).unwrap();
    assert!(s.complete, "{s:?}");
    assert_eq!(s.tasks["train_pick_up_carrot"].kept, 3, "{s:?}");
    assert_eq!(s.tasks["train_put_potato_on_towel"].kept, 1, "{s:?}");
    let ds = Dataset::open(&d).unwrap();
    let per = |id: &str| {
        ds.episodes
            .iter()
            .filter(|e| e.sinkbench_task == id)
            .count()
    };
    assert_eq!(
        (
            per("train_pick_up_carrot"),
            per("train_put_potato_on_towel")
        ),
        (3, 1)
    );
    let _ = std::fs::remove_dir_all(&d);
    let _ = std::fs::remove_dir_all(&plain);
}

#[test]
fn action_noise_is_executed_and_the_labels_stay_the_experts() {
    let mut opts = one_untracked_carrot();
    let clean_dir = out("noise-clean");
    collect(&opts, assets(), 2, None, &clean_dir).unwrap();
    opts.action_noise = 0.004;
    let noisy_dir = out("noise-noisy");
    let s = collect(&opts, assets(), 2, None, &noisy_dir).unwrap();
    assert!(
        s.complete && s.episodes == 1,
        "the expert corrects the noise: {s:?}"
    );
    let text = |d: &Path| std::fs::read_to_string(d.join("collect.json")).unwrap();
    assert!(!text(&clean_dir).contains("action_noise"));
    assert!(text(&noisy_dir).contains("\"action_noise\": 0.004"));

    let first = |d: &Path| Dataset::open(d).unwrap().episode(0).unwrap();
    let (clean, noisy) = (first(&clean_dir), first(&noisy_dir));
    // The close: the label is the expert's, the gripper shut and no translation, exactly.
    let closes = |frames: &[sinkbench_bench::dataset::FrameRow]| -> Vec<usize> {
        (0..frames.len() - 1)
            .filter(|&k| {
                let a = frames[k].action.unwrap();
                a[6] == 0.0 && a[..3] == [0.0; 3]
            })
            .collect()
    };
    let (cc, nc) = (closes(&clean.frames), closes(&noisy.frames));
    assert!(!cc.is_empty() && !nc.is_empty(), "{cc:?} {nc:?}");
    // What the arm did over those frames: still for the clean expert, moved by the noise.
    let mean_motion = |frames: &[sinkbench_bench::dataset::FrameRow], at: &[usize]| {
        at.iter()
            .map(|&k| {
                let (a, b) = (frames[k].state, frames[k + 1].state);
                ((0..3).map(|i| (b[i] - a[i]).powi(2)).sum::<f32>()).sqrt() as f64
            })
            .sum::<f64>()
            / at.len() as f64
    };
    let (mc, mn) = (
        mean_motion(&clean.frames, &cc),
        mean_motion(&noisy.frames, &nc),
    );
    assert!(
        mn > 0.002 && mn > 3.0 * mc,
        "motion at the close: clean {mc} m, noisy {mn} m"
    );
    let _ = std::fs::remove_dir_all(&clean_dir);
    let _ = std::fs::remove_dir_all(&noisy_dir);
}

/// The carrot episode collected plainly and with one expert variant at chance 1 (`option`,
/// as collect.json names it, set by `vary`): both kept, the same layout.
fn plain_and_varied(
    option: &str,
    vary: impl FnOnce(&mut CollectOptions),
) -> (
    sinkbench_bench::dataset::Episode,
    sinkbench_bench::dataset::Episode,
) {
    let mut opts = one_untracked_carrot();
    let plain_dir = out(&format!("{option}-plain"));
    collect(&opts, assets(), 2, None, &plain_dir).unwrap();
    vary(&mut opts);
    let varied_dir = out(&format!("{option}-varied"));
    let s = collect(&opts, assets(), 2, None, &varied_dir).unwrap();
    assert!(
        s.complete && s.episodes == 1,
        "the variant episode is kept: {s:?}"
    );
    let text = std::fs::read_to_string(varied_dir.join("collect.json")).unwrap();
    assert!(text.contains(&format!("\"{option}\": 1.0")), "{text}");
    let first = |d: &Path| Dataset::open(d).unwrap().episode(0).unwrap();
    let (plain, varied) = (first(&plain_dir), first(&varied_dir));
    assert_eq!(plain.seed, varied.seed);
    let _ = std::fs::remove_dir_all(&plain_dir);
    let _ = std::fs::remove_dir_all(&varied_dir);
    (plain, varied)
}

/// The state of the first frame whose action closes the gripper.
fn first_close(frames: &[sinkbench_bench::dataset::FrameRow]) -> [f32; 7] {
    frames
        .iter()
        .find(|f| f.action.unwrap()[6] == 0.0)
        .map(|f| f.state)
        .expect("a frame that closes the gripper")
}

/// Horizontal distance between two states' end-effector positions (m).
fn horizontal(a: &[f32; 7], b: &[f32; 7]) -> f32 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

#[test]
fn a_deliberate_miss_is_left_out_and_its_recovery_kept() {
    let (plain, miss) = plain_and_varied("deliberate_miss", |o| o.deliberate_miss = 1.0);
    // The same layout, the same step limit: the miss's steps are what is missing.
    assert!(
        miss.frames.len() + 5 < plain.frames.len(),
        "{} frames against {}",
        miss.frames.len(),
        plain.frames.len()
    );
    // It begins with the fingers shut on nothing, and the label is to open them, still.
    let f0 = &miss.frames[0];
    assert!(f0.state[6] < 0.2, "gripper opening {}", f0.state[6]);
    let a0 = f0.action.unwrap();
    assert!(a0[6] == 1.0 && a0[..3] == [0.0; 3], "{a0:?}");
    // Shut higher than the true grasp closes: over the toy, not on it.
    let plain_grasp = first_close(&plain.frames)[2];
    assert!(
        f0.state[2] > plain_grasp + 0.01,
        "missed at {} m, grasped at {plain_grasp} m",
        f0.state[2]
    );
    // And then the toy is grasped after all: a later close at about the true height.
    let regrasp = first_close(&miss.frames)[2];
    assert!(
        (regrasp - plain_grasp).abs() < 0.01,
        "regrasped at {regrasp} m, grasped at {plain_grasp} m"
    );
}

#[test]
fn a_misaimed_approach_is_left_out_and_its_correction_kept() {
    let (plain, aim) = plain_and_varied("misaim", |o| o.misaim = 1.0);
    let grasp = first_close(&plain.frames);
    // It begins above the wrong spot, 15 to 40 mm beside the grasp, fingers open, high over
    // the toy: the approach that brought it there is left out.
    let f0 = &aim.frames[0];
    let aside = horizontal(&f0.state, &grasp);
    assert!((0.012..0.045).contains(&aside), "begins {aside} m aside");
    assert!(f0.state[6] > 0.9, "gripper opening {}", f0.state[6]);
    assert!(
        f0.state[2] > grasp[2] + 0.05,
        "begins at {} m, grasps at {} m",
        f0.state[2],
        grasp[2]
    );
    // Its first action moves it over the toy, level.
    let a0 = f0.action.unwrap();
    let to = [grasp[0] - f0.state[0], grasp[1] - f0.state[1]];
    let along = (a0[0] * to[0] + a0[1] * to[1]) / (a0[0].hypot(a0[1]) * aside);
    assert!(along > 0.95, "first action {a0:?} against the way {to:?}");
    assert!(a0[2].abs() < 0.005 && a0[6] == 1.0, "{a0:?}");
    // And it closes where the true grasp closes.
    let regrasp = first_close(&aim.frames);
    let off = horizontal(&regrasp, &grasp);
    assert!(off < 0.005, "closed {off} m from the true grasp");
    assert!((regrasp[2] - grasp[2]).abs() < 0.005);
}
