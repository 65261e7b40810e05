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
/// The band under the nearest level above whose points give its height, metres.
const LEVEL_BAND_M: f32 = 0.01;
/// The height bins in which the support's levels are told from the sides of things,
/// metres, and the share of the fullest bin's points that makes a bin part of a level.
const LEVEL_BIN_M: f32 = 0.002;
const LEVEL_SHARE: f32 = 0.25;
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
        rest.z = support_level(&mut heights) - min.z;
    }
    let tolerance = world.config.contact_tolerance_m;
    let steps = (MAX_RAISE_M / RAISE_STEP_M).round() as usize;
    let at = |k: usize| rest + Vec3::new(0.0, 0.0, k as f32 * RAISE_STEP_M);
    let depth = |k: usize| {
        let p = at(k);
        world.grid.cell_of(&p).map(|_| body.check(world, &p).0)
    };
    first_free_raise(steps, tolerance, depth).map(at)
}

/// How much more than the raise a measured overlap may drop by, metres: the overlap is
/// a distance to a face plane ([`crate::plan::metrics::Body::check`]), exact but for
/// rounding (`tests/resting.rs`). What [`first_free_raise`] leaves unskipped.
const DEPTH_ERROR_M: f32 = 1e-5;

/// The first raise k in `0..=steps` (of [`RAISE_STEP_M`]) whose overlap `depth(k)` is at
/// most `tolerance` (`None`: off the grid, not free). Raised by δ, no point's depth in the
/// body drops by more than δ (and the measured one by at most [`DEPTH_ERROR_M`] more), so
/// the raises less than `depth − tolerance − DEPTH_ERROR_M` above an overlapping one
/// overlap too and are not checked: a goal on a wall costs one or two body checks instead
/// of 31 (40–100 ms on the bundled shelf's wall goals).
fn first_free_raise(
    steps: usize,
    tolerance: f32,
    mut depth: impl FnMut(usize) -> Option<f32>,
) -> Option<usize> {
    let mut k = 0;
    while k <= steps {
        match depth(k) {
            Some(d) if d <= tolerance => return Some(k),
            Some(d) => {
                let ruled_out = (d - tolerance - DEPTH_ERROR_M) / RAISE_STEP_M;
                k += (ruled_out.floor().max(0.0) as usize).max(1);
            }
            None => k += 1,
        }
    }
    None
}

/// The height of the highest level among `heights` (of the points under a footprint):
/// what the object stands on is a surface, many points in a band as thin as its noise,
/// where the side of a thing in the footprint's box (beside the body, within its bounds)
/// holds a few points per millimetre at every height. A bin of [`LEVEL_BIN_M`] with
/// [`LEVEL_SHARE`] of the fullest bin's points is part of a level; the level's height is
/// the median of the points in the highest such bin and the level bins run down from it.
///
/// A fixed share of the points (the 90th percentile, taken for the top before) climbs
/// with such a side: on a Kinect frame (mOSD learn20) a box's side filled the footprint's
/// box above the table, the top was taken 1.6 cm over the table, and each time the pose
/// was asked for again from there it came out 9 mm higher.
fn support_level(heights: &mut [f32]) -> f32 {
    let lo = heights.iter().copied().fold(f32::INFINITY, f32::min);
    let bin = |z: f32| ((z - lo) / LEVEL_BIN_M) as usize;
    let mut counts = vec![0usize; heights.iter().map(|&z| bin(z)).max().unwrap_or(0) + 1];
    for &z in heights.iter() {
        counts[bin(z)] += 1;
    }
    let fullest = counts.iter().copied().max().unwrap_or(0);
    let dense = |b: usize| counts[b] as f32 >= LEVEL_SHARE * fullest as f32;
    let Some(top) = (0..counts.len()).rev().find(|&b| dense(b)) else {
        return quantile_in_place(heights, 0.5);
    };
    let bottom = (0..=top)
        .rev()
        .take_while(|&b| dense(b))
        .last()
        .unwrap_or(top);
    let mut level: Vec<f32> = heights
        .iter()
        .copied()
        .filter(|&z| (bottom..=top).contains(&bin(z)))
        .collect();
    quantile_in_place(&mut level, 0.5)
}

/// The curve's end continued to `rest`, the resting pose over `goal` ([`resting_pose`]
/// of the goal as given: asked again from the pose itself, a level the footprint's box
/// only reaches from there could lift it): over the goal at the end's height (at least
/// [`APPROACH_M`] over the rest; where that step is free), then straight down to rest.
/// The curve as it is when no resting pose is free or the way to it is not.
pub fn settle(
    world: &WorldState,
    body: &Body,
    curve: &[Vec3],
    goal: &Vec3,
    rest: Option<Vec3>,
) -> Vec<Vec3> {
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
    let (above, rest) = match rest {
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

#[cfg(test)]
mod tests {
    use super::*;

    /// Over overlaps that fall by at most the raise (a wall, a slope, a ledge higher up,
    /// off-grid raises), the skipping search finds the raise the millimetre scan finds.
    #[test]
    fn skipped_raises_are_never_free_ones() {
        let tolerance = 0.01;
        let mut seed = 0x2545_f491_4f6c_dd1du64;
        let mut next = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f32 / (1u64 << 53) as f32
        };
        for _ in 0..2000 {
            // Depth falls by at most the raise: a wall's slope up to 1, flat stretches,
            // a ledge that adds depth above, and a few raises off the grid.
            let (wall, slope) = (0.06 * next(), next());
            let (ledge_at, ledge) = ((40.0 * next()) as usize, 0.03 * next());
            let off: Vec<usize> = (0..3).map(|_| (35.0 * next()) as usize).collect();
            let depth = |k: usize| {
                let z = k as f32 * RAISE_STEP_M;
                let d = (wall - slope * z).max(0.0) + if k >= ledge_at { ledge } else { 0.0 };
                (!off.contains(&k)).then_some(d)
            };
            let scan = (0..=30).find(|&k| depth(k).is_some_and(|d| d <= tolerance));
            assert_eq!(first_free_raise(30, tolerance, depth), scan);
        }
    }

    /// A table under the footprint (4 000 points within ±2 mm of 0) and the side of a box
    /// in the footprint's box (a point every 0.02 mm of height above it, up to `side_m`:
    /// as on learn20, a sixth of the points within 3 cm over the table).
    fn table_and_side(side_m: f32) -> Vec<f32> {
        let table = (0..4000).map(|i| ((i * 37) % 41) as f32 / 40.0 * 0.004 - 0.002);
        let side = (0..(side_m / 0.00002) as usize).map(|i| 0.003 + i as f32 * 0.00002);
        table.chain(side).collect()
    }

    #[test]
    fn the_support_level_is_the_table_however_high_a_side_beside_it_reaches() {
        for side_m in [0.0, 0.02, 0.03, 0.05, 0.08] {
            let level = support_level(&mut table_and_side(side_m));
            assert!(level.abs() <= 0.001, "side {side_m} m: level {level}");
        }
    }

    #[test]
    fn the_support_level_is_the_highest_surface_under_the_footprint() {
        // A book 15 mm thick under part of the footprint: the object rests on it (the
        // pose is then raised until it overlaps nothing).
        let mut heights = table_and_side(0.0);
        heights.extend((0..2500).map(|i| 0.015 + ((i * 13) % 17) as f32 / 16.0 * 0.002 - 0.001));
        let level = support_level(&mut heights);
        assert!((level - 0.015).abs() <= 0.001, "level {level}");
    }
}
