//! The candle OpenVLA/ECoT model against the reference libraries: a tiny checkpoint of the exact
//! architecture (timm DINOv2-reg4 + SigLIP, the fused GELU projector, transformers' Llama),
//! built and recorded by policies/reference/tiny_prismatic.py, must give the same features,
//! logits, greedy tokens, text and action here.

use std::path::{Path, PathBuf};
use std::sync::{Arc, OnceLock};

use candle_core::{Device, Tensor};
use serde_json::Value;
use sinkbench_policies::prismatic::{
    checkpoint_hash, Batcher, GenerationRequest, ModelError, Preset, PrismaticVla, VlaOptions,
    VlaPolicy,
};
use sinkbench_policies::{CameraImage, EpisodeInfo, Observation, Policy};

fn fixture() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/fixtures/tiny-ecot")
}

fn model() -> Arc<PrismaticVla> {
    static MODEL: OnceLock<Arc<PrismaticVla>> = OnceLock::new();
    MODEL
        .get_or_init(|| {
            Arc::new(PrismaticVla::load(&fixture(), &Device::Cpu).expect("the fixture loads"))
        })
        .clone()
}

fn golden() -> &'static std::collections::HashMap<String, Tensor> {
    static G: OnceLock<std::collections::HashMap<String, Tensor>> = OnceLock::new();
    G.get_or_init(|| {
        candle_core::safetensors::load(fixture().join("golden.safetensors"), &Device::Cpu).unwrap()
    })
}

fn record() -> Value {
    serde_json::from_str(&std::fs::read_to_string(fixture().join("golden.json")).unwrap()).unwrap()
}

fn rgb(name: &str) -> (Vec<u8>, u32, u32) {
    let img = image::open(fixture().join(name)).unwrap().to_rgb8();
    let (w, h) = img.dimensions();
    (img.into_raw(), w, h)
}

/// Largest and mean absolute difference, relative to the mean magnitude of the reference.
fn diffs(a: &Tensor, b: &Tensor) -> (f64, f64) {
    assert_eq!(a.dims(), b.dims(), "shapes");
    let a: Vec<f32> = a.flatten_all().unwrap().to_vec1().unwrap();
    let b: Vec<f32> = b.flatten_all().unwrap().to_vec1().unwrap();
    let scale = b.iter().map(|y| y.abs() as f64).sum::<f64>() / b.len() as f64;
    assert!(scale > 0.0, "the reference is all zeros");
    let d: Vec<f64> = a
        .iter()
        .zip(&b)
        .map(|(x, y)| (x - y).abs() as f64)
        .collect();
    let max = d.iter().cloned().fold(0.0, f64::max) / scale;
    let mean = d.iter().sum::<f64>() / d.len() as f64 / scale;
    (max, mean)
}

/// Float32 agreement: the worst element within `max_rel` and the average within `mean_rel`
/// of the reference's mean magnitude. Float noise here is ~1e-7 on average; a structural slip
/// (tanh-approximated GELU for erf, a wrong epsilon) moves the average by far more.
fn assert_close(name: &str, ours: &Tensor, theirs: &Tensor, max_rel: f64, mean_rel: f64) {
    let (max, mean) = diffs(ours, theirs);
    eprintln!("{name}: max {max:e} mean {mean:e}");
    assert!(
        max <= max_rel,
        "{name}: max |diff| is {max:e} of the mean |ref|, above {max_rel:e}"
    );
    assert!(
        mean <= mean_rel,
        "{name}: mean |diff| is {mean:e} of the mean |ref|, above {mean_rel:e}"
    );
}

/// (max, mean) relative tolerances of the float comparisons.
const TOL: (f64, f64) = (1e-4, 2e-6);

fn ids(v: &Value) -> Vec<u32> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_u64().unwrap() as u32)
        .collect()
}

