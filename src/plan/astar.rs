//! The discrete seed (appendix "Discrete seed"): A* on the 26-connected voxel graph with
//! edge cost c_ij = sqrt(Δqᵀ G(q_ij) Δq) + |Δq| V(q_ij).
//!
//! - G and V at the midpoint q_ij are the *trilinear* values there, which for a move
//!   between neighbouring voxel centres is the mean over the 2, 4 or 8 voxels the move
//!   spans; the goal term of V is evaluated analytically at q_ij.
//! - A move is allowed only if every voxel it spans is free (no corner cutting), so the
//!   straight segment between the centres stays in free C-space.
//! - Heuristic h(q) = (|q − g| − R) + λ_goal/3 · max(d(q, G(g)) − δ/2, 0)³, with R the
//!   goal-voxel radius and δ = √3·cell the longest move. Both parts are lower bounds
//!   (G ⪰ I, V ≥ λ_goal d², and a path must pass through every distance level), and the
//!   heuristic is consistent, so the first goal voxel popped is optimal.
//! - Flat arrays indexed by voxel, reused between searches; no hashing per node.

use std::cmp::Reverse;
use std::collections::BinaryHeap;

use crate::math::Vec3;
use crate::world::{CostField, Grid};

/// A move to a neighbour: voxel offset and the offsets of the voxels it spans.
#[derive(Clone, Debug)]
struct Move {
    d: [i32; 3],
    /// Length in cells.
    len: f32,
    spanned: Vec<[i32; 3]>,
}

fn moves() -> Vec<Move> {
    let mut out = Vec::with_capacity(26);
    for dz in -1..=1 {
        for dy in -1..=1 {
            for dx in -1..=1 {
                if (dx, dy, dz) == (0, 0, 0) {
                    continue;
                }
                let mut spanned = Vec::new();
                for sz in [0, dz] {
                    for sy in [0, dy] {
                        for sx in [0, dx] {
                            let s = [sx, sy, sz];
                            if !spanned.contains(&s) {
                                spanned.push(s);
                            }
                        }
                    }
                }
                let len = ((dx * dx + dy * dy + dz * dz) as f32).sqrt();
                out.push(Move {
                    d: [dx, dy, dz],
                    len,
                    spanned,
                });
            }
        }
    }
    out
}

/// Reusable search buffers.
#[derive(Default)]
pub struct AStar {
    g: Vec<f32>,
    parent: Vec<u32>,
    closed: Vec<bool>,
    heap: BinaryHeap<Reverse<(u32, u32)>>,
    moves: Vec<Move>,
}

/// What a search found.
#[derive(Clone, Debug, PartialEq)]
pub struct SearchResult {
    /// Voxel indices from start to the end voxel.
    pub path: Vec<usize>,
    /// Cost of the path (sum of c_ij).
    pub cost: f32,
    /// Nodes expanded.
    pub expansions: usize,
    /// Whether the end voxel is a goal voxel (else: the closest reachable voxel).
    pub reached: bool,
}

/// The goal region of a search: voxel centres within `radius` of `center`.
#[derive(Clone, Copy, Debug)]
pub struct GoalRegion {
    pub center: Vec3,
    pub radius: f32,
}

impl AStar {
    /// New buffers.
    pub fn new() -> Self {
        Self {
            moves: moves(),
            ..Default::default()
        }
    }

