//! Helpers shared by the integration tests.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::Command;

/// The bundled scenes folder.
pub fn scenes() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scenes")
}

/// Runs the `optiworld` binary; returns (success, stdout, stderr).
pub fn run(args: &[&str]) -> (bool, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_optiworld"))
        .args(args)
        .output()
        .expect("spawn optiworld");
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// Runs and expects failure whose stderr contains all of `needles`.
pub fn run_fails_with(args: &[&str], needles: &[&str]) {
    let (ok, out, err) = run(args);
    assert!(!ok, "expected failure for {args:?}, got success: {out}");
    assert!(
        !err.contains("panicked"),
        "panic instead of an error: {err}"
    );
    for n in needles {
        assert!(
            err.contains(n),
            "error for {args:?} should mention {n:?}: {err}"
        );
    }
}

/// Copies a folder (shallow, files only).
pub fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).expect("mkdir");
    for e in std::fs::read_dir(from).expect("read_dir") {
        let e = e.expect("entry");
        if e.path().is_file() {
            std::fs::copy(e.path(), to.join(e.file_name())).expect("copy");
        }
    }
}

/// Serves one HTTP request on localhost (the URL is returned): reads the request, sends
/// its body to the receiver, then lets `respond` write whatever answer it likes.
pub fn serve_http(
    respond: impl FnOnce(&mut std::net::TcpStream) + Send + 'static,
) -> (String, std::sync::mpsc::Receiver<String>) {
    use std::io::{BufRead, BufReader, Read};
    let listener = std::net::TcpListener::bind("127.0.0.1:0").expect("bind");
    let url = format!("http://{}/v1", listener.local_addr().expect("addr"));
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let Ok((mut stream, _)) = listener.accept() else {
            return;
        };
        let mut reader = BufReader::new(stream.try_clone().expect("clone"));
        let mut length = 0usize;
        let mut line = String::new();
        loop {
            line.clear();
            if reader.read_line(&mut line).unwrap_or(0) == 0 || line.trim().is_empty() {
                break;
            }
            if let Some(v) = line.to_ascii_lowercase().strip_prefix("content-length:") {
                length = v.trim().parse().unwrap_or(0);
            }
        }
        let mut body = vec![0u8; length];
        let _ = reader.read_exact(&mut body);
        let _ = tx.send(String::from_utf8_lossy(&body).into_owned());
        respond(&mut stream);
    });
    (url, rx)
}

/// Loads a dataset folder the way DaS's dataset code does (`training/dataset.py`,
/// `testing/evaluation.py`): `prompt.txt`, `videos.txt`, `trackings.txt` and `images.txt`
/// read as stripped non-empty lines, their counts equal, every listed file present and
/// readable, every video and tracking video 49 frames of 720×480, every image 720×480.
/// Returns the number of samples.
pub fn das_loader(root: &Path) -> Result<usize, String> {
    let lines = |name: &str| -> Result<Vec<String>, String> {
        let text = std::fs::read_to_string(root.join(name)).map_err(|e| format!("{name}: {e}"))?;
        Ok(text
            .lines()
            .map(|l| l.trim().to_string())
            .filter(|l| !l.is_empty())
            .collect())
    };
    let prompts = lines("prompt.txt")?;
    let videos = lines("videos.txt")?;
    let trackings = lines("trackings.txt")?;
    let images = lines("images.txt")?;
    let n = prompts.len();
    if [videos.len(), trackings.len(), images.len()] != [n; 3] {
        return Err(format!(
            "counts differ: {n} prompts, {} videos, {} trackings, {} images",
            videos.len(),
            trackings.len(),
            images.len()
        ));
    }
    for v in videos.iter().chain(&trackings) {
        let d = optiworld::export::video::read_mp4(&root.join(v)).map_err(|e| e.to_string())?;
        if (d.width, d.height, d.frames.len()) != (720, 480, 49) {
            return Err(format!(
                "{v}: {}×{} with {} frames",
                d.width,
                d.height,
                d.frames.len()
            ));
        }
    }
    for i in &images {
        let img = image::open(root.join(i)).map_err(|e| format!("{i}: {e}"))?;
        if (img.width(), img.height()) != (720, 480) {
            return Err(format!("{i}: {}×{}", img.width(), img.height()));
        }
    }
    Ok(n)
}

/// The mOSD learn set's folder (`OPTIWORLD_MOSD_DIR`), or `None` (the test says it is
/// skipped) when it is not there; with `OPTIWORLD_REQUIRE_MOSD=1` a missing set fails.
pub fn learn_set() -> Option<PathBuf> {
    match std::env::var_os("OPTIWORLD_MOSD_DIR").map(PathBuf::from) {
        Some(d) if d.is_dir() => Some(d),
        _ => {
            assert!(
                std::env::var_os("OPTIWORLD_REQUIRE_MOSD").is_none(),
                "OPTIWORLD_REQUIRE_MOSD is set but OPTIWORLD_MOSD_DIR names no folder"
            );
            eprintln!("skipped: OPTIWORLD_MOSD_DIR is not set (the mOSD learn set)");
            None
        }
    }
}

/// The learn set's PCL clouds (`*.pcd`), sorted by name.
pub fn learn_files(set: &Path) -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(set)
        .expect("ls")
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|e| e == "pcd"))
        .collect();
    files.sort();
    files
}
