//! The discrete seed (appendix "Discrete seed"): A* on the 26-connected voxel graph with
//! edge cost c_ij = sqrt(Δqᵀ G(q_ij) Δq) + |Δq| V(q_ij).
//!
//! - G and V at the midpoint q_ij are the *trilinear* values there, which for a move
//!   between neighbouring voxel centres is the mean over the 2, 4 or 8 voxels the move
//!   spans; the goal term of V is evaluated analytically at q_ij.
//! - A move is allowed only if every voxel it spans is free (no corner cutting), so the
//!   straight segment between the centres stays in free C-space.
//! - Heuristic h = h_metric + h_goal + h_climb, one lower bound for each part of the cost
//!   (each consistent, so their sum is; the first goal voxel popped is optimal):
//!   - h_metric = max(|q − g| − R, |F(Z) − F(Z_g)|) bounds the sqrt term, with R the
//!     goal region's radius and Z_g its height nearest to Z: G ⪰ I, and on the manifold
//!     moving up or down through the heights Z above the start costs at least
//!     ∫ sqrt(1 + (λ_eff + λ_up) z²) dz =: F;
//!   - h_goal = λ_goal/3 · max(d(q, G(g)) − δ/2, 0)³ bounds the goal term of V (a path
//!     passes every distance level; δ = √3·cell, the longest move, covers the midpoint
//!     rule);
//!   - h_climb = λ_eff/3 · |Z³ − Z_g³| bounds the efficiency term of V.
//!
//!   Z is taken half a cell low (a move rises at most a cell, its midpoint half of it).
//!   Backward (toward the start s, for the bidirectional search) the same parts read
//!   max(|q − s|, |F(Z) − F(Z_s)|), max(Φ(s) − Φ(q), 0) and λ_eff/3 · |Z³ − Z_s³|.
//! - With [`Budget::coarse_bound`] (the default), h = max(that sum, h_coarse): the cost to
//!   go on a grid of half the resolution, which sees the detours around obstacles and
//!   the cost of the space along them ([`super::coarse_bound`], consistent, tested on
//!   every move of random fields). The maximum of two consistent heuristics is one.
//!   Where the straight line misses a detour the weighted seed then expands 0.1–2 k
//!   voxels instead of 30–40 k (bench_7_006 at 96³), the optimal search about half.
//! - Optimal searches: from both ends at once ([`AStar::search_bidirectional`], NBA*) and
//!   forward ([`AStar::search`]), tested against Dijkstra. The planner's default is
//!   weighted A* ([`AStar::search_weighted`], ε = `seed_epsilon` = 2: cost ≤ 2 × optimal,
//!   tested); `seed_epsilon = 1` selects the optimal bidirectional search.
//! - Flat arrays indexed by voxel, reused between searches; no hashing per node. One
//!   expansion evaluates all 26 moves in fixed-size loops over the 3×3×3 neighbourhood
//!   (which the compiler vectorises, sqrt included) before touching the open list.

use std::cmp::Reverse;
use std::collections::BinaryHeap;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use super::coarse_bound::CoarseBound;
pub use super::heuristic::GoalRegion;
use super::heuristic::Heuristic;
use super::neighbourhood::{CENTRE, MoveTable, SLOTS, box_sums, offset};
use crate::math::Vec3;
use crate::plan::CostField;
use crate::plan::cost_field::BLOCKED;
use crate::world::Grid;

/// The open list: a binary heap of entries packing an f-value's bits (non-negative `f32`
/// bits order like the floats) above the voxel index into one `u64`, so a comparison is
/// one integer compare and ties go to the lower index. Measured as fast here as a radix
/// heap over the same keys (`bench --timing`), with less code.
#[derive(Default)]
struct OpenList {
    heap: BinaryHeap<Reverse<u64>>,
}

impl OpenList {
    fn clear(&mut self) {
        self.heap.clear();
    }

    fn len(&self) -> usize {
        self.heap.len()
    }

    #[inline]
    fn push(&mut self, f: f32, voxel: usize) {
        self.heap
            .push(Reverse((u64::from(f.to_bits()) << 32) | voxel as u64));
    }

    /// The entry with the smallest f: (f, voxel).
    #[inline]
    fn pop(&mut self) -> Option<(f32, usize)> {
        let Reverse(e) = self.heap.pop()?;
        Some((
            f32::from_bits((e >> 32) as u32),
            (e & u64::from(u32::MAX)) as usize,
        ))
    }
}

