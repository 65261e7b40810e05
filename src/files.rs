//! Writing files so that nothing the user made is lost: every output of the crate (the
//! annotation, plans, exports, reports) goes through [`write_atomic`].

use std::path::{Path, PathBuf};

/// A file could not be written; the old file, if any, is left as it was.
#[derive(Debug, thiserror::Error)]
#[error("{path}: cannot write file: {source}")]
pub struct WriteError {
    pub path: PathBuf,
    #[source]
    pub source: std::io::Error,
}

/// A name no other process or call uses: the process id, a per-process counter and a
/// randomly keyed hash of both with the clock (std's `RandomState` is seeded from the
/// system's random source), so a planted file cannot be placed at it in advance.
pub fn unique_suffix() -> String {
    use std::hash::{BuildHasher as _, Hasher as _};
    use std::sync::atomic::{AtomicU64, Ordering};
    static NEXT: AtomicU64 = AtomicU64::new(0);
    let n = NEXT.fetch_add(1, Ordering::Relaxed);
    let mut h = std::hash::RandomState::new().build_hasher();
    h.write_u64(n);
    h.write_u32(std::process::id());
    if let Ok(d) = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH) {
        h.write_u128(d.as_nanos());
    }
    format!("{}-{n}-{:016x}", std::process::id(), h.finish())
}

/// Creates a new file that did not exist, never through a link: `O_CREAT | O_EXCL`
/// fails on any existing name, a symbolic link included, so a link planted at a
/// temporary's name cannot redirect the write.
fn create_new(path: &Path) -> std::io::Result<std::fs::File> {
    let mut o = std::fs::OpenOptions::new();
    o.write(true).create_new(true);
    #[cfg(unix)]
    {
        use std::os::unix::fs::OpenOptionsExt as _;
        o.mode(0o666);
    }
    o.open(path)
}

/// Writes `bytes` to `path` so that a crash leaves either the old or the new file:
/// a temporary file in the same folder, fsync, rename over the target, fsync the folder.
///
/// The temporary gets a fresh unpredictable name and is created exclusively (never
/// through a planted link), and the rename replaces whatever is at `path` — a symbolic
/// link there is replaced by the file, its target is never written.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), WriteError> {
    use std::io::Write as _;
    write_atomic_with(path, |f| f.write_all(bytes))
}

/// [`write_atomic`] with the arguments of `std::fs::write`.
pub fn write_file(path: impl AsRef<Path>, contents: impl AsRef<[u8]>) -> Result<(), WriteError> {
    write_atomic(path.as_ref(), contents.as_ref())
}

/// [`write_atomic`] for a writer that streams its output: `fill` writes into the
/// temporary file (buffer it if it writes in small pieces).
pub fn write_atomic_with(
    path: &Path,
    fill: impl FnOnce(&mut std::fs::File) -> std::io::Result<()>,
) -> Result<(), WriteError> {
    let fail = |source| WriteError {
        path: path.to_path_buf(),
        source,
    };
    let dir = path.parent().filter(|p| !p.as_os_str().is_empty());
    let dir = dir.unwrap_or(Path::new("."));
    let Some(name) = path.file_name().map(|n| n.to_string_lossy().into_owned()) else {
        return Err(fail(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            "the path names no file",
        )));
    };
    // A short prefix of the name keeps the temporary within NAME_MAX.
    let short: String = name.chars().take(64).collect();
    let (tmp, mut f) = loop {
        let tmp = dir.join(format!(".{short}.tmp{}", unique_suffix()));
        match create_new(&tmp) {
            Ok(f) => break (tmp, f),
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => continue,
            Err(e) => return Err(fail(e)),
        }
    };
    let result = (|| {
        fill(&mut f)?;
        f.sync_all()?;
        drop(f);
        hold_for_test(dir, &name);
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
        return Err(fail(source));
    }
    Ok(())
}

