//! Shorter chains: the tags of ECoT's chain that a model is trained to write. The released
//! checkpoints write all eight; an in-tree model may be trained on a subset (`sinkbench train
//! --chain`), in the same order and format, which cuts the tokens it generates at every step.
//! Its checkpoint's config.json names the tags (`sinkbench_chain`), so that evaluation scores
//! the parse rate against them rather than against all eight.
//!
//! TASK always comes first: ECoT's prompt ends with `TASK:`, so every chain begins with it.

use super::chain::{Reasoning, Tag};
use super::format::format_chain;
use super::parse::{parse_chain, Parsed};

/// The reasoning tags of a chain, in ECoT's training order, TASK first.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ChainTags(Vec<Tag>);

impl Default for ChainTags {
    fn default() -> Self {
        ChainTags::full()
    }
}

impl ChainTags {
    /// All eight, as ECoT and the released checkpoints write them.
    pub fn full() -> Self {
        ChainTags(Tag::REASONING.to_vec())
    }

    /// These tags, put in training order; TASK must be one, ACTION none.
    pub fn new(tags: &[Tag]) -> Result<Self, String> {
        if tags.contains(&Tag::Action) {
            return Err("ACTION is not a reasoning tag: it always follows the chain".into());
        }
        if !tags.contains(&Tag::Task) {
            return Err(
                "a chain must keep `task`: ECoT's prompt ends with `TASK:`, so every chain begins with it"
                    .into(),
            );
        }
        Ok(ChainTags(
            Tag::REASONING
                .into_iter()
                .filter(|t| tags.contains(t))
                .collect(),
        ))
    }

    /// Tags from a comma-separated list of names (`task,objects,subtask,move,gripper`), or
    /// `full`.
    pub fn parse_list(list: &str) -> Result<Self, String> {
        if list.trim() == "full" {
            return Ok(ChainTags::full());
        }
        ChainTags::from_names(&list.split(',').collect::<Vec<_>>())
    }

    /// Tags from their names, as `sinkbench_chain` and a run's options record them.
    pub fn from_names<S: AsRef<str>>(names: &[S]) -> Result<Self, String> {
        let tags = names
            .iter()
            .map(|name| {
                let name = name.as_ref();
                Tag::from_name(name.trim()).ok_or_else(|| {
                    format!(
                        "`{}` is not a chain tag\nhint: one of {}, or `full`",
                        name.trim(),
                        Tag::REASONING.map(Tag::name).join(", ")
                    )
                })
            })
            .collect::<Result<Vec<_>, _>>()?;
        ChainTags::new(&tags)
    }

    /// The tags, in training order.
    pub fn tags(&self) -> &[Tag] {
        &self.0
    }

    /// Whether these are all eight.
    pub fn is_full(&self) -> bool {
        self.0.len() == Tag::REASONING.len()
    }

