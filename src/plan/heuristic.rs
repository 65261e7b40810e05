//! The seed search's heuristic ([`super::astar`]'s module docs give the bound): the
//! analytic lower bound toward one end of the search, and the coarse bound where the
//! search uses it.

use super::coarse_bound::CoarseBound;
use super::neighbourhood::{MoveTable, SLOTS, offset};
use crate::math::Vec3;
use crate::plan::CostField;
use crate::world::Grid;

/// The goal region of a search: voxel centres within `radius` of `center`.
#[derive(Clone, Copy, Debug)]
pub struct GoalRegion {
    pub center: Vec3,
    pub radius: f32,
    /// The largest Φ over the region (see [`Heuristic`]): 0 for the goal set, more for a
    /// via-point's region away from the goal (where a path toward it may end with Φ > 0).
    pub phi_max: f32,
}

impl GoalRegion {
    /// The region of a search that ends in the goal set (Φ = 0 there).
    pub fn goal(center: Vec3, radius: f32) -> Self {
        Self {
            center,
            radius,
            phi_max: 0.0,
        }
    }

    /// The region of a search toward a via-point: Φ at its farthest voxel from the goal.
    pub fn via(grid: &Grid, field: &CostField, center: Vec3, radius: f32) -> Self {
        let far = (center - field.goal).norm() + radius;
        let d = ((far - field.goal_radius).max(0.0) - 0.5 * 3f32.sqrt() * grid.cell_m).max(0.0);
        Self {
            center,
            radius,
            phi_max: field.goal_weight * d * d * d / 3.0,
        }
    }
}

/// ∫₀^Z sqrt(1 + k z²) dz, the least metric length of rising from lift 0 to Z.
fn rise_length(z: f32, k: f32) -> f32 {
    if k <= 0.0 {
        return z;
    }
    let s = k.sqrt();
    0.5 * (z * (1.0 + k * z * z).sqrt() + (s * z).asinh() / s)
}

/// A lower bound on the cost between a voxel and one end of the search (module docs):
/// h = max(|q − T| − R, metric[z]) + max(sign·(Φ(q) − Φ_ref), 0) + potential[z], with
/// Φ(q) = λ_goal/3 · max(d(q, G(g)) − δ/2, 0)³ and the z-only climb parts per layer;
/// Φ_ref is the largest Φ at the end (0 in the goal set, [`GoalRegion::phi_max`] at a
/// via-point, Φ(s) toward the start).
pub(super) struct Heuristic<'a> {
    /// 0 turns the search into Dijkstra.
    pub(super) weight: f32,
    /// The coarse cost-to-go toward the same end, where the search uses it.
    pub(super) coarse: Option<&'a CoarseBound>,
    pub(super) target: Vec3,
    pub(super) target_radius: f32,
    /// +1 toward the goal (Φ falls to 0 there), −1 toward the start (Φ rises to Φ(s)).
    pub(super) sign: f32,
    pub(super) reference: f32,
    pub(super) lambda_goal: f32,
    pub(super) goal: Vec3,
    pub(super) goal_radius: f32,
    pub(super) delta_half: f32,
    /// Per grid layer: the climb bound on the metric part and on the potential part.
    pub(super) metric: Vec<f32>,
    pub(super) potential: Vec<f32>,
}

impl<'a> Heuristic<'a> {
    /// Toward the goal region.
    pub(super) fn toward_goal(
        grid: &Grid,
        field: &CostField,
        goal: &GoalRegion,
        weight: f32,
        coarse: Option<&'a CoarseBound>,
    ) -> Self {
        let mut h = Self::toward(grid, field, goal.center, goal.radius, 1.0, weight, coarse);
        h.reference = goal.phi_max;
        h
    }

    /// Toward the start voxel centre `start`.
    pub(super) fn toward_start(
        grid: &Grid,
        field: &CostField,
        start: Vec3,
        weight: f32,
        coarse: Option<&'a CoarseBound>,
    ) -> Self {
        Self::toward(grid, field, start, 0.0, -1.0, weight, coarse)
    }