/// Search state of one voxel on one side in 8 bytes, so a neighbour costs one cache
/// miss, not three: the cost from this side's source, and a link holding the stamp
/// (`2·generation` opened in this search, `2·generation + 1` closed, older = unseen) over
/// the neighbourhood slot of the parent (5 bits, [`NO_PARENT`] at a source).
#[derive(Clone, Copy)]
struct Node {
    g: f32,
    link: u32,
}

const NO_PARENT: u32 = 31;
/// Generations fit the link's 27 stamp bits.
const MAX_GENERATION: u32 = (1 << 26) - 2;

const UNSEEN: Node = Node {
    g: f32::INFINITY,
    link: NO_PARENT,
};

impl Node {
    #[inline]
    fn new(g: f32, stamp: u32, parent_slot: u32) -> Node {
        Node {
            g,
            link: (stamp << 5) | parent_slot,
        }
    }

    #[inline]
    fn stamp(self) -> u32 {
        self.link >> 5
    }

    #[inline]
    fn parent_slot(self) -> u32 {
        self.link & 31
    }

    #[inline]
    fn set_stamp(&mut self, stamp: u32) {
        self.link = (stamp << 5) | self.parent_slot();
    }
}

/// What one weighted search may spend, and which heuristic it uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Budget {
    /// Expansions after which it gives up with an empty path.
    pub expansions: usize,
    /// Whether the heuristic adds the coarse cost-to-go ([`CoarseBound`]: ~2–3 ms to
    /// compute at 96³, a tenth of the expansions where obstacles force a detour).
    pub coarse_bound: bool,
}

impl Budget {
    /// No cap, with the coarse bound.
    pub const UNLIMITED: Budget = Budget {
        expansions: usize::MAX,
        coarse_bound: true,
    };
}

/// Reusable search buffers (both directions).
pub struct AStar {
    forward: Vec<Node>,
    backward: Vec<Node>,
    generation: u32,
    heaps: [OpenList; 2],
    moves: MoveTable,
    /// Coarse cost-to-go toward the goal and toward the start ([`CoarseBound`]).
    bounds: [CoarseBound; 2],
    /// Set from another thread, stops a weighted search (and its coarse bound) early,
    /// with an empty path ([`AStar::stop_handle`]).
    stop: Arc<AtomicBool>,
}

impl Default for AStar {
    fn default() -> Self {
        Self::new()
    }
}

/// What a search found.
#[derive(Clone, Debug, PartialEq)]
pub struct SearchResult {
    /// Voxel indices from start to the end voxel.
    pub path: Vec<usize>,
    /// Cost of the path (sum of c_ij).
    pub cost: f32,
    /// Nodes expanded (both directions).
    pub expansions: usize,
    /// Whether the end voxel is a goal voxel (else: the closest reachable voxel).
    pub reached: bool,
}

/// The grid and the field one search runs on (free voxels: [`CostField::search`]).
struct Graph<'a> {
    grid: &'a Grid,
    field: &'a CostField,
    /// Flat-index offset of each neighbourhood slot.
    slot_offset: [i64; SLOTS],
}

impl<'a> Graph<'a> {
    fn new(grid: &'a Grid, field: &'a CostField) -> Self {
        let [nx, ny, _] = grid.dims;
        let strides = [1i64, nx as i64, (nx * ny) as i64];
        let mut slot_offset = [0i64; SLOTS];
        for (l, o) in slot_offset.iter_mut().enumerate() {
            let d = offset(l);
            *o = d[0] as i64 * strides[0] + d[1] as i64 * strides[1] + d[2] as i64 * strides[2];
        }
        Self {
            grid,
            field,
            slot_offset,
        }
    }

    /// Neighbour of `node` in slot `l` (only meaningful where the move cost is a number).
    #[inline]
    fn neighbour(&self, node: usize, l: usize) -> usize {
        (node as i64 + self.slot_offset[l]) as usize
    }

