//! A training run as a process: deterministic, resumable to the same bytes, started from
//! another checkpoint, refusing bad options and a folder another run is training into.

use std::path::Path;

use candle_core::Device;
use sinkbench_bench::train::curves;
use sinkbench_bench::train::{train, ModelSize, Recipe, TrainOptions};

use super::fixtures::*;

/// The language model head's weights of the checkpoint in `d`.
fn lm_head(d: &Path) -> Vec<f32> {
    let t = candle_core::safetensors::load(d.join("model.safetensors"), &Device::Cpu).unwrap();
    t["language_model.lm_head.weight"]
        .flatten_all()
        .unwrap()
        .to_vec1::<f32>()
        .unwrap()
}

#[test]
fn training_is_deterministic_and_resumes_to_the_same_bytes() {
    let opts = tiny(Recipe::EcotGt, 12);
    let (a, b) = (scratch("det-a"), scratch("det-b"));
    train(&opts, &a, &Device::Cpu, false, None).unwrap();
    // B: interrupted after 5 steps (a save at 5), then resumed to the end.
    let first = train(&opts, &b, &Device::Cpu, false, Some(5)).unwrap();
    assert_eq!(first.steps, 5);
    let second = train(&opts, &b, &Device::Cpu, false, None).unwrap();
    assert_eq!(second.resumed_from, 5);
    for f in [
        "model.safetensors",
        "tokenizer.json",
        "config.json",
        "train/ckpt/optimizer.safetensors",
    ] {
        assert!(
            std::fs::read(a.join(f)).unwrap() == std::fs::read(b.join(f)).unwrap(),
            "{f} differs after resuming"
        );
    }
    let rows = |d: &Path| -> Vec<(usize, f64, Option<f64>)> {
        curves::read(&d.join("train/loss.csv"), usize::MAX)
            .unwrap()
            .into_iter()
            .map(|r| (r.step, r.loss, r.val_loss))
            .collect()
    };
    assert_eq!(rows(&a), rows(&b));
    assert_eq!(rows(&a).len(), 12);
    // Other options on the same folder are refused, naming the difference.
    let mut other = opts.clone();
    other.seed = 1;
    let err = train(&other, &b, &Device::Cpu, false, None)
        .unwrap_err()
        .to_string();
    assert!(err.contains("seed: was 0, now 1"), "{err}");
    // Another seed gives other weights.
    let c = scratch("det-c");
    train(&other, &c, &Device::Cpu, false, Some(2)).unwrap();
    assert_ne!(lm_head(&a), lm_head(&c));
}

#[test]
fn bad_options_are_refused_with_a_hint() {
    let mut o = tiny(Recipe::Rad, 1);
    o.human = None;
    let err = train(&o, &scratch("bad1"), &Device::Cpu, false, None)
        .unwrap_err()
        .to_string();
    assert!(err.contains("--human"), "{err}");
    let mut o = tiny(Recipe::RadA, 1);
    o.axis = None;
    let err = train(&o, &scratch("bad2"), &Device::Cpu, false, None)
        .unwrap_err()
        .to_string();
    assert!(err.contains("--axis"), "{err}");
    let mut o = tiny(Recipe::RadA, 1);
    o.axis = Some(sinkbench_tasks::spec::Axis::NewScene);
    let err = train(&o, &scratch("bad3"), &Device::Cpu, false, None)
        .unwrap_err()
        .to_string();
    assert!(err.contains("no episodes of axis `new_scene`"), "{err}");
    let (_, hand) = datasets();
    let mut o = TrainOptions::new(Recipe::Ecot, hand.clone(), ModelSize::Tiny);
    o.steps = 1;
    let err = train(&o, &scratch("bad4"), &Device::Cpu, false, None)
        .unwrap_err()
        .to_string();
    assert!(err.contains("--robot needs a robot dataset"), "{err}");
}

