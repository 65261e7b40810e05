//! DaS exports checked to the pixel, the video decoded by real decoders, and Rerun
//! recordings re-read with the SDK's decoder.

mod common;

use std::path::Path;

use common::scenes;
use optiworld::export::das::{self, DAS_FRAMES, DAS_HEIGHT, DAS_WIDTH, DasOptions, Fit};
use optiworld::export::{rerun_log, video};
use optiworld::math::vec3;
use optiworld::{Plan, PlanOutcome, PlanRequest, Planner, Scene};

fn teaser_plan() -> (Scene, Plan) {
    let scene = Scene::load(&scenes().join("teaser")).expect("teaser");
    let req = PlanRequest::new(scene.annotation.clone());
    let PlanOutcome::Planned(p) = Planner::new().plan(&scene, &req).expect("plan") else {
        panic!("no plan")
    };
    (scene, *p)
}

/// DaS's colours (`visualize_tracking_moge`) of every point-map pixel, computed
/// independently of the exporter: numpy's linspace ramps over the columns and rows the
/// fit frames, cast to uint8; B from the framed points' inverse-depth percentiles.
fn das_colors(scene: &Scene, fit: Fit) -> Vec<[u8; 3]> {
    let (x0, y0, w, h) = fit.window(scene.width as u32, scene.height as u32);
    let inside = |i: usize| {
        let (x, y) = ((i % scene.width) as u32, (i / scene.width) as u32);
        (x0..x0 + w).contains(&x) && (y0..y0 + h).contains(&y)
    };
    let mut inv: Vec<f64> = scene
        .valid_indices()
        .filter(|&j| inside(j))
        .map(|j| 1.0 / scene.points[j][2] as f64)
        .collect();
    inv.sort_by(f64::total_cmp);
    let pct = |q: f64| {
        let pos = q / 100.0 * (inv.len() - 1) as f64;
        let (lo, hi) = (pos.floor() as usize, pos.ceil() as usize);
        inv[lo] + (inv[hi] - inv[lo]) * (pos - lo as f64)
    };
    let (p2, p98) = (pct(2.0), pct(98.0));
    // np.linspace(0, 255, n): k * (255 / (n - 1)), the last exactly 255.
    let linspace = |k: i64, n: u32| -> u8 {
        let k = k.clamp(0, n as i64 - 1);
        if k == n as i64 - 1 {
            255
        } else {
            (k as f64 * (255.0 / (n - 1) as f64)) as u8
        }
    };
    (0..scene.points.len())
        .map(|i| {
            let (x, y) = ((i % scene.width) as i64, (i / scene.width) as i64);
            let b = ((1.0 / scene.points[i][2] as f64 - p2) / (p98 - p2)).clamp(0.0, 1.0);
            [
                linspace(x - x0 as i64, w),
                linspace(y - y0 as i64, h),
                (b * 255.0) as u8,
            ]
        })
        .collect()
}

/// A DaS tracking frame rendered as DaS renders it: project, truncate, keep
/// `0 <= u < W, 0 < v < H`, sort far to near, draw 3×3 squares clipped to the frame.
fn das_reference_frame(
    scene: &Scene,
    fit: Fit,
    object: u16,
    shift: optiworld::math::Vec3,
) -> Vec<u8> {
    let k = fit.intrinsics(&scene.intrinsics);
    let colors = das_colors(scene, fit);
    let (w, h) = (DAS_WIDTH as i64, DAS_HEIGHT as i64);
    let mut pts: Vec<(f64, i64, i64, [u8; 3])> = Vec::new();
    for i in scene.valid_indices() {
        let mut p = scene.points[i];
        if scene.label_map[i] == object {
            p = [p[0] + shift.x, p[1] + shift.y, p[2] + shift.z];
        }
        let u = (k.fx * p[0] / p[2] + k.cx) as i64;
        let v = (k.fy * p[1] / p[2] + k.cy) as i64;
        if u >= 0 && u < w && v > 0 && v < h {
            pts.push((p[2] as f64, u, v, colors[i]));
        }
    }
    pts.sort_by(|a, b| b.0.total_cmp(&a.0));
    let mut frame = vec![0u8; (w * h * 3) as usize];
    for (_, u, v, c) in pts {
        for y in (v - 1).max(0)..=(v + 1).min(h - 1) {
            for x in (u - 1).max(0)..=(u + 1).min(w - 1) {
                let o = ((y * w + x) * 3) as usize;
                frame[o..o + 3].copy_from_slice(&c);
            }
        }
    }
    frame
}

