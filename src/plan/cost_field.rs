//! The metric and potential the planner searches and refines (appendix "Constraint
//! fields"), from the world's λ-free safety fields and the λ weights:
//!
//! - φ_safe = φ_obs + φ_haz,  φ_eff(q) = max((q − q_s)·a, 0)²
//! - G(q) = (1 + λ_safe φ_safe + λ_eff φ_eff) I + λ_up φ_eff a aᵀ  — stored as the two
//!   scalars iso = 1 + λ_safe φ_safe + λ_eff φ_eff and up = λ_up φ_eff (a = grid z)
//! - V(q) = λ_goal d(q, G(g))² + λ_safe φ_safe + λ_eff φ_eff + λ_unseen u(q) — the
//!   λ_goal term is analytic (a ball), the rest is stored as the potential; u(q) is 1
//!   where the body overlaps space the camera does not see beyond its thickness prior
//!   (`world::unseen`), 0 elsewhere: unknown space costs, it does not forbid.
//!
//! The three stored fields are interleaved per voxel with an occupancy lane, so the seed
//! search reads a voxel in one load and a λ change writes one array.

use std::sync::Arc;

use crate::math::Vec3;
use crate::plan::cube_minima::{CoarsePenalties, CubeMinima};
use crate::scene::variant::Variant;
use crate::scene::weights::Weights;
use crate::world::WorldState;
use crate::world::grid::Lane;
use crate::world::safety_fields::SafetyFields;

/// Lanes of [`CostField::cells`]: the isotropic metric factor 1 + λ_safe φ_safe +
/// λ_eff φ_eff (1 for `euclidean`)…
pub const ISO: usize = 0;
/// … the extra metric along up, λ_up φ_eff (0 for `euclidean`)…
pub const UP: usize = 1;
/// … the potential without the goal term, λ_safe φ_safe + λ_eff φ_eff + λ_unseen u…
pub const POTENTIAL: usize = 2;
/// … and 0 on free voxels, NaN on occupied ones (a sum over voxels that include an
/// occupied one is NaN: how the seed search rules out moves through obstacles).
pub const BLOCKED: usize = 3;

/// Grids from this many voxels on evaluate their cells on two cores.
const PARALLEL_CELLS: usize = 1 << 17;

/// The metric and potential on the grid for one set of weights.
#[derive(Clone, Debug)]
pub struct CostField {
    /// Per voxel: [iso, up, potential, blocked] (lanes [`ISO`], [`UP`], [`POTENTIAL`],
    /// [`BLOCKED`]).
    pub cells: Vec<[f32; 4]>,
    /// λ_goal, goal centre (grid frame) and radius for the analytic goal term.
    pub goal_weight: f32,
    pub goal: Vec3,
    pub goal_radius: f32,
    /// What the efficiency terms charge for rising above the start (for A*'s heuristic).
    pub climb: Climb,
    /// The penalty's minima per coarse cube with these weights, for the seed search's
    /// coarse bound (None: it reads them from `cells`).
    pub coarse_penalties: Option<CoarsePenalties>,
}

/// The part of the cost that rising above the start must pay, as lower bounds: with
/// Z = max(lift, 0), `potential` ≥ λ_eff Z² and, on the manifold, ΔqᵀGΔq ≥
/// (1 + (λ_eff + λ_up) Z²) Δz². A* turns these into a consistent heuristic for goals
/// above the start.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Climb {
    /// Grid-frame height (z) of the start, where lift is 0.
    pub base: f32,
    /// λ_eff: the potential holds at least this · Z².
    pub potential_weight: f32,
    /// λ_eff + λ_up on the manifold, 0 for `euclidean`.
    pub metric_weight: f32,
}

impl CostField {
    /// Evaluates the fields of `world` under `weights` (already adjusted by the variant).
    pub fn new(world: &WorldState, weights: &Weights, variant: Variant, goal: Vec3) -> CostField {
        Self::with_safety(
            world,
            &SafetyFields::new(world, weights, variant),
            None,
            weights,
            variant,
            goal,
        )
    }

    /// Like [`CostField::new`] with φ_obs/φ_haz (and their minima per coarse cube, from
    /// [`CubeMinima::penalties`]) already computed.
    pub fn with_safety(
        world: &WorldState,
        safety: &SafetyFields,
        minima: Option<&Arc<CubeMinima>>,
        weights: &Weights,
        variant: Variant,
        goal: Vec3,
    ) -> CostField {
        let mut field = CostField {
            cells: Vec::new(),
            goal_weight: 0.0,
            goal,
            goal_radius: 0.0,
            climb: Climb::default(),
            coarse_penalties: None,
        };
        field.update(world, safety, minima, weights, variant, goal);
        field
    }