    /// Toward the voxels within `radius` of `target`; `sign` as in [`Heuristic::sign`].
    pub(super) fn toward(
        grid: &Grid,
        field: &CostField,
        target: Vec3,
        radius: f32,
        sign: f32,
        weight: f32,
        coarse: Option<&'a CoarseBound>,
    ) -> Self {
        let climb = &field.climb;
        let lifted = |z: f32| (z - climb.base - 0.5 * grid.cell_m).max(0.0);
        let (z_lo, z_hi) = (lifted(target.z - radius), lifted(target.z + radius));
        // F and λ_eff/3·Z³ are potentials in Z: moving between two heights costs at
        // least their difference, up or down; the target's nearest height is the end.
        let f = |z: f32| rise_length(z, climb.metric_weight);
        let psi = |z: f32| climb.potential_weight / 3.0 * z * z * z;
        let (metric, potential) = (0..grid.dims[2])
            .map(|k| {
                let z = lifted(grid.origin.z + (k as f32 + 0.5) * grid.cell_m);
                let end = z.clamp(z_lo, z_hi);
                ((f(z) - f(end)).abs(), (psi(z) - psi(end)).abs())
            })
            .unzip();
        let mut h = Self {
            weight,
            coarse: coarse.filter(|_| weight > 0.0),
            target,
            target_radius: radius,
            sign,
            reference: 0.0,
            lambda_goal: field.goal_weight,
            goal: field.goal,
            goal_radius: field.goal_radius,
            delta_half: 0.5 * 3f32.sqrt() * grid.cell_m,
            metric,
            potential,
        };
        if sign < 0.0 {
            h.reference = h.phi(target);
        }
        h
    }

    /// Φ(q).
    #[inline]
    pub(super) fn phi(&self, q: Vec3) -> f32 {
        let d = (((q - self.goal).norm() - self.goal_radius).max(0.0) - self.delta_half).max(0.0);
        self.lambda_goal * d * d * d / 3.0
    }

    /// h at voxel `c` with centre `q`.
    pub(super) fn at(&self, q: Vec3, c: [usize; 3]) -> f32 {
        let euclid = ((q - self.target).norm() - self.target_radius).max(0.0);
        let phi = (self.sign * (self.phi(q) - self.reference)).max(0.0);
        let h = self.weight * (euclid.max(self.metric[c[2]]) + phi + self.potential[c[2]]);
        self.with_coarse(h, c)
    }

    /// The analytic value `h` of voxel `c` raised to the coarse bound there.
    #[inline]
    pub(super) fn with_coarse(&self, h: f32, c: [usize; 3]) -> f32 {
        match self.coarse {
            Some(coarse) => h.max(self.weight * coarse.at(c)),
            None => h,
        }
    }

    /// h at the neighbour of `c` in slot `l`, from its analytic value `h`.
    #[inline]
    pub(super) fn at_neighbour(&self, h: f32, c: [usize; 3], l: usize) -> f32 {
        if self.coarse.is_none() {
            return h;
        }
        let o = offset(l);
        let n = [0, 1, 2].map(|a| (c[a] as i64 + o[a] as i64) as usize);
        self.with_coarse(h, n)
    }

    /// h at the 27 voxels around the voxel `c` with centre `qc`, branch-free.
    #[inline]
    pub(super) fn around(
        &self,
        moves: &MoveTable,
        cell: f32,
        c: [usize; 3],
        qc: Vec3,
    ) -> [f32; SLOTS] {
        let nz = self.metric.len();
        let layer = |dz: usize| (c[2] + dz).saturating_sub(1).min(nz - 1);
        let metric = [0, 1, 2].map(|z| self.metric[layer(z)]);
        let potential = [0, 1, 2].map(|z| self.potential[layer(z)]);
        let r = qc - self.target;
        let rg = qc - self.goal;
        let mut h = [0f32; SLOTS];
        for (l, h) in h.iter_mut().enumerate() {
            let (dx, dy, dz) = moves.step(l, cell);
            let (tx, ty, tz) = (r.x + dx, r.y + dy, r.z + dz);
            let euclid = ((tx * tx + ty * ty + tz * tz).sqrt() - self.target_radius).max(0.0);
            let (gx, gy, gz) = (rg.x + dx, rg.y + dy, rg.z + dz);
            let to_ball = ((gx * gx + gy * gy + gz * gz).sqrt() - self.goal_radius).max(0.0);
            let d = (to_ball - self.delta_half).max(0.0);
            let phi = (self.sign * (self.lambda_goal * d * d * d / 3.0 - self.reference)).max(0.0);
            let z = l / 9;
            *h = self.weight * (euclid.max(metric[z]) + phi + potential[z]);
        }
        h
    }
}
