//! From what is written to what is meant: checks a [`LoadedTask`] against the catalog, the
//! regions and the predicate set, and expands scoring templates into stages.

use std::collections::BTreeMap;
use std::path::PathBuf;

use sinkbench_sim::SimAssets;

use crate::error::{did_you_mean, TaskError};
use crate::load::{locate, LoadedTask};
use crate::regions::{
    instruction_names, region, regions, DEFAULT_DISTRACTOR_COUNT, DISTRACTOR_SETS,
    EVERYDAY_DISTRACTORS, VIEW_ANY, VIEW_REGIONS,
};
use crate::spec::*;

/// Where an object starts, resolved.
#[derive(Clone, Debug, PartialEq)]
pub enum StartPlace {
    /// Somewhere in a named region.
    Region(String),
    /// In a counter rectangle [x0, y0, x1, y1].
    Rect([f64; 4]),
    /// In a convex counter polygon (counter-clockwise corners).
    Polygon(Vec<[f64; 2]>),
    /// On top of another object of the task.
    On(String),
}

/// An object of a resolved task.
#[derive(Clone, Debug)]
pub struct TaskObject {
    /// Task-local name (the scene instance name).
    pub name: String,
    /// Catalog id.
    pub id: String,
    /// Role.
    pub role: Role,
    /// Start place.
    pub place: StartPlace,
    /// Yaw range (rad).
    pub yaw: [f64; 2],
}

/// One scoring stage, resolved.
#[derive(Clone, Debug, PartialEq)]
pub struct Stage {
    /// Name for reports.
    pub name: String,
    /// All of these must hold.
    pub all: Vec<Predicate>,
    /// Credit when reached.
    pub credit: f64,
}

/// A checked task, ready to sample and score.
#[derive(Clone, Debug)]
pub struct Task {
    /// Suite name.
    pub suite: String,
    /// Stable id.
    pub id: String,
    /// Version.
    pub version: u32,
    /// Axis.
    pub axis: Axis,
    /// Split.
    pub split: Split,
    /// Instruction.
    pub instruction: String,
    /// Paraphrases.
    pub paraphrases: Vec<String>,
    /// Objects in placement order (bases before what stands on them).
    pub objects: Vec<TaskObject>,
    /// Stages in order; the last one is success.
    pub stages: Vec<Stage>,
    /// Control steps allowed.
    pub max_steps: u32,
    /// When the last stage is judged.
    pub judge: Judge,
    /// Minimum gap between sampled objects (m).
    pub min_separation: f64,
    /// Scene variations.
    pub variation: SceneVariation,
    /// Views after the sink camera's.
    pub cameras: Vec<ExtraCamera>,
    /// Everyday toys drawn into the view per trial.
    pub distractors: Distractors,
    /// Literature results.
    pub reference: Option<Reference>,
    /// The file it came from.
    pub path: PathBuf,
}

/// Most distractors of one kind a task may ask for.
pub const MAX_DISTRACTORS: u32 = 6;

/// A task's distractors, resolved: how many per trial, from which toys, into which regions.
#[derive(Clone, Debug, PartialEq)]
pub struct Distractors {
    /// How many per trial, [min, max]; [0, 0] for none.
    pub count: [u32; 2],
    /// Catalog ids to draw from, none of which the instruction could name.
    pub pool: Vec<String>,
    /// Regions they go in.
    pub regions: Vec<String>,
}

/// Builds an Invalid error from (field, text to locate, message, hint).
type Complain<'a> = &'a dyn Fn(&str, &str, String, Option<String>) -> TaskError;

