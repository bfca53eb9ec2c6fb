//! Which frames training draws and what it shows of them: the idle tail and the expert's
//! waits left out, capped tasks, phase balancing, and shifted images whose chains move with them.

use std::path::Path;

use candle_core::Device;
use sinkbench_bench::train::curves;
use sinkbench_bench::train::data::{self, Selection};
use sinkbench_bench::train::{train, Recipe};
use tokenizers::Tokenizer;

use super::fixtures::*;

#[test]
fn the_idle_tail_after_done_is_cut_and_nothing_before_it() {
    let (robot, _) = datasets();
    let all = Selection::default();
    let (_, every) = data::load(robot, 8, &all).unwrap();
    let keep2 = Selection {
        done_frames: Some(2),
        ..all.clone()
    };
    let (_, trimmed) = data::load(robot, 8, &keep2).unwrap();
    let ds = sinkbench_bench::dataset::read::Dataset::open(robot).unwrap();
    let mut expected = 0;
    for meta in &ds.episodes {
        let ep = ds.episode(meta.episode_index).unwrap();
        let first_done = ep
            .frames
            .iter()
            .position(|f| f.subtask == data::DONE_SUBTASK)
            .expect("a successful episode reaches `done`");
        assert!(
            first_done + 2 < ep.frames.len(),
            "the collection runs on past the end (an idle tail)"
        );
        let kept: Vec<&data::RawFrame> = trimmed
            .iter()
            .filter(|f| f.episode == meta.episode_index)
            .collect();
        assert_eq!(kept.len(), first_done + 2, "episode {}", meta.episode_index);
        // What is kept is the episode's beginning, frame for frame, the last two saying done.
        let whole: Vec<&data::RawFrame> = every
            .iter()
            .filter(|f| f.episode == meta.episode_index)
            .collect();
        for (k, w) in kept.iter().zip(&whole) {
            assert_eq!((&k.chain, &k.image), (&w.chain, &w.image));
        }
        assert!(kept[first_done + 1].chain.contains("SUBTASK: done"));
        assert!(!kept[first_done - 1].chain.contains("SUBTASK: done"));
        expected += first_done + 2;
    }
    assert_eq!(trimmed.len(), expected);
    assert_eq!(
        data::trim_done(&["reach", "lift"], Some(2)),
        2,
        "never done: all kept"
    );
    assert_eq!(data::trim_done(&["reach", "done", "done"], None), 3);
}

#[test]
fn the_experts_waits_are_dropped_and_nothing_else() {
    let still = |g: f32| Some([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, g]);
    let moving = |g: f32| Some([0.0, 0.0, 0.04, 0.0, 0.0, 0.0, g]);
    // Down open, close (a gripper change), wait twice, lift, done at rest.
    let actions = [
        moving(1.0),
        still(0.0),
        still(0.0),
        still(0.0),
        moving(0.0),
        still(0.0),
    ];
    let subtasks = ["reach", "grasp", "grasp", "lift", "lift", "done"];
    assert_eq!(
        data::noops(&actions, &subtasks),
        [false, false, true, true, false, false]
    );
    assert_eq!(
        data::noops(&[None, None], &["reach", "reach"]),
        [false, false]
    );

    // On collected episodes: what is left out is exactly their no-ops, and there are some.
    let (robot, _) = datasets();
    let keep2 = Selection {
        done_frames: Some(2),
        ..Selection::default()
    };
    let (_, all) = data::load(robot, 8, &keep2).unwrap();
    let (_, kept) = data::load(
        robot,
        8,
        &Selection {
            drop_noops: true,
            ..keep2
        },
    )
    .unwrap();
    let ds = sinkbench_bench::dataset::read::Dataset::open(robot).unwrap();
    let mut dropped = 0;
    let mut k = 0;
    let mut a = 0;
    for meta in &ds.episodes {
        let ep = ds.episode(meta.episode_index).unwrap();
        let acts: Vec<Option<[f32; 7]>> = ep.frames.iter().map(|f| f.action).collect();
        let subs: Vec<&str> = ep.frames.iter().map(|f| f.subtask.as_str()).collect();
        let noop = data::noops(&acts, &subs);
        let n = all
            .iter()
            .filter(|f| f.episode == meta.episode_index)
            .count();
        for (i, &is_noop) in noop.iter().enumerate().take(n) {
            if is_noop {
                dropped += 1;
                let (x, prev) = (acts[i].unwrap(), acts[i - 1].unwrap());
                assert!(x[..6].iter().all(|v| v.abs() < data::NOOP_EPS) && x[6] == prev[6]);
            } else {
                assert_eq!(
                    (&kept[k].chain, &kept[k].image),
                    (&all[a + i].chain, &all[a + i].image)
                );
                k += 1;
            }
        }
        a += n;
    }
    assert_eq!((k, a), (kept.len(), all.len()));
    assert!(dropped > 0, "the expert waits for its fingers");
    assert_eq!(all.len() - kept.len(), dropped);
}