fn project(k: &optiworld::scene::Intrinsics, p: [f32; 3]) -> (i64, i64) {
    (
        (k.fx * p[0] / p[2] + k.cx) as i64,
        (k.fy * p[1] / p[2] + k.cy) as i64,
    )
}

fn px(frame: &[u8], x: i64, y: i64) -> [u8; 3] {
    let o = ((y * DAS_WIDTH as i64 + x) * 3) as usize;
    [frame[o], frame[o + 1], frame[o + 2]]
}

#[test]
fn tracking_frames_follow_the_das_rule_to_the_pixel() {
    let (mut scene, plan) = teaser_plan();
    // Invalidate a band of rows so some output pixels have nothing projected onto them.
    for y in 0..20 {
        for x in 0..scene.width {
            scene.valid[y * scene.width + x] = false;
        }
    }
    let k = Fit::Stretch.intrinsics(&scene.intrinsics);
    let object = plan.object;
    let pts = das::tracking_points(&scene, Fit::Stretch, |i| scene.label_map[i] == object);
    let colors = das_colors(&scene, Fit::Stretch);
    let das_color = |_: &Scene, i: usize| colors[i];
    let shifts = das::plan_shifts(&plan);
    let frames = das::render_motions(&pts, &k, &das::plan_motions(&plan));
    assert_eq!(frames.len(), DAS_FRAMES);

    // Frame 0: the winner at a pixel is the nearest point whose 3×3 splat covers it.
    let valid: Vec<usize> = scene.valid_indices().collect();
    for &probe in &[
        valid[valid.len() / 3],
        valid[valid.len() / 2],
        valid[2 * valid.len() / 3],
    ] {
        let (u, v) = project(&k, scene.points[probe]);
        let mut best: Option<(f32, usize)> = None;
        for &j in &valid {
            let (a, b) = project(&k, scene.points[j]);
            if (a - u).abs() <= 1 && (b - v).abs() <= 1 {
                let z = scene.points[j][2];
                if best.is_none_or(|(bz, _)| z < bz) {
                    best = Some((z, j));
                }
            }
        }
        let (_, j) = best.expect("covered");
        assert_eq!(
            px(&frames[0], u, v),
            das_color(&scene, j),
            "pixel ({u}, {v})"
        );
    }
    // Black where nothing projects (the invalidated top band maps to the top 30 rows).
    for y in 0..25 {
        for x in 0..DAS_WIDTH as i64 {
            assert_eq!(
                px(&frames[0], x, y),
                [0, 0, 0],
                "({x}, {y}) should be black"
            );
        }
    }
    // The object's splats move by the projected translation.
    let obj: Vec<usize> = valid
        .iter()
        .copied()
        .filter(|&i| scene.label_map[i] == object)
        .collect();
    let top = *obj
        .iter()
        .min_by(|a, b| scene.points[**a][2].total_cmp(&scene.points[**b][2]))
        .expect("object");
    let t = DAS_FRAMES - 1;
    let d = shifts[t];
    let moved = [
        scene.points[top][0] + d.x,
        scene.points[top][1] + d.y,
        scene.points[top][2] + d.z,
    ];
    let (mu, mv) = project(&k, moved);
    let c = px(&frames[t], mu, mv);
    assert!(
        obj.iter().any(|&i| das_color(&scene, i) == c),
        "frame {t}: ({mu}, {mv}) shows {c:?}, not an object colour"
    );
    let (u0, v0) = project(&k, scene.points[top]);
    assert!(
        (mu - u0).abs() + (mv - v0).abs() > 20,
        "the object must have moved on screen"
    );
    // The background is static: away from the object's path, frames are identical.
    let mut lo = (i64::MAX, i64::MAX);
    let mut hi = (i64::MIN, i64::MIN);
    for s in &shifts {
        for &i in &obj {
            let p = scene.points[i];
            let (a, b) = project(&k, [p[0] + s.x, p[1] + s.y, p[2] + s.z]);
            lo = (lo.0.min(a - 2), lo.1.min(b - 2));
            hi = (hi.0.max(a + 2), hi.1.max(b + 2));
        }
    }
    for y in 0..DAS_HEIGHT as i64 {
        for x in 0..DAS_WIDTH as i64 {
            if x >= lo.0 && x <= hi.0 && y >= lo.1 && y <= hi.1 {
                continue;
            }
            assert_eq!(
                px(&frames[0], x, y),
                px(&frames[t], x, y),
                "background pixel ({x}, {y}) changed"
            );
        }
    }
}

