//! Turning the object: a goal rotation is reached with proper rotations in every frame,
//! a turn that would sweep the object through an obstacle is made where it clears
//! (judged here with the turned hull), an object that carries liquid stays upright, the
//! tracking video of a turning box equals an independent projection of its turned points,
//! and Kabsch recovers a rotation from noisy tracks.

mod common;

use common::scenes;
use optiworld::math::{Mat3, Vec3, vec3};
use optiworld::plan::plan_file::from_rows;
use optiworld::scene::{GoalRotation, Label};
use optiworld::synth::SynthScene;
use optiworld::synth::raycast::{Camera, Primitive, Shape, Texture};
use optiworld::{Plan, PlanOutcome, PlanRequest, Planner, Scene};
use parry3d::query::PointQuery;

const TABLE_Z: f32 = 0.75;

/// A 30 × 6 × 6 cm box on a table (world X right, Y away, Z up), to be carried 55 cm to
/// the left, seen from above; with `slot`, it starts in a slot between two 25 cm walls,
/// 2 cm from each, over its right part, so it cannot turn where it starts: its right end
/// would swing into a wall.
fn box_scene(slot: bool) -> SynthScene {
    let label = |id: u16, name: &str| Label {
        id,
        name: name.into(),
        role: None,
        risk: None,
    };
    let cuboid = |center: Vec3, half: Vec3, label: u16, color: [u8; 3]| Primitive {
        shape: Shape::Cuboid {
            center,
            half,
            world_from_local: Mat3::identity(),
        },
        label,
        color,
        texture: Texture::Plain,
    };
    let mut primitives = vec![
        cuboid(
            Vec3::new(0.0, 0.5, TABLE_Z - 0.02),
            Vec3::new(0.75, 0.35, 0.02),
            1,
            [168, 124, 82],
        ),
        cuboid(
            Vec3::new(0.3, 0.5, TABLE_Z + 0.03),
            Vec3::new(0.15, 0.03, 0.03),
            2,
            [200, 60, 50],
        ),
    ];
    if slot {
        primitives.push(cuboid(
            Vec3::new(0.35, 0.58, TABLE_Z + 0.125),
            Vec3::new(0.15, 0.03, 0.125),
            3,
            [60, 90, 160],
        ));
        primitives.push(cuboid(
            Vec3::new(0.35, 0.42, TABLE_Z + 0.125),
            Vec3::new(0.15, 0.03, 0.125),
            3,
            [60, 90, 160],
        ));
    }
    SynthScene {
        name: "box".into(),
        primitives,
        labels: vec![label(1, "table"), label(2, "box"), label(3, "book")],
        camera: Camera::look_at(
            Vec3::new(0.05, 0.47, 1.6),
            Vec3::new(0.05, 0.5, TABLE_Z),
            62.0,
            480,
            320,
        ),
        object: 2,
        goal_world: Vec3::new(-0.25, 0.5, TABLE_Z),
        instruction: "Move the box to the left of the table.".into(),
        up_known: true,
    }
}

/// The box of [`box_scene`] to be put into a compartment 12 cm wide (along X) and 40 cm
/// deep between two 15 cm high blocks on the left of the table, seen from above: it fits
/// there only turned a quarter turn.
fn compartment_scene() -> SynthScene {
    let mut s = box_scene(false);
    for x in [-0.36, -0.14] {
        s.primitives.push(Primitive {
            shape: Shape::Cuboid {
                center: Vec3::new(x, 0.5, TABLE_Z + 0.075),
                half: Vec3::new(0.05, 0.2, 0.075),
                world_from_local: Mat3::identity(),
            },
            label: 3,
            color: [60, 90, 160],
            texture: Texture::Plain,
        });
    }
    s.camera = Camera::look_at(
        Vec3::new(0.0, 0.47, 1.6),
        Vec3::new(0.0, 0.5, TABLE_Z),
        62.0,
        480,
        320,
    );
    s.goal_world = Vec3::new(-0.25, 0.5, TABLE_Z);
    s.instruction = "Put the box into the gap between the blocks.".into();
    s
}

