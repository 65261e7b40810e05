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
}
