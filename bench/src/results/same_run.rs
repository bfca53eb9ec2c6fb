//! Whether a results folder's trials are this run's, checked before `eval --resume` adds to
//! them: trials of another policy, checkpoint, run seed, task version or trial setting would
//! mix two runs under one summary.
//!
//! The rows of trials.csv carry the policy, checkpoint, trial seed and task version; the trial
//! settings that change what happens in a trial (physics, embodiment, shadows, the
//! visual-matching photograph) are the `trial` entry of the manifest.json the run left, which
//! the resumed run is about to rewrite. A folder whose manifest predates that entry is checked
//! on its rows only.

use std::path::Path;

use anyhow::{bail, Context, Result};
use serde::{Deserialize, Serialize};
use sinkbench_policies::PolicyId;
use sinkbench_sim::SimSettings;
use sinkbench_tasks::Task;

use super::rows::TrialRow;
use crate::runner::EvalOptions;
use crate::trial::{EmbodimentKind, TrialConfig};

/// The trial settings a manifest records and a resume must match.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrialSettings {
    /// Physics and control settings.
    pub settings: SimSettings,
    /// Who acts.
    pub embodiment: EmbodimentKind,
    /// Whether the light casts shadows.
    pub shadows: bool,
    /// The visual-matching photograph, as the manifest records paths.
    pub overlay: Option<String>,
}

impl TrialSettings {
    /// The settings of `trial`.
    pub fn of(trial: &TrialConfig) -> Self {
        Self {
            settings: trial.settings.clone(),
            embodiment: trial.embodiment,
            shadows: trial.shadows,
            overlay: trial.overlay.as_ref().map(|o| {
                super::manifest::recorded_path(o.path())
                    .display()
                    .to_string()
            }),
        }
    }

    /// `field: was -> now` for each setting that differs, physics settings by name.
    pub fn differences(&self, now: &Self) -> Vec<String> {
        let (a, b) = (flatten(self), flatten(now));
        a.iter()
            .zip(&b)
            .filter(|(x, y)| x != y)
            .map(|((k, was), (_, now))| format!("{k}: {was} -> {now}"))
            .collect()
    }
}

/// (field, value) pairs in one fixed order, the physics settings' own fields inlined.
fn flatten(s: &TrialSettings) -> Vec<(String, String)> {
    let mut out = Vec::new();
    let value = serde_json::to_value(s).unwrap_or_default();
    if let serde_json::Value::Object(map) = value {
        for (k, v) in map {
            match v {
                serde_json::Value::Object(inner) => {
                    out.extend(inner.into_iter().map(|(f, v)| (f, v.to_string())))
                }
                v => out.push((k, v.to_string())),
            }
        }
    }
    out
}

/// The trial settings recorded in `out`/manifest.json, if it records them.
fn recorded(out: &Path) -> Result<Option<TrialSettings>> {
    let path = out.join("manifest.json");
    let Ok(text) = std::fs::read_to_string(&path) else {
        return Ok(None);
    };
    let v: serde_json::Value =
        serde_json::from_str(&text).with_context(|| format!("parsing {}", path.display()))?;
    match v.get("trial") {
        None | Some(serde_json::Value::Null) => Ok(None),
        Some(t) => serde_json::from_value(t.clone())
            .map(Some)
            .with_context(|| format!("reading `trial` of {}", path.display())),
    }
}

/// Refuses to resume into `opts.out` when its `existing` trials are another run's.
pub fn check(
    existing: &[TrialRow],
    tasks: &[Task],
    opts: &EvalOptions,
    id: &PolicyId,
) -> Result<()> {
    if existing.is_empty() {
        return Ok(());
    }
    let out = opts.out.display();
    if let Some(r) = existing.iter().find(|r| r.policy != id.name) {
        bail!(
            "{out} holds trials of policy `{}`, not `{}`\nhint: choose another --out",
            r.policy,
            id.name
        );
    }
    let checkpoint = id.checkpoint.as_deref().unwrap_or("");
    if let Some(r) = existing.iter().find(|r| r.checkpoint != checkpoint) {
        bail!(
            "{out} holds trials of checkpoint `{}`, not `{checkpoint}`\nhint: choose another --out",
            r.checkpoint
        );
    }
    for r in existing {
        let Some(task) = tasks.iter().find(|t| t.id == r.task) else {
            continue;
        };
        if r.task_version != task.version {
            bail!(
                "{out} holds trial {} of `{}` at task version {}; the suite's is {}\n\
                 hint: the task changed since; choose another --out",
                r.trial,
                r.task,
                r.task_version,
                task.version
            );
        }
        if r.seed != sinkbench_tasks::trial_seed(opts.seed, &task.id, task.version, r.trial) {
            bail!(
                "{out} holds trials of another run seed than --seed {}\nhint: resume with that run's --seed (its manifest.json), or choose another --out",
                opts.seed
            );
        }
    }
    if let Some(was) = recorded(&opts.out)? {
        let diff = was.differences(&TrialSettings::of(&opts.trial));
        if !diff.is_empty() {
            bail!(
                "{out} holds trials run with other trial settings ({})\n\
                 hint: resume with that run's flags (its manifest.json), or choose another --out",
                diff.join(", ")
            );
        }
    }
    Ok(())
}
