//! The experiment's arm-against-arm section of report.md: paired comparisons of scores pooled
//! over model seeds, per task, per axis and split, and overall (the reasoning scores are in
//! [`super::reasoning`]).
//!
//! An arm is a recipe trained on several model seeds, each evaluated on the same trial seeds.
//! Pooling pairs model seed *i* of one arm with model seed *i* of the other, trial by trial
//! (same task, trial and layout), and tests all those pairs together: the paired permutation
//! test flips the sign of each pair's difference, so the layouts are matched, and the model
//! seeds count as fixed (the test asks whether these trained models differ on these layouts,
//! not whether every future seed would). Per task, per axis and split, and overall.

use std::collections::BTreeMap;
use std::fmt::Write as _;

use super::rows::TrialRow;
use crate::compare::{compare_pairs, pair, Comparison};

/// One arm: its name (`ecot`) and each model seed's trials.
#[derive(Clone, Debug)]
pub struct ArmRuns {
    /// The recipe (or arm) name.
    pub name: String,
    /// (model seed, that model's trials).
    pub seeds: Vec<(u64, Vec<TrialRow>)>,
}

/// The pairs of two arms, model seed by model seed (only seeds both have).
pub fn pooled_pairs<'a>(a: &'a ArmRuns, b: &'a ArmRuns) -> Vec<(&'a TrialRow, &'a TrialRow)> {
    let mut out = Vec::new();
    for (seed, rows_a) in &a.seeds {
        if let Some((_, rows_b)) = b.seeds.iter().find(|(s, _)| s == seed) {
            out.extend(pair(rows_a, rows_b));
        }
    }
    out
}

/// The comparisons of B against A: per task, per (axis, split), and overall.
pub fn compare_arms(a: &ArmRuns, b: &ArmRuns) -> Vec<Comparison> {
    let pairs = pooled_pairs(a, b);
    let mut groups: BTreeMap<(u8, String), Vec<(&TrialRow, &TrialRow)>> = BTreeMap::new();
    for p in &pairs {
        let r = p.0;
        groups
            .entry((0, format!("{} · {}", r.axis, r.task)))
            .or_default()
            .push(*p);
        groups
            .entry((1, format!("{} · {}", r.axis, r.split)))
            .or_default()
            .push(*p);
    }
    let mut out: Vec<Comparison> = groups
        .iter()
        .map(|((level, name), ps)| {
            compare_pairs(if *level == 0 { "task" } else { "axis" }, name, ps)
        })
        .collect();
    out.push(compare_pairs("all", "all", &pairs));
    out
}

/// The arms named `b` and `a`, when both are there.
pub fn find_pair<'a>(arms: &'a [ArmRuns], b: &str, a: &str) -> Option<(&'a ArmRuns, &'a ArmRuns)> {
    let named = |n: &str| arms.iter().find(|x| x.name == n);
    Some((named(b)?, named(a)?))
}

/// The paired comparisons section: B against A for each listed pair of arm names.
pub fn comparisons_markdown(arms: &[ArmRuns], pairs: &[(&str, &str)]) -> String {
    let mut s = String::from(
        "\n## Paired comparisons\n\nB against A on the same trials: model seed *i* of one arm with model seed *i* of the other, pooled over seeds (each pair one layout). The change in mean score with its 95% paired bootstrap interval; p from exact McNemar on successes and from a paired permutation test on scores (20,000 sign flips).\n",
    );
    for (name_b, name_a) in pairs {
        let Some((b, a)) = find_pair(arms, name_b, name_a) else {
            continue;
        };
        let _ = writeln!(s, "\n**{name_b}** against **{name_a}**\n");
        let _ = writeln!(
            s,
            "| level | axis · task or split | pairs | {name_a} | {name_b} | change [95%] | p McNemar | p permutation |"
        );
        let _ = writeln!(s, "|---|---|---|---|---|---|---|---|");
        for c in compare_arms(a, b) {
            let bold = |t: &str| {
                if c.level == "task" {
                    t.to_string()
                } else {
                    format!("**{t}**")
                }
            };
            let _ = writeln!(
                s,
                "| {} | {} | {} | {:.2} | {:.2} | {:+.2} [{:+.2}, {:+.2}] | {:.3} | {:.3} |",
                c.level,
                bold(&c.name),
                c.n,
                c.mean_a,
                c.mean_b,
                c.change,
                c.change_lo,
                c.change_hi,
                c.p_mcnemar,
                c.p_scores
            );
        }
    }
    s
}
