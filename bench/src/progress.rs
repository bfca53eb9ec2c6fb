//! The process's progress bars, drawn together.
//!
//! Where it sits in the data flow: `train`, `eval` (the runner) and `collect` each show one
//! bar while they run; `experiment --overlap` runs a model's training beside the last model's
//! evaluation, so two bars run at once. Every bar is made here and drawn through one
//! [`MultiProgress`], so bars that run at once stack on the terminal instead of overwriting
//! each other's line, and a line logged meanwhile ([`println`]) is printed above them. Without
//! a terminal (a log file) bars draw nothing, as a lone bar does.

use std::sync::OnceLock;

use indicatif::{MultiProgress, ProgressBar};

fn bars() -> &'static MultiProgress {
    static BARS: OnceLock<MultiProgress> = OnceLock::new();
    BARS.get_or_init(MultiProgress::new)
}

/// A bar of `len` steps, drawn below the bars already running.
pub fn bar(len: u64) -> ProgressBar {
    bars().add(ProgressBar::new(len))
}

/// Prints `line` to stderr, above the running bars when they are drawn.
pub fn println(line: &str) {
    if bars().is_hidden() || bars().println(line).is_err() {
        eprintln!("{line}");
    }
}