/// A 640×480 (4:3) teaser, for the crop fit.
fn teaser_4_3() -> (optiworld::scratch::ScratchDir, Scene, Plan) {
    let dir = optiworld::scratch::tempdir().expect("tmp");
    optiworld::synth::write_scene(&optiworld::synth::catalog::teaser((640, 480)), dir.path())
        .expect("synth");
    let scene = Scene::load(dir.path()).expect("load");
    let req = PlanRequest::new(scene.annotation.clone());
    let PlanOutcome::Planned(p) = Planner::new().plan(&scene, &req).expect("plan") else {
        panic!("no plan")
    };
    (dir, scene, *p)
}

#[test]
fn tracking_frames_equal_an_independent_das_renderer() {
    let (scene, plan) = teaser_plan();
    let (_dir, scene43, plan43) = teaser_4_3();
    for (scene, plan, fit) in [
        (&scene, &plan, Fit::Stretch),
        (&scene43, &plan43, Fit::Crop),
        (&scene43, &plan43, Fit::Stretch),
    ] {
        let k = fit.intrinsics(&scene.intrinsics);
        let pts = das::tracking_points(scene, fit, |i| scene.label_map[i] == plan.object);
        let shifts = das::plan_shifts(plan);
        for t in [0, DAS_FRAMES / 2, DAS_FRAMES - 1] {
            let ours = das::render_frame(&pts, &k, shifts[t]);
            let theirs = das_reference_frame(scene, fit, plan.object, shifts[t]);
            // Colours may differ by a level where float rounding lands on either side of
            // a truncation (f32 against f64), and ties in depth may be drawn in another
            // order; nothing else.
            let (mut off_by_one, mut wrong) = (0, 0);
            for (a, b) in ours.chunks(3).zip(theirs.chunks(3)) {
                match a.iter().zip(b).map(|(x, y)| x.abs_diff(*y)).max() {
                    Some(0) | None => {}
                    Some(1) => off_by_one += 1,
                    Some(_) => wrong += 1,
                }
            }
            let n = ours.len() / 3;
            assert!(
                wrong <= 20 && off_by_one * 1000 <= n,
                "{fit:?} frame {t}: {wrong} pixels differ from DaS's rule, {off_by_one} by one level"
            );
        }
    }
}

#[test]
fn crop_fit_colour_ramps_span_the_output() {
    let (_dir, scene, plan) = teaser_4_3();
    let k = Fit::Crop.intrinsics(&scene.intrinsics);
    let pts = das::tracking_points(&scene, Fit::Crop, |i| scene.label_map[i] == plan.object);
    let frame = das::render_frame(&pts, &k, vec3([0.0; 3]));
    let (mut r, mut g) = ((255u8, 0u8), (255u8, 0u8));
    for y in 0..DAS_HEIGHT as i64 {
        for x in 0..DAS_WIDTH as i64 {
            let c = px(&frame, x, y);
            if c != [0, 0, 0] {
                r = (r.0.min(c[0]), r.1.max(c[0]));
                g = (g.0.min(c[1]), g.1.max(c[1]));
            }
        }
    }
    assert!(r.0 <= 1 && r.1 >= 254, "R spans {r:?}");
    assert!(g.0 <= 1 && g.1 >= 254, "G spans {g:?}");
}

