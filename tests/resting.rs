//! Resting ends: a plan's last frame puts the object on its support — its bottom within
//! 3 mm of the support's plane under it, nothing overlapping, the last approach along up —
//! on the bundled scenes and on real Kinect frames (the mOSD learn set, where
//! `OPTIWORLD_MOSD_DIR` names it), whose table plane is fitted to its ground-truth labels.

mod common;

use std::path::Path;

use optiworld::math::Vec3;
use optiworld::plan::planner::InWorld;
use optiworld::scene::Goal;
use optiworld::{PlanRequest, Planner, Scene};

/// How far the body's bottom may end from its support's plane, metres.
const CONTACT_M: f32 = 0.003;

/// The plane (unit normal along `up`, offset: n·x = d) fitted by least squares to `pts`.
fn plane(pts: &[Vec3], up: &Vec3) -> (Vec3, f32) {
    let c = pts.iter().sum::<Vec3>() / pts.len() as f32;
    let mut m = optiworld::math::Mat3::zeros();
    for p in pts {
        let d = p - c;
        m += d * d.transpose();
    }
    let eig = m.symmetric_eigen();
    let k = eig.eigenvalues.imin();
    let mut n: Vec3 = eig.eigenvectors.column(k).into_owned();
    if n.dot(up) < 0.0 {
        n = -n;
    }
    (n, n.dot(&c))
}

/// What one plan's end looks like: the bottom's signed height above the support's plane
/// (fitted to `support` points within 12 cm of the final centroid), the angle of the last
/// 5 mm of motion from up, and whether the plan reached its goal without a violation.
struct End {
    gap_m: f32,
    /// The plane's RMS residual over the points it was fitted to, metres.
    rms_m: f32,
    /// The bottom's height above the highest support point under the middle half of the
    /// body's footprint, metres.
    above_highest_m: f32,
    approach_deg: f32,
    clean: bool,
}

fn end_of(scene: &Scene, annotation: optiworld::Annotation, support: &[Vec3]) -> Option<End> {
    let mut planner = Planner::new();
    let planned = match planner
        .plan_in_world(scene, &PlanRequest::new(annotation))
        .unwrap_or_else(|e| panic!("{}: {e}", scene.name))
    {
        InWorld::Planned(p) => p,
        InWorld::NoPlan(why) => {
            eprintln!("{}: no plan: {why}", scene.name);
            return None;
        }
    };
    let plan = &planned.plan;
    let up = scene.up;
    // The resting pose is a fixed point: asked for again from itself, it stays (a level
    // found by a share of the points under the footprint climbed the side of a thing in
    // the footprint's box, 9 mm each time).
    let body = optiworld::plan::metrics::Body::new(&planned.world);
    let rest_of = |g: &Vec3| optiworld::plan::resting::resting_pose(&planned.world, &body, g);
    if let Some(rest) = planned.world.goals_in_grid.first().and_then(rest_of)
        && let Some(again) = rest_of(&rest)
    {
        assert!(
            (again - rest).norm() <= 1e-3,
            "{}: resting pose {rest:?}, asked again from there {again:?}",
            scene.name
        );
    }
    let last = optiworld::math::vec3(*plan.frames.last().expect("frames"));
    // The bottom: the centroid less its height above the bottom (the world's body box).
    let bottom = last + up * planned.world.body_min_in_grid.z;
    // The support's points within 12 cm across and 5 cm along up of the bottom (the
    // board under it, not the shelf's others).
    let near: Vec<Vec3> = support
        .iter()
        .copied()
        .filter(|p| {
            let d = p - bottom;
            (d - up * d.dot(&up)).norm() < 0.12 && d.dot(&up).abs() < 0.05
        })
        .collect();
    assert!(
        near.len() >= 50,
        "{}: {} support points",
        scene.name,
        near.len()
    );
    let (n, d) = plane(&near, &up);
    let gap_m = (n.dot(&bottom) - d) / n.dot(&up);
    let rms_m =
        (near.iter().map(|p| (n.dot(p) - d).powi(2)).sum::<f32>() / near.len() as f32).sqrt();
    // Under the middle half of the footprint (grid frame: x, y across, z up).
    let g = planned.world.grid.grid_from_scene;
    let (lo, hi) = (
        planned.world.body_min_in_grid,
        planned.world.body_max_in_grid,
    );
    let last_g = g * last;
    let under = support
        .iter()
        .map(|p| g * p)
        .filter(|q| {
            let d = q - last_g;
            (0..2).all(|a| d[a] >= 0.5 * lo[a] && d[a] <= 0.5 * hi[a]) && (d.z - lo.z).abs() < 0.05
        })
        .map(|q| q.z)
        .fold(f32::NEG_INFINITY, f32::max);
    let above_highest_m = last_g.z + lo.z - under;
    // The last 5 mm of the motion, frames back from the end.
    let frames: Vec<Vec3> = plan
        .frames
        .iter()
        .map(|f| optiworld::math::vec3(*f))
        .collect();
    let from = frames
        .iter()
        .rev()
        .find(|f| (*f - last).norm() >= 0.005)
        .copied()
        .unwrap_or(frames[0]);
    let way = last - from;
    let approach_deg = (-way.normalize().dot(&up))
        .clamp(-1.0, 1.0)
        .acos()
        .to_degrees();
    Some(End {
        gap_m,
        rms_m,
        above_highest_m,
        approach_deg,
        clean: plan.status == optiworld::plan::PlanStatus::Reached && !plan.metrics.violation,
    })
}

