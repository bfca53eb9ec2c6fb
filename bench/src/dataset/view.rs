//! Looking at a dataset: a contact sheet of episodes (one row each, frames across, the labelled
//! gripper pixel marked) and an animated GIF of one episode with its labels as captions.

use std::path::Path;

use anyhow::{anyhow, Result};
use image::{Rgb, RgbImage};
use plotters::prelude::*;

use super::read::Dataset;
use super::{FrameRow, FPS, IMAGE_SIDE};
use crate::results::plots::register_font;

fn decode(f: &FrameRow) -> Result<RgbImage> {
    Ok(image::load_from_memory_with_format(&f.image_png, image::ImageFormat::Png)?.to_rgb8())
}

/// Marks the labelled gripper pixel with a small yellow cross.
fn mark(img: &mut RgbImage, px: [i32; 2]) {
    let [u, v] = px;
    if u < 0 || v < 0 {
        return;
    }
    for d in -4i32..=4 {
        for (x, y) in [(u + d, v), (u, v + d)] {
            if (0..IMAGE_SIDE as i32).contains(&x) && (0..IMAGE_SIDE as i32).contains(&y) {
                img.put_pixel(x as u32, y as u32, Rgb([255, 230, 0]));
            }
        }
    }
}

/// A contact sheet: the given episodes as rows of `frames` evenly spaced frames, each at
/// `tile` pixels, with the labelled gripper pixel marked.
pub fn sheet(ds: &Dataset, episodes: &[usize], frames: u32, tile: u32) -> Result<RgbImage> {
    let frames = frames.max(1);
    let mut out = RgbImage::new(tile * frames, tile * episodes.len() as u32);
    for (row, &e) in episodes.iter().enumerate() {
        let ep = ds.episode(e)?;
        let n = ep.frames.len();
        for col in 0..frames as usize {
            let k = if frames == 1 {
                0
            } else {
                col * (n - 1) / (frames as usize - 1)
            };
            let f = &ep.frames[k];
            let mut img = decode(f)?;
            mark(&mut img, f.gripper_px);
            let img =
                image::imageops::resize(&img, tile, tile, image::imageops::FilterType::Triangle);
            image::imageops::replace(
                &mut out,
                &img,
                (col as u32 * tile) as i64,
                (row as u32 * tile) as i64,
            );
        }
    }
    Ok(out)
}

/// Writes episode `index` as an animated GIF at the control rate, captioned with its
/// SUBTASK, MOVE and gripper pixel.
pub fn write_gif(ds: &Dataset, index: usize, path: &Path) -> Result<()> {
    let ep = ds.episode(index)?;
    register_font();
    let lines = 3u32;
    let (w, h) = (IMAGE_SIDE, IMAGE_SIDE + 16 * lines + 6);
    let err = |e: DrawingAreaErrorKind<_>| anyhow!("{}: {e}", path.display());
    let root = BitMapBackend::gif(path, (w, h), 1000 / FPS)
        .map_err(|e| anyhow!("{}: {e}", path.display()))?
        .into_drawing_area();
    for (k, f) in ep.frames.iter().enumerate() {
        root.fill(&WHITE).map_err(err)?;
        let mut img = decode(f)?;
        mark(&mut img, f.gripper_px);
        let element =
            BitMapElement::with_owned_buffer((0, 0), (IMAGE_SIDE, IMAGE_SIDE), img.into_raw())
                .ok_or_else(|| anyhow!("image buffer size"))?;
        root.draw(&element).map_err(err)?;
        let style = TextStyle::from(("sans-serif", 12).into_font()).color(&BLACK);
        let text = [
            format!("{} | frame {k}", ds.kind.robot_type()),
            format!("SUBTASK: {}", f.subtask),
            format!("MOVE: {}  GRIPPER: {:?}", f.movement, f.gripper_px),
        ];
        for (i, line) in text.iter().enumerate() {
            root.draw_text(line, &style, (4, (IMAGE_SIDE + 3 + 16 * i as u32) as i32))
                .map_err(err)?;
        }
        root.present().map_err(err)?;
    }
    Ok(())
}
