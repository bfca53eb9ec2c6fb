//! Physical facts of the simulation core: objects rest when untouched, the controller tracks
//! Bridge deltas, and episodes are bit-for-bit deterministic on any thread.

mod common;

use common::*;
use rand_free::Lcg;
use rayon::prelude::*;
use sinkbench_sim::*;

mod rand_free {
    use sinkbench_policies::openvla::BRIDGE_ORIG;

    /// A tiny deterministic generator, so the tests need no extra crate.
    pub struct Lcg(pub u64);
    impl Lcg {
        pub fn next_f64(&mut self) -> f64 {
            self.0 = self
                .0
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (self.0 >> 11) as f64 / (1u64 << 53) as f64
        }

        /// A uniform arm action in the bridge_orig q01..q99 box, gripper 0.
        pub fn bridge_action(&mut self) -> [f64; 7] {
            let mut a = [0.0; 7];
            for (i, v) in a.iter_mut().enumerate().take(6) {
                *v = BRIDGE_ORIG.q01[i]
                    + (BRIDGE_ORIG.q99[i] - BRIDGE_ORIG.q01[i]) * self.next_f64();
            }
            a
        }
    }
}

#[test]
fn untouched_objects_stay_at_rest_for_ten_seconds() {
    // Every catalog object on the counter in a 20 cm grid beyond the stove, clear of the sink
    // and of each other; the arm holds still.
    let ids: Vec<String> = assets().catalog.iter().map(|e| e.id.clone()).collect();
    let objects: Vec<PlacedObject> = ids
        .iter()
        .enumerate()
        .map(|(i, id)| {
            let (row, col) = (i / 5, i % 5);
            PlacedObject::on_counter(id, 0.44 - 0.20 * col as f64, -0.55 - 0.20 * row as f64, 0.0)
        })
        .collect();
    let mut w = World::build(
        assets(),
        &SceneSpec::with_objects(objects),
        &SimSettings::default(),
    )
    .expect("scene builds");
    // Round toys (eggplant, corn) first roll onto a stable face.
    w.settle(3.0).expect("settles");
    let start: Vec<_> = ids.iter().map(|id| w.object_pose(id).unwrap()).collect();
    w.settle(10.0).expect("no blow-up in 10 s");
    for (id, p0) in ids.iter().zip(&start) {
        let p1 = w.object_pose(id).unwrap();
        let drift = (p1.translation.vector - p0.translation.vector).norm();
        let turn = p1.rotation.angle_to(&p0.rotation);
        assert!(drift < 0.002, "{id} drifted {:.2} mm in 10 s", drift * 1e3);
        assert!(turn < 0.02, "{id} turned {turn:.3} rad in 10 s");
        assert!(w.object_speed(id).unwrap() < 1e-3, "{id} still moving");
    }
}

#[test]
fn controller_reaches_bridge_deltas_within_5mm_and_3_degrees() {
    let mut w = World::build(assets(), &SceneSpec::default(), &SimSettings::default()).unwrap();
    // Rise clear of the sink rim first: the start pose hangs over the basin.
    for _ in 0..2 {
        w.step(&Action::EeDelta([0.0, 0.0, 0.04, 0.0, 0.0, 0.0, 1.0]))
            .unwrap();
    }
    let mut rng = Lcg(7);
    let (mut worst_p, mut worst_r) = (0.0f64, 0.0f64);
    for step in 0..40 {
        let mut a = rng.bridge_action();
        // Keep the random walk inside a box above the counter, away from the sink.
        let t = w.controller().unwrap().target_pose().translation.vector;
        for (i, (lo, hi)) in [(0.18, 0.34), (-0.05, 0.20), (0.15, 0.30)]
            .iter()
            .enumerate()
        {
            if (t[i] < *lo && a[i] < 0.0) || (t[i] > *hi && a[i] > 0.0) {
                a[i] = -a[i];
            }
        }
        a[6] = if step % 10 < 5 { 1.0 } else { 0.0 };
        let info = w.step(&Action::EeDelta(a)).unwrap();
        if info.control.clamped {
            continue;
        }
        let target = *w.controller().unwrap().target_pose();
        let ee = w.ee_pose();
        worst_p = worst_p.max((target.translation.vector - ee.translation.vector).norm());
        worst_r = worst_r.max(target.rotation.angle_to(&ee.rotation).to_degrees());
    }
    assert!(
        worst_p < 0.005,
        "worst position error {:.2} mm",
        worst_p * 1e3
    );
    assert!(worst_r < 3.0, "worst orientation error {worst_r:.2} deg");
}

