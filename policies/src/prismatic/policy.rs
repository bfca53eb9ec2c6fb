//! The in-process OpenVLA-family policies, `--policy openvla | ecot | ecot-gt | rad`: one
//! loaded [`PrismaticVla`] shared by every trial, a preset that says how it is prompted, and
//! the decoding of its output into a Bridge action (the last seven tokens before EOS,
//! un-normalized with the checkpoint's own statistics) and, for the reasoning presets, an ECoT
//! chain.

use std::io::Read;
use std::path::Path;
use std::sync::Arc;

use sha2::{Digest, Sha256};

use super::batcher::Batcher;
use super::model::{Generation, GenerationRequest, PrismaticVla};
use crate::ecot::{parse_chain, prompt, ChainTags, Tag};
use crate::error::{PolicyError, Result};
use crate::observation::Observation;
use crate::openvla::{ActionStats, ActionTokenizer};
use crate::policy::{EpisodeInfo, Policy, PolicyId, Step};

/// How a checkpoint is prompted and decoded.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Preset {
    /// OpenVLA: `In: What action should the robot take to {instruction}?\nOut:`, 7 tokens.
    OpenVla,
    /// ECoT: the chat prompt ending in `TASK:`, up to 1024 tokens of reasoning, then the action.
    Ecot,
    /// ECoT-GT: ECoT fine-tuned on human-hand positions; acts from ECoT's prompt.
    EcotGt,
    /// RAD: ECoT fine-tuned on human videos with reasoning; acts from ECoT's prompt.
    Rad,
}

impl Preset {
    /// The command-line name.
    pub fn name(self) -> &'static str {
        match self {
            Preset::OpenVla => "openvla",
            Preset::Ecot => "ecot",
            Preset::EcotGt => "ecot-gt",
            Preset::Rad => "rad",
        }
    }

    /// The preset a command-line name means.
    pub fn from_name(name: &str) -> Option<Self> {
        [Preset::OpenVla, Preset::Ecot, Preset::EcotGt, Preset::Rad]
            .into_iter()
            .find(|p| p.name() == name)
    }

    /// Whether the model reasons before it acts.
    pub fn reasons(self) -> bool {
        self != Preset::OpenVla
    }

    /// The prompt for an instruction.
    pub fn prompt(self, instruction: &str) -> String {
        self.prompt_with(instruction, None)
    }

    /// The prompt for an instruction, telling the gripper's opening when given (in-tree models
    /// trained with `--gripper-in-prompt`).
    pub fn prompt_with(self, instruction: &str, opening: Option<f64>) -> String {
        match self {
            Preset::OpenVla => prompt::openvla_prompt_with(instruction, opening),
            _ => prompt::ecot_prompt_with(instruction, opening),
        }
    }

    /// The generation budget: 7 action tokens, or ECoT's 1024.
    pub fn max_new_tokens(self) -> usize {
        if self.reasons() {
            1024
        } else {
            7
        }
    }
}

/// Options of the in-process policies.
#[derive(Clone, Debug)]
pub struct VlaOptions {
    /// Which `norm_stats` entry un-normalizes actions (`bridge_orig`).
    pub unnorm_key: String,
    /// Overrides the preset's generation budget.
    pub max_new_tokens: Option<usize>,
    /// ECoT's "reasoning freezing": regenerate the whole chain every N steps (ECoT used 5) and
    /// reuse its high-level part (task, plan, visible objects, subtask) in between.
    pub freeze_every: Option<u32>,
    /// Overrides the preset's prompt; `{instruction}` is replaced by the instruction and
    /// `{gripper}` by the gripper's opening note (empty for a checkpoint trained without it).
    pub prompt_template: Option<String>,
}

impl Default for VlaOptions {
    fn default() -> Self {
        VlaOptions {
            unnorm_key: "bridge_orig".into(),
            max_new_tokens: None,
            freeze_every: None,
            prompt_template: None,
        }
    }
}

