//! The seed and its refinement, as the planner runs them (§4.4): the search's ends moved
//! off obstacles within the repair radius, the A* seed search with its helper thread and
//! budgets, and the refinement of the seed polyline into the curve γ*.

use std::sync::atomic::Ordering;

use super::astar::{AStar, Budget, GoalRegion, SearchResult};
use super::outcome::NoPlan;
use super::refine::{self, Problem, RefineSettings};
use super::weights::Weights;
use crate::math::Vec3;
use crate::parallel::side_by_side;
use crate::plan::CostField;
use crate::scene::Scene;
use crate::world::grid::Grid;
use crate::world::{Blocker, WorldState};

/// The start voxel and the goal region of the search, each moved off obstacles within
/// `repair_m` if needed (with a note naming what overlapped the object there).
pub(super) fn search_ends(
    scene: &Scene,
    world: &WorldState,
    weights: &Weights,
    goal: Vec3,
    repair_m: f32,
    notes: &mut Vec<String>,
) -> Result<(usize, GoalRegion), NoPlan> {
    let grid = &world.grid;
    let cell = grid.cell_m;
    let repair_cells = ((repair_m / cell).ceil() as i64).max(1);
    // Points overlapping the body are looked up only where the voxel is blocked (not on
    // every re-plan); blocked only by the grid's one-voxel conservatism, the start moves
    // silently, blocked by points, the note says which.
    let start_cell = grid.cell_clamped(&world.start_in_grid);
    let start_blockers = if world.occupied[grid.index(start_cell[0], start_cell[1], start_cell[2])]
    {
        world.blockers_at(scene, &world.start_in_grid)
    } else {
        Vec::new()
    };
    let Some(start_voxel) = nearest_free(world, &world.start_in_grid, repair_cells) else {
        return Err(NoPlan::StartInObstacle {
            radius_m: repair_m,
            blockers: Blocker::describe(&start_blockers),
            grid_only: start_blockers.is_empty(),
        });
    };
    if !start_blockers.is_empty() {
        let c = grid.center_in_grid(grid.coords(start_voxel));
        notes.push(format!(
            "start moved {:.1} cm to the nearest free state: {} overlap the object at rest",
            (c - world.start_in_grid).norm() * 100.0,
            Blocker::describe(&start_blockers)
        ));
    }
    let goal_radius = weights.goal_radius.max(0.866 * cell);
    if grid
        .voxels_within(&goal, goal_radius)
        .any(|i| !world.occupied[i])
    {
        let region = GoalRegion::goal(goal, goal_radius);
        return Ok((start_voxel, region));
    }
    let blockers = world.blockers_at(scene, &goal);
    let Some(v) = nearest_free(world, &goal, repair_cells) else {
        return Err(NoPlan::GoalInObstacle {
            radius_m: repair_m,
            blockers: Blocker::describe(&blockers),
            grid_only: blockers.is_empty(),
        });
    };
    let c = grid.center_in_grid(grid.coords(v));
    let moved = (c - goal).norm() * 100.0;
    notes.push(if blockers.is_empty() {
        format!("goal region moved {moved:.1} cm to the nearest free state")
    } else {
        format!(
            "goal region moved {moved:.1} cm to the nearest free state: {} overlap the object there",
            Blocker::describe(&blockers)
        )
    });
    let region = GoalRegion::goal(c, 0.5 * cell);
    Ok((start_voxel, region))
}

/// How many expansions each weighted direction may spend before handing over.
const DIRECTIONAL_EXPANSION_CAP: usize = 60_000;

/// The first weighted search: the analytic heuristic alone, for 3 k expansions. At 96³
/// it spends them (~1.1 ms) about when the coarse bound beside it is computed, so a
/// larger cap only makes the seeds that need the coarse bound wait for it (re-plans over
/// 11 scenes, geometric means: 8 k 3.65 → 4 k 3.16 ms; with the coarse bound's reach
/// at 1.2, 4 k 3.10 → 3 k 2.71 ms).
const ANALYTIC_BUDGET: Budget = Budget {
    expansions: 3_000,
    coarse_bound: false,
};

