//! Steering by hand. Via-points: the plan passes each within r_via in order, a via-point
//! behind the laptop turns the teaser's plan behind it (judged on the scene's own
//! points), a via-point inside an obstacle is repaired or refused with the blocker named.
//! Sketched routes: followed where safe, left where they cross a hazard.

mod common;

use common::scenes;
use optiworld::math::Vec3;
use optiworld::plan::NoPlan;
use optiworld::plan::metrics::HAZARD_CLEARANCE_M;
use optiworld::scene::{RouteSketch, ViaPoint};
use optiworld::{Plan, PlanOutcome, PlanRequest, Planner, Scene};

const TABLE: u16 = 3;
const LAPTOP: u16 = 4;

fn teaser() -> Scene {
    Scene::load(&scenes().join("teaser")).expect("teaser")
}

fn outcome(scene: &Scene, vias: Vec<ViaPoint>) -> PlanOutcome {
    let mut ann = scene.annotation.clone();
    ann.via_points = vias;
    Planner::new()
        .plan(scene, &PlanRequest::new(ann))
        .expect("world")
}

fn planned(scene: &Scene, vias: Vec<ViaPoint>) -> Plan {
    match outcome(scene, vias) {
        PlanOutcome::Planned(p) => *p,
        PlanOutcome::NoPlan(why) => panic!("no plan: {why}"),
    }
}

/// The laptop's place as the camera sees it, on the horizontal plane (scene frame, with
/// the scene's up): its centroid, the horizontal direction away from the camera and the
/// lateral one, and its near and far extent along the first.
struct Footprint {
    centre: Vec3,
    away: Vec3,
    lateral: Vec3,
    near: f32,
    far: f32,
    top: f32,
}

impl Footprint {
    fn of(scene: &Scene, label: u16) -> Self {
        let up = scene.up;
        let pts: Vec<Vec3> = (0..scene.points.len())
            .filter(|&i| scene.valid[i] && scene.label_map[i] == label)
            .map(|i| optiworld::math::vec3(scene.points[i]))
            .collect();
        assert!(pts.len() > 100, "label {label} has {} points", pts.len());
        let centre = pts.iter().sum::<Vec3>() / pts.len() as f32;
        let flat = |v: Vec3| v - up * v.dot(&up);
        let away = flat(centre).normalize();
        let lateral = up.cross(&away);
        let depth = |p: &Vec3| (p - centre).dot(&away);
        let near = pts.iter().map(depth).fold(f32::INFINITY, f32::min);
        let far = pts.iter().map(depth).fold(f32::NEG_INFINITY, f32::max);
        let top = pts
            .iter()
            .map(|p| (p - centre).dot(&up))
            .fold(f32::NEG_INFINITY, f32::max);
        Self {
            centre,
            away,
            lateral,
            near,
            far,
            top,
        }
    }

    /// Where `path` crosses the laptop's lateral middle: its depth (along `away`) there.
    fn crossing_depth(&self, path: &[[f32; 3]]) -> f32 {
        let side = |p: &[f32; 3]| (optiworld::math::vec3(*p) - self.centre).dot(&self.lateral);
        let w = path
            .windows(2)
            .find(|w| side(&w[0]).signum() != side(&w[1]).signum())
            .expect("the path crosses from one side of the laptop to the other");
        let (a, b) = (side(&w[0]), side(&w[1]));
        let t = a / (a - b);
        let p = optiworld::math::vec3(w[0]) * (1.0 - t) + optiworld::math::vec3(w[1]) * t;
        (p - self.centre).dot(&self.away)
    }
}

/// The table point nearest (horizontally) to `target`, as a via-point `height_m` above.
fn table_via(scene: &Scene, target: Vec3, height_m: f32) -> ViaPoint {
    let up = scene.up;
    let flat = |v: Vec3| v - up * v.dot(&up);
    let p = (0..scene.points.len())
        .filter(|&i| scene.valid[i] && scene.label_map[i] == TABLE)
        .map(|i| optiworld::math::vec3(scene.points[i]))
        .min_by(|a, b| {
            let da = flat(a - target).norm();
            let db = flat(b - target).norm();
            da.total_cmp(&db)
        })
        .expect("table points");
    ViaPoint {
        pixel: None,
        point: Some([p.x, p.y, p.z]),
        height_m,
    }
}