/// The scene written and loaded, with unseen space free (the box hides the slot's floor
/// from the camera; the turn, not the unseen space, is under test here).
fn load(s: &SynthScene, dir: &std::path::Path) -> Scene {
    optiworld::synth::write_scene(s, dir).expect("write");
    let mut scene = Scene::load(dir).expect("load");
    scene.annotation.filters.unseen_occupied = false;
    scene
}

fn plan_with(scene: &Scene, rotation: Option<GoalRotation>, allow_tilt: bool) -> Plan {
    let mut ann = scene.annotation.clone();
    ann.goal_rotation = rotation;
    ann.allow_tilt = allow_tilt;
    plan_of(scene, ann)
}

fn plan_of(scene: &Scene, ann: optiworld::Annotation) -> Plan {
    match Planner::new()
        .plan(scene, &PlanRequest::new(ann))
        .expect("world")
    {
        PlanOutcome::Planned(p) => *p,
        PlanOutcome::NoPlan(why) => panic!("no plan: {why}"),
    }
}

/// The rotation by `angle` radians about the unit `axis` (Rodrigues), written out here
/// rather than taken from the library.
fn rodrigues(axis: Vec3, angle: f32) -> Mat3 {
    let k = axis.normalize();
    let kx = Mat3::new(0.0, -k.z, k.y, k.z, 0.0, -k.x, -k.y, k.x, 0.0);
    Mat3::identity() + kx * angle.sin() + kx * kx * (1.0 - angle.cos())
}

fn angle_deg(a: &Mat3, b: &Mat3) -> f32 {
    (((a.transpose() * b).trace() - 1.0) * 0.5)
        .clamp(-1.0, 1.0)
        .acos()
        .to_degrees()
}

#[test]
fn a_quarter_yaw_ends_within_two_degrees_with_rotations_in_every_frame() {
    let dir = optiworld::scratch::tempdir().expect("tmp");
    let scene = load(&box_scene(false), dir.path());
    let plan = plan_with(&scene, Some(GoalRotation::YawDeg(90.0)), false);
    assert!(plan.unreached().is_none(), "{:?}", plan.unreached());
    assert_eq!(plan.rotations.len(), plan.frames.len());
    for (t, r) in plan.frame_rotations().iter().enumerate() {
        assert!(
            (r.determinant() - 1.0).abs() < 1e-4,
            "frame {t}: det {}",
            r.determinant()
        );
        assert!(
            (r.transpose() * r - Mat3::identity()).abs().max() < 1e-4,
            "frame {t} is not orthonormal: {r}"
        );
    }
    let asked = rodrigues(scene.up, 90f32.to_radians());
    let end = plan.frame_rotations()[plan.frames.len() - 1];
    assert!(
        angle_deg(&end, &asked) < 2.0,
        "ends {:.2}° off",
        angle_deg(&end, &asked)
    );
    assert!(angle_deg(&plan.frame_rotations()[0], &Mat3::identity()) < 1e-3);
    // Counter-clockwise seen from above: the box's long axis (world X, the camera's x
    // nearly) turns towards world Y (away from the camera).
    let away = scene.up.cross(&Vec3::x()).normalize();
    assert!(
        (end * Vec3::x()).dot(&away) > 0.9,
        "turned the wrong way: {end}"
    );
    let o = plan.metrics.orientation.expect("orientation metrics");
    assert!(
        o.final_error_deg < 2.0 && o.angular_acceleration > 0.0,
        "{o:?}"
    );

    // plan.json and object_motions.json carry the same rotations.
    let out = optiworld::scratch::tempdir().expect("tmp");
    optiworld::export::das::export_das(&scene, &plan, &Default::default(), out.path())
        .expect("export");
    let saved = Plan::load(&out.path().join("plan.json")).expect("plan");
    assert_eq!(saved.rotations, plan.rotations);
    let motions =
        optiworld::export::das::read_object_motions(&out.path().join("object_motions.json"))
            .expect("motions");
    let c = vec3(plan.start);
    for (t, m) in motions.iter().enumerate() {
        let r = from_rows(&plan.rotations[t]);
        let block = Mat3::from_fn(|i, j| m[i][j]);
        assert!((block - r).abs().max() < 1e-6, "frame {t}");
        // p' = R (p − c) + c + Δ_t: the centroid goes to the frame position, and a point
        // 10 cm to the side turns with the object.
        let p = c + Vec3::new(0.1, 0.0, 0.0);
        let moved = optiworld::export::das::apply_motion(m, [p.x, p.y, p.z]);
        let expected = r * (p - c) + vec3(plan.frames[t]);
        assert!((moved - expected).norm() < 1e-5, "frame {t}");
    }
}

