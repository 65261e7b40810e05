//! The constraint fields and the cost they induce (appendix "Constraint fields"):
//!
//! - φ_obs(q) = exp(−(d_obs(q) − m_obs)/σ_obs)
//! - φ_haz(q) = r(q) · exp(−(d_haz(q) − m_haz)/σ_haz)
//! - φ_safe = φ_obs + φ_haz,  φ_eff(q) = max((q − q_s)·a, 0)²
//! - G(q) = (1 + λ_safe φ_safe + λ_eff φ_eff) I + λ_up φ_eff a aᵀ  — stored as the two
//!   scalars iso = 1 + λ_safe φ_safe + λ_eff φ_eff and up = λ_up φ_eff (a = grid z)
//! - V(q) = λ_goal d(q, G(g))² + λ_safe φ_safe + λ_eff φ_eff — the λ_goal term is
//!   analytic (a ball), the rest is stored as the potential.
//!
//! The three stored fields are interleaved per voxel with an occupancy lane, so the seed
//! search reads a voxel in one load and a λ change writes one array.
//!
//! Built from a [`WorldState`] in one pass over the voxels: changing a λ, a margin or a
//! falloff never recomputes a distance transform.

use crate::math::Vec3;
use crate::scene::variant::Variant;
use crate::scene::weights::Weights;

use super::grid::Lane;
use super::world_state::WorldState;

/// Exponents are clamped here so fields stay finite deep inside obstacles.
const MAX_EXPONENT: f32 = 12.0;

/// Lanes of [`CostField::cells`]: the isotropic metric factor 1 + λ_safe φ_safe +
/// λ_eff φ_eff (1 for `euclidean`)…
pub const ISO: usize = 0;
/// … the extra metric along up, λ_up φ_eff (0 for `euclidean`)…
pub const UP: usize = 1;
/// … the potential without the goal term, λ_safe φ_safe + λ_eff φ_eff…
pub const POTENTIAL: usize = 2;
/// … and 0 on free voxels, NaN on occupied ones (a sum over voxels that include an
/// occupied one is NaN: how the seed search rules out moves through obstacles).
pub const BLOCKED: usize = 3;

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

/// φ_obs for a signed distance.
#[inline]
pub fn phi_obs(d_obs: f32, w: &Weights) -> f32 {
    (-(d_obs - w.m_obs) / w.sigma_obs).min(MAX_EXPONENT).exp()
}

/// φ_haz for a distance and risk.
#[inline]
pub fn phi_haz(d_haz: f32, risk: f32, w: &Weights) -> f32 {
    if risk <= 0.0 || !d_haz.is_finite() {
        return 0.0;
    }
    risk * (-(d_haz - w.m_haz) / w.sigma_haz).min(MAX_EXPONENT).exp()
}

/// φ_obs and φ_haz per voxel: they depend on the margins and falloffs but not on any λ,
/// so a λ change re-weights them without a single `exp`.
#[derive(Clone, Debug)]
pub struct SafetyFields {
    /// (m_obs, σ_obs, m_haz, σ_haz, semantics on) they were computed for.
    pub key: (u32, u32, u32, u32, bool),
    pub phi_obs: Vec<f32>,
    pub phi_haz: Vec<f32>,
}

impl SafetyFields {
    fn key(weights: &Weights, variant: Variant) -> (u32, u32, u32, u32, bool) {
        (
            weights.m_obs.to_bits(),
            weights.sigma_obs.to_bits(),
            weights.m_haz.to_bits(),
            weights.sigma_haz.to_bits(),
            variant.uses_semantics(),
        )
    }

    /// Computes φ_obs and φ_haz on every voxel.
    pub fn new(world: &WorldState, weights: &Weights, variant: Variant) -> Self {
        let use_hazards = variant.uses_semantics();
        let phi_obs = world.d_obs.iter().map(|&d| phi_obs(d, weights)).collect();
        let phi_haz = if use_hazards {
            world
                .d_haz
                .iter()
                .zip(&world.risk)
                .map(|(&d, &r)| phi_haz(d, r, weights))
                .collect()
        } else {
            vec![0.0; world.grid.len()]
        };
        Self {
            key: Self::key(weights, variant),
            phi_obs,
            phi_haz,
        }
    }

    /// Whether these fields fit `weights` and `variant`.
    pub fn fits(&self, weights: &Weights, variant: Variant) -> bool {
        self.key == Self::key(weights, variant)
    }
}

impl CostField {
    /// Evaluates the fields of `world` under `weights` (already adjusted by the variant).
    pub fn new(world: &WorldState, weights: &Weights, variant: Variant, goal: Vec3) -> CostField {
        Self::with_safety(
            world,
            &SafetyFields::new(world, weights, variant),
            weights,
            variant,
            goal,
        )
    }

    /// Like [`CostField::new`] with φ_obs/φ_haz already computed.
    pub fn with_safety(
        world: &WorldState,
        safety: &SafetyFields,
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
        };
        field.update(world, safety, weights, variant, goal);
        field
    }

    /// Re-evaluates the field in place (no allocation when the grid is unchanged): what
    /// a λ change costs.
    pub fn update(
        &mut self,
        world: &WorldState,
        safety: &SafetyFields,
        weights: &Weights,
        variant: Variant,
        goal: Vec3,
    ) {
        let manifold = variant.uses_manifold();
        let (safe_w, eff_w, up_w) = (weights.safe, weights.eff, weights.up);
        let cells = safety
            .phi_obs
            .iter()
            .zip(&safety.phi_haz)
            .zip(&world.lift)
            .zip(&world.occupied)
            .map(|(((&o, &h), &lift), &occupied)| {
                let lift = lift.max(0.0);
                let eff = lift * lift;
                let pen = safe_w * (o + h) + eff_w * eff;
                let blocked = if occupied { f32::NAN } else { 0.0 };
                if manifold {
                    [1.0 + pen, up_w * eff, pen, blocked]
                } else {
                    [1.0, 0.0, pen, blocked]
                }
            });
        self.cells.clear();
        self.cells.extend(cells);
        self.goal_weight = weights.goal;
        self.goal = goal;
        self.goal_radius = weights.goal_radius;
        self.climb = Climb {
            base: world.start.z,
            potential_weight: eff_w,
            metric_weight: if manifold { eff_w + up_w } else { 0.0 },
        };
    }

    /// Marks `occupied` voxels in the [`BLOCKED`] lane (0 free, NaN occupied).
    pub fn block(&mut self, occupied: &[bool]) {
        for (c, &o) in self.cells.iter_mut().zip(occupied) {
            c[BLOCKED] = if o { f32::NAN } else { 0.0 };
        }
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
