//! Realistic inputs (issue "real-world inputs"): point maps and masks with the defects
//! MoGe-2, SAM and RGB-D cameras really produce, judged on the clean geometry.

mod common;

use optiworld::scene::{PointFilters, PointStatus, masks, rgbd};
use optiworld::synth::realism::{Defect, Realism};
use optiworld::synth::robustness::{self, RobustnessCase};
use optiworld::synth::{catalog, raycast, write_rendered};
use optiworld::{PlanOutcome, PlanRequest, Planner, Scene};

fn summary(cases: &[RobustnessCase]) -> (usize, usize) {
    let counted: Vec<_> = cases.iter().filter(|c| c.clean_ok).collect();
    (counted.iter().filter(|c| c.passes()).count(), counted.len())
}

/// Every bundled scene, each defect alone and all together: the full plan succeeds
/// without violation (on the clean geometry) with path length within 15 % and hazard
/// clearance within 2 cm of the clean plan in ≥ 95 % of the cases.
#[test]
fn bundled_scenes_plan_on_realistic_inputs() {
    let dir = optiworld::scratch::tempdir().expect("tmp");
    let cases = robustness::standard_cases(&Defect::FILTERED, 1.0, 11);
    let mut all = Vec::new();
    for name in catalog::BUNDLED {
        let s = catalog::bundled(name, catalog::DEFAULT_SIZE).expect("bundled");
        all.extend(robustness::study_scene(&s, &cases, dir.path()).expect("study"));
    }
    let md = robustness::render_markdown(&all);
    let (passed, counted) = summary(&all);
    assert!(counted >= 30, "clean scenes should succeed:\n{md}");
    assert!(
        passed as f64 >= 0.95 * counted as f64,
        "{passed}/{counted} passed:\n{md}"
    );
    // Each defect class on its own is handled on every scene whose clean plan succeeds.
    for d in Defect::FILTERED {
        let failed: Vec<_> = all
            .iter()
            .filter(|c| c.defects == d.name() && c.clean_ok && !c.passes())
            .collect();
        assert!(failed.len() <= 1, "{}: {failed:?}", d.name());
    }
}

/// The layouts that test the world model (furniture whose boards, panels and back are
/// one mask, no floor in view; a shelf gap 1.5 times the object's width; a desk with a
/// 1 cm cable; a rolled 1280×720 camera; a table 3 m away; `up` never given), each
/// defect alone and all together, under-segmented masks, shadow patches and support gaps
/// included: ≥ 95 % judged right on the true solids (goal, no collision, no sinking into
/// a support by more than 1 cm, path within 15 %), every clean plan right.
#[test]
fn hard_layouts_plan_on_realistic_inputs() {
    let dir = optiworld::scratch::tempdir().expect("tmp");
    let cases = robustness::standard_cases(&Defect::ALL, 1.0, 7);
    let mut all = Vec::new();
    for name in optiworld::synth::hard::LAYOUTS {
        let s = optiworld::synth::hard::layout(name, catalog::DEFAULT_SIZE).expect("layout");
        all.extend(robustness::study_scene(&s, &cases, dir.path()).expect("study"));
    }
    let md = robustness::render_markdown(&all);
    assert!(all.iter().all(|c| c.clean_ok), "every clean plan:\n{md}");
    let (passed, counted) = summary(&all);
    assert!(
        passed as f64 >= 0.95 * counted as f64,
        "{passed}/{counted} passed:\n{md}"
    );
    // The defects of segmentation, alone, on every layout.
    for d in [Defect::Undersegment, Defect::Shadow, Defect::Gap] {
        let failed: Vec<_> = all
            .iter()
            .filter(|c| c.defects == d.name() && !c.passes())
            .collect();
        assert!(failed.is_empty(), "{}:\n{md}", d.name());
    }
}

