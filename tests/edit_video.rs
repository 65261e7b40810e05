//! Video dynamics editing on synthetic SpatialTrackerV2 results.

mod common;

use optiworld::math::Vec3;
use optiworld::synth::{catalog, raycast};
use optiworld::tracks::spatracker::{ResultArrays, write_npz, write_result};
use optiworld::tracks::{EditOptions, Tracks, edit_tracks};

const T: usize = 40;

/// A teaser-like scene rendered small, with source tracks: the cup moves around the laptop
/// with a detour upward and per-frame jitter; background tracks stay put.
fn write_source(dir: &std::path::Path) -> (std::path::PathBuf, std::path::PathBuf) {
    write_source_turning(dir, 0.0)
}

/// [`write_source`] with the cup also turned `turn_deg` about the camera's up (−y) by
/// the last frame, steadily, about the centroid of its tracks, with jitter in the turn.
fn write_source_turning(
    dir: &std::path::Path,
    turn_deg: f32,
) -> (std::path::PathBuf, std::path::PathBuf) {
    write_source_to(
        dir,
        turn_deg,
        Vec3::new(0.36, 0.5, 0.8),
        Vec3::new(0.0, 0.2, 0.86),
    )
}

/// [`write_source_turning`] to the goal `goal_world` by way of `via_world` (the
/// Bézier's control point; the catalogue's frame: x right, y away from the camera, z up).
fn write_source_to(
    dir: &std::path::Path,
    turn_deg: f32,
    goal_world: Vec3,
    via_world: Vec3,
) -> (std::path::PathBuf, std::path::PathBuf) {
    let s = catalog::teaser((160, 108));
    let r = raycast::render(&s.primitives, &s.camera);
    let k = s.camera.intrinsics;
    let (w, h) = (k.width as usize, k.height as usize);
    // OpenCV-convention intrinsics as SpatialTrackerV2 stores them.
    let (fx, fy, cx, cy) = (k.fx, k.fy, k.cx - 0.5, k.cy - 0.5);
    let depth: Vec<f32> = r
        .points
        .iter()
        .map(|p| if p[2].is_finite() { p[2] } else { 0.0 })
        .collect();
    let mask: Vec<bool> = r.labels.iter().map(|&l| l == s.object).collect();
    // Query points: a regular pixel grid (SpatialTrackerV2's default), every 4 px.
    let mut queries = Vec::new();
    for y in (0..h).step_by(4) {
        for x in (0..w).step_by(4) {
            if depth[y * w + x] > 0.0 {
                queries.push((y * w + x, mask[y * w + x]));
            }
        }
    }
    let n = queries.len();
    let fg: Vec<Vec3> = queries
        .iter()
        .filter(|q| q.1)
        .map(|q| Vec3::from(r.points[q.0]))
        .collect();
    let centre = fg.iter().sum::<Vec3>() / fg.len().max(1) as f32;
    // A source motion in the camera frame: to the goal around the front of the laptop,
    // lifted in the middle (a detour), with jitter.
    let start = s.camera.to_camera(&Vec3::new(-0.36, 0.5, 0.8));
    let goal = s.camera.to_camera(&goal_world);
    let front = s.camera.to_camera(&via_world);
    let mut seed = 17u64;
    let mut jitter = || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((seed >> 40) as f32 / (1u64 << 24) as f32 - 0.5) * 0.03
    };
    let mut coords = Vec::with_capacity(T * n * 3);
    let mut visibs = Vec::with_capacity(T * n);
    for t in 0..T {
        let a = t as f32 / (T - 1) as f32;
        // Quadratic Bézier through `front`.
        let p = start * (1.0 - a) * (1.0 - a) + front * (2.0 * a * (1.0 - a)) + goal * (a * a);
        let d = p - start + Vec3::new(jitter(), jitter(), jitter());
        let d = if t == 0 || t == T - 1 { p - start } else { d };
        // Jitter in the turn (±0.6°), only for a turning source (the plain one keeps its
        // draws).
        let wobble = if turn_deg == 0.0 || t == 0 || t == T - 1 {
            0.0
        } else {
            jitter() * 40.0
        };
        let angle = (turn_deg * a + wobble).to_radians();
        let turn = nalgebra::Rotation3::from_axis_angle(&-Vec3::y_axis(), angle).into_inner();
        for &(i, fg) in &queries {
            let q = Vec3::from(r.points[i]);
            let q = if fg {
                turn * (q - centre) + centre + d
            } else {
                q
            };
            coords.extend_from_slice(&[q.x, q.y, q.z]);
            visibs.push(if fg && t % 7 == 3 && i % 3 == 0 {
                0.3
            } else {
                1.1
            });
        }
    }
    let mut extr = Vec::new();
    let mut intr = Vec::new();
    let mut depths = Vec::new();
    let mut video = Vec::new();
    for _ in 0..T {
        extr.extend_from_slice(&[
            1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0,
        ]);
        intr.extend_from_slice(&[fx, 0.0, cx, 0.0, fy, cy, 0.0, 0.0, 1.0]);
        depths.extend_from_slice(&depth);
        for c in 0..3 {
            video.extend(r.image.pixels().map(|p| p[c] as f32 / 255.0));
        }
    }
    let path = dir.join("demo_result.npz");
    write_result(
        &path,
        (T, n, h, w),
        &ResultArrays {
            coords: &coords,
            extrinsics: &extr,
            intrinsics: &intr,
            depths: &depths,
            video: &video,
            visibs: &visibs,
        },
    )
    .expect("npz");
    let mask_path = dir.join("fg.png");
    image::GrayImage::from_fn(w as u32, h as u32, |x, y| {
        image::Luma([if mask[y as usize * w + x as usize] {
            255
        } else {
            0
        }])
    })
    .save(&mask_path)
    .expect("mask");
    (path, mask_path)
}