    /// Re-evaluates the field in place (no allocation when the grid is unchanged): what
    /// a λ change costs.
    pub fn update(
        &mut self,
        world: &WorldState,
        safety: &SafetyFields,
        minima: Option<&Arc<CubeMinima>>,
        weights: &Weights,
        variant: Variant,
        goal: Vec3,
    ) {
        let manifold = variant.uses_manifold();
        let (safe_w, eff_w, up_w) = (weights.lambda_safe, weights.lambda_eff, weights.lambda_up);
        let unseen_w = weights.lambda_unseen;
        // The cells from voxel `first` on, as far as `out` reaches.
        let fill = |first: usize, out: &mut [[f32; 4]]| {
            let voxels = (safety.phi_obs[first..].iter())
                .zip(&safety.phi_haz[first..])
                .zip(&world.lift[first..])
                .zip(&world.occupied[first..])
                .zip(&world.unknown[first..]);
            for (cell, ((((&o, &h), &lift), &occupied), &unknown)) in out.iter_mut().zip(voxels) {
                let lift = lift.max(0.0);
                let eff = lift * lift;
                let unseen = if unknown { unseen_w } else { 0.0 };
                let pen = safe_w * (o + h) + eff_w * eff + unseen;
                let blocked = if occupied { f32::NAN } else { 0.0 };
                *cell = if manifold {
                    [1.0 + pen, up_w * eff, pen, blocked]
                } else {
                    [1.0, 0.0, pen, blocked]
                };
            }
        };
        // What every re-plan pays before its search, while the other core waits: large
        // grids fill their two halves at once (0.85 → 0.70 ms on the shelf's 0.4 M voxels,
        // 0.29 → 0.18 ms on the teaser's 0.15 M).
        let n = world.grid.len();
        self.cells.resize(n, [0.0; 4]);
        if n >= PARALLEL_CELLS && crate::parallel::cores() >= 2 {
            let (a, b) = self.cells.split_at_mut(n / 2);
            crate::parallel::side_by_side(|| fill(0, a), || fill(n / 2, b));
        } else {
            fill(0, &mut self.cells);
        }
        self.goal_weight = weights.lambda_goal;
        self.goal = goal;
        self.goal_radius = weights.goal_radius;
        self.climb = Climb {
            base: world.start_in_grid.z,
            potential_weight: eff_w,
            metric_weight: if manifold { eff_w + up_w } else { 0.0 },
        };
        self.coarse_penalties = None;
        if let Some(minima) = minima {
            self.carry_minima(minima, weights, variant);
        }
    }

    /// Carries the penalty `minima` per coarse cube of the world and safety fields this
    /// field was evaluated on, with `weights` and `variant` (its own).
    pub fn carry_minima(&mut self, minima: &Arc<CubeMinima>, weights: &Weights, variant: Variant) {
        self.coarse_penalties = Some(CoarsePenalties {
            minima: minima.clone(),
            safe_weight: weights.lambda_safe,
            eff_weight: weights.lambda_eff,
            manifold: variant.uses_manifold(),
        });
    }

    /// Marks `occupied` voxels in the [`BLOCKED`] lane (0 free, NaN occupied).
    pub fn block(&mut self, occupied: &[bool]) {
        for (c, &o) in self.cells.iter_mut().zip(occupied) {
            c[BLOCKED] = if o { f32::NAN } else { 0.0 };
        }
        // The minima were taken over the world's free voxels, not these.
        self.coarse_penalties = None;
    }

    /// One lane of the cells, for sampling (e.g. `grid.sample(&field.lane(POTENTIAL), p)`).
    pub fn lane(&self, lane: usize) -> Lane<'_> {
        Lane {
            cells: &self.cells,
            lane,
        }
    }

    /// d(q, G(g)): distance from a grid-frame point to the goal ball.
    #[inline]
    pub fn goal_distance(&self, q: &Vec3) -> f32 {
        ((q - self.goal).norm() - self.goal_radius).max(0.0)
    }

    /// The goal term λ_goal d(q, G(g))².
    #[inline]
    pub fn goal_term(&self, q: &Vec3) -> f32 {
        let d = self.goal_distance(q);
        self.goal_weight * d * d
    }
}
