//! The data-scaling table (the RAD paper's Table II): each recipe's mean score on one task's
//! evaluation trials, trained with 1x, 2.5x, 6x... its human videos.
//!
//! Where it sits: `experiment` evaluates the scaled models on the scaled task's evaluation
//! tasks only, and the main arms (the 1x models) on every task; this table scores each on the
//! same trials, those of the scaled tasks, so the columns are paired.

use std::collections::BTreeSet;

use super::rows::TrialRow;
use crate::stats::score_interval;

/// One cell's runs: a recipe at one amount of human video.
#[derive(Clone, Debug)]
pub struct ScalingRun<'a> {
    /// The recipe (`rad`, `ecot-gt`).
    pub recipe: String,
    /// The factor over the main arms' videos (1 for the main arm).
    pub factor: f64,
    /// The videos of the scaled task it trained on.
    pub videos: usize,
    /// Its trials (a main arm's over every task: only the scaled tasks' count).
    pub rows: &'a [TrialRow],
}

/// The table: a row per recipe, a column per factor, each cell the mean score with its 95%
/// interval over the trials of `tasks`, and the trial count (a failed trial scores 0).
pub fn scaling_markdown(
    instruction: &str,
    tasks: &BTreeSet<String>,
    runs: &[ScalingRun<'_>],
) -> String {
    let mut factors: Vec<f64> = Vec::new();
    for r in runs {
        if !factors.contains(&r.factor) {
            factors.push(r.factor);
        }
    }
    factors.sort_by(f64::total_cmp);
    let mut recipes: Vec<&str> = Vec::new();
    for r in runs {
        if !recipes.contains(&r.recipe.as_str()) {
            recipes.push(&r.recipe);
        }
    }
    let mut md = format!(
        "\n## Data scaling: \"{instruction}\"\n\nMean score (partial credit) and 95% interval over the trials of {}, by the human videos of that task the model trained on.\n\n| recipe |",
        tasks.iter().map(|t| format!("`{t}`")).collect::<Vec<_>>().join(", ")
    );
    for f in &factors {
        md.push_str(&format!(" {f}x |"));
    }
    md.push_str("\n|---|");
    md.push_str(&"---|".repeat(factors.len()));
    md.push('\n');
    for recipe in recipes {
        md.push_str(&format!("| {recipe} |"));
        for f in &factors {
            let cell = runs
                .iter()
                .find(|r| r.recipe == recipe && r.factor == *f)
                .map(|r| {
                    // A failed trial (the policy's output unreadable, say) is a trial
                    // that scored nothing, as in the summary tables: the cells stay paired.
                    let rows: Vec<&TrialRow> =
                        r.rows.iter().filter(|t| tasks.contains(&t.task)).collect();
                    let scores: Vec<f64> = rows.iter().map(|t| t.score).collect();
                    let failed = match rows.iter().filter(|t| t.failed()).count() {
                        0 => String::new(),
                        k => format!(" ({k} failed)"),
                    };
                    let (m, lo, hi) = score_interval(&scores);
                    format!(
                        " {m:.2} [{lo:.2}, {hi:.2}], n={}{failed}, {} videos |",
                        scores.len(),
                        r.videos
                    )
                })
                .unwrap_or_else(|| " |".into());
            md.push_str(&cell);
        }
        md.push('\n');
    }
    md
}
