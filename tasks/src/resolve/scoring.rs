//! A task's scoring, resolved: a template (`pick_and_place`, `place_in`, ...) expanded into
//! stages of predicates over the task's objects, or the stages written out, checked either way
//! (predicates name objects of the task, credit rises to 1 at success).

use super::{Complain, Stage, TaskObject};
use crate::error::{did_you_mean, TaskError};
use crate::spec::*;

/// The scoring templates, for hints.
pub const TEMPLATES: &[&str] = &[
    "pick_and_place",
    "pick",
    "pick_or_slip",
    "place_in",
    "place_next_to",
];

/// The stages of `s` over its resolved `objects`, checked.
pub(super) fn stages(
    s: &TaskSpec,
    objects: &[TaskObject],
    bad: Complain<'_>,
) -> Result<Vec<Stage>, TaskError> {
    let role_of = |r: Role| {
        objects
            .iter()
            .filter(move |o| o.role == r)
            .map(|o| o.name.clone())
    };
    let stages = match &s.scoring {
        ScoringSpec::Template(name) => {
            let source = role_of(Role::Source).next();
            let target = role_of(Role::Target).next();
            let reference = role_of(Role::Reference).next();
            let need = |what: &str, v: &Option<String>| -> Result<String, TaskError> {
                v.clone().ok_or_else(|| {
                    bad(
                        "scoring",
                        name,
                        format!("template `{name}` needs an object with role `{what}`"),
                        None,
                    )
                })
            };
            let picked = |src: &str, h: f64, credit: f64| Stage {
                name: "picked".into(),
                all: vec![Predicate::Lifted {
                    object: src.into(),
                    height: h,
                }],
                credit,
            };
            let placed = |p: Predicate| Stage {
                name: "placed".into(),
                all: vec![p],
                credit: 1.0,
            };
            match name.as_str() {
                "pick_and_place" => {
                    let (src, tgt) = (need("source", &source)?, need("target", &target)?);
                    vec![
                        picked(&src, 0.03, 0.5),
                        placed(Predicate::On {
                            object: src,
                            target: tgt,
                        }),
                    ]
                }
                "place_in" => {
                    let src = need("source", &source)?;
                    let container = target.unwrap_or_else(|| "sink".into());
                    vec![
                        picked(&src, 0.03, 0.5),
                        placed(Predicate::In {
                            object: src,
                            container,
                        }),
                    ]
                }
                "place_next_to" => {
                    let (src, r) = (need("source", &source)?, need("reference", &reference)?);
                    vec![
                        picked(&src, 0.03, 0.5),
                        placed(Predicate::NextTo {
                            object: src,
                            reference: r,
                            max_dist: 0.05,
                        }),
                    ]
                }
                "pick" => {
                    let src = need("source", &source)?;
                    vec![Stage {
                        name: "held".into(),
                        all: vec![Predicate::Lifted {
                            object: src,
                            height: 0.05,
                        }],
                        credit: 1.0,
                    }]
                }
                "pick_or_slip" => {
                    let src = need("source", &source)?;
                    vec![
                        picked(&src, 0.02, 0.5),
                        Stage {
                            name: "held".into(),
                            all: vec![Predicate::Lifted {
                                object: src,
                                height: 0.05,
                            }],
                            credit: 1.0,
                        },
                    ]
                }
                other => {
                    return Err(bad(
                        "scoring",
                        other,
                        format!("unknown scoring template `{other}`"),
                        did_you_mean(other, TEMPLATES.iter().copied())
                            .or_else(|| Some(format!("templates: {}", TEMPLATES.join(", ")))),
                    ))
                }
            }
        }
        ScoringSpec::Stages(st) => st
            .stages
            .iter()
            .map(|g| Stage {
                name: g.name.clone(),
                all: g.all(),
                credit: g.credit,
            })
            .collect(),
    };
    check_stages(&stages, objects, bad)?;
    Ok(stages)
}

impl StageSpec {
    /// The predicates of this stage (`when` and `all` together).
    pub fn all(&self) -> Vec<Predicate> {
        self.when
            .iter()
            .cloned()
            .chain(self.all.iter().cloned())
            .collect()
    }
}

fn check_stages(
    stages: &[Stage],
    objects: &[TaskObject],
    bad: Complain<'_>,
) -> Result<(), TaskError> {
    if stages.is_empty() {
        return Err(bad("scoring.stages", "stages", "no stages".into(), None));
    }
    let names: Vec<&str> = objects.iter().map(|o| o.name.as_str()).collect();
    let mut last = 0.0;
    for (i, st) in stages.iter().enumerate() {
        let field = format!("scoring.stages[{i}]");
        if st.all.is_empty() {
            return Err(bad(
                &field,
                &st.name,
                format!("stage `{}` has no predicate", st.name),
                Some("give `when:` or `all:`".into()),
            ));
        }
        if !(st.credit > last && st.credit <= 1.0) {
            return Err(bad(
                &format!("{field}.credit"),
                &st.name,
                format!(
                    "credit {} must be above the previous stage's ({last}) and at most 1",
                    st.credit
                ),
                None,
            ));
        }
        last = st.credit;
        for p in &st.all {
            let (what, v, lim) = match p {
                Predicate::Lifted { height, .. } => ("height", *height, 0.5),
                Predicate::NextTo { max_dist, .. } => ("max_dist", *max_dist, 0.5),
                _ => ("", 0.1, 1.0),
            };
            if !(v > 0.0 && v <= lim) {
                return Err(bad(
                    &format!("{field}.{what}"),
                    &format!("{what}:"),
                    format!("{v} m is outside 0..{lim} m"),
                    Some("give a finite distance in metres".into()),
                ));
            }
            for (obj, allow_sink) in p.objects() {
                if !(names.contains(&obj) || (allow_sink && obj == "sink")) {
                    return Err(bad(
                        &field,
                        obj,
                        format!("predicate names `{obj}`, which is not an object of this task"),
                        did_you_mean(obj, names.iter().copied()),
                    ));
                }
            }
        }
    }
    if (last - 1.0).abs() > 1e-9 {
        return Err(bad(
            "scoring.stages",
            "credit",
            format!("the last stage gives {last}; success must give 1"),
            None,
        ));
    }
    Ok(())
}

impl Predicate {
    /// The objects a predicate names, each with whether `sink` is allowed there.
    pub fn objects(&self) -> Vec<(&str, bool)> {
        match self {
            Predicate::Grasped { object }
            | Predicate::Lifted { object, .. }
            | Predicate::Upright { object }
            | Predicate::Moved { object }
            | Predicate::Untouched { object } => vec![(object, false)],
            Predicate::On { object, target } => vec![(object, false), (target, false)],
            Predicate::In { object, container } => vec![(object, false), (container, true)],
            Predicate::NextTo {
                object, reference, ..
            } => vec![(object, false), (reference, false)],
        }
    }
}
