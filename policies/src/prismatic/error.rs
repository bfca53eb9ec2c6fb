//! Typed errors of loading and running a Prismatic checkpoint. Each names the file or tensor it
//! is about, so that a user with a half-downloaded or mismatched checkpoint folder sees what to
//! fix.

use std::path::PathBuf;

use thiserror::Error;

/// What can go wrong with an in-process OpenVLA-family model.
#[derive(Debug, Error)]
pub enum ModelError {
    /// A file of the checkpoint folder is missing.
    #[error("{path}: missing ({what})\nhint: {hint}")]
    MissingFile {
        /// The file expected.
        path: PathBuf,
        /// What it holds.
        what: &'static str,
        /// How to get it.
        hint: String,
    },
    /// A file could not be read.
    #[error("{path}: {source}")]
    Io {
        /// File.
        path: PathBuf,
        /// Cause.
        source: std::io::Error,
    },
    /// config.json (or another JSON file) does not say what the model needs.
    #[error("{path}: {message}")]
    Config {
        /// File.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// A tensor the architecture needs is not in the checkpoint.
    #[error("tensor `{key}` is missing from the checkpoint ({files})\nhint: {hint}")]
    MissingTensor {
        /// The checkpoint key.
        key: String,
        /// The shard files searched.
        files: String,
        /// Keys that share its prefix, if any.
        hint: String,
    },
    /// A tensor has another shape than the configuration implies.
    #[error("tensor `{key}` has shape {found:?}, but the configuration implies {expected:?}")]
    ShapeMismatch {
        /// The checkpoint key.
        key: String,
        /// The shape the architecture needs.
        expected: Vec<usize>,
        /// The shape in the file.
        found: Vec<usize>,
    },
    /// The vision backbone's timm id is not one sinkbench knows the head count of.
    #[error("vision backbone `{id}`: {message}")]
    Backbone {
        /// timm model id.
        id: String,
        /// What is unknown.
        message: String,
    },
    /// The tokenizer could not be loaded or used.
    #[error("tokenizer {path}: {message}")]
    Tokenizer {
        /// tokenizer.json.
        path: PathBuf,
        /// The tokenizers crate's message.
        message: String,
    },
    /// The image handed to the model is not what it takes.
    #[error("image: {0}")]
    Image(String),
    /// The prompt and the image no longer fit the model's context.
    #[error("the sequence ({len} positions) exceeds the model's context of {max}")]
    Context {
        /// Positions needed.
        len: usize,
        /// The model's `max_position_embeddings`.
        max: usize,
    },
    /// Requests that cannot share a batch, or a batch that failed for all its requests.
    #[error("batched generation: {0}")]
    Batch(String),
    /// A tensor operation failed (shapes, device, dtype).
    #[error("tensor operation: {0}")]
    Candle(#[from] candle_core::Error),
}

/// Shorthand for results of the model code.
pub type Result<T, E = ModelError> = std::result::Result<T, E>;
