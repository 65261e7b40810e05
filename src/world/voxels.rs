//! The voxel stage of the world build: where the point map's points fall in the grid,
//! the obstacle voxels (objects solid down to their support, supports as slabs), the
//! hazard voxels with their risk, and the lift field.

use super::body::BodyPixels;
use super::config::WorldConfig;
use super::grid::Grid;
use super::point_buckets::NO_CELL;
use crate::math::{Vec3, vec3};
use crate::parallel::rows_in_parallel;
use crate::scene::point_filter::FilteredPoints;
use crate::scene::{PointStatus, Role, Scene};

/// Where the point map's points go in the grid.
pub(super) struct VoxelCells {
    /// Per pixel: the voxel of its obstacle point, [`NO_CELL`] for none.
    pub(super) pixels: Vec<u32>,
    /// The extra points (grid frame) in the grid and their voxels.
    pub(super) extra: Vec<(Vec3, u32)>,
    /// Obstacle pixels whose point lies above the grid's top within its footprint: (pixel,
    /// column `i + j·nx`). What stands there is solid down to its support, into the grid.
    pub(super) above: Vec<(u32, u32)>,
}

/// The voxel of every kept point of the scene but the object's (and the other movable
/// things'), found in image bands over the cores (`rows_in_parallel`), and of the extra
/// points in the grid. Each side of the world marks its voxels from these in pixel order
/// (so nothing depends on the split).
pub(super) fn voxel_cells(
    scene: &Scene,
    filtered: &FilteredPoints,
    roles: &[Role],
    body: &BodyPixels,
    object: u16,
    grid: &Grid,
) -> VoxelCells {
    let rot = grid.grid_from_scene;
    let mut pixels = vec![NO_CELL; scene.valid.len()];
    rows_in_parallel(&mut pixels, scene.width, |y, row| {
        let pixels = y * scene.width..(y + 1) * scene.width;
        voxel_row(scene, filtered, roles, grid, object, pixels, row);
    });
    let above = above_the_grid(scene, filtered, roles, &pixels, object, grid);
    // The body's corrections: the trimmed pixels are the support's, the completed ones
    // the object's.
    for &i in &body.trimmed {
        pixels[i] = grid.flat_index_or(&(rot * vec3(filtered.points[i])), NO_CELL);
    }
    for &i in &body.completed {
        pixels[i] = NO_CELL;
    }
    let extra = scene
        .extra_points
        .iter()
        .map(|p| rot * vec3(*p))
        .map(|p| (p, grid.flat_index_or(&p, NO_CELL)))
        .filter(|&(_, c)| c != NO_CELL)
        .collect();
    VoxelCells {
        pixels,
        extra,
        above,
    }
}

crate::wide::with_avx2_copy! {
    /// One image row of [`voxel_cells`]: the voxel of each kept pixel's point that is not
    /// the object's (nor another movable thing's), [`NO_CELL`] elsewhere.
    fn voxel_row(
        scene: &Scene,
        filtered: &FilteredPoints,
        roles: &[Role],
        grid: &Grid,
        object: u16,
        pixels: std::ops::Range<usize>,
        out: &mut [u32],
    ) {
        let rot = grid.grid_from_scene;
        let inputs = scene.valid[pixels.clone()]
            .iter()
            .zip(&scene.label_map[pixels.clone()])
            .zip(&roles[pixels.clone()])
            .zip(&filtered.status[pixels.clone()])
            .zip(&filtered.points[pixels]);
        for (out, ((((&valid, &label), &role), &status), point)) in out.iter_mut().zip(inputs) {
            // Without a branch: which pixels are kept has no pattern to predict.
            let kept = valid
                & (label != object)
                & (role != Role::ManipulableObject)
                & (status == PointStatus::Kept);
            let c = grid.flat_index_or(&(rot * vec3(*point)), NO_CELL);
            *out = if kept { c } else { NO_CELL };
        }
    }
}

/// The kept obstacle pixels (not the object's, not another movable thing's) left out of
/// the grid because their point lies above its top, inside its footprint: (pixel,
/// column). A partition seen edge on from above shows only its top edge, higher than
/// the workspace: the rest of it is under that edge, down to the table.
fn above_the_grid(
    scene: &Scene,
    filtered: &FilteredPoints,
    roles: &[Role],
    pixels: &[u32],
    object: u16,
    grid: &Grid,
) -> Vec<(u32, u32)> {
    let rot = grid.grid_from_scene;
    let [nx, ny, nz] = grid.dims;
    let top = grid.origin.z + nz as f32 * grid.cell_m;
    let mut above = Vec::new();
    for (i, &c) in pixels.iter().enumerate() {
        // Cheapest first: most pixels out of the grid are walls, floor or the table.
        if c != NO_CELL
            || matches!(
                roles[i],
                Role::Background | Role::SupportSurface | Role::Target | Role::ManipulableObject
            )
            || !scene.valid[i]
            || scene.label_map[i] == object
            || filtered.status[i] != PointStatus::Kept
        {
            continue;
        }
        let q = rot * vec3(filtered.points[i]);
        let x = ((q.x - grid.origin.x) / grid.cell_m).floor();
        let y = ((q.y - grid.origin.y) / grid.cell_m).floor();
        if q.z >= top && x >= 0.0 && y >= 0.0 && (x as usize) < nx && (y as usize) < ny {
            above.push((i as u32, (y as usize * nx + x as usize) as u32));
        }
    }
    above
}

