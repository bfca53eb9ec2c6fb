//! From what is written to what is meant: checks a [`LoadedTask`] against the catalog, the
//! regions and the predicate set, and expands scoring templates into stages.
//!
//! Where it sits in the data flow: the loader ([`crate::load`]) gives each task's spec and
//! text; [`resolve`] checks the header here, then the objects (`objects.rs`), the scoring
//! (`scoring.rs`), the scene variation (`scene.rs`) and the distractors (`distractors.rs`),
//! each failing with the field, the line and a hint; the [`Task`] (`task.rs`) it returns is
//! what the sampler and the scorer read.

use sinkbench_sim::SimAssets;

use crate::error::TaskError;
use crate::load::{locate, LoadedTask};

mod distractors;
mod objects;
mod scene;
mod scoring;
mod task;

pub use scoring::TEMPLATES;
pub use task::{Distractors, Stage, StartPlace, Task, TaskObject, MAX_DISTRACTORS};

/// Builds an Invalid error from (field, text to locate, message, hint).
type Complain<'a> = &'a dyn Fn(&str, &str, String, Option<String>) -> TaskError;

/// Checks and resolves one loaded task.
pub fn resolve(t: &LoadedTask, assets: &SimAssets) -> Result<Task, TaskError> {
    let s = &t.spec;
    let bad =
        |field: &str, needle: &str, message: String, hint: Option<String>| TaskError::Invalid {
            at: locate(&t.text, &t.path, &[&format!("id: {}", s.id)], needle),
            task: s.id.clone(),
            field: field.to_string(),
            message,
            hint,
        };
    let axis = s.axis.ok_or_else(|| {
        bad("axis", &s.id, "no axis given".into(), Some("add `axis: compositional | new_object | new_scene` to the task or the file's defaults".into()))
    })?;
    let split = s.split.ok_or_else(|| {
        bad(
            "split",
            &s.id,
            "no split given".into(),
            Some("add `split: seen_in_human_data | unseen`".into()),
        )
    })?;
    if s.instruction.trim().is_empty() {
        return Err(bad("instruction", "instruction", "is empty".into(), None));
    }
    let max_steps = s.max_steps.unwrap_or(60);
    if max_steps == 0 {
        return Err(bad(
            "max_steps",
            "max_steps",
            "must be at least 1".into(),
            Some("Bridge uses 60 for table tasks, 120 for sink tasks".into()),
        ));
    }
    let min_separation = s.min_separation.unwrap_or(0.02);
    if !(0.0..=0.2).contains(&min_separation) {
        return Err(bad(
            "min_separation",
            "min_separation",
            format!("{min_separation} m is outside 0..0.2 m"),
            None,
        ));
    }
    if s.objects.is_empty() {
        return Err(bad(
            "objects",
            "objects",
            "the task has no objects".into(),
            None,
        ));
    }
    let objects = objects::objects(s, assets, &bad)?;
    let stages = scoring::stages(s, &objects, &bad)?;
    let variation = scene::variation(s, assets, &bad)?;
    let distractors = distractors::resolve_distractors(s, &objects, assets, &bad)?;
    if let Some(r) = &s.reference {
        if let Some((who, v)) = r
            .scores
            .iter()
            .find(|(_, v)| !(v.is_finite() && **v >= 0.0 && **v <= r.trials as f64))
        {
            return Err(bad(
                &format!("reference.scores.{who}"),
                who,
                format!("{v} is not a score out of {} trials", r.trials),
                None,
            ));
        }
    }

    Ok(Task {
        suite: t.suite.clone(),
        id: s.id.clone(),
        version: s.version,
        axis,
        split,
        instruction: s.instruction.clone(),
        paraphrases: s.paraphrases.clone(),
        objects,
        stages,
        max_steps,
        judge: s.judge.unwrap_or_default(),
        min_separation,
        variation,
        cameras: s.cameras.clone().unwrap_or_default(),
        distractors,
        reference: s.reference.clone(),
        path: t.path.clone(),
    })
}
