//! The tokenizer an in-tree model is trained with: word-level, built from the training texts
//! (prompts, instructions, chains) with the tokenizers crate, laid out as OpenVLA's is: `<unk>`,
//! `<s>`, `</s>` at 0, 1, 2, the words next, and the 256 action bins as the vocabulary's last
//! ids (id = vocab - bin, `sinkbench_policies::openvla::ActionTokenizer`).
//!
//! Pieces are words, numbers and single punctuation marks, each with the space before it
//! (` carrot`, `[`, `42`, `,`, ` 90`), so decoding is concatenation and gives the text back
//! exactly, as the chain parser needs. The vocabulary is ordered by count, then by text, so
//! the same texts give the same tokenizer.json byte for byte.

use std::collections::BTreeMap;

use anyhow::{anyhow, Result};
use serde_json::{json, Value};
use sinkbench_policies::ecot::prompt::{ecot_prompt, gripper_note, openvla_prompt};
use sinkbench_policies::openvla::tokens::N_BINS;
use tokenizers::pre_tokenizers::split::{Split, SplitPattern};
use tokenizers::{
    OffsetReferential, OffsetType, PreTokenizedString, PreTokenizer, SplitDelimiterBehavior,
    Tokenizer,
};

use super::data::RawFrame;

/// The pre-tokenizer's pattern: a word, a number, or one other mark, each with the one
/// whitespace character before it; runs of whitespace on their own.
pub const PATTERN: &str = r"\s?[A-Za-z]+|\s?[0-9]+|\s?[^\sA-Za-z0-9]|\s+";

/// The special tokens, at ids 0, 1, 2 (Llama-2's).
pub const SPECIALS: [&str; 3] = ["<unk>", "<s>", "</s>"];

/// Counts the pieces of training texts.
#[derive(Default)]
pub struct VocabBuilder {
    counts: BTreeMap<String, u64>,
}

fn splitter() -> Result<Split> {
    Split::new(
        SplitPattern::Regex(PATTERN.into()),
        SplitDelimiterBehavior::Isolated,
        false,
    )
    .map_err(|e| anyhow!("the tokenizer's pattern: {e}"))
}

/// The pieces of `text` as the tokenizer splits it.
pub fn pieces(text: &str) -> Result<Vec<String>> {
    let mut pts = PreTokenizedString::from(text);
    splitter()?
        .pre_tokenize(&mut pts)
        .map_err(|e| anyhow!("splitting {text:?}: {e}"))?;
    Ok(pts
        .get_splits(OffsetReferential::Original, OffsetType::Byte)
        .into_iter()
        .map(|(s, _, _)| s.to_string())
        .collect())
}

impl VocabBuilder {
    /// Counts the pieces of `text`.
    pub fn add(&mut self, text: &str) -> Result<()> {
        for p in pieces(text)? {
            *self.counts.entry(p).or_default() += 1;
        }
        Ok(())
    }

    /// The tokenizer: specials, every piece seen (most frequent first) plus every pixel
    /// coordinate 0..=255 with and without its space (boxes and points at evaluation may use
    /// values training never saw), then the action bins. Returns it with its vocabulary size
    /// (the id after the last action bin).
    pub fn build(mut self) -> Result<(Tokenizer, usize)> {
        for v in 0..=255 {
            self.counts.entry(v.to_string()).or_default();
            self.counts.entry(format!(" {v}")).or_default();
        }
        for s in SPECIALS {
            self.counts.remove(s);
        }
        let mut words: Vec<(String, u64)> = self.counts.into_iter().collect();
        words.sort_by(|a, b| b.1.cmp(&a.1).then_with(|| a.0.cmp(&b.0)));
        let mut vocab = serde_json::Map::new();
        let mut added = Vec::new();
        let special = |id: usize, content: &str| {
            json!({"id": id, "content": content, "single_word": false, "lstrip": false,
                   "rstrip": false, "normalized": false, "special": true})
        };
        for (id, s) in SPECIALS.iter().enumerate() {
            vocab.insert((*s).to_string(), json!(id));
            added.push(special(id, s));
        }
        for (k, (w, _)) in words.iter().enumerate() {
            vocab.insert(w.clone(), json!(SPECIALS.len() + k));
        }
        let first_bin = SPECIALS.len() + words.len();
        for b in 0..N_BINS {
            let name = action_piece(b);
            vocab.insert(name.clone(), json!(first_bin + b));
            added.push(special(first_bin + b, &name));
        }
        let size = first_bin + N_BINS;
        let doc: Value = json!({
            "version": "1.0",
            "truncation": null,
            "padding": null,
            "added_tokens": added,
            "normalizer": null,
            "pre_tokenizer": {"type": "Split", "pattern": {"Regex": PATTERN},
                              "behavior": "Isolated", "invert": false},
            "post_processor": {
                "type": "TemplateProcessing",
                "single": [{"SpecialToken": {"id": "<s>", "type_id": 0}},
                           {"Sequence": {"id": "A", "type_id": 0}}],
                "pair": [{"SpecialToken": {"id": "<s>", "type_id": 0}},
                         {"Sequence": {"id": "A", "type_id": 0}},
                         {"Sequence": {"id": "B", "type_id": 0}}],
                "special_tokens": {"<s>": {"id": "<s>", "ids": [1], "tokens": ["<s>"]}}
            },
            "decoder": {"type": "Fuse"},
            "model": {"type": "WordLevel", "vocab": vocab, "unk_token": "<unk>"}
        });
        let text = serde_json::to_string(&doc)?;
        let tok: Tokenizer = text
            .parse()
            .map_err(|e| anyhow!("building the tokenizer: {e}"))?;
        Ok((tok, size))
    }
}