/// The voxels with obstacle points, objects solid down to their support below.
pub(super) fn obstacle_voxels(
    grid: &Grid,
    cells: &VoxelCells,
    roles: &[Role],
    config: &WorldConfig,
) -> Vec<bool> {
    let n = grid.len();
    let mut occupied = vec![false; n];
    // Supports and targets (what the object is put on or in: a shelf board, a bowl) are
    // surfaces with space under them; background is far.
    let solid = |role: Role| {
        config.solidify_objects
            && !matches!(role, Role::SupportSurface | Role::Target | Role::Background)
    };
    let mut solid_column = vec![false; n];
    let mut slab = vec![false; n];
    for (&c, &role) in cells.pixels.iter().zip(roles) {
        if c != NO_CELL {
            occupied[c as usize] = true;
            solid_column[c as usize] |= solid(role);
            slab[c as usize] |= role == Role::SupportSurface;
        }
    }
    for &(_, c) in &cells.extra {
        occupied[c as usize] = true;
        solid_column[c as usize] |= solid(Role::Obstacle);
    }
    // What stands above the grid reaches into it from its top layer, where it is solid.
    let top_layer = (grid.dims[2].max(1) - 1) * grid.dims[0] * grid.dims[1];
    for &(px, column) in &cells.above {
        if solid(roles[px as usize]) {
            let c = top_layer + column as usize;
            occupied[c] = true;
            solid_column[c] = true;
        }
    }
    if config.solidify_objects {
        extrude_down(grid, &mut occupied, &solid_column);
    }
    let slab_cells = (config.support_thickness_m.max(0.0) / grid.cell_m).round() as usize;
    if slab_cells > 0 {
        extrude_down_by(grid, &mut occupied, &slab, slab_cells);
    }
    occupied
}

/// Fills `cells` voxels below each `seed` voxel (a support's seen top: its slab).
pub(super) fn extrude_down_by(grid: &Grid, occ: &mut [bool], seed: &[bool], cells: usize) {
    let slab = grid.dims[0] * grid.dims[1];
    let nz = grid.dims[2];
    for k in (0..nz).rev() {
        for c in 0..slab {
            if !seed[k * slab + c] {
                continue;
            }
            for below in (k.saturating_sub(cells)..k).rev() {
                occ[below * slab + c] = true;
            }
        }
    }
}

/// Hazard risk per voxel (the largest of its points') and the hazard pixels (risk above
/// 0) in pixel order.
pub(super) fn hazard_voxels(
    grid: &Grid,
    cells: &[u32],
    roles: &[Role],
    risks: &[f32],
) -> (Vec<f32>, Vec<u32>) {
    let mut risk = vec![0f32; grid.len()];
    let mut pixels = Vec::new();
    for (i, ((&c, &role), &r)) in cells.iter().zip(roles).zip(risks).enumerate() {
        if c != NO_CELL && role.is_hazard() && r > 0.0 {
            risk[c as usize] = risk[c as usize].max(r);
            pixels.push(i as u32);
        }
    }
    (risk, pixels)
}

/// Height of every voxel centre above the start, metres (grid z is up).
pub(super) fn lift_field(grid: &Grid, start_z: f32) -> Vec<f32> {
    let slab = grid.dims[0] * grid.dims[1];
    let mut lift = vec![0f32; grid.len()];
    for (k, layer) in lift.chunks_mut(slab.max(1)).enumerate() {
        layer.fill(grid.center_in_grid([0, 0, k]).z - start_z);
    }
    lift
}

/// Fills each column below a solid (object) voxel down to the next occupied voxel: the
/// columns side by side, a layer at a time from the top (contiguous, vectorised; column
/// by column, each step was a slab away).
pub(super) fn extrude_down(grid: &Grid, occ: &mut [bool], solid: &[bool]) {
    let slab = grid.dims[0] * grid.dims[1];
    let mut filling = vec![false; slab];
    for (layer, solid) in occ.chunks_mut(slab).zip(solid.chunks(slab)).rev() {
        for ((f, o), &s) in filling.iter_mut().zip(layer).zip(solid) {
            // A solid voxel starts filling, an occupied one below it stops it.
            let fill = *f & !s & !*o;
            *f = s | (*f & !*o);
            *o |= fill;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn extrude_down_fills_each_column_from_a_solid_voxel_to_the_next_occupied_one() {
        let grid = Grid {
            dims: [5, 4, 9],
            cell_m: 0.1,
            origin: Vec3::zeros(),
            grid_from_scene: crate::math::Mat3::identity(),
        };
        // Column by column from the top, as the rule reads.
        let reference = |occ: &mut [bool], solid: &[bool]| {
            let [nx, ny, nz] = grid.dims;
            for j in 0..ny {
                for i in 0..nx {
                    let mut filling = false;
                    for k in (0..nz).rev() {
                        let idx = grid.index(i, j, k);
                        if solid[idx] {
                            filling = true;
                        } else if occ[idx] {
                            filling = false;
                        } else if filling {
                            occ[idx] = true;
                        }
                    }
                }
            }
        };
        let mut state = 0x0bad_5eed_u64;
        let mut coin = |percent: u64| {
            state = state
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1);
            (state >> 33) % 100 < percent
        };
        for (p_occ, p_solid) in [(5, 5), (20, 10), (40, 30), (70, 60), (0, 15)] {
            let mut occ: Vec<bool> = (0..grid.len()).map(|_| coin(p_occ)).collect();
            let solid: Vec<bool> = (0..grid.len()).map(|_| coin(p_solid)).collect();
            // Solid voxels are occupied ones (as the voxelisation marks them).
            for (o, &s) in occ.iter_mut().zip(&solid) {
                *o |= s;
            }
            let mut want = occ.clone();
            reference(&mut want, &solid);
            extrude_down(&grid, &mut occ, &solid);
            assert_eq!(occ, want, "occupied {p_occ} %, solid {p_solid} %");
        }
    }
}
