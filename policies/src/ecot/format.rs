//! Writes a chain in ECoT's training format (`prismatic/vla/datasets/rlds/dataset.py`): each
//! tag followed by its value, joined by spaces, in training order; boxes as
//! `name [x0, y0, x1, y1]` joined by `, `; the gripper as Python's `str()` of the flat list of
//! points `[x0, y0, x1, y1, ...]`.

use super::chain::{Reasoning, Tag};

/// The chain as text, without the trailing `ACTION:`.
pub fn format_chain(r: &Reasoning) -> String {
    let mut parts: Vec<String> = Vec::new();
    for tag in Tag::REASONING {
        let value = match tag {
            Tag::Task => r.task.clone(),
            Tag::Plan => r.plan.clone(),
            Tag::VisibleObjects => r.visible_objects.as_ref().map(|boxes| {
                boxes
                    .iter()
                    .map(|b| format!("{} {}", b.name, int_list(&b.bbox)))
                    .collect::<Vec<_>>()
                    .join(", ")
            }),
            Tag::SubtaskReasoning => r.subtask_reasoning.clone(),
            Tag::Subtask => r.subtask.clone(),
            Tag::MoveReasoning => r.move_reasoning.clone(),
            Tag::Move => r.movement.clone(),
            Tag::GripperPosition => r.gripper.as_ref().map(|pts| {
                let flat: Vec<i32> = pts.iter().flatten().copied().collect();
                int_list(&flat)
            }),
            Tag::Action => None,
        };
        if let Some(v) = value {
            parts.push(format!("{} {}", tag.text(), v));
        }
    }
    parts.join(" ")
}

/// The chain followed by `ACTION:` as the model's answer begins its action tokens.
pub fn format_with_action(r: &Reasoning) -> String {
    format!("{} {}", format_chain(r), Tag::Action.text())
}

/// Python's `str()` of a list of ints.
fn int_list(v: &[i32]) -> String {
    let items: Vec<String> = v.iter().map(|x| x.to_string()).collect();
    format!("[{}]", items.join(", "))
}
