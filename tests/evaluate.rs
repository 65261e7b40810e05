//! Scoring generated videos from SpatialTrackerV2-style tracks made here from known
//! motions (a plan's frames, a straight detour through the hazard) with another metric
//! scale, depth noise, a quarter of the resolution and occlusions in `visibs`.

mod common;

use std::path::{Path, PathBuf};

use optiworld::math::{Vec3, vec3};
use optiworld::plan::metrics;
use optiworld::tracks::Tracks;
use optiworld::tracks::evaluate::{evaluate_video, mean_std};
use optiworld::tracks::spatracker::{ResultArrays, write_result};
use optiworld::{PlanOutcome, PlanRequest, Planner, Scene};

/// The tracker's unit is this many scene metres.
const TRUE_SCALE: f32 = 1.7;
const DOWN: usize = 4;

fn teaser() -> Scene {
    Scene::load(&common::scenes().join("teaser")).expect("teaser")
}

fn plan_of(scene: &Scene) -> optiworld::Plan {
    match Planner::new()
        .plan(scene, &PlanRequest::new(scene.annotation.clone()))
        .expect("plan")
    {
        PlanOutcome::Planned(p) => *p,
        PlanOutcome::NoPlan(why) => panic!("no plan: {why}"),
    }
}

/// Writes the tracks a tracker would give for the object moving along `frames` (scene
/// frame, starting at `start`), in tracker units, at 1/DOWN of the scene's resolution.
fn write_tracks(scene: &Scene, frames: &[Vec3], start: Vec3, path: &Path) {
    write_turning_tracks(scene, frames, &[], start, path)
}

