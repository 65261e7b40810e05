//! The distance fields of the world: the obstacle side (C-space occupancy by the body's
//! box, signed distance d_obs) and the hazard side (spill column, C-space dilation,
//! distance d_haz and the nearest hazard's risk).

use std::time::Instant;

use super::config::WorldConfig;
use super::dilation::{dilate_any, dilate_max};
use super::edt::{edt, edt_to_other_side};
use super::grid::Grid;
use super::point_buckets::PointBuckets;
use crate::math::Vec3;

/// The obstacle side of the world: the obstacle voxels, C-space occupancy and its
/// signed distance.
pub(super) struct ObstacleSide {
    pub(super) voxels: Vec<bool>,
    pub(super) behind: super::unseen::Behind,
    /// C-space unknown (the body overlaps space beyond the thickness prior).
    pub(super) unknown: Vec<bool>,
    pub(super) occupied: Vec<bool>,
    pub(super) d_obs: Vec<f32>,
    pub(super) ms: f64,
    pub(super) reused: bool,
}

/// The obstacle `voxels` and how far behind the seen surfaces every voxel lies (marked
/// here) → C-space dilation by the body → signed
/// distance; the unknown voxels' C-space dilation.
/// C-space occupancy and distance are functions of the obstacle voxels, the grid, the
/// body box and the settings: the world `reusable` finds for the voxels (all of them the
/// same: a hazard stroke off the obstacles, a risk change) gives its own.
pub(super) fn obstacle_side<'p>(
    grid: &Grid,
    voxels: impl FnOnce() -> (Vec<bool>, super::unseen::Behind),
    windows: [(i64, i64); 3],
    reusable: impl FnOnce(&[bool]) -> Option<(&'p [bool], &'p [f32])>,
    threads: usize,
) -> ObstacleSide {
    let t = Instant::now();
    let (obstacle_voxel, behind) = voxels();
    let unknown = unknown_cspace(grid, &behind, windows);
    let reusable = reusable(&obstacle_voxel);
    let (occupied, d_obs) = match reusable {
        Some((occupied, d_obs)) => (occupied.to_vec(), d_obs.to_vec()),
        None => {
            let occupied = dilate_any(grid.dims, &obstacle_voxel, windows);
            let d_obs = signed_obstacle_distance(grid, &occupied, threads);
            (occupied, d_obs)
        }
    };
    ObstacleSide {
        voxels: obstacle_voxel,
        behind,
        unknown,
        occupied,
        d_obs,
        ms: t.elapsed().as_secs_f64() * 1e3,
        reused: reusable.is_some(),
    }
}

/// Where the body overlaps unknown space: the unknown voxels of `behind` dilated by the
/// body's C-space `windows` (none marked: no work).
fn unknown_cspace(
    grid: &Grid,
    behind: &super::unseen::Behind,
    windows: [(i64, i64); 3],
) -> Vec<bool> {
    let unknown = behind.unknown_voxels();
    if unknown.iter().any(|&u| u) {
        dilate_any(grid.dims, &unknown, windows)
    } else {
        unknown
    }
}

/// The hazard side of the world: distance to the C-hazards, the nearest one's risk, the
/// hazard points.
pub(super) struct HazardSide {
    pub(super) d_haz: Vec<f32>,
    pub(super) risk: Vec<f32>,
    pub(super) points: PointBuckets,
    pub(super) ms: f64,
    /// Hazard voxels marked (before the spill column and the dilation).
    pub(super) marked: u64,
    /// Cells the hazard distance transform computed (0 without hazards).
    pub(super) transform_cells: u64,
}

/// Hazard risk per voxel and the hazard pixels (`voxels`, marked here) → spill column
/// (when the object carries liquid) → C-space dilation by the body → distance and
/// nearest risk; the hazard pixels' `points`.
pub(super) fn hazard_side(
    grid: &Grid,
    voxels: impl FnOnce() -> (Vec<f32>, Vec<u32>),
    points: impl FnOnce(&[u32]) -> PointBuckets,
    spill_m: f32,
    windows: [(i64, i64); 3],
    threads: usize,
) -> HazardSide {
    let t = Instant::now();
    let (mut hazard_risk, hazard_pixels) = voxels();
    let marked = hazard_risk.iter().filter(|&&r| r > 0.0).count() as u64;
    if spill_m > 0.0 {
        extrude_up(
            grid,
            &mut hazard_risk,
            (spill_m / grid.cell_m).round() as usize,
        );
    }
    let hazard_c = dilate_max(grid.dims, &hazard_risk, windows);
    let (d_haz, risk) = hazard_distance(grid, &hazard_c, threads);
    HazardSide {
        d_haz,
        risk,
        points: points(&hazard_pixels),
        ms: t.elapsed().as_secs_f64() * 1e3,
        marked,
        transform_cells: if marked > 0 { grid.len() as u64 } else { 0 },
    }
}

