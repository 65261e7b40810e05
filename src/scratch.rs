//! Scratch folders that remove themselves: what tests and self-checks write to.
//!
//! A few lines instead of the `tempfile` crate: as a dev-dependency it switched on extra
//! features of crates Bevy shares (rustix, getrandom), so `cargo test` rebuilt all of
//! Bevy after `cargo build`; this keeps the two README commands on one dependency build.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// A fresh, empty folder under the system's temporary directory, removed (with what it
/// holds) when dropped.
#[derive(Debug)]
pub struct ScratchDir {
    path: PathBuf,
}

impl ScratchDir {
    /// Creates a new folder with a name unique to this process and call.
    pub fn new() -> std::io::Result<Self> {
        static NEXT: AtomicU64 = AtomicU64::new(0);
        let nanos = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.subsec_nanos())
            .unwrap_or(0);
        loop {
            let n = NEXT.fetch_add(1, Ordering::Relaxed);
            let path = std::env::temp_dir()
                .join(format!("optiworld-{}-{nanos:08x}-{n}", std::process::id()));
            match std::fs::create_dir(&path) {
                Ok(()) => return Ok(Self { path }),
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => continue,
                Err(e) => return Err(e),
            }
        }
    }

    /// The folder.
    pub fn path(&self) -> &Path {
        &self.path
    }
}

impl Drop for ScratchDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.path);
    }
}

/// A new [`ScratchDir`] (the name `tempfile::tempdir` has).
pub fn tempdir() -> std::io::Result<ScratchDir> {
    ScratchDir::new()
}