#[test]
fn a_shifted_frame_moves_its_chain_with_its_image() {
    use sinkbench_bench::train::augment::{draw_shifts, shift_chain, shift_image, Shift};
    use sinkbench_policies::ecot::parse_chain;

    // The image: a marked pixel moves by the shift; pixels shifted in repeat the edge.
    let side = 6;
    let mut img = vec![0u8; side * side * 3];
    let at = |x: usize, y: usize| (y * side + x) * 3;
    img[at(2, 3)] = 200;
    img[at(0, 0) + 1] = 90;
    let s = Shift { dx: 1, dy: -2 };
    let out = shift_image(&img, side, s).unwrap();
    assert_eq!(out[at(3, 1)], 200);
    assert_eq!(out[at(2, 3)], 0);
    assert_eq!(out[at(0, 0) + 1], 0, "row 0 now shows row 2");
    assert_eq!(out[at(1, 5)], 0);
    assert!(shift_image(&img[1..], side, s).is_err());
    // The chain's 256-px coordinates move by the same fraction of the image.
    assert_eq!(s.in_chain(32), Shift { dx: 8, dy: -16 });

    // Every collected chain, robot and hand, shifts: boxes and points move (clamped to the
    // image), and nothing else in the chain changes.
    let (robot, hand) = datasets();
    let s = Shift { dx: 40, dy: -30 };
    let clamp = |v: i32| v.clamp(0, 255);
    let mut moved = 0;
    for ds in [robot, hand] {
        let (_, frames) = data::load(ds, 8, &Selection::default()).unwrap();
        for f in &frames {
            let text = shift_chain(&f.chain, s).unwrap();
            let (a, b) = (
                parse_chain(&f.chain).reasoning,
                parse_chain(&text).reasoning,
            );
            let (ba, bb) = (
                a.visible_objects.clone().unwrap(),
                b.visible_objects.clone().unwrap(),
            );
            assert_eq!(ba.len(), bb.len());
            for (x, y) in ba.iter().zip(&bb) {
                assert_eq!(x.name, y.name);
                let [x0, y0, x1, y1] = x.bbox;
                assert_eq!(
                    y.bbox,
                    [
                        clamp(x0 + 40),
                        clamp(y0 - 30),
                        clamp(x1 + 40),
                        clamp(y1 - 30)
                    ]
                );
            }
            for (p, q) in a
                .gripper
                .clone()
                .unwrap()
                .iter()
                .zip(b.gripper.clone().unwrap())
            {
                assert_eq!(q, [clamp(p[0] + 40), clamp(p[1] - 30)]);
            }
            let strip = |mut r: sinkbench_policies::ecot::Reasoning| {
                r.visible_objects = None;
                r.gripper = None;
                r
            };
            assert_eq!(strip(a), strip(b));
            moved += usize::from(text != f.chain);
        }
        assert!(moved > 0);
    }
    assert!(shift_chain("TASK:  two spaces", s).is_err());

    // The tokenizer of a trained checkpoint has every coordinate a shift can write.
    let tok = Tokenizer::from_file(trained().join("tokenizer.json")).unwrap();
    let (_, frames) = data::load(robot, 8, &Selection::default()).unwrap();
    for s in [Shift { dx: 255, dy: 255 }, Shift { dx: -97, dy: 13 }] {
        let text = shift_chain(&frames[0].chain, s).unwrap();
        let ids = tok.encode(text.as_str(), false).unwrap().get_ids().to_vec();
        assert!(!ids.contains(&0), "an unknown piece in {text:?}");
    }

    // Shifts are drawn from (seed, step) alone, within the bound.
    let d = draw_shifts(3, 7, 64, 4);
    assert_eq!(d, draw_shifts(3, 7, 64, 4));
    assert_ne!(d, draw_shifts(3, 8, 64, 4));
    assert!(d.iter().all(|s| s.dx.abs() <= 4 && s.dy.abs() <= 4));
    assert!(d.iter().any(|s| s.dx == 4) && d.iter().any(|s| s.dy == -4));
    assert!(draw_shifts(3, 7, 5, 0).iter().all(|s| s.is_zero()));
}

#[test]
fn a_shifting_run_is_deterministic_and_trains_on_other_pixels() {
    let mut opts = tiny(Recipe::EcotGt, 4);
    opts.shift_px = 3;
    let (a, b, c) = (scratch("shift-a"), scratch("shift-b"), scratch("shift-c"));
    train(&opts, &a, &Device::Cpu, false, None).unwrap();
    train(&opts, &b, &Device::Cpu, false, Some(2)).unwrap();
    train(&opts, &b, &Device::Cpu, false, None).unwrap();
    let losses = |d: &Path| -> Vec<f64> {
        curves::read(&d.join("train/loss.csv"), usize::MAX)
            .unwrap()
            .into_iter()
            .map(|r| r.loss)
            .collect()
    };
    assert_eq!(losses(&a), losses(&b));
    assert_eq!(
        std::fs::read(a.join("model.safetensors")).unwrap(),
        std::fs::read(b.join("model.safetensors")).unwrap()
    );
    let mut plain = opts.clone();
    plain.shift_px = 0;
    train(&plain, &c, &Device::Cpu, false, None).unwrap();
    // Same initial weights, same frames: the first step's loss differs only by the shifts.
    assert_ne!(losses(&a)[0], losses(&c)[0]);
    assert_eq!(
        std::fs::read(a.join("tokenizer.json")).unwrap(),
        std::fs::read(c.join("tokenizer.json")).unwrap()
    );
}

