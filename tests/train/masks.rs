//! What each recipe supervises: the loss masks and weights per token, the gradient they let
//! through, and a shorter chain trained and scored on its own tags.

use std::path::Path;
use std::process::Command;

use candle_core::{Device, Tensor, Var};
use sinkbench_bench::results::rows::read_rows;
use sinkbench_bench::train::batch::{pad, weighted_nll, Padded};
use sinkbench_bench::train::data::{self, Selection};
use sinkbench_bench::train::recipe::{FrameText, SequenceBuilder};
use sinkbench_bench::train::{train, Recipe, TrainOptions};
use sinkbench_policies::openvla::ActionTokenizer;
use sinkbench_policies::prismatic::VlaConfig;
use tokenizers::Tokenizer;

use super::fixtures::*;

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
