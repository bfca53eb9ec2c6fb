//! `sinkbench train`: the tiny configuration learns (falling loss) from small collected
//! datasets; the recipes supervise what the RAD paper says (loss masks, and the gradient they
//! let through); training is deterministic and resumes to the same bytes; the checkpoint
//! reloads through the evaluation loader to the same tokens, and runs through `eval`.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

use candle_core::{DType, Device, Tensor, Var};
use common::assets;
use sinkbench_bench::collect::{collect, CollectOptions};
use sinkbench_bench::results::rows::read_rows;
use sinkbench_bench::train::batch::{pad, weighted_nll, Padded};
use sinkbench_bench::train::curves;
use sinkbench_bench::train::data::{self, Selection};
use sinkbench_bench::train::params::Params;
use sinkbench_bench::train::recipe::{FrameText, SequenceBuilder};
use sinkbench_bench::train::{train, ModelSize, OptimSettings, Recipe, TrainOptions};
use sinkbench_bench::trial::EmbodimentKind;
use sinkbench_policies::openvla::ActionTokenizer;
use sinkbench_policies::prismatic::init::param_specs;
use sinkbench_policies::prismatic::weights::Weights;
use sinkbench_policies::prismatic::{Kernels, PrismaticVla, VlaConfig};
use tokenizers::Tokenizer;

const TASK_ROBOT: &str = "train_put_carrot_on_plate";
const TASK_HAND: &str = "human_put_bottle_on_plate";

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("sinkbench-train-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// Small robot and hand datasets, collected once per test binary.
fn datasets() -> &'static (PathBuf, PathBuf) {
    static DATA: OnceLock<(PathBuf, PathBuf)> = OnceLock::new();
    DATA.get_or_init(|| {
        let dir = scratch("data");
        let get = |embodiment, suite: &str, task: &str, name: &str, seed| {
            let opts = CollectOptions {
                suites: vec![root().join(suite)],
                tasks: vec![task.to_string()],
                embodiment,
                episodes_per_task: 3,
                max_attempts: 8,
                seed,
                track_noise_px: 1.5,
                track_noise_m: 0.002,
                grip_rise: 0.0,
                action_noise: 0.0,
                deliberate_miss: 0.0,
                misaim: 0.0,
                task_episodes: Default::default(),
            };
            let out = dir.join(name);
            collect(&opts, assets(), 2, None, &out).expect("collects");
            out
        };
        (
            get(
                EmbodimentKind::Robot,
                "tasks/train/robot.yaml",
                TASK_ROBOT,
                "robot",
                1000,
            ),
            get(
                EmbodimentKind::Hand,
                "tasks/train/human.yaml",
                TASK_HAND,
                "hand",
                2000,
            ),
        )
    })
}

fn tiny(recipe: Recipe, steps: usize) -> TrainOptions {
    let (robot, hand) = datasets();
    let mut o = TrainOptions::new(recipe, robot.clone(), ModelSize::Tiny);
    if recipe.uses_human() {
        o.human = Some(hand.clone());
    }
    o.steps = steps;
    o.batch = 8;
    o.eval_every = 10;
    o.save_every = 10;
    o.val_frames = 16;
    o.optim = OptimSettings {
        lr: 3e-3,
        warmup: 5,
        ..OptimSettings::default()
    };
    o
}

/// A trained tiny `rad` checkpoint, made once.
fn trained() -> &'static PathBuf {
    static CKPT: OnceLock<PathBuf> = OnceLock::new();
    CKPT.get_or_init(|| {
        let out = scratch("rad");
        train(&tiny(Recipe::Rad, 60), &out, &Device::Cpu, false, None).expect("trains");
        out
    })
}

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