#[test]
fn a_capped_task_keeps_its_first_episodes_and_the_others_all() {
    use sinkbench_bench::train::data::EpisodeCap;
    let (_, hand) = datasets();
    let episodes = |sel: &Selection| -> Vec<usize> {
        let (_, frames) = data::load(hand, 8, sel).unwrap();
        let mut e: Vec<usize> = frames.iter().map(|f| f.episode).collect();
        e.dedup();
        e
    };
    let all = episodes(&Selection::default());
    assert_eq!(all, [0, 1, 2]);
    let cap = |task: &str, n| Selection {
        caps: vec![EpisodeCap {
            task: task.into(),
            episodes: n,
        }],
        ..Selection::default()
    };
    assert_eq!(episodes(&cap(TASK_HAND, 2)), [0, 1]);
    assert!(data::load(hand, 8, &cap(TASK_HAND, 0)).is_err());
    assert_eq!(episodes(&cap("human_pick_up_tape", 0)), all);
    // With an axis (RAD-A), a cap on a task of that axis still keeps its first episodes, and
    // one on a task of another axis is no error: the axis has left its episodes out.
    let on_axis = |axis, n| Selection {
        axis: Some(axis),
        ..cap(TASK_HAND, n)
    };
    assert_eq!(
        episodes(&on_axis(sinkbench_tasks::spec::Axis::Compositional, 2)),
        [0, 1]
    );
    let err = data::load(hand, 8, &on_axis(sinkbench_tasks::spec::Axis::NewObject, 2))
        .unwrap_err()
        .to_string();
    assert!(err.contains("no episodes of axis `new_object`"), "{err}");
    let err = data::load(hand, 8, &cap(TASK_HAND, 4))
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("4 episodes") && err.contains("3 there") && err.contains("--task-episodes"),
        "{err}"
    );
    // A recipe without human videos refuses a cap.
    let mut o = tiny(Recipe::Ecot, 1);
    o.human_caps = cap(TASK_HAND, 1).caps;
    let err = train(&o, &scratch("cap"), &Device::Cpu, false, None)
        .unwrap_err()
        .to_string();
    assert!(err.contains("--human-episodes"), "{err}");
}

#[test]
fn phase_balancing_draws_each_subtask_phase_about_equally() {
    let (robot, _) = datasets();
    let (_, frames) = data::load(robot, 8, &Selection::default()).unwrap();
    let phases: Vec<String> = frames.iter().map(|f| data::phase(&f.chain)).collect();
    assert!(phases.iter().all(|p| !p.is_empty()));
    assert!(phases.iter().any(|p| p == "reach") && phases.iter().any(|p| p == "lift"));
    let kinds: std::collections::BTreeSet<&String> = phases.iter().collect();
    // Power 0: every frame weighs 1.
    let flat = data::phase_weights(&phases, 0.0);
    assert_eq!(flat.last().copied(), Some(phases.len() as f64));
    // Power 1: each phase weighs 1 in all.
    let even = data::phase_weights(&phases, 1.0);
    assert!((even.last().unwrap() - kinds.len() as f64).abs() < 1e-9);
    // Draws follow the weights, from (seed, step) alone.
    let mut drawn: std::collections::BTreeMap<&str, usize> = Default::default();
    let n = 200;
    for step in 0..n {
        let (r, h) = data::draw_weighted(5, step, (16, &even), (0, 0));
        assert_eq!(r, data::draw_weighted(5, step, (16, &even), (0, 0)).0);
        assert!(h.is_empty());
        for i in r {
            *drawn.entry(phases[i].as_str()).or_default() += 1;
        }
    }
    let share = 1.0 / kinds.len() as f64;
    for k in &kinds {
        let got = drawn.get(k.as_str()).copied().unwrap_or(0) as f64 / (16 * n) as f64;
        assert!(
            (got - share).abs() < 0.35 * share,
            "{k}: {got:.3} against {share:.3}"
        );
    }
    // A balanced run trains, deterministically; out-of-range powers are refused.
    let mut o = tiny(Recipe::Ecot, 3);
    o.phase_balance = 1.0;
    let (a, b) = (scratch("phase-a"), scratch("phase-b"));
    train(&o, &a, &Device::Cpu, false, None).unwrap();
    train(&o, &b, &Device::Cpu, false, None).unwrap();
    assert_eq!(
        std::fs::read(a.join("model.safetensors")).unwrap(),
        std::fs::read(b.join("model.safetensors")).unwrap()
    );
    o.phase_balance = 1.5;
    let err = train(&o, &scratch("phase-c"), &Device::Cpu, false, None)
        .unwrap_err()
        .to_string();
    assert!(err.contains("--phase-balance"), "{err}");
}