/// The fault-injection point of the data-safety tests: with `OPTIWORLD_FAULT_HOLD_WRITE`
/// naming a file (its name, not its path), a write of that file stops once its
/// temporary file is complete and before it replaces the file, marks the moment with
/// `.NAME.held` beside it, and waits there until the process is killed — so the test's
/// `kill -9` lands inside the write by construction, not by timing. Unset (everywhere
/// but those tests) it does nothing.
fn hold_for_test(dir: &Path, name: &str) {
    if std::env::var_os("OPTIWORLD_FAULT_HOLD_WRITE").is_some_and(|n| n == name) {
        let _ = std::fs::write(dir.join(format!(".{name}.held")), b"");
        loop {
            std::thread::sleep(std::time::Duration::from_secs(3600));
        }
    }
}

/// Encodes 8-bit pixels (`color`: L8, Rgb8, Rgba8…) as PNG and writes them with
/// [`write_atomic`].
pub fn write_png(
    path: &Path,
    width: u32,
    height: u32,
    color: image::ExtendedColorType,
    data: &[u8],
) -> Result<(), WriteError> {
    use image::ImageEncoder as _;
    let mut bytes = Vec::new();
    image::codecs::png::PngEncoder::new(&mut bytes)
        .write_image(data, width, height, color)
        .map_err(|e| WriteError {
            path: path.to_path_buf(),
            source: std::io::Error::other(e),
        })?;
    write_atomic(path, &bytes)
}

/// Copies the plain file `from` to `to` through [`write_atomic`]: `from` must be a
/// regular file itself (a symbolic link is refused, not followed: a copy out of a
/// folder someone else can write must not pick up a planted link to a secret).
pub fn copy_plain(from: &Path, to: &Path, max_bytes: u64) -> Result<(), CopyError> {
    let bytes = read_plain(from, max_bytes).map_err(|source| CopyError::Read {
        path: from.to_path_buf(),
        source,
    })?;
    write_atomic(to, &bytes).map_err(CopyError::Write)
}

/// A copy that could not be made.
#[derive(Debug, thiserror::Error)]
pub enum CopyError {
    #[error("{path}: cannot read file: {source}")]
    Read {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error(transparent)]
    Write(WriteError),
}

/// Reads a file that must be a regular file at its own name (no symbolic link, FIFO,
/// device or folder), at most `max_bytes`.
pub fn read_plain(path: &Path, max_bytes: u64) -> std::io::Result<Vec<u8>> {
    use std::io::Read as _;
    let meta = std::fs::symlink_metadata(path)?;
    if meta.file_type().is_symlink() {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            "a symbolic link, not a file this tool wrote; refused",
        ));
    }
    if !meta.is_file() {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            "not a regular file (a folder, FIFO or device)",
        ));
    }
    let mut o = std::fs::OpenOptions::new();
    o.read(true);
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    {
        // Closes the gap between the check above and the open: a link swapped in
        // meanwhile fails to open.
        use std::os::unix::fs::OpenOptionsExt as _;
        o.custom_flags(libc::O_NOFOLLOW);
    }
    let mut bytes = Vec::new();
    o.open(path)?.take(max_bytes + 1).read_to_end(&mut bytes)?;
    if bytes.len() as u64 > max_bytes {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!("larger than {max_bytes} bytes"),
        ));
    }
    Ok(bytes)
}

/// Whether `path` is a real folder at its own name (not a symbolic link to one).
pub fn is_real_folder(path: &Path) -> bool {
    std::fs::symlink_metadata(path).is_ok_and(|m| m.is_dir())
}

/// Creates the folder `root/rel` (and the folders between) where each part below `root`
/// is a real folder: a part that exists as a symbolic link (into a scene, say) or as a
/// file is refused, so writers never follow a planted link out of their output folder.
/// `root` itself is the user's choice and may be a link; it is created if missing.
pub fn create_folder_in(root: &Path, rel: &Path) -> Result<PathBuf, WriteError> {
    let fail = |path: &Path, source| WriteError {
        path: path.to_path_buf(),
        source,
    };
    std::fs::create_dir_all(root).map_err(|e| fail(root, e))?;
    let mut p = root.to_path_buf();
    for part in rel.components() {
        let std::path::Component::Normal(name) = part else {
            return Err(fail(
                &root.join(rel),
                std::io::Error::new(
                    std::io::ErrorKind::InvalidInput,
                    "not a plain sub-folder name",
                ),
            ));
        };
        p.push(name);
        match std::fs::create_dir(&p) {
            Ok(()) => continue,
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {}
            Err(e) => return Err(fail(&p, e)),
        }
        let meta = std::fs::symlink_metadata(&p).map_err(|e| fail(&p, e))?;
        if meta.file_type().is_symlink() {
            return Err(fail(
                &p,
                std::io::Error::new(
                    std::io::ErrorKind::InvalidInput,
                    "is a symbolic link; this tool writes only into real folders under its \
                     output folder (remove the link)",
                ),
            ));
        }
        if !meta.is_dir() {
            return Err(fail(
                &p,
                std::io::Error::new(
                    std::io::ErrorKind::InvalidInput,
                    "exists and is not a folder",
                ),
            ));
        }
    }
    Ok(p)
}