/// The grid's one-voxel margin can close a narrow way: with a metric error the vase's
/// gap under the shelf board is shut at 96³ and the plan ends 34 cm short. A finer grid
/// opens it; the plan says which grid it was made on.
#[test]
fn a_way_the_grid_margin_closes_is_planned_on_a_finer_grid() {
    let dir = optiworld::scratch::tempdir().expect("tmp");
    let s = optiworld::synth::hard::layout("vase_gap", catalog::DEFAULT_SIZE).expect("layout");
    let cases = vec![("metric".to_string(), Realism::only(Defect::Metric, 1.0, 7))];
    let all = robustness::study_scene(&s, &cases, dir.path()).expect("study");
    let md = robustness::render_markdown(&all);
    let case = all.iter().find(|c| c.defects == "metric").expect("case");
    assert!(case.passes(), "{md}");
    assert!(case.note.contains("closed the way to the goal"), "{md}");
}

/// Space behind what the camera sees is not free space. The teaser's goal inside a pen
/// of four walls 70 cm high and 4 cm thick: the camera sees the front and left walls from
/// outside, not the right wall. Counting unseen space as free, the plan goes round to the
/// right and in through the wall it cannot see (judged on the true solids), and nothing
/// says so; with the thickness prior, the plan is refused, or it says that it crosses
/// unseen space and its violation probability flags where.
#[test]
fn unseen_space_is_not_planned_through() {
    use optiworld::math::{Mat3, Vec3};
    use optiworld::synth::raycast::{Primitive, Shape, Texture};
    let mut s = catalog::teaser(catalog::DEFAULT_SIZE);
    let id = common::add_label(&mut s, "fence");
    let (g, r, h) = (s.goal_world, 0.12, 0.7);
    for (dx, dy) in [(-r, 0.0), (r, 0.0), (0.0, -r), (0.0, r)] {
        let half = if dx != 0.0 {
            Vec3::new(0.02, r, h * 0.5)
        } else {
            Vec3::new(r, 0.02, h * 0.5)
        };
        s.primitives.push(Primitive {
            shape: Shape::Cuboid {
                center: Vec3::new(g.x + dx, g.y + dy, g.z + h * 0.5),
                half,
                world_from_local: Mat3::identity(),
            },
            label: id,
            color: [180, 180, 175],
            texture: Texture::Plain,
        });
    }
    let dir = optiworld::scratch::tempdir().expect("tmp");
    optiworld::synth::write_scene(&s, dir.path()).expect("write");
    let scene = Scene::load(dir.path()).expect("load");
    let mut req = PlanRequest::new(scene.annotation.clone());
    req.annotation.filters.unseen_occupied = false;
    let blind = Planner::new().plan(&scene, &req).expect("plan");
    let plan = blind.plan().unwrap_or_else(|| panic!("{blind:?}"));
    let sink = robustness::TrueSolids::of(&s).sink_m(plan);
    assert!(
        plan.metrics.success() && sink > 0.015,
        "sink {sink}: {:?}",
        plan.frames
    );
    req.annotation.filters.unseen_occupied = true;
    req.risk = Some(optiworld::plan::risk::PerceptionModel::default());
    match Planner::new().plan(&scene, &req).expect("plan") {
        PlanOutcome::NoPlan(why) => {
            let text = why.to_string();
            assert!(text.contains("camera does not see"), "{text}");
            assert!(!why.grid_only(), "{text}");
        }
        // Unseen space beyond the walls' thickness prior is unknown, not forbidden: a
        // plan that goes in through it says how much of it it crosses, and its violation
        // probability says that it is likely wrong, most of all where it goes in (the
        // true geometry agrees: the wall it cannot see is there).
        PlanOutcome::Planned(p) if p.metrics.success() => {
            let risk = p.risk.as_ref().expect("risk");
            let summary = format!("unseen {} m, risk {}", p.metrics.unseen_m, risk.describe());
            assert!(p.metrics.unseen_m > 0.05, "{summary}");
            assert!(
                p.notes
                    .iter()
                    .any(|n| n.contains("space the camera does not see")),
                "{:?}",
                p.notes
            );
            assert!(risk.p_violation >= 0.3, "{summary}");
            let last = p.frames.len() - 1;
            assert!(
                risk.concentrated.iter().any(|r| r[1] >= last - 10),
                "{summary}"
            );
            let sink = robustness::TrueSolids::of(&s).sink_m(&p);
            assert!(sink > robustness::MAX_SINK_M, "sink {sink}: {summary}");
        }
        PlanOutcome::Planned(p) => {
            let sink = robustness::TrueSolids::of(&s).sink_m(&p);
            assert!(sink <= robustness::MAX_SINK_M, "{p:?}");
        }
    }
}