fn episode(seed: u64) -> Vec<Vec<[f32; 7]>> {
    let mut w = World::build(
        assets(),
        &pick_scene("green_cube", 0.1 * seed as f64),
        &SimSettings::default(),
    )
    .unwrap();
    let mut rng = Lcg(seed);
    let mut traj = Vec::new();
    for _ in 0..15 {
        let mut a = rng.bridge_action();
        a[6] = rng.next_f64();
        w.step(&Action::EeDelta(a)).unwrap();
        traj.push(w.body_poses());
    }
    traj
}

#[test]
fn same_episode_gives_bit_identical_trajectories_on_any_thread() {
    let reference: Vec<_> = (1..=4).map(episode).collect();
    for threads in [1, 3] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let parallel: Vec<_> = pool.install(|| (1..=4u64).into_par_iter().map(episode).collect());
        assert!(
            parallel == reference,
            "trajectories differ with {threads} threads"
        );
    }
    assert!(
        reference[0] != reference[1],
        "different seeds should give different trajectories"
    );
}

#[test]
fn out_of_reach_targets_are_clamped_and_flagged_not_panicking() {
    let mut w = World::build(assets(), &SceneSpec::default(), &SimSettings::default()).unwrap();
    let info = w
        .step(&Action::EePose {
            position: [2.0, 0.0, 0.2],
            rpy: [0.0, 1.57, 0.0],
            gripper: 1.0,
        })
        .unwrap();
    assert!(info.control.clamped, "a target 2 m away must be flagged");
    let q = *w.controller().unwrap().joint_target();
    for (qi, [lo, hi]) in q.iter().zip(w.controller().unwrap().kinematics().limits()) {
        assert!(
            *qi >= *lo && *qi <= *hi,
            "joint target {qi} outside [{lo}, {hi}]"
        );
    }
    let info = w
        .step(&Action::Joints {
            q: [0.0, 5.0, 0.0, 0.0, 0.0, 0.0],
            gripper: 0.0,
        })
        .unwrap();
    assert!(
        info.control.clamped,
        "shoulder 5 rad exceeds its limit and must be flagged"
    );
}

#[test]
fn a_blocked_arm_once_freed_does_not_lunge() {
    // The controller sees only the measured pose: an arm held where it is for 12 steps while
    // 2 cm deltas arrive (24 cm commanded) is a blocked arm. Its target must stay within one
    // lead of the arm, so that once freed it moves at most that far in a step, where a
    // target that ran on would throw it 24 cm (the real WidowX env's effort check stops a
    // pushing arm long before that).
    use sinkbench_sim::controller::{Controller, MAX_LEAD};
    use sinkbench_sim::scene::SINK_INIT_QPOS;
    let q0: [f64; 6] = std::array::from_fn(|i| SINK_INIT_QPOS[i]);
    let mut c = Controller::new(
        assets().kinematics.clone(),
        q0,
        [0.015, 0.037],
        true,
        &SimSettings::default(),
    );
    let held = *c.target_pose();
    let mut bounded = 0;
    for _ in 0..12 {
        let info = c
            .set_action(
                &Action::EeDelta([0.02, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0]),
                &held,
            )
            .unwrap();
        assert!(!info.clamped, "24 cm along x stays in reach");
        bounded += usize::from(info.lead_bounded);
        let lead = (c.target_pose().translation.vector - held.translation.vector).norm();
        assert!(
            lead <= MAX_LEAD + 0.02 + 1e-6,
            "the target ran {lead:.3} m ahead of a blocked arm"
        );
    }
    assert!(
        bounded >= 9,
        "the lead was bounded in {bounded} of 12 steps"
    );
    // An arm that follows its target is never drawn back.
    let mut free = Controller::new(
        assets().kinematics.clone(),
        q0,
        [0.015, 0.037],
        true,
        &SimSettings::default(),
    );
    for _ in 0..12 {
        let at = *free.target_pose();
        let info = free
            .set_action(&Action::EeDelta([0.02, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0]), &at)
            .unwrap();
        assert!(!info.lead_bounded);
    }
}

#[test]
fn an_arm_pressed_into_the_basin_rises_at_once() {
    // Pressed down into the sink's floor for 12 steps (60 cm commanded), then lifted: with an
    // unbounded lead the arm would stay pressed until 60 cm of lift had been commanded back.
    let mut w = World::build(assets(), &SceneSpec::default(), &SimSettings::default()).unwrap();
    for _ in 0..12 {
        w.step(&Action::EeDelta([0.0, 0.0, -0.05, 0.0, 0.0, 0.0, 1.0]))
            .unwrap();
    }
    let low = w.ee_pose().translation.z;
    for _ in 0..3 {
        w.step(&Action::EeDelta([0.0, 0.0, 0.03, 0.0, 0.0, 0.0, 1.0]))
            .unwrap();
    }
    // The first lift spends the 5 cm lead; the next two raise the arm.
    let risen = w.ee_pose().translation.z - low;
    assert!(
        risen > 0.02,
        "three 3 cm lifts after the press raised the arm {risen:.3} m"
    );
}
