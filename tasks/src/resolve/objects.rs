//! A task's objects, resolved: catalog ids checked, start places (region, rectangle, polygon,
//! on another object) and yaw ranges, in placement order (bases before what stands on them).

use std::collections::BTreeMap;

use sinkbench_sim::SimAssets;

use super::{Complain, StartPlace, TaskObject};
use crate::error::{did_you_mean, TaskError};
use crate::regions::{region, regions};
use crate::spec::*;

/// The objects of `s`, checked, in placement order.
pub(super) fn objects(
    s: &TaskSpec,
    assets: &SimAssets,
    bad: Complain<'_>,
) -> Result<Vec<TaskObject>, TaskError> {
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
    order_by_support(objects).map_err(|cycle| {
        bad(
            "objects",
            "on:",
            format!("objects stand on each other in a cycle: {cycle}"),
            None,
        )
    })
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