/// Frames at which the box, turned by `rotations` about its start centroid and carried
/// to `frames`, holds a point of the blocks (the slot's sides, the compartment's) deeper
/// than 1 cm inside its convex hull (parry3d): the hull of the points the camera sees on
/// it and of the same points dropped to its lowest one along up (the camera sees its top
/// and one end; the box is solid below them).
fn frames_in_walls(scene: &Scene, plan: &Plan, rotations: &[Mat3]) -> Vec<usize> {
    let c = vec3(plan.start);
    let seen: Vec<Vec3> = scene
        .valid_indices()
        .filter(|&i| scene.label_map[i] == plan.object)
        .map(|i| vec3(scene.points[i]) - c)
        .collect();
    let lowest = seen
        .iter()
        .map(|p| p.dot(&scene.up))
        .fold(f32::INFINITY, f32::min);
    let body: Vec<Vec3> = seen
        .iter()
        .flat_map(|p| [*p, p - scene.up * (p.dot(&scene.up) - lowest)])
        .collect();
    let walls: Vec<Vec3> = scene
        .valid_indices()
        .filter(|&i| {
            scene
                .labels
                .iter()
                .any(|l| l.id == scene.label_map[i] && l.name == "book")
        })
        .map(|i| vec3(scene.points[i]))
        .collect();
    assert!(!walls.is_empty() && !body.is_empty());
    let mut hits = Vec::new();
    for (t, f) in plan.frames.iter().enumerate() {
        let turned: Vec<parry3d::math::Vector> = body
            .iter()
            .map(|p| {
                let q = rotations[t] * p + vec3(*f);
                parry3d::math::Vector::new(q.x, q.y, q.z)
            })
            .collect();
        let hull = parry3d::shape::ConvexPolyhedron::from_convex_hull(&turned).expect("hull");
        let pose = parry3d::math::Pose::IDENTITY;
        let deep = walls.iter().any(|w| {
            let q = parry3d::math::Vector::new(w.x, w.y, w.z);
            let proj = hull.project_point(&pose, q, false);
            proj.is_inside && (proj.point - q).length() > 0.01
        });
        if deep {
            hits.push(t);
        }
    }
    hits
}

#[test]
fn a_turn_that_would_sweep_through_the_slot_at_the_start_is_made_where_it_clears() {
    let dir = optiworld::scratch::tempdir().expect("tmp");
    let scene = load(&box_scene(true), dir.path());
    let plan = plan_with(&scene, Some(GoalRotation::YawDeg(90.0)), false);
    assert!(plan.unreached().is_none(), "{:?}", plan.unreached());
    let turn = plan.turn.expect("turn");
    // Turning over the whole motion (what a planner blind to the walls would do) puts
    // the box into a wall: the case is a real one.
    let goal = from_rows(&turn.goal_rotation);
    let axis_angle = optiworld::plan::so3::log(&goal);
    let n = plan.frames.len();
    let whole: Vec<Mat3> = (0..n)
        .map(|t| {
            let s = optiworld::plan::time_law::min_jerk(t as f32 / (n - 1) as f32);
            rodrigues(axis_angle, axis_angle.norm() * s)
        })
        .collect();
    let blind = frames_in_walls(&scene, &plan, &whole);
    assert!(
        !blind.is_empty(),
        "turning from the start clears the slot: no test (frames {:?} … {:?}, {:?}, {:?})",
        &plan.frames[..4],
        &plan.frames[20..24],
        turn.window,
        plan.notes
    );
    // The plan turns later, clear of the walls, and still ends turned.
    let planned = frames_in_walls(&scene, &plan, &plan.frame_rotations());
    assert!(
        planned.is_empty(),
        "the planned turn enters the slot at frames {planned:?}"
    );
    assert!(turn.window.start > 0.0, "{:?}", turn.window);
    assert!(!plan.metrics.violation, "{:?}", plan.metrics);
    let end = plan.frame_rotations()[n - 1];
    assert!(angle_deg(&end, &rodrigues(scene.up, 90f32.to_radians())) < 2.0);
    assert!(
        plan.notes
            .iter()
            .any(|n| n.contains("turning over the whole motion")),
        "{:?}",
        plan.notes
    );
}