/// The weighted searches with the coarse bound, one direction each.
const COARSE_BUDGET: Budget = Budget {
    expansions: DIRECTIONAL_EXPANSION_CAP,
    coarse_bound: true,
};

/// The seed search. ε > 1: weighted A*, cost ≤ ε × optimal (much faster, same refined
/// paths on the benchmark sets); ε = 1: the optimal bidirectional search.
///
/// Two tries at once, on two cores: the straight-line heuristic within
/// [`ANALYTIC_BUDGET`] here, and on `helper`'s thread the coarse cost-to-go added
/// to it (computing it takes ~2–3 ms at 96³; it follows the detours the straight line
/// misses and needs a tenth of the expansions there). The first try's result is taken
/// if it found a path, else the second's — a rule on the first try's expansion count,
/// never on timing, so the seed is the same on any machine (one core: one after the
/// other). The helper is stopped when its result is not needed.
///
/// A goal under an overhang (a shelf board, a table top, a lid: C-space blocked straight
/// above it) is a pocket: searched from outside, the forward search floods the space in
/// front of it (the shelf: 159 k expansions), searched from the goal it walks out (1.3 k).
/// Such goals are searched backwards first. Each coarse-bound direction stops at 60 k
/// expansions and hands over to the other, then to the optimal search.
pub(super) fn seed_search(
    astar: &mut AStar,
    helper: &mut AStar,
    grid: &Grid,
    field: &CostField,
    start: usize,
    region: GoalRegion,
    epsilon: f32,
) -> SearchResult {
    if epsilon <= 1.0 {
        return astar.search_bidirectional(grid, field, start, region);
    }
    let backward_first = covered_from_above(grid, field, &region.center);
    let tries = SeedTries {
        grid,
        field,
        start,
        region,
        epsilon,
    };
    let mut spent = 0;
    let mut found = |r: SearchResult| {
        spent += r.expansions;
        (!r.path.is_empty()).then_some(SearchResult {
            expansions: spent,
            ..r
        })
    };
    let (first, second) = tries.analytic_beside_coarse(astar, helper, backward_first);
    for r in std::iter::once(first).chain(second) {
        if let Some(r) = found(r) {
            return r;
        }
    }
    if let Some(r) = found(tries.run(astar, !backward_first, COARSE_BUDGET)) {
        return r;
    }
    let mut optimal = astar.search_bidirectional(grid, field, start, region);
    optimal.expansions += spent;
    optimal
}

/// The weighted tries of one seed search.
struct SeedTries<'a> {
    grid: &'a Grid,
    field: &'a CostField,
    start: usize,
    region: GoalRegion,
    epsilon: f32,
}

impl SeedTries<'_> {
    /// One weighted search, from the goal region if `backward`.
    fn run(&self, a: &mut AStar, backward: bool, budget: Budget) -> SearchResult {
        let Self {
            grid,
            field,
            start,
            region,
            epsilon,
        } = *self;
        if backward {
            a.search_weighted_reverse(grid, field, start, region, epsilon, budget)
        } else {
            a.search_weighted(grid, field, start, region, epsilon, budget)
        }
    }

    /// The analytic try on `astar` and, unless it finds a path, the coarse-bound try on
    /// `helper`: started at once beside it on another core, and stopped when the
    /// analytic try finds a path.
    fn analytic_beside_coarse(
        &self,
        astar: &mut AStar,
        helper: &mut AStar,
        backward: bool,
    ) -> (SearchResult, Option<SearchResult>) {
        if crate::parallel::cores() < 2 {
            let first = self.run(astar, backward, ANALYTIC_BUDGET);
            let second = first
                .path
                .is_empty()
                .then(|| self.run(helper, backward, COARSE_BUDGET));
            return (first, second);
        }
        let stop = helper.stop_handle();
        stop.store(false, Ordering::Relaxed);
        let (first, second) = side_by_side(
            move || {
                let first = self.run(astar, backward, ANALYTIC_BUDGET);
                if !first.path.is_empty() {
                    stop.store(true, Ordering::Relaxed);
                }
                first
            },
            || self.run(helper, backward, COARSE_BUDGET),
        );
        (first, Some(second))
    }
}

