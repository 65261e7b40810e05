//! Large point maps: the world is built from blocks of pixels, so an edit costs the same
//! at every image size and a frame plans alike at every size. Judged against the same
//! layout rendered at the working size (the same plans) and against the full-resolution
//! world (thin things kept).

use optiworld::math::{Mat3, Vec3};
use optiworld::plan::metrics::SUCCESS_GOAL_ERROR_M;
use optiworld::synth::raycast::{self, Primitive, Shape, Texture};
use optiworld::synth::{SynthScene, catalog, write_rendered};
use optiworld::{PlanOutcome, PlanRequest, Planner, Scene, WorldConfig};

const FULL_HD: (u32, u32) = (1920, 1080);

fn load(s: &SynthScene, dir: &std::path::Path) -> Scene {
    let r = raycast::render(&s.primitives, &s.camera);
    write_rendered(s, &r, dir).expect("write");
    Scene::load(dir).expect("load")
}

/// The plan of `scene` with the world built from at most `working_pixels` pixels.
fn plan(scene: &Scene, working_pixels: usize) -> (optiworld::Plan, usize) {
    let mut req = PlanRequest::new(scene.annotation.clone());
    req.world = WorldConfig {
        working_pixels,
        ..WorldConfig::default()
    };
    let mut planner = Planner::new();
    let PlanOutcome::Planned(p) = planner.plan(scene, &req).expect("plan") else {
        panic!("{}: no plan", scene.name);
    };
    let block = planner.world().expect("world").blocks.block;
    (*p, block)
}

/// A frame and its copies at three times its size per side and at 12 megapixels plan
/// alike: the world of a large frame is built, filters and all, from its blocks, so its
/// filter windows and erosions (in pixels) span what they span on the frame itself, and
/// every grid is a piece of one lattice (cells from a fixed ladder, corners on multiples
/// of the cell), so the copies' voxels are the frame's wherever their surfaces agree. At
/// three times, the blocks are the frame's own pixels again; at 12 megapixels the blocks
/// (of 8) make a 577×325 image of the 640×360 frame. The plans keep their success and
/// their frames stay within 1.6 cm of the frame's own (12 MP: 0.03 to 1.24 cm; before
/// the lattice, a grid fitted to each world's own bounds: up to 1.55 cm, and 4.2 cm when
/// the rarest label took every block it touched).
#[test]
fn a_frame_plans_alike_at_every_size() {
    use optiworld::scene::resample::upsampled;
    let dir = optiworld::scratch::tempdir().expect("tmp");
    let size = (640, 360);
    let mut layouts: Vec<SynthScene> = ["teaser", "outlet", "clutter", "shelf"]
        .iter()
        .filter_map(|n| catalog::bundled(n, size))
        .collect();
    layouts.extend(
        ["desk", "knife"]
            .iter()
            .filter_map(|n| optiworld::synth::hard::layout(n, size)),
    );
    assert_eq!(layouts.len(), 6);
    let budget = WorldConfig::default().working_pixels;
    let twelve = (12e6 / (size.0 * size.1) as f32).sqrt();
    for s in &layouts {
        let scene = load(s, &dir.path().join(&s.name));
        let (native, native_block) = plan(&scene, budget);
        assert_eq!(native_block, 1, "{}", s.name);
        let ok = |p: &optiworld::Plan| p.metrics.goal_error < SUCCESS_GOAL_ERROR_M;
        for (factor, within_m) in [(3.0, 0.017), (twelve, 0.017)] {
            let (large, block) = plan(&upsampled(&scene, factor), budget);
            assert_eq!(
                block,
                factor as usize + (factor > 3.0) as usize,
                "{}",
                s.name
            );
            assert_eq!(ok(&large), ok(&native), "{} ×{factor:.1}: success", s.name);
            let apart = (large.frames.iter().zip(&native.frames))
                .map(|(a, b)| (Vec3::from(*a) - Vec3::from(*b)).norm())
                .fold(0.0f32, f32::max);
            assert!(
                apart <= within_m,
                "{} ×{factor:.1} (blocks of {block}): frames up to {:.1} cm from the frame's own",
                s.name,
                apart * 100.0
            );
        }
    }
}

