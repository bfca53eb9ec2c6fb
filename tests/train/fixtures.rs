//! The fixtures the training tests share: two small collected datasets (robot and hand),
//! the tiny options, one trained tiny `rad` checkpoint, and the sequences a recipe builds.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use candle_core::{DType, Device};
use sinkbench_bench::collect::{collect, CollectOptions};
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

use super::common::assets;

pub(crate) const TASK_ROBOT: &str = "train_put_carrot_on_plate";
pub(crate) const TASK_HAND: &str = "human_put_bottle_on_plate";

pub(crate) fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

pub(crate) fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("sinkbench-train-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// Small robot and hand datasets, collected once per test binary.
pub(crate) fn datasets() -> &'static (PathBuf, PathBuf) {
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

pub(crate) fn tiny(recipe: Recipe, steps: usize) -> TrainOptions {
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
pub(crate) fn trained() -> &'static PathBuf {
    static CKPT: OnceLock<PathBuf> = OnceLock::new();
    CKPT.get_or_init(|| {
        let out = scratch("rad");
        train(&tiny(Recipe::Rad, 60), &out, &Device::Cpu, false, None).expect("trains");
        out
    })
}

/// A checkpoint folder's model built over `Var`s, as training builds it.
pub(crate) fn var_model(dir: &Path) -> PrismaticVla {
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

/// The ids and weights of a robot and a human frame under `recipe`.
pub(crate) fn sequences(
    recipe: Recipe,
) -> (Tokenizer, Vec<sinkbench_bench::train::recipe::Sequence>) {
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
