//! Planner behaviour: A* optimality, no plan through obstacles, the teaser's detour,
//! the paper's ablation orderings on the bundled scenes, and determinism.

mod common;

use common::scenes;
use optiworld::math::Vec3;
use optiworld::plan::CostField;
use optiworld::plan::astar::{AStar, Budget, GoalRegion};
use optiworld::plan::metrics;
use optiworld::world::Grid;
use optiworld::{PlanOutcome, PlanRequest, Planner, Scene, Variant};

fn plan(scene: &Scene, variant: Variant) -> optiworld::Plan {
    let mut req = PlanRequest::new(scene.annotation.clone());
    req.variant = variant;
    match Planner::new().plan(scene, &req).expect("plan") {
        PlanOutcome::Planned(p) => *p,
        PlanOutcome::NoPlan(why) => panic!("no plan: {why}"),
    }
}

fn random_field(grid: &Grid, seed: u64) -> (Vec<bool>, CostField) {
    let n = grid.len();
    let mut s = seed | 1;
    let mut next = move || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 11) as f32 / (1u64 << 53) as f32
    };
    let occupied: Vec<bool> = (0..n).map(|_| next() < 0.25).collect();
    let iso: Vec<f32> = (0..n).map(|_| 1.0 + 4.0 * next()).collect();
    let up: Vec<f32> = (0..n).map(|_| 2.0 * next()).collect();
    let potential: Vec<f32> = (0..n).map(|_| 3.0 * next()).collect();
    let goal = grid.center_in_grid([grid.dims[0] - 1, grid.dims[1] - 1, grid.dims[2] - 1]);
    let field = CostField {
        cells: (0..n).map(|i| [iso[i], up[i], potential[i], 0.0]).collect(),
        goal_weight: 2.0,
        goal,
        goal_radius: 0.01,
        climb: optiworld::plan::Climb::default(),
        coarse_penalties: None,
    };
    (occupied, field)
}

