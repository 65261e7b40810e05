//! Why an export failed. Each names the file and the cause; reading the inputs (the
//! scene, a cases file) and writing the outputs are told apart.

use std::path::{Path, PathBuf};

use crate::files::{OverlapError, WriteError};
use crate::scene::SceneError;

/// Why an export (DaS inputs, a dataset, a batch run) could not be written.
#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    /// An output file could not be written (the old one, if any, is unchanged).
    #[error(transparent)]
    Write(#[from] WriteError),
    /// An output folder could not be created.
    #[error("{path}: cannot create folder: {source}")]
    CreateFolder {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// An input file could not be read.
    #[error("{path}: cannot read file: {source}")]
    Read {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// An input is not what its format says, or an output could not be encoded.
    #[error("{path}: {reason}")]
    Format { path: PathBuf, reason: String },
    /// The output would overwrite, or mix with, the files the export reads.
    #[error(transparent)]
    Overlap(#[from] OverlapError),
    /// A scene the export reads could not be loaded.
    #[error(transparent)]
    Scene(#[from] SceneError),
}

impl ExportError {
    /// A folder [`crate::files::create_folder_in`] could not make (or refused: a link).
    pub fn folder(e: WriteError) -> Self {
        Self::create_folder(&e.path, e.source)
    }

    /// An [`ExportError::CreateFolder`] for `path`.
    pub fn create_folder(path: &Path, source: std::io::Error) -> Self {
        Self::CreateFolder {
            path: path.to_path_buf(),
            source,
        }
    }

    /// An [`ExportError::Read`] for `path`.
    pub fn read(path: &Path, source: std::io::Error) -> Self {
        Self::Read {
            path: path.to_path_buf(),
            source,
        }
    }

    /// An [`ExportError::Format`] for `path`.
    pub fn format(path: impl AsRef<Path>, reason: impl Into<String>) -> Self {
        Self::Format {
            path: path.as_ref().to_path_buf(),
            reason: reason.into(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_output_folder_that_cannot_be_made_is_named_as_such() {
        let dir = crate::scratch::tempdir().expect("tmp");
        let out = dir.path().join("out");
        std::fs::write(&out, b"a file where the output folder should go").expect("write");
        let e = crate::export::batch::run(&[], &out, false, &Default::default(), 1, &|_, _| {})
            .expect_err("a file is in the way");
        assert!(matches!(e, ExportError::CreateFolder { .. }), "{e:?}");
        let text = e.to_string();
        assert!(
            text.contains("cannot create folder") && text.contains("out"),
            "{text}"
        );
    }
}
