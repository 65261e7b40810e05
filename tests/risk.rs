//! The world under uncertainty: unseen space as a thickness prior (a cost, not a wall),
//! the violation probability over sampled worlds, the robust variant and the
//! calibration of the probability against generated scenes' true geometry.

mod common;

use optiworld::math::{Mat3, Vec3};
use optiworld::plan::risk::PerceptionModel;
use optiworld::synth::raycast::{Primitive, Shape, Texture};
use optiworld::synth::{SynthScene, calibration, catalog};
use optiworld::{PlanOutcome, PlanRequest, Planner, Scene, Variant};

/// The teaser with a board standing on the table between the camera and the goal,
/// `width` wide across the view, 4 cm deep and 30 cm tall, 20 cm in front of the goal:
/// the goal's table is hidden behind it.
fn board_before_goal(width: f32) -> SynthScene {
    let mut s = catalog::teaser(catalog::DEFAULT_SIZE);
    let id = common::add_label(&mut s, "board");
    let g = s.goal_world;
    let mut toward = s.camera.eye - g;
    toward.z = 0.0;
    let toward = toward.normalize();
    let across = Vec3::new(-toward.y, toward.x, 0.0);
    let at = g + toward * 0.2;
    // Columns: across, toward, up (the board's local axes in the world).
    let world_from_local = Mat3::from_columns(&[across, toward, Vec3::z()]);
    s.primitives.push(Primitive {
        shape: Shape::Cuboid {
            center: Vec3::new(at.x, at.y, g.z + 0.15),
            half: Vec3::new(width * 0.5, 0.02, 0.15),
            world_from_local,
        },
        label: id,
        color: [150, 120, 90],
        texture: Texture::Plain,
    });
    s
}

fn load(s: &SynthScene) -> (optiworld::scratch::ScratchDir, Scene) {
    let dir = optiworld::scratch::tempdir().expect("tmp");
    optiworld::synth::write_scene(s, dir.path()).expect("write");
    let scene = Scene::load(dir.path()).expect("load");
    (dir, scene)
}

/// What the camera cannot see is occupied only for the thickness what is seen suggests:
/// a narrow board (12 cm wide, so taken as about 12 cm deep) stands 20 cm before the
/// goal; the space behind it beyond its prior is unknown, which is planned into, charged
/// and reported, and dearer unseen space is crossed no more.
#[test]
fn unseen_space_is_a_thickness_prior_not_a_wall() {
    let (_d, scene) = load(&board_before_goal(0.12));
    let req = PlanRequest::new(scene.annotation.clone());
    let mut planner = Planner::new();
    let plan = match planner.plan(&scene, &req).expect("plan") {
        PlanOutcome::Planned(p) => p,
        PlanOutcome::NoPlan(why) => panic!("{why}"),
    };
    assert!(plan.metrics.success(), "{:?}", plan.notes);
    assert!(plan.metrics.unseen_m > 0.02, "{:?}", plan.metrics);
    assert!(
        plan.notes
            .iter()
            .any(|n| n.contains("space the camera does not see")),
        "{:?}",
        plan.notes
    );
    let world = planner.world().expect("world");
    let n = world.grid.len();
    let occupied = (0..n).filter(|&i| world.behind.occupied(i, 1.0)).count();
    let unknown = (0..n).filter(|&i| world.behind.unknown(i)).count();
    assert!(occupied > 0 && unknown > 0, "{occupied} {unknown}");
    // The prior's occupied voxels are obstacles; the unknown ones are not.
    for (i, &v) in world.obstacle_voxels.iter().enumerate() {
        if world.behind.occupied(i, 1.0) {
            assert!(v, "voxel {i} occupied by the prior but no obstacle");
        }
    }
    // Dearer unseen space: the path spends no more of it.
    let mut dear = req.clone();
    dear.annotation.weights.lambda_unseen = 50.0;
    let PlanOutcome::Planned(dear_plan) = planner.plan(&scene, &dear).expect("plan") else {
        panic!("no plan with λ_unseen = 50");
    };
    assert!(
        dear_plan.metrics.unseen_m <= plan.metrics.unseen_m + 0.01,
        "{} > {}",
        dear_plan.metrics.unseen_m,
        plan.metrics.unseen_m
    );
}

