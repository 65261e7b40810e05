//! Space the camera does not see. A point map shows the first surface along each
//! camera ray; what lies behind it (the inside of a board, the back of a box, the far
//! side of a partition) is not known. It is not a wall of infinite depth either: what is
//! seen says how thick the thing behind a surface likely is.
//!
//! **The thickness prior.** Behind the surface seen at a pixel, space is likely occupied
//! for the thickness of what is seen there, and unknown beyond it:
//! - a support (a table top, a shelf board) is as thick as its slab
//!   (`WorldConfig::support_thickness_m`);
//! - any other labelled thing is about as deep as it is wide: the smaller of its visible
//!   extents across the image (x and y of the camera frame, 5th to 95th percentile of its
//!   kept points), or its visible extent in depth (z) where that is larger (a partition
//!   seen edge on shows its sides running away from the camera), within
//!   [`MIN_THICKNESS_M`]..[`MAX_THICKNESS_M`];
//! - background and unlabelled surfaces (walls, far things) get [`BACKGROUND_THICKNESS_M`].
//!
//! A voxel counts from the surface only past the noise band: one and a half voxels plus
//! [`DEPTH_MARGIN`] of the depth (the surface's own voxel and its depth noise stay free to
//! touch). [`Behind`] keeps, per voxel, how far behind its surface it lies in thicknesses:
//! up to 1 it is occupied (an obstacle voxel); beyond 1 it is unknown, which the planner
//! charges (λ_unseen in V) and reports, and never forbids.
//!
//! The moved object's own pixels show no surface here: what is behind them is the object
//! itself. Nor is the box the object fills at rest unseen: something hides part of the
//! object, but the object is there.
//!
//! Space outside the view is *not* counted unseen: the table in front of the image's
//! bottom edge is where a path around a keyboard goes, and closing it forced the desk
//! layout's mug within 5 cm of the keyboard (`bench --robustness --layouts hard`: the
//! clean desk plan failed; bundled scenes at seed 11: 94.4 % either way).

use super::body::BodyPixels;
use super::grid::Grid;
use crate::math::Vec3;
use crate::parallel::rows_in_parallel;
use crate::scene::point_filter::FilteredPoints;
use crate::scene::{Role, Scene};

/// Relative depth noise a seen surface is allowed beyond its voxel.
pub const DEPTH_MARGIN: f32 = 0.02;
/// The thinnest a labelled thing is taken to be behind its seen surface, metres.
pub const MIN_THICKNESS_M: f32 = 0.02;
/// The thickest, metres (a wall-sized thing seen face on is not a metre deep).
pub const MAX_THICKNESS_M: f32 = 0.30;
/// Background and unlabelled surfaces, metres.
pub const BACKGROUND_THICKNESS_M: f32 = 0.10;

/// What the camera sees at one pixel: the depth (camera z) of the surface there and the
/// thickness the thing seen there likely has behind it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Surface {
    /// +∞ where no surface is known (dropped points, the object).
    pub depth: f32,
    /// Metres.
    pub thickness: f32,
}

/// The surface seen at every pixel (one array: a voxel's projection reads both values
/// of its pixel at once).
pub struct SeenSurfaces {
    pub pixels: Vec<Surface>,
}
/// How far each voxel lies behind the surface seen at its pixel, in thicknesses of that
/// surface's prior ([`SeenSurfaces::thickness`]); 0 where it is not behind any (seen
/// free, outside the view, the object's own space).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Behind(pub Vec<f32>);

impl Behind {
    /// Occupied by the thickness prior scaled by `scale` (1: the prior itself).
    #[inline]
    pub fn occupied(&self, i: usize, scale: f32) -> bool {
        let r = self.0[i];
        r > 0.0 && r <= scale
    }

    /// Beyond the prior's thickness: unknown.
    #[inline]
    pub fn unknown(&self, i: usize) -> bool {
        self.0[i] > 1.0
    }

    /// The unknown voxels.
    pub fn unknown_voxels(&self) -> Vec<bool> {
        self.0.iter().map(|&r| r > 1.0).collect()
    }

    /// Marks the voxels whose centres lie in the grid-frame box `lo`..`hi` seen (the box
    /// the moved object fills at rest, the space a source video saw it move through).
    pub fn clear_box(&mut self, grid: &Grid, lo: &Vec3, hi: &Vec3) {
        for i in grid.voxels_in_box(lo, hi) {
            self.0[i] = 0.0;
        }
    }
}