/// `up` from the geometry on every hard layout (none states it): a dresser and a
/// bookcase with no floor in view, whose fronts, sides and backs stand as large as their
/// tops, and a camera rolled 30°.
#[test]
fn up_comes_from_the_planes_seen_from_above() {
    let dir = optiworld::scratch::tempdir().expect("tmp");
    for name in optiworld::synth::hard::LAYOUTS {
        let s = optiworld::synth::hard::layout(name, catalog::DEFAULT_SIZE).expect("layout");
        let path = dir.path().join(name);
        optiworld::synth::write_scene(&s, &path).expect("write");
        let scene = Scene::load(&path).expect("load");
        assert_eq!(
            scene.up_source,
            optiworld::scene::UpSource::Planes,
            "{name}"
        );
        let truth = s.camera.dir_to_camera(&optiworld::math::Vec3::z());
        let angle = scene.up.dot(&truth).clamp(-1.0, 1.0).acos().to_degrees();
        assert!(angle < 3.0, "{name}: up {:?} is {angle:.1}° off", scene.up);
    }
}

/// A seeded benchmark set: each defect alone and all together meet the same criteria;
/// at twice the typical defect level every plan still exists and three in four stay safe
/// on the true geometry.
#[test]
fn benchmark_scenes_plan_on_realistic_inputs() {
    let dir = optiworld::scratch::tempdir().expect("tmp");
    let mut cases = robustness::standard_cases(&Defect::FILTERED, 1.0, 5);
    cases.push((
        "all-x2".to_string(),
        Realism {
            level: 2.0,
            defects: Defect::FILTERED.to_vec(),
            seed: 6,
        },
    ));
    let mut all = Vec::new();
    for i in 0..10 {
        let s = catalog::bench_scene(99, i, catalog::DEFAULT_SIZE);
        all.extend(robustness::study_scene(&s, &cases, dir.path()).expect("study"));
    }
    let md = robustness::render_markdown(&all);
    let (typical, harsh): (Vec<_>, Vec<_>) =
        all.iter().cloned().partition(|c| c.defects != "all-x2");
    let (passed, counted) = summary(&typical);
    assert!(counted >= 50, "{md}");
    assert!(
        passed as f64 >= 0.95 * counted as f64,
        "{passed}/{counted} passed:\n{md}"
    );
    let safe = harsh
        .iter()
        .filter(|c| c.clean_ok && c.metrics.as_ref().is_some_and(|m| !m.violation))
        .count();
    let counted = harsh.iter().filter(|c| c.clean_ok).count();
    // At twice the typical defects the perceived table near the goal is up to 1.8 cm
    // off the true one. A plan sets the object down on the table it sees (as the video,
    // made from that point map, shows it), so where the true table is higher the object
    // ends inside it: 2 of these 9 (7/9 safe; 9/9 while plans stopped a goal radius
    // above the goal, which hid it). Judged on the true geometry, three in four stay safe.
    assert!(
        safe as f64 >= 0.75 * counted as f64,
        "level 2: {safe}/{counted} safe:\n{md}"
    );
}

/// Without the filters the same inputs fail: the test above measures the filters. The
/// flying pixels left on the cup's rim make its body too wide to leave its start on the
/// grid the annotation asks for; at best a grid twice as fine gets it out.
#[test]
fn without_filters_flying_pixels_block_the_start() {
    let dir = optiworld::scratch::tempdir().expect("tmp");
    let s = catalog::teaser(catalog::DEFAULT_SIZE);
    let cases = vec![("flying".to_string(), Realism::only(Defect::Flying, 1.0, 3))];
    robustness::study_scene(&s, &cases, dir.path()).expect("study");
    let mut scene = Scene::load(&dir.path().join("teaser/flying")).expect("load");
    let mut req = PlanRequest::new(scene.annotation.clone());
    let filtered = Planner::new().plan(&scene, &req).expect("plan");
    let plan = filtered.plan().unwrap_or_else(|| panic!("{filtered:?}"));
    let finer = |p: &optiworld::Plan| p.notes.iter().any(|n| n.starts_with("planned on a"));
    assert!(!finer(plan), "{:?}", plan.notes);
    req.annotation.filters = PointFilters::off();
    scene.annotation = req.annotation.clone();
    let raw = Planner::new().plan(&scene, &req).expect("plan");
    let broken = match &raw {
        PlanOutcome::NoPlan(_) => true,
        PlanOutcome::Planned(p) => !p.metrics.success() || p.metrics.path_length > 2.0 || finer(p),
    };
    assert!(
        broken,
        "unfiltered flying pixels were expected to break the plan: {raw:?}"
    );
}