/// A 0.8 mm wire on the table, about one pixel wide at 1920×1080, a minority of every
/// 3×3 block it crosses: every one of its points at full resolution has a point of it
/// within a voxel in the blocks.
#[test]
fn thin_things_survive_the_blocks() {
    let dir = optiworld::scratch::tempdir().expect("tmp");
    let mut s = catalog::teaser(FULL_HD);
    let id = s.labels.iter().map(|l| l.id).max().unwrap_or(0) + 1;
    s.labels.push(optiworld::scene::Label {
        id,
        name: "wire".into(),
        role: None,
        risk: None,
    });
    let g = s.goal_world;
    s.primitives.push(Primitive {
        shape: Shape::Cuboid {
            center: Vec3::new(g.x - 0.1, g.y, g.z + 0.0004),
            half: Vec3::new(0.2, 0.0004, 0.0004),
            world_from_local: Mat3::identity(),
        },
        label: id,
        color: [30, 30, 30],
        texture: Texture::Plain,
    });
    let scene = load(&s, dir.path());
    let world = |working_pixels| {
        let mut req = PlanRequest::new(scene.annotation.clone());
        req.world.working_pixels = working_pixels;
        let mut planner = Planner::new();
        planner.world_for(&scene, &req).expect("world").0
    };
    let (full, blocks) = (world(usize::MAX), world(160_000));
    assert_eq!(blocks.blocks.block, 3);
    let wire = |w: &optiworld::WorldState| -> Vec<Vec3> {
        w.obstacle_points
            .all()
            .iter()
            .filter(|(_, l)| *l == id as f32)
            .map(|(p, _)| w.grid.to_scene(p))
            .collect()
    };
    let (at_full, in_blocks) = (wire(&full), wire(&blocks));
    assert!(at_full.len() > 200, "{} wire points", at_full.len());
    let cell = blocks.grid.cell_m;
    let missed = at_full
        .iter()
        .filter(|p| !in_blocks.iter().any(|q| (*p - q).abs().max() <= cell))
        .count();
    assert_eq!(
        missed,
        0,
        "{missed} of {} wire points have no block point within a voxel ({} in blocks)",
        at_full.len(),
        in_blocks.len()
    );
}

/// A frame resampled to another size keeps its camera: each new pixel's point projects
/// onto that pixel's centre (decimated and upsampled alike).
#[test]
fn resampled_pixels_project_where_their_points_are() {
    use optiworld::scene::resample::{decimated, upsampled};
    let dir = optiworld::scratch::tempdir().expect("tmp");
    let s = catalog::bundled("teaser", (96, 64)).expect("teaser");
    let scene = load(&s, dir.path());
    for resampled in [upsampled(&scene, 3.0), decimated(&scene, 3)] {
        let k = &resampled.intrinsics;
        let mut checked = 0;
        for (i, p) in resampled.points.iter().enumerate() {
            if !resampled.valid[i] {
                continue;
            }
            let x = (i % resampled.width) as f32 + 0.5;
            let y = (i / resampled.width) as f32 + 0.5;
            let (u, v) = (k.fx * p[0] / p[2] + k.cx, k.fy * p[1] / p[2] + k.cy);
            assert!(
                (u - x).abs() <= 0.01 && (v - y).abs() <= 0.01,
                "{u} {v} vs {x} {y}"
            );
            checked += 1;
        }
        assert!(checked > 500, "{checked} points");
    }
}

/// A label edit on a large frame changes which pixel its blocks keep: the world the next
/// edit builds filters those blocks, not the ones before the label edit (the planner's
/// blocks and their filtering are keyed by the labels).
#[test]
fn a_label_edit_on_a_large_frame_filters_its_new_blocks() {
    let dir = optiworld::scratch::tempdir().expect("tmp");
    let mut scene = load(&catalog::teaser(FULL_HD), dir.path());
    let req = PlanRequest::new(scene.annotation.clone());
    let mut planner = Planner::new();
    planner.plan(&scene, &req).expect("plan");
    let before = planner.world().expect("world").clone();
    assert_eq!(before.blocks.block, 3);
    // A 1-pixel stripe down the middle of the image: the rarest label of every block it
    // crosses.
    let id = scene.labels.iter().map(|l| l.id).max().unwrap_or(0) + 1;
    scene.labels.push(optiworld::scene::Label {
        id,
        name: "stripe".into(),
        role: None,
        risk: None,
    });
    let x = scene.width / 2 + 1;
    for y in 0..scene.height {
        scene.label_map[y * scene.width + x] = id;
    }
    // The next edit (a hazard stroke in a corner) rebuilds the world in the same
    // planner.
    let mut painted = req.clone();
    painted
        .annotation
        .hazard_strokes
        .push(optiworld::scene::HazardStroke {
            role: optiworld::scene::Role::SafetyHazard,
            risk: 0.5,
            erase: false,
            pixels: vec![0],
        });
    planner.plan(&scene, &painted).expect("plan");
    let mut fresh = Planner::new();
    fresh.plan(&scene, &painted).expect("plan");
    let (kept, anew) = (
        planner.world().expect("world"),
        fresh.world().expect("world"),
    );
    assert_ne!(
        before.filtered.points, anew.filtered.points,
        "the edit changes the blocks"
    );
    assert!(
        kept.filtered.points == anew.filtered.points
            && kept.filtered.status == anew.filtered.status,
        "the world after the edit is filtered from the blocks before it"
    );
}