#[test]
fn a_box_that_fits_its_goal_only_turned_is_turned_into_it() {
    let dir = optiworld::scratch::tempdir().expect("tmp");
    let scene = load(&compartment_scene(), dir.path());
    // As it stands the box cannot be there: the blocks overlap it.
    let mut ann = scene.annotation.clone();
    ann.goal_rotation = None;
    let unturned = Planner::new()
        .plan(&scene, &PlanRequest::new(ann))
        .expect("world");
    let refused = match &unturned {
        PlanOutcome::NoPlan(why) => why.to_string(),
        PlanOutcome::Planned(p) => p.notes.join("; "),
    };
    assert!(refused.contains("book"), "{refused}");
    // Turned a quarter turn it goes in, clear of the blocks all the way.
    let plan = plan_with(&scene, Some(GoalRotation::YawDeg(90.0)), false);
    assert!(plan.unreached().is_none(), "{:?}", plan.unreached());
    assert!(plan.metrics.goal_error < 0.03, "{:?}", plan.metrics);
    assert!(
        plan.notes
            .iter()
            .any(|n| n.contains("fits its goal only turned")),
        "{:?}",
        plan.notes
    );
    let n = plan.frames.len();
    let end = plan.frame_rotations()[n - 1];
    assert!(angle_deg(&end, &rodrigues(scene.up, 90f32.to_radians())) < 2.0);
    let inside = frames_in_walls(&scene, &plan, &plan.frame_rotations());
    assert!(
        inside.is_empty(),
        "the box enters a block at frames {inside:?}"
    );
    assert!(!plan.metrics.violation, "{:?}", plan.metrics);
}

fn teaser() -> Scene {
    Scene::load(&scenes().join("teaser")).expect("teaser")
}

/// The largest tilt over a plan's frames, degrees.
fn largest_tilt(plan: &Plan, up: Vec3) -> f32 {
    plan.frame_rotations()
        .iter()
        .map(|r| (r * up).dot(&up).clamp(-1.0, 1.0).acos().to_degrees())
        .fold(0.0, f32::max)
}

#[test]
fn a_cup_of_water_never_tilts_past_its_limit_unless_pouring_is_asked_for() {
    let scene = teaser();
    // 45° about a horizontal axis, plus a quarter turn about up.
    let side = scene.up.cross(&Vec3::x()).normalize();
    let tip = rodrigues(side, 45f32.to_radians()) * rodrigues(scene.up, 90f32.to_radians());
    let v = optiworld::plan::so3::log(&tip).map(f32::to_degrees);
    let asked = Some(GoalRotation::AxisAngleDeg([v.x, v.y, v.z]));
    let upright = plan_with(&scene, asked, false);
    let limit = upright.weights.max_tilt;
    assert_eq!(limit, 10.0);
    let tilt = largest_tilt(&upright, scene.up);
    assert!(tilt <= limit + 0.01, "tilts {tilt:.2}° past {limit}°");
    assert!(
        tilt > limit - 0.5,
        "the tilt asked is kept up to the limit: {tilt:.2}°"
    );
    assert!(
        upright.notes.iter().any(|n| n.contains("carries liquid")),
        "{:?}",
        upright.notes
    );
    assert_eq!(upright.turn.and_then(|t| t.upright_limit_deg), Some(10.0));
    // Asked for: the cup tilts all the way.
    let pouring = plan_with(&scene, asked, true);
    assert!((largest_tilt(&pouring, scene.up) - 45.0).abs() < 1.0);
    let mut ann = scene.annotation.clone();
    ann.goal_rotation = asked;
    ann.instruction = "Pour the water onto the other side of the laptop.".into();
    let said = plan_of(&scene, ann);
    assert!((largest_tilt(&said, scene.up) - 45.0).abs() < 1.0);
}