    /// The names, as [`ChainTags::parse_list`] reads them.
    pub fn names(&self) -> Vec<&'static str> {
        self.0.iter().map(|t| t.name()).collect()
    }

    /// The names as a run records them: none for all eight, so that a full chain's options
    /// are those of runs made before shorter chains existed.
    pub fn recorded(&self) -> Option<Vec<String>> {
        (!self.is_full()).then(|| self.names().iter().map(|n| n.to_string()).collect())
    }

    /// `r` without the parts of the other tags.
    pub fn keep(&self, r: &Reasoning) -> Reasoning {
        let has = |t: Tag| self.0.contains(&t);
        Reasoning {
            task: r.task.clone().filter(|_| has(Tag::Task)),
            plan: r.plan.clone().filter(|_| has(Tag::Plan)),
            visible_objects: r
                .visible_objects
                .clone()
                .filter(|_| has(Tag::VisibleObjects)),
            subtask_reasoning: r
                .subtask_reasoning
                .clone()
                .filter(|_| has(Tag::SubtaskReasoning)),
            subtask: r.subtask.clone().filter(|_| has(Tag::Subtask)),
            move_reasoning: r.move_reasoning.clone().filter(|_| has(Tag::MoveReasoning)),
            movement: r.movement.clone().filter(|_| has(Tag::Move)),
            gripper: r.gripper.clone().filter(|_| has(Tag::GripperPosition)),
        }
    }

    /// A whole chain in ECoT's training format, shortened to these tags; an error names the
    /// tags the chain lacks or could not be read in full.
    pub fn shorten(&self, chain: &str) -> Result<String, String> {
        let parsed = parse_chain(chain);
        let bad: Vec<&str> = parsed
            .missing
            .iter()
            .chain(&parsed.malformed)
            .filter(|t| self.0.contains(t))
            .map(|t| t.text())
            .collect();
        if !bad.is_empty() {
            return Err(format!(
                "a chain without a well-formed {}: {chain:?}",
                bad.join(", ")
            ));
        }
        Ok(format_chain(&self.keep(&parsed.reasoning)))
    }

    /// Whether `parsed` holds every one of these tags, each well formed: the parse rate's
    /// test for a model trained on these tags.
    pub fn complete(&self, parsed: &Parsed) -> bool {
        parsed.malformed.is_empty() && !parsed.missing.iter().any(|t| self.0.contains(t))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const CHAIN: &str = "TASK: put the carrot on the plate PLAN: pick up the orange carrot, release the orange carrot VISIBLE OBJECTS: orange carrot [29, 83, 82, 135], plate [118, 125, 183, 191] SUBTASK REASONING: The orange carrot is not in the gripper yet. SUBTASK: reach the orange carrot MOVE REASONING: Move the gripper above the orange carrot. MOVE: move left GRIPPER POSITION: [107, 42]";

    #[test]
    fn a_list_is_put_in_training_order_and_needs_task() {
        let t = ChainTags::parse_list("gripper, move,task,objects").unwrap();
        assert_eq!(
            t.tags(),
            [
                Tag::Task,
                Tag::VisibleObjects,
                Tag::Move,
                Tag::GripperPosition
            ]
        );
        assert_eq!(t.names(), ["task", "objects", "move", "gripper"]);
        assert!(!t.is_full());
        assert!(ChainTags::parse_list("full").unwrap().is_full());
        let e = ChainTags::parse_list("move,gripper").unwrap_err();
        assert!(e.contains("must keep `task`"), "{e}");
        let e = ChainTags::parse_list("task,moves").unwrap_err();
        assert!(
            e.contains("`moves` is not a chain tag") && e.contains("hint:"),
            "{e}"
        );
    }

    #[test]
    fn shortening_keeps_the_named_parts_verbatim() {
        let t = ChainTags::parse_list("task,objects,subtask,move,gripper").unwrap();
        assert_eq!(
            t.shorten(CHAIN).unwrap(),
            "TASK: put the carrot on the plate VISIBLE OBJECTS: orange carrot [29, 83, 82, 135], plate [118, 125, 183, 191] SUBTASK: reach the orange carrot MOVE: move left GRIPPER POSITION: [107, 42]"
        );
        assert_eq!(ChainTags::full().shorten(CHAIN).unwrap(), CHAIN);
        let e = t
            .shorten("TASK: put the carrot MOVE: move left")
            .unwrap_err();
        assert!(
            e.contains("VISIBLE OBJECTS:, SUBTASK:, GRIPPER POSITION:"),
            "{e}"
        );
    }

    #[test]
    fn completeness_counts_only_the_kept_tags() {
        let t = ChainTags::parse_list("task,subtask,move,gripper").unwrap();
        let short = parse_chain(&t.shorten(CHAIN).unwrap());
        assert!(t.complete(&short));
        assert!(!ChainTags::full().complete(&short));
        assert!(!t.complete(&parse_chain(
            "TASK: put the carrot SUBTASK: reach MOVE: move left"
        )));
        assert!(!t.complete(&parse_chain(
            "TASK: put the carrot SUBTASK: reach MOVE: move left GRIPPER POSITION: [107"
        )));
    }
}
