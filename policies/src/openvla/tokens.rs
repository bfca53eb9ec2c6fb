//! Action tokens (openvla `prismatic/vla/action_tokenizer.py`) and un-normalization
//! (`modeling_prismatic.py: predict_action`).
//!
//! Encoding: clip to [-1, 1], `digitize` against 256 uniform bin edges over [-1, 1] (1..=256),
//! token id = vocab_size - digitized. Decoding: index = clip(vocab_size - id - 1, 0, 254), value =
//! the centre of that bin. Un-normalization: `0.5 (a + 1)(q99 - q01) + q01` where the mask is
//! set (the six arm dimensions), the raw value otherwise (the absolute gripper).

use serde::{Deserialize, Serialize};

/// Number of bin edges (OpenVLA's `n_bins`).
pub const N_BINS: usize = 256;

/// Maps normalized actions in [-1, 1] to token ids and back.
#[derive(Clone, Debug)]
pub struct ActionTokenizer {
    /// The unpadded vocabulary size (32000 for Llama-2).
    pub vocab_size: u32,
    edges: Vec<f64>,
    centres: Vec<f64>,
}

impl Default for ActionTokenizer {
    fn default() -> Self {
        Self::new(32000)
    }
}

impl ActionTokenizer {
    /// A tokenizer over the last 256 ids of a vocabulary of `vocab_size`.
    pub fn new(vocab_size: u32) -> Self {
        // np.linspace(-1, 1, 256) computes start + i * step with step = 2 / 255.
        let step = 2.0 / (N_BINS - 1) as f64;
        let edges: Vec<f64> = (0..N_BINS).map(|i| -1.0 + i as f64 * step).collect();
        let centres = edges.windows(2).map(|w| (w[0] + w[1]) / 2.0).collect();
        Self {
            vocab_size,
            edges,
            centres,
        }
    }

    /// Smallest action token id.
    pub fn first_id(&self) -> u32 {
        self.vocab_size - N_BINS as u32
    }

    /// Whether `id` is an action token.
    pub fn is_action_token(&self, id: u32) -> bool {
        id >= self.first_id() && id < self.vocab_size
    }

    /// Token id of one normalized value (`np.digitize` with right=False).
    pub fn encode(&self, value: f64) -> u32 {
        let v = if value.is_nan() {
            0.0
        } else {
            value.clamp(-1.0, 1.0)
        };
        // digitize: number of edges <= v, in 1..=256 once clipped.
        let digitized = self.edges.partition_point(|e| *e <= v).max(1) as u32;
        self.vocab_size - digitized
    }

    /// Normalized value of one token id.
    pub fn decode(&self, id: u32) -> f64 {
        let idx = (self.vocab_size as i64 - id as i64 - 1).clamp(0, (N_BINS - 2) as i64);
        self.centres[idx as usize]
    }

    /// The bin centres (255 of them).
    pub fn centres(&self) -> &[f64] {
        &self.centres
    }
}

/// Per-dimension normalization statistics of a dataset (`dataset_statistics.json`'s `action`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ActionStats {
    /// 1st percentiles.
    pub q01: [f64; 7],
    /// 99th percentiles.
    pub q99: [f64; 7],
    /// Which dimensions are normalized.
    pub mask: [bool; 7],
}

/// bridge_orig's statistics, as carried by OpenVLA's and ECoT's Bridge checkpoints.
pub const BRIDGE_ORIG: ActionStats = ActionStats {
    q01: [
        -0.02872725307941437,
        -0.04170349963009357,
        -0.026093858778476715,
        -0.08092105075716972,
        -0.09288699507713317,
        -0.20718276381492615,
        0.0,
    ],
    q99: [
        0.028309678435325586,
        0.040855254605412394,
        0.040161586627364146,
        0.08192047759890528,
        0.07792850524187081,
        0.20382574498653397,
        1.0,
    ],
    mask: [true, true, true, true, true, true, false],
};

impl ActionStats {
    /// From normalized [-1, 1] to metric actions.
    pub fn unnormalize(&self, a: &[f64; 7]) -> [f64; 7] {
        std::array::from_fn(|i| {
            if self.mask[i] {
                0.5 * (a[i] + 1.0) * (self.q99[i] - self.q01[i]) + self.q01[i]
            } else {
                a[i]
            }
        })
    }

    /// From metric actions to normalized [-1, 1] (clipped), the inverse of
    /// [`ActionStats::unnormalize`] on the masked dimensions.
    pub fn normalize(&self, a: &[f64; 7]) -> [f64; 7] {
        std::array::from_fn(|i| {
            if self.mask[i] {
                (2.0 * (a[i] - self.q01[i]) / (self.q99[i] - self.q01[i]) - 1.0).clamp(-1.0, 1.0)
            } else {
                a[i]
            }
        })
    }

    /// Clips a metric action into the q01..q99 box on the masked dimensions.
    pub fn clip(&self, a: &[f64; 7]) -> [f64; 7] {
        std::array::from_fn(|i| {
            if self.mask[i] {
                a[i].clamp(self.q01[i], self.q99[i])
            } else {
                a[i]
            }
        })
    }

    /// Decodes the last seven generated action tokens into a metric action.
    pub fn decode_tokens(&self, tok: &ActionTokenizer, ids: &[u32; 7]) -> [f64; 7] {
        self.unnormalize(&std::array::from_fn(|i| tok.decode(ids[i])))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gripper_bin_centres_are_the_reference_values() {
        let t = ActionTokenizer::default();
        // Closed (0.0, unnormalized) lies between edges 127 and 128, whose centre is 0.0; open
        // (1.0) digitizes to 256, which decodes to the last centre, 0.996078.
        let open = t.decode(t.encode(1.0));
        assert!((open - 0.996078431372549).abs() < 1e-12, "{open}");
        let closed = t.decode(t.encode(0.0));
        assert!(closed.abs() < 1e-12, "{closed}");
        assert_eq!(t.encode(1.0), 31744);
        assert_eq!(t.encode(-1.0), 31999);
        assert!(t.is_action_token(31744) && !t.is_action_token(31743));
    }

    #[test]
    fn unnormalize_matches_the_formula() {
        let a = BRIDGE_ORIG.unnormalize(&[-1.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.996078431372549]);
        assert!((a[0] - BRIDGE_ORIG.q01[0]).abs() < 1e-15);
        assert!((a[1] - BRIDGE_ORIG.q99[1]).abs() < 1e-15);
        let mid = 0.5 * (BRIDGE_ORIG.q99[2] + BRIDGE_ORIG.q01[2]);
        assert!((a[2] - mid).abs() < 1e-15);
        assert_eq!(a[6], 0.996078431372549, "the gripper is not normalized");
        let back = BRIDGE_ORIG.normalize(&a);
        assert!((back[0] + 1.0).abs() < 1e-12 && (back[2]).abs() < 1e-12);
    }
}
