//! `eval --video`: one animated GIF per trial, `videos/TASK/trialK.gif`, at the control rate
//! (5 Hz): each frame is the policy's 256x256 view (shown at 2x) with a caption beneath: the
//! step, the subtask the state is in, and the policy's reasoning (or, without reasoning, its
//! action).

use std::path::{Path, PathBuf};

use anyhow::{anyhow, Context, Result};
use plotters::prelude::*;

use super::plots::register_font;
use crate::trial::StepRecord;

/// Side of the policy image.
const IMAGE: u32 = 256;
/// Display scale of the image.
const SCALE: u32 = 2;
/// Caption lines under the image.
const LINES: usize = 7;
/// Caption characters per line.
const WIDTH: usize = 62;
/// Caption line height in pixels.
const LINE_PX: u32 = 18;

/// The caption of one step.
pub fn caption(r: &StepRecord) -> Vec<String> {
    let mut head = format!("step {}", r.step);
    if let Some(s) = &r.subtask {
        head.push_str(&format!(" | state: {s}"));
    }
    let mut lines = vec![head];
    match (&r.reasoning, &r.text) {
        (Some(chain), _) if chain.subtask.is_some() || chain.movement.is_some() => {
            lines.push(format!(
                "SUBTASK: {}  MOVE: {}",
                chain.subtask.as_deref().unwrap_or("-"),
                chain.movement.as_deref().unwrap_or("-")
            ));
            if let Some(m) = &chain.move_reasoning {
                lines.extend(wrap(&format!("MOVE REASONING: {m}"), WIDTH));
            }
            if let Some(p) = &chain.plan {
                lines.extend(wrap(&format!("PLAN: {p}"), WIDTH));
            }
        }
        (_, Some(text)) => lines.extend(wrap(text, WIDTH)),
        _ => {}
    }
    let a = r.action;
    lines.push(format!(
        "action: xyz [{:+.3} {:+.3} {:+.3}] rpy [{:+.2} {:+.2} {:+.2}] grip {:.1}",
        a[0], a[1], a[2], a[3], a[4], a[5], a[6]
    ));
    if lines.len() > LINES {
        let last = lines.pop().expect("non-empty");
        lines.truncate(LINES - 1);
        lines.push(last);
    }
    lines
}

/// Greedy word wrap.
fn wrap(text: &str, width: usize) -> Vec<String> {
    let mut out = Vec::new();
    let mut line = String::new();
    for word in text.split_whitespace() {
        if !line.is_empty() && line.chars().count() + 1 + word.chars().count() > width {
            out.push(std::mem::take(&mut line));
        }
        if !line.is_empty() {
            line.push(' ');
        }
        line.push_str(word);
    }
    if !line.is_empty() {
        out.push(line);
    }
    out
}

/// Writes `OUT/videos/TASK/trialK.gif` from a trial's records (which must carry images).
/// Returns the path, or `None` when no step kept its image.
pub fn write_trial_gif(
    out: &Path,
    task: &str,
    trial: u32,
    records: &[StepRecord],
) -> Result<Option<PathBuf>> {
    let frames: Vec<(&Vec<u8>, Vec<String>)> = records
        .iter()
        .filter_map(|r| r.image.as_ref().map(|img| (img, caption(r))))
        .collect();
    if frames.is_empty() {
        return Ok(None);
    }
    register_font();
    let dir = out.join("videos").join(task);
    std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
    let path = dir.join(format!("trial{trial:03}.gif"));
    let (w, h) = (IMAGE * SCALE, IMAGE * SCALE + LINE_PX * LINES as u32 + 12);
    let err = |e: DrawingAreaErrorKind<_>| anyhow!("{}: {e}", path.display());
    let root = BitMapBackend::gif(&path, (w, h), 200)
        .map_err(|e| anyhow!("{}: {e}", path.display()))?
        .into_drawing_area();
    for (rgb, lines) in frames {
        if rgb.len() != (IMAGE * IMAGE * 3) as usize {
            return Err(anyhow!("a step image is not {IMAGE}x{IMAGE} RGB"));
        }
        root.fill(&WHITE).map_err(err)?;
        let scaled = upscale(rgb, IMAGE, SCALE);
        let element =
            BitMapElement::with_owned_buffer((0, 0), (IMAGE * SCALE, IMAGE * SCALE), scaled)
                .ok_or_else(|| anyhow!("image buffer size"))?;
        root.draw(&element).map_err(err)?;
        let style = TextStyle::from(("sans-serif", 14).into_font()).color(&BLACK);
        for (i, line) in lines.iter().enumerate() {
            let y = (IMAGE * SCALE + 6 + LINE_PX * i as u32) as i32;
            root.draw_text(line, &style, (8, y)).map_err(err)?;
        }
        root.present().map_err(err)?;
    }
    Ok(Some(path))
}

/// Nearest-neighbour upscale of an RGB image.
fn upscale(rgb: &[u8], side: u32, scale: u32) -> Vec<u8> {
    let out_side = (side * scale) as usize;
    let mut out = vec![0u8; out_side * out_side * 3];
    for y in 0..out_side {
        for x in 0..out_side {
            let src = ((y / scale as usize) * side as usize + x / scale as usize) * 3;
            let dst = (y * out_side + x) * 3;
            out[dst..dst + 3].copy_from_slice(&rgb[src..src + 3]);
        }
    }
    out
}
