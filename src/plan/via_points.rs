//! Via-points: where the path passes on its way, in order. Each is resolved to the
//! object's state there (grid frame: its bottom `height_m` above the surface point), moved
//! off obstacles within the repair radius as the goal is, and the seed is searched
//! through them: start → via 1 → … → goal. The refinement's E_via then keeps the curve
//! within r_via of each ([`super::refine`]).

use super::astar::{AStar, GoalRegion, SearchResult};
use super::metrics::HAZARD_CLEARANCE_M;
use super::outcome::NoPlan;
pub use super::plan_file::ViaPassage;
use super::seed_search::{nearest_free, nearest_where, seed_search};
use super::weights::Weights;
use crate::math::Vec3;
use crate::plan::CostField;
use crate::scene::Scene;
use crate::world::{Blocker, WorldState};

/// A via-point in the search: the state the curve passes and the region the seed reaches.
#[derive(Clone, Copy, Debug)]
pub(super) struct ViaTarget {
    pub(super) state: Vec3,
    pub(super) region: GoalRegion,
    /// A sketch's guide: the seed skips it when no way leads there (a via-point refuses).
    pub(super) soft: bool,
}

/// The search regions of the via-points at `states`: a via-point whose neighbourhood is
/// blocked moves to the nearest free state within `repair_m` (with a note naming what
/// overlaps the object there), or the plan is refused naming it.
pub(super) fn via_targets(
    scene: &Scene,
    world: &WorldState,
    field: &CostField,
    weights: &Weights,
    states: &[Vec3],
    repair_m: f32,
    notes: &mut Vec<String>,
) -> Result<Vec<ViaTarget>, NoPlan> {
    let grid = &world.grid;
    let cell = grid.cell_m;
    let repair_cells = ((repair_m / cell).ceil() as i64).max(1);
    let radius = weights.via_radius.max(0.866 * cell);
    let hi = grid.origin
        + Vec3::new(
            grid.dims[0] as f32,
            grid.dims[1] as f32,
            grid.dims[2] as f32,
        ) * cell;
    let mut targets = Vec::with_capacity(states.len());
    for (index, &given) in states.iter().enumerate() {
        if (0..3).any(|a| !(given[a] >= grid.origin[a] && given[a] <= hi[a])) {
            return Err(NoPlan::ViaOutside { index });
        }
        let (state, region_radius) = if grid
            .voxels_within(&given, radius)
            .any(|i| !world.occupied[i])
        {
            (given, radius)
        } else {
            let blockers = world.blockers_at(scene, &given);
            let Some(v) = nearest_free(world, &given, repair_cells) else {
                return Err(NoPlan::ViaInObstacle {
                    index,
                    radius_m: repair_m,
                    blockers: Blocker::describe(&blockers),
                    grid_only: blockers.is_empty(),
                });
            };
            let c = grid.center_in_grid(grid.coords(v));
            let moved = (c - given).norm() * 100.0;
            notes.push(if blockers.is_empty() {
                format!(
                    "via-point {} moved {moved:.1} cm to the nearest free state",
                    index + 1
                )
            } else {
                format!(
                    "via-point {} moved {moved:.1} cm to the nearest free state: {} overlap \
                     the object there",
                    index + 1,
                    Blocker::describe(&blockers)
                )
            });
            (c, 0.5 * cell)
        };
        // A via-point where the object would touch a hazard (an open laptop) is moved
        // off it within the same radius, or refused: the person asked to pass there,
        // not to pass through the hazard.
        let at = grid.cell_of(&state).map(|[i, j, k]| grid.index(i, j, k));
        if let Some(at) = at
            && world.d_haz[at] < HAZARD_CLEARANCE_M
        {
            let clear = |i: usize| world.d_haz[i] >= HAZARD_CLEARANCE_M;
            let Some(v) = nearest_where(world, &state, repair_cells, clear) else {
                return Err(NoPlan::ViaInHazard {
                    index,
                    radius_m: repair_m,
                    clearance_m: world.d_haz[at].max(0.0),
                    risk: world.risk[at],
                });
            };
            let c = grid.center_in_grid(grid.coords(v));
            notes.push(format!(
                "via-point {} moved {:.1} cm out of a hazard's reach (risk {:.2}): the object \
                 would have passed {:.1} cm from it there",
                index + 1,
                (c - state).norm() * 100.0,
                world.risk[at],
                world.d_haz[at].max(0.0) * 100.0
            ));
            targets.push(ViaTarget {
                state: c,
                region: GoalRegion::via(grid, field, c, 0.5 * cell),
                soft: false,
            });
            continue;
        }
        targets.push(ViaTarget {
            state,
            region: GoalRegion::via(grid, field, state, region_radius),
            soft: false,
        });
    }
    Ok(targets)
}

/// The seed search from `start` through each via-point's region in order, then to
/// `goal`: one [`seed_search`] per leg, the legs joined. A via-point no leg reaches
/// refuses the plan (a soft one is skipped); the last leg may end short of the goal (the
/// closest plan).
#[allow(clippy::too_many_arguments)]
pub(super) fn seed_through(
    astar: &mut AStar,
    helper: &mut AStar,
    world: &WorldState,
    field: &CostField,
    start: usize,
    vias: &[ViaTarget],
    goal: GoalRegion,
    epsilon: f32,
) -> Result<SearchResult, NoPlan> {
    let grid = &world.grid;
    if vias.is_empty() {
        return Ok(seed_search(
            astar, helper, grid, field, start, goal, epsilon,
        ));
    }
    let mut joined = SearchResult {
        path: vec![start],
        cost: 0.0,
        expansions: 0,
        reached: false,
    };
    let mut from = start;
    let legs = vias
        .iter()
        .map(|v| (v.region, v.soft))
        .chain(std::iter::once((goal, false)));
    let mut hard = 0;
    for (index, (region, soft)) in legs.enumerate() {
        let leg = seed_search(astar, helper, grid, field, from, region, epsilon);
        joined.expansions += leg.expansions;
        let last_leg = index == vias.len();
        if !leg.reached && !last_leg {
            if soft {
                continue;
            }
            return Err(NoPlan::ViaUnreachable { index: hard });
        }
        hard += usize::from(!soft && !last_leg);
        joined.cost += leg.cost;
        joined.reached = leg.reached;
        let skip = usize::from(leg.path.first() == Some(&from));
        joined.path.extend(leg.path.into_iter().skip(skip));
        from = joined.path.last().copied().unwrap_or(start);
    }
    Ok(joined)
}

/// Distance from each via-point `state` to the polyline `curve` (grid frame).
pub fn via_distances(curve: &[Vec3], states: &[Vec3]) -> Vec<f32> {
    states
        .iter()
        .map(|v| {
            curve
                .windows(2)
                .map(|s| {
                    let d = s[1] - s[0];
                    let t = if d.norm_squared() > 1e-12 {
                        ((v - s[0]).dot(&d) / d.norm_squared()).clamp(0.0, 1.0)
                    } else {
                        0.0
                    };
                    (s[0] + d * t - v).norm()
                })
                .fold(
                    curve.first().map_or(f32::INFINITY, |p| (p - v).norm()),
                    f32::min,
                )
        })
        .collect()
}