/// Whether some voxel straight above `p` (grid frame, z up) is blocked in C-space.
fn covered_from_above(grid: &Grid, field: &CostField, p: &Vec3) -> bool {
    let c = grid.cell_clamped(p);
    (c[2] + 1..grid.dims[2])
        .any(|k| field.cells[grid.index(c[0], c[1], k)][crate::plan::cost_field::BLOCKED].is_nan())
}

/// Continuous refinement of `seed` (Eq. 8), with more control points when the smoothed
/// seed cuts a corner or misses a via-point (up to 4×).
pub(super) fn refine_seed(
    world: &WorldState,
    field: &CostField,
    weights: &Weights,
    base: &RefineSettings,
    seed: &[Vec3],
    reached: bool,
    vias: &[Vec3],
) -> (refine::Refined, RefineSettings) {
    let (start_contact, end_contact) = refine::contact_zones(seed, reached, world.grid.cell_m);
    let k0 = base.control_points.max(4);
    let ladder: Vec<usize> = [k0, 2 * k0, 4 * k0]
        .into_iter()
        .take_while(|&k| k == k0 || k / 2 < seed.len())
        .collect();
    refine::refine_escalating(&ladder, |k| {
        let initial = refine::resample_polyline(seed, k);
        let problem = Problem {
            world,
            field,
            lambda_dyn: weights.lambda_dyn,
            lambda_anchor: weights.lambda_anchor,
            anchor: initial.clone(),
            end_in_goal: reached,
            start_contact_m: start_contact,
            end_contact_m: end_contact,
            vias: vias.to_vec(),
            via_radius: weights.via_radius,
        };
        let settings = RefineSettings {
            control_points: k,
            samples: base.samples.max(4 * k),
            ..*base
        };
        (problem, initial, settings)
    })
}

/// The seed polyline in the grid frame: the start, the searched voxel centres, and the
/// goal when reached (repeated points dropped; at least two points).
pub(super) fn seed_polyline(world: &WorldState, found: &SearchResult, goal: Vec3) -> Vec<Vec3> {
    let grid = &world.grid;
    let mut seed: Vec<Vec3> = vec![world.start_in_grid];
    seed.extend(
        found
            .path
            .iter()
            .map(|&v| grid.center_in_grid(grid.coords(v))),
    );
    if found.reached {
        seed.push(goal);
    }
    seed.dedup_by(|a, b| (*a - *b).norm() < 1e-6);
    if seed.len() < 2 {
        seed.push(world.start_in_grid);
    }
    seed
}

/// The free voxel nearest to `p` (grid frame) within `radius` cells.
pub(super) fn nearest_free(world: &WorldState, p: &Vec3, radius: i64) -> Option<usize> {
    nearest_where(world, p, radius, |_| true)
}

/// [`nearest_free`] among the free voxels that also pass `ok`.
pub(super) fn nearest_where(
    world: &WorldState,
    p: &Vec3,
    radius: i64,
    ok: impl Fn(usize) -> bool,
) -> Option<usize> {
    let grid = &world.grid;
    let c = grid.cell_clamped(p);
    let mut best: Option<(f32, usize)> = None;
    for dk in -radius..=radius {
        for dj in -radius..=radius {
            for di in -radius..=radius {
                let (i, j, k) = (c[0] as i64 + di, c[1] as i64 + dj, c[2] as i64 + dk);
                if i < 0
                    || j < 0
                    || k < 0
                    || i >= grid.dims[0] as i64
                    || j >= grid.dims[1] as i64
                    || k >= grid.dims[2] as i64
                {
                    continue;
                }
                let idx = grid.index(i as usize, j as usize, k as usize);
                if world.occupied[idx] || !ok(idx) {
                    continue;
                }
                let d = (grid.center_in_grid([i as usize, j as usize, k as usize]) - p).norm();
                if best.is_none_or(|(bd, bi)| d < bd || (d == bd && idx < bi)) {
                    best = Some((d, idx));
                }
            }
        }
    }
    best.map(|(_, i)| i)
}
