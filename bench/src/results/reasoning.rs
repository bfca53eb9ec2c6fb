//! The experiment's reasoning sections of report.md: each arm's reasoning scores per axis and
//! split, and, for the report's pairs of arms, whether one arm's reasoning is better than the
//! other's on the same trials (does RAD reason better than ECoT on tasks it saw only in human
//! video?).
//!
//! A trial's reasoning scores are its per-step means (parse rate, GRIPPER POSITION error,
//! VISIBLE OBJECTS precision and recall, MOVE and SUBTASK agreement with the simulator's
//! ground truth), written by the runner into trials.csv. Arms pool their model seeds as in
//! [`super::arms`]: model seed *i* of one arm is paired with model seed *i* of the other.
//!
//! The gripper error is skewed (most trials within tens of pixels, a lost one hundreds off),
//! so a few trials would carry its mean: it is summarised by its median and compared by the
//! sign test (which of a pair's trials is closer). The rates are bounded and use means.

use std::collections::BTreeMap;
use std::fmt::Write as _;

use super::arms::{find_pair, pooled_pairs, ArmRuns};
use super::rows::TrialRow;
use crate::stats::{mcnemar_exact, paired_permutation};

/// The mean of the values a column has (None where no trial has one).
fn mean_of(rows: &[&TrialRow], f: impl Fn(&TrialRow) -> Option<f64>) -> Option<f64> {
    let v: Vec<f64> = rows
        .iter()
        .filter_map(|r| f(r))
        .filter(|x| x.is_finite())
        .collect();
    (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
}

/// The median of the values a column has (None where no trial has one).
fn median_of(rows: &[&TrialRow], f: impl Fn(&TrialRow) -> Option<f64>) -> Option<f64> {
    median(rows.iter().filter_map(|r| f(r)).collect())
}

fn median(mut v: Vec<f64>) -> Option<f64> {
    v.retain(|x| x.is_finite());
    v.sort_by(f64::total_cmp);
    let n = v.len();
    (n > 0).then(|| {
        if n % 2 == 1 {
            v[n / 2]
        } else {
            (v[n / 2 - 1] + v[n / 2]) / 2.0
        }
    })
}

/// The reasoning section: per arm (all its seeds) and per (axis, split), the trials' mean
/// parse rate, GRIPPER POSITION error, VISIBLE OBJECTS precision and recall, and MOVE and
/// SUBTASK agreement with the scripted ground truth.
pub fn reasoning_markdown(arms: &[ArmRuns]) -> String {
    let mut s = String::from(
        "\n## Reasoning\n\nPer arm (all model seeds) and per axis and split, the mean over trials of each trial's mean per step: parse rate, GRIPPER POSITION error (px, 256-pixel frame, on the steps where the gripper is in the image; the median over trials, as a few lost trials would carry the mean), VISIBLE OBJECTS precision and recall, MOVE and SUBTASK agreement with the simulator's ground truth. `-`: the arm does not reason.\n\n| arm | axis · split | trials | parse | gripper px (median) | box precision | box recall | MOVE | SUBTASK |\n|---|---|---|---|---|---|---|---|---|\n",
    );
    let f = |v: Option<f64>, digits: usize| {
        v.map(|x| format!("{x:.digits$}"))
            .unwrap_or_else(|| "-".into())
    };
    for arm in arms {
        let rows: Vec<&TrialRow> = arm.seeds.iter().flat_map(|(_, r)| r.iter()).collect();
        let mut groups: BTreeMap<String, Vec<&TrialRow>> = BTreeMap::new();
        for r in &rows {
            groups
                .entry(format!("{} · {}", r.axis, r.split))
                .or_default()
                .push(r);
        }
        groups.insert("**all**".into(), rows);
        for (name, g) in &groups {
            let _ = writeln!(
                s,
                "| {} | {name} | {} | {} | {} | {} | {} | {} | {} |",
                arm.name,
                g.len(),
                f(mean_of(g, |r| r.parse_rate), 2),
                f(median_of(g, |r| r.gripper_error_px), 1),
                f(mean_of(g, |r| r.box_precision), 2),
                f(mean_of(g, |r| r.box_recall), 2),
                f(mean_of(g, |r| r.move_agreement), 2),
                f(mean_of(g, |r| r.subtask_agreement), 2),
            );
        }
    }
    s
}

/// A reasoning score compared between arms: its column name, its value in a trial, its
/// digits, and whether it is skewed (medians and the sign test, not means and the
/// permutation test).
struct Metric {
    name: &'static str,
    value: fn(&TrialRow) -> Option<f64>,
    digits: usize,
    skewed: bool,
}

const COMPARED: &[Metric] = &[
    Metric {
        name: "parse",
        value: |r| r.parse_rate,
        digits: 2,
        skewed: false,
    },
    Metric {
        name: "gripper px",
        value: |r| r.gripper_error_px,
        digits: 1,
        skewed: true,
    },
    Metric {
        name: "MOVE",
        value: |r| r.move_agreement,
        digits: 2,
        skewed: false,
    },
    Metric {
        name: "SUBTASK",
        value: |r| r.subtask_agreement,
        digits: 2,
        skewed: false,
    },
];

/// One cell over the pairs where both trials have the value: their count, A's and B's means
/// and the paired permutation p of the difference, or (`skewed`) their medians and the
/// exact sign test's p on which trial of each pair is higher; None when no pair has it.
pub fn compare_metric(
    pairs: &[(&TrialRow, &TrialRow)],
    value: impl Fn(&TrialRow) -> Option<f64>,
    skewed: bool,
) -> Option<(usize, f64, f64, f64)> {
    let (a, b): (Vec<f64>, Vec<f64>) = pairs
        .iter()
        .filter_map(|(x, y)| match (value(x), value(y)) {
            (Some(u), Some(v)) if u.is_finite() && v.is_finite() => Some((u, v)),
            _ => None,
        })
        .unzip();
    if a.is_empty() {
        return None;
    }
    if skewed {
        let higher_a = a.iter().zip(&b).filter(|(x, y)| x > y).count() as u64;
        let higher_b = a.iter().zip(&b).filter(|(x, y)| x < y).count() as u64;
        let (ma, mb) = (median(a.clone())?, median(b)?);
        return Some((a.len(), ma, mb, mcnemar_exact(higher_a, higher_b)));
    }
    let n = a.len() as f64;
    let p = paired_permutation(&b, &a, 20000, 0xc0ffee);
    Some((
        a.len(),
        a.iter().sum::<f64>() / n,
        b.iter().sum::<f64>() / n,
        p,
    ))
}

/// The reasoning comparisons: for each (B, A) pair of arm names, per axis and split and
/// overall, each reasoning score of A and of B on the trials they share, with the p of B's
/// change ([`compare_metric`]). Pairs where either arm does not reason are left out.
pub fn reasoning_comparisons_markdown(arms: &[ArmRuns], pairs: &[(&str, &str)]) -> String {
    let mut s = String::from(
        "\n## Reasoning compared\n\nB against A on the same trials (model seeds paired as above), over the pairs where both trials have the score: A's mean → B's mean, and p from a paired permutation test (20,000 sign flips); for the gripper error (px, lower is better), A's median → B's median, and p from the exact sign test on which trial of each pair is closer. Higher is better for the others.\n",
    );
    for (name_b, name_a) in pairs {
        let Some((b, a)) = find_pair(arms, name_b, name_a) else {
            continue;
        };
        let all = pooled_pairs(a, b);
        let mut groups: BTreeMap<String, Vec<(&TrialRow, &TrialRow)>> = BTreeMap::new();
        for p in &all {
            groups
                .entry(format!("{} · {}", p.0.axis, p.0.split))
                .or_default()
                .push(*p);
        }
        groups.insert("**all**".into(), all);
        let mut lines = String::new();
        for (name, ps) in &groups {
            let cells: Vec<Option<(usize, f64, f64, f64)>> = COMPARED
                .iter()
                .map(|m| compare_metric(ps, m.value, m.skewed))
                .collect();
            if cells.iter().all(Option::is_none) {
                continue;
            }
            let n = cells.iter().flatten().map(|c| c.0).max().unwrap_or(0);
            let _ = write!(lines, "| {name} | {n} |");
            for (m, c) in COMPARED.iter().zip(&cells) {
                let d = m.digits;
                match c {
                    Some((_, x, y, p)) => {
                        let _ = write!(lines, " {x:.d$} → {y:.d$} (p {p:.3}) |");
                    }
                    None => lines.push_str(" - |"),
                }
            }
            lines.push('\n');
        }
        if lines.is_empty() {
            continue;
        }
        let _ = writeln!(s, "\n**{name_b}** against **{name_a}**\n");
        let header: Vec<&str> = COMPARED.iter().map(|m| m.name).collect();
        let _ = writeln!(s, "| axis · split | pairs | {} |", header.join(" | "));
        let _ = writeln!(s, "|---|---|{}", "---|".repeat(COMPARED.len()));
        s.push_str(&lines);
    }
    s
}