/// Frames `which` of `video` decoded by PyAV (ffmpeg, as DaS's loaders decode) as RGB24,
/// or `None` where PyAV is missing (required under OPTIWORLD_REQUIRE_PYTHON_DECODERS).
fn pyav_frames(video: &Path, which: &[usize]) -> Option<Vec<Vec<u8>>> {
    let out_dir = optiworld::scratch::tempdir().expect("tmp");
    let script = r#"
import sys, av
p, out, which = sys.argv[1], sys.argv[2], [int(w) for w in sys.argv[3].split(",")]
c = av.open(p)
for i, f in enumerate(c.decode(video=0)):
    if i in which:
        open(f"{out}/{i}.rgb", "wb").write(f.to_ndarray(format="rgb24").tobytes())
"#;
    let list: Vec<String> = which.iter().map(|w| w.to_string()).collect();
    let out_path = out_dir.path().to_str().expect("utf8").to_string();
    python_decoders(
        script,
        &[video.to_str().expect("utf8"), &out_path, &list.join(",")],
    )?;
    which
        .iter()
        .map(|w| std::fs::read(out_dir.path().join(format!("{w}.rgb"))).ok())
        .collect()
}

#[test]
fn decoded_tracking_video_matches_das_rule_within_encoder_noise() {
    let (scene, plan) = teaser_plan();
    let dir = optiworld::scratch::tempdir().expect("tmp");
    das::export_das(&scene, &plan, &DasOptions::default(), dir.path()).expect("export");
    let shifts = das::plan_shifts(&plan);
    let which = [0, DAS_FRAMES / 2, DAS_FRAMES - 1];
    let Some(decoded) = pyav_frames(&dir.path().join("tracking.mp4"), &which) else {
        return;
    };
    for (frame, &t) in decoded.iter().zip(&which) {
        let reference = das_reference_frame(&scene, Fit::Stretch, plan.object, shifts[t]);
        assert_eq!(frame.len(), reference.len());
        let n = reference.len() / 3;
        let within = |tol: u8| {
            frame
                .chunks(3)
                .zip(reference.chunks(3))
                .filter(|(a, b)| a.iter().zip(b.iter()).all(|(x, y)| x.abs_diff(*y) <= tol))
                .count() as f64
                / n as f64
        };
        let mean: f64 = frame
            .iter()
            .zip(&reference)
            .map(|(a, b)| *a as f64 - *b as f64)
            .sum::<f64>()
            / reference.len() as f64;
        // H.264 at the export's quality leaves ±1–3 levels of quantisation noise (and 4:2:0
        // chroma blurs colour edges): no bias (the encoder crate's truncating conversion
        // gave −1.05), most pixels within ±2, nearly all within ±3.
        let (two, three) = (within(2), within(3));
        println!(
            "frame {t}: {:.2} % within ±2 levels, {:.2} % within ±3, {:.2} % within ±8 (mean bias {mean:+.2})",
            100.0 * two,
            100.0 * three,
            100.0 * within(8)
        );
        assert!(
            three >= 0.93 && two >= 0.8,
            "frame {t}: {:.2} % within ±2 levels, {:.2} % within ±3 (mean bias {mean:+.2})",
            100.0 * two,
            100.0 * three
        );
        assert!(mean.abs() < 0.5, "frame {t}: mean bias {mean:+.2} levels");
    }
}

/// Runs a Python `script` with `args` that needs the real decoders (PyAV, OpenCV); its
/// stdout, or `None` where they are missing (a failure under
/// `OPTIWORLD_REQUIRE_PYTHON_DECODERS`, which CI sets).
fn python_decoders(script: &str, args: &[&str]) -> Option<String> {
    let required = std::env::var("OPTIWORLD_REQUIRE_PYTHON_DECODERS").is_ok();
    let out = match std::process::Command::new("python3")
        .arg("-c")
        .arg(script)
        .args(args)
        .output()
    {
        Ok(out) => out,
        Err(e) => {
            assert!(!required, "python3 does not start: {e}");
            common::skipped(&format!("python3 does not start: {e}"));
            return None;
        }
    };
    if !out.status.success() {
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!required, "PyAV/OpenCV decode failed: {err}");
        common::skipped(&format!(
            "the Python decoders (PyAV, OpenCV) are unavailable: {}",
            err.lines().last().unwrap_or("")
        ));
        return None;
    }
    Some(String::from_utf8_lossy(&out.stdout).into_owned())
}

