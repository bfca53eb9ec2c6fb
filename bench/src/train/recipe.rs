//! The training recipes of the RAD paper, as what each frame becomes: the ids of one training
//! sequence (prompt, then answer) and which of its answer ids carry loss.
//!
//! | recipe | robot frames | human-hand frames |
//! |---|---|---|
//! | `openvla` | OpenVLA prompt, 7 action tokens, EOS | not used |
//! | `ecot` | ECoT prompt, chain, `ACTION:`, 7 action tokens, EOS | not used |
//! | `ecot-gt` | as `ecot` | ECoT prompt and chain as context; loss on the GRIPPER POSITION value only |
//! | `rad` | as `ecot` | ECoT prompt, chain, `ACTION:`; loss on all of it (no action: they have none) |
//! | `rad-a` | as `ecot` | as `rad`, with one axis's human videos only |
//!
//! The prompt is never supervised. The ids come from the model's own prompt function
//! ([`sinkbench_policies::prismatic::PrismaticVla::prompt_ids`] has the same rule), so
//! training and evaluation see the same sequence.

use std::fmt;

use anyhow::{anyhow, bail, Result};
use sinkbench_policies::ecot::prompt::{ecot_prompt_with, openvla_prompt_with};
use tokenizers::Tokenizer;

/// A training recipe.
#[derive(
    Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "kebab-case")]
pub enum Recipe {
    /// Robot data, actions only.
    Openvla,
    /// Robot data, chain then action.
    Ecot,
    /// `ecot` plus the human videos' hand location.
    EcotGt,
    /// `ecot` plus the human videos' whole chain.
    Rad,
    /// `rad` with one axis's human videos.
    RadA,
}

impl fmt::Display for Recipe {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl Recipe {
    /// The command-line name.
    pub fn name(self) -> &'static str {
        match self {
            Recipe::Openvla => "openvla",
            Recipe::Ecot => "ecot",
            Recipe::EcotGt => "ecot-gt",
            Recipe::Rad => "rad",
            Recipe::RadA => "rad-a",
        }
    }

    /// Whether it trains on human videos.
    pub fn uses_human(self) -> bool {
        matches!(self, Recipe::EcotGt | Recipe::Rad | Recipe::RadA)
    }

    /// Whether robot frames carry the chain.
    pub fn reasons(self) -> bool {
        self != Recipe::Openvla
    }

    /// The `--policy` a checkpoint of this recipe is evaluated as.
    pub fn policy(self) -> &'static str {
        match self {
            Recipe::Openvla => "openvla",
            Recipe::Ecot => "ecot",
            Recipe::EcotGt => "ecot-gt",
            Recipe::Rad | Recipe::RadA => "rad",
        }
    }
}

/// One training sequence.
#[derive(Clone, Debug, PartialEq)]
pub struct Sequence {
    /// BOS, the prompt, the answer.
    pub ids: Vec<u32>,
    /// Per id after BOS (`ids[1..]`): its weight in the loss where predicting it is
    /// supervised (1, or `--action-weight` for a robot frame's action tokens), 0 where not.
    pub weights: Vec<f32>,
}

impl Sequence {
    /// Ids whose prediction carries loss.
    pub fn supervised(&self) -> impl Iterator<Item = u32> + '_ {
        self.ids[1..]
            .iter()
            .zip(&self.weights)
            .filter(|(_, w)| **w > 0.0)
            .map(|(id, _)| *id)
    }
}

/// What a frame offers a recipe.
pub struct FrameText<'a> {
    /// The instruction.
    pub instruction: &'a str,
    /// The chain in ECoT's format, `TASK: ...`.
    pub chain: &'a str,
    /// The action's seven token ids (robot frames only).
    pub action: Option<[u32; 7]>,
    /// The gripper's opening, written into the prompt when given (`--gripper-in-prompt`).
    pub opening: Option<f64>,
}

/// Builds the sequences of one recipe with one tokenizer.
pub struct SequenceBuilder<'a> {
    tokenizer: &'a Tokenizer,
    eos: u32,
    action_weight: f32,
}