/// Filters never eat thin real obstacles: an 8 mm panel seen edge-on and a 1 cm cable
/// keep their points under every defect, and the plan goes around the panel, never
/// through it, judged on the clean geometry.
#[test]
fn thin_obstacles_survive_the_filters() {
    let dir = optiworld::scratch::tempdir().expect("tmp");
    let s = catalog::thin_panel(catalog::DEFAULT_SIZE);
    let cases = robustness::standard_cases(&Defect::FILTERED, 1.0, 21);
    let results = robustness::study_scene(&s, &cases, dir.path()).expect("study");
    let md = robustness::render_markdown(&results);
    for c in &results {
        assert!(c.clean_ok, "{md}");
        let m = c
            .metrics
            .as_ref()
            .unwrap_or_else(|| panic!("no plan:\n{md}"));
        assert!(!m.violation && m.max_penetration <= 0.0, "{md}");
        // Straight across would be 0.44 m; around the 40 cm panel is longer.
        assert!(m.path_length > 0.5, "{md}");
    }
    for case in ["clean", "all"] {
        let path = if case == "clean" {
            dir.path().join("thin_panel/clean")
        } else {
            dir.path().join("thin_panel/all")
        };
        let scene = Scene::load(&path).expect("load");
        let mut planner = Planner::new();
        let req = PlanRequest::new(scene.annotation.clone());
        planner.plan(&scene, &req).expect("plan");
        let world = planner.world().expect("world");
        for label in ["panel", "cable"] {
            let id = scene
                .labels
                .iter()
                .find(|l| l.name == label)
                .expect("label")
                .id;
            let pixels: Vec<usize> = scene
                .valid_indices()
                .filter(|&i| scene.label_map[i] == id)
                .collect();
            let kept = pixels
                .iter()
                .filter(|&&i| world.filtered.status[i] == PointStatus::Kept)
                .count();
            assert!(
                kept as f64 >= 0.85 * pixels.len() as f64,
                "{case}: {label}: kept {kept} of {}",
                pixels.len()
            );
        }
    }
}

/// A start blocked by a few stray points is repaired with a note that names them; with
/// no repair radius the refusal names the label, the number of points and where.
#[test]
fn stray_points_at_the_start_are_repaired_or_named() {
    let dir = optiworld::scratch::tempdir().expect("tmp");
    let s = catalog::teaser(catalog::DEFAULT_SIZE);
    let r = raycast::render(&s.primitives, &s.camera);
    write_rendered(&s, &r, dir.path()).expect("write");
    let mut scene = Scene::load(dir.path()).expect("load");
    // Filters off so the stray points stay; the repair radius at its default.
    scene.annotation.filters = PointFilters {
        repair_radius_m: PointFilters::default().repair_radius_m,
        ..PointFilters::off()
    };
    let mut planner = Planner::new();
    let req = PlanRequest::new(scene.annotation.clone());
    planner.plan(&scene, &req).expect("plan");
    let world = planner.world().expect("world").clone();
    // Three table points just inside the body's +x side at mid height.
    let table = scene
        .labels
        .iter()
        .find(|l| l.name == "table")
        .expect("table")
        .id;
    let inside =
        world.start_in_grid + optiworld::math::Vec3::new(0.8 * world.body_max_in_grid.x, 0.0, 0.0);
    let p = world.grid.to_scene(&inside);
    let far: Vec<usize> = (0..3).map(|k| k * 7 + 3).collect();
    for (k, &i) in far.iter().enumerate() {
        scene.points[i] = [p.x, p.y + 0.002 * k as f32, p.z];
        scene.valid[i] = true;
        scene.label_map[i] = table;
    }
    let mut req = PlanRequest::new(scene.annotation.clone());
    let repaired = Planner::new().plan(&scene, &req).expect("plan");
    let plan = repaired
        .plan()
        .unwrap_or_else(|| panic!("expected a repaired plan: {repaired:?}"));
    let note = plan.notes.join("; ");
    assert!(note.contains("start moved"), "{note}");
    assert!(note.contains("3 points of 'table'"), "{note}");
    assert!(plan.metrics.success(), "{:?}", plan.metrics);

    req.annotation.filters.repair_radius_m = 0.0;
    let refused = Planner::new().plan(&scene, &req).expect("plan");
    let PlanOutcome::NoPlan(why) = refused else {
        panic!("expected a refusal");
    };
    let text = why.to_string();
    assert!(text.contains("3 points of 'table' around ("), "{text}");
}