/// One trial's view of a shared model.
pub struct VlaPolicy {
    model: Arc<PrismaticVla>,
    /// Shared with the run's other trials when their steps are batched.
    batcher: Option<Arc<Batcher>>,
    preset: Preset,
    options: VlaOptions,
    stats: ActionStats,
    tokens: ActionTokenizer,
    checkpoint: String,
    instruction: String,
    /// The chain text kept between full regenerations when freezing.
    frozen: Option<String>,
    step: u32,
    /// The tags the checkpoint writes (`sinkbench_chain`).
    chain_tags: ChainTags,
}

/// What decoding one generation gave.
#[derive(Clone, Debug, PartialEq)]
pub struct Decoded {
    /// The metric Bridge action.
    pub action: [f64; 7],
    /// Whether the last seven tokens were all action tokens.
    pub action_tokens_valid: bool,
    /// The generated text (for reasoning presets, the chain after `TASK:`).
    pub text: String,
}

impl VlaPolicy {
    /// A policy over `model`; `checkpoint` is its content hash ([`checkpoint_hash`]).
    pub fn new(
        model: Arc<PrismaticVla>,
        preset: Preset,
        options: VlaOptions,
        checkpoint: String,
    ) -> Result<Self> {
        let stats = model
            .config
            .action_stats(&options.unnorm_key)
            .map_err(|m| {
                PolicyError::Model(format!("{}: {m}", model.dir.join("config.json").display()))
            })?;
        if let Some(t) = &options.prompt_template {
            check_template(t, model.config.sinkbench_gripper_in_prompt)?;
        }
        let tokens = ActionTokenizer::new(model.config.unpadded_vocab());
        let chain_tags = model.config.chain_tags().map_err(|m| {
            PolicyError::Model(format!("{}: {m}", model.dir.join("config.json").display()))
        })?;
        Ok(VlaPolicy {
            model,
            batcher: None,
            preset,
            options,
            stats,
            tokens,
            checkpoint,
            instruction: String::new(),
            frozen: None,
            step: 0,
            chain_tags,
        })
    }

    /// Runs this policy's generations through `batcher` (over the same model), batched with
    /// the other trials' that share it.
    pub fn batched(mut self, batcher: Arc<Batcher>) -> Self {
        self.model = batcher.model().clone();
        self.batcher = Some(batcher);
        self
    }

    /// The prompt of a step: the template's or the preset's, with the gripper's opening from
    /// `obs` when the checkpoint was trained with it (`sinkbench_gripper_in_prompt`).
    pub fn prompt(&self, obs: &Observation) -> String {
        let opening = self
            .model
            .config
            .sinkbench_gripper_in_prompt
            .then_some(obs.proprio.gripper);
        match &self.options.prompt_template {
            Some(t) => fill_template(t, &self.instruction, opening),
            None => self.preset.prompt_with(&self.instruction, opening),
        }
    }

    /// Decodes a generation: drops EOS, takes the last seven tokens as the action, as
    /// OpenVLA's `predict_action` does (`generated_ids[:, :-1]`, then the last `action_dim`).
    pub fn decode(&self, generation: &Generation) -> Result<Decoded> {
        let mut body = generation.tokens.as_slice();
        if body.last() == Some(&self.model.eos()) {
            body = &body[..body.len() - 1];
        }
        if body.len() < 7 {
            return Err(PolicyError::InvalidAction(format!(
                "the model generated {} tokens, fewer than the 7 of an action",
                body.len()
            )));
        }
        let last: [u32; 7] = body[body.len() - 7..].try_into().expect("seven");
        let action = self.stats.decode_tokens(&self.tokens, &last);
        let text = self
            .model
            .decode(&generation.tokens)
            .map_err(|e| PolicyError::Model(e.to_string()))?;
        Ok(Decoded {
            action,
            action_tokens_valid: last.iter().all(|&t| self.tokens.is_action_token(t)),
            text,
        })
    }
}

