//! The gripper's opening in the prompt: from the collected frames to the checkpoint, and back
//! at evaluation.

use std::path::Path;
use std::process::Command;

use candle_core::Device;
use sinkbench_bench::train::data::{self, Selection};
use sinkbench_bench::train::recipe::{FrameText, SequenceBuilder};
use sinkbench_bench::train::{train, Recipe};
use sinkbench_policies::openvla::ActionTokenizer;
use sinkbench_policies::prismatic::PrismaticVla;
use tokenizers::Tokenizer;

use super::fixtures::*;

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
