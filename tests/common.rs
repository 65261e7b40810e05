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

/// Says that a check is skipped and why where `cargo test` shows it (written past the
/// test harness's output capture), counted: "skipped (2 in export): …". CI sets the
/// `OPTIWORLD_REQUIRE_*` variables, under which nothing is skipped but fails instead.
pub fn skipped(why: &str) {
    use std::io::Write as _;
    static COUNT: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let n = COUNT.fetch_add(1, std::sync::atomic::Ordering::SeqCst) + 1;
    let binary = std::env::current_exe()
        .ok()
        .and_then(|p| p.file_stem().map(|s| s.to_string_lossy().into_owned()))
        .map(|s| {
            s.rsplit_once('-')
                .map_or(s.clone(), |(name, _)| name.to_string())
        })
        .unwrap_or_default();
    let _ = writeln!(std::io::stderr(), "skipped ({n} in {binary}): {why}");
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
            skipped("OPTIWORLD_MOSD_DIR is not set (the mOSD learn set)");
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

/// The Motorcycle frame as an RGB-D pair: the left image and the depth from the
/// disparity, Z = f·B / (d + doffs) in millimetres (16-bit PNG; `inf` disparity = 0).
/// `None` (or a failure under `OPTIWORLD_REQUIRE_REAL_FRAMES`) where scikit-image is
/// not installed.
pub fn motorcycle(dir: &Path) -> Option<(PathBuf, PathBuf)> {
    let out = std::process::Command::new("python3")
        .args([
            "-c",
            "import os, skimage; print(os.path.join(os.path.dirname(skimage.__file__), 'data'))",
        ])
        .output();
    let data = match out {
        Ok(o) if o.status.success() => PathBuf::from(String::from_utf8_lossy(&o.stdout).trim()),
        _ => {
            assert!(
                std::env::var("OPTIWORLD_REQUIRE_REAL_FRAMES").is_err(),
                "scikit-image (the Motorcycle frame) is required here"
            );
            skipped("scikit-image is not installed (the Motorcycle frame)");
            return None;
        }
    };
    let color = data.join("motorcycle_left.png");
    let disp = data.join("motorcycle_disp.npz");
    let mut npz = npyz::npz::NpzArchive::open(&disp).expect("motorcycle_disp.npz");
    let arr = npz.by_name("arr_0").expect("read").expect("arr_0");
    let shape = arr.shape().to_vec();
    let d: Vec<f32> = arr.into_vec().expect("f32");
    let (h, w) = (shape[0] as u32, shape[1] as u32);
    let (f, baseline_mm, doffs) = (994.978f32, 193.001f32, 31.086f32);
    let depth: Vec<u16> = d
        .iter()
        .map(|&d| {
            if d.is_finite() {
                (f * baseline_mm / (d + doffs)).round().clamp(0.0, 65535.0) as u16
            } else {
                0
            }
        })
        .collect();
    let depth_path = dir.join("depth.png");
    image::ImageBuffer::<image::Luma<u16>, _>::from_raw(w, h, depth)
        .expect("size")
        .save(&depth_path)
        .expect("depth png");
    Some((color, depth_path))
}

/// The Motorcycle frame imported as a user imports it (`import rgbd` with its camera)
/// into `dir/motorcycle`; `None` as [`motorcycle`] says.
pub fn motorcycle_scene(dir: &Path) -> Option<PathBuf> {
    let (color, depth) = motorcycle(dir)?;
    let scene = dir.join("motorcycle");
    let s = |p: &Path| p.to_str().expect("utf8").to_string();
    let (ok, _, err) = run(&[
        "import",
        "rgbd",
        "--color",
        &s(&color),
        "--depth",
        &s(&depth),
        "--depth-scale",
        "1000",
        "--fx",
        "994.978",
        "--fy",
        "994.978",
        "--cx",
        "311.193",
        "--cy",
        "254.877",
        "--out",
        &s(&scene),
    ]);
    assert!(ok, "import rgbd: {err}");
    Some(scene)
}

/// The label of the largest labelled object on an mOSD frame (labels 10·k + part), by
/// its valid pixels; `None` without objects.
pub fn largest_object(scene: &optiworld::Scene) -> Option<u16> {
    let mut counts = std::collections::BTreeMap::<u16, usize>::new();
    for (k, &l) in scene.label_map.iter().enumerate() {
        if l >= 10 && scene.valid[k] {
            *counts.entry(l).or_default() += 1;
        }
    }
    counts
        .into_iter()
        .max_by_key(|&(l, n)| (n, l))
        .map(|(l, _)| l)
}

/// A goal on the table for `object`: a table pixel whose 81×81 window is all table,
/// about 150 pixels from the object's mean pixel.
pub fn table_goal(scene: &optiworld::Scene, object: u16) -> Option<[u32; 2]> {
    let (w, h) = (scene.width as i64, scene.height as i64);
    let table = |u: i64, v: i64| {
        u >= 0 && v >= 0 && u < w && v < h && {
            let k = (v * w + u) as usize;
            scene.valid[k] && (1..10).contains(&scene.label_map[k])
        }
    };
    let (mut su, mut sv, mut n) = (0i64, 0i64, 0i64);
    for (k, &l) in scene.label_map.iter().enumerate() {
        if l == object {
            su += k as i64 % w;
            sv += k as i64 / w;
            n += 1;
        }
    }
    let (cu, cv) = (su / n.max(1), sv / n.max(1));
    let mut best: Option<(i64, [u32; 2])> = None;
    for v in (40..h - 40).step_by(8) {
        for u in (40..w - 40).step_by(8) {
            let all_table = (-40..=40)
                .step_by(5)
                .all(|dv| (-40..=40).step_by(5).all(|du| table(u + du, v + dv)));
            if !all_table {
                continue;
            }
            let d = (((u - cu).pow(2) + (v - cv).pow(2)) as f64).sqrt() as i64;
            let score = (d - 150).abs();
            if best.is_none_or(|(s, _)| score < s) {
                best = Some((score, [u as u32, v as u32]));
            }
        }
    }
    best.map(|(_, p)| p)
}

/// Checks a DaS input folder as DaS's `demo.py` takes it: `first_frame.png` (720×480),
/// `tracking.mp4` (49 frames of 720×480, as DaS's loader reads it), a non-empty one-line
/// `prompt.txt`, and `das_command.txt` naming both files.
pub fn das_inputs_load(dir: &Path) -> Result<(), String> {
    let first =
        image::open(dir.join("first_frame.png")).map_err(|e| format!("first_frame.png: {e}"))?;
    if (first.width(), first.height()) != (720, 480) {
        return Err(format!(
            "first_frame.png is {}×{}",
            first.width(),
            first.height()
        ));
    }
    let video = optiworld::export::video::read_mp4(&dir.join("tracking.mp4"))
        .map_err(|e| format!("tracking.mp4: {e}"))?;
    if (video.width, video.height, video.frames.len()) != (720, 480, 49) {
        return Err(format!(
            "tracking.mp4: {}×{} with {} frames",
            video.width,
            video.height,
            video.frames.len()
        ));
    }
    let prompt =
        std::fs::read_to_string(dir.join("prompt.txt")).map_err(|e| format!("prompt.txt: {e}"))?;
    if prompt.trim().is_empty() || prompt.trim().contains('\n') {
        return Err(format!("prompt.txt is not one line: {prompt:?}"));
    }
    let command = std::fs::read_to_string(dir.join("das_command.txt"))
        .map_err(|e| format!("das_command.txt: {e}"))?;
    for f in ["first_frame.png", "tracking.mp4"] {
        if !command.contains(f) {
            return Err(format!("das_command.txt does not name {f}"));
        }
    }
    Ok(())
}

/// Adds a label called `name` (no role or risk given) to `scene`; its id.
pub fn add_label(scene: &mut optiworld::synth::SynthScene, name: &str) -> u16 {
    let id = scene.labels.iter().map(|l| l.id).max().unwrap_or(0) + 1;
    scene.labels.push(optiworld::scene::Label {
        id,
        name: name.into(),
        role: None,
        risk: None,
    });
    id
}

/// The teaser with a partition between the cup and its goal, 2 cm thick, wider than the
/// workspace and higher than its head room, seen from a camera at `eye` looking down at
/// the table; the partition's label id.
pub fn partitioned_teaser(eye: optiworld::math::Vec3) -> (optiworld::synth::SynthScene, u16) {
    use optiworld::math::{Mat3, Vec3};
    use optiworld::synth::raycast::{Camera, Primitive, Shape, Texture};
    let mut s = optiworld::synth::catalog::teaser(optiworld::synth::catalog::DEFAULT_SIZE);
    let id = add_label(&mut s, "partition");
    s.primitives.push(Primitive {
        shape: Shape::Cuboid {
            center: Vec3::new(0.2, 0.6, 1.4),
            half: Vec3::new(0.01, 0.62, 0.65),
            world_from_local: Mat3::identity(),
        },
        label: id,
        color: [180, 180, 175],
        texture: Texture::Plain,
    });
    let (w, h) = optiworld::synth::catalog::DEFAULT_SIZE;
    s.camera = Camera::look_at(eye, Vec3::new(0.2, 0.5, 0.75), 70.0, w, h);
    (s, id)
}
