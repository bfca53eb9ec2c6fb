//! What the experiment runs: its options, the scaling study, and the arms they make.

use std::path::PathBuf;

use sinkbench_tasks::spec::Axis;

use crate::train::{ModelSize, Recipe};

/// What the experiment runs.
#[derive(Clone, Debug)]
pub struct ExperimentOptions {
    /// Small outputs: stages.jsonl, evals/, report.md, plots.
    pub out: PathBuf,
    /// Where the datasets go.
    pub data: PathBuf,
    /// Where the checkpoints go.
    pub checkpoints: PathBuf,
    /// The robot training suite and the human-video suite.
    pub robot_suite: PathBuf,
    /// The human-video suite.
    pub human_suite: PathBuf,
    /// Task globs of the two collection suites (empty: all).
    pub collect_tasks: (Vec<String>, Vec<String>),
    /// Episodes per task of each dataset.
    pub episodes_per_task: u32,
    /// Collection seeds (robot, hand).
    pub collect_seeds: (u64, u64),
    /// Model size.
    pub size: ModelSize,
    /// Training steps and batch.
    pub steps: usize,
    /// Frames per batch.
    pub batch: usize,
    /// Model seeds of the main arms (ecot, ecot-gt, rad); openvla and rad-a use the first.
    pub seeds: Vec<u64>,
    /// Evaluation suites.
    pub suites: Vec<PathBuf>,
    /// Task globs of the evaluation suites (empty: all).
    pub tasks: Vec<String>,
    /// Trials per task per model.
    pub trials: u32,
    /// The evaluation run seed (every arm's trials use it: paired).
    pub eval_seed: u64,
    /// ECoT's reasoning freezing at evaluation.
    pub freeze_every: Option<u32>,
    /// A cap on generated tokens at evaluation (None: the preset's).
    pub max_new_tokens: Option<usize>,
    /// The axes that get a RAD-A model.
    pub rad_a_axes: Vec<Axis>,
    /// Parallel trials.
    pub jobs: usize,
    /// Training and evaluation device.
    pub device: String,
    /// The data-scaling study (the paper's Table II), when run.
    pub scaling: Option<Scaling>,
    /// The reasoning arms' chain, when shorter than ECoT's eight tags (`train --chain`):
    /// fewer tokens to train and to generate at every step.
    pub chain: Option<Vec<String>>,
    /// Train each model while the one before it is evaluated (two stages at once); off, one
    /// stage at a time. The results are the same.
    pub overlap: bool,
}

/// The data-scaling study: `ecot-gt` and `rad` (first seed) trained again with more human
/// videos of one task, scored on that task's evaluation tasks. The hand collection gets the
/// largest factor's episodes of the scaled human tasks; every other model trains on the
/// first `episodes_per_task` of them (1x), as if the collection had stopped there.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Scaling {
    /// The instruction, for the report (`pick up the tape`).
    pub instruction: String,
    /// The human-suite tasks whose videos are scaled.
    pub human_tasks: Vec<String>,
    /// The evaluation task globs the scaled models are scored on.
    pub eval_tasks: Vec<String>,
    /// Factors over 1x (the main arms), each a model per recipe: 2.5 and 6.
    pub factors: Vec<f64>,
}

impl Scaling {
    /// The paper's: "pick up the tape" at 1x, 2.5x and 6x.
    pub fn tape() -> Self {
        Scaling {
            instruction: "pick up the tape".into(),
            human_tasks: vec![
                "human_pick_up_tape".into(),
                "human_pick_up_tape_new_scene".into(),
            ],
            eval_tasks: vec!["pick_up_tape*".into()],
            factors: vec![2.5, 6.0],
        }
    }

    /// Episodes of each scaled task at `factor` (1x: `per_task`).
    pub fn episodes(&self, per_task: u32, factor: f64) -> u32 {
        (factor * f64::from(per_task)).round() as u32
    }

    /// Episodes of each scaled task the hand collection keeps: the largest factor's.
    pub fn collected(&self, per_task: u32) -> u32 {
        let top = self.factors.iter().copied().fold(1.0, f64::max);
        self.episodes(per_task, top)
    }
}

