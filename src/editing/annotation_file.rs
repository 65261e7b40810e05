//! The annotation file an editor has open, kept safe: what the file was on disk when it
//! was read (so a save never silently overwrites what another editor wrote since), the
//! autosave beside it (so unsaved work survives a crash, and one editor's save never
//! deletes another's autosave), and the three ways out when an autosave is found
//! (recover, discard, keep both).
//!
//! Every write goes through [`write_atomic`] (temporary file, fsync, rename, fsync of the
//! folder): a kill at any moment leaves the old file or the new one, never a torn one.

use std::hash::Hasher as _;
use std::path::{Path, PathBuf};
use std::time::SystemTime;

use crate::files::write_atomic;
use crate::scene::{Annotation, SceneError};

/// What a file was on disk: modification time, length and a hash of its bytes.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct FileStamp {
    pub modified: Option<SystemTime>,
    pub len: u64,
    pub hash: u64,
}

impl FileStamp {
    /// The stamp of `path` now (`None`: no such file or unreadable).
    pub fn read(path: &Path) -> Option<FileStamp> {
        let meta = std::fs::metadata(path).ok()?;
        let bytes = std::fs::read(path).ok()?;
        Some(FileStamp {
            modified: meta.modified().ok(),
            len: bytes.len() as u64,
            hash: content_hash(&bytes),
        })
    }

    /// Whether `now` holds other bytes than `self`. The time and length are compared
    /// first (cheap); equal bytes with a new time (`touch`, a save of the same content)
    /// are not a change.
    pub fn content_differs(&self, now: &FileStamp) -> bool {
        if self.modified == now.modified && self.len == now.len {
            return false;
        }
        self.hash != now.hash
    }
}

/// A 64-bit hash of a file's bytes (SipHash with fixed keys: stable within a build,
/// which is all a comparison in one process needs).
pub fn content_hash(bytes: &[u8]) -> u64 {
    #[allow(deprecated)]
    let mut h = std::hash::SipHasher::new_with_keys(0x6f70_7469, 0x0077_6f72_6c64);
    h.write(bytes);
    h.finish()
}

/// Where the unsaved edits of `annotation` are autosaved: `.NAME.autosave` beside it.
pub fn autosave_path(annotation: &Path) -> PathBuf {
    let name = annotation
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    annotation.with_file_name(format!(".{name}.autosave"))
}

/// An autosave found when a file is opened: newer than the file and different from it.
#[derive(Clone, Debug, PartialEq)]
pub struct Recovery {
    pub autosave: PathBuf,
    pub annotation: Annotation,
    /// When the autosave was written.
    pub modified: Option<SystemTime>,
}

/// What the user chose for a [`Recovery`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RecoveryChoice {
    /// Continue with the autosave's edits (unsaved; the file is unchanged until saved).
    Recover,
    /// Delete the autosave; the file's annotation stays.
    Discard,
    /// Keep the file as it is and the autosave's edits in a copy beside it
    /// (`NAME.recovered-N.json`); continue with the file.
    KeepBoth,
}

/// Why a save did not happen.
#[derive(Debug, thiserror::Error)]
pub enum SaveError {
    /// The file was changed on disk (another editor, a script) since it was read or last
    /// saved here; nothing was written.
    #[error(
        "{path}: not saved: the file changed on disk since it was opened (another editor?); \
         overwrite it, save yours as a copy, or cancel"
    )]
    ChangedOnDisk { path: PathBuf },
    #[error(transparent)]
    Write(#[from] SceneError),
}

/// The annotation file an editor has open.
#[derive(Clone, Debug)]
pub struct OpenAnnotation {
    pub path: PathBuf,
    /// The file as this editor last read or wrote it (`None`: it did not exist).
    pub on_disk: Option<FileStamp>,
    /// Hash of the last autosave this editor wrote (to delete only its own).
    autosave_written: Option<u64>,
}

impl OpenAnnotation {
    /// Starts tracking `path` as it is on disk now.
    pub fn open(path: &Path) -> Self {
        Self {
            path: path.to_path_buf(),
            on_disk: FileStamp::read(path),
            autosave_written: None,
        }
    }

    /// Where this file's autosave lives.
    pub fn autosave_path(&self) -> PathBuf {
        autosave_path(&self.path)
    }

    /// Whether the file now holds other bytes than when this editor last read or wrote
    /// it (created, changed or deleted by someone else).
    pub fn changed_on_disk(&self) -> bool {
        match (&self.on_disk, FileStamp::read(&self.path)) {
            (Some(then), Some(now)) => then.content_differs(&now),
            (None, None) => false,
            _ => true,
        }
    }

