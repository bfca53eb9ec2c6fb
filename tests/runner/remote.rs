//! Remote policies: a failing answer fails only its trial; flaky and hanging-up servers lose
//! no trial.

use std::path::{Path, PathBuf};
use std::time::Duration;

use sinkbench_bench::policy_spec::{ModelSettings, PolicySpec};
use sinkbench_bench::runner::{evaluate, select_tasks, EvalOptions};
use sinkbench_bench::trial::TrialConfig;

use crate::common::assets;
use crate::loopback::{serve, Behaviour};
use crate::{fixture, options, tmp, ws_loopback};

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