/// The scoring templates, for hints.
pub const TEMPLATES: &[&str] = &[
    "pick_and_place",
    "pick",
    "pick_or_slip",
    "place_in",
    "place_next_to",
];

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

    // Objects: catalog ids, places, yaw ranges.
    let mut objects = Vec::new();
    for (name, o) in &s.objects {
        let field = format!("objects.{name}");
        if assets.catalog.get(&o.id).is_err() {
            return Err(bad(
                &format!("{field}.id"),
                &format!("id: {}", o.id),
                format!("unknown object `{}`", o.id),
                did_you_mean(&o.id, assets.catalog.iter().map(|e| e.id.as_str())).or_else(|| {
                    Some("the objects are listed in assets/catalog/objects.yaml".into())
                }),
            ));
        }
        let (place, yaw) = match &o.at {
            Placement::Region(r) => (StartPlace::Region(r.clone()), None),
            Placement::Detailed(d) => {
                let given = [
                    d.region.is_some(),
                    d.rect.is_some(),
                    d.polygon.is_some(),
                    d.on.is_some(),
                ]
                .iter()
                .filter(|b| **b)
                .count();
                if given != 1 {
                    return Err(bad(
                        &format!("{field}.at"),
                        name,
                        format!("gives {given} of `region`, `rect`, `polygon`, `on`; exactly one is needed"),
                        None,
                    ));
                }
                let place = if let Some(poly) = &d.polygon {
                    if !convex_ccw(poly) {
                        return Err(bad(
                            &format!("{field}.at.polygon"),
                            "polygon",
                            format!(
                                "{} corners do not make a convex, counter-clockwise polygon",
                                poly.len()
                            ),
                            Some(
                                "list at least 3 corners [x, y] counter-clockwise, seen from above"
                                    .into(),
                            ),
                        ));
                    }
                    StartPlace::Polygon(poly.clone())
                } else if let Some(r) = &d.region {
                    StartPlace::Region(r.clone())
                } else if let Some(r) = d.rect {
                    if !(r[2] > r[0] && r[3] > r[1]) || r.iter().any(|v| !v.is_finite()) {
                        return Err(bad(
                            &format!("{field}.at.rect"),
                            "rect",
                            format!(
                                "[{}, {}, {}, {}] is empty: it needs x0 < x1 and y0 < y1",
                                r[0], r[1], r[2], r[3]
                            ),
                            None,
                        ));
                    }
                    StartPlace::Rect(r)
                } else {
                    StartPlace::On(d.on.clone().unwrap_or_default())
                };
                (place, d.yaw)
            }
        };
        if let StartPlace::Region(r) = &place {
            if region(r).is_none() {
                return Err(bad(
                    &format!("{field}.at"),
                    r,
                    format!("unknown region `{r}`"),
                    did_you_mean(r, regions().iter().map(|g| g.name)).or_else(|| {
                        Some(format!(
                            "regions: {}",
                            regions()
                                .iter()
                                .map(|g| g.name)
                                .collect::<Vec<_>>()
                                .join(", ")
                        ))
                    }),
                ));
            }
        }
        if let StartPlace::On(base) = &place {
            if !s.objects.contains_key(base) || base == name {
                return Err(bad(
                    &format!("{field}.at.on"),
                    &format!("on: {base}"),
                    format!("`{base}` is not another object of this task"),
                    did_you_mean(base, s.objects.keys().map(|k| k.as_str())),
                ));
            }
        }
        let yaw = match yaw {
            Some([a, b]) if a <= b && a.is_finite() && b.is_finite() => {
                [a.to_radians(), b.to_radians()]
            }
            Some([a, b]) => {
                return Err(bad(
                    &format!("{field}.at.yaw"),
                    "yaw",
                    format!("[{a}, {b}] is empty: it needs min <= max (degrees)"),
                    None,
                ))
            }
            None => [-std::f64::consts::PI, std::f64::consts::PI],
        };
        objects.push(TaskObject {
            name: name.clone(),
            id: o.id.clone(),
            role: o.role,
            place,
            yaw,
        });
    }
    let objects = order_by_support(objects).map_err(|cycle| {
        bad(
            "objects",
            "on:",
            format!("objects stand on each other in a cycle: {cycle}"),
            None,
        )
    })?;

    // Scoring.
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
    check_stages(&stages, &objects, &bad)?;

    let variation = s.scene.clone().unwrap_or_default();
    for d in &variation.distractors {
        if !DISTRACTOR_SETS.iter().any(|(n, _, _)| n == d) {
            return Err(bad(
                "scene.distractors",
                d,
                format!("unknown distractor set `{d}`"),
                did_you_mean(d, DISTRACTOR_SETS.iter().map(|(n, _, _)| *n)).or_else(|| {
                    Some(format!(
                        "sets: {}",
                        DISTRACTOR_SETS
                            .iter()
                            .map(|(n, _, _)| *n)
                            .collect::<Vec<_>>()
                            .join(", ")
                    ))
                }),
            ));
        }
    }
    for (field, files) in [
        ("scene.counter_textures", &variation.counter_textures),
        ("scene.wall_textures", &variation.wall_textures),
    ] {
        for f in files {
            if let Err(e) = sinkbench_sim::asset_path::resolve_image(&assets.dir, f) {
                return Err(bad(
                    field,
                    f,
                    e.to_string(),
                    Some("texture paths are relative to the assets folder and stay inside it, e.g. textures/gravel.png".into()),
                ));
            }
        }
    }
    if let Some([a, b]) = variation.distractor_count {
        if a > b || b > MAX_DISTRACTORS {
            return Err(bad(
                "scene.distractor_count",
                "distractor_count",
                format!("[{a}, {b}] is empty or above {MAX_DISTRACTORS}"),
                None,
            ));
        }
    }
    for (field, list) in [
        ("scene.counter_colours", &variation.counter_colours),
        ("scene.wall_colours", &variation.wall_colours),
    ] {
        if let Some(c) = list
            .iter()
            .find(|c| c.iter().any(|v| !(0.0..=1.0).contains(v)))
        {
            return Err(bad(
                field,
                field.trim_start_matches("scene."),
                format!("[{}, {}, {}] is not an sRGB colour", c[0], c[1], c[2]),
                Some("each channel is a finite number from 0 to 1".into()),
            ));
        }
    }
    for (field, range, limits) in [
        (
            "scene.light_intensity",
            variation.light_intensity,
            [0.0, 4.0],
        ),
        (
            "scene.light_azimuth",
            variation.light_azimuth,
            [-360.0, 360.0],
        ),
    ] {
        if let Some([a, b]) = range {
            let inside = |v: f64| (limits[0]..=limits[1]).contains(&v);
            if !(a <= b && inside(a) && inside(b)) {
                return Err(bad(
                    field,
                    field.trim_start_matches("scene."),
                    format!("[{a}, {b}] is empty or leaves {}..{}", limits[0], limits[1]),
                    Some("give [min, max] with min <= max, finite numbers".into()),
                ));
            }
        }
    }
    if let Some(j) = variation.camera_jitter {
        if !((0.0..=0.02).contains(&j.position) && (0.0..=5.0).contains(&j.rotation)) {
            return Err(bad(
                "scene.camera_jitter",
                "camera_jitter",
                format!(
                    "position {} m, rotation {} degrees: allowed up to 0.02 m and 5 degrees",
                    j.position, j.rotation
                ),
                Some("real set-ups drift a few millimetres and a degree or two".into()),
            ));
        }
    }
    let distractors = resolve_distractors(s, &objects, assets, &bad)?;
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

