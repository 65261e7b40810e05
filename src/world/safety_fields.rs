//! The constraint fields of the world (appendix "Constraint fields"), λ-free:
//!
//! - φ_obs(q) = exp(−(d_obs(q) − m_obs)/σ_obs)
//! - φ_haz(q) = r(q) · exp(−(d_haz(q) − m_haz)/σ_haz)
//!
//! They depend on the margins and falloffs, not on any λ; the planner's cost field
//! ([`crate::plan::cost_field`]) weighs them. Built from a [`WorldState`] in one pass over
//! the voxels: changing a margin or a falloff never recomputes a distance transform.

use crate::parallel::side_by_side;
use crate::scene::variant::Variant;
use crate::scene::weights::Weights;

use super::world_state::WorldState;

/// Grids from this many voxels on compute their fields on two cores (below, a thread
/// costs about what it saves).
const PARALLEL_VOXELS: usize = 1 << 17;

/// Exponents are clamped here so fields stay finite deep inside obstacles.
const MAX_EXPONENT: f32 = 12.0;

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

    /// Computes φ_obs and φ_haz on every voxel: an `exp` per voxel and field, 5.5 ms of
    /// every edit on one core at the bundled shelf's 0.4 M voxels, so large grids are
    /// split in two halves, one per core.
    pub fn new(world: &WorldState, weights: &Weights, variant: Variant) -> Self {
        let use_hazards = variant.uses_semantics();
        let n = world.grid.len();
        if n < PARALLEL_VOXELS || crate::parallel::cores() < 2 {
            let phi_obs = world.d_obs.iter().map(|&d| phi_obs(d, weights)).collect();
            let phi_haz = if use_hazards {
                (world.d_haz.iter().zip(&world.risk))
                    .map(|(&d, &r)| phi_haz(d, r, weights))
                    .collect()
            } else {
                vec![0.0; n]
            };
            return Self {
                key: Self::key(weights, variant),
                phi_obs,
                phi_haz,
            };
        }
        // The voxels from `first` on, as far as the slices reach.
        let fill = |first: usize, obs: &mut [f32], haz: &mut [f32]| {
            for (out, &d) in obs.iter_mut().zip(&world.d_obs[first..]) {
                *out = self::phi_obs(d, weights);
            }
            if use_hazards {
                let (d_haz, risk) = (&world.d_haz[first..], &world.risk[first..]);
                for ((out, &d), &r) in haz.iter_mut().zip(d_haz).zip(risk) {
                    *out = self::phi_haz(d, r, weights);
                }
            }
        };
        let (mut phi_obs, mut phi_haz) = (vec![0.0; n], vec![0.0; n]);
        let half = n / 2;
        let (obs_a, obs_b) = phi_obs.split_at_mut(half);
        let (haz_a, haz_b) = phi_haz.split_at_mut(half);
        side_by_side(|| fill(0, obs_a, haz_a), || fill(half, obs_b, haz_b));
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
