//! One 5 Hz control step (100 physics substeps at 500 Hz) of the WidowX with 10 objects on the
//! counter, as MuJoCo's anchor measures it (../shared/anchors/mujoco_wx250s_bench.py, c2/c3):
//! `resting` holds the arm still beside 10 resting objects; `sweeping` moves the gripper low
//! through them so contacts are made and broken.

use criterion::{criterion_group, criterion_main, Criterion};
use sinkbench_sim::{Action, PlacedObject, SceneSpec, SimAssets, SimSettings, World};

fn scene() -> SceneSpec {
    // 5 cubes and 5 bottles-like cylinders on a ring 0.30 m from the base, as in the anchor.
    let ids = [
        "green_cube",
        "salt",
        "yellow_cube",
        "bottle",
        "sushi",
        "milk",
        "green_cube",
        "salt",
        "tiger",
        "corn",
    ];
    let objects = ids
        .iter()
        .enumerate()
        .map(|(i, id)| {
            let a = -0.9 + 1.8 * i as f64 / 9.0; // around the front of the robot (base faces -x)
            let (x, y) = (0.127 - 0.30 * a.cos(), 0.06 - 0.30 * a.sin());
            PlacedObject::on_counter(id, x, y, 0.0).named(&format!("o{i}"))
        })
        .collect();
    SceneSpec::with_objects(objects)
}

fn bench(c: &mut Criterion) {
    let assets = SimAssets::load_default().expect("assets");
    let settings = SimSettings::default();
    let mut g = c.benchmark_group("control_step");
    g.sample_size(30);

    let mut world = World::build(&assets, &scene(), &settings).expect("world");
    world.settle(1.0).expect("settle");
    g.bench_function("arm_10_objects_resting", |b| {
        b.iter(|| world.step(&Action::HOLD_OPEN).expect("step"))
    });

    let mut world = World::build(&assets, &scene(), &settings).expect("world");
    world.settle(0.5).expect("settle");
    // Lower the gripper toward the counter, then sweep sideways through the ring.
    for _ in 0..6 {
        world
            .step(&Action::EeDelta([0.0, 0.0, -0.026, 0.0, 0.0, 0.0, 1.0]))
            .ok();
    }
    let mut k = 0usize;
    g.bench_function("arm_10_objects_sweeping", |b| {
        b.iter(|| {
            k += 1;
            let dy = if (k / 8).is_multiple_of(2) {
                0.035
            } else {
                -0.035
            };
            world
                .step(&Action::EeDelta([0.0, dy, 0.0, 0.0, 0.0, 0.0, 1.0]))
                .expect("step")
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