#[test]
fn a_run_started_from_a_checkpoint_starts_where_that_one_ended() {
    let base = trained();
    let rows = |d: &Path| curves::read(&d.join("train/loss.csv"), usize::MAX).unwrap();
    let base_rows = rows(base);
    let base_end: f64 = base_rows[55..].iter().map(|r| r.loss).sum::<f64>() / 5.0;
    let mut o = tiny(Recipe::Rad, 3);
    o.init = Some(base.clone());
    let out = scratch("init");
    train(&o, &out, &Device::Cpu, false, None).expect("fine-tunes");
    let first = rows(&out)[0].loss;
    // A fresh start is near uniform over the vocabulary (above 5); this one is near the end of
    // the run it started from.
    assert!(
        first < base_rows[0].loss - 1.5 && first < base_end + 1.0,
        "first loss {first}: the base run went {} -> {base_end}",
        base_rows[0].loss
    );
    let text = std::fs::read_to_string(out.join("train/options.json")).unwrap();
    assert!(text.contains("\"init\""), "{text}");

    // A checkpoint of another config, or no checkpoint, is refused, naming what differs.
    let mut other = o.clone();
    other.gripper_in_prompt = true;
    let e = format!(
        "{:#}",
        train(&other, &scratch("init-other"), &Device::Cpu, false, None).unwrap_err()
    );
    assert!(
        e.contains("config.json differs") && e.contains("hint"),
        "{e}"
    );
    let mut missing = o.clone();
    missing.init = Some(scratch("init-nothing"));
    let e = format!(
        "{:#}",
        train(
            &missing,
            &scratch("init-missing"),
            &Device::Cpu,
            false,
            None
        )
        .unwrap_err()
    );
    assert!(e.contains("no model.safetensors"), "{e}");
    // A checkpoint whose tokenizer lacks the words of these datasets: one trained on the
    // robot frames alone has never seen the human videos' bottle.
    let robot_only = scratch("init-robot-only");
    train(
        &tiny(Recipe::Ecot, 1),
        &robot_only,
        &Device::Cpu,
        false,
        None,
    )
    .unwrap();
    let mut unseen = o.clone();
    unseen.init = Some(robot_only);
    let e = format!(
        "{:#}",
        train(&unseen, &scratch("init-unseen"), &Device::Cpu, false, None).unwrap_err()
    );
    assert!(e.contains("no id for") && e.contains("bottle"), "{e}");
}

#[test]
fn a_folder_another_run_is_training_into_is_refused() {
    let out = scratch("locked");
    std::fs::create_dir_all(&out).unwrap();
    let held = sinkbench_bench::folder_lock::FolderLock::acquire(&out, "train").unwrap();
    let e = format!(
        "{:#}",
        train(&tiny(Recipe::Ecot, 1), &out, &Device::Cpu, false, None).unwrap_err()
    );
    assert!(
        e.contains("in use") && e.contains("another `sinkbench train`"),
        "{e}"
    );
    assert!(!out.join("config.json").exists(), "nothing was written");
    drop(held);
}

#[test]
fn a_batch_in_slices_trains_as_the_whole_batch_and_to_the_same_bytes_each_time() {
    let whole = tiny(Recipe::EcotGt, 6);
    let mut sliced = whole.clone();
    sliced.batch_parts = 3; // 8 frames: slices of 3, 3 and 2, robot and human ones mixed
    let (a, b, c) = (scratch("parts-1"), scratch("parts-3a"), scratch("parts-3b"));
    train(&whole, &a, &Device::Cpu, false, None).unwrap();
    train(&sliced, &b, &Device::Cpu, false, None).unwrap();
    train(&sliced, &c, &Device::Cpu, false, None).unwrap();
    // The same gradient, summed in another order: the curves agree to rounding.
    let rows = |d: &Path| curves::read(&d.join("train/loss.csv"), usize::MAX).unwrap();
    let (ra, rb) = (rows(&a), rows(&b));
    assert_eq!(ra.len(), 6);
    for (x, y) in ra.iter().zip(&rb) {
        assert!(
            (x.loss - y.loss).abs() < 1e-4 * x.loss,
            "step {}: {} whole, {} sliced",
            x.step,
            x.loss,
            y.loss
        );
    }
    let worst = lm_head(&a)
        .iter()
        .zip(lm_head(&b))
        .map(|(x, y)| (x - y).abs())
        .fold(0f32, f32::max);
    assert!(worst < 1e-3, "weights differ by {worst} after 6 steps");
    // The slices are summed in a fixed order: the same bytes every time.
    assert!(
        std::fs::read(b.join("model.safetensors")).unwrap()
            == std::fs::read(c.join("model.safetensors")).unwrap()
    );
    // More slices than frames is refused.
    let mut bad = whole.clone();
    bad.batch_parts = 9;
    let err = train(&bad, &scratch("parts-9"), &Device::Cpu, false, None)
        .unwrap_err()
        .to_string();
    assert!(err.contains("--batch-parts"), "{err}");
}
