//! Writing files so that nothing the user made is lost: every output of the crate (the
//! annotation, plans, exports, reports) goes through [`write_atomic`].

use std::path::{Path, PathBuf};

/// A file could not be written; the old file, if any, is left as it was.
#[derive(Debug, thiserror::Error)]
#[error("{}: cannot write file: {source}", path.display())]
pub struct WriteError {
    pub path: PathBuf,
    #[source]
    pub source: std::io::Error,
}

/// Writes `bytes` to `path` so that a crash leaves either the old or the new file:
/// a temporary file in the same folder, fsync, rename over the target, fsync the folder.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), WriteError> {
    use std::io::Write as _;
    let dir = path.parent().filter(|p| !p.as_os_str().is_empty());
    let dir = dir.unwrap_or(Path::new("."));
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned());
    let tmp = dir.join(format!(
        ".{}.tmp{}",
        name.unwrap_or_default(),
        std::process::id()
    ));
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)?;
        // The rename itself reaches the disk with the folder's metadata (power loss).
        #[cfg(unix)]
        if let Ok(d) = std::fs::File::open(dir) {
            let _ = d.sync_all();
        }
        Ok(())
    })();
    if let Err(source) = result {
        let _ = std::fs::remove_file(&tmp);
        return Err(WriteError {
            path: path.to_path_buf(),
            source,
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_failed_write_names_the_file_and_leaves_no_temporary() {
        let dir = crate::scratch::tempdir().expect("tmp");
        let ok = dir.path().join("plan.json");
        write_atomic(&ok, b"{}").expect("write");
        assert_eq!(std::fs::read(&ok).expect("read"), b"{}");
        // A non-empty folder in the way: the rename over it fails.
        let blocked = dir.path().join("blocked");
        std::fs::create_dir_all(blocked.join("inside")).expect("mkdir");
        let e = write_atomic(&blocked, b"new").expect_err("a folder is in the way");
        let text = e.to_string();
        assert!(
            text.contains("blocked") && text.contains("cannot write file"),
            "{text}"
        );
        let left: Vec<_> = std::fs::read_dir(dir.path())
            .expect("ls")
            .flatten()
            .collect();
        assert!(
            left.iter()
                .all(|e| !e.file_name().to_string_lossy().contains(".tmp")),
            "the temporary file is removed"
        );
    }
}