fn python_decode(video: &Path) -> Option<(usize, usize, usize, usize, usize, usize)> {
    let script = r#"
import sys, av, cv2
p = sys.argv[1]
c = av.open(p)
frames = [f.to_ndarray(format="rgb24") for f in c.decode(video=0)]
cap = cv2.VideoCapture(p)
n = 0
w = h = 0
while True:
    ok, img = cap.read()
    if not ok:
        break
    n += 1
    h, w = img.shape[:2]
print(len(frames), frames[0].shape[1], frames[0].shape[0], n, w, h)
"#;
    let stdout = python_decoders(script, &[video.to_str().expect("utf8")])?;
    let v: Vec<usize> = stdout
        .split_whitespace()
        .filter_map(|s| s.parse().ok())
        .collect();
    Some((v[0], v[1], v[2], v[3], v[4], v[5]))
}

#[test]
fn das_export_folder_decodes_as_das_reads_it() {
    let (scene, plan) = teaser_plan();
    let dir = optiworld::scratch::tempdir().expect("tmp");
    let r = das::export_das(&scene, &plan, &DasOptions::default(), dir.path()).expect("export");
    assert_eq!(r.frames, 49);
    for f in [
        "first_frame.png",
        "tracking.mp4",
        "prompt.txt",
        "object_motions.json",
        "plan.json",
        "das_command.txt",
    ] {
        assert!(dir.path().join(f).is_file(), "missing {f}");
    }
    let ff = image::open(dir.path().join("first_frame.png")).expect("png");
    assert_eq!((ff.width(), ff.height()), (720, 480));
    // The default prompt is a caption of the motion, as DaS was trained on.
    let prompt = std::fs::read_to_string(dir.path().join("prompt.txt")).expect("p");
    assert_eq!(
        prompt,
        "A hand carefully carries the cup of water around the laptop to another place on \
         the table.\n"
    );
    let cmd = std::fs::read_to_string(dir.path().join("das_command.txt")).expect("cmd");
    assert!(
        cmd.contains("demo.py --input_path \"$here/first_frame.png\" --prompt='A hand carefully"),
        "{cmd}"
    );
    assert!(cmd.contains("--tracking_path \"$here/tracking.mp4\""));
    das_command_runs_from_anywhere(dir.path(), prompt.trim_end());

    // Rust decoder: exactly 49 frames of 720×480, colours close to the rendered ones.
    let decoded = video::read_mp4(&dir.path().join("tracking.mp4")).expect("decode");
    assert_eq!(
        (decoded.width, decoded.height, decoded.frames.len()),
        (720, 480, 49)
    );
    let k = Fit::Stretch.intrinsics(&scene.intrinsics);
    let pts = das::tracking_points(&scene, Fit::Stretch, |i| scene.label_map[i] == plan.object);
    let rendered = das::render_frame(&pts, &k, vec3([0.0; 3]));
    let err: f64 = rendered
        .iter()
        .zip(&decoded.frames[0])
        .map(|(a, b)| (*a as f64 - *b as f64).abs())
        .sum::<f64>()
        / rendered.len() as f64;
    assert!(err < 6.0, "mean decode error {err}");
    // Real decoders (PyAV = ffmpeg, OpenCV) when installed.
    if let Some((n, w, h, n_cv, w_cv, h_cv)) = python_decode(&dir.path().join("tracking.mp4")) {
        assert_eq!((n, w, h), (49, 720, 480), "PyAV");
        assert_eq!((n_cv, w_cv, h_cv), (49, 720, 480), "OpenCV");
    }

    // object_motions.json: 49 4×4 matrices; applied to the start they give the frames.
    let motions =
        das::read_object_motions(&dir.path().join("object_motions.json")).expect("motions");
    let saved = Plan::load(&dir.path().join("plan.json")).expect("plan");
    assert_eq!(motions.len(), 49);
    for (m, f) in motions.iter().zip(&saved.frames) {
        assert!((das::apply_motion(m, saved.start) - vec3(*f)).norm() < 1e-5);
        assert_eq!(m[3], [0.0, 0.0, 0.0, 1.0]);
    }
}