/// The surfaces seen at every pixel: the kept points but the moved object's (its label
/// and the pixels its body took in), each with its thickness prior by its `roles`.
pub fn seen_surfaces(
    scene: &Scene,
    filtered: &FilteredPoints,
    roles: &[Role],
    body: &BodyPixels,
    object: u16,
    support_thickness_m: f32,
) -> SeenSurfaces {
    let widths = label_widths(scene, filtered, object);
    let support = support_thickness_m.max(MIN_THICKNESS_M);
    let thickness_of = |role: Role, label: u16| match role {
        Role::SupportSurface => support,
        Role::Background => BACKGROUND_THICKNESS_M,
        _ => widths
            .get(label as usize)
            .copied()
            .flatten()
            .unwrap_or(BACKGROUND_THICKNESS_M),
    };
    // One pass over the pixels (the world's hot path: every build).
    let mut pixels: Vec<Surface> = (filtered.status.iter())
        .zip(&scene.label_map)
        .zip(roles)
        .zip(filtered.points.iter())
        .map(|(((status, &label), &role), p)| Surface {
            depth: if status.is_kept() && label != object {
                p[2]
            } else {
                f32::INFINITY
            },
            thickness: thickness_of(role, label),
        })
        .collect();
    for &i in &body.completed {
        pixels[i].depth = f32::INFINITY;
    }
    for &i in &body.trimmed {
        pixels[i].depth = filtered.points[i][2];
    }
    SeenSurfaces { pixels }
}

/// Per label id: the smaller of its visible extents across the image (x and y, camera
/// frame, 5th..95th percentile of its kept points) or its extent in depth where larger,
/// clamped to the prior's range; `None`
/// for unlabelled points, the object and labels with too few points to say.
fn label_widths(scene: &Scene, filtered: &FilteredPoints, object: u16) -> Vec<Option<f32>> {
    // Every fourth pixel of each fourth row is plenty for a percentile.
    const STEP: usize = 4;
    let mut samples: Vec<(u16, [f32; 3])> = Vec::new();
    for y in (0..scene.height).step_by(STEP) {
        let row = y * scene.width..(y + 1) * scene.width;
        let labels = scene.label_map[row.clone()].iter();
        let status = filtered.status[row.clone()].iter();
        let points = filtered.points[row].iter();
        for ((&l, st), p) in labels.zip(status).zip(points).step_by(STEP) {
            if l != 0 && l != object && st.is_kept() {
                samples.push((l, *p));
            }
        }
    }
    // Grouped by label (a counting sort), each group's three coordinates in turn.
    let top = samples.iter().map(|s| s.0).max().unwrap_or(0) as usize;
    let mut first = vec![0usize; top + 2];
    for s in &samples {
        first[s.0 as usize + 1] += 1;
    }
    for l in 0..=top {
        first[l + 1] += first[l];
    }
    let mut next = first.clone();
    let mut coords = vec![[0f32; 3]; samples.len()];
    for (l, p) in &samples {
        coords[next[*l as usize]] = *p;
        next[*l as usize] += 1;
    }
    let mut axis = Vec::new();
    let mut extent = |group: &[[f32; 3]], a: usize| {
        // A couple of thousand samples place a 5th percentile within a few tenths of a
        // percent.
        axis.clear();
        axis.extend(
            group
                .iter()
                .step_by(group.len().div_ceil(2048))
                .map(|p| p[a]),
        );
        let lo = crate::math::quantile_in_place(&mut axis, 0.05);
        let hi = crate::math::quantile_in_place(&mut axis, 0.95);
        hi - lo
    };
    (0..=top)
        .map(|l| {
            let group = &coords[first[l]..first[l + 1]];
            (group.len() >= 8).then(|| {
                extent(group, 0)
                    .min(extent(group, 1))
                    .max(extent(group, 2))
                    .clamp(MIN_THICKNESS_M, MAX_THICKNESS_M)
            })
        })
        .collect()
}

/// How far each voxel of `grid` lies behind the surface `seen` at its pixel of `scene`
/// ([`Behind`]).
pub fn behind_surfaces(grid: &Grid, scene: &Scene, seen: &SeenSurfaces) -> Behind {
    let k = scene.intrinsics;
    let (w, h) = (scene.width as f32, scene.height as f32);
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
    let mut behind = vec![0f32; grid.len()];
    // One grid row (fixed j, k) at a time, rows over the cores.
    rows_in_parallel(&mut behind, nx, |row, out| {
        let (j, kk) = (row % ny, row / ny);
        let start = base + dy * j as f32 + dz * kk as f32;
        for (i, cell) in out.iter_mut().enumerate() {
            let p = start + dx * i as f32;
            let Some((u, v)) = k.project(&p) else {
                continue;
            };
            if !(u >= 0.0 && v >= 0.0 && u < w && v < h) {
                continue;
            }
            let s = seen.pixels[v as usize * scene.width + u as usize];
            let past = p.z - (s.depth * (1.0 + DEPTH_MARGIN) + margin);
            // `past` is −∞ (never behind) where no surface is known.
            if past > 0.0 {
                *cell = (past / s.thickness).max(f32::MIN_POSITIVE);
            }
        }
    });
    Behind(behind)
}