/// The source at `npz` with its mask edited as the cup of water at 64³: the tracks, the
/// mask and the edit.
fn edit_cup(
    npz: &std::path::Path,
    mask_path: &std::path::Path,
) -> (Tracks, Vec<bool>, optiworld::tracks::EditResult) {
    let tracks = Tracks::load(npz).expect("load");
    let (_, _, mask) = optiworld::scene::masks::read_binary_png(mask_path).expect("mask");
    let mut options = EditOptions {
        object_name: "cup of water".into(),
        ..Default::default()
    };
    options.annotation.weights.resolution = 64;
    let r = edit_tracks(&tracks, &mask, None, &options).expect("edit");
    (tracks, mask, r)
}

#[test]
fn edited_motion_is_smoother_and_shorter_and_keeps_the_intent() {
    let dir = optiworld::scratch::tempdir().expect("tmp");
    let (npz, mask_path) = write_source(dir.path());
    let (tracks, mask, r) = edit_cup(&npz, &mask_path);
    // A scene made from tracks saves its annotation beside the tracks file.
    let scene = optiworld::tracks::edit::scene_from_tracks(&tracks, &mask, "cup of water");
    assert_eq!(scene.annotation_path.parent(), npz.parent());
    let (s, e) = (r.source_metrics, r.edited_metrics);
    assert!(e.acceleration < s.acceleration, "accel {e:?} vs {s:?}");
    assert!(e.jerk < s.jerk, "jerk {e:?} vs {s:?}");
    assert!(e.path_length < s.path_length, "path {e:?} vs {s:?}");
    // The edit keeps a clearance above the support that the sliding, jittering source does
    // not (conservative C-space + φ_obs): most of the deviation is that lift.
    assert!(
        e.track_deviation < 0.1 * s.path_length,
        "deviation {} of a {} m track",
        e.track_deviation,
        s.path_length
    );
    assert!(
        (r.edited[0] - r.source[0]).norm() < 1e-4,
        "starts where the source starts"
    );
    assert!(
        (r.edited[T - 1] - r.source[T - 1]).norm() < 0.04,
        "ends where the source ends ({:.3} m)",
        (r.edited[T - 1] - r.source[T - 1]).norm()
    );
    // Background tracks are untouched; foreground tracks move rigidly.
    let fg = r.foreground.iter().position(|&f| f).expect("fg");
    let bg = r.foreground.iter().position(|&f| !f).expect("bg");
    for t in 0..T {
        let o = (t * tracks.points + bg) * 3;
        assert_eq!(&r.coords[o..o + 3], &tracks.coords[o..o + 3]);
        let of = (t * tracks.points + fg) * 3;
        let d = Vec3::new(r.coords[of], r.coords[of + 1], r.coords[of + 2])
            - Vec3::from(tracks.at(0, fg));
        assert!(
            (d - (r.edited[t] - r.edited[0])).norm() < 1e-5,
            "frame {t}: {d} vs {}",
            r.edited[t] - r.edited[0]
        );
    }
}

