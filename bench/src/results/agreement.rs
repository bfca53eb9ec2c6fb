//! The report's sections beyond the score table: how each run's per-task scores agree with
//! the paper's real-robot scores (Pearson and SimplerEnv's MMRV, `crate::agreement`), and, for
//! each pair of runs, how many trials per task a difference of the observed size would need
//! (`crate::stats::trials_for_power`).

use std::collections::BTreeMap;
use std::fmt::Write;

use sinkbench_tasks::spec::Reference;

use super::rows::TrialRow;
use super::summary::cells;
use crate::agreement::{mmrv, pearson};
use crate::stats::trials_for_power;

/// The reference key of a run: the paper's name for its policy (`ecot` is `ECoT`, `rad` is
/// `RAD`, a run labelled `rad-a...` is `RAD-A`), unless `explicit` names one.
pub fn reference_key(label: &str, rows: &[TrialRow], explicit: Option<&str>) -> Option<String> {
    if let Some(k) = explicit {
        return Some(k.to_string());
    }
    if label.starts_with("rad-a") {
        return Some("RAD-A".into());
    }
    let policy = rows.first()?.policy.as_str();
    Some(
        match policy {
            "openvla" => "OpenVLA",
            "ecot" => "ECoT",
            "ecot-gt" => "ECoT-GT",
            "rad" => "RAD",
            _ => return None,
        }
        .to_string(),
    )
}

/// One task's simulated mean score and the paper's (successes / trials).
#[derive(Clone, Debug, PartialEq)]
pub struct TaskScore {
    /// Task id.
    pub task: String,
    /// The run's mean score.
    pub sim: f64,
    /// The paper's real-robot score.
    pub real: f64,
}

/// A run's tasks that have reference scores for its policy.
#[derive(Clone, Debug, PartialEq)]
pub struct RunScores {
    /// Run label.
    pub label: String,
    /// The paper's policy name.
    pub key: String,
    /// Its tasks.
    pub tasks: Vec<TaskScore>,
}

/// Per run: the tasks it shares with references naming its key, its mean score and the
/// paper's (successes / trials) on each.
pub fn paired_scores(
    runs: &[(String, Vec<TrialRow>)],
    keys: &[Option<String>],
    references: &BTreeMap<String, Reference>,
) -> Vec<RunScores> {
    let all = cells(runs);
    runs.iter()
        .zip(keys)
        .filter_map(|((label, _), key)| {
            let key = key.as_ref()?;
            let tasks: Vec<TaskScore> = all
                .iter()
                .filter(|c| c.level == "task" && &c.run == label && c.n > 0)
                .filter_map(|c| {
                    let r = references.get(&c.task)?;
                    let real = r.scores.get(key)? / f64::from(r.trials.max(1));
                    Some(TaskScore {
                        task: c.task.clone(),
                        sim: c.mean,
                        real,
                    })
                })
                .collect();
            Some(RunScores {
                label: label.clone(),
                key: key.clone(),
                tasks,
            })
        })
        .collect()
}

/// The agreement section: Pearson and MMRV of each run against the paper, over its tasks.
pub fn agreement_markdown(
    runs: &[(String, Vec<TrialRow>)],
    keys: &[Option<String>],
    references: &BTreeMap<String, Reference>,
) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "\n## Agreement with the paper's real-robot scores\n\nPer run, over the tasks whose `reference:` scores its policy: Pearson's r of the per-task mean scores, and SimplerEnv's mean maximum rank violation (MMRV, in score units; 0 = every task order right).\n"
    );
    let _ = writeln!(s, "| run | paper's policy | tasks | Pearson r | MMRV |");
    let _ = writeln!(s, "|---|---|---|---|---|");
    let mut any = false;
    for RunScores { label, key, tasks } in paired_scores(runs, keys, references) {
        if tasks.is_empty() {
            continue;
        }
        any = true;
        let sim: Vec<f64> = tasks.iter().map(|p| p.sim).collect();
        let real: Vec<f64> = tasks.iter().map(|p| p.real).collect();
        let r = pearson(&sim, &real)
            .map(|r| format!("{r:.2}"))
            .unwrap_or_else(|| "- (constant)".into());
        let _ = writeln!(
            s,
            "| {label} | {key} | {} | {r} | {:.3} |",
            tasks.len(),
            mmrv(&sim, &real)
        );
    }
    if !any {
        let _ = writeln!(s, "| (no run's policy has reference scores) | | | | |");
    }
    s
}

/// The power section: for each pair of runs, per task and per axis, the two mean scores and
/// the trials per arm a difference that size needs for p < 0.05 at 80% power.
pub fn power_markdown(runs: &[(String, Vec<TrialRow>)]) -> String {
    let mut pairs = Vec::new();
    for a in 0..runs.len() {
        for b in a + 1..runs.len() {
            pairs.push((runs[a].0.as_str(), runs[b].0.as_str()));
        }
    }
    power_markdown_for(runs, &pairs)
}

/// The power section for the listed pairs of run labels, (A, B): A's mean minus B's. A pair
/// naming a run not in `runs` is left out.
pub fn power_markdown_for(runs: &[(String, Vec<TrialRow>)], pairs: &[(&str, &str)]) -> String {
    let all = cells(runs);
    let mut s = String::new();
    let _ = writeln!(
        s,
        "\n## Power\n\nTrials per task per arm that a difference of the observed size needs for p < 0.05 (two-sided) at 80% power: the two-proportion sample size with the mean scores as rates (unpaired, so conservative for paired seeds). `-`: no difference.\n"
    );
    for &(la, lb) in pairs {
        if !(runs.iter().any(|r| r.0 == la) && runs.iter().any(|r| r.0 == lb)) {
            continue;
        }
        let _ = writeln!(s, "\n**{la}** against **{lb}**\n");
        let _ = writeln!(
            s,
            "| axis | task | {la} | {lb} | difference | trials needed |"
        );
        let _ = writeln!(s, "|---|---|---|---|---|---|");
        let of = |run: &str| {
            all.iter()
                .filter(|c| c.run == run && c.n > 0)
                .map(|c| ((c.level.clone(), c.axis.clone(), c.task.clone()), c.mean))
                .collect::<BTreeMap<_, _>>()
        };
        let (ma, mb) = (of(la), of(lb));
        for (key, &x) in &ma {
            let Some(&y) = mb.get(key) else { continue };
            let (level, axis, task) = key;
            let label = match level.as_str() {
                "task" => (axis.clone(), task.clone()),
                "axis" => (format!("**{axis}**"), "**all tasks**".into()),
                _ => ("**all**".into(), String::new()),
            };
            let n = trials_for_power(x, y)
                .map(|n| n.to_string())
                .unwrap_or_else(|| "-".into());
            let _ = writeln!(
                s,
                "| {} | {} | {x:.2} | {y:.2} | {:+.2} | {n} |",
                label.0,
                label.1,
                x - y
            );
        }
    }
    s
}