/// Small deterministic generator for the randomised cases (SplitMix64).
fn splitmix(s: &mut u64) -> u64 {
    *s = s.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *s;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

fn uniform(rng: &mut u64, lo: f32, hi: f32) -> f32 {
    lo + (hi - lo) * ((splitmix(rng) >> 40) as f32 / (1u64 << 24) as f32)
}

fn pick(rng: &mut u64, lo: usize, hi: usize) -> usize {
    lo + (splitmix(rng) as usize) % (hi - lo)
}

/// A random world of 10 cm voxels with `dims`: field, occupancy with both corners free.
fn random_world(dims: [usize; 3], seed: u64) -> (Grid, Vec<bool>, CostField) {
    let grid = Grid {
        dims,
        cell_m: 0.1,
        origin: Vec3::zeros(),
        grid_from_scene: optiworld::math::Mat3::identity(),
    };
    let (mut occupied, field) = random_field(&grid, seed);
    occupied[0] = false;
    let last = grid.len() - 1;
    occupied[last] = false;
    (grid, occupied, field)
}

/// A* with its heuristic, forward and from both ends, finds the same optimal cost as
/// plain Dijkstra, and weighted A* stays within its bound (40 seeded random worlds).
#[test]
fn astar_is_optimal() {
    let mut rng = 0xA57A_u64;
    for _ in 0..40 {
        let (nx, ny, nz) = (
            pick(&mut rng, 3, 9),
            pick(&mut rng, 3, 9),
            pick(&mut rng, 2, 6),
        );
        let goal_cells = uniform(&mut rng, 0.4, 2.5);
        let seed = splitmix(&mut rng);
        let (grid, occupied, field) = random_world([nx, ny, nz], seed);
        let region = GoalRegion::goal(field.goal, goal_cells * grid.cell_m);
        assert_optimal(&grid, &occupied, &field, region);
        // A via-point's region away from the goal: Φ does not fall to 0 there.
        let mut c = grid.center_in_grid([nx / 3, ny / 2, nz / 2]);
        c.z += 0.1 * grid.cell_m;
        let via = GoalRegion::via(&grid, &field, c, goal_cells * grid.cell_m);
        assert_optimal(&grid, &occupied, &field, via);
    }
}

/// The same with fields that charge for rising above the start as the efficiency
/// terms do (potential ≥ λ_eff Z², metric ≥ 1 + (λ_eff + λ_up) Z² along up), and the
/// goal above the start, where the heuristic's climb bounds are active.
#[test]
fn astar_is_optimal_when_climbing() {
    let mut rng = 0xC11B_u64;
    for _ in 0..40 {
        let (nx, ny, nz) = (
            pick(&mut rng, 3, 8),
            pick(&mut rng, 3, 8),
            pick(&mut rng, 3, 9),
        );
        let eff = uniform(&mut rng, 0.0, 60.0);
        let up = uniform(&mut rng, 0.0, 300.0);
        let seed = splitmix(&mut rng);
        let (grid, occupied, mut field) = random_world([nx, ny, nz], seed);
        let base = grid.center_in_grid([0, 0, 0]).z;
        for i in 0..grid.len() {
            let lift = (grid.center_in_grid(grid.coords(i)).z - base).max(0.0);
            let c = &mut field.cells[i];
            c[0] += eff * lift * lift;
            c[1] += up * lift * lift;
            c[2] += eff * lift * lift;
        }
        field.climb = optiworld::plan::Climb {
            base,
            potential_weight: eff,
            metric_weight: eff + up,
        };
        let region = GoalRegion::goal(field.goal, 0.05);
        assert_optimal(&grid, &occupied, &field, region);
    }
}

fn assert_optimal(grid: &Grid, occupied: &[bool], field: &CostField, region: GoalRegion) {
    let mut field = field.clone();
    field.block(occupied);
    let field = &field;
    let mut a = AStar::new();
    let dijkstra = a.search(grid, field, 0, region, false);
    let forward = a.search(grid, field, 0, region, true);
    let both = a.search_bidirectional(grid, field, 0, region);
    for (name, r) in [("A*", &forward), ("bidirectional A*", &both)] {
        assert_eq!(r.reached, dijkstra.reached, "{}", name);
        // The path only visits free voxels, from the start, with neighbouring steps.
        assert_eq!(r.path[0], 0);
        assert!(r.path.iter().all(|&v| !occupied[v]));
        for w in r.path.windows(2) {
            let (p, q) = (grid.coords(w[0]), grid.coords(w[1]));
            assert!((0..3).all(|k| p[k].abs_diff(q[k]) <= 1) && p != q);
        }
        if dijkstra.reached {
            assert!(
                (r.cost - dijkstra.cost).abs() <= 1e-4 * dijkstra.cost.max(1.0),
                "{} {} vs Dijkstra {}",
                name,
                r.cost,
                dijkstra.cost
            );
            let end = grid.center_in_grid(grid.coords(*r.path.last().expect("path")));
            assert!((end - region.center).norm() <= region.radius);
        } else {
            // Unreachable: both end at a reachable voxel nearest to the goal.
            let gap = |p: &[usize]| {
                (grid.center_in_grid(grid.coords(*p.last().expect("path"))) - region.center).norm()
            };
            assert_eq!(gap(&r.path), gap(&dijkstra.path));
        }
    }
    assert!(forward.expansions <= dijkstra.expansions);
    // Weighted A* (the planner's default seed search): within ε of the optimum, with the
    // straight-line heuristic alone and with the coarse bound added.
    let budgets = [false, true].map(|coarse_bound| Budget {
        coarse_bound,
        ..Budget::UNLIMITED
    });
    if dijkstra.reached {
        for (eps, budget) in [1.0f32, 1.5, 2.0, 3.0]
            .into_iter()
            .flat_map(|eps| budgets.map(|b| (eps, b)))
        {
            let forward = a.search_weighted(grid, field, 0, region, eps, budget);
            // Backwards from the goal region (the planner's second try): the same bound,
            // a path from the start into the region.
            let reverse = a.search_weighted_reverse(grid, field, 0, region, eps, budget);
            for (dir, w) in [("forward", forward), ("reverse", reverse)] {
                assert!(w.reached, "{dir}");
                assert_eq!(w.path[0], 0, "{dir}");
                assert!(w.path.iter().all(|&v| !occupied[v]));
                for s in w.path.windows(2) {
                    let (p, q) = (grid.coords(s[0]), grid.coords(s[1]));
                    assert!((0..3).all(|k| p[k].abs_diff(q[k]) <= 1) && p != q);
                }
                let end = grid.center_in_grid(grid.coords(*w.path.last().expect("path")));
                assert!((end - region.center).norm() <= region.radius, "{dir}");
                assert!(
                    w.cost >= dijkstra.cost * (1.0 - 1e-4)
                        && w.cost <= eps * dijkstra.cost * (1.0 + 1e-4),
                    "{dir} ε {eps} {budget:?}: {} vs optimal {}",
                    w.cost,
                    dijkstra.cost
                );
            }
        }
    }
}

/// The first scene point (not the object's) deeper than the 1 cm contact tolerance
/// inside the moved body at some frame, judged from the scene's own points: the body is
/// the box of the object's points in the frame of `up`, carried along the frames; the
/// planner's grid, fields and metrics play no part.
fn first_point_inside_the_body(scene: &Scene, plan: &optiworld::Plan) -> Option<(usize, [f32; 3])> {
    let rot = Grid::frame_for_up(&optiworld::math::vec3(plan.up));
    let start = rot * optiworld::math::vec3(plan.start);
    let (mut lo, mut hi) = (Vec3::repeat(f32::INFINITY), Vec3::repeat(f32::NEG_INFINITY));
    let mut others = Vec::new();
    for i in scene.valid_indices() {
        let q = rot * optiworld::math::vec3(scene.points[i]);
        if scene.label_map[i] == plan.object {
            lo = lo.inf(&(q - start));
            hi = hi.sup(&(q - start));
        } else {
            others.push((q, scene.points[i]));
        }
    }
    let tolerance = Vec3::repeat(0.01);
    for (t, f) in plan.frame_points().iter().enumerate() {
        let c = rot * f;
        let (a, b) = (c + lo + tolerance, c + hi - tolerance);
        if let Some((_, p)) = others
            .iter()
            .find(|(q, _)| (0..3).all(|k| q[k] > a[k] && q[k] < b[k]))
        {
            return Some((t, *p));
        }
    }
    None
}

/// Over many random benchmark worlds (obstacles placed at random), the full planner's
/// body never penetrates an obstacle deeper than the contact tolerance, and nearly every
/// world plans (a planner that planned nothing would pass the first part alone).
#[test]
fn body_never_enters_obstacles() {
    let mut planned = 0;
    let mut tried = 0;
    for i in 0..12 {
        let s = optiworld::synth::catalog::bench_scene(1234, i, (160, 108));
        let dir = optiworld::scratch::tempdir().expect("tmp");
        optiworld::synth::write_scene(&s, dir.path()).expect("write");
        let scene = Scene::load(dir.path()).expect("load");
        for variant in [Variant::Full, Variant::NoSafety] {
            let mut req = PlanRequest::new(scene.annotation.clone());
            req.variant = variant;
            req.annotation.weights.resolution = 64;
            tried += 1;
            let Ok(PlanOutcome::Planned(p)) = Planner::new().plan(&scene, &req) else {
                continue;
            };
            planned += 1;
            assert!(
                p.metrics.max_penetration <= 0.01 + 1e-4,
                "scene {i} {variant}: body penetrates {:.4} m",
                p.metrics.max_penetration
            );
            // Judged from the scene itself too, not by the planner's own metric.
            if let Some((t, point)) = first_point_inside_the_body(&scene, &p) {
                panic!("scene {i} {variant}: scene point {point:?} inside the body at frame {t}");
            }
            // The same path 3 cm lower, into the support: the judge sees it.
            let mut sunk = (*p).clone();
            for f in &mut sunk.frames {
                for (c, u) in f.iter_mut().zip(p.up) {
                    *c -= 0.03 * u;
                }
            }
            assert!(
                first_point_inside_the_body(&scene, &sunk).is_some(),
                "scene {i} {variant}: a body sunk 3 cm into its support is not caught"
            );
        }
    }
    eprintln!("{planned} of {tried} planned");
    assert!(
        planned * 10 >= tried * 9,
        "only {planned} of {tried} worlds planned"
    );
}

#[test]
fn teaser_full_goes_around_the_laptop_no_safety_cuts_across() {
    let scene = Scene::load(&scenes().join("teaser")).expect("teaser");
    let full = plan(&scene, Variant::Full);
    let cut = plan(&scene, Variant::NoSafety);
    assert!(full.metrics.success() && cut.metrics.success());
    assert!(
        !full.metrics.violation,
        "full plan violates: {:?}",
        full.metrics
    );
    assert!(
        cut.metrics.violation,
        "no-safety should cut across the laptop: {:?}",
        cut.metrics
    );
    assert!(full.metrics.min_hazard_clearance > metrics::HAZARD_CLEARANCE_M);
    assert!(full.metrics.path_length > cut.metrics.path_length);
    // 49 frames starting at rest at the object and ending at the goal.
    assert_eq!(full.frames.len(), 49);
    let f = full.frame_points();
    assert!((f[0] - optiworld::math::vec3(full.start)).norm() < 1e-4);
    assert!((f[1] - f[0]).norm() < 0.2 * (f[25] - f[24]).norm());
    assert!(full.metrics.goal_error <= full.weights.goal_radius + 1e-4);
    assert!(full.energy_trace.len() >= 2 && full.energy_trace.last() < full.energy_trace.first());
}

#[test]
fn ablation_orderings_hold_on_bundled_scenes() {
    let names = optiworld::synth::catalog::BUNDLED;
    let mut rows = std::collections::HashMap::new();
    let mut clearance = std::collections::HashMap::new();
    for v in Variant::ALL {
        let (mut succ, mut viol, mut acc, mut jerk, mut energy) =
            (0usize, 0usize, 0f32, 0f32, 0f32);
        for n in names {
            let scene = Scene::load(&scenes().join(n)).expect("scene");
            let p = plan(&scene, v);
            let m = p.metrics;
            clearance.insert((v, n), m.min_hazard_clearance);
            if m.success() {
                succ += 1;
                viol += m.violation as usize;
            }
            acc += m.acceleration;
            jerk += m.jerk;
            energy += m.energy;
        }
        rows.insert(
            v,
            (viol as f32 / succ.max(1) as f32, acc, jerk, energy, succ),
        );
    }
    let full = rows[&Variant::Full];
    assert_eq!(full.4, names.len(), "full reaches every goal");
    assert!(
        full.0 < rows[&Variant::NoSafety].0,
        "Viol.@succ. full {:?} vs no-safety {:?}",
        full,
        rows[&Variant::NoSafety]
    );
    // Both stay clear of the 5 cm unsafe band on these scenes (Viol.@succ. ties at 0), but
    // the manifold keeps the object farther from hazards: on every scene at least as far
    // as the euclidean variant, and farther on at least one.
    assert!(
        full.0 <= rows[&Variant::Euclidean].0,
        "Viol.@succ. full vs euclidean"
    );
    let mut farther = 0;
    for n in names {
        let (f, e) = (
            clearance[&(Variant::Full, n)],
            clearance[&(Variant::Euclidean, n)],
        );
        assert!(
            f >= e - 1e-4,
            "{n}: hazard clearance full {f} < euclidean {e}"
        );
        farther += usize::from(f > e + 1e-3);
    }
    assert!(farther >= 1, "the manifold never adds hazard clearance");
    assert!(
        full.1 < rows[&Variant::NoSmoothness].1,
        "Accel. full {} vs no-smoothness {}",
        full.1,
        rows[&Variant::NoSmoothness].1
    );
    assert!(
        full.2 < rows[&Variant::NoSmoothness].2,
        "Jerk full {} vs no-smoothness {}",
        full.2,
        rows[&Variant::NoSmoothness].2
    );
    assert!(
        full.3 < rows[&Variant::NoEfficiency].3,
        "Energy full {} vs no-efficiency {}",
        full.3,
        rows[&Variant::NoEfficiency].3
    );
}

#[test]
fn same_inputs_give_bit_identical_plans() {
    let scene = Scene::load(&scenes().join("clutter")).expect("scene");
    let mut a = plan(&scene, Variant::Full);
    let mut b = plan(&scene, Variant::Full);
    a.timing_ms = Default::default();
    b.timing_ms = Default::default();
    assert_eq!(
        serde_json::to_string(&a).expect("a"),
        serde_json::to_string(&b).expect("b")
    );
}

#[test]
fn lambda_change_reuses_the_world() {
    let scene = Scene::load(&scenes().join("teaser")).expect("scene");
    let mut planner = Planner::new();
    let mut req = PlanRequest::new(scene.annotation.clone());
    let first = planner.plan(&scene, &req).expect("plan");
    let w1 = planner.world().expect("world").clone();
    req.annotation.weights.lambda_safe = 1.0;
    let second = planner.plan(&scene, &req).expect("plan");
    assert!(
        std::sync::Arc::ptr_eq(&w1, planner.world().expect("world")),
        "a λ change must not rebuild the world"
    );
    assert_eq!(second.plan().expect("plan").timing_ms.world_ms, 0.0);
    assert!(first.plan().expect("plan").timing_ms.world_ms > 0.0);
    req.annotation.weights.resolution = 48;
    planner.plan(&scene, &req).expect("plan");
    assert!(!std::sync::Arc::ptr_eq(
        &w1,
        planner.world().expect("world")
    ));
}

#[test]
fn unreachable_goal_and_goal_in_obstacle_are_outcomes() {
    let scene = Scene::load(&scenes().join("teaser")).expect("scene");
    let mut req = PlanRequest::new(scene.annotation.clone());
    // A goal on the wall just above the table: the object cannot rest inside the wall.
    let col = scene.width / 2;
    let row = (0..scene.height)
        .filter(|&y| scene.label_map[y * scene.width + col] == 2)
        .max()
        .expect("wall");
    let p = scene.points[row * scene.width + col];
    req.annotation.goals = vec![optiworld::scene::Goal {
        pixel: None,
        point: Some(p),
    }];
    // Refused, naming the wall and saying what to do.
    match Planner::new().plan(&scene, &req).expect("runs") {
        PlanOutcome::NoPlan(why) => {
            let why = why.to_string();
            assert!(
                why.contains("goal is inside an obstacle")
                    && why.contains("'wall'")
                    && why.contains("pick another surface point"),
                "{why}"
            );
        }
        PlanOutcome::Planned(plan) => panic!(
            "a goal inside the wall was planned ({:?}, notes {:?})",
            plan.status, plan.notes
        ),
    }
    let mut none = PlanRequest::new(scene.annotation.clone());
    none.annotation.object = None;
    assert!(Planner::new().plan(&scene, &none).is_err());

    // A goal the object fits at but cannot get to: walled in by extra geometry 12 cm
    // around it on four sides, the walls higher than the workspace. The plan is the
    // closest reachable one, and says so.
    let free = match Planner::new().plan(&scene, &PlanRequest::new(scene.annotation.clone())) {
        Ok(PlanOutcome::Planned(p)) => p,
        other => panic!("the annotated goal: {other:?}"),
    };
    let centre = optiworld::math::vec3(*free.frames.last().expect("frames"));
    let up = scene.up;
    let side = up.cross(&optiworld::math::Vec3::z()).normalize();
    let across = up.cross(&side);
    let mut caged = scene.clone();
    let (half, step) = (0.12f32, 0.005f32);
    for a in 0..=(2.0 * half / step) as i32 {
        let u = -half + a as f32 * step;
        for b in 0..=(2.0 / step) as i32 {
            let h = -0.1 + b as f32 * step;
            for p in [
                side * u + across * half,
                side * u - across * half,
                across * u + side * half,
                across * u - side * half,
            ] {
                let q = centre + p + up * h;
                caged.extra_points.push([q.x, q.y, q.z]);
            }
        }
    }
    match Planner::new().plan(&caged, &PlanRequest::new(caged.annotation.clone())) {
        Ok(PlanOutcome::Planned(p)) => {
            assert_eq!(
                p.status,
                optiworld::plan::PlanStatus::Closest,
                "{:?}",
                p.notes
            );
            assert!(
                p.metrics.goal_error > 0.1,
                "ends {} m from the goal",
                p.metrics.goal_error
            );
            assert!(
                p.notes.iter().any(|n| n.contains("goal unreachable")),
                "{:?}",
                p.notes
            );
        }
        other => panic!("the caged goal: {other:?}"),
    }
}

#[test]
fn plan_cli_writes_plan_json() {
    let dir = optiworld::scratch::tempdir().expect("tmp");
    let out = dir.path().join("plan.json");
    let (ok, stdout, err) = common::run(&[
        "plan",
        scenes().join("teaser").to_str().expect("utf8"),
        "--variant",
        "no-safety",
        "--set",
        "resolution=64",
        "--out",
        out.to_str().expect("utf8"),
    ]);
    assert!(ok, "{err}");
    assert!(stdout.contains("violation        yes"), "{stdout}");
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&out).expect("plan")).expect("json");
    assert_eq!(v["frames"].as_array().expect("frames").len(), 49);
    for k in [
        "goal_error",
        "violation",
        "acceleration",
        "jerk",
        "path_length",
        "energy",
    ] {
        assert!(v["metrics"].get(k).is_some(), "{k}");
    }
    assert_eq!(v["variant"], "no-safety");
    assert_eq!(v["weights"]["safe"], 0.0);
    assert!(v["seed"].as_array().expect("seed").len() > 2);
    common::run_fails_with(
        &[
            "plan",
            scenes().join("teaser").to_str().expect("utf8"),
            "--set",
            "bogus=1",
        ],
        &["unknown weight"],
    );
    common::run_fails_with(
        &[
            "plan",
            scenes().join("teaser").to_str().expect("utf8"),
            "--variant",
            "fast",
        ],
        &["invalid value 'fast'", "possible values: full, euclidean"],
    );
}

