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

const LAPTOP: u16 = 4;

/// The teaser, with unseen space free: the open screen hides the table behind the
/// laptop from the camera, and with unseen space occupied (the default) nothing can pass
/// there; the editor's "unseen occupied" checkbox is the person's choice to make.
fn teaser() -> Scene {
    let mut scene = Scene::load(&scenes().join("teaser")).expect("teaser");
    scene.annotation.filters.unseen_occupied = false;
    scene
}

/// A via-point `height_m` above the scene point `p`.
fn via_at(p: Vec3, height_m: f32) -> ViaPoint {
    ViaPoint {
        pixel: None,
        point: Some([p.x, p.y, p.z]),
        height_m,
    }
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
    bottom: f32,
    half_width: f32,
    /// The centroid of its upper half (the open screen).
    screen: Vec3,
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
        let height = |p: &Vec3| (p - centre).dot(&up);
        let top = pts.iter().map(height).fold(f32::NEG_INFINITY, f32::max);
        let bottom = pts.iter().map(height).fold(f32::INFINITY, f32::min);
        let half_width = pts
            .iter()
            .map(|p| (p - centre).dot(&lateral).abs())
            .fold(0.0, f32::max);
        let upper: Vec<&Vec3> = pts
            .iter()
            .filter(|p| height(p) > bottom + 0.6 * (top - bottom))
            .collect();
        let screen = upper.iter().copied().sum::<Vec3>() / upper.len().max(1) as f32;
        Self {
            centre,
            away,
            lateral,
            near,
            far,
            bottom,
            half_width,
            screen,
        }
    }

    /// The table point `beyond` metres behind the laptop's far edge (scene frame).
    fn behind(&self, beyond: f32, up: Vec3) -> Vec3 {
        self.centre + self.away * (self.far + beyond) + up * self.bottom
    }

    /// The depths (along `away`) at which `path` passes within the laptop's width.
    fn depths_alongside(&self, path: &[[f32; 3]]) -> Vec<f32> {
        path.iter()
            .map(|p| optiworld::math::vec3(*p) - self.centre)
            .filter(|d| d.dot(&self.lateral).abs() < self.half_width)
            .map(|d| d.dot(&self.away))
            .collect()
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
    let beside = laptop.depths_alongside(&free.frames);
    assert!(
        !beside.is_empty() && beside.iter().all(|&d| d < laptop.near),
        "without a via-point the plan passes in front of the laptop: {beside:?} (laptop {:.3}..{:.3})",
        laptop.near,
        laptop.far
    );
    let plan = planned(&scene, vec![via_at(laptop.behind(0.08, scene.up), 0.03)]);
    let beside = laptop.depths_alongside(&plan.frames);
    assert!(
        !beside.is_empty() && beside.iter().all(|&d| d > laptop.far),
        "with the via-point behind the laptop the plan passes it at depths {beside:?}; the \
         laptop ends at {:.3}; notes {:?}",
        laptop.far,
        plan.notes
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
    let behind = via_at(laptop.behind(0.08, scene.up), 0.04);
    // Far in front of the laptop, on the goal's side.
    let front = via_at(
        laptop.centre + laptop.away * (laptop.near - 0.25) - laptop.lateral * 0.1
            + scene.up * laptop.bottom,
        0.03,
    );
    for vias in [vec![behind.clone(), front.clone()], vec![front, behind]] {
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
    // The object's bottom in the middle of the open screen.
    let via = via_at(laptop.screen, 0.0);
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
    // In front of the laptop, where the camera sees the table (the scene as saved).
    let front = laptop.centre + laptop.away * (laptop.near - 0.12) + scene.up * laptop.bottom;
    let [x, y, z] = [front.x, front.y, front.z + 0.0];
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

/// The mean distance from the `safe` ones of `points` to the polyline `curve`.
fn mean_distance(points: &[[f32; 3]], safe: &[bool], curve: &[[f32; 3]]) -> f32 {
    let c: Vec<Vec3> = curve.iter().map(|p| optiworld::math::vec3(*p)).collect();
    let d: Vec<f32> = points
        .iter()
        .zip(safe)
        .filter(|(_, s)| **s)
        .map(|(p, _)| {
            let p = optiworld::math::vec3(*p);
            c.windows(2)
                .map(|w| {
                    let e = w[1] - w[0];
                    let t = ((p - w[0]).dot(&e) / e.norm_squared().max(1e-12)).clamp(0.0, 1.0);
                    (w[0] + e * t - p).norm()
                })
                .fold(f32::INFINITY, f32::min)
        })
        .collect();
    d.iter().sum::<f32>() / d.len().max(1) as f32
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
    // Followed where safe: much nearer the sketch's safe points than the plan without it.
    let free_distance = mean_distance(&route.lifted, &route.safe, &free.curve);
    assert!(
        route.mean_distance_safe_m < 0.6 * free_distance,
        "the plan keeps {:.1} cm from the safe part of the sketch on average, the plan \
         without it {:.1} cm",
        route.mean_distance_safe_m * 100.0,
        free_distance * 100.0
    );
    assert!(
        plan.notes.iter().any(|n| n.contains("sketch is unsafe")),
        "{:?}",
        plan.notes
    );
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