/// Resolves a task's `distractors:` (or the default) into counts, a pool and regions.
fn resolve_distractors(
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

/// Orders objects so that each comes after the one it stands on; Err names a cycle.
fn order_by_support(objects: Vec<TaskObject>) -> Result<Vec<TaskObject>, String> {
    let mut placed: BTreeMap<String, ()> = BTreeMap::new();
    let mut rest = objects;
    let mut out = Vec::new();
    while !rest.is_empty() {
        let before = rest.len();
        let (ready, wait): (Vec<_>, Vec<_>) = rest.into_iter().partition(|o| match &o.place {
            StartPlace::On(base) => placed.contains_key(base),
            _ => true,
        });
        for o in ready {
            placed.insert(o.name.clone(), ());
            out.push(o);
        }
        rest = wait;
        if rest.len() == before {
            return Err(rest
                .iter()
                .map(|o| o.name.as_str())
                .collect::<Vec<_>>()
                .join(", "));
        }
    }
    Ok(out)
}

/// Whether corners form a convex polygon in counter-clockwise order with non-zero area.
fn convex_ccw(p: &[[f64; 2]]) -> bool {
    let n = p.len();
    n >= 3
        && p.iter().flatten().all(|v| v.is_finite())
        && (0..n).all(|i| {
            let (a, b, c) = (p[i], p[(i + 1) % n], p[(i + 2) % n]);
            (b[0] - a[0]) * (c[1] - b[1]) - (b[1] - a[1]) * (c[0] - b[0]) > 0.0
        })
}