/// The metrics compute the hazard clearance exactly only where it can matter; the result
/// equals the exact per-frame check everywhere.
#[test]
fn thresholded_clearance_equals_the_exact_check() {
    for (name, variant) in [
        ("teaser", Variant::Full),
        ("teaser", Variant::NoSafety),
        ("clutter", Variant::Euclidean),
        ("outlet", Variant::NoSemantics),
    ] {
        let scene = Scene::load(&scenes().join(name)).expect("scene");
        let mut planner = Planner::new();
        let mut req = PlanRequest::new(scene.annotation.clone());
        req.variant = variant;
        let PlanOutcome::Planned(p) = planner.plan(&scene, &req).expect("plan") else {
            panic!("{name}: no plan");
        };
        let world = planner.world().expect("world");
        let body = metrics::Body::new(world);
        let (mut min_clear, mut unsafe_frames) = (f32::INFINITY, 0);
        for f in p.frame_points() {
            let (pen, clear) = body.check(world, &world.grid.to_grid(&f));
            min_clear = min_clear.min(clear);
            unsafe_frames += usize::from(
                pen > world.config.contact_tolerance_m || clear < metrics::HAZARD_CLEARANCE_M,
            );
        }
        // (Frames go through the scene frame and back: equal up to rounding.)
        let got = p.metrics.min_hazard_clearance;
        assert!(
            got == min_clear || (got - min_clear).abs() < 1e-5,
            "{name} {variant}: {got} vs exact {min_clear}"
        );
        assert_eq!(p.metrics.unsafe_frames, unsafe_frames, "{name} {variant}");
    }
}

