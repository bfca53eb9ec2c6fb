//! The `small` model's speed, training and inference (docs/training.md has the figures).
//!
//! - `train_step/small_b16`: one AdamW step (forward, backward, update) on 16 frames, each
//!   the 64 image patches and 170 text ids (the ECoT prompt, a three-object chain, the action
//!   and EOS, as `sinkbench train --recipe ecot` makes them). Random ids and images: the cost
//!   does not depend on them. `policies/reference/train_speed_torch.py` times the same step in
//!   PyTorch. `train_step/small_b16_parts2`: the same step in two slices of 8 side by side
//!   (`sinkbench train --batch-parts 2`).
//! - `small_vla/*`: one control step of a trained `ecot` checkpoint (SINKBENCH_CHECKPOINT,
//!   default checkpoints/ecot-small-s0) on the first frame of data/robot: the whole chain
//!   every step; with ECoT's reasoning freezing (a whole chain every 5 steps, the rest primed
//!   with its high-level part), per step; 8 trials' steps as one batch, per batch; and 8
//!   trials of 8 instructions (so 8 prompt lengths) with freezing, as evaluations run them,
//!   per 5 batches. The dataset is SINKBENCH_DATA (default data/robot).

/// The allocator of the `sinkbench` binary, so the bench times what `sinkbench train` runs.
#[cfg(not(target_env = "msvc"))]
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;

use candle_core::{DType, Device};
use criterion::{criterion_group, criterion_main, Criterion};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use sinkbench_bench::dataset::read::Dataset;
use sinkbench_bench::dataset::FrameRow;
use sinkbench_bench::train::batch::{forward, loss_and_grads, Example};
use sinkbench_bench::train::optim::AdamW;
use sinkbench_bench::train::params::Params;
use sinkbench_bench::train::recipe::Sequence;
use sinkbench_bench::train::vocab::VocabBuilder;
use sinkbench_bench::train::{ModelSize, OptimSettings};
use sinkbench_policies::prismatic::init::param_specs;
use sinkbench_policies::prismatic::weights::Weights;
use sinkbench_policies::prismatic::{
    Batcher, Kernels, Preset, PrismaticVla, VlaOptions, VlaPolicy,
};
use sinkbench_policies::{CameraImage, EpisodeInfo, Observation, Policy};

/// Text ids per training sequence (BOS included).
pub const TEXT_IDS: usize = 170;
/// Frames per batch.
pub const BATCH: usize = 16;
/// The vocabulary of a tokenizer built from the robot dataset (894 ids) plus OpenVLA's 64
/// padding rows.
pub const VOCAB: usize = 894;

fn train_step(c: &mut Criterion) {
    // As the `sinkbench` binary runs its models.
    sinkbench_bench::process::prepare();
    let spec = ModelSize::Small.spec();
    let mut vb = VocabBuilder::default();
    vb.add("a chain").unwrap();
    let (tokenizer, _) = vb.build().unwrap();
    let config = spec.config(VOCAB).unwrap();
    let params = Params::init(&param_specs(&config, &spec.vits()), 0, &Device::Cpu).unwrap();
    let weights = Weights::from_tensors(params.tensors(), &Device::Cpu, DType::F32);
    let dir = PathBuf::from("bench");
    let model =
        PrismaticVla::from_weights(&dir, config, &weights, tokenizer, Kernels::Differentiable)
            .unwrap();
    let mut opt = AdamW::new(&params.vars, OptimSettings::default(), |_| false).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let side = spec.image;
    let images: Vec<Vec<u8>> = (0..BATCH)
        .map(|_| (0..side * side * 3).map(|_| rng.random::<u8>()).collect())
        .collect();
    let seqs: Vec<Sequence> = (0..BATCH)
        .map(|_| {
            let mut ids = vec![1u32];
            ids.extend((1..TEXT_IDS).map(|_| rng.random_range(3..VOCAB as u32)));
            Sequence {
                ids,
                weights: vec![1.0; TEXT_IDS - 1],
            }
        })
        .collect();
    let batch: Vec<Example<'_>> = images
        .iter()
        .zip(&seqs)
        .map(|(image, seq)| Example { image, seq })
        .collect();
    let mut group = c.benchmark_group("train_step");
    group.sample_size(10);
    group.measurement_time(Duration::from_secs(30));
    group.bench_function("small_b16", |b| {
        b.iter(|| {
            let f = forward(&model, &batch, side).unwrap();
            let grads = f.loss.backward().unwrap();
            opt.step(&grads, 1e-4).unwrap()
        })
    });
    // The same step with the batch in two slices side by side (`--batch-parts 2`).
    group.bench_function("small_b16_parts2", |b| {
        b.iter(|| {
            let (_, grads) = loss_and_grads(&model, &batch, side, 2, &params.vars).unwrap();
            opt.step(&grads, 1e-4).unwrap()
        })
    });
    group.finish();
}