#[test]
fn prompts_are_the_caption_the_instruction_or_the_text_given_and_never_empty() {
    let (mut scene, plan) = teaser_plan();
    let dir = optiworld::scratch::tempdir().expect("tmp");
    let prompt_of = |scene: &Scene, options: &DasOptions, name: &str| {
        let out = dir.path().join(name);
        das::export_das(scene, &plan, options, &out).map(|_| {
            std::fs::read_to_string(out.join("prompt.txt"))
                .expect("prompt")
                .trim_end()
                .to_string()
        })
    };
    let instruction = DasOptions {
        prompt_from: das::PromptFrom::Instruction,
        ..DasOptions::default()
    };
    assert_eq!(
        prompt_of(&scene, &instruction, "i").expect("export"),
        scene.annotation.instruction
    );
    let given = DasOptions {
        prompt: Some("a red cup\r\nslides".into()),
        ..DasOptions::default()
    };
    assert_eq!(
        prompt_of(&scene, &given, "g").expect("export"),
        "a red cup slides"
    );
    // An empty instruction falls back to the caption; an empty prompt given is refused.
    scene.annotation.instruction = " \n ".into();
    let p = prompt_of(&scene, &instruction, "e").expect("export");
    assert!(
        p.starts_with("A hand") && p.contains("the cup of water"),
        "{p}"
    );
    let empty = DasOptions {
        prompt: Some("  ".into()),
        ..DasOptions::default()
    };
    let e = prompt_of(&scene, &empty, "x").expect_err("empty prompt");
    assert!(e.to_string().contains("prompt is empty"), "{e}");
    assert!(
        !dir.path().join("x").exists(),
        "nothing written for a refused prompt"
    );
    common::run_fails_with(
        &[
            "export",
            "das",
            scenes().join("teaser").to_str().expect("utf8"),
            "--prompt",
            "",
            "--out",
            dir.path().join("cli").to_str().expect("utf8"),
        ],
        &["--prompt is empty"],
    );
}

#[test]
fn crop_fit_keeps_projection_consistent() {
    let (scene, _) = teaser_plan();
    let k = Fit::Crop.intrinsics(&scene.intrinsics);
    // 480×320 is already 3:2, so crop equals stretch here; a 4:3 image is cropped.
    assert_eq!(k, Fit::Stretch.intrinsics(&scene.intrinsics));
    let k43 = optiworld::scene::Intrinsics {
        fx: 500.0,
        fy: 500.0,
        cx: 320.0,
        cy: 240.0,
        width: 640,
        height: 480,
    };
    let (x0, y0, w, h) = Fit::Crop.window(640, 480);
    assert_eq!((x0, y0, w, h), (0, 26, 640, 427));
    let kc = Fit::Crop.intrinsics(&k43);
    // A point on the optical axis stays at the image centre.
    let (u, v) = kc
        .project(&optiworld::math::Vec3::new(0.0, 0.0, 2.0))
        .expect("front");
    assert!((u - 360.0).abs() < 0.01 && (v - (240.0 - 26.0) * 480.0 / 427.0).abs() < 0.01);
}

