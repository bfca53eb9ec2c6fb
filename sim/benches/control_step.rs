//! One 5 Hz control step (50 physics substeps at 250 Hz) of the WidowX with 10 objects on the
//! counter, as MuJoCo's anchor measures it (../shared/anchors/mujoco_wx250s_bench.py, c2/c3):
//! `resting` holds the arm still beside 10 resting objects; `sweeping` moves the gripper 2 cm
//! above the counter through them, so contacts are made and broken every step.

use criterion::{criterion_group, criterion_main, BatchSize, Criterion};
use sinkbench_sim::scene::{COUNTER_HEIGHT, ROBOT_BASE_POSITION};
use sinkbench_sim::{Action, PlacedObject, SceneSpec, SimAssets, SimSettings, World};

/// Control steps of one sweep along the arc and back.
const SWEEP_STEPS: usize = 36;

/// Radius of the object ring around the robot base, as in the MuJoCo anchor (m).
const RING: f64 = 0.30;

/// Angles of the ring (world frame, about the base): the arc on the robot's left, where the
/// counter is flat (the sink is in front-right).
fn ring_angle(i: usize) -> f64 {
    (-130.0 + 120.0 * i as f64 / 9.0_f64).to_radians()
}

fn scene() -> SceneSpec {
    // Cubes, shakers, bottles and small toys, 3-12 cm tall, like the anchor's boxes and cylinders.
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
        "potato",
    ];
    let [bx, by, _] = ROBOT_BASE_POSITION;
    let objects = ids
        .iter()
        .enumerate()
        .map(|(i, id)| {
            let a = ring_angle(i);
            PlacedObject::on_counter(id, bx + RING * a.cos(), by + RING * a.sin(), 0.0)
                .named(&format!("o{i}"))
        })
        .collect();
    SceneSpec::with_objects(objects)
}

/// Top-down end-effector pose over the ring at world angle `a`, fingertips 2 cm above the
/// counter (base frame: the base is turned a half turn, so world angle a is base angle a - pi).
fn low_pose(a: f64) -> Action {
    pose_over_ring(a, 0.02)
}

/// Top-down pose over the ring at world angle `a`, fingertips `clearance` above the counter.
fn pose_over_ring(a: f64, clearance: f64) -> Action {
    let b = a - std::f64::consts::PI;
    let z = COUNTER_HEIGHT - ROBOT_BASE_POSITION[2] + clearance + 0.0156;
    Action::EePose {
        position: [RING * b.cos(), RING * b.sin(), z],
        rpy: [0.0, std::f64::consts::FRAC_PI_2, b],
        gripper: 1.0,
    }
}

/// From the start pose (which hangs over the sink) up, across, and down to the ring's start.
fn go_to_ring(world: &mut World) {
    world
        .step(&Action::EeDelta([0.0, 0.0, 0.04, 0.0, 0.0, 0.0, 1.0]))
        .expect("step");
    world
        .step(&Action::EeDelta([0.0, 0.0, 0.04, 0.0, 0.0, 0.0, 1.0]))
        .expect("step");
    world
        .step(&pose_over_ring(ring_angle(0) - 0.2, 0.15))
        .expect("step");
    world.settle(0.4).expect("settle");
    world.step(&low_pose(ring_angle(0) - 0.2)).expect("step");
    world.settle(0.4).expect("settle");
}

fn bench(c: &mut Criterion) {
    let assets = SimAssets::load_default().expect("assets");
    let settings = SimSettings::default();
    let mut g = c.benchmark_group("control_step");
    g.sample_size(30);

    let mut world = World::build(&assets, &scene(), &settings).expect("world");
    world.settle(2.0).expect("settle");
    g.bench_function("arm_10_objects_resting", |b| {
        b.iter(|| world.step(&Action::HOLD_OPEN).expect("step"))
    });

    // The sweep pushes the objects out of the ring, so each sample starts from a fresh scene
    // (set-up untimed) and times one full sweep of SWEEP_STEPS control steps along the arc and
    // back; divide by SWEEP_STEPS for the cost of one step.
    let fresh = || {
        let mut world = World::build(&assets, &scene(), &settings).expect("world");
        world.settle(1.0).expect("settle");
        go_to_ring(&mut world);
        world
    };
    g.sample_size(10);
    g.bench_function("arm_10_objects_sweep_36_steps", |b| {
        b.iter_batched(
            fresh,
            |mut world| {
                for k in 0..SWEEP_STEPS {
                    // 0.12 rad (3.6 cm at the ring) per step, end to end of the arc and back.
                    let t = if k < SWEEP_STEPS / 2 {
                        k
                    } else {
                        SWEEP_STEPS - k
                    } as f64
                        / (SWEEP_STEPS / 2) as f64;
                    let a = ring_angle(0) - 0.2 + t * (ring_angle(9) - ring_angle(0) + 0.4);
                    world.step(&low_pose(a)).expect("step");
                }
                world
            },
            BatchSize::LargeInput,
        )
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