fn inference(c: &mut Criterion) {
    // As the `sinkbench` binary runs its models.
    sinkbench_bench::process::prepare();
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..");
    let dir = std::env::var_os("SINKBENCH_CHECKPOINT")
        .map(PathBuf::from)
        .unwrap_or_else(|| root.join("checkpoints/ecot-small-s0"));
    // This group times a trained model on a real frame: without them (a fresh clone, or
    // `cargo test --all-targets`) it says what is missing and times nothing.
    let data = std::env::var_os("SINKBENCH_DATA")
        .map(PathBuf::from)
        .unwrap_or_else(|| root.join("data/robot"));
    let (model, ds) = match (PrismaticVla::load(&dir, &Device::Cpu), Dataset::open(&data)) {
        (Ok(m), Ok(d)) => (Arc::new(m), d),
        (m, d) => {
            eprintln!(
                "small_vla: skipped: {}\nhint: train checkpoints/ecot-small-s0 (docs/training.md) and collect data/robot (docs/datasets.md), or set SINKBENCH_CHECKPOINT",
                m.err()
                    .map(|e| e.to_string())
                    .or_else(|| d.err().map(|e| e.to_string()))
                    .unwrap_or_default()
            );
            return;
        }
    };
    let ep = ds.episode(0).unwrap();
    let frame = &ep.frames[0];
    let obs = observation(frame);
    let episode = EpisodeInfo {
        task: "bench".into(),
        instruction: frame.instruction.clone(),
        seed: 0,
        trial: 0,
        trial_seed: 0,
        control_hz: 5.0,
        plan: None,
    };
    let policy_for = |freeze: Option<u32>, episode: &EpisodeInfo| {
        let options = VlaOptions {
            freeze_every: freeze,
            ..VlaOptions::default()
        };
        let mut p = VlaPolicy::new(model.clone(), Preset::Ecot, options, "bench".into()).unwrap();
        p.reset(episode).unwrap();
        p
    };
    let policy = |freeze: Option<u32>| policy_for(freeze, &episode);
    let mut full = policy(None);
    let tokens = full.act(&obs).unwrap().info["tokens"].clone();
    eprintln!("small ecot: {tokens} tokens per whole chain and action");
    let mut group = c.benchmark_group("small_vla");
    group.sample_size(10);
    group.bench_function("act_ecot", |b| b.iter(|| full.act(&obs).unwrap()));
    let mut frozen = policy(Some(5));
    group.bench_function("act_ecot_freeze5_per_5_steps", |b| {
        b.iter(|| {
            for _ in 0..5 {
                frozen.act(&obs).unwrap();
            }
        })
    });
    let batcher = Arc::new(Batcher::new(model.clone(), 8, Duration::from_millis(50)));
    let mut batched: Vec<VlaPolicy> = (0..8)
        .map(|_| policy(None).batched(batcher.clone()))
        .collect();
    group.bench_function("act_ecot_batch8_per_batch", |b| {
        b.iter(|| {
            std::thread::scope(|s| {
                for p in batched.iter_mut() {
                    let obs = &obs;
                    s.spawn(move || p.act(obs).unwrap());
                }
            })
        })
    });
    // Eight trials of eight instructions, each on its episode's first frame.
    let mut trials: Vec<(VlaPolicy, Observation)> = Vec::new();
    let mut seen = std::collections::BTreeSet::new();
    let batcher = Arc::new(Batcher::new(model.clone(), 8, Duration::from_millis(50)));
    for meta in &ds.episodes {
        if trials.len() == 8 {
            break;
        }
        if !seen.insert(meta.tasks.clone()) {
            continue;
        }
        let f = ds
            .episode(meta.episode_index)
            .unwrap()
            .frames
            .swap_remove(0);
        let obs = observation(&f);
        let ep = EpisodeInfo {
            instruction: f.instruction.clone(),
            ..episode.clone()
        };
        trials.push((policy_for(Some(5), &ep).batched(batcher.clone()), obs));
    }
    group.bench_function("act_ecot_8_instructions_freeze5_per_5_batches", |b| {
        b.iter(|| {
            for _ in 0..5 {
                std::thread::scope(|s| {
                    for (p, obs) in trials.iter_mut() {
                        s.spawn(move || p.act(obs).unwrap());
                    }
                })
            }
        })
    });
    group.finish();
}

/// The first step's observation of a recorded frame: its image and instruction.
fn observation(frame: &FrameRow) -> Observation {
    let img = image::load_from_memory(&frame.image_png).unwrap().to_rgb8();
    let (width, height) = img.dimensions();
    Observation::from_camera(
        0,
        &frame.instruction,
        CameraImage {
            name: "primary".into(),
            width,
            height,
            rgb: img.into_raw(),
        },
    )
}

criterion_group!(benches, train_step, inference);
criterion_main!(benches);