    /// Searches from `start` to the goal region over free voxels.
    ///
    /// With `use_heuristic = false` this is plain Dijkstra (used by tests).
    pub fn search(
        &mut self,
        grid: &Grid,
        occupied: &[bool],
        field: &CostField,
        start: usize,
        goal: GoalRegion,
        use_heuristic: bool,
    ) -> SearchResult {
        let n = grid.len();
        if self.moves.is_empty() {
            self.moves = moves();
        }
        self.g.clear();
        self.g.resize(n, f32::INFINITY);
        self.parent.clear();
        self.parent.resize(n, u32::MAX);
        self.closed.clear();
        self.closed.resize(n, false);
        self.heap.clear();

        let cell = grid.cell;
        let delta_half = 0.5 * 3f32.sqrt() * cell;
        let lambda_goal = field.goal_weight;
        let h = |c: Vec3| -> f32 {
            if !use_heuristic {
                return 0.0;
            }
            let euclid = ((c - goal.center).norm() - goal.radius).max(0.0);
            let d = (field.goal_distance(&c) - delta_half).max(0.0);
            euclid + lambda_goal * d * d * d / 3.0
        };
        let is_goal = |c: &Vec3| (c - goal.center).norm() <= goal.radius;

        let [nx, ny, nz] = grid.dims;
        let strides = [1i64, nx as i64, (nx * ny) as i64];
        self.g[start] = 0.0;
        let start_c = grid.center_in_grid(grid.coords(start));
        self.heap
            .push(Reverse((h(start_c).to_bits(), start as u32)));
        let mut expansions = 0usize;
        let mut best_end = (f32::INFINITY, start);
        let mut found = None;
        while let Some(Reverse((_, node))) = self.heap.pop() {
            let node = node as usize;
            if self.closed[node] {
                continue;
            }
            self.closed[node] = true;
            expansions += 1;
            let c = grid.coords(node);
            let qc = grid.center_in_grid(c);
            if is_goal(&qc) {
                found = Some(node);
                break;
            }
            let dg = (qc - goal.center).norm();
            if dg < best_end.0 {
                best_end = (dg, node);
            }
            let g_node = self.g[node];
            'moves: for mv in &self.moves {
                let t = [
                    c[0] as i32 + mv.d[0],
                    c[1] as i32 + mv.d[1],
                    c[2] as i32 + mv.d[2],
                ];
                if t[0] < 0
                    || t[1] < 0
                    || t[2] < 0
                    || t[0] >= nx as i32
                    || t[1] >= ny as i32
                    || t[2] >= nz as i32
                {
                    continue;
                }
                let next = (node as i64
                    + mv.d[0] as i64 * strides[0]
                    + mv.d[1] as i64 * strides[1]
                    + mv.d[2] as i64 * strides[2]) as usize;
                if self.closed[next] {
                    continue;
                }
                let mut iso = 0.0;
                let mut up = 0.0;
                let mut pot = 0.0;
                for s in &mv.spanned {
                    let v = (node as i64
                        + s[0] as i64 * strides[0]
                        + s[1] as i64 * strides[1]
                        + s[2] as i64 * strides[2]) as usize;
                    if occupied[v] {
                        continue 'moves;
                    }
                    iso += field.iso[v];
                    up += field.up[v];
                    pot += field.potential[v];
                }
                let inv = 1.0 / mv.spanned.len() as f32;
                let (iso, up, pot) = (iso * inv, up * inv, pot * inv);
                let len = mv.len * cell;
                let dz = mv.d[2] as f32 * cell;
                let mid =
                    qc + Vec3::new(mv.d[0] as f32, mv.d[1] as f32, mv.d[2] as f32) * (0.5 * cell);
                let v_mid = pot + field.goal_term(&mid);
                let cost = (iso * len * len + up * dz * dz).sqrt() + len * v_mid;
                let g_next = g_node + cost;
                if g_next < self.g[next] {
                    self.g[next] = g_next;
                    self.parent[next] = node as u32;
                    let qn = grid.center_in_grid([t[0] as usize, t[1] as usize, t[2] as usize]);
                    self.heap
                        .push(Reverse(((g_next + h(qn)).to_bits(), next as u32)));
                }
            }
        }
        let (end, reached) = match found {
            Some(e) => (e, true),
            None => (best_end.1, false),
        };
        let mut path = vec![end];
        let mut cur = end;
        while cur != start {
            let p = self.parent[cur];
            if p == u32::MAX {
                break;
            }
            cur = p as usize;
            path.push(cur);
        }
        path.reverse();
        SearchResult {
            path,
            cost: self.g[end],
            expansions,
            reached,
        }
    }
}