/// A rebuild that may reuse the previous world's C-space gives the same world as a build
/// from scratch: after hazard strokes (a hazard painted on the table makes it solid below,
/// so the obstacles change) and after a label's risk change (same obstacles: the
/// C-space is kept).
#[test]
fn rebuild_after_an_edit_equals_a_fresh_build() {
    use optiworld::scene::{HazardStroke, Role};
    use optiworld::{WorldConfig, WorldState};
    let scene = Scene::load(&scenes().join("teaser")).expect("teaser");
    let config = WorldConfig::default();
    let before = WorldState::build(&scene, &scene.annotation, &config).expect("world");
    // A disc of pixels between the object and the goal, on the table.
    let (w, h) = (scene.width as i64, scene.height as i64);
    let disc = |cu: i64, cv: i64| -> Vec<u32> {
        (-10i64..=10)
            .flat_map(|dv| (-10i64..=10).map(move |du| (du, dv)))
            .filter(|(du, dv)| du * du + dv * dv <= 100)
            .map(|(du, dv)| ((cv + dv).clamp(0, h - 1) * w + (cu + du).clamp(0, w - 1)) as u32)
            .collect()
    };
    for (role, at) in [
        (Role::SafetyHazard, (w / 2, h * 2 / 3)),
        (Role::Obstacle, (w / 2, h * 3 / 4)),
    ] {
        let mut ann = scene.annotation.clone();
        ann.hazard_strokes.push(HazardStroke {
            role,
            risk: 0.9,
            erase: false,
            pixels: disc(at.0, at.1),
        });
        let fresh = WorldState::build(&scene, &ann, &config).expect("fresh");
        let reused =
            WorldState::build_with(&scene, &ann, &config, None, Some(&before)).expect("reused");
        assert_eq!(reused.obstacle_voxels, fresh.obstacle_voxels, "{role:?}");
        assert_eq!(reused.occupied, fresh.occupied, "{role:?}");
        assert_eq!(reused.d_obs, fresh.d_obs, "{role:?}");
        assert_eq!(reused.d_haz, fresh.d_haz, "{role:?}");
        assert_eq!(reused.risk, fresh.risk, "{role:?}");
    }
    // A label's risk changed (the editor's risk field): same obstacles, C-space kept.
    let mut ann = scene.annotation.clone();
    let laptop = scene
        .labels
        .iter()
        .find(|l| l.name.contains("laptop"))
        .expect("laptop label");
    ann.label_overrides.entry(laptop.id).or_default().risk = Some(0.3);
    let fresh = WorldState::build(&scene, &ann, &config).expect("fresh");
    let reused =
        WorldState::build_with(&scene, &ann, &config, None, Some(&before)).expect("reused");
    assert!(reused.timing.obstacle_reused);
    assert!(!fresh.timing.obstacle_reused);
    assert_eq!(reused.occupied, fresh.occupied);
    assert_eq!(reused.d_obs, fresh.d_obs);
    assert_eq!(reused.risk, fresh.risk);
    assert_ne!(reused.risk, before.risk, "the risk change shows");
}