/// The text of action bin `b` (its id is the vocabulary size minus 256 plus `b`).
pub fn action_piece(b: usize) -> String {
    format!("<act_{b:03}>")
}

/// The texts a tokenizer must cover: both prompts of every instruction, every chain with the
/// ` ACTION:` after it, and (with the gripper in the prompt) every gripper note, each once.
pub fn training_texts(robot: &[RawFrame], human: &[RawFrame], gripper: bool) -> Vec<String> {
    let mut texts = Vec::new();
    if gripper {
        for tenths in 0..=10 {
            texts.push(gripper_note(tenths as f64 / 10.0));
        }
    }
    let mut seen = std::collections::BTreeSet::new();
    for f in robot.iter().chain(human) {
        if seen.insert(f.instruction.as_str()) {
            texts.push(ecot_prompt(&f.instruction));
            texts.push(openvla_prompt(&f.instruction));
        }
        texts.push(format!("{} ACTION:", f.chain));
    }
    texts
}

/// The tokenizer of these texts (and, from [`VocabBuilder::build`], every pixel coordinate, so
/// shifted chains tokenize too).
pub fn tokenizer_of(texts: &[String]) -> Result<Tokenizer> {
    let mut b = VocabBuilder::default();
    for t in texts {
        b.add(t)?;
    }
    Ok(b.build()?.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decoding_gives_the_text_back_and_bins_sit_last() {
        let chain = " put the carrot on the plate PLAN: pick up the orange carrot VISIBLE \
                     OBJECTS: plate [129, 127, 194, 194] MOVE: move left GRIPPER POSITION: [107, 42]";
        let mut b = VocabBuilder::default();
        b.add(chain).unwrap();
        let (tok, size) = b.build().unwrap();
        let enc = tok.encode(chain, true).unwrap();
        assert_eq!(enc.get_ids()[0], 1, "BOS first");
        assert!(!enc.get_ids()[1..].contains(&0), "no unknown piece");
        assert_eq!(tok.decode(enc.get_ids(), true).unwrap(), chain);
        assert_eq!(tok.token_to_id(&action_piece(255)), Some(size as u32 - 1));
        assert_eq!(
            tok.token_to_id(&action_piece(0)),
            Some((size - N_BINS) as u32)
        );
        // Action bins are special: skipped when decoding, so the chain text stays clean.
        let with_action = [enc.get_ids(), &[size as u32 - 3]].concat();
        assert_eq!(tok.decode(&with_action, true).unwrap(), chain);
        // An unseen word is <unk>, not an error.
        let unseen = tok.encode(" eggplant", false).unwrap();
        assert_eq!(unseen.get_ids(), &[0]);
    }

    #[test]
    fn the_same_texts_give_the_same_tokenizer() {
        let build = |texts: &[&str]| {
            let mut b = VocabBuilder::default();
            for t in texts {
                b.add(t).unwrap();
            }
            b.build().unwrap().0.to_string(false).unwrap()
        };
        let a = build(&["the cup", "the plate, the cup"]);
        assert_eq!(a, build(&["the cup", "the plate, the cup"]));
        assert_ne!(a, build(&["the cup"]));
    }
}
