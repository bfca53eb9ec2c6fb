//! In-process models through the runner: a tiny ECoT checkpoint drives whole trials, and
//! batched steps give the same results as unbatched ones.

use std::path::Path;

use sinkbench_bench::policy_spec::{ModelSettings, PolicySpec};
use sinkbench_bench::runner::evaluate;
use sinkbench_bench::trial::TrialConfig;

use crate::common::assets;
use crate::{fixture, options, timeless, tmp};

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
