//! Entry points for the fuzz targets (`fuzz/`) and for their regression replays
//! (`tests/fuzz_regressions.rs`): each feeds raw bytes to one importer the way a user's
//! file reaches it — written to a file and read through the importer's public function —
//! so the replay under stable `cargo test` runs exactly what the fuzzer ran.
//!
//! An importer may refuse any input with an error; it must never panic, hang or
//! allocate beyond the decode budget ([`crate::scene::limits`]).

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use crate::scene::Intrinsics;

/// The importers that take files from outside.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Importer {
    /// `scene.json`, `annotation.json`, MoGe's `fov.json` and Open3D's
    /// `intrinsic.json`, chosen by the first byte (the rest is the file).
    SceneJson,
    /// A headless script (`view --script`).
    Script,
    /// A MoGe `points.exr` point map.
    Exr,
    /// The first image (PNG/JPEG, format guessed as the scene loader does) and the label
    /// maps (palettised or 16-bit id PNG, binary mask PNG).
    Image,
    /// A 16-bit depth PNG of an RGB-D import.
    DepthPng,
    /// SAM-style `masks.npy` (N×H×W booleans).
    Npy,
    /// A point cloud (`.ply`, ASCII or binary).
    Ply,
    /// A SpatialTrackerV2 result (`.npz`).
    Npz,
    /// A generated video (H.264 in MP4), as `evaluate --video` reads it.
    Mp4,
    /// The VLM server's HTTP response, as the role client parses it.
    Http,
    /// A dataset case list (`cases.jsonl`).
    Cases,
    /// A `plan.json` (`evaluate --plan`, `export das --plan`).
    Plan,
    /// A PCL point cloud (`.pcd`: ascii, binary or binary_compressed), as `import pcd`
    /// reads it.
    Pcd,
    /// The text rules: a label name, the moved object's name and an instruction, one per
    /// line, through the vocabulary, WordNet, the instruction parser and the role rules
    /// (names and instructions over their limits are refused as the product refuses them).
    Text,
}

impl Importer {
    /// Every importer, with the fuzz target's name.
    pub const ALL: [(Importer, &'static str); 14] = [
        (Importer::SceneJson, "scene_json"),
        (Importer::Script, "script"),
        (Importer::Exr, "exr"),
        (Importer::Image, "image"),
        (Importer::DepthPng, "depth_png"),
        (Importer::Npy, "npy"),
        (Importer::Ply, "ply"),
        (Importer::Npz, "npz"),
        (Importer::Mp4, "mp4"),
        (Importer::Http, "http"),
        (Importer::Cases, "cases"),
        (Importer::Plan, "plan"),
        (Importer::Text, "text_rules"),
        (Importer::Pcd, "pcd"),
    ];

    /// The importer a fuzz target name stands for.
    pub fn from_name(name: &str) -> Option<Importer> {
        Self::ALL.iter().find(|(_, n)| *n == name).map(|(i, _)| *i)
    }

    /// The file name the bytes are written to (extensions matter to some readers).
    fn file_name(self, selector: u8) -> &'static str {
        match self {
            Importer::SceneJson => match selector % 4 {
                0 => "scene.json",
                1 => "annotation.json",
                2 => "fov.json",
                _ => "intrinsic.json",
            },
            Importer::Script => "script.json",
            Importer::Exr => "points.exr",
            Importer::Image => "image.png",
            Importer::DepthPng => "depth.png",
            Importer::Npy => "masks.npy",
            Importer::Ply => "cloud.ply",
            Importer::Npz => "tracks.npz",
            Importer::Mp4 => "tracking.mp4",
            Importer::Http => "response.http",
            Importer::Cases => "cases.jsonl",
            Importer::Plan => "plan.json",
            Importer::Text => "names.txt",
            Importer::Pcd => "cloud.pcd",
        }
    }
}

/// The decode budget while fuzzing: 64 MiB, far below libFuzzer's 2 GiB RSS limit, so
/// an input that passes the budget check but then needs a few copies still fits.
pub const FUZZ_DECODE_BUDGET: u64 = 64 << 20;