/// The scene points of the pixels whose label passes `keep`.
fn points_where(scene: &Scene, keep: impl Fn(u16) -> bool) -> Vec<Vec3> {
    (0..scene.points.len())
        .filter(|&i| scene.valid[i] && keep(scene.label_map[i]))
        .map(|i| optiworld::math::vec3(scene.points[i]))
        .collect()
}

#[test]
fn bundled_plans_end_resting_on_their_support() {
    for name in ["chair", "clutter", "droid", "outlet", "shelf", "teaser"] {
        let scene = Scene::load(&common::scenes().join(name)).expect("scene");
        let annotation = scene.annotation.clone();
        // The support: the label under the goal pixel (or point).
        let goal_px = {
            let g = &annotation.goals[0];
            g.pixel
                .map(|p| p[1] as usize * scene.width + p[0] as usize)
                .or_else(|| {
                    let (u, v) = scene.intrinsics.project(&optiworld::math::vec3(g.point?))?;
                    Some(v as usize * scene.width + u as usize)
                })
                .expect("goal pixel")
        };
        let support_label = scene.label_map[goal_px];
        let support = points_where(&scene, |l| l == support_label);
        let end = end_of(&scene, annotation, &support).expect("a plan");
        eprintln!(
            "{name}: gap {:.2} mm (plane rms {:.2} mm), above the highest point under it {:.2} mm, approach {:.1}°",
            end.gap_m * 1e3,
            end.rms_m * 1e3,
            end.above_highest_m * 1e3,
            end.approach_deg
        );
        assert!(end.clean, "{name}: not reached cleanly");
        // A flat support by its plane; a curved one (the droid's bowl) by the points
        // under the body: resting on them, at most the contact tolerance into them.
        if end.rms_m <= CONTACT_M {
            assert!(
                end.gap_m.abs() <= CONTACT_M,
                "{name}: the bottom ends {:.1} mm from its support's plane",
                end.gap_m * 1e3
            );
        } else {
            assert!(
                (-0.01..=CONTACT_M).contains(&end.above_highest_m),
                "{name}: the bottom ends {:.1} mm above the support under it",
                end.above_highest_m * 1e3
            );
        }
        assert!(
            end.approach_deg <= 10.0,
            "{name}: the last 5 mm come in {:.0}° from up",
            end.approach_deg
        );
    }
}

fn import(pcd: &Path, out: &Path) {
    let (ok, _, err) = common::run(&[
        "import",
        "pcd",
        pcd.to_str().expect("utf8"),
        "--labels-from-field",
        "label",
        "--out",
        out.to_str().expect("utf8"),
    ]);
    assert!(ok, "{}: {err}", pcd.display());
}

