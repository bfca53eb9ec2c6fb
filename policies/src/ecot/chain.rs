//! The reasoning chain: TASK, PLAN, VISIBLE OBJECTS, SUBTASK REASONING, SUBTASK,
//! MOVE REASONING, MOVE, GRIPPER POSITION, then ACTION.

use serde::{Deserialize, Serialize};

/// The tags, in the released code's training order (`prismatic/util/cot_utils.py`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub enum Tag {
    /// `TASK:`
    Task,
    /// `PLAN:`
    Plan,
    /// `VISIBLE OBJECTS:`
    VisibleObjects,
    /// `SUBTASK REASONING:`
    SubtaskReasoning,
    /// `SUBTASK:`
    Subtask,
    /// `MOVE REASONING:`
    MoveReasoning,
    /// `MOVE:`
    Move,
    /// `GRIPPER POSITION:`
    GripperPosition,
    /// `ACTION:`
    Action,
}

impl Tag {
    /// The reasoning tags in training order (ACTION excluded).
    pub const REASONING: [Tag; 8] = [
        Tag::Task,
        Tag::Plan,
        Tag::VisibleObjects,
        Tag::SubtaskReasoning,
        Tag::Subtask,
        Tag::MoveReasoning,
        Tag::Move,
        Tag::GripperPosition,
    ];

    /// Every tag, ACTION last.
    pub const ALL: [Tag; 9] = [
        Tag::Task,
        Tag::Plan,
        Tag::VisibleObjects,
        Tag::SubtaskReasoning,
        Tag::Subtask,
        Tag::MoveReasoning,
        Tag::Move,
        Tag::GripperPosition,
        Tag::Action,
    ];

    /// The tag's short name on the command line (`sinkbench train --chain`) and in a
    /// checkpoint's config.json: `task`, `plan`, `objects`, `subtask-reasoning`, `subtask`,
    /// `move-reasoning`, `move`, `gripper`, `action`.
    pub fn name(self) -> &'static str {
        match self {
            Tag::Task => "task",
            Tag::Plan => "plan",
            Tag::VisibleObjects => "objects",
            Tag::SubtaskReasoning => "subtask-reasoning",
            Tag::Subtask => "subtask",
            Tag::MoveReasoning => "move-reasoning",
            Tag::Move => "move",
            Tag::GripperPosition => "gripper",
            Tag::Action => "action",
        }
    }

    /// The tag of a [`Tag::name`].
    pub fn from_name(name: &str) -> Option<Tag> {
        Tag::ALL.into_iter().find(|t| t.name() == name)
    }

    /// The tag as written, with its colon.
    pub fn text(self) -> &'static str {
        match self {
            Tag::Task => "TASK:",
            Tag::Plan => "PLAN:",
            Tag::VisibleObjects => "VISIBLE OBJECTS:",
            Tag::SubtaskReasoning => "SUBTASK REASONING:",
            Tag::Subtask => "SUBTASK:",
            Tag::MoveReasoning => "MOVE REASONING:",
            Tag::Move => "MOVE:",
            Tag::GripperPosition => "GRIPPER POSITION:",
            Tag::Action => "ACTION:",
        }
    }
}

/// The side of the policy image the chain's pixel coordinates are in (GRIPPER POSITION,
/// VISIBLE OBJECTS), whatever the model's input size.
pub const CHAIN_SIDE: i32 = 256;

/// A named box in the 256x256 policy image: `name [x0, y0, x1, y1]`.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct NamedBox {
    /// What the policy calls it (e.g. "a silver bowl").
    pub name: String,
    /// `[x0, y0, x1, y1]`, pixel integers.
    pub bbox: [i32; 4],
}

/// An ECoT reasoning chain; every part is optional, since real outputs are often truncated.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Reasoning {
    /// TASK: the instruction restated.
    pub task: Option<String>,
    /// PLAN: the high-level plan, comma-separated subtasks.
    pub plan: Option<String>,
    /// VISIBLE OBJECTS: boxes.
    pub visible_objects: Option<Vec<NamedBox>>,
    /// SUBTASK REASONING.
    pub subtask_reasoning: Option<String>,
    /// SUBTASK: the current subtask.
    pub subtask: Option<String>,
    /// MOVE REASONING.
    pub move_reasoning: Option<String>,
    /// MOVE: a movement primitive (`move left`, `close gripper`, `stop`...).
    pub movement: Option<String>,
    /// GRIPPER POSITION: the current and future gripper points `[x, y]` (5 in the training
    /// format, 1 in what the released checkpoint emits).
    pub gripper: Option<Vec<[i32; 2]>>,
}

impl Reasoning {
    /// Whether the part for `tag` is present (ACTION is never part of the chain).
    pub fn has(&self, tag: Tag) -> bool {
        match tag {
            Tag::Task => self.task.is_some(),
            Tag::Plan => self.plan.is_some(),
            Tag::VisibleObjects => self.visible_objects.is_some(),
            Tag::SubtaskReasoning => self.subtask_reasoning.is_some(),
            Tag::Subtask => self.subtask.is_some(),
            Tag::MoveReasoning => self.move_reasoning.is_some(),
            Tag::Move => self.movement.is_some(),
            Tag::GripperPosition => self.gripper.is_some(),
            Tag::Action => false,
        }
    }
}