    /// The cost c_ij of the move from `node` (at `c`, centre `qc`) into every slot; NaN
    /// where the move spans a blocked voxel or leaves the grid. Symmetric: c_ij = c_ji.
    #[inline]
    fn move_costs(&self, moves: &MoveTable, node: usize, c: [usize; 3], qc: Vec3) -> [f32; SLOTS] {
        let field = self.field;
        let [nx, ny, nz] = self.grid.dims;
        // The 3×3×3 neighbourhood; NaN = blocked or outside.
        let mut block = [[f32::NAN; 4]; SLOTS];
        let lo = [c[0] == 0, c[1] == 0, c[2] == 0];
        let hi = [c[0] + 1 == nx, c[1] + 1 == ny, c[2] + 1 == nz];
        for z in 0..3 {
            if (z == 0 && lo[2]) || (z == 2 && hi[2]) {
                continue;
            }
            for y in 0..3 {
                if (y == 0 && lo[1]) || (y == 2 && hi[1]) {
                    continue;
                }
                for x in 0..3 {
                    if (x == 0 && lo[0]) || (x == 2 && hi[0]) {
                        continue;
                    }
                    let l = 9 * z + 3 * y + x;
                    block[l] = field.cells[self.neighbour(node, l)];
                }
            }
        }
        let boxes = box_sums(&block);
        let cell = self.grid.cell_m;
        let rg = qc - field.goal;
        let mut cost = [0f32; SLOTS];
        for (l, cost) in cost.iter_mut().enumerate() {
            let (dx, dy, dz) = moves.step(l, cell);
            let len = moves.len[l] * cell;
            let inv = moves.inv_spanned[l];
            // V at the midpoint: the stored potential plus the analytic goal term.
            let (mx, my, mz) = (rg.x + 0.5 * dx, rg.y + 0.5 * dy, rg.z + 0.5 * dz);
            let dm = ((mx * mx + my * my + mz * mz).sqrt() - field.goal_radius).max(0.0);
            // `blocked` is 0, or NaN if the move spans an occupied voxel.
            let [iso, up, pot, blocked] = boxes[l];
            let v_mid = pot * inv + field.goal_weight * dm * dm;
            *cost = (inv * (iso * len * len + up * dz * dz)).sqrt() + len * v_mid + blocked;
        }
        cost
    }
}

/// The free voxels of the goal region.
fn goal_voxels<'g>(
    grid: &'g Grid,
    field: &'g CostField,
    goal: &GoalRegion,
) -> impl Iterator<Item = usize> + 'g {
    grid.voxels_within(&goal.center, goal.radius)
        .filter(|&v| !field.cells[v][BLOCKED].is_nan())
}

/// The voxel holding the goal region's centre (clamped to the grid).
fn goal_centre_voxel(grid: &Grid, goal: &GoalRegion) -> usize {
    let [i, j, k] = grid.cell_clamped(&goal.center);
    grid.index(i, j, k)
}

/// Follows parents from `v` to a source.
fn chain(graph: &Graph, nodes: &[Node], mut v: usize) -> Vec<usize> {
    let mut out = vec![v];
    while nodes[v].parent_slot() != NO_PARENT {
        v = graph.neighbour(v, nodes[v].parent_slot() as usize);
        out.push(v);
    }
    out
}

/// What a [`WeightedSearch`] ended with: the end voxel and whether it is a target
/// (`None`: stopped by the expansion cap).
struct WeightedOutcome {
    end: Option<(usize, bool)>,
    expansions: usize,
}

/// One direction of weighted A* (no re-expansions): the loop both weighted searches share.
struct WeightedSearch<'a> {
    graph: Graph<'a>,
    heuristic: Heuristic<'a>,
    moves: &'a MoveTable,
    open: u32,
    closed: u32,
    cap: usize,
    stop: &'a AtomicBool,
}

