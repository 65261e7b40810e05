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

use crate::math::Vec3;
use crate::world::{CostField, Grid};

/// A move to a neighbour: voxel offset and the offsets of the voxels it spans.
#[derive(Clone, Debug)]
struct Move {
    d: [i32; 3],
    /// Length in cells.
    len: f32,
    /// The spanned voxels as indices into the 3×3×3 neighbourhood of the source.
    spanned: Vec<usize>,
    /// Index of the target in the neighbourhood.
    target: usize,
}

/// Index of offset `s` in a 3×3×3 neighbourhood.
#[inline]
fn local(s: [i32; 3]) -> usize {
    ((s[0] + 1) + 3 * (s[1] + 1) + 9 * (s[2] + 1)) as usize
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
                            let s = local([sx, sy, sz]);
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
                    target: local([dx, dy, dz]),
                });
            }
        }
    }
    out
}

/// A radix heap over `u32` keys (here: the bits of non-negative `f32` f-values, which
/// order like the floats). A* with a consistent heuristic pops keys in non-decreasing
/// order, which is all a radix heap needs; pushing costs O(1), popping amortised
/// O(log key range), about 4× cheaper than `BinaryHeap` here (`bench --timing`).
/// A key below the last popped one (float rounding) is raised to it.
#[derive(Default)]
struct RadixHeap {
    last: u32,
    len: usize,
    buckets: Vec<Vec<(u32, u32)>>,
}

impl RadixHeap {
    fn clear(&mut self) {
        self.last = 0;
        self.len = 0;
        if self.buckets.len() != 33 {
            self.buckets = (0..33).map(|_| Vec::new()).collect();
        }
        for b in &mut self.buckets {
            b.clear();
        }
    }

    #[inline]
    fn bucket(&self, key: u32) -> usize {
        (32 - (key ^ self.last).leading_zeros()) as usize
    }

    #[inline]
    fn push(&mut self, key: u32, value: u32) {
        let key = key.max(self.last);
        let b = self.bucket(key);
        self.buckets[b].push((key, value));
        self.len += 1;
    }

    fn pop(&mut self) -> Option<(u32, u32)> {
        if self.len == 0 {
            return None;
        }
        if self.buckets[0].is_empty() {
            let i = self.buckets.iter().position(|b| !b.is_empty())?;
            let items = std::mem::take(&mut self.buckets[i]);
            self.last = items.iter().map(|e| e.0).min().unwrap_or(self.last);
            for (k, v) in &items {
                let b = self.bucket(*k);
                self.buckets[b].push((*k, *v));
            }
            // Keep the allocation for reuse.
            let mut items = items;
            items.clear();
            if self.buckets[i].is_empty() {
                self.buckets[i] = items;
            }
        }
        self.len -= 1;
        self.buckets[0].pop()
    }
}

/// Reusable search buffers.
#[derive(Default)]
pub struct AStar {
    g: Vec<f32>,
    parent: Vec<u32>,
    stamp: Vec<u32>,
    generation: u32,
    heap: RadixHeap,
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
        // Generation stamps instead of clearing three voxel-sized arrays per search:
        // `stamp[v] == 2·gen` opened in this search, `2·gen + 1` closed; older = unseen.
        if self.g.len() != n || self.generation >= u32::MAX / 2 - 1 {
            self.g = vec![f32::INFINITY; n];
            self.parent = vec![u32::MAX; n];
            self.stamp = vec![0; n];
            self.generation = 0;
        }
        self.generation += 1;
        let open = 2 * self.generation;
        let closed = open + 1;
        self.heap.clear();

        let cell = grid.cell;
        let delta_half = 0.5 * 3f32.sqrt() * cell;
        let lambda_goal = field.goal_weight;
        let same_center = goal.center == field.goal;
        let h = |c: Vec3| -> f32 {
            if !use_heuristic {
                return 0.0;
            }
            let to_region = (c - goal.center).norm();
            let euclid = (to_region - goal.radius).max(0.0);
            let to_goal = if same_center {
                to_region
            } else {
                (c - field.goal).norm()
            };
            let d = ((to_goal - field.goal_radius).max(0.0) - delta_half).max(0.0);
            euclid + lambda_goal * d * d * d / 3.0
        };
        let is_goal = |c: &Vec3| (c - goal.center).norm() <= goal.radius;

