//! A route sketched on the image: lifted into the world (each stroke pixel's surface,
//! the object's bottom `height_m` above it), judged point by point (free of obstacles
//! and at least [`HAZARD_CLEARANCE_M`] from hazards, in C-space), and followed by the
//! seed through its safe stretches: its safe points are soft via-points, the seed passes
//! near those it can reach and skips the rest; the refinement's anchor keeps the curve
//! on that seed. Where the sketch is unsafe the plan departs from it.

use super::astar::GoalRegion;
use super::metrics::HAZARD_CLEARANCE_M;
pub use super::plan_file::RouteReport;
use super::via_points::{ViaTarget, via_distances};
use crate::math::Vec3;
use crate::plan::CostField;
use crate::scene::{Goal, RouteSketch, Scene};
use crate::world::{WorldState, goal_surface_point, state_above};

/// λ_anchor of the refinement of a seed that follows a sketch (at least; a larger
/// annotated λ_anchor stays).
pub const ANCHOR: f32 = 400.0;

/// Lifted points per metre of sketch at most (the sketch is resampled by arc length).
const SAMPLE_SPACING_M: f32 = 0.01;
/// The most soft via-points a sketch makes for the seed.
const MAX_GUIDES: usize = 16;

/// The sketch lifted into the world, grid frame: each pixel's surface point (the nearest
/// valid pixel within a few) with the object's centroid `height_m` above its bottom
/// there; pixels with no surface are left out. Resampled every centimetre.
pub fn lift(scene: &Scene, world: &WorldState, sketch: &RouteSketch) -> Vec<Vec3> {
    let raw: Vec<Vec3> = sketch
        .points
        .iter()
        .filter_map(|&[u, v]| {
            let goal = Goal {
                pixel: Some([u.round() as u32, v.round() as u32]),
                point: None,
            };
            let surface = goal_surface_point(scene, &goal, 0).ok()?;
            Some(state_above(
                &surface,
                sketch.height_m,
                &world.grid.grid_from_scene,
                world.body_min_in_grid.z,
            ))
        })
        .collect();
    if raw.len() < 2 {
        return raw;
    }
    let length: f32 = raw.windows(2).map(|w| (w[1] - w[0]).norm()).sum();
    let n = ((length / SAMPLE_SPACING_M).ceil() as usize + 1).clamp(2, 2000);
    super::refine::resample_polyline(&raw, n)
}

/// Whether each point (grid frame) is safe for the object: in free C-space and at least
/// [`HAZARD_CLEARANCE_M`] from every hazard.
pub fn safety(world: &WorldState, points: &[Vec3]) -> Vec<bool> {
    let grid = &world.grid;
    points
        .iter()
        .map(|p| {
            let c = grid.cell_clamped(p);
            let i = grid.index(c[0], c[1], c[2]);
            world.is_free(p) && world.d_haz[i] >= HAZARD_CLEARANCE_M
        })
        .collect()
}

/// The legs of a seed that follows a lifted sketch: up to [`MAX_GUIDES`] of its safe
/// points (soft via-points, spread along it, away from the start and the goal) with the
/// hard via-points `vias` put in among them where the sketch passes nearest to each.
pub(super) fn legs(
    world: &WorldState,
    field: &CostField,
    lifted: &[Vec3],
    safe: &[bool],
    goal: Vec3,
    vias: &[ViaTarget],
) -> Vec<ViaTarget> {
    let grid = &world.grid;
    let keep_off = 3.0 * grid.cell_m;
    let start = world.start_in_grid;
    let candidates: Vec<(usize, Vec3)> = lifted
        .iter()
        .enumerate()
        .filter(|&(i, p)| safe[i] && (p - start).norm() > keep_off && (p - goal).norm() > keep_off)
        .map(|(i, p)| (i, *p))
        .collect();
    let n = candidates.len().min(MAX_GUIDES);
    let mut legs: Vec<(usize, ViaTarget)> = (0..n)
        .map(|k| {
            let (i, p) = candidates[(k * candidates.len() + candidates.len() / 2) / n.max(1)];
            let target = ViaTarget {
                state: p,
                region: GoalRegion::via(grid, field, p, 1.5 * grid.cell_m),
                soft: true,
            };
            (i, target)
        })
        .collect();
    for v in vias {
        let nearest = (0..lifted.len())
            .min_by(|&a, &b| {
                let da = (lifted[a] - v.state).norm();
                let db = (lifted[b] - v.state).norm();
                da.total_cmp(&db)
            })
            .unwrap_or(0);
        // Hard via-points keep their own order: never before an earlier one.
        let at = legs
            .iter()
            .rposition(|(_, t)| !t.soft)
            .map_or(0, |last_hard| last_hard + 1);
        let pos = legs[at..]
            .iter()
            .position(|(i, _)| *i > nearest)
            .map_or(legs.len(), |p| p + at);
        legs.insert(pos, (nearest, *v));
    }
    legs.into_iter().map(|(_, t)| t).collect()
}

/// The report of a plan's `curve` (grid frame) against its lifted sketch.
pub fn report(world: &WorldState, lifted: &[Vec3], safe: &[bool], curve: &[Vec3]) -> RouteReport {
    let d = via_distances(curve, lifted);
    let mean = |it: &mut dyn Iterator<Item = f32>| {
        let (sum, n) = it.fold((0.0, 0usize), |(s, n), x| (s + x, n + 1));
        if n == 0 { 0.0 } else { sum / n as f32 }
    };
    RouteReport {
        lifted: lifted
            .iter()
            .map(|p| {
                let s = world.grid.to_scene(p);
                [s.x, s.y, s.z]
            })
            .collect(),
        safe: safe.to_vec(),
        mean_distance_safe_m: mean(&mut d.iter().zip(safe).filter(|p| *p.1).map(|p| *p.0)),
        mean_distance_m: mean(&mut d.iter().copied()),
    }
}