impl Policy for VlaPolicy {
    fn id(&self) -> PolicyId {
        PolicyId {
            name: self.preset.name().into(),
            checkpoint: Some(self.checkpoint.clone()),
        }
    }

    fn reasons(&self) -> bool {
        self.preset.reasons()
    }

    fn chain_tags(&self) -> ChainTags {
        self.chain_tags.clone()
    }

    fn reset(&mut self, episode: &EpisodeInfo) -> Result<()> {
        self.instruction = episode.instruction.clone();
        self.frozen = None;
        self.step = 0;
        Ok(())
    }

    fn act(&mut self, obs: &Observation) -> Result<Step> {
        let img = obs
            .primary()
            .ok_or_else(|| PolicyError::InvalidAction("no camera image for the model".into()))?;
        let model_err = |e: super::ModelError| PolicyError::Model(e.to_string());
        let pixels = self
            .model
            .pixel_values(&img.rgb, img.width, img.height)
            .map_err(model_err)?;
        // Freezing: between full regenerations, prime with the kept high-level chain.
        let refresh = match self.options.freeze_every {
            Some(n) if n > 0 => self.step.is_multiple_of(n) || self.frozen.is_none(),
            _ => true,
        };
        let primed = if refresh {
            String::new()
        } else {
            self.frozen.clone().unwrap_or_default()
        };
        let ids = self
            .model
            .prompt_ids(&format!("{}{primed}", self.prompt(obs)))
            .map_err(model_err)?;
        let budget = self
            .options
            .max_new_tokens
            .unwrap_or(self.preset.max_new_tokens());
        let generation = match &self.batcher {
            Some(b) => b.generate(GenerationRequest { pixels, ids }, budget),
            None => self.model.generate(&pixels, &ids, budget),
        }
        .map_err(model_err)?;
        let decoded = self.decode(&generation)?;
        let mut step = Step::action(decoded.action);
        if self.preset.reasons() {
            let chain = format!("TASK:{primed}{}", leading_space(&primed, &decoded.text));
            if self.options.freeze_every.is_some() && refresh {
                self.frozen = frozen_prefix(&chain, &self.chain_tags);
            }
            step.reasoning = Some(parse_chain(&chain).reasoning);
            step.raw_text = Some(chain);
        } else {
            step.raw_text = Some(decoded.text.clone());
        }
        step.info
            .insert("tokens".into(), generation.tokens.len().into());
        step.info
            .insert("tokens_per_s".into(), generation.tokens_per_second().into());
        step.info.insert(
            "action_tokens_valid".into(),
            decoded.action_tokens_valid.into(),
        );
        step.info.insert("frozen".into(), (!refresh).into());
        step.info.insert("batch".into(), generation.batch.into());
        self.step += 1;
        Ok(step)
    }
}

/// A prompt template filled: `{instruction}` and `{gripper}` (the opening's note, or nothing).
pub fn fill_template(template: &str, instruction: &str, opening: Option<f64>) -> String {
    let note = opening.map(prompt::gripper_note).unwrap_or_default();
    template
        .replace("{instruction}", instruction)
        .replace("{gripper}", &note)
}

/// Refuses a template that would hide the gripper's opening from a checkpoint trained to read
/// it.
pub fn check_template(template: &str, gripper_in_prompt: bool) -> Result<()> {
    if gripper_in_prompt && !template.contains("{gripper}") {
        return Err(PolicyError::Model(format!(
            "prompt template `{template}`: this checkpoint was trained with the gripper's opening in its prompt (sinkbench_gripper_in_prompt)\nhint: put `{{gripper}}` where the note goes, as in `USER: What action should the robot take to {{instruction}}?{{gripper}} ASSISTANT: TASK:`"
        )));
    }
    Ok(())
}

/// The decoder strips the first space of a generation; put it back after a primed prefix.
fn leading_space(primed: &str, text: &str) -> String {
    if primed.is_empty() || text.starts_with(' ') {
        format!(" {}", text.trim_start())
    } else {
        format!(" {text}")
    }
}

