//! A task's scene variations, checked: distractor sets, textures (inside the assets folder),
//! colours, light and camera jitter ranges.

use sinkbench_sim::SimAssets;

use super::{Complain, MAX_DISTRACTORS};
use crate::error::{did_you_mean, TaskError};
use crate::regions::DISTRACTOR_SETS;
use crate::spec::*;

/// The scene variation of `s` (its default when it gives none), checked.
pub(super) fn variation(
    s: &TaskSpec,
    assets: &SimAssets,
    bad: Complain<'_>,
) -> Result<SceneVariation, TaskError> {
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
    Ok(variation)
}
