//! Typed errors of the simulation core.
//!
//! Every error names the file, object id or value at fault, so that a user reading a failed
//! trial's reason knows what to fix without a backtrace.

use std::path::PathBuf;

/// Anything that can go wrong while loading assets, building a world or stepping it.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// A file could not be read.
    #[error("cannot read {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// The URDF is not valid XML or not a valid robot description.
    #[error("malformed URDF {path}: {message}")]
    Urdf {
        /// The URDF file.
        path: PathBuf,
        /// What the parser said.
        message: String,
    },
    /// The URDF lacks a link or joint sinkbench needs.
    #[error("URDF {path} has no {kind} named `{name}`")]
    UrdfMissing {
        /// The URDF file.
        path: PathBuf,
        /// "link" or "joint".
        kind: &'static str,
        /// The name looked for.
        name: String,
    },
    /// A mesh referenced by the URDF or the catalog is missing or unreadable.
    #[error("mesh {mesh} (referenced by {referenced_by}) cannot be loaded: {message}")]
    Mesh {
        /// The mesh file.
        mesh: PathBuf,
        /// The file that references it.
        referenced_by: PathBuf,
        /// Why it failed.
        message: String,
    },
    /// The object catalog is malformed.
    #[error("object catalog {path}: {message}")]
    Catalog {
        /// The catalog file.
        path: PathBuf,
        /// What is wrong, with the line where known.
        message: String,
    },
    /// A scene names an object the catalog does not have.
    #[error("unknown object id `{id}`{hint}")]
    UnknownObject {
        /// The id asked for.
        id: String,
        /// A "did you mean" hint, possibly empty.
        hint: String,
    },
    /// A scene is inconsistent (duplicate names, non-finite poses).
    #[error("invalid scene: {0}")]
    Scene(String),
    /// An action holds a NaN or infinite value.
    #[error("non-finite action value {value} at index {index} of {action}")]
    NonFiniteAction {
        /// Which component.
        index: usize,
        /// The value.
        value: f64,
        /// The action's kind, for the message.
        action: &'static str,
    },
    /// An action or query the scene's embodiment does not have (joint positions for a hand).
    #[error("{0}")]
    Embodiment(String),
    /// The simulation produced a non-finite state or a body far outside the scene.
    #[error("physics blow-up: {0}")]
    Unstable(String),
}

/// Result alias of the simulation core.
pub type Result<T, E = SimError> = std::result::Result<T, E>;
