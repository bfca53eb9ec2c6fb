//! The figures of a run (or several side by side): per-axis bar charts of the mean score with
//! its 95% interval as error bars, one bar per run, like the RAD paper's figures; written as
//! PNG and SVG (plotters) next to summary.md, from the same cells the tables show.

use std::path::{Path, PathBuf};
use std::sync::Once;

use anyhow::{anyhow, Result};
use plotters::coord::Shift;
use plotters::prelude::*;

use super::rows::TrialRow;
use super::summary::{cells, Cell};

/// DejaVu Sans (assets/fonts), so PNG text needs no system font.
static FONT: &[u8] = include_bytes!("../../../assets/fonts/DejaVuSans.ttf");

/// Registers the font as plotters' `sans-serif`, once per process.
pub(crate) fn register_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        plotters::style::register_font("sans-serif", FontStyle::Normal, FONT)
            .unwrap_or_else(|_| panic!("assets/fonts/DejaVuSans.ttf is a valid font"));
    });
}

/// Bar colours, one per run (colour-blind-safe Okabe-Ito order, grey for its black, which
/// the error bars use).
const PALETTE: [RGBColor; 8] = [
    RGBColor(0, 114, 178),
    RGBColor(230, 159, 0),
    RGBColor(0, 158, 115),
    RGBColor(204, 121, 167),
    RGBColor(86, 180, 233),
    RGBColor(213, 94, 0),
    RGBColor(240, 228, 66),
    RGBColor(153, 153, 153),
];

/// The score axis's top: room above the highest interval for the legend, in tenths, from 0.3
/// (scores near 0 stay readable) to 1.2 (a full score and the legend).
fn y_top(b: &Bars) -> f64 {
    let hi = b
        .cells
        .iter()
        .flatten()
        .flatten()
        .map(|c| c.hi)
        .fold(0.0, f64::max);
    ((hi * 2.0 * 10.0).ceil() / 10.0).clamp(0.3, 1.2)
}

/// What a bar chart shows: groups (axes, then "all") by runs.
#[derive(Debug)]
struct Bars {
    groups: Vec<String>,
    runs: Vec<String>,
    /// `cells[group][run]`.
    cells: Vec<Vec<Option<Cell>>>,
}

fn bars(runs: &[(String, Vec<TrialRow>)]) -> Bars {
    let all = cells(runs);
    let mut groups: Vec<String> = Vec::new();
    for c in all.iter().filter(|c| c.level == "axis") {
        if !groups.contains(&c.axis) {
            groups.push(c.axis.clone());
        }
    }
    groups.push("all".into());
    // A run with no aggregate (a scaled model scored on one task) has no bar to draw.
    let names: Vec<String> = runs
        .iter()
        .map(|(n, _)| n.clone())
        .filter(|n| {
            all.iter()
                .any(|c| &c.run == n && c.level != "task" && c.n > 0)
        })
        .collect();
    let cells = groups
        .iter()
        .map(|g| {
            names
                .iter()
                .map(|run| {
                    all.iter()
                        .find(|c| {
                            &c.run == run
                                && c.n > 0
                                && if g == "all" {
                                    c.level == "all"
                                } else {
                                    c.level == "axis" && &c.axis == g
                                }
                        })
                        .cloned()
                })
                .collect()
        })
        .collect();
    Bars {
        groups,
        runs: names,
        cells,
    }
}

fn draw<DB: DrawingBackend>(root: DrawingArea<DB, Shift>, b: &Bars, title: &str) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow!("plot: {e}");
    root.fill(&WHITE).map_err(err)?;
    let n = b.groups.len() as f64;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 22))
        .margin(12)
        .x_label_area_size(36)
        .y_label_area_size(52)
        .build_cartesian_2d(0.5f64..n + 0.5, 0f64..y_top(b))
        .map_err(err)?;
    let groups = b.groups.clone();
    chart
        .configure_mesh()
        .disable_x_mesh()
        .x_labels(b.groups.len())
        .x_label_formatter(&|x| {
            let i = x.round();
            if (x - i).abs() < 1e-6 && i >= 1.0 && (i as usize) <= groups.len() {
                groups[i as usize - 1].replace('_', " ")
            } else {
                String::new()
            }
        })
        .y_desc("mean score (95% interval)")
        .label_style(("sans-serif", 15))
        .draw()
        .map_err(err)?;
    let k = b.runs.len().max(1) as f64;
    let width = 0.8 / k;
    for (j, run) in b.runs.iter().enumerate() {
        let colour = PALETTE[j % PALETTE.len()];
        let left = |i: usize| i as f64 + 1.0 - 0.4 + j as f64 * width;
        let present: Vec<(usize, &Cell)> = b
            .cells
            .iter()
            .enumerate()
            .filter_map(|(i, row)| row[j].as_ref().map(|c| (i, c)))
            .collect();
        chart
            .draw_series(present.iter().map(|(i, c)| {
                Rectangle::new(
                    [(left(*i) + 0.01, 0.0), (left(*i) + width - 0.01, c.mean)],
                    colour.filled(),
                )
            }))
            .map_err(err)?
            .label(run.as_str())
            .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 12, y + 5)], colour.filled()));
        chart
            .draw_series(present.iter().map(|(i, c)| {
                let x = left(*i) + width / 2.0;
                ErrorBar::new_vertical(x, c.lo, c.mean, c.hi, BLACK.stroke_width(2), 8)
            }))
            .map_err(err)?;
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 14))
        .position(SeriesLabelPosition::UpperRight)
        .draw()
        .map_err(err)?;
    root.present().map_err(err)?;
    Ok(())
}

/// Writes `DIR/STEM.png` and `DIR/STEM.svg`: the per-axis bars of `runs`. Returns their paths.
pub fn write_axis_plots(
    dir: &Path,
    stem: &str,
    runs: &[(String, Vec<TrialRow>)],
) -> Result<Vec<PathBuf>> {
    register_font();
    let b = bars(runs);
    let title = "Mean score by generalization axis";
    let (w, h) = (200 + 180 * b.groups.len() as u32, 420);
    let png = dir.join(format!("{stem}.png"));
    let svg = dir.join(format!("{stem}.svg"));
    draw(
        BitMapBackend::new(&png, (w, h)).into_drawing_area(),
        &b,
        title,
    )?;
    draw(SVGBackend::new(&svg, (w, h)).into_drawing_area(), &b, title)?;
    Ok(vec![png, svg])
}