/// A source in which the cup turns 60°: the edit keeps the turn, smoothed (the final
/// orientation within a degree, less angular acceleration than the jittering source),
/// the DaS plan carries it, and `drop` carries the cup without turning.
/// The space a source video's object moves into was seen free in that video: a source
/// that ends behind the laptop's screen (space the first frame does not see) is edited,
/// not refused, and the edit ends where the source does.
#[test]
fn a_source_that_ends_behind_what_the_first_frame_sees_is_edited() {
    let dir = optiworld::scratch::tempdir().expect("tmp");
    // Around the laptop's left and in behind its screen.
    let (npz, mask_path) = write_source_to(
        dir.path(),
        0.0,
        Vec3::new(0.05, 0.93, 0.8),
        Vec3::new(-0.5, 1.0, 0.86),
    );
    let (_, _, r) = edit_cup(&npz, &mask_path);
    assert_eq!(
        r.plan.status,
        optiworld::plan::PlanStatus::Reached,
        "{:?}",
        r.plan.notes
    );
    let (a, b) = (
        r.edited.last().expect("edited"),
        r.source.last().expect("source"),
    );
    assert!(
        (a - b).norm() < 0.03,
        "ends {:.1} cm from the source's end",
        (a - b).norm() * 100.0
    );
}

#[test]
fn a_turn_in_the_source_is_kept_smoothed_or_dropped() {
    let dir = optiworld::scratch::tempdir().expect("tmp");
    let (npz, mask_path) = write_source_turning(dir.path(), 60.0);
    let tracks = Tracks::load(&npz).expect("load");
    let (_, _, mask) = optiworld::scene::masks::read_binary_png(&mask_path).expect("mask");
    let mut options = EditOptions {
        object_name: "toy".into(),
        ..Default::default()
    };
    options.annotation.weights.resolution = 64;
    let r = edit_tracks(&tracks, &mask, None, &options).expect("edit");
    let angle = |m: &optiworld::math::Mat3| {
        ((m.trace() - 1.0) * 0.5)
            .clamp(-1.0, 1.0)
            .acos()
            .to_degrees()
    };
    let source_end = angle(r.source_rotations.last().expect("source rotations"));
    assert!(
        (source_end - 60.0).abs() < 1.0,
        "the source turns {source_end:.2}°"
    );
    let edited_end = angle(r.edited_rotations.last().expect("edited rotations"));
    assert!(
        (edited_end - 60.0).abs() < 1.0,
        "the edit turns {edited_end:.2}°"
    );
    assert!(
        r.edited_metrics.angular_acceleration < 0.5 * r.source_metrics.angular_acceleration,
        "{:?} vs {:?}",
        r.edited_metrics,
        r.source_metrics
    );
    assert_eq!(r.plan.rotations.len(), r.plan.frames.len());
    let last = optiworld::plan::plan_file::from_rows(r.plan.rotations.last().expect("rows"));
    assert!((angle(&last) - edited_end).abs() < 0.5);
    // A foreground track follows the edited rotation and translation exactly.
    let fg = r.foreground.iter().position(|&f| f).expect("fg");
    let c = r.source[0];
    for t in [T / 2, T - 1] {
        let o = (t * tracks.points + fg) * 3;
        let got = Vec3::new(r.coords[o], r.coords[o + 1], r.coords[o + 2]);
        let want = r.edited_rotations[t] * (Vec3::from(tracks.at(0, fg)) - c) + c + r.edited[t]
            - r.edited[0];
        assert!((got - want).norm() < 1e-5, "frame {t}");
    }
    options.rotation = optiworld::tracks::RotationEdit::Drop;
    let dropped = edit_tracks(&tracks, &mask, None, &options).expect("edit");
    assert!(dropped.edited_rotations.is_empty() && dropped.plan.rotations.is_empty());
}

#[test]
fn cli_writes_edited_npz_das_inputs_and_metrics() {
    let dir = optiworld::scratch::tempdir().expect("tmp");
    let (npz, mask) = write_source(dir.path());
    let out = dir.path().join("out");
    let (ok, stdout, err) = common::run(&[
        "edit-video",
        npz.to_str().expect("utf8"),
        "--mask",
        mask.to_str().expect("utf8"),
        "--set",
        "resolution=64",
        "--object-name",
        "cup of water",
        "--out",
        out.to_str().expect("utf8"),
    ]);
    assert!(ok, "{err}");
    assert!(stdout.contains("| edited |"), "{stdout}");
    // The edited file has the same keys and shapes; tools reading SpatialTrackerV2 read it.
    let edited = Tracks::load(&out.join("demo_result_edited.npz")).expect("edited npz");
    let source = Tracks::load(&npz).expect("source");
    assert_eq!(
        (edited.frames, edited.points, edited.width, edited.height),
        (source.frames, source.points, source.width, source.height)
    );
    assert_eq!(edited.video, source.video);
    assert_ne!(edited.coords, source.coords);
    assert!(out.join("das/tracking.mp4").is_file() && out.join("das/first_frame.png").is_file());
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("metrics.json")).expect("m"))
            .expect("json");
    assert!(m["edited"]["jerk"].as_f64() < m["source"]["jerk"].as_f64());
}

