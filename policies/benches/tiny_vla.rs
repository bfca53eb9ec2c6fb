//! Per-step latency of the in-process OpenVLA/ECoT model on the tiny fixture checkpoint
//! (tests/fixtures/tiny-ecot: the real architecture, narrow): one `act` from a 256x256 camera
//! image, for the ECoT preset (image, prompt, a 122-token chain and the action) and the
//! OpenVLA preset (7 action tokens), and the prefill (vision + projector + prompt) alone; and
//! four ECoT generations (64 tokens each) one after the other against one batch of four, with
//! the prompts all of one length and of four lengths (trials of different instructions).
//! It measures the pipeline's overhead, not a 7B model's speed (see README: in-process models).

use std::path::Path;
use std::sync::Arc;

use candle_core::Device;
use criterion::{criterion_group, criterion_main, Criterion};
use sinkbench_policies::prismatic::{
    GenerationRequest, Preset, PrismaticVla, VlaOptions, VlaPolicy,
};
use sinkbench_policies::{CameraImage, EpisodeInfo, Observation, Policy};

const INSTRUCTION: &str = "put the carrot on the plate";

fn bench(c: &mut Criterion) {
    // As the `sinkbench` binary runs its models.
    sinkbench_policies::prismatic::set_candle_threads();
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/fixtures/tiny-ecot");
    let model = Arc::new(PrismaticVla::load(&dir, &Device::Cpu).expect("fixture loads"));
    let img = image::open(dir.join("image.png")).unwrap().to_rgb8();
    let (width, height) = img.dimensions();
    let image = CameraImage {
        name: "primary".into(),
        width,
        height,
        rgb: img.into_raw(),
    };
    let obs = Observation::from_camera(0, INSTRUCTION, image);
    let episode = EpisodeInfo {
        task: "bench".into(),
        instruction: INSTRUCTION.into(),
        seed: 0,
        trial: 0,
        trial_seed: 0,
        control_hz: 5.0,
        plan: None,
    };
    let mut group = c.benchmark_group("tiny_vla");
    for preset in [Preset::Ecot, Preset::OpenVla] {
        let mut policy =
            VlaPolicy::new(model.clone(), preset, VlaOptions::default(), "bench".into()).unwrap();
        policy.reset(&episode).unwrap();
        group.bench_function(format!("act_{}", preset.name()), |b| {
            b.iter(|| policy.act(&obs).unwrap())
        });
    }
    let pixels = model
        .pixel_values(&obs.images[0].rgb, width, height)
        .unwrap();
    let ids = model.prompt_ids(&Preset::Ecot.prompt(INSTRUCTION)).unwrap();
    group.bench_function("prefill_ecot", |b| {
        b.iter(|| model.prefill(&pixels, &ids).unwrap())
    });
    let requests: Vec<GenerationRequest> = (0..4)
        .map(|_| GenerationRequest {
            pixels: pixels.clone(),
            ids: ids.clone(),
        })
        .collect();
    let mixed: Vec<GenerationRequest> = [
        "put the carrot on the plate",
        "pick up the spoon",
        "put the yellow block on the green block",
        "put the eggplant in the sink",
    ]
    .iter()
    .map(|i| GenerationRequest {
        pixels: pixels.clone(),
        ids: model.prompt_ids(&Preset::Ecot.prompt(i)).unwrap(),
    })
    .collect();
    for (name, batch) in [("four_ecot", &requests), ("four_ecot_lengths", &mixed)] {
        group.bench_function(format!("{name}_one_by_one"), |b| {
            b.iter(|| {
                for r in batch {
                    model.generate(&r.pixels, &r.ids, 64).unwrap();
                }
            })
        });
        group.bench_function(format!("{name}_as_one_batch"), |b| {
            b.iter(|| model.generate_batch(batch, 64).unwrap())
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