/// An independent DaS projection of frame `m`: every point (the background as it is, the
/// object's points moved by `m` in double precision), sorted far to near by one stable
/// sort (the background first where depths are equal), each a 3×3 square at the
/// truncated pixel.
fn reference_frame(
    points: &optiworld::export::das::TrackingPoints,
    k: &optiworld::scene::Intrinsics,
    m: &[[f32; 4]; 4],
) -> Vec<u8> {
    let turn = |p: [f32; 3]| -> [f32; 3] {
        let mut q = [0f32; 3];
        for (i, row) in m.iter().take(3).enumerate() {
            // The same sum order as M·p written out (x, y, z, then the translation).
            let acc = row[0] as f64 * p[0] as f64
                + row[1] as f64 * p[1] as f64
                + row[2] as f64 * p[2] as f64
                + row[3] as f64;
            q[i] = acc as f32;
        }
        q
    };
    let mut all: Vec<([f32; 3], [u8; 3])> = points.statics.clone();
    all.extend(points.moving.iter().map(|(p, c)| (turn(*p), *c)));
    all.sort_by(|a, b| b.0[2].total_cmp(&a.0[2]));
    let (w, h) = (k.width as i64, k.height as i64);
    let mut frame = vec![0u8; (w * h * 3) as usize];
    for (p, c) in all {
        if p[2] <= 1e-6 {
            continue;
        }
        let u = (k.fx * p[0] / p[2] + k.cx) as i64;
        let v = (k.fy * p[1] / p[2] + k.cy) as i64;
        if u < 0 || u >= w || v <= 0 || v >= h {
            continue;
        }
        for y in (v - 1).max(0)..=(v + 1).min(h - 1) {
            for x in (u - 1).max(0)..=(u + 1).min(w - 1) {
                let o = ((y * w + x) * 3) as usize;
                frame[o..o + 3].copy_from_slice(&c);
            }
        }
    }
    frame
}

#[test]
fn the_tracking_video_of_a_turning_box_is_its_turned_points_projected() {
    use optiworld::export::das;
    let dir = optiworld::scratch::tempdir().expect("tmp");
    let scene = load(&box_scene(false), dir.path());
    let plan = plan_with(&scene, Some(GoalRotation::YawDeg(90.0)), false);
    let out = optiworld::scratch::tempdir().expect("tmp");
    das::export_das(&scene, &plan, &Default::default(), out.path()).expect("export");
    let motions = das::read_object_motions(&out.path().join("object_motions.json")).expect("m");
    let fit = das::Fit::Stretch;
    let k = fit.intrinsics(&scene.intrinsics);
    let points = das::tracking_points(&scene, fit, |i| scene.label_map[i] == plan.object);
    let rendered = das::render_motions(&points, &k, &motions);
    assert_eq!(rendered.len(), 49);
    for t in 0..49 {
        let reference = reference_frame(&points, &k, &motions[t]);
        let differ = rendered[t]
            .chunks(3)
            .zip(reference.chunks(3))
            .filter(|(a, b)| a != b)
            .count();
        assert_eq!(differ, 0, "frame {t}: {differ} pixels differ");
    }
    // The turn shows: the last frame differs from the box carried without turning.
    let carried = das::render_frame(&points, &k, das::plan_shifts(&plan)[48]);
    let turned = rendered[48]
        .chunks(3)
        .zip(carried.chunks(3))
        .filter(|(a, b)| a != b)
        .count();
    assert!(turned > 500, "only {turned} pixels show the turn");
    // The video holds those frames (within the encoder's loss).
    let decoded =
        optiworld::export::video::read_mp4(&out.path().join("tracking.mp4")).expect("mp4");
    assert_eq!(decoded.frames.len(), 49);
    let err: f64 = rendered[48]
        .iter()
        .zip(&decoded.frames[48])
        .map(|(a, b)| (*a as f64 - *b as f64).abs())
        .sum::<f64>()
        / rendered[48].len() as f64;
    assert!(err < 6.0, "mean decode error {err}");
}