#[test]
fn malformed_npz_gives_clear_errors() {
    let dir = optiworld::scratch::tempdir().expect("tmp");
    let d = dir.path();
    let coords = vec![0.0f32; 5 * 2 * 3];
    // Missing keys.
    write_npz(
        &d.join("missing.npz"),
        &[("coords", vec![5, 2, 3], &coords)],
    )
    .expect("npz");
    let e = Tracks::load(&d.join("missing.npz"))
        .expect_err("missing")
        .to_string();
    assert!(
        e.contains("missing.npz") && e.contains("missing array `intrinsics`"),
        "{e}"
    );
    // Wrong shape.
    write_npz(&d.join("shape.npz"), &[("coords", vec![5, 6], &coords)]).expect("npz");
    let e = Tracks::load(&d.join("shape.npz"))
        .expect_err("shape")
        .to_string();
    assert!(e.contains("`coords` has shape [5, 6]"), "{e}");
    // NaN.
    let mut bad = vec![0.0f32; 5 * 2 * 3];
    bad[3] = f32::NAN;
    let k = vec![1.0f32; 5 * 9];
    let e4 = vec![0.0f32; 5 * 16];
    let v = vec![1.0f32; 5 * 2];
    let dep = vec![1.0f32; 5 * 4 * 4];
    let vid = vec![0.5f32; 5 * 3 * 4 * 4];
    write_npz(
        &d.join("nan.npz"),
        &[
            ("coords", vec![5, 2, 3], &bad),
            ("intrinsics", vec![5, 3, 3], &k),
            ("extrinsics", vec![5, 4, 4], &e4),
            ("visibs", vec![5, 2, 1], &v),
            ("depths", vec![5, 4, 4], &dep),
            ("video", vec![5, 3, 4, 4], &vid),
        ],
    )
    .expect("npz");
    let e = Tracks::load(&d.join("nan.npz"))
        .expect_err("nan")
        .to_string();
    assert!(e.contains("non-finite"), "{e}");
    std::fs::write(d.join("junk.npz"), b"not a zip").expect("write");
    let e = Tracks::load(&d.join("junk.npz"))
        .expect_err("junk")
        .to_string();
    assert!(e.contains("junk.npz") && e.contains("not a .npz"), "{e}");
    common::run_fails_with(
        &[
            "edit-video",
            d.join("junk.npz").to_str().expect("utf8"),
            "--mask",
            "x.png",
            "--out",
            d.to_str().expect("utf8"),
        ],
        &["junk.npz"],
    );
}

#[test]
fn editor_shows_source_and_edited_tracks_side_by_side() {
    use optiworld::app::tracks_view::{EDITED_COLOR, SOURCE_COLOR};
    let dir = optiworld::scratch::tempdir().expect("tmp");
    let (npz, mask) = write_source(dir.path());
    let script = dir.path().join("s.json");
    std::fs::write(
        &script,
        r#"{"size": [480, 320], "timeout_s": 240, "steps": [{"panels": false}, {"camera": "photo"}, "wait_plan", {"screenshot": "tracks"}, "quit"]}"#,
    )
    .expect("script");
    let out = dir.path().join("shots");
    let (ok, stdout, err) = common::run(&[
        "headless",
        "--tracks",
        npz.to_str().expect("utf8"),
        "--mask",
        mask.to_str().expect("utf8"),
        "--script",
        script.to_str().expect("utf8"),
        "--out",
        out.to_str().expect("utf8"),
    ]);
    assert!(ok, "{stdout}\n{err}");
    let img = image::open(out.join("tracks.png")).expect("png").to_rgb8();
    let count = |c: [f32; 3]| {
        img.pixels()
            .filter(|p| (0..3).all(|k| (p[k] as i32 - (c[k] * 255.0) as i32).abs() < 40))
            .count()
    };
    assert!(
        count(SOURCE_COLOR) > 40,
        "source track not visible ({} px)",
        count(SOURCE_COLOR)
    );
    assert!(
        count(EDITED_COLOR) > 40,
        "edited track not visible ({} px)",
        count(EDITED_COLOR)
    );
}