/// [`write_tracks`] for an object also turned by `rotations` (scene frame, about
/// `start`; none: not turned).
fn write_turning_tracks(
    scene: &Scene,
    frames: &[Vec3],
    rotations: &[optiworld::math::Mat3],
    start: Vec3,
    path: &Path,
) {
    let object = scene.annotation.object.expect("object");
    let (w, h) = (scene.width / DOWN, scene.height / DOWN);
    let t_n = frames.len();
    // Foreground points on the object, background points on the table (static).
    let mut pts: Vec<(Vec3, bool)> = Vec::new();
    for i in scene.valid_indices().step_by(7) {
        let fg = scene.label_map[i] == object;
        if fg || i % 301 == 0 {
            pts.push((vec3(scene.points[i]), fg));
        }
    }
    let n = pts.len();
    let mut coords = Vec::with_capacity(t_n * n * 3);
    let mut visibs = Vec::with_capacity(t_n * n);
    for (t, f) in frames.iter().enumerate() {
        for (k, (p, fg)) in pts.iter().enumerate() {
            let q = match (fg, rotations.get(t)) {
                (true, Some(r)) => r * (p - start) + f,
                (true, None) => p + (f - start),
                (false, _) => *p,
            };
            coords.extend_from_slice(&[q.x / TRUE_SCALE, q.y / TRUE_SCALE, q.z / TRUE_SCALE]);
            // Some foreground points occluded now and then.
            visibs.push(if *fg && t % 5 == 2 && k % 3 == 0 {
                0.3
            } else {
                1.1
            });
        }
    }
    let k = scene.intrinsics;
    let (fx, fy) = (k.fx / DOWN as f32, k.fy / DOWN as f32);
    let (cx, cy) = (k.cx / DOWN as f32, k.cy / DOWN as f32);
    let mut intr = Vec::new();
    let mut extr = Vec::new();
    let mut depths = Vec::new();
    for _ in 0..t_n {
        intr.extend_from_slice(&[fx, 0.0, cx, 0.0, fy, cy, 0.0, 0.0, 1.0]);
        extr.extend_from_slice(&[
            1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0,
        ]);
    }
    for t in 0..t_n {
        for v in 0..h {
            for u in 0..w {
                let i = (v * DOWN + DOWN / 2) * scene.width + u * DOWN + DOWN / 2;
                let z = scene.points[i][2];
                // ±1 % depth noise; 0 where the tracker is not confident.
                let noise = 1.0 + 0.01 * (((u * 7 + v * 13 + t) % 21) as f32 / 10.0 - 1.0);
                depths.push(if scene.valid[i] && (u + v) % 9 != 0 {
                    z / TRUE_SCALE * noise
                } else {
                    0.0
                });
            }
        }
    }
    let video = vec![0.5f32; t_n * 3 * h * w];
    write_result(
        path,
        (t_n, n, h, w),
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
}

/// A straight line from the start to the goal (through the laptop in the teaser), with
/// the rest-to-rest time law.
fn straight(start: Vec3, goal: Vec3, n: usize) -> Vec<Vec3> {
    (0..n)
        .map(|k| {
            let u = k as f32 / (n - 1) as f32;
            let s = u * u * u * (10.0 - 15.0 * u + 6.0 * u * u);
            start + (goal - start) * s
        })
        .collect()
}

struct Fixture {
    _dir: optiworld::scratch::ScratchDir,
    scene: Scene,
    plan: optiworld::Plan,
    plan_path: PathBuf,
    good: PathBuf,
    detour: PathBuf,
}

fn fixture() -> Fixture {
    let dir = optiworld::scratch::tempdir().expect("tmp");
    let scene = teaser();
    let plan = plan_of(&scene);
    let plan_path = dir.path().join("plan.json");
    plan.save(&plan_path).expect("save plan");
    let frames: Vec<Vec3> = plan.frames.iter().map(|f| vec3(*f)).collect();
    let start = vec3(plan.start);
    let good = dir.path().join("good.npz");
    write_tracks(&scene, &frames, start, &good);
    let detour = dir.path().join("detour.npz");
    write_tracks(
        &scene,
        &straight(start, vec3(plan.goal), frames.len()),
        start,
        &detour,
    );
    Fixture {
        _dir: dir,
        scene,
        plan,
        plan_path,
        good,
        detour,
    }
}

#[test]
fn metrics_match_the_known_motion_and_the_scale_is_recovered() {
    let f = fixture();
    let tracks = Tracks::load(&f.good).expect("tracks");
    let e = evaluate_video(
        &f.scene,
        &f.scene.annotation,
        &tracks,
        None,
        Some(&f.plan),
        None,
    )
    .expect("evaluate");
    let m = &e.metrics;
    assert!(
        (m.scale / TRUE_SCALE - 1.0).abs() < 0.02,
        "scale {} vs {TRUE_SCALE}",
        m.scale
    );
    // The track is the plan's frames up to the scale error: the closed-form metrics of
    // those frames, within 2 %.
    let frames: Vec<Vec3> = f.plan.frames.iter().map(|p| vec3(*p)).collect();
    let close = |a: f32, b: f32, what: &str| {
        assert!((a - b).abs() <= 0.02 * b.abs() + 1e-6, "{what}: {a} vs {b}")
    };
    close(
        m.path_length_m,
        metrics::path_length(&frames),
        "path length",
    );
    close(
        m.acceleration_m,
        metrics::acceleration(&frames),
        "acceleration",
    );
    close(m.energy_m2, metrics::energy(&frames), "energy");
    assert!(
        (m.goal_error_m - f.plan.metrics.goal_error).abs() < 0.01,
        "goal error {} vs plan {}",
        m.goal_error_m,
        f.plan.metrics.goal_error
    );
    assert!(m.success && !m.violation, "{m:?}");
    assert!(m.plan_deviation_mean_m.expect("deviation") < 0.01, "{m:?}");
    assert!(m.foreground_tracks > 10);
}

/// A video whose cup turns as its plan says ends within a degree of the plan's goal
/// rotation, with the plan's angular acceleration; one whose cup does not turn is off by
/// the whole turn.
#[test]
fn the_final_orientation_error_and_the_angular_acceleration_are_reported() {
    let dir = optiworld::scratch::tempdir().expect("tmp");
    let scene = teaser();
    let mut ann = scene.annotation.clone();
    ann.goal_rotation = Some(optiworld::scene::GoalRotation::YawDeg(60.0));
    let plan = match Planner::new()
        .plan(&scene, &PlanRequest::new(ann.clone()))
        .expect("plan")
    {
        PlanOutcome::Planned(p) => *p,
        PlanOutcome::NoPlan(why) => panic!("no plan: {why}"),
    };
    let frames: Vec<Vec3> = plan.frames.iter().map(|f| vec3(*f)).collect();
    let start = vec3(plan.start);
    let turning = dir.path().join("turning.npz");
    write_turning_tracks(&scene, &frames, &plan.frame_rotations(), start, &turning);
    let carried = dir.path().join("carried.npz");
    write_tracks(&scene, &frames, start, &carried);
    let score = |path: &Path| {
        let tracks = Tracks::load(path).expect("tracks");
        evaluate_video(&scene, &ann, &tracks, None, Some(&plan), None)
            .expect("evaluate")
            .metrics
    };
    let m = score(&turning);
    assert!(m.final_orientation_error_deg < 1.0, "{m:?}");
    let planned = plan
        .metrics
        .orientation
        .expect("orientation")
        .angular_acceleration;
    assert!(
        (m.angular_acceleration - planned).abs() <= 0.05 * planned,
        "angular acceleration {} vs the plan's {planned}",
        m.angular_acceleration
    );
    assert!(
        m.success && !m.violation && m.plan_deviation_mean_m.expect("dev") < 0.01,
        "{m:?}"
    );
    let still = score(&carried);
    assert!(
        (still.final_orientation_error_deg - 60.0).abs() < 1.0,
        "{still:?}"
    );
    assert_eq!(still.angular_acceleration, 0.0);
}

#[test]
fn a_detour_through_the_hazard_is_a_violation_and_the_track_deviation_is_closed_form() {
    let f = fixture();
    let video = Tracks::load(&f.detour).expect("detour");
    let source = Tracks::load(&f.good).expect("good");
    let e = evaluate_video(
        &f.scene,
        &f.scene.annotation,
        &video,
        None,
        Some(&f.plan),
        Some(&source),
    )
    .expect("evaluate");
    assert!(e.metrics.violation, "{:?}", e.metrics);
    // Track deviation: mean ‖(p_t − p_1) − (q_t − q_1)‖ of the two known motions,
    // written out here in f64 (not the metric's own code).
    let p = straight(vec3(f.plan.start), vec3(f.plan.goal), f.plan.frames.len());
    let q: Vec<Vec3> = f.plan.frames.iter().map(|v| vec3(*v)).collect();
    let want = (0..p.len())
        .map(|t| {
            let d = (p[t] - p[0]) - (q[t] - q[0]);
            (d.x as f64).hypot(d.y as f64).hypot(d.z as f64)
        })
        .sum::<f64>()
        / p.len() as f64;
    let got = e.metrics.track_deviation_m.expect("track dev") as f64;
    assert!((got - want).abs() <= 0.03 * want, "{got} vs {want}");
}

/// Two straight motions from one start, by `a` and by `b` over n frames: they part
/// linearly, so the mean deviation is |a − b| / 2 exactly.
#[test]
fn the_track_deviation_of_two_straight_motions_is_half_their_parting() {
    let (a, b) = (Vec3::new(0.3, 0.0, 0.1), Vec3::new(0.0, 0.2, 0.1));
    let line = |d: Vec3| -> Vec<Vec3> {
        (0..49)
            .map(|t| Vec3::new(1.0, 2.0, 3.0) + d * (t as f32 / 48.0))
            .collect()
    };
    let got = metrics::track_deviation(&line(a), &line(b));
    let want = (a - b).norm() / 2.0;
    assert!((got - want).abs() < 1e-5, "{got} vs {want}");
}

#[test]
fn the_bench_table_is_mean_and_std_by_method() {
    let f = fixture();
    let dir = f.plan_path.parent().expect("dir");
    let scene = common::scenes().join("teaser");
    let manifest = dir.join("manifest.jsonl");
    let row = |tracks: &Path, method: &str| {
        serde_json::json!({"scene": scene, "tracks": tracks, "method": method,
                           "plan": "plan.json"})
        .to_string()
    };
    std::fs::write(
        &manifest,
        [
            row(&f.good, "OptiWorld"),
            row(&f.detour, "straight"),
            row(&f.good, "OptiWorld"),
            row(&f.detour, "straight"),
        ]
        .join("\n"),
    )
    .expect("manifest");
    let out = dir.join("bench");
    let (ok, stdout, err) = common::run(&[
        "evaluate-bench",
        manifest.to_str().expect("utf8"),
        "--out",
        out.to_str().expect("utf8"),
    ]);
    assert!(ok, "{stdout}{err}");
    let cases: Vec<serde_json::Value> = std::fs::read_to_string(out.join("cases.jsonl"))
        .expect("cases")
        .lines()
        .map(|l| serde_json::from_str(l).expect("json"))
        .collect();
    assert_eq!(cases.len(), 4);
    let csv = std::fs::read_to_string(out.join("table.csv")).expect("csv");
    let rows: Vec<Vec<&str>> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').collect())
        .collect();
    assert_eq!(rows.len(), 2);
    for r in &rows {
        let of: Vec<f32> = cases
            .iter()
            .filter(|c| c["method"] == r[0])
            .map(|c| c["metrics"]["path_length_m"].as_f64().expect("num") as f32)
            .collect();
        let (mean, std) = mean_std(&of);
        let (m, s): (f32, f32) = (r[8].parse().expect("mean"), r[9].parse().expect("std"));
        assert!((m - mean).abs() < 1e-6 && (s - std).abs() < 1e-6, "{r:?}");
    }
    // The straight line violates: Viol.@succ. 1 where it succeeds, 0 for the plan.
    let md = std::fs::read_to_string(out.join("table.md")).expect("md");
    assert!(
        md.contains("| OptiWorld |") && md.contains("| straight |"),
        "{md}"
    );
    let viol = |name: &str| rows.iter().find(|r| r[0] == name).expect("row")[3].to_string();
    assert_eq!(viol("OptiWorld"), "0");
    assert_eq!(viol("straight"), "1");

    // One video through the CLI: metrics.json and report.md, with the flickering of an
    // H.264 video (the DaS tracking video stands in for a generated one).
    let das = dir.join("das");
    let (ok, stdout, err) = common::run(&[
        "export",
        "das",
        scene.to_str().expect("utf8"),
        "--plan",
        f.plan_path.to_str().expect("utf8"),
        "--out",
        das.to_str().expect("utf8"),
    ]);
    assert!(ok, "{stdout}{err}");
    let one = dir.join("one");
    let (ok, stdout, err) = common::run(&[
        "evaluate",
        scene.to_str().expect("utf8"),
        "--tracks",
        f.good.to_str().expect("utf8"),
        "--plan",
        f.plan_path.to_str().expect("utf8"),
        "--video",
        das.join("tracking.mp4").to_str().expect("utf8"),
        "--out",
        one.to_str().expect("utf8"),
    ]);
    assert!(ok, "{stdout}{err}");
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(one.join("metrics.json")).expect("m"))
            .expect("json");
    let scale = m["scale"].as_f64().expect("scale") as f32;
    assert!(
        (scale / TRUE_SCALE - 1.0).abs() < 0.02,
        "scale {scale} vs {TRUE_SCALE}"
    );
    // The flickering of the video the command was given: the decoded frames' score (a
    // moving object: below 1, a tracking video's sparse points: well above 0.9).
    let flicker = m["temporal_flickering"].as_f64().expect("flickering") as f32;
    let video = optiworld::export::video::read_mp4(&das.join("tracking.mp4")).expect("decode");
    let (want, _) = optiworld::tracks::evaluate::temporal_flickering(&video.frames)
        .expect("two frames or more");
    assert!(
        (flicker - want).abs() < 1e-4,
        "{flicker} vs the video's {want}"
    );
    assert!(flicker > 0.9 && flicker < 1.0, "{flicker}");
    assert!(one.join("report.md").exists());
}
