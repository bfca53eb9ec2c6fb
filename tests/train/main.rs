//! `sinkbench train`: the tiny configuration learns (falling loss) from small collected
//! datasets; the recipes supervise what the RAD paper says (loss masks, and the gradient they
//! let through); training is deterministic and resumes to the same bytes; the checkpoint
//! reloads through the evaluation loader to the same tokens, and runs through `eval`.

#[path = "../common.rs"]
mod common;

mod fixtures;
mod frames;
mod learning;
mod masks;
mod prompt;
mod runs;