/// The index of the curve point nearest to `p`.
fn nearest_index(curve: &[[f32; 3]], p: [f32; 3]) -> usize {
    let d = |q: &[f32; 3]| (optiworld::math::vec3(*q) - optiworld::math::vec3(p)).norm();
    (0..curve.len())
        .min_by(|&a, &b| d(&curve[a]).total_cmp(&d(&curve[b])))
        .expect("curve")
}

#[test]
fn a_via_point_behind_the_laptop_turns_the_plan_behind_it() {
    let scene = teaser();
    let laptop = Footprint::of(&scene, LAPTOP);
    let free = planned(&scene, Vec::new());
    let free_depth = laptop.crossing_depth(&free.frames);
    assert!(
        free_depth < laptop.far,
        "without a via-point the plan crosses at depth {free_depth:.3} (laptop {:.3}..{:.3})",
        laptop.near,
        laptop.far
    );
    let behind = laptop.centre + laptop.away * (laptop.far + 0.08);
    let via = table_via(&scene, behind, 0.03);
    let plan = planned(&scene, vec![via]);
    let depth = laptop.crossing_depth(&plan.frames);
    assert!(
        depth > laptop.far,
        "with the via-point behind the laptop the plan crosses at depth {depth:.3}, the \
         laptop ends at {:.3}",
        laptop.far
    );
    assert!(!plan.metrics.violation, "{:?}", plan.metrics);
    assert!(plan.metrics.success(), "{:?}", plan.metrics);
    assert_eq!(plan.vias.len(), 1);
    let r = plan.weights.via_radius;
    assert!(
        plan.vias[0].distance_m <= r + 1e-3,
        "passes the via-point at {} m (r_via {r})",
        plan.vias[0].distance_m
    );
    assert!(plan.metrics.path_length > free.metrics.path_length);
}

#[test]
fn via_points_are_passed_within_their_radius_in_order() {
    let scene = teaser();
    let laptop = Footprint::of(&scene, LAPTOP);
    let behind = table_via(
        &scene,
        laptop.centre + laptop.away * (laptop.far + 0.08),
        0.04,
    );
    // Over the laptop's middle, 6 cm above its top.
    let over = ViaPoint {
        pixel: None,
        point: Some({
            let p = laptop.centre + scene.up * laptop.top;
            [p.x, p.y, p.z]
        }),
        height_m: 0.06,
    };
    for vias in [vec![behind.clone(), over.clone()], vec![over, behind]] {
        let plan = planned(&scene, vias.clone());
        assert_eq!(plan.vias.len(), 2);
        let r = plan.weights.via_radius;
        for (i, v) in plan.vias.iter().enumerate() {
            assert!(
                v.distance_m <= r + 1e-3,
                "via-point {} passed at {:.2} cm (r_via {:.1} cm); notes {:?}",
                i + 1,
                v.distance_m * 100.0,
                r * 100.0,
                plan.notes
            );
        }
        let order: Vec<usize> = plan
            .vias
            .iter()
            .map(|v| nearest_index(&plan.curve, v.state))
            .collect();
        assert!(order[0] < order[1], "passed out of order: {order:?}");
        assert!(!plan.metrics.violation, "{:?}", plan.metrics);
        assert!(plan.metrics.success(), "{:?}", plan.metrics);
    }
}