/// The image size the seeds have and the size-checked importers expect (the camera of
/// the depth PNG, the masks' H×W): other sizes are refused after decoding.
pub const SEED_SIZE: (usize, usize) = (8, 6);

/// One folder per process and thread for the files the bytes are written to (tests
/// feed from several threads at once; one file each).
fn work_dir() -> PathBuf {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    static NEXT: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    thread_local! {
        static THREAD: usize = NEXT.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    }
    let root = DIR.get_or_init(|| {
        crate::scene::limits::set_decode_budget(FUZZ_DECODE_BUDGET);
        std::env::temp_dir().join(format!("optiworld-fuzz-{}", std::process::id()))
    });
    let dir = root.join(format!("t{}", THREAD.with(|t| *t)));
    let _ = std::fs::create_dir_all(&dir);
    dir
}

/// What an importer said when it refused a file (its error, as a user reads it).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct Refused(pub String);

/// Why the seed corpus could not be written.
#[derive(Debug, thiserror::Error)]
pub enum SeedError {
    #[error("{path}: {why}")]
    Write { path: PathBuf, why: String },
    #[error(transparent)]
    Scene(#[from] crate::scene::SceneError),
    #[error(transparent)]
    Tracks(#[from] crate::tracks::TrackError),
}

/// Feeds `data` to `importer`. `Ok` with a short description of what was read, or the
/// importer's refusal; a panic here is a bug.
pub fn feed(importer: Importer, data: &[u8]) -> Result<String, Refused> {
    let (selector, body) = match importer {
        Importer::SceneJson => match data.split_first() {
            Some((s, rest)) => (*s, rest),
            None => return Err(Refused("empty".into())),
        },
        Importer::Text => return text_rules(data),
        _ => (0, data),
    };
    let path = work_dir().join(importer.file_name(selector));
    std::fs::write(&path, body).map_err(|e| Refused(format!("{}: {e}", path.display())))?;
    let text = |e: &dyn std::fmt::Display| Refused(e.to_string());
    let k = Intrinsics::from_fov_deg(60.0, 45.0, SEED_SIZE.0 as u32, SEED_SIZE.1 as u32);
    match importer {
        Importer::SceneJson => match selector % 4 {
            0 => crate::scene::manifest::Manifest::load(&path)
                .map(|m| format!("manifest {m:?}"))
                .map_err(|e| text(&e)),
            1 => crate::scene::Annotation::load(&path)
                .map(|a| format!("annotation, {} goals", a.goals.len()))
                .map_err(|e| text(&e)),
            2 => crate::scene::moge::read_fov_json(&path, SEED_SIZE.0 as u32, SEED_SIZE.1 as u32)
                .map(|k| format!("fov {:.1}x{:.1}", k.fov_x(), k.fov_y()))
                .map_err(|e| text(&e)),
            _ => crate::scene::rgbd::read_open3d_intrinsics(&path)
                .map(|k| format!("intrinsics {}x{}", k.width, k.height))
                .map_err(|e| text(&e)),
        },
        Importer::Script => crate::editing::script::Script::load(&path)
            .map(|s| format!("script, {} steps", s.steps.len()))
            .map_err(|e| text(&e)),
        Importer::Exr => crate::scene::exr_io::read_points_exr(&path)
            .map(|(w, h, _)| format!("points {w}x{h}"))
            .map_err(|e| text(&e)),
        Importer::Image => {
            let rgb = crate::scene::read_rgb(&path).map(|i| i.dimensions());
            let raw = crate::scene::masks::read_png_raw(&path).map(|(w, h, _)| (w, h));
            let ids = crate::scene::masks::read_id_png(&path).map(|m| m.width);
            let binary = crate::scene::masks::read_binary_png(&path).map(|(w, h, _)| (w, h));
            let any = rgb.is_ok() || raw.is_ok() || ids.is_ok() || binary.is_ok();
            let summary = format!(
                "rgb {:?}, raw {:?}, ids {:?}, binary {:?}",
                rgb.map_err(|e| e.to_string()),
                raw.map_err(|e| e.to_string()),
                ids.map_err(|e| e.to_string()),
                binary.map_err(|e| e.to_string())
            );
            if any {
                Ok(summary)
            } else {
                Err(Refused(summary))
            }
        }
        Importer::DepthPng => crate::scene::rgbd::depth_png_to_points(&path, 1000.0, &k)
            .map(|(w, h, _)| format!("depth {w}x{h}"))
            .map_err(|e| text(&e)),
        Importer::Npy => crate::scene::masks::read_npy_masks(&path, SEED_SIZE.0, SEED_SIZE.1)
            .map(|m| format!("masks {}x{}", m.width, m.height))
            .map_err(|e| text(&e)),
        Importer::Ply => crate::scene::ply::read_ply(&path)
            .map(|c| format!("{} points", c.points.len()))
            .map_err(|e| text(&e)),
        Importer::Npz => crate::tracks::spatracker::Tracks::load(&path)
            .map(|t| format!("tracks {}x{}", t.frames, t.points))
            .map_err(|e| text(&e)),
        Importer::Mp4 => crate::export::video::read_mp4(&path)
            .map(|v| format!("video {}x{}, {} frames", v.width, v.height, v.frames.len()))
            .map_err(|e| text(&e)),
        Importer::Http => crate::http::read_response(std::io::Cursor::new(body))
            .map(|r| format!("HTTP {}, {} body bytes", r.status, r.body.len()))
            .map_err(|e| text(&e)),
        Importer::Cases => crate::export::batch::read_cases(&path)
            .map(|c| format!("{} cases", c.len()))
            .map_err(|e| text(&e)),
        Importer::Plan => crate::plan::Plan::load(&path)
            .map(|p| format!("plan, {} frames", p.frames.len()))
            .map_err(|e| text(&e)),
        Importer::Text => text_rules(body),
        Importer::Pcd => crate::scene::pcd::read_pcd(&path)
            .map(|c| {
                let k = crate::scene::pcd::recover_intrinsics(&c);
                format!("{}x{} cloud, intrinsics {}", c.width, c.height, k.is_some())
            })
            .map_err(|e| text(&e)),
    }
}

/// [`Importer::Text`]: every text rule on a label name, an object name and an
/// instruction (the first three lines of `data`).
fn text_rules(data: &[u8]) -> Result<String, Refused> {
    let text = String::from_utf8_lossy(data);
    let mut lines = text.splitn(3, '\n');
    let label = lines.next().unwrap_or("");
    let object = lines.next().unwrap_or("");
    let instruction = lines.next().unwrap_or("");
    for name in [label, object] {
        crate::scene::labels::check_name_length(name).map_err(|e| Refused(e.to_string()))?;
    }
    let chars = instruction.chars().count();
    if chars > crate::scene::annotation::MAX_INSTRUCTION_CHARS {
        return Err(Refused(format!("instruction of {chars} characters")));
    }
    let group = crate::scene::vocabulary::classify(label).map(|m| m.group);
    let _ = crate::scene::vocabulary::wordnet_head(label);
    let intent = crate::world::instruction::Intent::parse(instruction);
    let role = crate::world::roles::rule_with(label, object, instruction, &intent);
    let liquid = crate::world::instruction::carries_liquid(object, instruction);
    let tilt = crate::world::instruction::asks_to_tilt(instruction);
    Ok(format!(
        "{group:?} {:?} liquid {liquid} tilt {tilt}",
        role.role
    ))
}

/// Writes a small seed corpus, `dir/<target>/<n>`: valid files of every kind, made by
/// the project's own writers (the formats the real tools write) and small, so the
/// fuzzer mutates headers rather than megabytes of samples. Every seed must be accepted
/// by [`feed`] (the replay test checks it).
pub fn write_seeds(dir: &Path) -> Result<usize, SeedError> {
    let scratch = crate::scratch::tempdir().map_err(|e| io(dir, &e))?;
    let tmp = scratch.path();
    let (w, h) = SEED_SIZE;
    let k = Intrinsics::from_fov_deg(60.0, 45.0, w as u32, h as u32);
    let mut files = json_seeds(tmp, &k)?;
    files.extend(raster_seeds(tmp, &k)?);
    files.push(tracks_seed(tmp, &k)?);
    files.extend(batch_seeds(tmp)?);
    files.extend(text_seeds(tmp)?);
    files.extend(pcd_seeds(tmp)?);
    for (i, (target, path, prefix)) in files.iter().enumerate() {
        let mut bytes = prefix.map(|b| vec![b]).unwrap_or_default();
        bytes.extend(std::fs::read(path).map_err(|e| io(path, &e))?);
        let d = dir.join(target);
        std::fs::create_dir_all(&d).map_err(|e| io(&d, &e))?;
        let p = d.join(format!("seed-{i:02}"));
        std::fs::write(&p, bytes).map_err(|e| io(&p, &e))?;
    }
    Ok(files.len())
}

/// Small organised clouds in the three encodings, with colour and labels.
fn pcd_seeds(tmp: &Path) -> Result<Vec<SeedFile>, SeedError> {
    let mut out = Vec::new();
    for (k, (name, bytes)) in crate::scene::pcd::sample_files().into_iter().enumerate() {
        let p = tmp.join(format!("cloud-{k}-{name}.pcd"));
        std::fs::write(&p, bytes).map_err(|e| io(&p, &e))?;
        out.push(("pcd", p, None));
    }
    Ok(out)
}

/// Label names, object names and instructions of the kinds the role rules read.
fn text_seeds(tmp: &Path) -> Result<Vec<SeedFile>, SeedError> {
    let texts = [
        "laptop\ncup of water\nMove the cup of water to the other side of the laptop.",
        "set of kitchen knives\nmug of tea\nPut the mug next to the sink without spilling.",
        "chest of drawers\nvase\nplace the vase on top of the chest of drawers",
        "oil-filled radiator\nbook\nslide the book away from the radiator, avoid the candle",
        "space heater\nempty glass\nbring the glass to the shelf",
    ];
    let mut out = Vec::new();
    for (i, t) in texts.iter().enumerate() {
        let p = tmp.join(format!("names-{i}.txt"));
        std::fs::write(&p, t).map_err(|e| io(&p, &e))?;
        out.push(("text_rules", p, None));
    }
    Ok(out)
}

/// A seed file: the fuzz target it feeds, the file, and the selector byte prepended (the
/// `scene_json` target reads its first byte as which JSON format follows).
type SeedFile = (&'static str, PathBuf, Option<u8>);

fn io(p: &Path, e: &dyn std::fmt::Display) -> SeedError {
    SeedError::Write {
        path: p.to_path_buf(),
        why: e.to_string(),
    }
}

fn scene_err(e: crate::scene::SceneError) -> SeedError {
    SeedError::Scene(e)
}

/// JSON seeds: a bundled-style manifest and annotation, fov.json, Open3D intrinsics and
/// a headless script.
fn json_seeds(tmp: &Path, k: &Intrinsics) -> Result<Vec<SeedFile>, SeedError> {
    let mut out = Vec::new();
    // JSON: a bundled-style manifest and annotation, fov.json, Open3D intrinsics, script.
    let manifest = tmp.join("scene.json");
    crate::scene::manifest::Manifest::moge_default()
        .save(&manifest)
        .map_err(scene_err)?;
    out.push(("scene_json", manifest.clone(), Some(0)));
    let ann = tmp.join("annotation.json");
    let mut a = crate::scene::Annotation::default();
    a.goals.push(crate::scene::Goal {
        pixel: Some([3, 2]),
        point: Some([0.1, 0.0, 1.0]),
    });
    a.save(&ann).map_err(scene_err)?;
    out.push(("scene_json", ann.clone(), Some(1)));
    let fov = tmp.join("fov.json");
    std::fs::write(&fov, br#"{"fov_x": 60.00, "fov_y": 45.00}"#).map_err(|e| io(&fov, &e))?;
    out.push(("scene_json", fov.clone(), Some(2)));
    let intr = tmp.join("intrinsic.json");
    crate::scene::rgbd::write_open3d_intrinsics(&intr, k).map_err(scene_err)?;
    out.push(("scene_json", intr.clone(), Some(3)));
    let script = tmp.join("script.json");
    std::fs::write(
        &script,
        br#"{"size": [320, 240], "timeout_s": 30, "steps": [
            {"select_object": 1}, {"set_goal": {"pixel": [10, 20]}},
            {"paint": {"points": [[1, 2], [3, 4]], "radius": 5}},
            {"set": {"safe": 1.5}}, {"variant": "full"}, {"camera": {"yaw": 10, "pitch": 20}},
            {"sweep": {"name": "safe", "start": 0, "stop": 3, "steps": 3}},
            "wait_plan", {"screenshot": "a"}, "quit"]}"#,
    )
    .map_err(|e| io(&script, &e))?;
    out.push(("script", script.clone(), None));
    Ok(out)
}

/// Point maps, images, masks and clouds.
fn raster_seeds(tmp: &Path, k: &Intrinsics) -> Result<Vec<SeedFile>, SeedError> {
    let (w, h) = SEED_SIZE;
    let points: Vec<[f32; 3]> = (0..w * h)
        .map(|i| {
            let (u, v) = ((i % w) as f32 + 0.5, (i / w) as f32 + 0.5);
            let z = if i % 7 == 3 {
                f32::INFINITY
            } else {
                1.0 + 0.01 * v
            };
            let ray = k.ray(u, v);
            [ray.x * z, ray.y * z, z]
        })
        .collect();
    let ids: Vec<u16> = (0..w * h).map(|i| ((i % w) / 3) as u16).collect();
    let mut out = Vec::new();
    let exr = tmp.join("points.exr");
    crate::scene::exr_io::write_points_exr(&exr, w, h, &points).map_err(scene_err)?;
    out.push(("exr", exr.clone(), None));
    let rgb = image::RgbImage::from_fn(w as u32, h as u32, |x, y| {
        image::Rgb([(x * 30) as u8, (y * 40) as u8, 128])
    });
    let jpg = tmp.join("image.jpg");
    rgb.save(&jpg).map_err(|e| io(&jpg, &e))?;
    out.push(("image", jpg.clone(), None));
    let pal = tmp.join("labels.png");
    crate::scene::masks::write_palettised_png(&pal, w, h, &ids).map_err(scene_err)?;
    out.push(("image", pal.clone(), None));
    let id16 = tmp.join("ids16.png");
    image::ImageBuffer::<image::Luma<u16>, Vec<u16>>::from_fn(w as u32, h as u32, |x, y| {
        image::Luma([ids[y as usize * w + x as usize]])
    })
    .save(&id16)
    .map_err(|e| io(&id16, &e))?;
    out.push(("image", id16.clone(), None));
    out.push(("depth_png", id16.clone(), None));
    let binary = tmp.join("mask.png");
    image::GrayImage::from_fn(w as u32, h as u32, |x, _| {
        image::Luma([if x < 4 { 255 } else { 0 }])
    })
    .save(&binary)
    .map_err(|e| io(&binary, &e))?;
    out.push(("image", binary.clone(), None));
    let npy = tmp.join("masks.npy");
    let masks: Vec<Vec<bool>> = (0..2u16)
        .map(|m| ids.iter().map(|&i| i == m).collect())
        .collect();
    crate::scene::masks::write_npy_masks(&npy, w, h, &masks).map_err(scene_err)?;
    out.push(("npy", npy.clone(), None));
    let cloud = crate::scene::ply::PointCloud {
        points: points
            .iter()
            .copied()
            .filter(crate::math::is_finite3)
            .take(6)
            .collect(),
        colors: Some(vec![[200, 100, 50]; 6]),
    };
    for (name, binary) in [("ascii.ply", false), ("binary.ply", true)] {
        let ply = tmp.join(name);
        crate::scene::ply::write_ply(&ply, &cloud, binary).map_err(scene_err)?;
        out.push(("ply", ply.clone(), None));
    }
    Ok(out)
}

/// A short video as the DaS export writes it, two HTTP responses (sized and chunked), a
/// case list and a plan.
fn batch_seeds(tmp: &Path) -> Result<Vec<SeedFile>, SeedError> {
    let mut out = Vec::new();
    let (w, h) = (32usize, 16usize);
    let frames: Vec<Vec<u8>> = (0..3)
        .map(|t| (0..w * h * 3).map(|i| ((i + 40 * t) % 251) as u8).collect())
        .collect();
    let mp4 = tmp.join("tracking.mp4");
    crate::export::video::write_mp4(&mp4, w, h, 8, &frames).map_err(|e| io(&mp4, &e))?;
    out.push(("mp4", mp4, None));
    let body = r#"{"choices":[{"message":{"content":"{\"labels\":[]}"}}]}"#;
    let sized = tmp.join("sized.http");
    let text = format!(
        "HTTP/1.1 200 OK\r\nContent-Type: application/json\r\nContent-Length: {}\r\n\r\n{body}",
        body.len()
    );
    std::fs::write(&sized, text).map_err(|e| io(&sized, &e))?;
    out.push(("http", sized, None));
    let chunked = tmp.join("chunked.http");
    let (a, b) = body.split_at(10);
    let text = format!(
        "HTTP/1.1 200 OK\r\nTransfer-Encoding: chunked\r\n\r\n{:x}\r\n{a}\r\n{:x}\r\n{b}\r\n0\r\n\r\n",
        a.len(),
        b.len()
    );
    std::fs::write(&chunked, text).map_err(|e| io(&chunked, &e))?;
    out.push(("http", chunked, None));
    let cases = tmp.join("cases.jsonl");
    let list: Vec<crate::export::batch::Case> = (0..2)
        .map(|g| {
            let set = vec![format!("safe={g}")];
            crate::export::batch::Case {
                id: crate::export::batch::case_id("teaser", "00ff", g, crate::Variant::Full, &set),
                scene: PathBuf::from("scenes/teaser"),
                scene_name: "teaser".into(),
                scene_hash: "00ff".into(),
                goal_index: g,
                variant: crate::Variant::Full,
                set,
            }
        })
        .collect();
    crate::export::batch::write_cases(&cases, &list).map_err(|e| io(&cases, &e))?;
    out.push(("cases", cases, None));
    // The teaser's plan as the CLI writes it (the snapshot test keeps it current).
    let plan = tmp.join("plan.json");
    std::fs::write(&plan, include_str!("../tests/snapshots/teaser.plan.json"))
        .map_err(|e| io(&plan, &e))?;
    out.push(("plan", plan, None));
    Ok(out)
}

/// A SpatialTrackerV2 result (tracks.npz) of 4 frames and 3 tracks.
fn tracks_seed(tmp: &Path, k: &Intrinsics) -> Result<SeedFile, SeedError> {
    let (w, h) = SEED_SIZE;
    let npz = tmp.join("tracks.npz");
    let (t, n) = (4usize, 3usize);
    let coords: Vec<f32> = (0..t * n * 3).map(|i| 0.1 * (i % 5) as f32 + 1.0).collect();
    let extr: Vec<f32> = (0..t)
        .flat_map(|_| {
            [
                1., 0., 0., 0., 0., 1., 0., 0., 0., 0., 1., 0., 0., 0., 0., 1.,
            ]
        })
        .collect();
    let intr_t: Vec<f32> = (0..t)
        .flat_map(|_| [k.fx, 0.0, k.cx, 0.0, k.fy, k.cy, 0.0, 0.0, 1.0])
        .collect();
    let depths: Vec<f32> = (0..t * w * h).map(|i| 1.0 + 0.001 * i as f32).collect();
    let video: Vec<f32> = (0..t * 3 * w * h)
        .map(|i| (i % 255) as f32 / 255.0)
        .collect();
    let visibs = vec![1.0f32; t * n];
    crate::tracks::spatracker::write_result(
        &npz,
        (t, n, h, w),
        &crate::tracks::spatracker::ResultArrays {
            coords: &coords,
            extrinsics: &extr,
            intrinsics: &intr_t,
            depths: &depths,
            video: &video,
            visibs: &visibs,
        },
    )?;
    Ok(("npz", npz, None))
}