/// The C-space windows of the body box, in cells per axis: centroid q is blocked by
/// obstacle voxel o when o − q ∈ [body_min (bottom raised by the contact tolerance),
/// body_max]. Conservative by a cell: obstacle points lie anywhere in their voxel and
/// the centroid anywhere in its own, so the body never overlaps more than the contact
/// tolerance.
pub(super) fn body_windows(
    grid: &Grid,
    body_min: Vec3,
    body_max: Vec3,
    config: &WorldConfig,
) -> [(i64, i64); 3] {
    let tol = config.contact_tolerance_m.max(0.0);
    let dil_min = Vec3::new(body_min.x, body_min.y, (body_min.z + tol).min(0.0));
    let window = |a: usize| -> (i64, i64) {
        let lo = (dil_min[a] / grid.cell_m - 0.5).floor() as i64;
        let hi = (body_max[a] / grid.cell_m + 0.5).ceil() as i64;
        (lo, hi)
    };
    [window(0), window(1), window(2)]
}

/// Signed distance to the C-obstacles, metres: positive outside (to the nearest
/// occupied voxel's face), negative inside (to the nearest free one), 1000 when the grid
/// has no obstacle.
pub(super) fn signed_obstacle_distance(grid: &Grid, occupied: &[bool], threads: usize) -> Vec<f32> {
    let to_other_side = edt_to_other_side(grid.dims, occupied, threads);
    let (cell, half) = (grid.cell_m, 0.5 * grid.cell_m);
    occupied
        .iter()
        .zip(&to_other_side)
        .map(|(&occ, &sq)| {
            // Selects rather than branches, so the loop is vectorised.
            let d = sq.sqrt() * cell - half;
            let outside = if sq.is_finite() { d } else { 1.0e3 };
            if occ { -d.max(0.0) } else { outside }
        })
        .collect()
}

/// Distance to the C-hazards (metres, ∞ without hazards) and the risk of the nearest one.
pub(super) fn hazard_distance(
    grid: &Grid,
    hazard_c: &[f32],
    threads: usize,
) -> (Vec<f32>, Vec<f32>) {
    let n = grid.len();
    let site: Vec<bool> = hazard_c.iter().map(|&r| r > 0.0).collect();
    let Some(first) = hazard_c.iter().copied().find(|&r| r > 0.0) else {
        return (vec![f32::INFINITY; n], vec![0.0; n]);
    };
    // One risk everywhere (a single hazard, or several alike): the nearest hazard's risk
    // is that one wherever a hazard is reachable, and the feature transform is not needed.
    let uniform = hazard_c.iter().all(|&r| r <= 0.0 || r == first);
    let dt = edt(grid.dims, &site, !uniform, threads);
    let half = 0.5 * grid.cell_m;
    let d = dt
        .sq_dist
        .iter()
        .map(|&s| (s.sqrt() * grid.cell_m - half).max(0.0))
        .collect();
    let r = match dt.nearest {
        Some(nearest) => nearest
            .iter()
            .map(|&j| {
                if j == super::edt::NO_SITE {
                    0.0
                } else {
                    hazard_c[j as usize]
                }
            })
            .collect(),
        None => dt
            .sq_dist
            .iter()
            .map(|s| if s.is_finite() { first } else { 0.0 })
            .collect(),
    };
    (d, r)
}

/// Spreads each hazard voxel's risk up to `cells` voxels above it (the spill column).
pub(super) fn extrude_up(grid: &Grid, risk: &mut [f32], cells: usize) {
    let [nx, ny, nz] = grid.dims;
    for j in 0..ny {
        for i in 0..nx {
            let mut carry = 0f32;
            let mut left = 0usize;
            for k in 0..nz {
                let idx = grid.index(i, j, k);
                if risk[idx] > 0.0 {
                    carry = carry.max(risk[idx]);
                    left = cells;
                } else if left > 0 {
                    risk[idx] = carry;
                    left -= 1;
                } else {
                    carry = 0.0;
                }
            }
        }
    }
}