impl WeightedSearch<'_> {
    /// Expands from `sources` until `is_target(voxel, centre)`; the open list empties at
    /// the voxel with the smallest `closeness` (not a target); the cap ends it with `None`.
    fn run(
        &self,
        nodes: &mut [Node],
        heap: &mut OpenList,
        sources: impl IntoIterator<Item = usize>,
        is_target: impl Fn(usize, &Vec3) -> bool,
        closeness: impl Fn(&Vec3) -> f32,
    ) -> WeightedOutcome {
        let grid = self.graph.grid;
        let mut first = None;
        for v in sources {
            nodes[v] = Node::new(0.0, self.open, NO_PARENT);
            let c = grid.coords(v);
            heap.push(self.heuristic.at(grid.center_in_grid(c), c), v);
            first.get_or_insert(v);
        }
        let mut expansions = 0usize;
        let mut best_end = (f32::INFINITY, first);
        while let Some((_, node)) = heap.pop() {
            if nodes[node].stamp() == self.closed {
                continue;
            }
            nodes[node].set_stamp(self.closed);
            expansions += 1;
            if expansions > self.cap
                || (expansions.is_multiple_of(256) && self.stop.load(Ordering::Relaxed))
            {
                return WeightedOutcome {
                    end: None,
                    expansions,
                };
            }
            let c = grid.coords(node);
            let qc = grid.center_in_grid(c);
            if is_target(node, &qc) {
                return WeightedOutcome {
                    end: Some((node, true)),
                    expansions,
                };
            }
            let d = closeness(&qc);
            if d < best_end.0 {
                best_end = (d, Some(node));
            }
            let g_node = nodes[node].g;
            let cost = self.graph.move_costs(self.moves, node, c, qc);
            let h = self.heuristic.around(self.moves, grid.cell_m, c, qc);
            for l in (0..SLOTS).filter(|&l| l != CENTRE) {
                if cost[l].is_nan() {
                    continue;
                }
                let next = self.graph.neighbour(node, l);
                let state = nodes[next];
                if state.stamp() == self.closed {
                    continue;
                }
                let g_next = g_node + cost[l];
                if state.stamp() != self.open || g_next < state.g {
                    // The parent is the target's opposite neighbour.
                    nodes[next] = Node::new(g_next, self.open, (SLOTS - 1 - l) as u32);
                    heap.push(g_next + self.heuristic.at_neighbour(h[l], c, l), next);
                }
            }
        }
        WeightedOutcome {
            end: best_end.1.map(|v| (v, false)),
            expansions,
        }
    }
}

impl SearchResult {
    /// A search stopped by the expansion cap: no path.
    fn stopped(expansions: usize) -> Self {
        Self {
            path: Vec::new(),
            cost: f32::INFINITY,
            expansions,
            reached: false,
        }
    }
}

impl AStar {
    /// New buffers.
    pub fn new() -> Self {
        Self {
            forward: Vec::new(),
            backward: Vec::new(),
            generation: 0,
            heaps: [OpenList::default(), OpenList::default()],
            moves: MoveTable::new(),
            bounds: [CoarseBound::default(), CoarseBound::default()],
            stop: Arc::new(AtomicBool::new(false)),
        }
    }

    /// The flag that stops this searcher's weighted searches (checked every 256
    /// expansions and between the coarse bound's steps); the searcher never clears it.
    pub fn stop_handle(&self) -> Arc<AtomicBool> {
        self.stop.clone()
    }

    /// Starts a search: fresh stamps for both directions. Returns (open, closed).
    fn begin(&mut self, n: usize) -> (u32, u32) {
        if self.forward.len() != n || self.generation >= MAX_GENERATION {
            self.forward = vec![UNSEEN; n];
            self.backward = vec![UNSEEN; n];
            self.generation = 0;
        }
        self.generation += 1;
        for heap in &mut self.heaps {
            heap.clear();
        }
        (2 * self.generation, 2 * self.generation + 1)
    }

    /// Searches from `start` to the goal region over free voxels, forward only.
    ///
    /// With `use_heuristic = false` this is plain Dijkstra (used by tests). If the goal is
    /// unreachable the result ends at the reachable voxel nearest to the goal's centre.
    pub fn search(
        &mut self,
        grid: &Grid,
        field: &CostField,
        start: usize,
        goal: GoalRegion,
        use_heuristic: bool,
    ) -> SearchResult {
        let epsilon = if use_heuristic { 1.0 } else { 0.0 };
        self.search_weighted(grid, field, start, goal, epsilon, Budget::UNLIMITED)
    }

