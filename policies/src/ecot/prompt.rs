//! The prompt templates, in one place: OpenVLA's (`vla-scripts/deploy.py`) and ECoT's chat
//! template with the answer forced to begin with `TASK:` (the HF checkpoint's README).

/// Vicuna v0 system prompt used by Prismatic's chat template.
pub const SYSTEM_PROMPT: &str = "A chat between a curious user and an artificial intelligence assistant. The assistant gives helpful, detailed, and polite answers to the user's questions.";

/// The question both models are asked, with the instruction lower-cased.
pub fn question(instruction: &str) -> String {
    format!(
        "What action should the robot take to {}?",
        instruction.trim().to_lowercase()
    )
}

/// OpenVLA's prompt: `In: What action should the robot take to {instruction}?\nOut:`.
pub fn openvla_prompt(instruction: &str) -> String {
    openvla_prompt_with(instruction, None)
}

/// ECoT's prompt, ending in `TASK:` so that generation starts with the reasoning.
pub fn ecot_prompt(instruction: &str) -> String {
    ecot_prompt_with(instruction, None)
}

/// sinkbench's in-tree variant: the question followed by the gripper's opening, for models
/// trained with `--gripper-in-prompt` (neither OpenVLA nor ECoT has it). One image cannot
/// show whether the fingers have shut at 112 pixels; the opening says so. Rounded to tenths:
/// ` The gripper opening is 6 of 10.`
pub fn gripper_note(opening: f64) -> String {
    let tenths = (opening.clamp(0.0, 1.0) * 10.0).round() as u32;
    format!(" The gripper opening is {tenths} of 10.")
}

/// [`openvla_prompt`], with the gripper's opening after the question when given.
pub fn openvla_prompt_with(instruction: &str, opening: Option<f64>) -> String {
    let note = opening.map(gripper_note).unwrap_or_default();
    format!("In: {}{note}\nOut:", question(instruction))
}

/// [`ecot_prompt`], with the gripper's opening after the question when given.
pub fn ecot_prompt_with(instruction: &str, opening: Option<f64>) -> String {
    let note = opening.map(gripper_note).unwrap_or_default();
    format!(
        "{SYSTEM_PROMPT} USER: {}{note} ASSISTANT: TASK:",
        question(instruction)
    )
}

/// ECoT-GT's prompt as the RAD paper reports it (unverified: no public code has it).
pub fn ecot_gt_prompt() -> String {
    format!("{SYSTEM_PROMPT} USER: Where is the robot hand in the image? ASSISTANT:")
}