/// An RGB-D frame with mixed pixels at depth edges, zero-depth holes and noise (16-bit
/// depth PNG, Open3D intrinsics) plans like the clean frame.
#[test]
fn rgbd_frame_with_mixed_pixels_and_holes_plans() {
    let dir = optiworld::scratch::tempdir().expect("tmp");
    let s = catalog::teaser(catalog::DEFAULT_SIZE);
    let clean_r = raycast::render(&s.primitives, &s.camera);
    let clean_dir = dir.path().join("clean");
    write_rendered(&s, &clean_r, &clean_dir).expect("write");
    let clean = Scene::load(&clean_dir).expect("load");
    let mut r = clean_r.clone();
    let k = s.camera.intrinsics;
    let realism = Realism {
        level: 1.0,
        defects: vec![Defect::Flying, Defect::Metric, Defect::Holes, Defect::Masks],
        seed: 4,
    };
    realism.apply_to(&mut r, &s);
    let out = dir.path().join("rgbd");
    std::fs::create_dir_all(&out).expect("mkdir");
    r.image.save(out.join("color.png")).expect("png");
    let depth =
        image::ImageBuffer::<image::Luma<u16>, Vec<u16>>::from_fn(k.width, k.height, |x, y| {
            let p = r.points[(y * k.width + x) as usize];
            let d = if p[2].is_finite() && p[2] > 0.0 {
                (p[2] * 1000.0).round().min(65535.0) as u16
            } else {
                0
            };
            image::Luma([d])
        });
    depth.save(out.join("depth.png")).expect("depth");
    rgbd::write_open3d_intrinsics(&out.join("intrinsics.json"), &k).expect("k");
    masks::write_palettised_png(
        &out.join("labels.png"),
        k.width as usize,
        k.height as usize,
        &r.labels,
    )
    .expect("labels");
    let up = clean.up;
    let manifest = serde_json::json!({
        "format": "optiworld-scene", "version": 1, "name": "teaser-rgbd",
        "image": "color.png",
        "rgbd": {"depth": "depth.png", "depth_scale": 1000, "intrinsics_json": "intrinsics.json"},
        "labels": {"map": "labels.png", "entries": serde_json::to_value(&clean.labels).expect("labels")},
        "up": [up.x, up.y, up.z],
    });
    std::fs::write(out.join("scene.json"), manifest.to_string()).expect("manifest");
    clean
        .annotation
        .save(&out.join("annotation.json"))
        .expect("annotation");
    let scene = Scene::load(&out).expect("load rgbd");
    let plan_of = |scene: &Scene| {
        let mut planner = Planner::new();
        let req = PlanRequest::new(scene.annotation.clone());
        match planner.plan(scene, &req).expect("plan") {
            PlanOutcome::Planned(p) => (*p, planner.world().expect("world").clone()),
            PlanOutcome::NoPlan(why) => panic!("{}: no plan: {why}", scene.name),
        }
    };
    let (clean_plan, _) = plan_of(&clean);
    let (plan, _) = plan_of(&scene);
    // Judged on the clean geometry, motion applied to the true object.
    let judge = robustness::Judge::new(&clean, &clean_plan).expect("judge");
    let m = judge.metrics(&plan);
    let clean_m = judge.metrics(&clean_plan);
    assert!(m.success() && !m.violation, "{m:?} notes {:?}", plan.notes);
    let ratio = m.path_length / clean_m.path_length;
    assert!((ratio - 1.0).abs() <= 0.15, "path length ratio {ratio}");
}