#[test]
fn a_via_point_inside_the_laptop_is_refused_naming_it_or_moved_with_a_note() {
    let scene = teaser();
    let laptop = Footprint::of(&scene, LAPTOP);
    let inside = laptop.centre;
    let via = ViaPoint {
        pixel: None,
        point: Some([inside.x, inside.y, inside.z]),
        height_m: 0.0,
    };
    match outcome(&scene, vec![via.clone()]) {
        PlanOutcome::NoPlan(NoPlan::ViaInObstacle {
            index, blockers, ..
        }) => {
            assert_eq!(index, 0);
            assert!(blockers.contains("laptop"), "{blockers}");
        }
        PlanOutcome::Planned(p) => {
            let note = p.notes.iter().find(|n| n.contains("via-point 1 moved"));
            let note = note.unwrap_or_else(|| panic!("no note of the move: {:?}", p.notes));
            assert!(note.contains("laptop"), "{note}");
        }
        PlanOutcome::NoPlan(other) => panic!("refused for another reason: {other}"),
    }
    // With no room to repair it, it is refused, and the message names the laptop.
    let mut ann = scene.annotation.clone();
    ann.via_points = vec![via];
    ann.filters.repair_radius_m = 0.0;
    match Planner::new()
        .plan(&scene, &PlanRequest::new(ann))
        .expect("world")
    {
        PlanOutcome::NoPlan(why @ NoPlan::ViaInObstacle { .. }) => {
            let text = why.to_string();
            assert!(
                text.contains("via-point 1") && text.contains("laptop"),
                "{text}"
            );
        }
        PlanOutcome::Planned(p) => panic!("planned through the laptop: {:?}", p.notes),
        PlanOutcome::NoPlan(other) => panic!("refused for another reason: {other}"),
    }
}

#[test]
fn a_bad_via_pixel_is_an_error_naming_it() {
    let scene = teaser();
    let mut ann = scene.annotation.clone();
    ann.via_points = vec![ViaPoint {
        pixel: Some([5000, 10]),
        point: None,
        height_m: 0.05,
    }];
    let err = Planner::new()
        .plan(&scene, &PlanRequest::new(ann))
        .expect_err("outside the image");
    let text = err.to_string();
    assert!(
        text.contains("via-point 1") && text.contains("outside"),
        "{text}"
    );
}

#[test]
fn cli_plans_through_via_points_and_reports_them() {
    let scene = teaser();
    let teaser = scenes().join("teaser");
    let laptop = Footprint::of(&scene, LAPTOP);
    let via = table_via(
        &scene,
        laptop.centre + laptop.away * (laptop.far + 0.08),
        0.0,
    );
    let [x, y, z] = via.point.expect("point");
    let arg = format!("{x},{y},{z}");
    let (ok, stdout, stderr) = common::run(&[
        "plan",
        teaser.to_str().expect("utf8"),
        "--via",
        &arg,
        "--json",
    ]);
    assert!(ok, "{stderr}");
    let v: serde_json::Value = serde_json::from_str(&stdout).expect("json");
    let vias = v["vias"].as_array().expect("vias");
    assert_eq!(vias.len(), 1);
    assert!(vias[0]["distance_m"].as_f64().expect("distance") <= 0.011);
    // A pixel outside the image is refused, naming the via-point.
    common::run_fails_with(
        &[
            "plan",
            teaser.to_str().expect("utf8"),
            "--via-pixel",
            "9000,10,0.05",
        ],
        &["via-point 1", "outside"],
    );
    common::run_fails_with(
        &[
            "plan",
            teaser.to_str().expect("utf8"),
            "--via-pixel",
            "10,10,-1",
        ],
        &["--via-pixel", "height"],
    );
}

/// The image pixel where `p` (scene frame) is seen.
fn pixel_of(scene: &Scene, p: Vec3) -> [f32; 2] {
    let (u, v) = scene
        .intrinsics
        .project(&p)
        .expect("in front of the camera");
    [u, v]
}

/// A stroke through `corners` (image pixels), 20 pixels per leg.
fn stroke(corners: &[[f32; 2]]) -> Vec<[f32; 2]> {
    let mut out = Vec::new();
    for w in corners.windows(2) {
        for k in 0..20 {
            let t = k as f32 / 20.0;
            out.push([
                w[0][0] + (w[1][0] - w[0][0]) * t,
                w[0][1] + (w[1][1] - w[0][1]) * t,
            ]);
        }
    }
    out.push(*corners.last().expect("corners"));
    out
}