fn planned(scene: &Scene, variant: Variant, model: PerceptionModel) -> optiworld::Plan {
    let req = PlanRequest {
        variant,
        risk: Some(model),
        ..PlanRequest::new(scene.annotation.clone())
    };
    match Planner::new().plan(scene, &req).expect("plan") {
        PlanOutcome::Planned(p) => *p,
        PlanOutcome::NoPlan(why) => panic!("{}: {why}", scene.name),
    }
}

fn bundled(name: &str) -> Scene {
    Scene::load(
        &std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("scenes")
            .join(name),
    )
    .expect("bundled scene")
}

/// P(violation) says what the plan's margins are worth: a plan the metrics find unsafe
/// is unsafe in nearly every sampled world, a safe one in few; the risk concentrates
/// where the nominal plan is unsafe; the same seed gives the same worlds; more
/// perception error never makes a plan safer.
#[test]
fn violation_probability_follows_the_margins() {
    let teaser = bundled("teaser");
    let model = PerceptionModel::default();
    let safe = planned(&teaser, Variant::Full, model);
    let r = safe.risk.as_ref().expect("risk");
    assert!(!safe.metrics.violation);
    assert!(r.p_violation <= 0.1, "{}", r.describe());
    assert_eq!(r.per_frame.len(), safe.frames.len());
    assert!(r.interval_90[0] <= r.p_violation && r.p_violation <= r.interval_90[1]);

    let bare = planned(&teaser, Variant::NoSafety, model);
    let r = bare.risk.as_ref().expect("risk");
    assert!(
        bare.metrics.violation,
        "no-safety is expected to pass the laptop close"
    );
    assert!(r.p_violation >= 0.9, "{}", r.describe());
    // The frames the metrics find unsafe are where the worlds find it too.
    let unsafe_frames = bare.metrics.unsafe_frames;
    let risky = r.per_frame.iter().filter(|&&p| p >= 0.5).count();
    assert!(
        risky + 2 >= unsafe_frames,
        "{risky} risky frames, {unsafe_frames} unsafe"
    );
    assert!(!r.concentrated.is_empty());

    // Deterministic: the same seed, the same estimate; another seed, other worlds.
    let again = planned(&teaser, Variant::NoSafety, model);
    assert_eq!(again.risk, bare.risk);

    // A plan at a bare margin: more error, more risk (or as much).
    let shelf = bundled("shelf");
    let p1 = planned(&shelf, Variant::Full, model)
        .risk
        .expect("risk")
        .p_violation;
    let p4 = planned(&shelf, Variant::Full, calibration::at_level(&model, 4.0))
        .risk
        .expect("risk")
        .p_violation;
    assert!(p4 >= p1, "{p4} < {p1}");
}

/// The robust variant keeps P(violation) at ε_risk or below where a margin can: on the
/// shelf at four times the default perception error the full plan is risky; the
/// robust one is not riskier, says what it did, and is listed as `robust`.
#[test]
fn the_robust_variant_trades_margin_for_probability() {
    let shelf = bundled("shelf");
    let model = calibration::at_level(&PerceptionModel::default(), 4.0);
    let full = planned(&shelf, Variant::Full, model);
    let robust = planned(&shelf, Variant::Robust, model);
    let (pf, pr) = (
        full.risk.as_ref().expect("risk").p_violation,
        robust.risk.as_ref().expect("risk").p_violation,
    );
    assert_eq!(robust.variant, Variant::Robust);
    assert!(pr <= pf, "robust {pr} > full {pf}");
    assert!(
        robust.notes.iter().any(|n| n.starts_with("robust: ")),
        "{:?}",
        robust.notes
    );
    assert!(robust.metrics.success(), "{:?}", robust.notes);
    eprintln!(
        "shelf at 4×: full {pf:.2}, robust {pr:.2}: {:?}",
        robust.notes.last()
    );
}

