//! A task's distractors, resolved: how many everyday toys per trial, drawn from a pool of
//! those its instruction could not name, into which regions of the view.

use sinkbench_sim::SimAssets;

use super::{Complain, Distractors, TaskObject, MAX_DISTRACTORS};
use crate::error::{did_you_mean, TaskError};
use crate::regions::{
    instruction_names, region, regions, DEFAULT_DISTRACTOR_COUNT, EVERYDAY_DISTRACTORS, VIEW_ANY,
    VIEW_REGIONS,
};
use crate::spec::*;

/// Resolves a task's `distractors:` (or the default) into counts, a pool and regions.
pub(super) fn resolve_distractors(
    s: &TaskSpec,
    objects: &[TaskObject],
    assets: &SimAssets,
    bad: Complain<'_>,
) -> Result<Distractors, TaskError> {
    let field = "distractors";
    let named = |id: &str| {
        objects.iter().any(|o| o.id == id)
            || assets
                .catalog
                .get(id)
                .is_ok_and(|e| instruction_names(&s.instruction, id, &e.name))
    };
    let everyday = || -> Vec<String> {
        EVERYDAY_DISTRACTORS
            .iter()
            .filter(|id| !named(id))
            .map(|id| id.to_string())
            .collect()
    };
    let view = || {
        VIEW_REGIONS
            .iter()
            .map(|r| r.to_string())
            .collect::<Vec<_>>()
    };
    let check_count = |[a, b]: [u32; 2]| {
        if a > b || b > MAX_DISTRACTORS {
            Err(bad(
                field,
                field,
                format!("[{a}, {b}] is empty or above {MAX_DISTRACTORS}"),
                Some("give a count, [min, max] with min <= max, or `none`".into()),
            ))
        } else {
            Ok([a, b])
        }
    };
    let (count, pool, regions) = match &s.distractors {
        None => (DEFAULT_DISTRACTOR_COUNT, everyday(), view()),
        Some(DistractorSpec::Keyword(k)) if k == "none" => ([0, 0], Vec::new(), Vec::new()),
        Some(DistractorSpec::Keyword(k)) if k == "default" => {
            (DEFAULT_DISTRACTOR_COUNT, everyday(), view())
        }
        Some(DistractorSpec::Keyword(k)) => {
            return Err(bad(
                field,
                k,
                format!("unknown value `{k}`"),
                did_you_mean(k, ["none", "default"]).or_else(|| {
                    Some("give `none`, `default`, a count, [min, max] or a set".into())
                }),
            ))
        }
        Some(DistractorSpec::Count(n)) => (check_count([*n, *n])?, everyday(), view()),
        Some(DistractorSpec::Range(r)) => (check_count(*r)?, everyday(), view()),
        Some(DistractorSpec::Set(set)) => {
            let count = check_count(set.count.unwrap_or(DEFAULT_DISTRACTOR_COUNT))?;
            for id in &set.objects {
                let Ok(entry) = assets.catalog.get(id) else {
                    return Err(bad(
                        "distractors.objects",
                        id,
                        format!("unknown object `{id}`"),
                        did_you_mean(id, assets.catalog.iter().map(|e| e.id.as_str())),
                    ));
                };
                if named(id) {
                    return Err(bad(
                        "distractors.objects",
                        id,
                        format!(
                            "`{id}` ({}) is one of the task's own toys or could be what \"{}\" names",
                            entry.name, s.instruction
                        ),
                        Some("a distractor must not be a toy the instruction could mean".into()),
                    ));
                }
            }
            for r in &set.regions {
                if r != VIEW_ANY && region(r).is_none() {
                    return Err(bad(
                        "distractors.regions",
                        r,
                        format!("unknown region `{r}`"),
                        did_you_mean(r, regions().iter().map(|g| g.name).chain([VIEW_ANY])),
                    ));
                }
            }
            let pool = if set.objects.is_empty() {
                everyday()
            } else {
                set.objects.clone()
            };
            let regions = if set.regions.is_empty() || set.regions.iter().any(|r| r == VIEW_ANY) {
                view()
            } else {
                set.regions.clone()
            };
            (count, pool, regions)
        }
    };
    if count[1] > 0 && pool.is_empty() {
        return Err(bad(
            field,
            "instruction",
            "every everyday toy could be what the instruction names".into(),
            Some("give your own set: `distractors: { objects: [...] }`, or `none`".into()),
        ));
    }
    Ok(Distractors {
        count,
        pool,
        regions,
    })
}
