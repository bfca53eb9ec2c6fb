//! The tiny model learns, its checkpoint reloads through the evaluation loader to the same
//! tokens, and it runs through `eval`.

use std::process::Command;

use candle_core::Device;
use sinkbench_bench::results::rows::read_rows;
use sinkbench_bench::train::curves;
use sinkbench_bench::train::data::{self, Selection};
use sinkbench_policies::prismatic::PrismaticVla;

use super::fixtures::*;

#[test]
fn the_tiny_model_learns() {
    let out = trained();
    let rows = curves::read(&out.join("train/loss.csv"), usize::MAX).unwrap();
    assert_eq!(rows.len(), 60);
    let first = rows[0].loss;
    let last: f64 = rows[55..].iter().map(|r| r.loss).sum::<f64>() / 5.0;
    // From about ln(vocabulary) to well below it: the template and the action bins are learnt.
    assert!(
        first > 5.0,
        "starts near uniform over the vocabulary: {first}"
    );
    assert!(last < first - 2.0, "the loss falls: {first} -> {last}");
    let val: Vec<f64> = rows.iter().filter_map(|r| r.val_loss).collect();
    assert!(
        val.len() >= 2 && val.last() < val.first(),
        "validation falls: {val:?}"
    );
    assert!(
        rows.iter().any(|r| r.val_human_loss.is_some()),
        "rad validates on human frames"
    );
    assert!(out.join("train/loss.png").exists());
    for f in ["config.json", "tokenizer.json", "model.safetensors"] {
        assert!(out.join(f).exists(), "{f}");
    }
}

#[test]
fn the_checkpoint_reloads_to_the_same_tokens() {
    let dir = trained();
    let loaded = PrismaticVla::load(dir, &Device::Cpu).unwrap();
    let training = var_model(dir);
    let (robot, _) = datasets();
    let (_, frames) = data::load(robot, 256, &Selection::default()).unwrap();
    let prompt = sinkbench_policies::ecot::prompt::ecot_prompt(&frames[0].instruction);
    for frame in [&frames[0], &frames[100]] {
        let gen = |m: &PrismaticVla| {
            let px = m.pixel_values(&frame.image, 256, 256).unwrap();
            let ids = m.prompt_ids(&prompt).unwrap();
            let (logits, _) = m.prefill(&px, &ids).unwrap();
            (
                m.generate(&px, &ids, 40).unwrap().tokens,
                logits.to_vec1::<f32>().unwrap(),
            )
        };
        let (a, la) = gen(&loaded);
        let (b, lb) = gen(&training);
        assert_eq!(
            a, b,
            "fused and differentiable kernels, loaded and in-memory weights"
        );
        let worst = la
            .iter()
            .zip(&lb)
            .map(|(x, y)| (x - y).abs())
            .fold(0f32, f32::max);
        assert!(worst < 1e-3, "first-step logits differ by {worst}");
        assert!(a.len() > 5, "it generates: {a:?}");
    }
}

#[test]
fn a_trained_checkpoint_runs_through_eval() {
    let ckpt = trained();
    let out = scratch("eval");
    let status = Command::new(env!("CARGO_BIN_EXE_sinkbench"))
        .args(["eval", "--policy", "rad", "--checkpoint"])
        .arg(ckpt)
        .args(["--suite"])
        .arg(root().join("tasks/train/robot.yaml"))
        .args([
            "--task",
            TASK_ROBOT,
            "--trials",
            "2",
            "--seed",
            "7",
            "--max-new-tokens",
            "24",
            "--batch",
            "2",
            "--jobs",
            "2",
            "--out",
        ])
        .arg(&out)
        .status()
        .unwrap();
    assert!(status.success());
    let rows = read_rows(&out.join("trials.csv")).unwrap();
    assert_eq!(rows.len(), 2);
    assert!(rows.iter().all(|row| row.policy == "rad"));
    let steps = std::fs::read_to_string(out.join("steps.jsonl")).unwrap();
    assert!(steps.contains("\"text\":\""), "the model's text is logged");
}