const GRIPPER_TAG: &str = " GRIPPER POSITION:";

impl<'a> SequenceBuilder<'a> {
    /// A builder over `tokenizer`, whose `</s>` is EOS.
    pub fn new(tokenizer: &'a Tokenizer) -> Result<Self> {
        let eos = tokenizer
            .token_to_id("</s>")
            .ok_or_else(|| anyhow!("the tokenizer has no </s>"))?;
        Ok(Self {
            tokenizer,
            eos,
            action_weight: 1.0,
        })
    }

    /// The same builder with a robot frame's seven action tokens weighted `w` in the loss
    /// (the other supervised tokens 1), so that a chain of a hundred tokens does not drown
    /// the action's seven (`train --action-weight`).
    pub fn with_action_weight(self, w: f32) -> Self {
        Self {
            action_weight: w,
            ..self
        }
    }

    fn ids(&self, text: &str, bos: bool) -> Result<Vec<u32>> {
        Ok(self
            .tokenizer
            .encode(text, bos)
            .map_err(|e| anyhow!("tokenizing {text:?}: {e}"))?
            .get_ids()
            .to_vec())
    }

    /// The sequence of a robot frame (`None` for recipes with no use for it).
    pub fn robot(&self, recipe: Recipe, frame: &FrameText<'_>) -> Result<Sequence> {
        let action = frame
            .action
            .ok_or_else(|| anyhow!("a robot frame without an action"))?;
        let (prompt, answer) = if recipe.reasons() {
            (
                ecot_prompt_with(frame.instruction, frame.opening),
                format!("{} ACTION:", chain_body(frame.chain)?),
            )
        } else {
            (
                openvla_prompt_with(frame.instruction, frame.opening),
                String::new(),
            )
        };
        let mut ids = self.ids(&prompt, true)?;
        let prompt_len = ids.len();
        ids.extend(self.ids(&answer, false)?);
        let actions = ids.len()..ids.len() + action.len();
        ids.extend(action);
        ids.push(self.eos);
        let weights = (1..ids.len())
            .map(|i| match i {
                _ if actions.contains(&i) => self.action_weight,
                _ if i >= prompt_len => 1.0,
                _ => 0.0,
            })
            .collect();
        Ok(Sequence { ids, weights })
    }

    /// The sequence of a human-hand frame, for a recipe that uses them.
    pub fn human(&self, recipe: Recipe, frame: &FrameText<'_>) -> Result<Sequence> {
        if !recipe.uses_human() {
            bail!("recipe {recipe} does not train on human videos");
        }
        let body = chain_body(frame.chain)?;
        let mut ids = self.ids(&ecot_prompt_with(frame.instruction, frame.opening), true)?;
        let prompt_len = ids.len();
        let supervised: Box<dyn Fn(usize) -> bool> = match recipe {
            Recipe::EcotGt => {
                // Context up to and including the tag; loss on its value alone.
                let at = body
                    .find(GRIPPER_TAG)
                    .ok_or_else(|| anyhow!("a chain without GRIPPER POSITION: {body:?}"))?;
                let head = &body[..at + GRIPPER_TAG.len()];
                let value = body[at + GRIPPER_TAG.len()..].trim_end();
                ids.extend(self.ids(head, false)?);
                let start = ids.len();
                ids.extend(self.ids(value, false)?);
                let end = ids.len();
                Box::new(move |i| (start..end).contains(&i))
            }
            _ => {
                ids.extend(self.ids(&format!("{body} ACTION:"), false)?);
                Box::new(move |i| i >= prompt_len)
            }
        };
        let weights = (1..ids.len())
            .map(|i| if supervised(i) { 1.0 } else { 0.0 })
            .collect();
        Ok(Sequence { ids, weights })
    }
}

/// The chain after its `TASK:`, as the model answers ECoT's prompt (which ends in `TASK:`).
fn chain_body(chain: &str) -> Result<&str> {
    chain
        .strip_prefix("TASK:")
        .ok_or_else(|| anyhow!("a chain that does not start with TASK: {chain:?}"))
}
