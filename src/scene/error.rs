//! Errors of loading, importing and saving scenes. Each names the file and the cause.

use std::path::PathBuf;

use crate::invalid::InvalidValue;

/// Why a scene or one of its files could not be read.
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    /// The file does not exist or cannot be opened. Check the path.
    #[error("{path}: cannot read file: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// A JSON file (annotation, manifest, plan, intrinsics) that does not parse as its
    /// kind: `source` says where and what. Fix the file, or write it again with the tool
    /// that made it.
    #[error("{path}: invalid {what} JSON: {source}")]
    Json {
        path: PathBuf,
        what: &'static str,
        #[source]
        source: serde_json::Error,
    },
    /// A value in the file out of what it may be (a weight, a risk, a point): the
    /// message names the value and its range.
    #[error("{path}: {source}")]
    Invalid {
        path: PathBuf,
        #[source]
        source: InvalidValue,
    },
    /// Written by a newer version of this product than this build reads.
    #[error("{path}: {what} version {version} is newer than this build ({supported})")]
    Newer {
        path: PathBuf,
        what: &'static str,
        version: u32,
        supported: u32,
    },
    /// A binary file (image, EXR, PLY, NPY) whose contents are not what its format says
    /// (truncated, corrupt, wrong type or layout): `reason` is the decoder's. Re-export
    /// it with the tool that made it.
    #[error("{path}: {reason}")]
    Format { path: PathBuf, reason: String },
    /// Two files disagree on the image size (e.g. a mask of another resolution).
    #[error("{path}: size {got_w}x{got_h} does not match the scene's {want_w}x{want_h}")]
    SizeMismatch {
        path: PathBuf,
        got_w: usize,
        got_h: usize,
        want_w: usize,
        want_h: usize,
    },
    /// The manifest names a path outside the scene folder (`..` or absolute).
    #[error("{path}: manifest entry {entry:?} escapes the scene folder; use a path relative to it")]
    PathEscapes { path: PathBuf, entry: String },
    /// The folder holds neither a `scene.json` manifest nor a MoGe `points.exr`.
    #[error(
        "{path}: not a scene: expected scene.json (OptiWorld manifest) or points.exr (MoGe infer output)"
    )]
    NotAScene { path: PathBuf },
    /// The point map has no finite point at all.
    #[error("{path}: the point map has no valid (finite) point")]
    NoValidPoints { path: PathBuf },
    /// Saving the annotation (or a manifest) failed; the file on disk is unchanged.
    #[error(transparent)]
    Write(#[from] crate::files::WriteError),
}

impl SceneError {
    /// A [`SceneError::Json`] for `path`.
    pub fn json(path: impl Into<PathBuf>, what: &'static str, source: serde_json::Error) -> Self {
        Self::Json {
            path: path.into(),
            what,
            source,
        }
    }

    /// A [`SceneError::Invalid`] for `path`.
    pub fn invalid(path: impl Into<PathBuf>, source: InvalidValue) -> Self {
        Self::Invalid {
            path: path.into(),
            source,
        }
    }

    /// A [`SceneError::Format`] for `path`.
    pub fn format(path: impl Into<PathBuf>, reason: impl Into<String>) -> Self {
        Self::Format {
            path: path.into(),
            reason: reason.into(),
        }
    }

    /// A [`SceneError::Io`] for `path`.
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Self::Io {
            path: path.into(),
            source,
        }
    }
}

/// Largest image side the importers accept; protects against absurd headers.
pub const MAX_IMAGE_SIDE: usize = 16_384;

/// Checks an image size read from a header.
pub fn check_size(path: &std::path::Path, w: usize, h: usize) -> Result<(), SceneError> {
    if w == 0 || h == 0 || w > MAX_IMAGE_SIDE || h > MAX_IMAGE_SIDE {
        return Err(SceneError::format(
            path,
            format!("absurd image size {w}x{h} (each side must be 1..={MAX_IMAGE_SIDE})"),
        ));
    }
    Ok(())
}
