//! Comparing two runs trial by trial: paired by (task, trial, seed), so both checkpoints saw
//! the same layouts. Per task, per axis and overall: the change in mean score with a paired
//! bootstrap interval and a paired permutation test, the verdict on them (improved, regressed,
//! no change within noise), and beside it the change in successes with exact McNemar. The
//! verdict is the score's alone: successes can fall while picks rise and the score holds, and a
//! verdict that took the smaller of two p-values would both overstate significance and point
//! its sign at the wrong measure.

use std::fmt::Write as _;

use serde::Serialize;

use crate::results::rows::TrialRow;
use crate::stats::{detectable_difference, mcnemar_exact, paired_bootstrap, paired_permutation};

/// Significance level of the verdicts.
pub const ALPHA: f64 = 0.05;

/// A verdict.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    /// B is significantly better.
    Improved,
    /// B is significantly worse.
    Regressed,
    /// No change within noise.
    NoChange,
}

/// One line of a comparison.
#[derive(Clone, Debug, Serialize)]
pub struct Comparison {
    /// `task`, `axis` or `all`.
    pub level: String,
    /// Task or axis name.
    pub name: String,
    /// Paired trials.
    pub n: usize,
    /// Mean score of A.
    pub mean_a: f64,
    /// Mean score of B.
    pub mean_b: f64,
    /// Change B - A.
    pub change: f64,
    /// 95% paired bootstrap interval of the change.
    pub change_lo: f64,
    /// High end.
    pub change_hi: f64,
    /// Successes of A.
    pub successes_a: usize,
    /// Successes of B.
    pub successes_b: usize,
    /// Exact McNemar p on successes (reported; not the verdict's).
    pub p_mcnemar: f64,
    /// Paired permutation p on scores: the verdict's.
    pub p_scores: f64,
    /// The verdict, on the score.
    pub verdict: Verdict,
}

/// Pairs the trials two runs share.
pub fn pair<'a>(a: &'a [TrialRow], b: &'a [TrialRow]) -> Vec<(&'a TrialRow, &'a TrialRow)> {
    a.iter()
        .filter_map(|x| {
            b.iter()
                .find(|y| y.task == x.task && y.trial == x.trial && y.seed == x.seed)
                .map(|y| (x, y))
        })
        .collect()
}

/// One comparison over `pairs` (A, B): B's change over A, its paired bootstrap interval, a
/// paired permutation test on scores and the verdict from it, and exact McNemar on successes.
pub fn compare_pairs(level: &str, name: &str, pairs: &[(&TrialRow, &TrialRow)]) -> Comparison {
    let a: Vec<f64> = pairs.iter().map(|p| p.0.score).collect();
    let b: Vec<f64> = pairs.iter().map(|p| p.1.score).collect();
    let n = pairs.len().max(1) as f64;
    let (mean_a, mean_b) = (a.iter().sum::<f64>() / n, b.iter().sum::<f64>() / n);
    let only_a = pairs.iter().filter(|p| p.0.success && !p.1.success).count() as u64;
    let only_b = pairs.iter().filter(|p| !p.0.success && p.1.success).count() as u64;
    let p_mcnemar = mcnemar_exact(only_a, only_b);
    let p_scores = paired_permutation(&b, &a, 20000, 0xc0ffee);
    let (lo, hi) = paired_bootstrap(&b, &a, 2000, 0xc0ffee);
    let change = mean_b - mean_a;
    let verdict = if p_scores < ALPHA && change > 0.0 {
        Verdict::Improved
    } else if p_scores < ALPHA && change < 0.0 {
        Verdict::Regressed
    } else {
        Verdict::NoChange
    };
    Comparison {
        level: level.into(),
        name: name.into(),
        n: pairs.len(),
        mean_a,
        mean_b,
        change,
        change_lo: lo,
        change_hi: hi,
        successes_a: pairs.iter().filter(|p| p.0.success).count(),
        successes_b: pairs.iter().filter(|p| p.1.success).count(),
        p_mcnemar,
        p_scores,
        verdict,
    }
}