/// The Rerun recording shows the object as the tracking video moves it: turned a
/// quarter turn about up by the last frame (each point where `object_motions.json`'s
/// matrix puts it), carried without turning in the first.
#[test]
fn the_rerun_recording_shows_the_object_turned() {
    let (scene, _) = teaser_plan();
    let mut annotation = scene.annotation.clone();
    annotation.goal_rotation = Some(optiworld::scene::GoalRotation::YawDeg(90.0));
    let req = optiworld::PlanRequest::new(annotation);
    let optiworld::PlanOutcome::Planned(turned) =
        optiworld::Planner::new().plan(&scene, &req).expect("plan")
    else {
        panic!("no turned plan");
    };
    assert!(turned.turn.is_some(), "{:?}", turned.notes);
    let dir = optiworld::scratch::tempdir().expect("tmp");
    let path = dir.path().join("turned.rrd");
    rerun_log::write_recording(&path, &scene, Some(&turned), None).expect("write");
    let logged = rerun_log::read_points_per_frame(&path, "world/object").expect("decode");
    assert_eq!(logged.len(), turned.frames.len(), "one object per frame");
    let body: Vec<[f32; 3]> = scene
        .valid_indices()
        .filter(|&i| scene.label_map[i] == turned.object)
        .map(|i| scene.points[i])
        .collect();
    let first = &logged[&0];
    let last = &logged[&(turned.frames.len() as i64 - 1)];
    assert_eq!((first.len(), last.len()), (body.len(), body.len()));
    // Frame 0 is the object where it stands; the last frame the body turned by the plan's
    // rotation about its start centroid and carried to the last frame position.
    let near = |a: [f32; 3], b: [f32; 3]| (0..3).all(|k| (a[k] - b[k]).abs() < 1e-4);
    assert!(first.iter().zip(&body).all(|(a, b)| near(*a, *b)));
    let r = turned.frame_rotations()[turned.frames.len() - 1];
    let (c, end) = (
        optiworld::math::vec3(turned.start),
        optiworld::math::vec3(turned.frames[turned.frames.len() - 1]),
    );
    let offset = end - optiworld::math::vec3(turned.frames[0]);
    for (got, b) in last.iter().zip(&body) {
        let want = r * (optiworld::math::vec3(*b) - c) + c + offset;
        assert!(near(*got, [want.x, want.y, want.z]), "{got:?} vs {want:?}");
    }
    // A quarter turn about up: the body's spread moves from one horizontal axis to the
    // other (against the untouched plan's last frame, which only carries it).
    let up = optiworld::math::vec3(turned.up);
    let side = up.cross(&optiworld::math::Vec3::z()).normalize();
    let turned_side: f32 = last
        .iter()
        .zip(first)
        .map(|(a, b)| {
            let (a, b) = (
                optiworld::math::vec3(*a) - end,
                optiworld::math::vec3(*b) - c,
            );
            (a.dot(&side) - b.dot(&side)).abs()
        })
        .sum::<f32>()
        / body.len() as f32;
    assert!(
        turned_side > 0.005,
        "the body did not turn: {turned_side:.4} m"
    );
}

#[test]
fn rerun_recording_is_written_and_reread() {
    let (scene, plan) = teaser_plan();
    let dir = optiworld::scratch::tempdir().expect("tmp");
    let path = dir.path().join("teaser.rrd");
    let frames = vec![vec![0u8; 8 * 6 * 3]; 49];
    rerun_log::write_recording(&path, &scene, Some(&plan), Some((&frames, [8, 6]))).expect("write");
    let entities = rerun_log::read_entity_paths(&path).expect("decode");
    for e in rerun_log::ENTITIES {
        assert!(entities.contains_key(e), "missing {e}: {entities:?}");
    }
    assert!(entities["world/object"] >= 1);
    assert!(entities.contains_key("world/camera/tracking"));
    let (ok, _, err) = common::run(&[
        "plan",
        scenes().join("teaser").to_str().expect("utf8"),
        "--rerun",
        dir.path().join("cli.rrd").to_str().expect("utf8"),
    ]);
    assert!(ok, "{err}");
    assert!(
        rerun_log::read_entity_paths(&dir.path().join("cli.rrd"))
            .expect("decode")
            .contains_key("world/plan/refined")
    );
}