/// A checkpoint folder's model built over `Var`s, as training builds it.
fn var_model(dir: &Path) -> PrismaticVla {
    let config = VlaConfig::load(dir).unwrap();
    let tokenizer = Tokenizer::from_file(dir.join("tokenizer.json")).unwrap();
    let spec = ModelSize::Tiny.spec();
    let params = Params::init(&param_specs(&config, &spec.vits()), 0, &Device::Cpu).unwrap();
    params
        .load(&dir.join("model.safetensors"), &Device::Cpu)
        .unwrap();
    let weights = Weights::from_tensors(params.tensors(), &Device::Cpu, DType::F32);
    PrismaticVla::from_weights(dir, config, &weights, tokenizer, Kernels::Differentiable).unwrap()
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

/// The ids and weights of a robot and a human frame under `recipe`.
fn sequences(recipe: Recipe) -> (Tokenizer, Vec<sinkbench_bench::train::recipe::Sequence>) {
    let tok = Tokenizer::from_file(trained().join("tokenizer.json")).unwrap();
    let (robot, hand) = datasets();
    let (_, r) = data::load(robot, 8, &Selection::default()).unwrap();
    let (_, h) = data::load(hand, 8, &Selection::default()).unwrap();
    let b = SequenceBuilder::new(&tok).unwrap();
    let at = ActionTokenizer::new(tok.get_vocab_size(true) as u32);
    let mut out = Vec::new();
    for f in [&r[3], &r[40]] {
        let text = FrameText {
            instruction: &f.instruction,
            chain: &f.chain,
            action: f.action.map(|a| data::action_ids(&at, &a)),
            opening: None,
        };
        out.push(b.robot(recipe, &text).unwrap());
    }
    if recipe.uses_human() {
        for f in [&h[3], &h[40]] {
            let text = FrameText {
                instruction: &f.instruction,
                chain: &f.chain,
                action: None,
                opening: None,
            };
            out.push(b.human(recipe, &text).unwrap());
        }
    }
    (tok, out)
}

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
fn the_action_weight_weighs_the_seven_action_tokens_alone() {
    let tok = Tokenizer::from_file(trained().join("tokenizer.json")).unwrap();
    let (robot, _) = datasets();
    let (_, r) = data::load(robot, 8, &Selection::default()).unwrap();
    let at = ActionTokenizer::new(tok.get_vocab_size(true) as u32);
    let first_action = (tok.get_vocab_size(true) - 256) as u32;
    let plain = SequenceBuilder::new(&tok).unwrap();
    let heavy = SequenceBuilder::new(&tok).unwrap().with_action_weight(4.0);
    let (mut a, mut b) = (Vec::new(), Vec::new());
    for f in [&r[3], &r[40]] {
        let text = FrameText {
            instruction: &f.instruction,
            chain: &f.chain,
            action: f.action.map(|a| data::action_ids(&at, &a)),
            opening: None,
        };
        let (p, h) = (
            plain.robot(Recipe::Ecot, &text).unwrap(),
            heavy.robot(Recipe::Ecot, &text).unwrap(),
        );
        assert_eq!(p.ids, h.ids);
        for (j, (&wp, &wh)) in p.weights.iter().zip(&h.weights).enumerate() {
            if p.ids[j + 1] >= first_action {
                assert_eq!((wp, wh), (1.0, 4.0), "action target {j}");
            } else {
                assert_eq!(wp, wh, "target {j} ({})", p.ids[j + 1]);
            }
        }
        assert_eq!(h.weights.iter().filter(|&&w| w == 4.0).count(), 7);
        a.push(p);
        b.push(h);
    }
    // The loss is the weighted mean of the per-token losses: the actions count four times.
    let l = a.iter().map(|s| s.ids.len()).max().unwrap() - 1;
    let (pa, pb) = (pad(a.iter(), 2), pad(b.iter(), 2));
    let (targets, wa, wb) = (pa.targets, pa.weights, pb.weights);
    let logits = Tensor::randn(
        0f32,
        1.0,
        (2, l, tok.get_vocab_size(true) + 64),
        &Device::Cpu,
    )
    .unwrap();
    let (la, nll) = weighted_nll(&logits, &targets, &wa).unwrap();
    let (lb, _) = weighted_nll(&logits, &targets, &wb).unwrap();
    let nll = nll.to_vec2::<f32>().unwrap();
    let mean = |w: &[Vec<f32>]| {
        let (mut s, mut n) = (0f64, 0f64);
        for (row, wr) in nll.iter().zip(w) {
            for (&x, &wj) in row.iter().zip(wr) {
                s += f64::from(x * wj);
                n += f64::from(wj);
            }
        }
        s / n
    };
    for (loss, w) in [(la, &wa), (lb, &wb)] {
        let got = f64::from(loss.to_scalar::<f32>().unwrap());
        assert!((got - mean(w)).abs() < 1e-4, "{got} against {}", mean(w));
    }
    assert_ne!(mean(&wa), mean(&wb));
    // A weight that is not positive is refused.
    let mut o = tiny(Recipe::Ecot, 2);
    o.action_weight = 0.0;
    let err = train(&o, &scratch("action-weight"), &Device::Cpu, false, None)
        .unwrap_err()
        .to_string();
    assert!(err.contains("--action-weight"), "{err}");
}

#[test]
fn each_recipe_supervises_what_the_paper_says() {
    let is_action = |tok: &Tokenizer, id: u32| id as usize >= tok.get_vocab_size(true) - 256;
    for recipe in [Recipe::Openvla, Recipe::Ecot, Recipe::EcotGt, Recipe::Rad] {
        let (tok, seqs) = sequences(recipe);
        let robot = &seqs[0];
        let sup: Vec<u32> = robot.supervised().collect();
        // Robot frames: the answer, 7 action tokens and EOS, never the prompt.
        assert_eq!(*sup.last().unwrap(), 2, "{recipe}: EOS is supervised");
        assert_eq!(
            sup.iter().filter(|&&i| is_action(&tok, i)).count(),
            7,
            "{recipe}"
        );
        let text = tok.decode(&sup, false).unwrap();
        assert!(
            !text.contains("USER") && !text.contains("What action"),
            "{recipe}: {text}"
        );
        if recipe == Recipe::Openvla {
            assert_eq!(sup.len(), 8, "openvla: the action and EOS only");
        } else {
            assert!(
                text.contains("GRIPPER POSITION:") && text.contains(" ACTION:"),
                "{text}"
            );
        }
        if !recipe.uses_human() {
            continue;
        }
        for human in &seqs[2..] {
            let sup: Vec<u32> = human.supervised().collect();
            assert!(
                sup.iter().all(|&i| !is_action(&tok, i)),
                "{recipe}: no action on human frames"
            );
            assert!(
                !sup.contains(&2),
                "{recipe}: no EOS, so the model goes on to act"
            );
            let text = tok.decode(&sup, true).unwrap();
            let chain = tok.decode(&human.ids, true).unwrap();
            let gripper = chain
                .rsplit("GRIPPER POSITION:")
                .next()
                .unwrap()
                .trim_end_matches(" ACTION:");
            match recipe {
                Recipe::EcotGt => assert_eq!(text, gripper, "ecot-gt: the hand's location only"),
                _ => {
                    assert!(
                        text.starts_with(" ")
                            && text.contains("PLAN:")
                            && text.ends_with(" ACTION:"),
                        "{text}"
                    );
                    assert!(chain.ends_with(&text), "rad: the whole answer");
                }
            }
        }
    }
}

#[test]
fn gradient_reaches_only_the_supervised_positions() {
    for recipe in [Recipe::EcotGt, Recipe::Rad] {
        let (tok, seqs) = sequences(recipe);
        let human = &seqs[2..];
        let l = human.iter().map(|s| s.ids.len()).max().unwrap() - 1;
        let v = tok.get_vocab_size(true) + 64;
        let Padded {
            targets, weights, ..
        } = pad(human.iter(), 2);
        let logits =
            Var::from_tensor(&Tensor::randn(0f32, 1.0, (human.len(), l, v), &Device::Cpu).unwrap())
                .unwrap();
        let (loss, _) = weighted_nll(logits.as_tensor(), &targets, &weights).unwrap();
        let grad = loss.backward().unwrap();
        let g = grad
            .get(&logits)
            .unwrap()
            .abs()
            .unwrap()
            .sum(2)
            .unwrap()
            .to_vec2::<f32>()
            .unwrap();
        for (row, (gr, w)) in g.iter().zip(&weights).enumerate() {
            for (j, (&gj, &wj)) in gr.iter().zip(w).enumerate() {
                let target = targets[row][j];
                if wj > 0.0 {
                    assert!(gj > 0.0, "{recipe}: row {row} position {j} is supervised");
                } else {
                    assert_eq!(
                        gj, 0.0,
                        "{recipe}: row {row} position {j} (id {target}) gets gradient"
                    );
                }
                if gj > 0.0 && recipe == Recipe::Rad {
                    assert!(
                        (target as usize) < tok.get_vocab_size(true) - 256,
                        "an action token"
                    );
                }
            }
        }
        let supervised: usize = weights.iter().flatten().filter(|w| **w > 0.0).count();
        match recipe {
            // Two frames' `[x, y]`: five pieces each.
            Recipe::EcotGt => assert_eq!(supervised, 10),
            _ => assert!(supervised > 150, "{supervised}"),
        }
    }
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
    let load = |d: &Path| {
        let t = candle_core::safetensors::load(d.join("model.safetensors"), &Device::Cpu).unwrap();
        t["language_model.lm_head.weight"]
            .flatten_all()
            .unwrap()
            .to_vec1::<f32>()
            .unwrap()
    };
    assert_ne!(load(&a), load(&c));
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

#[test]
fn the_gripper_in_prompt_goes_from_the_frames_to_the_checkpoint_and_back_at_evaluation() {
    use sinkbench_policies::ecot::prompt::{ecot_prompt, ecot_prompt_with};
    use sinkbench_policies::prismatic::{Preset, VlaOptions, VlaPolicy};
    use sinkbench_policies::{CameraImage, EpisodeInfo, Observation, Policy};

    let mut o = tiny(Recipe::Ecot, 2);
    o.gripper_in_prompt = true;
    let out = scratch("gripper-in-prompt");
    train(&o, &out, &Device::Cpu, false, None).expect("trains");
    let config: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("config.json")).unwrap()).unwrap();
    assert_eq!(config["sinkbench_gripper_in_prompt"], true);
    let plain: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(trained().join("config.json")).unwrap())
            .unwrap();
    assert!(plain.get("sinkbench_gripper_in_prompt").is_none());

    // Every opening tokenizes without <unk>, and the sequence differs only in its prompt.
    let tok = Tokenizer::from_file(out.join("tokenizer.json")).unwrap();
    let (robot, _) = datasets();
    let (_, r) = data::load(robot, 8, &Selection::default()).unwrap();
    let f = &r[3];
    for tenths in 0..=10 {
        let p = ecot_prompt_with(&f.instruction, Some(tenths as f64 / 10.0));
        let ids = tok.encode(p.as_str(), true).unwrap().get_ids().to_vec();
        assert!(!ids.contains(&0), "{p:?} has an <unk>");
        assert_eq!(tok.decode(&ids, true).unwrap(), p);
    }
    let b = SequenceBuilder::new(&tok).unwrap();
    let at = ActionTokenizer::new(tok.get_vocab_size(true) as u32);
    let seq = |opening| {
        b.robot(
            Recipe::Ecot,
            &FrameText {
                instruction: &f.instruction,
                chain: &f.chain,
                action: f.action.map(|a| data::action_ids(&at, &a)),
                opening,
            },
        )
        .unwrap()
    };
    let (shut, open, none) = (seq(Some(0.2)), seq(Some(1.0)), seq(None));
    let prompt_len = |o: Option<f64>| {
        tok.encode(ecot_prompt_with(&f.instruction, o).as_str(), true)
            .unwrap()
            .len()
    };
    assert_eq!(shut.ids.len(), open.ids.len());
    assert_ne!(shut.ids, open.ids);
    let extra = prompt_len(Some(0.2)) - prompt_len(None);
    assert!(extra > 0);
    assert_eq!(shut.ids.len(), none.ids.len() + extra);
    assert_eq!(
        shut.ids[prompt_len(Some(0.2))..],
        none.ids[prompt_len(None)..]
    );
    assert!(
        shut.weights[..prompt_len(Some(0.2)) - 1]
            .iter()
            .all(|&w| w == 0.0),
        "the opening is context, never a target"
    );

    // Evaluation writes the arm's opening into the prompt, for this checkpoint only.
    let obs = |gripper: f64| {
        let mut o = Observation::from_camera(
            0,
            &f.instruction,
            CameraImage {
                name: "primary".into(),
                width: 8,
                height: 8,
                rgb: vec![0; 8 * 8 * 3],
            },
        );
        o.proprio.gripper = gripper;
        o
    };
    let episode = EpisodeInfo {
        task: TASK_ROBOT.into(),
        instruction: f.instruction.clone(),
        seed: 0,
        trial: 0,
        trial_seed: 0,
        control_hz: 5.0,
        plan: None,
    };
    let policy = |dir: &Path| {
        let model = std::sync::Arc::new(PrismaticVla::load(dir, &Device::Cpu).unwrap());
        let mut p =
            VlaPolicy::new(model, Preset::Ecot, VlaOptions::default(), "test".into()).unwrap();
        p.reset(&episode).unwrap();
        p
    };
    let with = policy(&out);
    assert_eq!(
        with.prompt(&obs(0.58)),
        ecot_prompt_with(&f.instruction, Some(0.6))
    );
    assert!(with
        .prompt(&obs(0.58))
        .contains("The gripper opening is 6 of 10."));
    assert!(with
        .prompt(&obs(1.0))
        .contains("The gripper opening is 10 of 10."));
    assert_eq!(
        policy(trained()).prompt(&obs(0.58)),
        ecot_prompt(&f.instruction)
    );

    // `sinkbench vla` tells such a checkpoint the opening it is given, and refuses a bad one.
    let png = out.join("frame.png");
    image::RgbImage::from_raw(8, 8, vec![90; 8 * 8 * 3])
        .unwrap()
        .save(&png)
        .unwrap();
    let vla = |gripper: &str| {
        Command::new(env!("CARGO_BIN_EXE_sinkbench"))
            .args(["vla", "--checkpoint"])
            .arg(&out)
            .arg("--image")
            .arg(&png)
            .args(["--instruction", &f.instruction, "--max-new-tokens", "8"])
            .args(["--gripper", gripper])
            .output()
            .unwrap()
    };
    let ran = vla("0.2");
    let stdout = String::from_utf8_lossy(&ran.stdout);
    assert!(
        ran.status.success(),
        "{}",
        String::from_utf8_lossy(&ran.stderr)
    );
    assert!(
        stdout.contains("The gripper opening is 2 of 10."),
        "{stdout}"
    );
    let bad = vla("1.5");
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains("--gripper 1.5"));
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
fn a_short_chain_trains_on_its_tags_alone_and_is_scored_on_them() {
    let mut o = tiny(Recipe::Ecot, 20);
    o.chain = Some(
        ["task", "subtask", "move", "gripper"]
            .map(String::from)
            .to_vec(),
    );
    let out = scratch("short-chain");
    train(&o, &out, &Device::Cpu, false, None).expect("trains");

    // The checkpoint says which tags it writes; the released format's have no such key.
    let config = VlaConfig::load(&out).unwrap();
    assert_eq!(
        config.chain_tags().unwrap().names(),
        ["task", "subtask", "move", "gripper"]
    );
    assert!(VlaConfig::load(trained())
        .unwrap()
        .chain_tags()
        .unwrap()
        .is_full());

    // The tokenizer is built from the shortened chains: the dropped tags' words are not in it,
    // the kept ones are, and every kept frame's chain tokenizes without <unk>.
    let tok = Tokenizer::from_file(out.join("tokenizer.json")).unwrap();
    let full = Tokenizer::from_file(trained().join("tokenizer.json")).unwrap();
    for word in [" PLAN", " REASONING", " VISIBLE", " OBJECTS"] {
        assert!(
            tok.token_to_id(word).is_none(),
            "{word:?} is in the vocabulary"
        );
        assert!(
            full.token_to_id(word).is_some(),
            "{word:?} is in the full one"
        );
    }
    for word in [" SUBTASK", " MOVE", " GRIPPER", " POSITION"] {
        assert!(tok.token_to_id(word).is_some(), "{word:?}");
    }
    let (robot, _) = datasets();
    let (_, frames) = data::load(robot, 8, &Selection::default()).unwrap();
    let tags = config.chain_tags().unwrap();
    for f in &frames {
        let short = tags.shorten(&f.chain).unwrap();
        let ids = tok
            .encode(short.as_str(), false)
            .unwrap()
            .get_ids()
            .to_vec();
        assert!(!ids.contains(&0), "{short:?} has an <unk>");
    }

    // Evaluation scores it on its own tags: no box scores for a chain without VISIBLE
    // OBJECTS, where the full-chain checkpoint's missing boxes count as missed objects.
    let eval = |ckpt: &Path, name: &str| {
        let dir = scratch(name);
        let status = Command::new(env!("CARGO_BIN_EXE_sinkbench"))
            .args(["eval", "--policy", "ecot", "--checkpoint"])
            .arg(ckpt)
            .args(["--suite"])
            .arg(root().join("tasks/train/robot.yaml"))
            .args(["--task", TASK_ROBOT, "--trials", "1", "--seed", "7"])
            .args(["--max-new-tokens", "24", "--jobs", "1", "--out"])
            .arg(&dir)
            .status()
            .unwrap();
        assert!(status.success());
        let row = read_rows(&dir.join("trials.csv")).unwrap().swap_remove(0);
        (row.box_recall, row.move_agreement)
    };
    let (short_recall, short_move) = eval(&out, "short-chain-eval");
    assert_eq!(
        short_recall, None,
        "no box scores for a chain without boxes"
    );
    assert!(
        short_move.is_some(),
        "MOVE is one of its tags, so it is scored"
    );
    let (full_recall, _) = eval(trained(), "full-chain-eval");
    assert!(full_recall.is_some(), "a full chain's boxes are scored");

    // What cannot be trained on a shorter chain is refused, naming why.
    let refused = |o: TrainOptions, name: &str| {
        train(&o, &scratch(name), &Device::Cpu, false, None)
            .unwrap_err()
            .to_string()
    };
    let mut o = tiny(Recipe::Openvla, 1);
    o.chain = Some(vec!["task".into(), "move".into()]);
    assert!(refused(o, "chain-openvla").contains("drop --chain"));
    let mut o = tiny(Recipe::EcotGt, 1);
    o.chain = Some(vec!["task".into(), "move".into()]);
    assert!(refused(o, "chain-ecot-gt").contains("must keep `gripper`"));
    let mut o = tiny(Recipe::Ecot, 1);
    o.chain = Some(vec!["move".into()]);
    assert!(refused(o, "chain-no-task").contains("must keep `task`"));
}
