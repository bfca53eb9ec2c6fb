//! The evaluation runner: results independent of --jobs, a killed run resumed equals an
//! uninterrupted one, a failing policy fails only its trials, remote policies lose no trial
//! under injected faults, and reasoning scores mean what they say.

mod common;
mod loopback;
mod ws_loopback;

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use common::assets;
use loopback::{serve, Behaviour};
use sinkbench_bench::policy_spec::{ModelSettings, PolicySpec};
use sinkbench_bench::results::rows::{read_rows, TIME_COLUMNS};
use sinkbench_bench::runner::{evaluate, select_tasks, EvalOptions};
use sinkbench_bench::trial::{run_trial, RenderMode, TrialConfig};
use sinkbench_policies::expert::ExpertPolicy;
use sinkbench_policies::{EpisodeInfo, Observation, Policy, PolicyId, Step};

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../tests/fixtures/tasks")
        .join(name)
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("sinkbench-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn options(out: PathBuf, jobs: usize, trials: u32) -> EvalOptions {
    EvalOptions {
        suites: vec![fixture("runner.yaml")],
        tasks: vec![],
        trials,
        seed: 3,
        jobs,
        out,
        resume: false,
        shard: None,
        trial: TrialConfig {
            render: RenderMode::Never,
            ..Default::default()
        },
        args: vec![],
    }
}

/// trials.csv without its time columns.
fn timeless(path: &Path) -> String {
    std::fs::read_to_string(path.join("trials.csv"))
        .unwrap()
        .lines()
        .map(|l| {
            let cols: Vec<&str> = l.split(',').collect();
            cols[..cols.len() - TIME_COLUMNS].join(",")
        })
        .collect::<Vec<_>>()
        .join("\n")
}