fn route_plan(scene: &Scene, corners: &[[f32; 2]]) -> Plan {
    let mut ann = scene.annotation.clone();
    ann.route = Some(RouteSketch {
        points: stroke(corners),
        height_m: 0.04,
    });
    match Planner::new()
        .plan(scene, &PlanRequest::new(ann))
        .expect("world")
    {
        PlanOutcome::Planned(p) => *p,
        PlanOutcome::NoPlan(why) => panic!("no plan: {why}"),
    }
}

#[test]
fn a_sketch_across_the_laptop_gives_a_safe_plan_that_follows_it_elsewhere() {
    let scene = teaser();
    let free = planned(&scene, Vec::new());
    let (start, goal) = (
        pixel_of(&scene, optiworld::math::vec3(free.start)),
        pixel_of(&scene, optiworld::math::vec3(free.goal_surface)),
    );
    let laptop = Footprint::of(&scene, LAPTOP);
    let over = pixel_of(&scene, laptop.centre);
    let plan = route_plan(&scene, &[start, over, goal]);
    let route = plan.route.as_ref().expect("route report");
    let unsafe_points = route.safe.iter().filter(|s| !**s).count();
    assert!(
        unsafe_points > 0,
        "the sketch over the laptop should be unsafe somewhere"
    );
    assert!(route.safe.iter().any(|s| *s), "some of the sketch is safe");
    assert!(!plan.metrics.violation, "{:?}", plan.metrics);
    assert!(plan.metrics.success(), "{:?}", plan.metrics);
    assert!(plan.metrics.min_hazard_clearance >= HAZARD_CLEARANCE_M);
    assert!(
        route.mean_distance_safe_m < 0.04,
        "the plan keeps {:.1} cm from the safe part of the sketch on average",
        route.mean_distance_safe_m * 100.0
    );
    assert!(
        plan.notes.iter().any(|n| n.contains("sketch is unsafe")),
        "{:?}",
        plan.notes
    );
}

#[test]
fn a_sketch_behind_the_laptop_is_followed_behind_it() {
    let scene = teaser();
    let free = planned(&scene, Vec::new());
    let laptop = Footprint::of(&scene, LAPTOP);
    let start = pixel_of(&scene, optiworld::math::vec3(free.start));
    let goal = pixel_of(&scene, optiworld::math::vec3(free.goal_surface));
    let behind = match table_via(
        &scene,
        laptop.centre + laptop.away * (laptop.far + 0.08),
        0.0,
    )
    .point
    {
        Some(p) => pixel_of(&scene, optiworld::math::vec3(p)),
        None => unreachable!(),
    };
    let plan = route_plan(&scene, &[start, behind, goal]);
    let depth = laptop.crossing_depth(&plan.frames);
    assert!(
        depth > laptop.far,
        "the sketch goes behind the laptop, the plan crosses at depth {depth:.3} (laptop ends at {:.3})",
        laptop.far
    );
    assert!(!plan.metrics.violation, "{:?}", plan.metrics);
    let route = plan.route.as_ref().expect("route report");
    assert!(route.mean_distance_safe_m < 0.04, "{route:?}");
}

#[test]
fn dataset_case_ids_change_with_the_via_points() {
    let dir = optiworld::scratch::tempdir().expect("tmp");
    let scene = dir.path().join("teaser");
    common::copy_dir(&scenes().join("teaser"), &scene);
    let ids = || {
        optiworld::export::batch::expand(
            std::slice::from_ref(&scene),
            &[optiworld::Variant::Full],
            false,
            &[],
        )
        .expect("cases")[0]
            .id
            .clone()
    };
    let before = ids();
    let path = scene.join("annotation.json");
    let mut ann = optiworld::Annotation::load(&path).expect("annotation");
    ann.via_points.push(ViaPoint {
        pixel: Some([200, 150]),
        point: None,
        height_m: 0.05,
    });
    ann.save(&path).expect("save");
    assert_ne!(ids(), before, "a case with a via-point is another case");
    let back = optiworld::Annotation::load(&path).expect("annotation");
    assert_eq!(back.via_points, ann.via_points, "the via-points are kept");
}
