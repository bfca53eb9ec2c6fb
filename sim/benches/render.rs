//! Milliseconds per frame of the Bridge sink view (colour + depth + segmentation read back)
//! with the arm and 10 objects in the sink, on whatever adapter the machine picks (lavapipe
//! here once scripts/setup.sh ran). `view` is the camera's native 640x480; `view_at_256x256`
//! renders the policy's size directly, as the runner does for policies that look
//! (`_no_shadows`: without the shadow pass); `truth_only_at_256x256` draws segmentation and
//! depth alone, as the runner does for the expert, which does not look; `with_truth` adds one
//! 640x480 pass per object for the visible fractions. The `two_threads_*` cases render 256x256 frames from
//! two threads at once, each with its own device or both on one, and report the time per pair.

use criterion::{criterion_group, criterion_main, Criterion};

use sinkbench_sim::render::{Camera, Look, RenderOptions, Renderer};
use sinkbench_sim::scene::{SINK_BASIN_CENTER, SINK_BASIN_FLOOR};
use sinkbench_sim::{PlacedObject, SceneSpec, SimAssets, SimSettings, World};

fn world(assets: &SimAssets) -> World {
    let ids = [
        "green_cube",
        "salt",
        "yellow_cube",
        "sushi",
        "cupcake",
        "tiger",
        "green_cube",
        "salt",
        "sushi",
        "potato",
    ];
    let [bx, by] = SINK_BASIN_CENTER;
    let objects = ids
        .iter()
        .enumerate()
        .map(|(i, id)| {
            let (r, c) = (i / 4, i % 4);
            let mut o = PlacedObject::on_counter(
                id,
                bx - 0.045 + 0.03 * c as f64,
                by - 0.04 + 0.04 * r as f64,
                0.0,
            );
            o.position[2] = SINK_BASIN_FLOOR;
            o.named(&format!("o{i}"))
        })
        .collect();
    let mut w = World::build(
        assets,
        &SceneSpec::with_objects(objects),
        &SimSettings::default(),
    )
    .expect("world");
    w.settle(0.4).expect("settle");
    w
}

fn bench(c: &mut Criterion) {
    // As the sinkbench binary does (see its docs): keep the rasterizer's freed memory.
    sinkbench_sim::render::keep_freed_memory();
    let assets = SimAssets::load_default().expect("assets");
    let w = world(&assets);
    let r = Renderer::new(&assets, &w, RenderOptions::default()).expect("adapter");
    eprintln!(
        "adapter: {}; {} triangles a frame",
        r.adapter,
        r.triangles(&assets, &w)
    );
    let cam = Camera::bridge_sink(w.base_pose());
    let small = cam.scaled(256, 256);
    let look = Look::default();
    let mut g = c.benchmark_group("render_sink_640x480");
    g.sample_size(30);
    g.bench_function("view", |b| {
        b.iter(|| {
            r.render_with(&assets, &w, &cam, &look, false)
                .expect("frame")
        })
    });
    g.bench_function("view_at_256x256", |b| {
        b.iter(|| {
            r.render_with(&assets, &w, &small, &look, false)
                .expect("frame")
        })
    });
    let flat = Renderer::new(
        &assets,
        &w,
        RenderOptions {
            shadows: false,
            ..RenderOptions::default()
        },
    )
    .expect("adapter");
    g.bench_function("view_at_256x256_no_shadows", |b| {
        b.iter(|| {
            flat.render_with(&assets, &w, &small, &look, false)
                .expect("frame")
        })
    });
    g.bench_function("truth_only_at_256x256", |b| {
        b.iter(|| r.render_truth(&assets, &w, &small).expect("frame"))
    });
    g.bench_function("with_truth", |b| {
        b.iter(|| r.render(&assets, &w, &cam, &look).expect("frame"))
    });
    let r2 = Renderer::new(&assets, &w, RenderOptions::default()).expect("adapter");
    // Two frames at once at the runner's size: each thread with its own device, or both
    // threads sharing one (a renderer is Sync; its targets are per call).
    for (name, other) in [
        ("two_threads_own_devices", &r2),
        ("two_threads_one_device", &r),
    ] {
        g.bench_function(name, |b| {
            b.iter(|| {
                std::thread::scope(|s| {
                    let a = s.spawn(|| {
                        r.render_with(&assets, &w, &small, &look, false)
                            .expect("frame")
                    });
                    let b2 = s.spawn(|| {
                        other
                            .render_with(&assets, &w, &small, &look, false)
                            .expect("frame")
                    });
                    (a.join().ok(), b2.join().ok())
                })
            })
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
