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
    format!("In: {}\nOut:", question(instruction))
}

/// ECoT's prompt, ending in `TASK:` so that generation starts with the reasoning.
pub fn ecot_prompt(instruction: &str) -> String {
    format!(
        "{SYSTEM_PROMPT} USER: {} ASSISTANT: TASK:",
        question(instruction)
    )
}

/// ECoT-GT's prompt as the RAD paper reports it (unverified: no public code has it).
pub fn ecot_gt_prompt() -> String {
    format!("{SYSTEM_PROMPT} USER: Where is the robot hand in the image? ASSISTANT:")
}