#[test]
fn kinect_plans_end_resting_on_the_table() {
    let Some(set) = common::learn_set() else {
        return;
    };
    let dir = optiworld::scratch::tempdir().expect("tmp");
    let files = common::learn_files(&set);
    let (mut planned, mut refused, mut resting, mut failures) = (0, 0, 0, Vec::new());
    let mut gaps = Vec::new();
    for f in files.iter().step_by(3) {
        let out = dir.path().join(f.file_stem().expect("stem"));
        import(f, &out);
        let scene = Scene::load(&out).expect("scene");
        let Some(object) = common::largest_object(&scene) else {
            continue;
        };
        let Some(goal) = common::table_goal(&scene, object) else {
            continue;
        };
        let mut annotation = scene.annotation.clone();
        annotation.object = Some(object);
        annotation.goals = vec![Goal {
            pixel: Some(goal),
            point: None,
        }];
        let support = points_where(&scene, |l| (1..10).contains(&l));
        let Some(end) = end_of(&scene, annotation, &support) else {
            refused += 1;
            continue;
        };
        planned += 1;
        gaps.push(end.gap_m);
        if end.clean && end.gap_m.abs() <= CONTACT_M && end.approach_deg <= 10.0 {
            resting += 1;
        } else {
            failures.push(format!(
                "{}: clean {} gap {:.1} mm approach {:.0}°",
                scene.name,
                end.clean,
                end.gap_m * 1e3,
                end.approach_deg
            ));
        }
    }
    eprintln!(
        "{resting} of {planned} Kinect plans end resting ({refused} goals refused); gaps (mm): {:?}",
        gaps.iter()
            .map(|g| (g * 1e4).round() / 10.0)
            .collect::<Vec<_>>()
    );
    assert!(planned >= 12, "{planned} frames planned");
    assert!(
        failures.is_empty(),
        "{} of {planned} do not end resting:\n  {}",
        failures.len(),
        failures.join("\n  ")
    );
}

/// Table pixels beside other things on `scene` (mOSD labels: 1–9 the table, 10·k + part
/// object k): table all around the pixel (11×11), another object than `object`'s within
/// 20 pixels — where the body's box over the goal takes in the side of that thing. At
/// most `most`, 60 pixels apart.
fn goals_beside_others(scene: &Scene, object: u16, most: usize) -> Vec<[u32; 2]> {
    let (w, h) = (scene.width as i64, scene.height as i64);
    let label = |u: i64, v: i64| {
        (u >= 0 && v >= 0 && u < w && v < h)
            .then(|| (v * w + u) as usize)
            .filter(|&k| scene.valid[k])
            .map(|k| scene.label_map[k])
    };
    let table = |u, v| label(u, v).is_some_and(|l| (1..10).contains(&l));
    let other = |u, v| label(u, v).is_some_and(|l| l >= 10 && l / 10 != object / 10);
    let mut goals: Vec<[u32; 2]> = Vec::new();
    for v in (30..h - 30).step_by(16) {
        for u in (30..w - 30).step_by(16) {
            let around = |r: i64, s: usize, f: &dyn Fn(i64, i64) -> bool, all: bool| {
                let mut it = (-r..=r)
                    .step_by(s)
                    .flat_map(|dv| (-r..=r).step_by(s).map(move |du| (du, dv)));
                if all {
                    it.all(|(du, dv)| f(u + du, v + dv))
                } else {
                    it.any(|(du, dv)| f(u + du, v + dv))
                }
            };
            let far = goals
                .iter()
                .all(|g| (g[0] as i64 - u).abs().max((g[1] as i64 - v).abs()) >= 60);
            if far
                && goals.len() < most
                && around(5, 1, &table, true)
                && around(20, 4, &other, false)
            {
                goals.push([u as u32, v as u32]);
            }
        }
    }
    goals
}