    /// Weighted A* (Pohl): the forward search with the heuristic scaled by `epsilon` ≥ 1,
    /// without re-expanding closed voxels. The heuristic is consistent, so the path costs
    /// at most ε × the optimal cost (Likhachev, Gordon & Thrun 2003, ARA*); 0 is
    /// Dijkstra. The planner's default ε = 2 expands ~45 % fewer voxels than the optimal
    /// bidirectional search on the bundled + 24 benchmark scenes at 96³ (seed 3.9 vs
    /// 15.6 ms median) with the same refined paths there (`bench`: violations, energy and
    /// path length within 1 %): refinement removes the suboptimality a seed keeps.
    /// `budget` stops it with an empty path and chooses the heuristic.
    pub fn search_weighted(
        &mut self,
        grid: &Grid,
        field: &CostField,
        start: usize,
        goal: GoalRegion,
        epsilon: f32,
        budget: Budget,
    ) -> SearchResult {
        let (open, closed) = self.begin(grid.len());
        let bound = if budget.coarse_bound && epsilon > 0.0 {
            let b = &mut self.bounds[0];
            let targets = goal_voxels(grid, field, &goal);
            if !b.compute(grid, field, targets, start, &self.stop) {
                return SearchResult::stopped(0);
            }
            Some(&*b)
        } else {
            None
        };
        let heuristic = Heuristic::toward_goal(grid, field, &goal, epsilon.max(0.0), bound);
        let search = WeightedSearch {
            graph: Graph::new(grid, field),
            heuristic,
            moves: &self.moves,
            open,
            closed,
            cap: budget.expansions,
            stop: &self.stop,
        };
        let is_goal = |_: usize, c: &Vec3| (c - goal.center).norm() <= goal.radius;
        let closeness = |c: &Vec3| (c - goal.center).norm();
        let (nodes, heap) = (&mut self.forward[..], &mut self.heaps[0]);
        let out = search.run(nodes, heap, [start], is_goal, closeness);
        let Some((end, reached)) = out.end else {
            return SearchResult::stopped(out.expansions);
        };
        let mut path = chain(&search.graph, nodes, end);
        path.reverse();
        SearchResult {
            path,
            cost: nodes[end].g,
            expansions: out.expansions,
            reached,
        }
    }

    /// Weighted A* run backwards: from every free voxel of the goal region to `start`,
    /// with the heuristic toward the start (consistent, c_ij is symmetric), so the same
    /// ε bound holds. A goal in a pocket (under a shelf board, inside a box) is hard to
    /// find from outside and easy to leave: the forward search floods the space in front
    /// of the pocket, the backward one walks out of it. The path runs from `start` to a
    /// goal voxel like the forward search's; empty when `budget` stops it or the start
    /// is not reached.
    pub fn search_weighted_reverse(
        &mut self,
        grid: &Grid,
        field: &CostField,
        start: usize,
        goal: GoalRegion,
        epsilon: f32,
        budget: Budget,
    ) -> SearchResult {
        let (open, closed) = self.begin(grid.len());
        let start_q = grid.center_in_grid(grid.coords(start));
        let bound = if budget.coarse_bound && epsilon > 0.0 {
            let b = &mut self.bounds[1];
            if !b.compute(
                grid,
                field,
                [start],
                goal_centre_voxel(grid, &goal),
                &self.stop,
            ) {
                return SearchResult::stopped(0);
            }
            Some(&*b)
        } else {
            None
        };
        let search = WeightedSearch {
            graph: Graph::new(grid, field),
            heuristic: Heuristic::toward_start(grid, field, start_q, epsilon.max(0.0), bound),
            moves: &self.moves,
            open,
            closed,
            cap: budget.expansions,
            stop: &self.stop,
        };
        let sources: Vec<usize> = goal_voxels(grid, field, &goal).collect();
        let (nodes, heap) = (&mut self.backward[..], &mut self.heaps[1]);
        let out = search.run(nodes, heap, sources, |v, _| v == start, |_| 0.0);
        match out.end {
            Some((end, true)) => SearchResult {
                path: chain(&search.graph, nodes, end),
                cost: nodes[end].g,
                expansions: out.expansions,
                reached: true,
            },
            _ => SearchResult::stopped(out.expansions),
        }
    }