/// The high-level part of a chain that freezing reuses: the text after `TASK:` up to
/// ` MOVE REASONING: ` (or ` GRIPPER POSITION: `), as ECoT's `openvla.py` keeps it. A model
/// trained on a shorter chain without MOVE REASONING regenerates from its MOVE on (or its
/// GRIPPER POSITION), so that freezing keeps its high-level part only.
pub fn frozen_prefix(chain: &str, tags: &ChainTags) -> Option<String> {
    let body = chain.strip_prefix("TASK:").unwrap_or(chain);
    let low_level: &[&str] = if tags.tags().contains(&Tag::MoveReasoning) {
        &[" MOVE REASONING:", " GRIPPER POSITION:"]
    } else {
        &[" MOVE:", " GRIPPER POSITION:"]
    };
    low_level
        .iter()
        .find_map(|tag| body.find(tag).map(|i| body[..i].to_string()))
}

/// A content hash of a checkpoint folder: config.json, tokenizer.json and every weight shard,
/// streamed through sha256 (a 7B checkpoint takes a few tens of seconds, once per run).
pub fn checkpoint_hash(dir: &Path) -> std::io::Result<String> {
    let mut files: Vec<_> = std::fs::read_dir(dir)?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.file_name().and_then(|n| n.to_str()).is_some_and(|n| {
                n == "config.json"
                    || n == "tokenizer.json"
                    || n.ends_with(".safetensors") && n.starts_with("model")
            })
        })
        .collect();
    files.sort();
    let mut hasher = Sha256::new();
    let mut buf = vec![0u8; 1 << 20];
    for f in files {
        hasher.update(
            f.file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default(),
        );
        let mut file = std::fs::File::open(&f)?;
        loop {
            let n = file.read(&mut buf)?;
            if n == 0 {
                break;
            }
            hasher.update(&buf[..n]);
        }
    }
    Ok(crate::fakes::short_digest(&hasher.finalize()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_template_gets_the_instruction_and_the_gripper_note() {
        let t = "In: {instruction}?{gripper}\nOut:";
        assert_eq!(
            fill_template(t, "pick up the carrot", Some(0.21)),
            "In: pick up the carrot? The gripper opening is 2 of 10.\nOut:"
        );
        assert_eq!(
            fill_template(t, "pick up the carrot", None),
            "In: pick up the carrot?\nOut:"
        );
    }

    #[test]
    fn a_template_without_the_note_is_refused_for_a_checkpoint_that_reads_it() {
        assert!(check_template("In: {instruction}\nOut:", false).is_ok());
        assert!(check_template("In: {instruction}{gripper}\nOut:", true).is_ok());
        let e = check_template("In: {instruction}\nOut:", true)
            .unwrap_err()
            .to_string();
        assert!(e.contains("{gripper}") && e.contains("hint"), "{e}");
    }

    #[test]
    fn freezing_keeps_the_high_level_part_of_a_full_or_a_short_chain() {
        let full = "TASK: put the carrot PLAN: pick it SUBTASK: reach it MOVE REASONING: Go left. MOVE: move left GRIPPER POSITION: [1, 2]";
        assert_eq!(
            frozen_prefix(full, &ChainTags::full()).as_deref(),
            Some(" put the carrot PLAN: pick it SUBTASK: reach it")
        );
        let tags = ChainTags::parse_list("task,subtask,move,gripper").unwrap();
        let short =
            "TASK: put the carrot SUBTASK: reach it MOVE: move left GRIPPER POSITION: [1, 2]";
        assert_eq!(
            frozen_prefix(short, &tags).as_deref(),
            Some(" put the carrot SUBTASK: reach it")
        );
        let no_move = ChainTags::parse_list("task,subtask,gripper").unwrap();
        assert_eq!(
            frozen_prefix(
                "TASK: put it SUBTASK: reach it GRIPPER POSITION: [1, 2]",
                &no_move
            )
            .as_deref(),
            Some(" put it SUBTASK: reach it")
        );
    }
}
