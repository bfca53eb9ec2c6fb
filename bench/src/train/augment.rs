//! Training-time augmentation that keeps the chain true to the image: a random translation of
//! a frame's model-input image, with the chain's pixel coordinates (VISIBLE OBJECTS boxes and
//! GRIPPER POSITION points, in the 256x256 policy image) moved by the same amount.
//!
//! Where it sits: [`super::run`] draws a batch's frames, and with `--shift-px N` each one is
//! shifted by (dx, dy), each uniform in `-N..=N` model-input pixels, before
//! [`super::batch::forward`]. A frame's 40-odd layouts per task are few for a model learning
//! where things are from pixels; a model that sees the same scene at other offsets, with the
//! coordinates it must write moved to match, can no longer answer from the layout alone. The
//! action is left as it is: a few pixels of camera offset do not change the arm's motion, as
//! OpenVLA's own random crops assume. Validation frames are never shifted.
//!
//! The shift is drawn from a stream seeded by (seed, step) alone, so a resumed run shifts as an
//! unbroken one would. Pixels shifted in from outside the image repeat its edge.

use anyhow::{bail, Result};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use sinkbench_policies::ecot::{format_chain, parse_chain};

pub use sinkbench_policies::ecot::CHAIN_SIDE;

/// A translation in model-input pixels: content moves right by `dx`, down by `dy`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct Shift {
    /// Pixels right.
    pub dx: i32,
    /// Pixels down.
    pub dy: i32,
}

impl Shift {
    /// Whether it moves nothing.
    pub fn is_zero(self) -> bool {
        self.dx == 0 && self.dy == 0
    }

    /// The same translation in the chain's 256-pixel image, for a model input of `side`.
    pub fn in_chain(self, side: usize) -> Shift {
        let scale = |d: i32| (f64::from(d) * f64::from(CHAIN_SIDE) / side as f64).round() as i32;
        Shift {
            dx: scale(self.dx),
            dy: scale(self.dy),
        }
    }
}

/// `n` shifts, each coordinate uniform in `-max..=max`, for the frames of step `step`.
pub fn draw_shifts(seed: u64, step: usize, n: usize, max: usize) -> Vec<Shift> {
    if max == 0 {
        return vec![Shift::default(); n];
    }
    let mut rng = ChaCha8Rng::seed_from_u64(
        seed ^ 0x5348_4946_5400_0000 ^ (step as u64).wrapping_mul(0xD1B5_4A32_D192_ED03),
    );
    let m = max as i32;
    (0..n)
        .map(|_| Shift {
            dx: rng.random_range(-m..=m),
            dy: rng.random_range(-m..=m),
        })
        .collect()
}

/// `rgb` (`side` x `side`, RGB bytes) translated by `s`, edges repeated.
pub fn shift_image(rgb: &[u8], side: usize, s: Shift) -> Result<Vec<u8>> {
    if rgb.len() != side * side * 3 {
        bail!("an image of {} bytes is not {side}x{side} RGB", rgb.len());
    }
    let last = side as i32 - 1;
    let mut out = Vec::with_capacity(rgb.len());
    for y in 0..side as i32 {
        let sy = (y - s.dy).clamp(0, last) as usize;
        for x in 0..side as i32 {
            let sx = (x - s.dx).clamp(0, last) as usize;
            let at = (sy * side + sx) * 3;
            out.extend_from_slice(&rgb[at..at + 3]);
        }
    }
    Ok(out)
}

/// `chain` (ECoT's training format, `TASK: ...`) with every box and gripper point moved by `s`
/// (in the chain's 256-pixel image), clamped to the image. The chain must be one that
/// [`format_chain`] writes, so that nothing but the coordinates changes.
pub fn shift_chain(chain: &str, s: Shift) -> Result<String> {
    let mut r = parse_chain(chain).reasoning;
    if format_chain(&r) != chain {
        bail!("a chain not in the training format cannot be shifted: {chain:?}");
    }
    if s.is_zero() {
        return Ok(chain.to_string());
    }
    let max = CHAIN_SIDE - 1;
    let x = |v: i32| (v + s.dx).clamp(0, max);
    let y = |v: i32| (v + s.dy).clamp(0, max);
    if let Some(boxes) = r.visible_objects.as_mut() {
        for b in boxes {
            let [x0, y0, x1, y1] = b.bbox;
            b.bbox = [x(x0), y(y0), x(x1), y(y1)];
        }
    }
    if let Some(points) = r.gripper.as_mut() {
        for p in points {
            *p = [x(p[0]), y(p[1])];
        }
    }
    Ok(format_chain(&r))
}
