//! A lower bound on the cost-to-go computed on a grid of half the resolution: the part of
//! the seed search's heuristic that sees obstacles and the cost of the space between the
//! two ends (appendix "Discrete seed").
//!
//! The analytic heuristic ([`super::astar`]) bounds the cost by the straight line: on
//! scenes where the object has to go around something, through the costly layer near
//! the surfaces and far from the goal, it is a quarter of the true cost and A* floods
//! the space in front of the detour. This bound follows the detour.
//!
//! - Coarse node `i` sits on fine voxel `2i`; cube `c` spans the fine voxels `2c ..= 2c+2`
//!   per axis, so every move between two voxels of a cube spans only voxels of that cube.
//! - Its rate ρ(c) = sqrt(min iso) + min V + λ_goal · d(cube, G(g))² over the free voxels
//!   of the cube bounds the cost per metre of every move inside it (a move's metric is
//!   the mean over the voxels it spans, its potential too, and its goal term is taken at
//!   its midpoint, inside the cube); a cube without a free voxel has none. The planner's
//!   fields carry the λ-free minima per cube (least φ_safe, least lift², once per world
//!   and safety fields: [`CubeMinima::penalties`]), so a λ change costs a pass over the
//!   cubes, min V ≥ λ_safe · min φ_safe + λ_eff · min lift², and the search never reads
//!   the field's voxels for it (fields without them: from the voxels).
//! - D is the multi-source Dijkstra distance over the coarse nodes (26-connected), an
//!   edge costing its length × the least ρ of the cubes it borders; the sources are the
//!   corners a target voxel interpolates from, so D = 0 there.
//! - The bound at a fine voxel is the trilinear value of D / β. For corner values that
//!   change by at most ρ × distance between any two corners of a cube (what D satisfies
//!   there), a move between two voxels of the cube changes the trilinear value by at
//!   most β = 1.2954 × ρ × its length: the maximum over every move of a cube, from one
//!   linear programme per move (checked by a test over random fields). So the bound
//!   changes along a move by less than the move costs — it is consistent — and it is 0 on
//!   the targets, hence a lower bound.
//! - D is computed up to 1.2 × its value at the other end of the search and held at
//!   that value beyond (min(D, T) is still a feasible potential: consistent), by Dial's
//!   bucket queue (rates are ≥ 1, so buckets one cheapest edge wide pop nodes in order;
//!   wider where the rates span more than 4096 : 1, then correcting labels in place).
//!
//! Half resolution (K = 2) measured best at 96³: ~2 ms for D (rates from the voxels took
//! 1.5 ms more); K = 3 or 4 take 0.7–1.5 ms but leave 3–7× more fine expansions (β 1.43,
//! 1.50 and wider minima).

use std::sync::atomic::{AtomicBool, Ordering};

use super::cube_minima::{CubeMinima, K, NONE, node_dims};
use super::neighbourhood::{SLOTS, offset};
use crate::math::Vec3;
use crate::plan::CostField;
use crate::plan::cost_field::{BLOCKED, ISO, POTENTIAL};
use crate::world::Grid;

/// The largest change of the trilinear interpolant along a move between voxels of a cube
/// of K voxels, per unit of ρ × length, from the linear programmes (rounded up): 1.29539
/// at K = 2, 1.42525 at 3, 1.49606 at 4.
const BETA: f32 = [0.0, 1.0, 1.2954, 1.4253, 1.4961][K];

/// How far past the other end of the search D is computed, as a multiple of D there:
/// beyond, the bound is that value (a smaller feasible potential, still consistent).
/// The seeds expand next to nothing past 1.1 × (the same expansions at 1.1, 1.2 and 1.5
/// on the bundled and 16 generated scenes at 96³); past 1.2 lay 15–20 % of the nodes the
/// search settled at 1.5.
const REACH: f32 = 1.2;

