//! The seed search against Dijkstra, its bounds and budgets.

use super::*;
use crate::math::Mat3;
use crate::plan::Climb;
use crate::plan::cube_minima::{CoarsePenalties, CubeMinima};

/// xorshift in [0, 1).
fn next(s: &mut u64) -> f32 {
    *s ^= *s << 13;
    *s ^= *s >> 7;
    *s ^= *s << 17;
    (*s >> 40) as f32 / (1u64 << 24) as f32
}

/// A random world: blocked voxels, metric, climb and goal term all switched on; or,
/// one case in three, a uniform free one with a one-voxel goal on a coarse node,
/// where the coarse bound is tightest (a move away from the goal node changes the
/// interpolated distance by β × its cost there, the worst case).
/// A third of the others has a wall of 10⁵ × the usual penalty (the coarse search's
/// buckets then widen). The field reads its coarse rates from its voxels; the
/// penalties returned beside it give the same field's rates from λ-free minima.
fn random_case(s: &mut u64) -> (Grid, CostField, GoalRegion, usize, CoarsePenalties) {
    let uniform = next(s) < 0.34;
    let spiky = !uniform && next(s) < 0.34;
    let dims = [
        1 + (next(s) * 12.0) as usize,
        1 + (next(s) * 11.0) as usize,
        1 + (next(s) * 9.0) as usize,
    ];
    let grid = Grid {
        dims,
        cell_m: 0.1,
        origin: Vec3::new(-0.3, 0.2, 0.05),
        grid_from_scene: Mat3::identity(),
    };
    let n = grid.len();
    let density = if uniform { 0.0 } else { 0.35 * next(s) };
    let occupied: Vec<bool> = (0..n).map(|_| next(s) < density).collect();
    let start = (0..n).find(|&v| !occupied[v]).unwrap_or(0);
    let base = grid.center_in_grid(grid.coords(start)).z;
    let (eff, up) = if uniform {
        (0.0, 0.0)
    } else {
        (20.0 * next(s), 50.0 * next(s))
    };
    let mut phi = vec![0f32; n];
    let mut lifts = vec![0f32; n];
    let cells = (0..n)
        .map(|v| {
            let lift = (grid.center_in_grid(grid.coords(v)).z - base).max(0.0);
            lifts[v] = lift;
            let x = grid.coords(v)[0];
            let spike = if spiky && (2..6).contains(&x) {
                1e5
            } else {
                1.0
            };
            phi[v] = if uniform {
                3.0
            } else {
                spike * 6.0 * next(s) * next(s)
            };
            let pen = phi[v] + eff * lift * lift;
            [1.0 + pen, up * lift * lift, pen, 0.0]
        })
        .collect();
    let mut goal_voxel = (next(s) * n as f32) as usize % n;
    if uniform {
        let c = grid.coords(goal_voxel).map(|c| c & !1);
        goal_voxel = grid.index(c[0], c[1], c[2]);
    }
    let mut field = CostField {
        cells,
        goal_weight: if uniform { 0.0 } else { 4.0 * next(s) },
        goal: grid.center_in_grid(grid.coords(goal_voxel)),
        goal_radius: 0.05 * next(s),
        climb: Climb {
            base,
            potential_weight: eff,
            metric_weight: eff + up,
        },
        coarse_penalties: None,
    };
    let mut occupied = occupied;
    occupied[start] = false;
    occupied[goal_voxel] = false;
    field.block(&occupied);
    let zeros = vec![0f32; n];
    let penalties = CoarsePenalties {
        minima: Arc::new(CubeMinima::penalties(
            &grid,
            &occupied,
            [&phi, &zeros],
            &lifts,
        )),
        safe_weight: 1.0,
        eff_weight: eff,
        manifold: true,
    };
    let region = GoalRegion::goal(
        field.goal,
        grid.cell_m * if uniform { 0.3 } else { 0.5 + 1.5 * next(s) },
    );
    (grid, field, region, start, penalties)
}

/// The heuristics with the coarse bound, toward the goal and toward the start, never
/// drop along a move by more than the move costs (consistency, so A* stays optimal
/// and weighted A* within ε), are 0 on their targets, and the coarse bound raises
/// them somewhere (it is not a bound of 0).
#[test]
fn coarse_bound_keeps_the_heuristic_consistent() {
    let mut s = 0x5EED_C0A5_u64;
    let never = AtomicBool::new(false);
    let moves = MoveTable::new();
    let mut raised = 0;
    for case in 0..120 {
        let (grid, mut field, goal, start, penalties) = random_case(&mut s);
        // Every other case: the rates from the λ-free minima.
        if case % 2 == 1 {
            field.coarse_penalties = Some(penalties);
        }
        let mut bounds = [CoarseBound::default(), CoarseBound::default()];
        let [toward_goal, toward_start] = &mut bounds;
        let targets = goal_voxels(&grid, &field, &goal);
        assert!(toward_goal.compute(&grid, &field, targets, start, &never));
        toward_start.clone_field(toward_goal);
        assert!(toward_start.set_targets(&grid, [start], goal_centre_voxel(&grid, &goal), &never));
        let start_q = grid.center_in_grid(grid.coords(start));
        let heuristics = [
            Heuristic::toward_goal(&grid, &field, &goal, 1.0, Some(toward_goal)),
            Heuristic::toward_start(&grid, &field, start_q, 1.0, Some(toward_start)),
        ];
        let analytic = Heuristic::toward_goal(&grid, &field, &goal, 1.0, None);
        let graph = Graph::new(&grid, &field);
        for v in (0..grid.len()).filter(|&v| !field.cells[v][BLOCKED].is_nan()) {
            let c = grid.coords(v);
            let q = grid.center_in_grid(c);
            let cost = graph.move_costs(&moves, v, c, q);
            for h in &heuristics {
                let hv = h.at(q, c);
                for l in (0..SLOTS).filter(|&l| l != CENTRE && !cost[l].is_nan()) {
                    let n = graph.neighbour(v, l);
                    let cn = grid.coords(n);
                    let hn = h.at(grid.center_in_grid(cn), cn);
                    assert!(
                        hv.is_infinite() && hn.is_infinite()
                            || hv <= cost[l] + hn + 1e-4 * (1.0 + hv),
                        "h {hv} > c {} + h {hn}",
                        cost[l]
                    );
                }
            }
            if heuristics[0].at(q, c) > 1.01 * analytic.at(q, c) + 1e-3 {
                raised += 1;
            }
        }
        for v in goal_voxels(&grid, &field, &goal) {
            assert_eq!(toward_goal.at(grid.coords(v)), 0.0);
        }
        assert_eq!(toward_start.at(grid.coords(start)), 0.0);
    }
    assert!(raised > 1000, "the coarse bound raised {raised} voxels");
}
