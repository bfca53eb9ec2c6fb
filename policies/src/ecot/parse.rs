//! A tolerant parser for ECoT chains: reads the released code's training format and what the
//! released checkpoint actually emits (VISIBLE OBJECTS after GRIPPER POSITION, one gripper
//! point, sentence-style MOVE values, truncated output, the chat prefix before `ASSISTANT:`).
//!
//! A tag starts at the beginning of the text or after a non-alphanumeric character, so `TASK:`
//! inside `SUBTASK:` is not a tag; a value runs to the next tag. The first occurrence of each
//! tag counts. Parsing never panics on any input: a property test feeds it arbitrary text.

use super::chain::{NamedBox, Reasoning, Tag};

/// Tags tried at each position, longest first so that `SUBTASK REASONING:` wins over
/// `SUBTASK:`.
const BY_LENGTH: [Tag; 9] = [
    Tag::SubtaskReasoning,
    Tag::GripperPosition,
    Tag::VisibleObjects,
    Tag::MoveReasoning,
    Tag::Subtask,
    Tag::Action,
    Tag::Task,
    Tag::Plan,
    Tag::Move,
];

/// The result of parsing one generated text.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Parsed {
    /// What was read.
    pub reasoning: Reasoning,
    /// Tags in the order they appeared.
    pub order: Vec<Tag>,
    /// Reasoning tags that did not appear.
    pub missing: Vec<Tag>,
    /// Tags whose value could not be read in full (bad boxes, no gripper point).
    pub malformed: Vec<Tag>,
    /// What followed `ACTION:`, if it appeared.
    pub action_text: Option<String>,
}

impl Parsed {
    /// Every reasoning tag present and well formed.
    pub fn complete(&self) -> bool {
        self.missing.is_empty() && self.malformed.is_empty()
    }
}

/// Parses a chain out of generated text.
pub fn parse_chain(text: &str) -> Parsed {
    let body = match text.rfind("ASSISTANT:") {
        Some(i) => &text[i + "ASSISTANT:".len()..],
        None => text,
    };
    let body = body.replace("<s>", " ").replace("</s>", " ");
    let found = find_tags(&body);
    let mut out = Parsed::default();
    for &(tag, _, end, next) in &found {
        let value = body[end..next].trim().to_string();
        out.order.push(tag);
        let r = &mut out.reasoning;
        match tag {
            Tag::Task => r.task = Some(value),
            Tag::Plan => r.plan = Some(value),
            Tag::SubtaskReasoning => r.subtask_reasoning = Some(value),
            Tag::Subtask => r.subtask = Some(value),
            Tag::MoveReasoning => r.move_reasoning = Some(value),
            Tag::Move => r.movement = Some(value),
            Tag::Action => out.action_text = Some(value),
            Tag::GripperPosition => {
                let ints = integers(&value);
                if ints.len() < 2 || ints.len() % 2 == 1 {
                    out.malformed.push(tag);
                }
                let pts: Vec<[i32; 2]> = ints.chunks_exact(2).map(|c| [c[0], c[1]]).collect();
                r.gripper = Some(pts);
            }
            Tag::VisibleObjects => {
                let (boxes, clean) = boxes(&value);
                if !clean {
                    out.malformed.push(tag);
                }
                r.visible_objects = Some(boxes);
            }
        }
    }
    out.missing = Tag::REASONING
        .into_iter()
        .filter(|t| !out.order.contains(t))
        .collect();
    out
}

/// `(tag, start, end, next)` of the first occurrence of each tag, in text order, where `next`
/// is where its value ends: at the next occurrence of any tag, repeated or not.
fn find_tags(body: &str) -> Vec<(Tag, usize, usize, usize)> {
    let mut all: Vec<(Tag, usize)> = Vec::new();
    let mut prev: Option<char> = None;
    for (i, c) in body.char_indices() {
        let boundary = prev.map(|p| !p.is_alphanumeric()).unwrap_or(true);
        prev = Some(c);
        if !boundary || !c.is_ascii_uppercase() {
            continue;
        }
        let rest = &body[i..];
        if let Some(tag) = BY_LENGTH.into_iter().find(|t| rest.starts_with(t.text())) {
            all.push((tag, i));
        }
    }
    let mut out: Vec<(Tag, usize, usize, usize)> = Vec::new();
    for (k, &(tag, start)) in all.iter().enumerate() {
        if out.iter().any(|f| f.0 == tag) {
            continue;
        }
        let next = all.get(k + 1).map(|f| f.1).unwrap_or(body.len());
        out.push((tag, start, start + tag.text().len(), next));
    }
    out
}

/// Integers in `s` (an optional minus sign and digits), saturated to i32.
fn integers(s: &str) -> Vec<i32> {
    let mut out = Vec::new();
    let mut cur = String::new();
    for c in s.chars().chain(std::iter::once(' ')) {
        if c.is_ascii_digit() || (c == '-' && cur.is_empty()) {
            cur.push(c);
        } else {
            if cur.chars().any(|c| c.is_ascii_digit()) {
                let v = cur.parse::<i64>().unwrap_or(if cur.starts_with('-') {
                    i64::MIN
                } else {
                    i64::MAX
                });
                out.push(v.clamp(i32::MIN as i64, i32::MAX as i64) as i32);
            }
            cur.clear();
        }
    }
    out
}

/// Boxes `name [x0, y0, x1, y1], ...`; false when some piece was not a well-formed box.
fn boxes(value: &str) -> (Vec<NamedBox>, bool) {
    let mut out = Vec::new();
    let mut clean = true;
    for piece in value.split(']') {
        if piece.trim().is_empty() {
            continue;
        }
        let Some(open) = piece.find('[') else {
            // Text after the last box (e.g. "..." of a truncated list).
            clean = false;
            continue;
        };
        let name = piece[..open]
            .trim_matches(|c: char| c == ',' || c.is_whitespace())
            .to_string();
        let ints = integers(&piece[open + 1..]);
        if ints.len() == 4 && !name.is_empty() {
            out.push(NamedBox {
                name,
                bbox: [ints[0], ints[1], ints[2], ints[3]],
            });
        } else {
            clean = false;
        }
    }
    (out, clean)
}