/// Coarse distances toward one end of a search, reusable between searches. Nodes and
/// cubes live on the node grid padded by one node on every side, so no edge needs a
/// bounds check: cube `p` has node `p` as its lower corner. Small (~0.3 MB at 96³): it
/// is computed on the other core beside a search and must not push that search's
/// fields out of the shared cache.
#[derive(Default)]
pub struct CoarseBound {
    /// Coarse nodes per axis, without the padding.
    dims: [usize; 3],
    /// ρ per cube; infinite where the cube has no free voxel and in the padding.
    rate: Vec<f32>,
    /// D / β per node; infinite where the sources are not reached.
    dist: Vec<f32>,
    /// The largest finite ρ.
    max_rate: f32,
    /// Dial's buckets of node indices, a ring over the values D / β can hold at once.
    buckets: Vec<Vec<u32>>,
    /// Per node, whether its edges were relaxed at its current distance.
    relaxed: Vec<bool>,
}

impl CoarseBound {
    /// Rates of `field` on `grid` (what a λ change or a new goal changes): from its
    /// [`CoarsePenalties`] where it has them, else from its voxels. False when `stop`
    /// ended it first.
    pub(crate) fn set_field(&mut self, grid: &Grid, field: &CostField, stop: &AtomicBool) -> bool {
        self.dims = node_dims(grid);
        let [px, py, pz] = self.padded();
        self.rate.clear();
        self.rate.resize(px * py * pz, f32::INFINITY);
        self.max_rate = 0.0;
        // Per cube, the least metric factor iso and the least potential: from the
        // penalty's minima (with the weights they are turned into iso and V by), else
        // straight from the voxels.
        let penalties = field
            .coarse_penalties
            .as_ref()
            .filter(|p| p.minima.dims == self.dims.map(|m| m - 1));
        let from_voxels;
        let minima = match penalties {
            Some(p) => &*p.minima,
            None => {
                let row = |first: usize, out: &mut [[f32; 2]]| {
                    for (out, c) in out.iter_mut().zip(&field.cells[first..]) {
                        *out = if c[BLOCKED].is_nan() {
                            NONE
                        } else {
                            [c[ISO], c[POTENTIAL]]
                        };
                    }
                };
                let Some(m) = CubeMinima::reduce(grid, row, stop) else {
                    return false;
                };
                from_voxels = m;
                &from_voxels
            }
        };
        let metric_and_potential = |m: [f32; 2]| match penalties {
            Some(p) => {
                let pen = p.safe_weight * m[0] + p.eff_weight * m[1];
                [if p.manifold { 1.0 + pen } else { 1.0 }, pen]
            }
            None => m,
        };
        let [cx, cy, _] = minima.dims;
        let cell = grid.cell_m;
        for (idx, &m) in minima.min.iter().enumerate() {
            if idx.is_multiple_of(4096) && stop.load(Ordering::Relaxed) {
                return false;
            }
            if m[0].is_infinite() {
                continue;
            }
            let c = [idx % cx, (idx / cx) % cy, idx / (cx * cy)];
            let [iso, potential] = metric_and_potential(m);
            // The cube's box of voxel centres holds the midpoints of its moves.
            let lo = grid.center_in_grid(c.map(|c| K * c));
            let hi = lo + Vec3::repeat(K as f32 * cell);
            let nearest = field.goal.sup(&lo).inf(&hi);
            let d = ((nearest - field.goal).norm() - field.goal_radius).max(0.0);
            let rate = iso.max(0.0).sqrt() + potential.max(0.0) + field.goal_weight * d * d;
            self.rate[((c[2] + 1) * py + c[1] + 1) * px + c[0] + 1] = rate;
            self.max_rate = self.max_rate.max(rate);
        }
        true
    }

    /// The bound of `field` toward `targets` ([`CoarseBound::set_field`], then
    /// [`CoarseBound::set_targets`]). False when `stop` ended it first.
    pub(crate) fn compute(
        &mut self,
        grid: &Grid,
        field: &CostField,
        targets: impl IntoIterator<Item = usize>,
        other_end: usize,
        stop: &AtomicBool,
    ) -> bool {
        self.set_field(grid, field, stop) && self.set_targets(grid, targets, other_end, stop)
    }

    /// The rates of `other` (the same field, toward the other end).
    pub(crate) fn clone_field(&mut self, other: &CoarseBound) {
        self.dims = other.dims;
        self.max_rate = other.max_rate;
        self.rate.clone_from(&other.rate);
    }

