//! The end of a motion: the object set down on its support. The seed search and the
//! refinement end anywhere inside the goal region (within `goal_radius` of the goal
//! state), which on a table is its top: the object would hover a goal radius above
//! where it is put down. The plan's curve is continued to the resting pose instead,
//! over the goal and down along up, so the last frames put the object on its support.
//!
//! The resting height comes from the support's points under the body's footprint (the
//! plane the object stands on), not from the one surface point clicked: a noisy point or
//! an object whose bottom the image cuts off would leave it hovering or sinking.

use super::metrics::Body;
use crate::math::{Vec3, quantile_in_place};
use crate::world::WorldState;

/// How far below the body's expected bottom support points are looked for, metres.
const BELOW_M: f32 = 0.05;
/// How far above the expected bottom a point still counts as the support (noise, a
/// slightly wrong surface point), metres. Not more: the tops of things beside the goal
/// (the blocks around a compartment a box is turned into) would be taken for it.
const ABOVE_M: f32 = 0.03;
/// How far above the expected bottom the nearest level is looked for where nothing lies
/// within [`ABOVE_M`] of it, metres.
const FAR_ABOVE_M: f32 = 0.08;
/// The band under the support's highest level whose points give its height, metres.
const LEVEL_BAND_M: f32 = 0.01;
/// The step by which a resting pose that overlaps the scene is raised, and the most it
/// is raised, metres.
const RAISE_STEP_M: f32 = 0.001;
const MAX_RAISE_M: f32 = 0.03;
/// The spacing of the body checks along the way to rest (a quarter of the default
/// contact tolerance), metres.
const SWEEP_STEP_M: f32 = 0.0025;
/// The height over the resting pose from which the object comes straight down, metres.
const APPROACH_M: f32 = 0.01;

/// Where the object comes to rest over `goal` (grid frame, z up): the goal's x and y,
/// its centroid at the height where its bottom meets the support's points under its
/// footprint, raised (1 mm at a time, up to 3 cm) until it overlaps the scene no deeper
/// than the contact tolerance. `None` when no pose within that reach is free.
pub fn resting_pose(world: &WorldState, body: &Body, goal: &Vec3) -> Option<Vec3> {
    let (min, max) = (world.body_min_in_grid, world.body_max_in_grid);
    let bottom = goal.z + min.z;
    let lo = Vec3::new(goal.x + min.x, goal.y + min.y, bottom - BELOW_M);
    let hi = Vec3::new(goal.x + max.x, goal.y + max.y, bottom + ABOVE_M);
    let heights_in = |lo: &Vec3, hi: &Vec3| -> Vec<f32> {
        world
            .obstacle_points
            .in_box(lo, hi)
            .map(|(p, _)| p.z)
            .collect()
    };
    let mut heights = heights_in(&lo, &hi);
    if heights.len() < 3 {
        // Nothing near the expected bottom: a goal point under the seen surface (a
        // source video's track end, a depth-scale error) rests on the nearest level above.
        let lo = Vec3::new(lo.x, lo.y, hi.z);
        let hi = Vec3::new(hi.x, hi.y, bottom + FAR_ABOVE_M);
        let mut above = heights_in(&lo, &hi);
        if above.len() >= 3 {
            let nearest = quantile_in_place(&mut above, 0.1);
            heights = above
                .into_iter()
                .filter(|&z| z <= nearest + LEVEL_BAND_M)
                .collect();
        }
    }
    let mut rest = *goal;
    if heights.len() >= 3 {
        // The support's highest level (its top, not a speck above it: the 90th
        // percentile), its height the median of the points within a centimetre under it.
        let top = quantile_in_place(&mut heights, 0.9);
        let mut level: Vec<f32> = heights
            .iter()
            .copied()
            .filter(|&z| z >= top - LEVEL_BAND_M && z <= top)
            .collect();
        rest.z = quantile_in_place(&mut level, 0.5) - min.z;
    }
    let tolerance = world.config.contact_tolerance_m;
    let steps = (MAX_RAISE_M / RAISE_STEP_M).round() as usize;
    (0..=steps)
        .map(|k| rest + Vec3::new(0.0, 0.0, k as f32 * RAISE_STEP_M))
        .find(|p| world.grid.cell_of(p).is_some() && body.check(world, p).0 <= tolerance)
}

/// The curve's end continued to the resting pose over `goal`: over the goal at the
/// end's height (at least [`APPROACH_M`] over the rest; where that step is free), then
/// straight down to rest.
/// The curve as it is when no resting pose is free or the way to it is not.
pub fn settle(world: &WorldState, body: &Body, curve: &[Vec3], goal: &Vec3) -> Vec<Vec3> {
    let Some(&end) = curve.last() else {
        return curve.to_vec();
    };
    let free = |a: &Vec3, b: &Vec3| {
        let n = ((b - a).norm() / SWEEP_STEP_M).ceil().max(1.0) as usize;
        let tolerance = world.config.contact_tolerance_m;
        (0..=n).all(|k| {
            let p = a + (b - a) * (k as f32 / n as f32);
            world.grid.cell_of(&p).is_some() && body.check(world, &p).0 <= tolerance
        })
    };
    let mut out = curve.to_vec();
    // The last centimetre (at least) straight down: the pose over the rest that high.
    let over = |p: &Vec3, rest: &Vec3| Vec3::new(p.x, p.y, end.z.max(rest.z + APPROACH_M));
    let (above, rest) = match resting_pose(world, body, goal) {
        Some(rest) if free(&end, &over(goal, &rest)) => (over(goal, &rest), rest),
        // Sideways is blocked, or nothing is free over the goal: down where the curve
        // ends.
        _ => match resting_pose(world, body, &Vec3::new(end.x, end.y, goal.z)) {
            Some(rest) if free(&end, &over(&end, &rest)) => (over(&end, &rest), rest),
            _ => return out,
        },
    };
    if !free(&above, &rest) {
        return out;
    }
    for p in [above, rest] {
        if out.last().is_none_or(|q| (q - p).norm() > 1e-5) {
            out.push(p);
        }
    }
    out
}
