//! The frames as the recipe trains on them: each frame's chain cut to `--chain`'s tags, its
//! sequence and loss mask ([`super::recipe`]), and the split of the frames into training and
//! held-out validation episodes.

use std::path::Path;

use anyhow::{anyhow, Result};
use sinkbench_policies::ecot::ChainTags;
use sinkbench_policies::openvla::ActionTokenizer;
use tokenizers::Tokenizer;

use super::data::{self, validation_episodes, RawFrame};
use super::recipe::{FrameText, Sequence, SequenceBuilder};
use super::TrainOptions;

/// Frames' sequences, each with its frame's index: the training episodes' and the held-out
/// ones'.
pub struct Split {
    /// Training frames.
    pub train: Vec<(usize, Sequence)>,
    /// Validation frames (held-out episodes).
    pub val: Vec<(usize, Sequence)>,
}

/// Rewrites every frame's chain with only `tags` (`--chain`), naming the dataset and episode
/// of a chain that lacks one of them.
pub fn shorten_chains(frames: &mut [RawFrame], tags: &ChainTags, dataset: &Path) -> Result<()> {
    for f in frames {
        f.chain = tags.shorten(&f.chain).map_err(|e| {
            anyhow!(
                "{}, episode {}: {e}\nhint: --chain keeps tags the collected chains have",
                dataset.display(),
                f.episode
            )
        })?;
    }
    Ok(())
}

/// Each frame's sequence for the recipe, split by episode.
pub fn sequences(
    opts: &TrainOptions,
    tok: &Tokenizer,
    frames: &[RawFrame],
    human: bool,
) -> Result<Split> {
    let mut split = Split {
        train: Vec::new(),
        val: Vec::new(),
    };
    if frames.is_empty() {
        return Ok(split);
    }
    let builder = SequenceBuilder::new(tok)?.with_action_weight(opts.action_weight as f32);
    let action_tok = ActionTokenizer::new((tok.get_vocab_size(true)) as u32);
    let episodes: Vec<usize> = frames.iter().map(|f| f.episode).collect();
    let held_out = validation_episodes(&episodes);
    for (i, f) in frames.iter().enumerate() {
        let seq = frame_sequence(opts, &builder, &action_tok, f, &f.chain, human)?;
        if held_out.contains(&f.episode) {
            split.val.push((i, seq));
        } else {
            split.train.push((i, seq));
        }
    }
    Ok(split)
}

/// The recipe's sequence of `frame`, with `chain` as its chain (its own, or shifted).
pub fn frame_sequence(
    opts: &TrainOptions,
    builder: &SequenceBuilder<'_>,
    action_tok: &ActionTokenizer,
    frame: &RawFrame,
    chain: &str,
    human: bool,
) -> Result<Sequence> {
    let text = FrameText {
        instruction: &frame.instruction,
        chain,
        action: frame.action.map(|a| data::action_ids(action_tok, &a)),
        opening: opts.gripper_in_prompt.then_some(frame.opening as f64),
    };
    if human {
        builder.human(opts.recipe, &text)
    } else {
        builder.robot(opts.recipe, &text)
    }
}