/// Creates the output folder `path` and its sub-folders `subs` ([`create_folder_in`]).
pub fn create_output_folders(path: &Path, subs: &[&str]) -> Result<(), WriteError> {
    create_folder_in(path, Path::new(""))?;
    for sub in subs {
        create_folder_in(path, Path::new(sub))?;
    }
    Ok(())
}

/// An exclusive advisory lock on a folder (`flock` on the folder itself: nothing is
/// created in it), held until dropped. Every command that reads, edits and writes back
/// a scene's files takes it first, so two editing processes run one after the other
/// instead of one losing the other's edit.
#[derive(Debug)]
pub struct FolderLock {
    _file: std::fs::File,
}

/// Takes [`FolderLock`] on `dir`, waiting for another holder to finish.
pub fn lock_folder(dir: &Path) -> Result<FolderLock, WriteError> {
    let fail = |source| WriteError {
        path: dir.to_path_buf(),
        source,
    };
    let file = std::fs::File::open(dir).map_err(fail)?;
    file.lock().map_err(fail)?;
    Ok(FolderLock { _file: file })
}

/// The largest text file (JSON, JSONL) read: far above any annotation, plan or case
/// list this tool writes.
pub const MAX_TEXT_FILE: u64 = 256 << 20;

/// Reads a text file the way every JSON input is read: a regular file only (a FIFO or a
/// device would block or never end; checked before it is opened), at most
/// [`MAX_TEXT_FILE`] bytes, UTF-8.
pub fn read_text(path: &Path) -> std::io::Result<String> {
    use std::io::Read as _;
    let meta = std::fs::metadata(path)?;
    if !meta.is_file() {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            "not a regular file (a folder, FIFO or device)",
        ));
    }
    let mut bytes = Vec::new();
    std::fs::File::open(path)?
        .take(MAX_TEXT_FILE + 1)
        .read_to_end(&mut bytes)?;
    if bytes.len() as u64 > MAX_TEXT_FILE {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!(
                "larger than {} MiB, more than any file of this kind",
                MAX_TEXT_FILE >> 20
            ),
        ));
    }
    String::from_utf8(bytes)
        .map_err(|_| std::io::Error::new(std::io::ErrorKind::InvalidData, "not UTF-8 text"))
}

/// An output location that would overwrite, or mix its files with, the files a command
/// reads: the command is refused before it writes anything.
#[derive(Debug, thiserror::Error)]
#[error("{flag} {out}: {reason}")]
pub struct OverlapError {
    /// The flag (or script step) that named the output.
    pub flag: String,
    pub out: PathBuf,
    pub reason: String,
}