/// A hazard named only in the instruction ("avoid the keyboard" with no keyboard label)
/// is not dropped silently: the plan carries a note naming the word and how to label it;
/// once a label has that name, the note goes.
#[test]
fn a_hazard_named_only_in_the_instruction_is_reported() {
    let mut scene = Scene::load(&scenes().join("teaser")).expect("teaser");
    let mut req = PlanRequest::new(scene.annotation.clone());
    req.annotation.instruction =
        "Move the cup of water to the other side, avoid the keyboard.".into();
    let notes = |scene: &Scene, req: &PlanRequest| match Planner::new().plan(scene, req) {
        Ok(PlanOutcome::Planned(p)) => p.notes.clone(),
        other => panic!("no plan: {other:?}"),
    };
    let n = notes(&scene, &req);
    assert!(
        n.iter()
            .any(|t| t.contains("\"keyboard\"") && t.contains("Segment tool")),
        "{n:?}"
    );
    let laptop = scene
        .labels
        .iter_mut()
        .find(|l| l.name == "laptop")
        .expect("laptop");
    laptop.name = "keyboard".into();
    let n = notes(&scene, &req);
    assert!(!n.iter().any(|t| t.contains("\"keyboard\"")), "{n:?}");
}

/// The safety fields of a large grid (the bundled shelf's 0.4 M voxels, computed in two
/// halves, one per core) are the per-voxel formulas, bit for bit.
#[test]
fn safety_fields_split_over_the_cores_are_the_per_voxel_formulas() {
    use optiworld::world::safety_fields::{SafetyFields, phi_haz, phi_obs};
    let scene = Scene::load(&scenes().join("shelf")).expect("scene");
    let req = PlanRequest::new(scene.annotation.clone());
    let (world, _) = Planner::new().world_for(&scene, &req).expect("world");
    assert!(world.grid.len() > 1 << 18, "{} voxels", world.grid.len());
    let w = &req.annotation.weights;
    for variant in [Variant::Full, Variant::NoSemantics] {
        let fields = SafetyFields::new(&world, w, variant);
        let hazards = variant.uses_semantics();
        for i in 0..world.grid.len() {
            let haz = if hazards {
                phi_haz(world.d_haz[i], world.risk[i], w)
            } else {
                0.0
            };
            assert_eq!(
                fields.phi_obs[i].to_bits(),
                phi_obs(world.d_obs[i], w).to_bits()
            );
            assert_eq!(
                fields.phi_haz[i].to_bits(),
                haz.to_bits(),
                "{variant:?} voxel {i}"
            );
        }
        assert!(
            fields.phi_haz.iter().any(|&h| h > 0.0) == hazards,
            "{variant:?}"
        );
    }
}