/// The estimate of a plan computed apart (as the editor does, off its UI thread) is
/// the planner's own.
#[test]
fn the_estimate_apart_is_the_planners() {
    let scene = bundled("clutter");
    let model = PerceptionModel::default();
    let req = PlanRequest {
        variant: Variant::NoSafety,
        risk: Some(model),
        ..PlanRequest::new(scene.annotation.clone())
    };
    let mut planner = Planner::new();
    let optiworld::plan::planner::InWorld::Planned(planned) =
        planner.plan_in_world(&scene, &req).expect("plan")
    else {
        panic!("no plan");
    };
    let apart =
        optiworld::plan::risk_of_plan::of_plan(&scene, &planned.world, &planned.plan, &model);
    assert_eq!(Some(&apart), planned.plan.risk.as_ref());
}

/// Calibration on generated scenes: the predicted P(violation) against the violations in
/// the true geometry, per decile of the prediction with enough plans in it (≥ 12), and
/// over all plans, within 10 percentage points.
#[test]
fn violation_probability_is_calibrated_on_generated_scenes() {
    let work = optiworld::scratch::tempdir().expect("tmp");
    let variants = [Variant::Full, Variant::NoSafety];
    let study = calibration::Study {
        seed: 5,
        scenes: 8,
        size: (480, 320),
        variants: variants.to_vec(),
        model: PerceptionModel::default(),
        levels: vec![1.0, 4.0],
        draws: 2,
    };
    let cases = calibration::run(&study, work.path()).expect("calibration");
    let rows = calibration::reliability(&cases);
    let md = calibration::render_markdown(&rows);
    eprintln!("{md}");
    for c in &cases {
        eprintln!("{c:?}");
    }
    assert!(cases.len() >= 40, "{} plans\n{md}", cases.len());
    for r in rows.iter().filter(|r| r.cases >= 12) {
        assert!(
            (r.violation_rate - r.mean_predicted).abs() <= 0.10,
            "bin {:.1}–{:.1}:\n{md}",
            r.lo,
            r.hi
        );
    }
    let n = cases.len() as f32;
    let predicted = cases.iter().map(|c| c.predicted).sum::<f32>() / n;
    let observed = cases.iter().filter(|c| c.violated).count() as f32 / n;
    assert!(
        (predicted - observed).abs() <= 0.10,
        "{predicted} vs {observed}\n{md}"
    );
}

/// A partition seen edge on from straight above shows only its top edge, 2 cm wide and
/// higher than the workspace; under it, deeper than any thickness prior, is unseen space.
/// What stands on the table is solid down to it (the support-contact prior), from above
/// the workspace too: no plan passes under the edge it sees (it may go round the end the
/// camera does not see, and says so).
#[test]
fn a_partition_seen_edge_on_is_solid_under_its_edge() {
    let (s, id) = common::partitioned_teaser(Vec3::new(0.2, 0.2, 2.6));
    let (_d, scene) = load(&s);
    let mut planner = Planner::new();
    let req = PlanRequest::new(scene.annotation.clone());
    let plan = match planner.plan(&scene, &req).expect("plan") {
        PlanOutcome::Planned(p) => p,
        PlanOutcome::NoPlan(_) => return,
    };
    let world = planner.world().expect("world");
    let grid = &world.grid;
    // The partition's seen top edge, grid frame.
    let edge: Vec<Vec3> = (0..scene.label_map.len())
        .filter(|&i| scene.label_map[i] == id && world.filtered.kept(i))
        .map(|i| grid.to_grid(&optiworld::math::vec3(world.filtered.points[i])))
        .collect();
    assert!(edge.len() > 100, "the edge is seen ({} points)", edge.len());
    let x = edge.iter().map(|p| p.x).sum::<f32>() / edge.len() as f32;
    let (lo, hi) = edge.iter().fold((f32::MAX, f32::MIN), |(lo, hi), p| {
        (lo.min(p.y), hi.max(p.y))
    });
    let frames: Vec<Vec3> = plan
        .frames
        .iter()
        .map(|f| grid.to_grid(&optiworld::math::vec3(*f)))
        .collect();
    for w in frames.windows(2) {
        if (w[0].x - x).signum() != (w[1].x - x).signum() {
            let t = (x - w[0].x) / (w[1].x - w[0].x);
            let y = w[0].y + t * (w[1].y - w[0].y);
            assert!(
                y < lo || y > hi,
                "the path passes under the seen edge at y {y:.2} (edge {lo:.2}..{hi:.2})"
            );
        }
    }
}