    /// The same optimal search from both ends at once (NBA*, Pijls & Post 2009): a
    /// forward search from `start` and a backward one from every free goal voxel, with
    /// the heuristics above (consistent both ways; c_ij is symmetric). A node is
    /// expanded by at most one side; it is pruned when f ≥ L or g + F_other − h_other ≥
    /// L (L = best meeting cost so far, F = the other side's smallest key), and the search
    /// stops when a side's smallest key reaches L. Meeting in the middle expands far
    /// fewer voxels when, as here, both ends sit in the costly layer near a surface.
    /// Falls back to [`AStar::search`] (closest reachable voxel) if the sides never meet.
    pub fn search_bidirectional(
        &mut self,
        grid: &Grid,
        field: &CostField,
        start: usize,
        goal: GoalRegion,
    ) -> SearchResult {
        let (open, closed) = self.begin(grid.len());
        let graph = Graph::new(grid, field);
        let start_q = grid.center_in_grid(grid.coords(start));
        let [toward_goal, toward_start] = &mut self.bounds;
        let never = AtomicBool::new(false);
        toward_goal.compute(grid, field, goal_voxels(grid, field, &goal), start, &never);
        toward_start.clone_field(toward_goal);
        toward_start.set_targets(grid, [start], goal_centre_voxel(grid, &goal), &never);
        let heuristics = [
            Heuristic::toward_goal(grid, field, &goal, 1.0, Some(toward_goal)),
            Heuristic::toward_start(grid, field, start_q, 1.0, Some(toward_start)),
        ];
        let moves = &self.moves;
        let [heap_f, heap_b] = &mut self.heaps;
        let heaps = [heap_f, heap_b];
        let sides = [&mut self.forward, &mut self.backward];

        // Sources: the start forward, every free goal voxel backward.
        sides[0][start] = Node::new(0.0, open, NO_PARENT);
        heaps[0].push(heuristics[0].at(start_q, grid.coords(start)), start);
        let mut best = f32::INFINITY;
        let mut meet = None;
        for v in goal_voxels(grid, field, &goal) {
            sides[1][v] = Node::new(0.0, open, NO_PARENT);
            let c = grid.coords(v);
            heaps[1].push(heuristics[1].at(grid.center_in_grid(c), c), v);
            if v == start {
                best = 0.0;
                meet = Some(v);
            }
        }

        let mut smallest = [0f32; 2];
        let mut expansions = 0usize;
        loop {
            // Expand forward unless the backward open list is less than half as long (a
            // 2:1 cardinality rule: on the bundled scenes at 96³ it expands 163 k voxels
            // in all, against 189 k for 1:1 and 383 k for the forward search alone).
            let side = usize::from(2 * heaps[1].len() < heaps[0].len());
            let other = 1 - side;
            let Some((key, node)) = heaps[side].pop() else {
                break;
            };
            if key >= best {
                break;
            }
            smallest[side] = key;
            if sides[0][node].stamp() == closed || sides[1][node].stamp() == closed {
                continue;
            }
            sides[side][node].set_stamp(closed);
            let g_node = sides[side][node].g;
            let c = grid.coords(node);
            let qc = grid.center_in_grid(c);
            // (No bound to prune against before the sides first meet.)
            if best < f32::INFINITY
                && g_node + smallest[other] - heuristics[other].at(qc, c) >= best
            {
                continue;
            }
            expansions += 1;
            let cost = graph.move_costs(moves, node, c, qc);
            let h = heuristics[side].around(moves, grid.cell_m, c, qc);
            for l in (0..SLOTS).filter(|&l| l != CENTRE) {
                if cost[l].is_nan() {
                    continue;
                }
                let next = graph.neighbour(node, l);
                let (mine, theirs) = (sides[side][next], sides[other][next]);
                if mine.stamp() == closed || theirs.stamp() == closed {
                    continue;
                }
                let g_next = g_node + cost[l];
                if mine.stamp() != open || g_next < mine.g {
                    sides[side][next] = Node::new(g_next, open, (SLOTS - 1 - l) as u32);
                    let f = g_next + heuristics[side].at_neighbour(h[l], c, l);
                    if f < best {
                        heaps[side].push(f, next);
                    }
                    if theirs.stamp() == open && g_next + theirs.g < best {
                        best = g_next + theirs.g;
                        meet = Some(next);
                    }
                }
            }
        }
        let Some(meet) = meet else {
            let mut closest = self.search(grid, field, start, goal, true);
            closest.expansions += expansions;
            return closest;
        };
        let mut path = chain(&graph, sides[0], meet);
        path.reverse();
        path.extend(chain(&graph, sides[1], meet).into_iter().skip(1));
        SearchResult {
            path,
            cost: best,
            expansions,
            reached: true,
        }
    }
}

#[cfg(test)]
mod tests;
