//! The loss curves of a run: `train/loss.csv`, a row per step (validation columns filled every
//! `--eval-every` steps), and `train/loss.png`, drawn from the CSV.

use std::path::Path;

use anyhow::{anyhow, Context, Result};
use plotters::prelude::*;

use crate::results::plots::register_font;

/// One row of loss.csv.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct LossRow {
    /// The step (1-based: the row after `step` updates).
    pub step: usize,
    /// Learning rate used.
    pub lr: f64,
    /// Training loss of the step's batch (mean over its supervised tokens).
    pub loss: f64,
    /// Gradients' global norm before clipping.
    pub grad_norm: f64,
    /// Training samples per second over the step.
    pub samples_per_s: f64,
    /// Validation loss on held-out robot episodes, all supervised tokens.
    pub val_loss: Option<f64>,
    /// The same on the seven action tokens only.
    pub val_action_loss: Option<f64>,
    /// Validation loss on held-out human episodes, when the recipe has them.
    pub val_human_loss: Option<f64>,
}

/// Reads loss.csv, keeping the rows up to `through` (a resumed run drops the rest).
pub fn read(path: &Path, through: usize) -> Result<Vec<LossRow>> {
    if !path.exists() {
        return Ok(Vec::new());
    }
    let mut r =
        csv::Reader::from_path(path).with_context(|| format!("reading {}", path.display()))?;
    let mut rows = Vec::new();
    for row in r.deserialize() {
        let row: LossRow = row.with_context(|| format!("reading {}", path.display()))?;
        if row.step <= through {
            rows.push(row);
        }
    }
    Ok(rows)
}

/// Writes loss.csv whole.
pub fn write(path: &Path, rows: &[LossRow]) -> Result<()> {
    let tmp = path.with_extension("csv.tmp");
    let mut w = csv::Writer::from_path(&tmp)?;
    for r in rows {
        w.serialize(r)?;
    }
    w.flush()?;
    drop(w);
    std::fs::rename(&tmp, path)?;
    Ok(())
}

/// Draws loss.png: training loss (a moving mean over 20 steps), validation losses.
pub fn plot(path: &Path, rows: &[LossRow], title: &str) -> Result<()> {
    if rows.is_empty() {
        return Ok(());
    }
    register_font();
    let err = |e: &dyn std::fmt::Display| anyhow!("drawing {}: {e}", path.display());
    let root = BitMapBackend::new(path, (800, 480)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(&e))?;
    let smooth: Vec<(f64, f64)> = rows
        .iter()
        .enumerate()
        .map(|(i, r)| {
            let lo = i.saturating_sub(19);
            let w = &rows[lo..=i];
            (
                r.step as f64,
                w.iter().map(|r| r.loss).sum::<f64>() / w.len() as f64,
            )
        })
        .collect();
    type Pick = fn(&LossRow) -> Option<f64>;
    let series: [(&str, Pick, RGBColor); 3] = [
        ("validation (robot)", |r| r.val_loss, RGBColor(230, 159, 0)),
        (
            "validation, action tokens",
            |r| r.val_action_loss,
            RGBColor(0, 158, 115),
        ),
        (
            "validation (human)",
            |r| r.val_human_loss,
            RGBColor(204, 121, 167),
        ),
    ];
    let all = smooth.iter().map(|p| p.1).chain(
        rows.iter()
            .flat_map(|r| series.iter().filter_map(move |s| (s.1)(r))),
    );
    let top = all.fold(0.0f64, f64::max).max(1e-3) * 1.05;
    let last = rows.last().map_or(1, |r| r.step).max(2) as f64;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 20))
        .margin(12)
        .x_label_area_size(36)
        .y_label_area_size(52)
        .build_cartesian_2d(0.0..last, 0.0..top)
        .map_err(|e| err(&e))?;
    chart
        .configure_mesh()
        .x_desc("step")
        .y_desc("cross-entropy (nats/token)")
        .draw()
        .map_err(|e| err(&e))?;
    let blue = RGBColor(0, 114, 178);
    chart
        .draw_series(LineSeries::new(smooth, blue.stroke_width(2)))
        .map_err(|e| err(&e))?
        .label("training (mean of 20 steps)")
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], blue));
    for (name, pick, color) in series {
        let pts: Vec<(f64, f64)> = rows
            .iter()
            .filter_map(|r| pick(r).map(|v| (r.step as f64, v)))
            .collect();
        if pts.is_empty() {
            continue;
        }
        chart
            .draw_series(LineSeries::new(pts, color.stroke_width(2)))
            .map_err(|e| err(&e))?
            .label(name)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], color));
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()
        .map_err(|e| err(&e))?;
    root.present().map_err(|e| err(&e))?;
    Ok(())
}