#[test]
fn das_dataset_layout() {
    let dir = optiworld::scratch::tempdir().expect("tmp");
    let out = dir.path().join("ds");
    let (ok, _, err) = common::run(&[
        "export",
        "das-dataset",
        scenes().join("teaser").to_str().expect("utf8"),
        scenes().join("clutter").to_str().expect("utf8"),
        "--variants",
        "full,no-safety",
        "--out",
        out.to_str().expect("utf8"),
    ]);
    assert!(ok, "{err}");
    let lines = |f: &str| {
        std::fs::read_to_string(out.join(f))
            .expect(f)
            .lines()
            .map(String::from)
            .collect::<Vec<_>>()
    };
    assert_eq!(common::das_loader(&out), Ok(4));
    assert_eq!(lines("prompt.txt").len(), 4);
    assert_eq!(lines("videos.txt")[3], "videos/00003.mp4");
    assert_eq!(lines("images.txt")[0], "images/00000.png");
    assert_eq!(lines("trackings.txt")[3], "tracking/00003_tracking.mp4");
    assert!(out.join("tracking/00003_tracking.mp4").is_file());
    let labels = lines("labels.jsonl");
    let l1: serde_json::Value = serde_json::from_str(&labels[1]).expect("json");
    assert_eq!(l1["variant"], "no-safety");
    assert_eq!(l1["metrics"]["violation"], true);
    // Each sample's placeholder video is its first frame held for DaS's 49 frames (as the
    // labels say), within H.264's noise.
    assert_eq!(l1["video_placeholder"], true);
    for k in [0, 3] {
        let first = image::open(out.join(format!("images/{k:05}.png")))
            .expect("first frame")
            .to_rgb8();
        let video = video::read_mp4(&out.join(format!("videos/{k:05}.mp4"))).expect("decode");
        assert_eq!((video.width, video.height), (720, 480));
        assert_eq!(video.frames.len(), 49);
        for (t, frame) in video.frames.iter().enumerate() {
            let off = frame
                .iter()
                .zip(first.as_raw())
                .filter(|(a, b)| a.abs_diff(**b) > 8)
                .count();
            assert!(
                off * 50 <= frame.len(),
                "sample {k} frame {t}: {off} of {} values differ from the first frame by more than 8",
                frame.len()
            );
        }
    }
}

/// Runs `das_command.txt` from another working directory against a stub DaS checkout
/// whose `demo.py` checks what DaS's own would read: it runs in the checkout, and the
/// first frame, the prompt and the tracking video it is given exist.
fn das_command_runs_from_anywhere(export: &std::path::Path, prompt: &str) {
    let Ok(python) = which_python() else {
        eprintln!("no python3: das_command.txt not run");
        return;
    };
    let stub = optiworld::scratch::tempdir().expect("tmp");
    std::fs::write(
        stub.path().join("demo.py"),
        r#"import argparse, os, sys
p = argparse.ArgumentParser()
for a in ["--input_path", "--prompt", "--tracking_path", "--checkpoint_path", "--output_dir"]:
    p.add_argument(a, required=True)
a = p.parse_args()
assert os.path.isfile("demo.py"), "not run inside the DaS checkout"
for f in [a.input_path, a.tracking_path]:
    assert os.path.isabs(f) and os.path.isfile(f), f
os.makedirs(a.output_dir, exist_ok=True)
open(os.path.join(a.output_dir, "ran.txt"), "w").write(a.prompt)
"#,
    )
    .expect("stub");
    let elsewhere = optiworld::scratch::tempdir().expect("tmp");
    let out = std::process::Command::new("sh")
        .arg(export.join("das_command.txt"))
        .current_dir(elsewhere.path())
        .env("DAS_ROOT", stub.path())
        .env("PYTHON", &python)
        .output()
        .expect("sh");
    assert!(
        out.status.success(),
        "das_command.txt failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let ran = std::fs::read_to_string(export.join("outputs/ran.txt")).expect("demo.py ran");
    assert_eq!(ran, prompt);
    // Without DAS_ROOT it says what to set.
    let out = std::process::Command::new("sh")
        .arg(export.join("das_command.txt"))
        .env_remove("DAS_ROOT")
        .output()
        .expect("sh");
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("set DAS_ROOT"));
}

fn which_python() -> Result<String, ()> {
    for p in ["python3", "python"] {
        if std::process::Command::new(p)
            .arg("--version")
            .output()
            .is_ok_and(|o| o.status.success())
        {
            return Ok(p.to_string());
        }
    }
    Err(())
}