        let [nx, ny, nz] = grid.dims;
        let strides = [1i64, nx as i64, (nx * ny) as i64];
        self.g[start] = 0.0;
        self.parent[start] = u32::MAX;
        self.stamp[start] = open;
        let start_c = grid.center_in_grid(grid.coords(start));
        self.heap.push(h(start_c).to_bits(), start as u32);
        let mut expansions = 0usize;
        let mut best_end = (f32::INFINITY, start);
        let mut found = None;
        while let Some((_, node)) = self.heap.pop() {
            let node = node as usize;
            if self.stamp[node] == closed {
                continue;
            }
            self.stamp[node] = closed;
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
            // Load the 3×3×3 neighbourhood once; every move reads its spanned voxels from
            // it (27 loads instead of up to 124 per expansion). Outside the grid = blocked.
            let mut block = [[f32::NAN; 3]; 27];
            let mut index = [usize::MAX; 27];
            for dz in -1i32..=1 {
                let z = c[2] as i32 + dz;
                if z < 0 || z >= nz as i32 {
                    continue;
                }
                for dy in -1i32..=1 {
                    let y = c[1] as i32 + dy;
                    if y < 0 || y >= ny as i32 {
                        continue;
                    }
                    for dx in -1i32..=1 {
                        let x = c[0] as i32 + dx;
                        if x < 0 || x >= nx as i32 {
                            continue;
                        }
                        let v = (node as i64
                            + dx as i64 * strides[0]
                            + dy as i64 * strides[1]
                            + dz as i64 * strides[2]) as usize;
                        let l = local([dx, dy, dz]);
                        index[l] = v;
                        if !occupied[v] {
                            block[l] = [field.iso[v], field.up[v], field.potential[v]];
                        }
                    }
                }
            }
            // Sums over every box a move spans, built axis by axis (lines along x, then
            // planes, then boxes): 54 additions instead of up to 124. A blocked voxel is NaN
            // and poisons every box containing it.
            let add = |a: [f32; 3], b: [f32; 3]| [a[0] + b[0], a[1] + b[1], a[2] + b[2]];
            let at = |e: [i32; 3]| local(e);
            let mut lines = [[0f32; 3]; 27];
            for z in -1..=1 {
                for y in -1..=1 {
                    let c = block[at([0, y, z])];
                    lines[at([0, y, z])] = c;
                    lines[at([1, y, z])] = add(c, block[at([1, y, z])]);
                    lines[at([-1, y, z])] = add(c, block[at([-1, y, z])]);
                }
            }
            let mut planes = [[0f32; 3]; 27];
            for z in -1..=1 {
                for x in -1..=1 {
                    let c = lines[at([x, 0, z])];
                    planes[at([x, 0, z])] = c;
                    planes[at([x, 1, z])] = add(c, lines[at([x, 1, z])]);
                    planes[at([x, -1, z])] = add(c, lines[at([x, -1, z])]);
                }
            }
            let mut boxes = [[0f32; 3]; 27];
            for y in -1..=1 {
                for x in -1..=1 {
                    let c = planes[at([x, y, 0])];
                    boxes[at([x, y, 0])] = c;
                    boxes[at([x, y, 1])] = add(c, planes[at([x, y, 1])]);
                    boxes[at([x, y, -1])] = add(c, planes[at([x, y, -1])]);
                }
            }
            for mv in &self.moves {
                let next = index[mv.target];
                if next == usize::MAX || self.stamp[next] == closed {
                    continue;
                }
                let b = boxes[mv.target];
                if b[0].is_nan() {
                    continue;
                }
                let inv = 1.0 / mv.spanned.len() as f32;
                let (iso, up, pot) = (b[0] * inv, b[1] * inv, b[2] * inv);
                let len = mv.len * cell;
                let dz = mv.d[2] as f32 * cell;
                let step = Vec3::new(mv.d[0] as f32, mv.d[1] as f32, mv.d[2] as f32) * cell;
                let mid = qc + step * 0.5;
                let v_mid = pot + field.goal_term(&mid);
                let cost = (iso * len * len + up * dz * dz).sqrt() + len * v_mid;
                let g_next = g_node + cost;
                if self.stamp[next] != open || g_next < self.g[next] {
                    self.stamp[next] = open;
                    self.g[next] = g_next;
                    self.parent[next] = node as u32;
                    self.heap
                        .push((g_next + h(qc + step)).to_bits(), next as u32);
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