/// Comparisons per task, per axis and overall.
pub fn compare_runs(a: &[TrialRow], b: &[TrialRow]) -> Vec<Comparison> {
    let pairs = pair(a, b);
    let mut out = Vec::new();
    let mut tasks: Vec<(String, String)> = Vec::new();
    for (x, _) in &pairs {
        let k = (x.axis.clone(), x.task.clone());
        if !tasks.contains(&k) {
            tasks.push(k);
        }
    }
    for (_, t) in &tasks {
        let ps: Vec<_> = pairs.iter().filter(|p| &p.0.task == t).copied().collect();
        out.push(compare_pairs("task", t, &ps));
    }
    let mut axes: Vec<String> = tasks.iter().map(|t| t.0.clone()).collect();
    axes.dedup();
    for ax in axes {
        let ps: Vec<_> = pairs.iter().filter(|p| p.0.axis == ax).copied().collect();
        out.push(compare_pairs("axis", &ax, &ps));
    }
    out.push(compare_pairs("all", "all", &pairs));
    out
}

/// Criterion-style text: `change: [lo mean hi] (p = ...)` and a verdict per line, the
/// successes with McNemar's p, and a warning where the trials are too few to detect
/// `min_effect`.
pub fn render(cmp: &[Comparison], min_effect: f64) -> String {
    let mut s = String::new();
    for c in cmp {
        let verdict = match c.verdict {
            Verdict::Improved => "Performance has improved.",
            Verdict::Regressed => "Performance has regressed.",
            Verdict::NoChange => "No change in performance detected.",
        };
        let label = match c.level.as_str() {
            "task" => c.name.clone(),
            "axis" => format!("axis/{}", c.name),
            _ => "all".into(),
        };
        let _ = writeln!(
            s,
            "{label:<40} score: {:.3} -> {:.3}\n{:<40} change: [{:+.1}% {:+.1}% {:+.1}%] (p = {:.3})\n{:<40} {verdict}\n{:<40} successes: {} -> {} of {} (McNemar p = {:.3})",
            c.mean_a,
            c.mean_b,
            "",
            c.change_lo * 100.0,
            c.change * 100.0,
            c.change_hi * 100.0,
            c.p_scores,
            "",
            "",
            c.successes_a,
            c.successes_b,
            c.n,
            c.p_mcnemar,
        );
        let detectable = detectable_difference(c.n, c.mean_a.clamp(0.0, 1.0));
        if c.level != "all" && detectable > min_effect {
            let _ = writeln!(
                s,
                "{:<40} warning: {} paired trials detect only changes over {:.0}% (asked: {:.0}%)",
                "",
                c.n,
                detectable * 100.0,
                min_effect * 100.0
            );
        }
    }
    s
}

/// The `cargo bench` table: per task `score: [low mean high]` and successes, and against a
/// baseline the change with its p-value and verdict, as criterion prints timings.
pub fn bench_table(rows: &[TrialRow], baseline: Option<&[TrialRow]>) -> String {
    let cells = crate::results::summary::cells(&[("run".to_string(), rows.to_vec())]);
    let cmp = baseline.map(|b| compare_runs(b, rows));
    let mut s = String::new();
    for c in &cells {
        let label = match c.level.as_str() {
            "task" => format!("{}/{}", c.axis, c.task),
            "axis" => format!("{}/all", c.axis),
            _ => "all".into(),
        };
        let successes = (c.success_rate * c.n as f64).round() as usize;
        let _ = writeln!(
            s,
            "{label:<50} score: [{:.3} {:.3} {:.3}]  success {successes}/{}",
            c.lo, c.mean, c.hi, c.n
        );
        let name = if c.level == "task" {
            &c.task
        } else if c.level == "axis" {
            &c.axis
        } else {
            "all"
        };
        if let Some(line) = cmp
            .as_ref()
            .and_then(|v| v.iter().find(|x| x.level == c.level && x.name == name))
        {
            let verdict = match line.verdict {
                Verdict::Improved => "Performance has improved.",
                Verdict::Regressed => "Performance has regressed.",
                Verdict::NoChange => "No change in performance detected.",
            };
            let _ = writeln!(
                s,
                "{:<50} change: [{:+.1}% {:+.1}% {:+.1}%] (p = {:.3})\n{:<50} {verdict}",
                "",
                line.change_lo * 100.0,
                line.change * 100.0,
                line.change_hi * 100.0,
                line.p_scores,
                ""
            );
        }
    }
    s
}
