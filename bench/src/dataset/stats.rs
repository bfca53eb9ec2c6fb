//! Per-episode feature statistics, as LeRobot v2.1's `meta/episodes_stats.jsonl` holds them:
//! min, max, mean, std and count per dimension; images per channel in 0..1, shaped (3, 1, 1).

use anyhow::Result;
use serde_json::{json, Value};

use super::{DatasetKind, Episode, FPS, IMAGE_KEY};

/// Statistics of columns of `dim` numbers each.
fn numeric(rows: &[Vec<f64>]) -> Value {
    let dim = rows.first().map_or(0, |r| r.len());
    let n = rows.len() as f64;
    let mut out = [
        vec![f64::INFINITY; dim],
        vec![f64::NEG_INFINITY; dim],
        vec![0.0; dim],
        vec![0.0; dim],
    ];
    for r in rows {
        for (i, v) in r.iter().enumerate() {
            out[0][i] = out[0][i].min(*v);
            out[1][i] = out[1][i].max(*v);
            out[2][i] += v / n;
        }
    }
    for r in rows {
        for (i, v) in r.iter().enumerate() {
            out[3][i] += (v - out[2][i]).powi(2) / n;
        }
    }
    let std: Vec<f64> = out[3].iter().map(|v| v.sqrt()).collect();
    json!({"min": out[0], "max": out[1], "mean": out[2], "std": std, "count": [rows.len()]})
}

/// Per-channel statistics of the episode's images, from every 4th pixel of every frame.
fn images(ep: &Episode) -> Result<Value> {
    let mut rows = Vec::new();
    for f in &ep.frames {
        let img =
            image::load_from_memory_with_format(&f.image_png, image::ImageFormat::Png)?.to_rgb8();
        for p in img.pixels().step_by(4) {
            rows.push(p.0.iter().map(|c| *c as f64 / 255.0).collect::<Vec<_>>());
        }
    }
    let s = numeric(&rows);
    let shape = |v: &Value| -> Value {
        json!(v
            .as_array()
            .map(|a| a.iter().map(|x| json!([[x]])).collect::<Vec<_>>())
            .unwrap_or_default())
    };
    Ok(json!({
        "min": shape(&s["min"]), "max": shape(&s["max"]), "mean": shape(&s["mean"]),
        "std": shape(&s["std"]), "count": [ep.frames.len()],
    }))
}

/// The `episodes_stats.jsonl` line of an episode with its dataset indices.
pub fn episode_stats(
    kind: DatasetKind,
    ep: &Episode,
    episode_index: usize,
    task_index: usize,
    first_index: usize,
) -> Result<Value> {
    let n = ep.frames.len();
    let col = |f: &dyn Fn(usize) -> f64| numeric(&(0..n).map(|k| vec![f(k)]).collect::<Vec<_>>());
    let mut stats = serde_json::Map::new();
    stats.insert(IMAGE_KEY.into(), images(ep)?);
    let state: Vec<Vec<f64>> = ep
        .frames
        .iter()
        .map(|f| f.state.iter().map(|v| *v as f64).collect())
        .collect();
    stats.insert("observation.state".into(), numeric(&state));
    if kind.has_action() {
        let action: Vec<Vec<f64>> = ep
            .frames
            .iter()
            .map(|f| {
                f.action
                    .unwrap_or_default()
                    .iter()
                    .map(|v| *v as f64)
                    .collect()
            })
            .collect();
        stats.insert("action".into(), numeric(&action));
    }
    stats.insert("timestamp".into(), col(&|k| k as f64 / FPS as f64));
    stats.insert("frame_index".into(), col(&|k| k as f64));
    stats.insert("episode_index".into(), col(&|_| episode_index as f64));
    stats.insert("index".into(), col(&|k| (first_index + k) as f64));
    stats.insert("task_index".into(), col(&|_| task_index as f64));
    Ok(json!({"episode_index": episode_index, "stats": stats}))
}