/// One trained model of the experiment.
#[derive(Clone, Debug, PartialEq)]
pub struct Arm {
    /// The recipe.
    pub recipe: Recipe,
    /// RAD-A's axis.
    pub axis: Option<Axis>,
    /// Model seed.
    pub seed: u64,
    /// A scaled model of the data-scaling study: its factor over 1x.
    pub scale: Option<f64>,
}

impl Arm {
    /// Its folder name: `ecot-s0`, `rad-a-new_object-s0`, `rad-x2.5-s0`.
    pub fn name(&self) -> String {
        format!("{}-s{}", self.group(), self.seed)
    }

    /// Its evaluation's stage in stages.jsonl: `eval/ecot-s0`.
    pub fn eval_stage(&self) -> String {
        format!("eval/{}", self.name())
    }

    /// The arm its seeds pool into: `ecot`, `rad-a-new_object`, `rad-x2.5`.
    pub fn group(&self) -> String {
        match (&self.axis, self.scale) {
            (Some(a), _) => format!("{}-{a}", self.recipe),
            (None, Some(f)) => format!("{}-x{f}", self.recipe),
            (None, None) => self.recipe.to_string(),
        }
    }
}

/// The report's fixed paired comparisons, (B, A): B against A.
pub const MAIN_COMPARISONS: &[(&str, &str)] = &[
    ("rad", "ecot"),
    ("rad", "ecot-gt"),
    ("ecot-gt", "ecot"),
    ("ecot", "openvla"),
];

impl ExperimentOptions {
    /// The report's paired comparisons, (B, A): B against A. The main arms'
    /// ([`MAIN_COMPARISONS`]); each RAD-A against RAD on its axis's trials (the paper's
    /// question: do one axis's videos alone do as well?); and for each scaling factor, each
    /// scaled model against its recipe at 1x and RAD against ECoT-GT at that factor, on the
    /// scaled task's trials (does more video help, and which recipe uses it better?).
    pub fn comparisons(&self) -> Vec<(String, String)> {
        let mut out: Vec<(String, String)> = MAIN_COMPARISONS
            .iter()
            .map(|(b, a)| (b.to_string(), a.to_string()))
            .collect();
        let arm = |recipe, axis, scale| Arm {
            recipe,
            axis,
            seed: 0,
            scale,
        };
        let rad = arm(Recipe::Rad, None, None).group();
        for &axis in &self.rad_a_axes {
            out.push((arm(Recipe::RadA, Some(axis), None).group(), rad.clone()));
        }
        for &f in self.scaling.iter().flat_map(|s| &s.factors) {
            let gt = arm(Recipe::EcotGt, None, Some(f)).group();
            let scaled_rad = arm(Recipe::Rad, None, Some(f)).group();
            out.push((gt.clone(), arm(Recipe::EcotGt, None, None).group()));
            out.push((scaled_rad.clone(), rad.clone()));
            out.push((scaled_rad, gt));
        }
        out
    }

    /// The arms, in the order they are trained.
    pub fn arms(&self) -> Vec<Arm> {
        let mut arms = Vec::new();
        for &seed in &self.seeds {
            for recipe in [Recipe::Ecot, Recipe::EcotGt, Recipe::Rad] {
                arms.push(Arm {
                    recipe,
                    axis: None,
                    seed,
                    scale: None,
                });
            }
        }
        let first = self.seeds.first().copied().unwrap_or(0);
        arms.push(Arm {
            recipe: Recipe::Openvla,
            axis: None,
            seed: first,
            scale: None,
        });
        for &axis in &self.rad_a_axes {
            arms.push(Arm {
                recipe: Recipe::RadA,
                axis: Some(axis),
                seed: first,
                scale: None,
            });
        }
        for &f in self.scaling.iter().flat_map(|s| &s.factors) {
            for recipe in [Recipe::EcotGt, Recipe::Rad] {
                arms.push(Arm {
                    recipe,
                    axis: None,
                    seed: first,
                    scale: Some(f),
                });
            }
        }
        arms
    }
}