    /// D / β from the targets (free fine voxels), by Dijkstra over the nodes up to
    /// [`REACH`] × its value at fine voxel `other_end` (then that value beyond). An
    /// edge costs its length × the least rate of the cubes it borders (their lower
    /// corners: per axis the node itself where the edge moves up, the node below where
    /// it moves down, both where it stays). False when `stop` ended it first.
    pub(crate) fn set_targets(
        &mut self,
        grid: &Grid,
        targets: impl IntoIterator<Item = usize>,
        other_end: usize,
        stop: &AtomicBool,
    ) -> bool {
        let [px, py, pz] = self.padded();
        self.dist.clear();
        self.dist.resize(px * py * pz, f32::INFINITY);
        self.relaxed.clear();
        self.relaxed.resize(px * py * pz, false);
        // Dial's algorithm. Buckets as wide as the cheapest edge (rates are ≥ 1: a node
        // popped from the current bucket is final) unless the rates span more than
        // 4096 : 1, then wider (a node may be popped again from its bucket when a
        // cheaper path into it shows up there: still exact, slower). An edge reaches at
        // most `ring − 1` buckets ahead, so a ring of buckets holds every open node. Its
        // length is a power of two: a bucket's slot is a mask, not a division, on every
        // push.
        let step = K as f32 * grid.cell_m / BETA;
        let width = step * (self.max_rate / 4096.0).max(1.0);
        let per_width = 1.0 / width;
        let needed = (LENGTH[3] * self.max_rate * step * per_width).ceil() as usize + 2;
        let ring = needed.next_power_of_two().max(self.buckets.len());
        self.buckets.resize_with(ring, Vec::new);
        for bucket in &mut self.buckets {
            bucket.clear();
        }
        let slot_of = |bucket: usize| bucket & (ring - 1);
        let mut open = 0usize;
        for v in targets {
            for (node, _) in self.corners(grid.coords(v)).into_iter().flatten() {
                if self.dist[node] != 0.0 {
                    self.dist[node] = 0.0;
                    self.buckets[0].push(node as u32);
                    open += 1;
                }
            }
        }
        let flat = |o: [i64; 3]| o[0] + px as i64 * (o[1] + py as i64 * o[2]);
        // The 8 cubes around a node (lower corners at the node + {−1, 0}³, `s` = 1 on
        // the upper side per axis) and the 27 neighbour slots (offset {−1, 0, 1}³).
        let cube_at: [usize; 8] = std::array::from_fn(|s| {
            let d = [s & 1, (s >> 1) & 1, (s >> 2) & 1].map(|v| v as i64 - 1);
            (flat(d) + flat([1, 1, 1])) as usize
        });
        let below = flat([1, 1, 1]) as usize;
        let slot: [(i64, f32); SLOTS] = std::array::from_fn(|l| {
            let o = offset(l).map(i64::from);
            let moved = o.iter().filter(|&&v| v != 0).count();
            (flat(o), step * LENGTH[moved])
        });
        let end = self.corners(grid.coords(other_end));
        let mut limit = f32::INFINITY;
        let mut b = 0;
        let mut popped = 0usize;
        while open > 0 && (b as f32) * width < limit {
            while let Some(node) = self.buckets[slot_of(b)].pop() {
                open -= 1;
                popped += 1;
                if popped.is_multiple_of(256) && stop.load(Ordering::Relaxed) {
                    return false;
                }
                let node = node as usize;
                // A node is pushed again wherever its distance falls: skip the entries
                // of earlier buckets and a second entry in this one (its edges were
                // relaxed at this distance already; in the wide buckets a node whose
                // distance fell since is relaxed again).
                let d = self.dist[node];
                if ((d * per_width) as usize) < b || self.relaxed[node] {
                    continue;
                }
                self.relaxed[node] = true;
                let around = cube_at.map(|c| self.rate[node + c - below]);
                let rates = edge_rates(&around);
                // Every slot's new distance and whether it improves, without a branch
                // (the centre's edge has length 0: never shorter); then the few that do.
                let mut nd = [0f32; SLOTS];
                let mut shorter = 0u32;
                for (l, (&(off, length), &rate)) in slot.iter().zip(&rates).enumerate() {
                    nd[l] = d + length * rate;
                    let now = self.dist[(node as i64 + off) as usize];
                    shorter |= u32::from(nd[l] < now && nd[l] < limit) << l;
                }
                while shorter != 0 {
                    let l = shorter.trailing_zeros() as usize;
                    shorter &= shorter - 1;
                    let next = (node as i64 + slot[l].0) as usize;
                    self.dist[next] = nd[l];
                    self.relaxed[next] = false;
                    let nb = (nd[l] * per_width) as usize;
                    self.buckets[slot_of(nb)].push(next as u32);
                    open += 1;
                }
            }
            // The other end's corners are final once their buckets are done.
            if limit.is_infinite() {
                let d_end = end
                    .iter()
                    .flatten()
                    .map(|&(n, _)| self.dist[n])
                    .fold(0.0, f32::max);
                if ((d_end * per_width) as usize) <= b {
                    limit = REACH * d_end + width;
                }
            }
            b += 1;
        }
        if limit.is_finite() {
            for d in &mut self.dist {
                *d = d.min(limit);
            }
        }
        true
    }