    /// Saves `annotation` to the file. Refuses with [`SaveError::ChangedOnDisk`] when
    /// someone else changed the file since, unless `overwrite`. Afterwards this editor's
    /// autosave is removed (another editor's is left alone).
    pub fn save(&mut self, annotation: &Annotation, overwrite: bool) -> Result<(), SaveError> {
        if !overwrite && self.changed_on_disk() {
            return Err(SaveError::ChangedOnDisk {
                path: self.path.clone(),
            });
        }
        annotation.save(&self.path)?;
        self.on_disk = FileStamp::read(&self.path);
        self.remove_own_autosave();
        Ok(())
    }

    /// Writes `annotation` to the first free `STEM.NAME-N.json` beside the file (for
    /// "save mine as a copy" and "keep both"); returns the path.
    pub fn save_copy(&self, annotation: &Annotation, name: &str) -> Result<PathBuf, SceneError> {
        let stem = self
            .path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "annotation".into());
        let copy = (1..10_000)
            .map(|n| self.path.with_file_name(format!("{stem}.{name}-{n}.json")))
            .find(|p| !p.exists())
            .ok_or_else(|| SceneError::format(&self.path, "no free name for a copy"))?;
        annotation.save(&copy)?;
        Ok(copy)
    }

    /// Writes the unsaved `annotation` to the autosave (atomically).
    pub fn autosave(&mut self, annotation: &Annotation) -> Result<(), SceneError> {
        let path = self.autosave_path();
        let text = serde_json::to_string_pretty(annotation)
            .map_err(|e| SceneError::format(&path, format!("cannot serialise: {e}")))?;
        write_atomic(&path, text.as_bytes())?;
        self.autosave_written = Some(content_hash(text.as_bytes()));
        Ok(())
    }

    /// Removes the autosave if it is the one this editor wrote last.
    pub fn remove_own_autosave(&mut self) {
        let path = self.autosave_path();
        if let Some(ours) = self.autosave_written.take()
            && std::fs::read(&path).is_ok_and(|b| content_hash(&b) == ours)
        {
            let _ = std::fs::remove_file(&path);
        }
    }

    /// An autosave to offer when the file is opened: one that is newer than the file,
    /// valid, and different from `loaded` (the file's annotation). An older or equal
    /// one is not offered (the file was saved after it).
    pub fn recovery(&self, loaded: &Annotation) -> Option<Recovery> {
        let auto = self.autosave_path();
        let modified = std::fs::metadata(&auto).and_then(|m| m.modified()).ok()?;
        let file_time = std::fs::metadata(&self.path)
            .and_then(|m| m.modified())
            .ok();
        if file_time.is_some_and(|f| f >= modified) {
            return None;
        }
        let text = crate::files::read_text(&auto).ok()?;
        let annotation: Annotation = serde_json::from_str(&text).ok()?;
        (annotation.validate().is_ok() && annotation != *loaded).then_some(Recovery {
            autosave: auto,
            annotation,
            modified: Some(modified),
        })
    }

    /// Whether an autosave exists that is not newer than the file (stale).
    pub fn has_stale_autosave(&self) -> bool {
        let auto = self.autosave_path();
        let modified = |p: &Path| std::fs::metadata(p).and_then(|m| m.modified()).ok();
        matches!((modified(&auto), modified(&self.path)), (Some(a), Some(f)) if a <= f)
    }

    /// Carries out the user's choice for `recovery`: the annotation to continue with and
    /// whether it is unsaved, with a message for the status line.
    pub fn resolve(
        &mut self,
        recovery: Recovery,
        choice: RecoveryChoice,
        loaded: Annotation,
    ) -> Result<(Annotation, bool, String), SceneError> {
        match choice {
            RecoveryChoice::Recover => {
                // The autosave now holds this editor's unsaved state.
                self.autosave_written = std::fs::read(&recovery.autosave)
                    .ok()
                    .map(|b| content_hash(&b));
                Ok((
                    recovery.annotation,
                    true,
                    format!(
                        "recovered unsaved edits from {} (save to keep them; undo history starts here)",
                        recovery.autosave.display()
                    ),
                ))
            }
            RecoveryChoice::Discard => {
                let _ = std::fs::remove_file(&recovery.autosave);
                Ok((
                    loaded,
                    false,
                    format!("discarded the autosave {}", recovery.autosave.display()),
                ))
            }
            RecoveryChoice::KeepBoth => {
                let copy = self.save_copy(&recovery.annotation, "recovered")?;
                let _ = std::fs::remove_file(&recovery.autosave);
                Ok((
                    loaded,
                    false,
                    format!(
                        "kept the file; the autosave's edits are in {}",
                        copy.display()
                    ),
                ))
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn annotation(instruction: &str) -> Annotation {
        Annotation {
            instruction: instruction.into(),
            ..Default::default()
        }
    }

    /// Sets a file's modification time `secs` seconds after the Unix epoch.
    fn set_mtime(path: &Path, secs: u64) {
        let f = std::fs::File::options()
            .write(true)
            .open(path)
            .expect("open");
        f.set_modified(SystemTime::UNIX_EPOCH + std::time::Duration::from_secs(secs))
            .expect("set mtime");
    }

    #[test]
    fn a_save_refuses_to_overwrite_what_another_editor_wrote() {
        let dir = crate::scratch::tempdir().expect("tmp");
        let path = dir.path().join("annotation.json");
        annotation("original").save(&path).expect("save");
        let mut a = OpenAnnotation::open(&path);
        let mut b = OpenAnnotation::open(&path);
        a.save(&annotation("from a"), false).expect("a saves first");
        let err = b
            .save(&annotation("from b"), false)
            .expect_err("b must be asked");
        assert!(matches!(err, SaveError::ChangedOnDisk { .. }), "{err}");
        assert!(err.to_string().contains("annotation.json"), "{err}");
        assert_eq!(Annotation::load(&path).expect("load").instruction, "from a");
        // Saving the same bytes again (or a touch) is not a change.
        a.save(&annotation("from a"), false).expect("a again");
        set_mtime(&path, 1_000_000);
        a.save(&annotation("from a, later"), false)
            .expect("touch is no change");
        // b chooses: a copy, then overwrite.
        let copy = b.save_copy(&annotation("from b"), "mine").expect("copy");
        assert_eq!(Annotation::load(&copy).expect("copy").instruction, "from b");
        b.save(&annotation("from b"), true).expect("overwrite");
        assert_eq!(Annotation::load(&path).expect("load").instruction, "from b");
        // And a is now the one that is asked.
        assert!(a.changed_on_disk());
    }

    #[test]
    fn one_editors_save_keeps_another_editors_autosave() {
        let dir = crate::scratch::tempdir().expect("tmp");
        let path = dir.path().join("annotation.json");
        annotation("original").save(&path).expect("save");
        let mut a = OpenAnnotation::open(&path);
        let mut b = OpenAnnotation::open(&path);
        a.autosave(&annotation("a unsaved")).expect("autosave a");
        b.autosave(&annotation("b unsaved")).expect("autosave b");
        // a saves: the autosave on disk is b's, so it stays.
        a.save(&annotation("a saved"), false).expect("a saves");
        let auto = a.autosave_path();
        let text = std::fs::read_to_string(&auto).expect("b's autosave still there");
        assert!(text.contains("b unsaved"));
        // b's own save (overwriting, after being asked) removes it.
        b.save(&annotation("b saved"), true).expect("b saves");
        assert!(!auto.exists());
    }

    #[test]
    fn autosaves_are_offered_only_when_newer_and_each_choice_keeps_the_work() {
        let dir = crate::scratch::tempdir().expect("tmp");
        let path = dir.path().join("annotation.json");
        let file = annotation("saved work");
        file.save(&path).expect("save");
        let mut open = OpenAnnotation::open(&path);
        let auto = open.autosave_path();
        let unsaved = annotation("unsaved work");
        open.autosave(&unsaved).expect("autosave");

        // Older than the file: not offered (the file was saved after it).
        set_mtime(&auto, 1_000);
        set_mtime(&path, 2_000);
        assert_eq!(open.recovery(&file), None);
        assert!(open.has_stale_autosave());

        // Newer: offered, never applied without a choice.
        set_mtime(&auto, 3_000);
        let offer = open.recovery(&file).expect("offered");
        assert_eq!(offer.annotation, unsaved);

        let (a, dirty, msg) = open
            .clone()
            .resolve(offer.clone(), RecoveryChoice::Recover, file.clone())
            .expect("recover");
        assert_eq!(
            (a.instruction.as_str(), dirty),
            ("unsaved work", true),
            "{msg}"
        );

        let (a, dirty, msg) = open
            .clone()
            .resolve(offer.clone(), RecoveryChoice::KeepBoth, file.clone())
            .expect("keep both");
        assert_eq!((a.instruction.as_str(), dirty), ("saved work", false));
        let copy = dir.path().join("annotation.recovered-1.json");
        assert_eq!(
            Annotation::load(&copy).expect("copy").instruction,
            "unsaved work",
            "{msg}"
        );
        assert!(!auto.exists(), "the autosave's work lives in the copy now");

        open.autosave(&unsaved).expect("autosave again");
        set_mtime(&auto, 3_000);
        let offer = open.recovery(&file).expect("offered again");
        let (a, _, _) = open
            .resolve(offer, RecoveryChoice::Discard, file.clone())
            .expect("discard");
        assert_eq!(a, file);
        assert!(!auto.exists());
        assert_eq!(Annotation::load(&path).expect("file"), file);
    }
}
