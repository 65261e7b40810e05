//! The λ-free penalty minima per coarse cube: what the seed search's coarse bound
//! ([`super::coarse_bound`]) needs of the cost field, computed once per world and safety
//! fields so that a λ change costs a pass over the cubes.

use std::sync::atomic::{AtomicBool, Ordering};

use crate::world::Grid;

/// Fine voxels per node spacing.
pub(super) const K: usize = 2;

/// No free voxel yet.
pub(super) const NONE: [f32; 2] = [f32::INFINITY; 2];

pub(super) fn min2(a: [f32; 2], b: [f32; 2]) -> [f32; 2] {
    [a[0].min(b[0]), a[1].min(b[1])]
}

/// Per cube, the least of two per-voxel values over the cube's free voxels (infinite
/// where it has none), cubes x fastest.
#[derive(Clone, Debug, Default)]
pub struct CubeMinima {
    /// Cubes per axis.
    pub(super) dims: [usize; 3],
    pub(super) min: Vec<[f32; 2]>,
}

impl CubeMinima {
    /// [least φ_obs + φ_haz, least max(lift, 0)²] per cube: the λ-free parts of the
    /// penalty, once per world and safety fields, so that a λ change needs only a pass
    /// over the cubes (and the search's helper thread never reads the cost field, which
    /// the next λ change rewrites: writing memory another core holds is slow).
    pub fn penalties(grid: &Grid, occupied: &[bool], phi: [&[f32]; 2], lift: &[f32]) -> Self {
        let never = AtomicBool::new(false);
        let row = |first: usize, out: &mut [[f32; 2]]| {
            let n = out.len();
            let (o, a, b, l) = (
                &occupied[first..][..n],
                &phi[0][first..][..n],
                &phi[1][first..][..n],
                &lift[first..][..n],
            );
            for ((((out, &o), &a), &b), &l) in out.iter_mut().zip(o).zip(a).zip(b).zip(l) {
                let l = l.max(0.0);
                *out = if o { NONE } else { [a + b, l * l] };
            }
        };
        Self::reduce(grid, row, &never).unwrap_or_default()
    }

    /// The minima of the values `row(first, out)` writes for the voxels of the row that
    /// starts at flat index `first` ([`NONE`] for a blocked voxel); None when `stop`
    /// ended it first.
    pub(super) fn reduce(
        grid: &Grid,
        values: impl Fn(usize, &mut [[f32; 2]]),
        stop: &AtomicBool,
    ) -> Option<Self> {
        let [nx, ny, nz] = grid.dims;
        let dims = node_dims(grid).map(|m| m - 1);
        let [cx, cy, cz] = dims;
        let mut min = vec![NONE; cx * cy * cz];
        if grid.is_empty() {
            return Some(Self { dims, min });
        }
        let mut layer = vec![NONE; cx * cy];
        let mut row = vec![NONE; cx];
        let mut voxels = vec![NONE; nx];
        // A voxel at a multiple of K is in two cubes along that axis (the one it starts
        // and the one it ends), else in one. Fine layers one at a time, each reduced over
        // x, then y, then into its cube layers.
        let cubes_of = |i: usize, cubes: usize| {
            let c = i / K;
            let below = (i.is_multiple_of(K) && c > 0).then(|| c - 1);
            [Some(c).filter(|&c| c < cubes), below]
                .into_iter()
                .flatten()
        };
        for z in 0..nz {
            if stop.load(Ordering::Relaxed) {
                return None;
            }
            layer.fill(NONE);
            for y in 0..ny {
                values((z * ny + y) * nx, &mut voxels);
                for (c, out) in row.iter_mut().enumerate() {
                    *out = voxels[K * c..=(K * c + K).min(nx - 1)]
                        .iter()
                        .fold(NONE, |m, &v| min2(m, v));
                }
                for cyi in cubes_of(y, cy) {
                    for (o, &r) in layer[cyi * cx..][..cx].iter_mut().zip(&row) {
                        *o = min2(*o, r);
                    }
                }
            }
            for k in cubes_of(z, cz) {
                for (o, &l) in min[k * cx * cy..][..cx * cy].iter_mut().zip(&layer) {
                    *o = min2(*o, l);
                }
            }
        }
        Some(Self { dims, min })
    }
}

/// The penalty's λ-free minima per cube with the weights of one cost field: how
/// [`CoarseBound`] gets its rates without reading the field's voxels.
#[derive(Clone, Debug)]
pub struct CoarsePenalties {
    pub minima: std::sync::Arc<CubeMinima>,
    /// λ_safe and λ_eff: penalty = λ_safe φ_safe + λ_eff max(lift, 0)².
    pub safe_weight: f32,
    pub eff_weight: f32,
    /// Whether the metric carries the penalty (iso = 1 + penalty), else iso = 1.
    pub manifold: bool,
}

/// Coarse nodes per axis for `grid`: node i covers fine voxel K·i, one spare node where
/// the last voxel lies between two.
pub(super) fn node_dims(grid: &Grid) -> [usize; 3] {
    grid.dims.map(|n| n.saturating_sub(1) / K + 2)
}