#[test]
fn golden_vision_features_match_timm() {
    let m = model();
    let (img, w, h) = rgb("image_224.png");
    let px = m.pixel_values(&img, w, h).unwrap();
    let f = m.backbone_features(&px).unwrap();
    assert_close(
        "dino",
        &f[0].squeeze(0).unwrap(),
        &golden()["dino_features"],
        TOL.0,
        TOL.1,
    );
    assert_close(
        "siglip",
        &f[1].squeeze(0).unwrap(),
        &golden()["siglip_features"],
        TOL.0,
        TOL.1,
    );
}

#[test]
fn golden_projector_matches_prismatic() {
    let m = model();
    let (img, w, h) = rgb("image_224.png");
    let px = m.pixel_values(&img, w, h).unwrap();
    let p = m.projected_patches(&px).unwrap().squeeze(0).unwrap();
    assert_close("projector", &p, &golden()["projector"], TOL.0, TOL.1);
}

#[test]
fn golden_prompt_ids_match_the_reference_tokenizer() {
    let m = model();
    let r = record();
    for preset in ["ecot", "openvla"] {
        let p = &r["presets"][preset];
        let ours = m.prompt_ids(p["prompt"].as_str().unwrap()).unwrap();
        assert_eq!(ours, ids(&p["prompt_ids"]), "{preset}");
        assert_eq!(ours[0], 1, "BOS first");
    }
    // The presets' own templates give the same prompts as the reference script.
    let instruction = r["instruction"].as_str().unwrap();
    assert_eq!(
        Preset::Ecot.prompt(instruction),
        r["presets"]["ecot"]["prompt"]
    );
    assert_eq!(
        Preset::OpenVla.prompt(instruction),
        r["presets"]["openvla"]["prompt"]
    );
}

#[test]
fn golden_first_logits_match_transformers() {
    let m = model();
    let r = record();
    let (img, w, h) = rgb("image_224.png");
    let px = m.pixel_values(&img, w, h).unwrap();
    for preset in ["ecot", "openvla"] {
        let (logits, cache) = m
            .prefill(&px, &ids(&r["presets"][preset]["prompt_ids"]))
            .unwrap();
        assert_eq!(
            cache.len(),
            1 + 256 + r["presets"][preset]["prompt_ids"].as_array().unwrap().len() - 1
        );
        assert_close(
            preset,
            &logits,
            &golden()[&format!("{preset}_first_logits")],
            TOL.0,
            TOL.1,
        );
    }
}

#[test]
fn golden_greedy_tokens_match_transformers() {
    let m = model();
    let r = record();
    let (img, w, h) = rgb("image_224.png");
    let px = m.pixel_values(&img, w, h).unwrap();
    for (preset, budget) in [("ecot", 1024), ("openvla", 7)] {
        let p = &r["presets"][preset];
        let g = m.generate(&px, &ids(&p["prompt_ids"]), budget).unwrap();
        assert_eq!(g.tokens, ids(&p["tokens"]), "{preset}");
        assert_eq!(
            m.decode(&g.tokens).unwrap(),
            p["text"].as_str().unwrap(),
            "{preset}"
        );
    }
}

#[test]
fn golden_resize_matches_pil_bicubic_within_two_levels() {
    let (img, w, h) = rgb("image.png");
    assert_eq!((w, h), (256, 256));
    let ours = sinkbench_policies::prismatic::preprocess::resize_rgb(&img, w, h, 224).unwrap();
    let (pil, _, _) = rgb("image_224.png");
    let diffs: Vec<i32> = ours
        .iter()
        .zip(&pil)
        .map(|(a, b)| (*a as i32 - *b as i32).abs())
        .collect();
    let max = *diffs.iter().max().unwrap();
    let mean = diffs.iter().sum::<i32>() as f64 / diffs.len() as f64;
    assert!(
        max <= 2 && mean < 0.5,
        "resize differs from PIL: max {max}, mean {mean:.3}"
    );
}

fn observation(rgb: Vec<u8>, w: u32, h: u32, instruction: &str, step: u32) -> Observation {
    let image = CameraImage {
        name: "primary".into(),
        width: w,
        height: h,
        rgb,
    };
    Observation::from_camera(step, instruction, image)
}