/// A goal click on a wall has no plan, and is answered without the cost field or the
/// safety fields it would not use (the search's ends come first); a goal on a free
/// surface of the same scene evaluates both.
#[test]
fn a_goal_on_a_wall_is_refused_before_the_fields() {
    let scene = Scene::load(&scenes().join("shelf")).expect("scene");
    let wall = (scene.labels.iter())
        .find(|l| l.name == "wall")
        .expect("the shelf's wall")
        .id;
    // The wall pixel farthest into the wall along its row (its middle).
    let w = scene.width;
    let pixel = (0..scene.label_map.len())
        .filter(|&k| scene.label_map[k] == wall && scene.valid[k])
        .max_by_key(|&k| {
            let run = |step: isize| {
                (1..)
                    .take_while(|&i| {
                        let x = (k % w) as isize + step * i;
                        (0..w as isize).contains(&x)
                            && scene.label_map[k - k % w + x as usize] == wall
                    })
                    .count()
            };
            (run(-1).min(run(1)), k)
        })
        .expect("wall pixels");
    let mut on_wall = PlanRequest::new(scene.annotation.clone());
    on_wall.annotation.goals = vec![optiworld::scene::Goal {
        pixel: Some([(pixel % w) as u32, (pixel / w) as u32]),
        point: None,
    }];
    let mut planner = Planner::new();
    let outcome = planner.plan(&scene, &on_wall).expect("plan");
    assert!(
        matches!(&outcome, PlanOutcome::NoPlan(why) if why.to_string().contains("inside an obstacle")),
        "{:?}",
        outcome.plan().map(|p| p.metrics.goal_error)
    );
    let work = planner.work();
    assert!(work.worlds_built >= 1, "{work:?}");
    assert_eq!((work.field_cells, work.safety_cells), (0, 0), "{work:?}");

    let free = PlanRequest::new(scene.annotation.clone());
    let mut planner = Planner::new();
    assert!(matches!(
        planner.plan(&scene, &free),
        Ok(PlanOutcome::Planned(_))
    ));
    let work = planner.work();
    assert!(work.field_cells > 0 && work.safety_cells > 0, "{work:?}");
}