    /// The bound at fine voxel `c`: the trilinear value of its cube's corners.
    #[inline]
    pub(crate) fn at(&self, c: [usize; 3]) -> f32 {
        let mut sum = 0.0;
        for (node, weight) in self.corners(c).into_iter().flatten() {
            sum += weight * self.dist[node];
        }
        sum
    }

    /// The nodes fine voxel `c` interpolates from and their trilinear weights (`None`
    /// for the corners of weight 0: along axes where `c` sits on a node).
    #[inline]
    fn corners(&self, c: [usize; 3]) -> [Option<(usize, f32)>; 8] {
        let [px, py, _] = self.padded();
        let base = c.map(|c| c / K + 1);
        let t = c.map(|c| (c % K) as f32 / K as f32);
        let mut out = [None; 8];
        for (k, o) in out.iter_mut().enumerate() {
            let d = [k & 1, (k >> 1) & 1, (k >> 2) & 1];
            if (0..3).all(|a| d[a] == 0 || t[a] > 0.0) {
                let w = (0..3)
                    .map(|a| if d[a] == 1 { t[a] } else { 1.0 - t[a] })
                    .product();
                let node = ((base[2] + d[2]) * py + base[1] + d[1]) * px + base[0] + d[0];
                *o = Some((node, w));
            }
        }
        out
    }

    /// Node counts per axis with the padding.
    fn padded(&self) -> [usize; 3] {
        self.dims.map(|m| m + 2)
    }
}

/// Edge lengths in node spacings by the number of axes an edge moves along.
const LENGTH: [f32; 4] = [0.0, 1.0, std::f32::consts::SQRT_2, 1.732_050_8];

/// Per neighbour slot (offset o ∈ {−1, 0, 1}³, x fastest), the least rate of the cubes
/// the edge along o borders, from the rates of the 8 cubes around the node (index bit
/// a set: the cube on the upper side along axis a). Per axis, o = +1 keeps the upper
/// cubes, −1 the lower ones, 0 both: three reductions of a 2×2×2 block.
#[inline]
fn edge_rates(around: &[f32; 8]) -> [f32; SLOTS] {
    let pick = |lower: f32, upper: f32, o: usize| match o {
        0 => lower,
        1 => lower.min(upper),
        _ => upper,
    };
    let mut x = [0f32; 12]; // [o_x][s_y][s_z]
    for ox in 0..3 {
        for syz in 0..4 {
            x[ox * 4 + syz] = pick(around[2 * syz], around[2 * syz + 1], ox);
        }
    }
    let mut xy = [0f32; 18]; // [o_x][o_y][s_z]
    for ox in 0..3 {
        for oy in 0..3 {
            for sz in 0..2 {
                let at = |sy: usize| x[ox * 4 + sz * 2 + sy];
                xy[(ox * 3 + oy) * 2 + sz] = pick(at(0), at(1), oy);
            }
        }
    }
    std::array::from_fn(|l| {
        let (ox, oy, oz) = (l % 3, (l / 3) % 3, l / 9);
        let at = |sz: usize| xy[(ox * 3 + oy) * 2 + sz];
        pick(at(0), at(1), oz)
    })
}