fn sorted_lines(path: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .map(String::from)
        .collect();
    v.sort();
    v
}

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
    // Without --resume an existing run is refused, not overwritten.
    let e = evaluate(&options(a.clone(), 1, 2), &scripted, assets()).unwrap_err();
    assert!(e.to_string().contains("--resume"), "{e}");
    // Resuming another run's folder is refused: another run seed, another checkpoint.
    let mut seed4 = again.clone();
    seed4.seed = 4;
    let e = evaluate(&seed4, &scripted, assets()).unwrap_err();
    assert!(e.to_string().contains("--seed 4"), "{e}");
    let rising = ModelSettings {
        grip_rise: 0.002,
        ..ModelSettings::default()
    };
    let variant = PolicySpec::with_model("scripted", None, &[], 30.0, &rising).unwrap();
    let e = evaluate(&again, &variant, assets()).unwrap_err();
    assert!(e.to_string().contains("grip-rise 0.002 m"), "{e}");
    assert_eq!(
        std::fs::read_to_string(a.join("trials.csv")).unwrap(),
        before,
        "a refused resume leaves the run as it was"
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

fn remote_options(out: PathBuf) -> EvalOptions {
    EvalOptions {
        suites: vec![fixture("runner_remote.yaml")],
        trial: TrialConfig::default(),
        ..options(out, 1, 2)
    }
}

#[test]
fn a_failing_policy_fails_only_its_trials() {
    // Requests 5 to 7 (step 1 of the second trial, and its two retries) get a NaN; every
    // other request is answered.
    let s = serve(|n| {
        if (5..=7).contains(&n) {
            Behaviour::NotFinite
        } else {
            Behaviour::Act([0.0; 7])
        }
    });
    let spec = PolicySpec::new("remote", None, std::slice::from_ref(&s.url), 5.0).unwrap();
    let out = tmp("failing");
    let r = evaluate(&remote_options(out.clone()), &spec, assets()).unwrap();
    assert_eq!(r.rows.len(), 6, "no trial lost");
    assert_eq!(r.failed, 1);
    let bad: Vec<_> = r.rows.iter().filter(|r| r.failed()).collect();
    assert!(
        bad[0].termination.contains("component 1 is NaN"),
        "{}",
        bad[0].termination
    );
    assert_eq!(bad[0].steps, 1, "failed at its second step");
    for row in r.rows.iter().filter(|r| !r.failed()) {
        assert_eq!((row.steps, row.termination.as_str()), (4, "max_steps"));
    }
}

#[test]
fn a_suite_over_flaky_servers_loses_no_trial() {
    // A whole shipped suite, one trial per task, over two servers: one fails every third
    // request and stalls past the timeout on the tenth; the other answers. Retries and
    // failover recover every request.
    let flaky = serve(|n| match n {
        10 => Behaviour::Stall(Duration::from_secs(4)),
        n if n % 3 == 0 => Behaviour::Fail,
        _ => Behaviour::Act([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0]),
    });
    let good = serve(|_| {
        Behaviour::ActWithText(
            [0.0; 7],
            "TASK: pick up. MOVE: stop GRIPPER POSITION: [10, 20]",
        )
    });
    let urls = vec![flaky.url.clone(), good.url.clone()];
    let spec = PolicySpec::new("remote", None, &urls, 1.0).unwrap();
    let out = tmp("flaky");
    let suite = Path::new(env!("CARGO_MANIFEST_DIR")).join("../tasks/new_scene.yaml");
    let opts = EvalOptions {
        suites: vec![suite.clone()],
        trial: TrialConfig::default(),
        ..options(out.clone(), 2, 1)
    };
    let r = evaluate(&opts, &spec, assets()).unwrap();
    let n = select_tasks(&[suite], &[], assets()).unwrap().len();
    assert!(n >= 10);
    assert_eq!(r.rows.len(), n, "one row per task");
    assert_eq!(
        r.failed,
        0,
        "{:?}",
        r.rows.iter().map(|r| &r.termination).collect::<Vec<_>>()
    );
    assert!(flaky.requests.load(std::sync::atomic::Ordering::SeqCst) > 0);
    // Reasoning sent with the reply is parsed into steps.jsonl, and scored.
    let steps = std::fs::read_to_string(out.join("steps.jsonl")).unwrap();
    assert!(steps.contains("\"movement\":\"stop\""));
    assert!(r.rows.iter().all(|r| r.parse_rate.is_some()));
}

/// The expert with its gripper point and boxes moved 20 px to the right.
struct Shifted(ExpertPolicy);

impl Policy for Shifted {
    fn id(&self) -> PolicyId {
        PolicyId {
            name: "shifted".into(),
            checkpoint: None,
        }
    }
    fn needs_privileged(&self) -> bool {
        true
    }
    fn reasons(&self) -> bool {
        true
    }
    fn reset(&mut self, ep: &EpisodeInfo) -> sinkbench_policies::error::Result<()> {
        self.0.reset(ep)
    }
    fn act(&mut self, obs: &Observation) -> sinkbench_policies::error::Result<Step> {
        let mut s = self.0.act(obs)?;
        let r = s.reasoning.as_mut().unwrap();
        for g in r.gripper.iter_mut().flatten() {
            g[0] += 20;
        }
        for b in r.visible_objects.iter_mut().flatten() {
            b.bbox[0] += 20;
            b.bbox[2] += 20;
        }
        s.raw_text = None;
        Ok(s)
    }
}

#[test]
fn reasoning_scores_are_perfect_for_the_expert_and_track_a_shift() {
    // A suite task whose objects the camera sees: the bottle in front of the sink, the plate in it.
    let suite = Path::new(env!("CARGO_MANIFEST_DIR")).join("../tasks/compositional.yaml");
    let tasks = select_tasks(&[suite], &["put_bottle_on_plate".into()], assets()).unwrap();
    let config = TrialConfig::default();
    let mut expert = ExpertPolicy::default();
    let e = run_trial(&tasks[0], assets(), &config, 0, 0, &mut expert).unwrap();
    let er = e.reasoning.unwrap();
    assert_eq!(er.parse_rate, 1.0);
    assert_eq!(er.gripper_error_px, Some(0.0));
    assert_eq!((er.box_precision, er.box_recall), (Some(1.0), Some(1.0)));
    assert_eq!(er.subtask_agreement, Some(1.0));
    assert!(er.move_agreement.unwrap() > 0.5, "{er:?}");
    // The bottle is about 45 px wide in the policy image: shifted by 20 px its box no longer
    // overlaps by half; the wider plate's still does.
    let mut shifted = Shifted(ExpertPolicy::default());
    let s = run_trial(&tasks[0], assets(), &config, 0, 0, &mut shifted).unwrap();
    let sr = s.reasoning.unwrap();
    assert_eq!(sr.gripper_error_px, Some(20.0));
    assert!(
        sr.box_recall.unwrap() < 1.0 && sr.box_precision.unwrap() < 1.0,
        "{sr:?}"
    );
    assert_eq!(
        sr.subtask_agreement,
        Some(1.0),
        "the subtask is not shifted"
    );
    assert_eq!(s.score.score, e.score.score, "the actions are the expert's");
}

#[test]
fn demonstrations_export_with_their_images() {
    let scripted = PolicySpec::new("scripted", None, &[], 30.0).unwrap();
    let out = tmp("images");
    let mut opts = options(out.clone(), 1, 1);
    opts.tasks = vec!["run_pick_cube".into()];
    opts.trial = TrialConfig {
        keep_images: true,
        ..TrialConfig::default()
    };
    let r = evaluate(&opts, &scripted, assets()).unwrap();
    let dir = out.join("images/run_pick_cube/trial000");
    let n = std::fs::read_dir(&dir).unwrap().count();
    assert_eq!(n as u32, r.rows[0].steps, "one image per step");
    let img = image::open(dir.join("step000.png")).unwrap().to_rgb8();
    assert_eq!(img.dimensions(), (256, 256));
    let first = img.get_pixel(0, 0);
    assert!(img.pixels().any(|p| p != first), "a blank image");
    // Each image's step has its record, with the action and the expert's chain.
    let steps = std::fs::read_to_string(out.join("steps.jsonl")).unwrap();
    assert_eq!(steps.lines().count(), n);
    assert!(
        steps.contains("\"subtask\":\"reach the green block\""),
        "{}",
        &steps[..300]
    );
}

/// `--policy ecot --checkpoint tests/fixtures/tiny-ecot`: the in-process model (a tiny
/// checkpoint of the real architecture) drives a whole task through the runner, and its
/// reasoning, parsed and scored against the renderer's truth, lands in steps.jsonl.
#[test]
fn an_in_process_ecot_checkpoint_evaluates_through_the_runner() {
    let ckpt = Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/fixtures/tiny-ecot");
    let spec = PolicySpec::new("ecot", Some(&ckpt), &[], 30.0).unwrap();
    let id = spec.id();
    assert_eq!(id.name, "ecot");
    assert!(id.checkpoint.as_deref().unwrap().starts_with("sha256:"));
    let out = tmp("ecot");
    let mut opts = options(out.clone(), 2, 2);
    opts.suites = vec![fixture("runner_vla.yaml")];
    opts.trial = TrialConfig::default(); // renders: the model looks at the camera image
    let r = evaluate(&opts, &spec, assets()).unwrap();
    assert_eq!(r.rows.len(), 2);
    for row in &r.rows {
        assert_eq!(row.policy, "ecot");
        assert_eq!(row.termination, "max_steps", "{row:?}");
        assert_eq!(row.steps, 20);
    }
    let steps = std::fs::read_to_string(out.join("steps.jsonl")).unwrap();
    assert_eq!(steps.lines().count(), 40);
    // The sim's camera view is not the image the fixture was fitted on, so the tiny model's
    // chains drift; each is still generated, parsed, acted on and scored.
    let (mut moves, mut scored) = (0, 0);
    for line in steps.lines() {
        let v: serde_json::Value = serde_json::from_str(line).unwrap();
        let v = &v["record"];
        let text = v["text"].as_str().unwrap();
        assert!(text.starts_with("TASK: put the carrot"), "{text}");
        assert!(v["info"]["tokens"].as_u64().unwrap() > 7, "{line}");
        assert!(v["scores"]["parsed"].is_boolean(), "{line}");
        moves += usize::from(v["reasoning"]["movement"].is_string());
        scored += usize::from(v["scores"]["gripper_error_px"].as_f64().is_some());
    }
    assert!(
        moves > 0 && scored > 0,
        "no step had a MOVE ({moves}) or a scored gripper ({scored})"
    );
}

/// Each step's chain and action in steps.jsonl, by trial and step.
fn chains(dir: &Path) -> Vec<String> {
    let mut out: Vec<String> = std::fs::read_to_string(dir.join("steps.jsonl"))
        .unwrap()
        .lines()
        .map(|line| {
            let v: serde_json::Value = serde_json::from_str(line).unwrap();
            format!(
                "{} {} {} {} {}",
                v["task"],
                v["trial"],
                v["record"]["step"],
                v["record"]["text"],
                v["record"]["action"]
            )
        })
        .collect();
    out.sort();
    out
}

#[test]
fn batched_in_process_steps_give_the_same_results_as_unbatched() {
    let ckpt = Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/fixtures/tiny-ecot");
    let run = |name: &str, batch: usize| {
        // A long wait: the two trials' steps always meet (they run 20 steps each, at once),
        // however loaded the machine.
        let settings = ModelSettings {
            batch,
            batch_wait: Some(std::time::Duration::from_secs(5)),
            ..Default::default()
        };
        let spec = PolicySpec::with_model("ecot", Some(&ckpt), &[], 30.0, &settings).unwrap();
        let out = tmp(name);
        let mut opts = options(out.clone(), 2, 2);
        opts.suites = vec![fixture("runner_vla.yaml")];
        opts.trial = TrialConfig::default();
        evaluate(&opts, &spec, assets()).unwrap();
        out
    };
    let (alone, batched) = (run("ecot-batch1", 1), run("ecot-batch2", 2));
    assert_eq!(timeless(&alone), timeless(&batched));
    let (a, b) = (chains(&alone), chains(&batched));
    assert_eq!(a.len(), 40);
    assert!(a[0].contains("TASK:"), "{}", a[0]);
    assert_eq!(a, b);
    // The two trials' steps did share batches.
    let batch_of = |dir: &Path| -> Vec<u64> {
        std::fs::read_to_string(dir.join("steps.jsonl"))
            .unwrap()
            .lines()
            .map(|l| {
                let v: serde_json::Value = serde_json::from_str(l).unwrap();
                v["record"]["info"]["batch"].as_u64().unwrap()
            })
            .collect()
    };
    assert!(batch_of(&alone).iter().all(|n| *n == 1));
    let shared = batch_of(&batched).iter().filter(|n| **n == 2).count();
    assert!(
        shared >= 20,
        "only {shared} of 40 steps ran in a batch of two"
    );
}

#[test]
fn videos_have_one_captioned_frame_per_step() {
    use image::AnimationDecoder;
    let scripted = PolicySpec::new("scripted", None, &[], 30.0).unwrap();
    let out = tmp("video");
    let mut opts = options(out.clone(), 1, 1);
    opts.tasks = vec!["run_pick_cube".into()];
    opts.trial = TrialConfig {
        videos: true,
        ..TrialConfig::default()
    };
    let r = evaluate(&opts, &scripted, assets()).unwrap();
    let gif = out.join("videos/run_pick_cube/trial000.gif");
    let file = std::io::BufReader::new(std::fs::File::open(&gif).unwrap());
    let frames = image::codecs::gif::GifDecoder::new(file)
        .unwrap()
        .into_frames()
        .collect_frames()
        .unwrap();
    assert_eq!(frames.len() as u32, r.rows[0].steps, "one frame per step");
    let (num, den) = frames[0].delay().numer_denom_ms();
    assert_eq!(num / den, 200, "5 Hz");
    let first = frames[0].buffer();
    let last = frames.last().unwrap().buffer();
    assert_eq!(first.dimensions(), (512, 512 + 18 * 7 + 12));
    assert_ne!(first.as_raw(), last.as_raw(), "the arm moved");
    // The caption area holds dark text on white, and it changes with the step.
    let caption = |f: &image::RgbaImage| -> Vec<u8> {
        f.enumerate_pixels()
            .filter(|(_, y, _)| *y >= 512)
            .map(|(_, _, p)| p.0[0])
            .collect()
    };
    assert!(caption(first).iter().any(|&v| v < 80), "no caption text");
    assert_ne!(caption(first), caption(last));
    assert!(
        !out.join("images").exists(),
        "videos do not write the PNGs of --save-images"
    );
}

/// `--policy remote --url ws://...`: an openpi server's chunks drive whole trials, one request
/// per `--replan-every` steps, and a server that hangs up after each answer loses no trial.
#[test]
fn trials_run_over_openpi_servers() {
    let s = ws_loopback::serve_ws(|n| {
        if n % 3 == 2 {
            ws_loopback::Behaviour::AnswerThenClose
        } else {
            ws_loopback::Behaviour::Chunk(8)
        }
    });
    let settings = ModelSettings {
        replan_every: Some(4),
        ..Default::default()
    };
    let spec = PolicySpec::with_model("remote", None, std::slice::from_ref(&s.url), 5.0, &settings)
        .unwrap();
    let out = tmp("openpi");
    let mut opts = options(out.clone(), 2, 2);
    opts.tasks = vec!["run_pick_cube".into()];
    opts.trial = TrialConfig::default(); // the server gets camera images
    let r = evaluate(&opts, &spec, assets()).unwrap();
    assert_eq!(r.failed, 0, "{:?}", r.rows);
    for row in &r.rows {
        assert_eq!((row.steps, row.termination.as_str()), (30, "max_steps"));
    }
    // 30 steps, a new chunk every 4 (a hung-up answer holds one action): at least 8 requests
    // per trial.
    assert!(s.requests.load(std::sync::atomic::Ordering::SeqCst) >= 16);
}

/// The expert, recording the images it is shown at each step: (name, width, height, digest).
struct Looking {
    expert: ExpertPolicy,
    seen: Vec<Vec<(String, u32, u32, u64)>>,
}

impl Policy for Looking {
    fn id(&self) -> PolicyId {
        PolicyId {
            name: "looking".into(),
            checkpoint: None,
        }
    }
    fn needs_privileged(&self) -> bool {
        true
    }
    fn looks(&self) -> bool {
        true
    }
    fn reasons(&self) -> bool {
        true
    }
    fn reset(&mut self, ep: &EpisodeInfo) -> sinkbench_policies::error::Result<()> {
        self.seen.clear();
        self.expert.reset(ep)
    }
    fn act(&mut self, obs: &Observation) -> sinkbench_policies::error::Result<Step> {
        use std::hash::{Hash, Hasher};
        let digest = |rgb: &[u8]| {
            let mut h = std::collections::hash_map::DefaultHasher::new();
            rgb.hash(&mut h);
            h.finish()
        };
        self.seen.push(
            obs.images
                .iter()
                .map(|i| (i.name.clone(), i.width, i.height, digest(&i.rgb)))
                .collect(),
        );
        self.expert.act(obs)
    }
}

#[test]
fn tasks_add_wrist_and_behind_gripper_views_and_visual_matching_changes_only_the_picture() {
    let tasks = select_tasks(&[fixture("runner_cameras.yaml")], &[], assets()).unwrap();
    let mut looking = Looking {
        expert: ExpertPolicy::default(),
        seen: Vec::new(),
    };
    let plain = run_trial(
        &tasks[0],
        assets(),
        &TrialConfig::default(),
        0,
        0,
        &mut looking,
    )
    .unwrap();
    let seen = std::mem::take(&mut looking.seen);
    assert_eq!(seen.len(), plain.steps as usize);
    for step in &seen {
        let names: Vec<&str> = step.iter().map(|s| s.0.as_str()).collect();
        assert_eq!(names, ["primary", "wrist", "behind_gripper"]);
        assert!(step.iter().all(|s| (s.1, s.2) == (256, 256)));
    }
    let wrist: std::collections::BTreeSet<u64> = seen.iter().map(|s| s[1].3).collect();
    assert!(
        wrist.len() > seen.len() / 2,
        "the wrist view moves with the gripper"
    );
    // The file's default: the wrist view alone.
    run_trial(
        &tasks[1],
        assets(),
        &TrialConfig::default(),
        0,
        0,
        &mut looking,
    )
    .unwrap();
    assert!(looking
        .seen
        .iter()
        .all(|s| s.len() == 2 && s[1].0 == "wrist"));

    // Visual matching: the sink photograph behind the scene changes the sink view, not the
    // other views, and not what happens.
    let config = TrialConfig {
        overlay: Some(std::sync::Arc::new(
            sinkbench_sim::render::Overlay::bridge_sink(&assets().dir).unwrap(),
        )),
        ..TrialConfig::default()
    };
    let matched = run_trial(&tasks[0], assets(), &config, 0, 0, &mut looking).unwrap();
    let seen_matched = std::mem::take(&mut looking.seen);
    assert_eq!(matched.steps, plain.steps);
    assert_eq!(matched.score.score, plain.score.score);
    for (a, b) in seen.iter().zip(&seen_matched) {
        assert_ne!(a[0].3, b[0].3, "the sink view shows the photograph");
        assert_eq!(a[1].3, b[1].3, "the wrist view is unchanged");
    }
}

#[test]
fn the_manifest_records_paths_under_the_working_directory_relative_to_it() {
    use sinkbench_bench::results::manifest::recorded_args;
    let cwd = std::env::temp_dir().join(format!("sinkbench-cwd-{}", std::process::id()));
    std::fs::create_dir_all(&cwd).unwrap();
    let cwd = cwd.canonicalize().unwrap();
    let under = |p: &str| cwd.join(p).to_string_lossy().into_owned();
    let args: Vec<String> = vec![
        under("target/release/sinkbench"),
        "eval".into(),
        "--out".into(),
        under("results/run"),
        format!("--checkpoint={}", under("checkpoints/a")),
        "--suite".into(),
        "/elsewhere/suite.yaml".into(),
        cwd.to_string_lossy().into_owned(),
        "--trials=3".into(),
    ];
    assert_eq!(
        recorded_args(&args, &cwd),
        [
            "target/release/sinkbench",
            "eval",
            "--out",
            "results/run",
            "--checkpoint=checkpoints/a",
            "--suite",
            "/elsewhere/suite.yaml",
            ".",
            "--trials=3",
        ]
    );
}

/// A gripper stage's name and its steps' actions and end-effector heights.
type StageSteps = (String, Vec<([f64; 7], f64)>);

#[test]
fn the_grip_rise_expert_rises_while_it_closes_and_opens_and_still_places_the_toy() {
    let suite = Path::new(env!("CARGO_MANIFEST_DIR")).join("../tasks/compositional.yaml");
    let tasks = select_tasks(&[suite], &["put_bottle_on_plate".into()], assets()).unwrap();
    let config = TrialConfig {
        render: RenderMode::Never,
        ..TrialConfig::default()
    };
    // The steps of each Close and Release stage, in order.
    let gripping = |expert: &mut ExpertPolicy| {
        let o = run_trial(&tasks[0], assets(), &config, 0, 0, expert).unwrap();
        let mut stages: Vec<StageSteps> = Vec::new();
        for r in &o.records {
            let stage = r.info.get("stage").and_then(|s| s.as_str()).unwrap_or("");
            if stage != "Close" && stage != "Release" {
                continue;
            }
            let entry = (r.action, r.state[2]);
            match stages.last_mut() {
                Some((s, steps)) if s == stage => steps.push(entry),
                _ => stages.push((stage.to_string(), vec![entry])),
            }
        }
        (o.score.success, stages)
    };
    let (still_ok, still) = gripping(&mut ExpertPolicy::default());
    let (rise_ok, rising) = gripping(&mut ExpertPolicy::with_grip_rise(0.002));
    assert!(still_ok && rise_ok, "both experts place the bottle");
    let names = |s: &[StageSteps]| -> Vec<String> { s.iter().map(|(n, _)| n.clone()).collect() };
    assert_eq!(names(&rising), ["Close", "Release"]);
    assert_eq!(names(&still), names(&rising));
    for ((_, a), (stage, b)) in still.iter().zip(&rising) {
        assert!(b.len() >= 4, "{stage}: {} steps", b.len());
        assert!(a.iter().all(|(act, _)| act[..6].iter().all(|x| *x == 0.0)));
        assert!(b
            .iter()
            .all(|(act, _)| act[2] == 0.002 && act[..2] == [0.0, 0.0] && act[3..6] == [0.0; 3]));
        // The arm follows: the end effector is higher at the stage's last step than at its first.
        let risen = b.last().unwrap().1 - b[0].1;
        assert!(risen > 0.003, "{stage}: rose {risen} m");
        let stood = a.last().unwrap().1 - a[0].1;
        assert!(
            stood.abs() < 0.002,
            "{stage}: the standard expert moved {stood} m"
        );
    }
    // The command line's value is checked before any trial runs.
    for bad in [-0.001, 0.05, f64::NAN] {
        let settings = ModelSettings {
            grip_rise: bad,
            ..Default::default()
        };
        let e = PolicySpec::with_model("scripted", None, &[], 30.0, &settings)
            .expect_err("refused")
            .to_string();
        assert!(e.contains("--grip-rise") && e.contains("0.01"), "{e}");
    }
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
