//! Space the camera does not see. A point map shows the first surface along each
//! camera ray; what lies behind it (the inside of a board, the back of a box, the far
//! side of a partition) is unknown, and planning through it is planning through whatever
//! may be there. Unknown space counts as occupied.
//!
//! A voxel is unseen when its centre lies behind the surface seen at its pixel by more
//! than the margin (one and a half voxels plus 2 % of the depth: the surface's own voxel
//! and its depth noise stay free to touch). The moved object's own pixels show no surface
//! here: what is behind them is the object itself. Nor is the box the object fills at
//! rest unseen: something hides part of the object, but the object is there.
//!
//! Space outside the view is *not* counted unseen: the table in front of the image's
//! bottom edge is where a path around a keyboard goes, and closing it forced the desk
//! layout's mug within 5 cm of the keyboard (`bench --robustness --layouts hard`: the
//! clean desk plan failed; bundled scenes at seed 11: 94.4 % either way).

use super::body::BodyPixels;
use super::grid::Grid;
use crate::math::Vec3;
use crate::parallel::rows_in_parallel;
use crate::scene::Scene;
use crate::scene::point_filter::FilteredPoints;

/// Relative depth noise a seen surface is allowed beyond its voxel.
const DEPTH_MARGIN: f32 = 0.02;

/// The depth (camera z) of the surface seen at every pixel: the kept points but the
/// moved object's (its label and the pixels its body took in); +∞ where no surface is
/// known (dropped points, the object).
pub fn seen_depth(
    scene: &Scene,
    filtered: &FilteredPoints,
    body: &BodyPixels,
    object: u16,
) -> Vec<f32> {
    let mut depth: Vec<f32> = (0..scene.label_map.len())
        .map(|i| {
            let seen = filtered.kept(i) && scene.label_map[i] != object;
            if seen {
                filtered.points[i][2]
            } else {
                f32::INFINITY
            }
        })
        .collect();
    for &i in &body.completed {
        depth[i] = f32::INFINITY;
    }
    for &i in &body.trimmed {
        depth[i] = filtered.points[i][2];
    }
    depth
}

/// The unseen voxels of `grid` given the `depth` seen at each pixel of `scene`.
pub fn unseen_voxels(grid: &Grid, scene: &Scene, depth: &[f32]) -> Vec<bool> {
    let k = scene.intrinsics;
    let (w, h) = (scene.width, scene.height);
    let margin = 1.5 * grid.cell_m;
    let scene_from_grid = grid.grid_from_scene.transpose();
    // Each voxel centre in the scene frame is `base + i·dx + j·dy + k·dz`.
    let base = scene_from_grid * grid.center_in_grid([0, 0, 0]);
    let step = |a: usize| {
        let mut e = Vec3::zeros();
        e[a] = grid.cell_m;
        scene_from_grid * e
    };
    let (dx, dy, dz) = (step(0), step(1), step(2));
    let [nx, ny, _] = grid.dims;
    let mut unseen = vec![false; grid.len()];
    // One grid row (fixed j, k) at a time, rows over the cores.
    rows_in_parallel(&mut unseen, nx, |row, out| {
        let (j, kk) = (row % ny, row / ny);
        let start = base + dy * j as f32 + dz * kk as f32;
        for (i, cell) in out.iter_mut().enumerate() {
            let p = start + dx * i as f32;
            *cell = match k.project(&p) {
                Some((u, v)) if u >= 0.0 && v >= 0.0 && u < w as f32 && v < h as f32 => {
                    let d = depth[v as usize * w + u as usize];
                    p.z > d + margin + DEPTH_MARGIN * d
                }
                _ => false,
            };
        }
    });
    unseen
}

/// Marks the voxels whose centres lie in the grid-frame box `lo`..`hi` seen (the box
/// the moved object fills at rest).
pub fn clear_box(grid: &Grid, unseen: &mut [bool], lo: &Vec3, hi: &Vec3) {
    for i in grid.voxels_in_box(lo, hi) {
        unseen[i] = false;
    }
}