/// Goals on the table right beside other things (Kinect frames of the mOSD learn set):
/// the box of the body's footprint over such a goal takes in the side of the thing
/// beside it. The object rests on the table there (its bottom within 3 mm of the table's
/// plane) or, where it would overlap that thing at the table, no lower than it must;
/// and the resting pose asked for again from itself stays where it is. A level taken as a
/// share of the points under the footprint climbed that side: learn20's box lifted the
/// rest 1.6 cm over the table, and 9 mm more each time it was asked for from there.
#[test]
fn kinect_goals_beside_other_things_rest_on_the_table() {
    let Some(set) = common::learn_set() else {
        return;
    };
    let dir = optiworld::scratch::tempdir().expect("tmp");
    let (mut checked, mut on_table, mut failures) = (0, 0, Vec::new());
    for f in common::learn_files(&set).iter().step_by(3) {
        let out = dir.path().join(f.file_stem().expect("stem"));
        import(f, &out);
        let scene = Scene::load(&out).expect("scene");
        let Some(object) = common::largest_object(&scene) else {
            continue;
        };
        let mut annotation = scene.annotation.clone();
        annotation.object = Some(object);
        annotation.goals = goals_beside_others(&scene, object, 4)
            .into_iter()
            .map(|p| Goal {
                pixel: Some(p),
                point: None,
            })
            .collect();
        if annotation.goals.is_empty() {
            continue;
        }
        let Ok((world, _)) = Planner::new().world_for(&scene, &PlanRequest::new(annotation)) else {
            continue;
        };
        let body = optiworld::plan::metrics::Body::new(&world);
        let rot = world.grid.grid_from_scene;
        let table: Vec<Vec3> = points_where(&scene, |l| (1..10).contains(&l));
        let tolerance = world.config.contact_tolerance_m;
        for goal in &world.goals_in_grid {
            let Some(rest) = optiworld::plan::resting::resting_pose(&world, &body, goal) else {
                continue;
            };
            checked += 1;
            let again = optiworld::plan::resting::resting_pose(&world, &body, &rest);
            if again.is_none_or(|a| (a - rest).norm() > 1e-3) {
                failures.push(format!(
                    "{}: rest {rest:?}, asked again from there {again:?}",
                    scene.name
                ));
            }
            // The table's plane under the body, fitted to its ground-truth points.
            let bottom = rot.transpose() * (rest + Vec3::new(0.0, 0.0, world.body_min_in_grid.z));
            let near: Vec<Vec3> = (table.iter())
                .filter(|p| {
                    let d = *p - bottom;
                    (d - scene.up * d.dot(&scene.up)).norm() < 0.12 && d.dot(&scene.up).abs() < 0.05
                })
                .copied()
                .collect();
            if near.len() < 50 {
                continue;
            }
            let (n, d) = plane(&near, &scene.up);
            let gap = (n.dot(&bottom) - d) / n.dot(&scene.up);
            if gap.abs() <= CONTACT_M {
                on_table += 1;
                continue;
            }
            // Higher only where lower overlaps the scene.
            let lower = rest - Vec3::new(0.0, 0.0, gap - 0.5 * CONTACT_M);
            if gap < 0.0 || body.check(&world, &lower).0 <= tolerance {
                failures.push(format!(
                    "{}: rests {:.1} mm from the table's plane",
                    scene.name,
                    gap * 1e3
                ));
            }
        }
    }
    eprintln!("{checked} resting poses beside other things, {on_table} on the table");
    assert!(checked >= 10, "{checked} resting poses checked");
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// What the resting pose's search relies on to skip raises (`plan::resting`): raised by
/// δ, the body's overlap with the scene (the deepest obstacle point's distance to the
/// nearest face plane of the hull) falls by at most δ, so a pose raised less than
/// `depth − tolerance` above an overlapping one is never free. Over a lattice of poses on
/// the bundled shelf and clutter (in the wall, the boards, the table, the air), every
/// overlapping pose and raise, whatever the tolerance.
#[test]
fn raising_the_body_lowers_its_overlap_by_at_most_the_raise() {
    for name in ["shelf", "clutter"] {
        let scene = Scene::load(&common::scenes().join(name)).expect("scene");
        let (world, _) = Planner::new()
            .world_for(&scene, &PlanRequest::new(scene.annotation.clone()))
            .expect("world");
        let body = optiworld::plan::metrics::Body::new(&world);
        let [nx, ny, nz] = world.grid.dims;
        let (mut overlapping, mut raises) = (0, 0);
        for k in (0..nz).step_by(2) {
            for j in (0..ny).step_by(5) {
                for i in (0..nx).step_by(5) {
                    let p = world.grid.center_in_grid([i, j, k]);
                    let depth = body.check(&world, &p).0;
                    if depth <= 0.0 {
                        continue;
                    }
                    overlapping += 1;
                    for raise in [0.001f32, 0.002, 0.005, 0.013, 0.03] {
                        let up = body.check(&world, &(p + Vec3::new(0.0, 0.0, raise))).0;
                        raises += 1;
                        assert!(
                            depth - up <= raise + 1e-5,
                            "{name} at {p:?}: {depth} m deep, {up} m deep {raise} m higher"
                        );
                    }
                }
            }
        }
        eprintln!("{name}: {overlapping} overlapping poses, {raises} raises");
        assert!(overlapping > 100, "{name}: {overlapping} overlapping poses");
    }
}

/// Why `plan` does not rest on `scene`'s true solids, if it does not: a frame more than
/// [`CONTACT_M`] into one, or the last frame not touching one when lowered by that much
/// (hovering).
fn not_resting(
    solids: &optiworld::synth::robustness::TrueSolids,
    plan: &optiworld::Plan,
    up: Vec3,
) -> Option<String> {
    let sink = solids.sink_m(plan);
    let mut lowered = plan.clone();
    let last = optiworld::math::vec3(*plan.frames.last().expect("frames"));
    let down = last - up * CONTACT_M;
    lowered.frames = vec![[down.x, down.y, down.z]];
    let touches = solids.sink_m(&lowered) > 0.0;
    (sink > CONTACT_M || !touches).then(|| {
        format!(
            "{:.1} mm into a true solid, touching when {} mm lower: {touches}",
            sink * 1e3,
            CONTACT_M * 1e3
        )
    })
}

/// Generated scenes at small and large image sizes, judged in the generator's true solids
/// (not in the point map the plan was made from): the true object ends on its table, at
/// most [`CONTACT_M`] into it and at most that above it. The filters drop a rim of pixels
/// around the object's mask; at 320×240 that rim was wider than the search for the
/// support under the object, the support was never found and every plan ended 16–20 mm
/// into the table.
#[test]
fn generated_plans_rest_on_their_table_at_every_image_size() {
    use optiworld::synth::{catalog::bench_scene, raycast, robustness::TrueSolids, write_rendered};
    let dir = optiworld::scratch::tempdir().expect("tmp");
    let mut failures = Vec::new();
    for size in [(160u32, 120u32), (320, 240), (640, 480), (1280, 720)] {
        let mut planned = 0;
        for i in 0..6 {
            let scene = bench_scene(13, i, size);
            let rendered = raycast::render(&scene.primitives, &scene.camera);
            let out = dir
                .path()
                .join(format!("{}_{}x{}", scene.name, size.0, size.1));
            write_rendered(&scene, &rendered, &out).expect("write");
            let loaded = Scene::load(&out).expect("scene");
            let solids = TrueSolids::of(&scene);
            let req = PlanRequest::new(loaded.annotation.clone());
            let Ok(optiworld::PlanOutcome::Planned(plan)) = Planner::new().plan(&loaded, &req)
            else {
                failures.push(format!("{} {size:?}: no plan", scene.name));
                continue;
            };
            planned += 1;
            if let Some(why) = not_resting(&solids, &plan, loaded.up) {
                failures.push(format!("{} {size:?}: {why}", scene.name));
            }
        }
        assert!(planned >= 5, "{size:?}: {planned} of 6 planned");
    }
    assert!(
        failures.is_empty(),
        "plans that do not rest on their table:\n  {}",
        failures.join("\n  ")
    );
}

/// A goal given as a point off the seen table (a source video's track end, a depth-scale
/// error: 3.5 cm above or below its surface) is still reached resting on the table, and
/// no frame on the way goes into it: the search aims at the resting height, not at the
/// point's own (the curve dipped up to 1.4 cm into the table before it was set down).
#[test]
fn goals_off_the_surface_are_reached_resting_without_a_dip() {
    use optiworld::synth::{catalog::bench_scene, raycast, robustness::TrueSolids, write_rendered};
    let dir = optiworld::scratch::tempdir().expect("tmp");
    let mut failures = Vec::new();
    let mut planned = 0;
    for i in 0..6 {
        let scene = bench_scene(12, i, (480, 320));
        let rendered = raycast::render(&scene.primitives, &scene.camera);
        let out = dir.path().join(&scene.name);
        write_rendered(&scene, &rendered, &out).expect("write");
        let loaded = Scene::load(&out).expect("scene");
        let solids = TrueSolids::of(&scene);
        let [u, v] = loaded.annotation.goals[0].pixel.expect("a goal pixel");
        let surface = loaded.point_at(u, v).expect("a point at the goal");
        for offset in [-0.035f32, 0.035] {
            let mut annotation = loaded.annotation.clone();
            let p = surface + loaded.up * offset;
            annotation.goals = vec![Goal {
                pixel: None,
                point: Some([p.x, p.y, p.z]),
            }];
            let req = PlanRequest::new(annotation);
            let Ok(optiworld::PlanOutcome::Planned(plan)) = Planner::new().plan(&loaded, &req)
            else {
                failures.push(format!("{} {offset:+}: no plan", scene.name));
                continue;
            };
            planned += 1;
            if let Some(why) = not_resting(&solids, &plan, loaded.up) {
                failures.push(format!(
                    "{} goal {:+.1} cm off the table: {why}",
                    scene.name,
                    offset * 100.0
                ));
            }
        }
    }
    assert!(planned >= 10, "{planned} of 12 planned");
    assert!(
        failures.is_empty(),
        "plans to goals off the table:\n  {}",
        failures.join("\n  ")
    );
}