#[test]
fn kabsch_recovers_a_known_rotation_from_noisy_tracks_within_a_degree() {
    // 300 points over a 12 cm object, turned 35° about a tilted axis and moved, with
    // 2 mm Gaussian-like noise on every coordinate.
    let mut seed = 7u64;
    let mut uniform = || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (seed >> 40) as f32 / (1u64 << 24) as f32
    };
    let mut noise = || (0..4).map(|_| uniform() - 0.5).sum::<f32>() * 0.002 * 1.7;
    let truth = rodrigues(Vec3::new(0.2, -1.0, 0.4), 35f32.to_radians());
    let shift = Vec3::new(0.3, -0.05, 0.1);
    let mut a = Vec::new();
    let mut b = Vec::new();
    for i in 0..300 {
        let f = i as f32;
        let p = Vec3::new(
            (f * 0.618).fract() - 0.5,
            (f * 0.414).fract() - 0.5,
            (f * 0.732).fract() - 0.5,
        ) * 0.12
            + Vec3::new(0.0, 0.1, 0.9);
        a.push(p + Vec3::new(noise(), noise(), noise()));
        b.push(truth * p + shift + Vec3::new(noise(), noise(), noise()));
    }
    let (r, t) = optiworld::tracks::rotation::kabsch(&a, &b).expect("rotation");
    let err = angle_deg(&r, &truth);
    assert!(err < 1.0, "off by {err:.3}°");
    assert!((t - shift).norm() < 0.01, "translation {t} vs {shift}");
    assert!((r.determinant() - 1.0).abs() < 1e-4);
}

#[test]
fn a_bad_rotation_is_refused_naming_the_flag_or_the_file() {
    let teaser = scenes().join("teaser");
    let teaser = teaser.to_str().expect("utf8");
    common::run_fails_with(
        &["plan", teaser, "--goal-yaw", "400"],
        &["--goal-yaw", "360"],
    );
    common::run_fails_with(
        &["plan", teaser, "--goal-rotation", "1,2"],
        &["--goal-rotation", "3 comma-separated"],
    );
    common::run_fails_with(
        &[
            "plan",
            teaser,
            "--goal-yaw",
            "90",
            "--goal-rotation",
            "0,0,1",
        ],
        &["cannot be used with"],
    );
    // In a file: the annotation names itself and the value.
    let dir = optiworld::scratch::tempdir().expect("tmp");
    common::copy_dir(&scenes().join("teaser"), dir.path());
    let path = dir.path().join("annotation.json");
    let mut ann: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&path).expect("read")).expect("json");
    ann["goal_rotation"] = serde_json::json!({ "axis_angle_deg": [0.0, 500.0, 0.0] });
    std::fs::write(&path, ann.to_string()).expect("write");
    let scene = dir.path().to_str().expect("utf8");
    common::run_fails_with(
        &["plan", scene],
        &["annotation.json", "goal_rotation", "360"],
    );
    ann["goal_rotation"] = serde_json::json!({ "pitch": 3 });
    std::fs::write(&path, ann.to_string()).expect("write");
    common::run_fails_with(&["plan", scene], &["annotation.json", "expected `yaw_deg`"]);
}
