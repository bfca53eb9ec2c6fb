//! OpenVLA's action representation: 256-bin action tokens at the end of the Llama-2 vocabulary,
//! and bridge_orig's q01/q99 un-normalization.

pub mod tokens;

pub use tokens::{ActionStats, ActionTokenizer, BRIDGE_ORIG};