fn episode(instruction: &str) -> EpisodeInfo {
    EpisodeInfo {
        task: "golden".into(),
        instruction: instruction.into(),
        seed: 0,
        trial: 0,
        trial_seed: 0,
        control_hz: 5.0,
        plan: None,
    }
}

/// Image in (the 256x256 camera view), reasoning text and action out, through the Policy trait.
#[test]
fn golden_end_to_end_ecot_and_openvla_policies() {
    let r = record();
    let instruction = r["instruction"].as_str().unwrap().to_string();
    let (img, w, h) = rgb("image.png");
    for (preset, key) in [(Preset::Ecot, "ecot"), (Preset::OpenVla, "openvla")] {
        let p = &r["presets"][key];
        let mut policy =
            VlaPolicy::new(model(), preset, VlaOptions::default(), "sha256:test".into()).unwrap();
        policy.reset(&episode(&instruction)).unwrap();
        let step = policy
            .act(&observation(img.clone(), w, h, &instruction, 0))
            .unwrap();
        let want: Vec<f64> = p["action"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect();
        for (i, (a, b)) in step.action.iter().zip(&want).enumerate() {
            assert!((a - b).abs() < 1e-9, "{key} action[{i}]: {a} vs {b}");
        }
        assert_eq!(step.info["action_tokens_valid"], true);
        if preset == Preset::Ecot {
            let chain = step.reasoning.expect("ECoT reasons");
            assert_eq!(chain.task.as_deref(), Some("put the carrot on the plate."));
            assert_eq!(chain.movement.as_deref(), Some("move left down"));
            assert_eq!(chain.subtask.as_deref(), Some("grasp the carrot"));
            let boxes = chain.visible_objects.expect("boxes");
            assert_eq!(boxes.len(), 2);
            assert_eq!(boxes[0].bbox, [102, 131, 131, 160]);
            assert_eq!(chain.gripper.expect("gripper").len(), 5);
            assert!(step.raw_text.unwrap().starts_with("TASK: put the carrot"));
        } else {
            assert!(step.reasoning.is_none());
        }
    }
}

#[test]
fn reasoning_freezing_reuses_the_high_level_chain_between_refreshes() {
    let r = record();
    let instruction = r["instruction"].as_str().unwrap().to_string();
    let (img, w, h) = rgb("image.png");
    let options = VlaOptions {
        freeze_every: Some(5),
        ..Default::default()
    };
    let mut policy = VlaPolicy::new(model(), Preset::Ecot, options, "sha256:test".into()).unwrap();
    policy.reset(&episode(&instruction)).unwrap();
    let first = policy
        .act(&observation(img.clone(), w, h, &instruction, 0))
        .unwrap();
    let second = policy
        .act(&observation(img.clone(), w, h, &instruction, 1))
        .unwrap();
    assert_eq!(first.info["frozen"], false);
    assert_eq!(second.info["frozen"], true);
    // The frozen step generated only the low-level part, so far fewer tokens...
    let n = |s: &sinkbench_policies::Step| s.info["tokens"].as_u64().unwrap();
    assert!(
        n(&second) < n(&first) / 2,
        "{} vs {}",
        n(&second),
        n(&first)
    );
    // ...and its chain still carries the plan it was primed with.
    let chain = second.reasoning.unwrap();
    assert_eq!(chain.plan, first.reasoning.unwrap().plan);
    assert!(chain.plan.is_some());
}

/// A copy of the fixture in a temporary folder, to break.
fn broken_copy(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("sinkbench-golden-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    for e in std::fs::read_dir(fixture()).unwrap() {
        let p = e.unwrap().path();
        std::fs::copy(&p, dir.join(p.file_name().unwrap())).unwrap();
    }
    dir
}

#[test]
fn a_shape_mismatch_names_the_key_and_both_shapes() {
    let dir = broken_copy("shape");
    let path = dir.join("config.json");
    let mut cfg: Value = serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    cfg["text_config"]["intermediate_size"] = 87.into();
    std::fs::write(&path, cfg.to_string()).unwrap();
    let err = PrismaticVla::load(&dir, &Device::Cpu)
        .err()
        .expect("mismatch");
    let msg = err.to_string();
    assert!(matches!(err, ModelError::ShapeMismatch { .. }), "{msg}");
    assert!(
        msg.contains("language_model.model.layers.0.mlp.gate_proj.weight"),
        "{msg}"
    );
    assert!(
        msg.contains("[86, 32]") && msg.contains("[87, 32]"),
        "{msg}"
    );
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn a_missing_shard_or_tokenizer_is_named() {
    let dir = broken_copy("missing");
    std::fs::remove_file(dir.join("model-00002-of-00002.safetensors")).unwrap();
    let msg = PrismaticVla::load(&dir, &Device::Cpu)
        .err()
        .expect("missing shard")
        .to_string();
    assert!(
        msg.contains("model-00002-of-00002.safetensors") && msg.contains("missing"),
        "{msg}"
    );
    // Without the index, the one shard left loads and the language model's first key is missing.
    std::fs::remove_file(dir.join("model.safetensors.index.json")).unwrap();
    let err = PrismaticVla::load(&dir, &Device::Cpu)
        .err()
        .expect("missing tensors");
    assert!(matches!(err, ModelError::MissingTensor { .. }), "{err}");
    assert!(
        err.to_string().contains("language_model.model.layers.0"),
        "{err}"
    );
    let dir2 = broken_copy("tokenizer");
    std::fs::remove_file(dir2.join("tokenizer.json")).unwrap();
    let msg = PrismaticVla::load(&dir2, &Device::Cpu)
        .err()
        .expect("no tokenizer")
        .to_string();
    assert!(
        msg.contains("tokenizer.json") && msg.contains("hint:"),
        "{msg}"
    );
    std::fs::remove_dir_all(dir).unwrap();
    std::fs::remove_dir_all(dir2).unwrap();
}

#[test]
fn the_checkpoint_hash_follows_the_weights() {
    let a = checkpoint_hash(&fixture()).unwrap();
    assert_eq!(a, checkpoint_hash(&fixture()).unwrap());
    let dir = broken_copy("hash");
    let shard = dir.join("model-00001-of-00002.safetensors");
    let mut bytes = std::fs::read(&shard).unwrap();
    let last = bytes.len() - 1;
    bytes[last] ^= 1;
    std::fs::write(&shard, bytes).unwrap();
    assert_ne!(a, checkpoint_hash(&dir).unwrap());
    std::fs::remove_dir_all(dir).unwrap();
}

/// Requests for the batch tests: the golden image and two altered copies (so that rows that
/// leaked into each other would change their tokens), under ECoT's prompt, plus one under
/// OpenVLA's shorter prompt (a length of its own runs alone).
fn batch_requests(m: &PrismaticVla) -> Vec<GenerationRequest> {
    let r = record();
    let (img, w, h) = rgb("image_224.png");
    let flipped: Vec<u8> = img.chunks(3).rev().flatten().copied().collect();
    let dark: Vec<u8> = img.iter().map(|v| v / 3).collect();
    let ecot = ids(&r["presets"]["ecot"]["prompt_ids"]);
    let openvla = ids(&r["presets"]["openvla"]["prompt_ids"]);
    [
        (&img, &ecot),
        (&flipped, &ecot),
        (&dark, &ecot),
        (&img, &openvla),
    ]
    .into_iter()
    .map(|(rgb, ids)| GenerationRequest {
        pixels: m.pixel_values(rgb, w, h).unwrap(),
        ids: ids.clone(),
    })
    .collect()
}

#[test]
fn golden_batched_generation_equals_each_request_alone() {
    let m = model();
    let requests = batch_requests(&m);
    let budget = 160;
    let alone: Vec<Vec<u32>> = requests
        .iter()
        .map(|q| m.generate(&q.pixels, &q.ids, budget).unwrap().tokens)
        .collect();
    let batched = m.generate_batch(&requests, budget).unwrap();
    for (k, (a, b)) in alone.iter().zip(&batched).enumerate() {
        assert_eq!(&b.tokens, a, "request {k}");
        assert_eq!(b.prompt_ids, requests[k].ids);
        // All four decode in one batch, the OpenVLA prompt's other length included.
        assert_eq!(b.batch, requests.len(), "request {k}");
    }
    assert_ne!(requests[3].ids.len(), requests[0].ids.len());
    // Rows that stop at different lengths leave the batch without disturbing the others.
    let stops: std::collections::BTreeSet<usize> = alone.iter().map(Vec::len).collect();
    assert!(stops.len() > 1, "generation lengths {stops:?}");
    // The golden request's tokens are still the reference's, and the altered images make
    // other chains (or the test would not see rows mixing).
    let golden = ids(&record()["presets"]["ecot"]["tokens"]);
    assert_eq!(alone[0], golden[..alone[0].len()]);
    assert!(alone[1] != alone[0] || alone[2] != alone[0]);
}

#[test]
fn trials_asking_at_once_share_a_batch_and_get_their_own_answers() {
    let m = model();
    let requests = batch_requests(&m);
    let ecot: Vec<GenerationRequest> = requests[..3].to_vec();
    let alone: Vec<Vec<u32>> = ecot
        .iter()
        .map(|q| m.generate(&q.pixels, &q.ids, 40).unwrap().tokens)
        .collect();
    // Three trials asking at once fill a batch of three: one batch, no waiting for the 10 s.
    let batcher = Arc::new(Batcher::new(
        m.clone(),
        3,
        std::time::Duration::from_secs(10),
    ));
    let answers: Vec<Vec<u32>> = std::thread::scope(|s| {
        let handles: Vec<_> = ecot
            .iter()
            .map(|q| {
                let b = batcher.clone();
                s.spawn(move || b.generate(q.clone(), 40).unwrap().tokens)
            })
            .collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    });
    assert_eq!(answers, alone);
    assert_eq!(batcher.counts(), (3, 1));
    // A request alone waits its time and then runs by itself.
    let short = Arc::new(Batcher::new(
        m.clone(),
        3,
        std::time::Duration::from_millis(5),
    ));
    let one = short.generate(ecot[0].clone(), 40).unwrap();
    assert_eq!(one.tokens, alone[0]);
    assert_eq!(short.counts(), (1, 1));
}

#[test]
fn requests_arriving_while_a_lane_is_busy_wait_for_it_and_batch_together() {
    let m = model();
    let requests = batch_requests(&m);
    let alone: Vec<Vec<u32>> = requests
        .iter()
        .map(|q| m.generate(&q.pixels, &q.ids, 80).unwrap().tokens)
        .collect();
    // No waiting for company: without lanes, every request would lead a batch of its own at
    // once. With one lane, one batch runs at a time and the others gather behind it.
    let requests = &requests;
    let alone = &alone;
    let run = |lanes: usize| {
        let batcher =
            Arc::new(Batcher::new(m.clone(), 4, std::time::Duration::ZERO).with_lanes(lanes));
        let answers: Vec<Vec<u32>> = std::thread::scope(|s| {
            // The first request starts its batch; the other three come while it runs.
            let b = batcher.clone();
            let q0 = requests[0].clone();
            let first = s.spawn(move || b.generate(q0, 80).unwrap().tokens);
            std::thread::sleep(std::time::Duration::from_millis(10));
            let rest: Vec<_> = requests[1..]
                .iter()
                .map(|q| {
                    let b = batcher.clone();
                    s.spawn(move || b.generate(q.clone(), 80).unwrap().tokens)
                })
                .collect();
            std::iter::once(first)
                .chain(rest)
                .map(|h| h.join().unwrap())
                .collect()
        });
        assert_eq!(&answers, alone, "{lanes} lanes");
        (batcher.peak_running(), batcher.counts())
    };
    // One lane: the three wait for it and then run as one batch.
    assert_eq!(run(1), (1, (4, 2)));
    // Lanes enough for all: the latecomers do not wait for the first batch.
    assert!(run(4).0 > 1);
}