/// What a command reads: a folder (everything under it is an input, e.g. a scene) or
/// one file.
#[derive(Clone, Copy, Debug)]
pub enum Input<'a> {
    Folder(&'a Path),
    File(&'a Path),
}

/// Refuses an output folder that is, contains or lies inside an input folder, or that
/// holds an input file (its files would overwrite the inputs, or land among them).
pub fn check_output_folder(flag: &str, out: &Path, inputs: &[Input]) -> Result<(), OverlapError> {
    let o = resolve(out);
    let refuse = |reason: String| OverlapError {
        flag: flag.to_string(),
        out: out.to_path_buf(),
        reason,
    };
    for input in inputs {
        match *input {
            Input::Folder(dir) => {
                let d = resolve(dir);
                let how = if o == d {
                    "is"
                } else if o.starts_with(&d) {
                    "lies inside"
                } else if d.starts_with(&o) {
                    "contains"
                } else {
                    continue;
                };
                return Err(refuse(format!(
                    "the output folder {how} the input folder {}; choose an output folder \
                     outside it",
                    dir.display()
                )));
            }
            Input::File(file) => {
                let f = resolve(file);
                if f.starts_with(&o) {
                    return Err(refuse(format!(
                        "the output folder holds the input file {}; choose another output \
                         folder",
                        file.display()
                    )));
                }
            }
        }
    }
    Ok(())
}

/// Refuses an output file that is an input file or lies inside an input folder.
pub fn check_output_file(flag: &str, out: &Path, inputs: &[Input]) -> Result<(), OverlapError> {
    let o = resolve(out);
    for input in inputs {
        let (p, what) = match *input {
            Input::Folder(d) => (d, "lies inside the input folder"),
            Input::File(f) => (f, "is the input file"),
        };
        if o.starts_with(resolve(p)) {
            return Err(OverlapError {
                flag: flag.to_string(),
                out: out.to_path_buf(),
                reason: format!("the output {what} {}; write it elsewhere", p.display()),
            });
        }
    }
    Ok(())
}

/// Refuses two outputs of one command that are one file (`plan --out X --rerun X`: the
/// second write would replace the first).
pub fn check_distinct_outputs(outputs: &[(&str, &Path)]) -> Result<(), OverlapError> {
    for (i, (flag, out)) in outputs.iter().enumerate() {
        let o = resolve(out);
        if let Some((other, _)) = outputs[..i].iter().find(|(_, p)| resolve(p) == o) {
            return Err(OverlapError {
                flag: flag.to_string(),
                out: out.to_path_buf(),
                reason: format!("is also the {other} output; give each output its own file"),
            });
        }
    }
    Ok(())
}

/// A path made absolute with its existing part's links resolved (the rest, not yet
/// created, normalised by its names): two spellings of one place compare equal.
pub fn resolve(path: &Path) -> PathBuf {
    use std::path::Component;
    let abs = if path.is_absolute() {
        path.to_path_buf()
    } else {
        std::env::current_dir()
            .unwrap_or_else(|_| PathBuf::from("/"))
            .join(path)
    };
    // The deepest ancestor that exists, canonicalised; the missing rest appended.
    let mut existing = abs.as_path();
    let mut rest = Vec::new();
    let base = loop {
        if let Ok(c) = std::fs::canonicalize(existing) {
            break c;
        }
        match (existing.parent(), existing.file_name()) {
            (Some(parent), Some(name)) => {
                rest.push(name.to_os_string());
                existing = parent;
            }
            // `..` or the root: resolve by names.
            _ => break existing.to_path_buf(),
        }
    };
    let mut out = PathBuf::new();
    for c in base
        .components()
        .chain(rest.iter().rev().map(|n| Component::Normal(n)))
    {
        match c {
            Component::ParentDir => {
                out.pop();
            }
            Component::CurDir => {}
            other => out.push(other.as_os_str()),
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn outputs_overlapping_inputs_are_refused_and_others_pass() {
        let dir = crate::scratch::tempdir().expect("tmp");
        let scene = dir.path().join("scene");
        std::fs::create_dir_all(&scene).expect("mkdir");
        let image = scene.join("color.png");
        std::fs::write(&image, b"x").expect("write");
        let inputs = [Input::Folder(&scene)];
        for (out, bad) in [
            (scene.clone(), true),
            (scene.join("das"), true),
            (scene.join("a/../b"), true),
            (dir.path().to_path_buf(), true),
            (scene.join("..").join("scene"), true),
            (dir.path().join("out"), false),
            (dir.path().join("scene2"), false),
        ] {
            let r = check_output_folder("--out", &out, &inputs);
            assert_eq!(r.is_err(), bad, "{}: {r:?}", out.display());
        }
        let files = [Input::File(&image)];
        assert!(check_output_folder("--out", &scene, &files).is_err());
        assert!(check_output_folder("--out", &scene.join("sub"), &files).is_ok());
        assert!(check_output_file("--out", &image, &files).is_err());
        assert!(check_output_file("--out", &scene.join("plan.json"), &inputs).is_err());
        assert!(check_output_file("--out", &dir.path().join("plan.json"), &inputs).is_ok());
        let e = check_output_folder("--out", &scene, &inputs).expect_err("same");
        assert!(e.to_string().contains("--out") && e.to_string().contains("input folder"));
    }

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

    #[cfg(unix)]
    #[test]
    fn a_planted_link_is_never_written_through() {
        let dir = crate::scratch::tempdir().expect("tmp");
        let victim = dir.path().join("victim.txt");
        std::fs::write(&victim, b"secret").expect("write");
        // A link at the final name: replaced by the file, the victim untouched.
        let out = dir.path().join("plan.json");
        std::os::unix::fs::symlink(&victim, &out).expect("link");
        write_atomic(&out, b"{}").expect("write");
        assert_eq!(std::fs::read(&victim).expect("read"), b"secret");
        assert!(
            !std::fs::symlink_metadata(&out)
                .expect("meta")
                .file_type()
                .is_symlink()
        );
        assert_eq!(std::fs::read(&out).expect("read"), b"{}");
        // Links at every temporary name the old scheme used (`.NAME.tmp<PID>`).
        let old_tmp = dir
            .path()
            .join(format!(".labels.json.tmp{}", std::process::id()));
        std::os::unix::fs::symlink(&victim, &old_tmp).expect("link");
        write_atomic(&dir.path().join("labels.json"), b"new").expect("write");
        assert_eq!(std::fs::read(&victim).expect("read"), b"secret");
        // A streamed write the same way.
        write_atomic_with(&out, |f| std::io::Write::write_all(f, b"[]")).expect("write");
        assert_eq!(std::fs::read(&victim).expect("read"), b"secret");
        // Copies refuse a link as their source.
        let e = copy_plain(&old_tmp, &dir.path().join("copy"), 1 << 20).expect_err("link");
        assert!(e.to_string().contains("symbolic link"), "{e}");
        assert!(!dir.path().join("copy").exists());
    }

    #[cfg(unix)]
    #[test]
    fn sub_folders_that_are_links_are_refused() {
        let dir = crate::scratch::tempdir().expect("tmp");
        let scene = dir.path().join("scene");
        std::fs::create_dir_all(&scene).expect("mkdir");
        let out = dir.path().join("out");
        std::fs::create_dir_all(&out).expect("mkdir");
        std::os::unix::fs::symlink(&scene, out.join("images")).expect("link");
        let e = create_folder_in(&out, Path::new("images")).expect_err("a link");
        assert!(e.to_string().contains("symbolic link"), "{e}");
        let e = create_folder_in(&out, Path::new("images/deeper")).expect_err("a link");
        assert!(e.to_string().contains("images"), "{e}");
        assert!(std::fs::read_dir(&scene).expect("ls").next().is_none());
        let made = create_folder_in(&out, Path::new("cases/a")).expect("real folders");
        assert!(is_real_folder(&made));
        // The output folder itself may be a link the user chose.
        let alias = dir.path().join("alias");
        std::os::unix::fs::symlink(&out, &alias).expect("link");
        create_output_folders(&alias, &["cases"]).expect("a chosen link");
    }

    #[test]
    fn one_file_named_as_two_outputs_is_refused() {
        let dir = crate::scratch::tempdir().expect("tmp");
        let a = dir.path().join("x");
        let b = dir.path().join("sub/../x");
        let e = check_distinct_outputs(&[("--out", &a), ("--rerun", &b)]).expect_err("same");
        assert!(
            e.to_string().contains("--rerun") && e.to_string().contains("--out"),
            "{e}"
        );
        assert!(
            check_distinct_outputs(&[("--out", &a), ("--rerun", &dir.path().join("y"))]).is_ok()
        );
    }

    #[test]
    fn a_folder_lock_serialises_two_holders() {
        let dir = crate::scratch::tempdir().expect("tmp");
        let held = lock_folder(dir.path()).expect("lock");
        let file = std::fs::File::open(dir.path()).expect("open");
        assert!(matches!(
            file.try_lock(),
            Err(std::fs::TryLockError::WouldBlock)
        ));
        drop(held);
        assert!(file.try_lock().is_ok());
    }
}
