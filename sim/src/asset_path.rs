//! Paths that task files and the catalog name, confined to the assets folder.
//!
//! Where it sits in the data flow: the catalog loader and the task resolver call
//! [`resolve_asset`] for every mesh and image path they read, before anything is built or
//! rendered, so that a path like `../../etc/passwd` (or a symlink out of assets/) is an error
//! at load time, and a missing or unreadable image fails there rather than mid-run.

use std::path::{Path, PathBuf};

/// Why an asset path was refused.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum AssetPathError {
    /// Absolute paths are not allowed: asset paths are relative to the assets folder.
    #[error("`{0}` is absolute; asset paths are relative to the assets folder")]
    Absolute(String),
    /// No such file under the assets folder.
    #[error("no file `{path}` in the assets folder")]
    Missing {
        /// The path as written.
        path: String,
        /// The assets folder.
        dir: String,
    },
    /// The path (after `..` and symlinks) leaves the assets folder.
    #[error("`{path}` leads outside the assets folder, to {resolved}")]
    Outside {
        /// The path as written.
        path: String,
        /// Where it leads.
        resolved: String,
        /// The assets folder.
        dir: String,
    },
    /// The file is there but is not an image this renderer reads.
    #[error("`{path}` is not a readable image: {message}")]
    NotImage {
        /// The path as written.
        path: String,
        /// What the decoder said.
        message: String,
    },
}

/// The file `rel` names under `assets_dir`, canonical, if it exists and stays inside.
pub fn resolve_asset(assets_dir: &Path, rel: &str) -> Result<PathBuf, AssetPathError> {
    if Path::new(rel).is_absolute() {
        return Err(AssetPathError::Absolute(rel.to_string()));
    }
    let dir = assets_dir
        .canonicalize()
        .unwrap_or_else(|_| assets_dir.to_path_buf());
    let full = assets_dir.join(rel);
    let resolved = full.canonicalize().map_err(|_| AssetPathError::Missing {
        path: rel.to_string(),
        dir: dir.display().to_string(),
    })?;
    if !resolved.starts_with(&dir) {
        return Err(AssetPathError::Outside {
            path: rel.to_string(),
            resolved: resolved.display().to_string(),
            dir: dir.display().to_string(),
        });
    }
    if !resolved.is_file() {
        return Err(AssetPathError::Missing {
            path: rel.to_string(),
            dir: dir.display().to_string(),
        });
    }
    Ok(resolved)
}

/// Like [`resolve_asset`], and the file must also be an image (its header is read).
pub fn resolve_image(assets_dir: &Path, rel: &str) -> Result<PathBuf, AssetPathError> {
    let p = resolve_asset(assets_dir, rel)?;
    image::image_dimensions(&p).map_err(|e| AssetPathError::NotImage {
        path: rel.to_string(),
        message: e.to_string(),
    })?;
    Ok(p)
}
