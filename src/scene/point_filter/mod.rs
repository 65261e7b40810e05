//! Point-map filters: which pixels of a real point map are trustworthy geometry.
//!
//! Monocular point maps (MoGe-2) and RGB-D frames are not clean renders (formats.md):
//! points at occlusion edges are interpolated between foreground and background and
//! float in mid-air ("flying pixels"), a few pixels are far off their true depth
//! (specular, dark, thin structures), and segmentation masks bleed 1–3 px onto their
//! surroundings. The world is built only from the pixels these filters keep; each
//! dropped pixel carries the reason ([`PointStatus`]) so the editor can show it.
//!
//! The steps, each with its parameter in [`PointFilters`] (part of the annotation):
//!
//! 1. **Local support** (`outliers`): a point needs at least `min_support` other valid
//!    points in its `(2·window_px+1)²` image window (3×3) whose depth is within `depth_tol`
//!    (relative) of its own. Isolated outliers have none; a surface, a cable or an
//!    edge-on laptop screen one pixel wide has neighbours along itself.
//! 2. **Occlusion edges** (`occlusion_edges`): MoGe's `depth_occlusion_edge_numpy`
//!    criterion on disparity (a pixel whose disparity exceeds its window's mean by
//!    `edge_tol` is a foreground edge, one below it a background edge; the edge band is
//!    where both, dilated by `edge_thickness_px`, meet), with two changes measured on
//!    noisy maps: the tolerance is relative depth (MoGe's 2/max(H, W) flags every pixel
//!    once a map has 0.5 % depth noise), and inside the band only the points behind the
//!    nearest supported surface are dropped. The nearest surface is real geometry — the
//!    rim of a cup, a cable, a table edge — while flying pixels and the far side lie
//!    behind it.
//! 3. **Object body** (needs the object): the moved object's body is its mask eroded by
//!    `object_erode_px` (less when that would leave too little); the eroded rim and a
//!    ring of `object_band_px` around the mask are neither object nor obstacle (mask
//!    bleed, eroded masks and small holes all fall there). Body points behind another
//!    body point of their edge window (by more than `depth_tol`) and points more than
//!    `object_depth_mads` robust deviations (MAD) from the body's median depth are
//!    dropped too: bleed onto what lies behind the silhouette.
//!
//! 4. **Depth smoothing** (`smooth_px`): per-pixel depth noise (0.5 % of depth is
//!    6 mm at 1.2 m) makes a table top centimetres thick and an object's box too big
//!    to rest on it. Each kept point moves along its ray to the mean disparity of the
//!    kept neighbours within `depth_tol` of its depth, `smooth_px` pixels along its row,
//!    then along its column (separable) — exact on planes (disparity is affine in the
//!    pixel coordinates there), and edge-preserving because other surfaces are outside
//!    the tolerance.
//!
//! Steps 1, 2 and 4 run streamed through bands of rows, one band per core
//! ([`streamed`]); step 3 works on the object's bounding box.
//!
//! Step 5, growing eroded hazard masks, works on roles and lives with them
//! ([`crate::world::roles::grow_hazards`]); its parameter is `hazard_grow_px`.

use std::sync::Arc;

use serde::{Deserialize, Serialize};

use crate::parallel::{bands_in_parallel, rows_in_parallel};

#[cfg(test)]
mod reference;
mod settings;
mod streamed;

pub use settings::PointFilters;

/// What the filters decided for one pixel.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
#[repr(u8)]
pub enum PointStatus {
    /// Used as geometry.
    Kept,
    /// Not a point: non-finite, outside MoGe's mask, or zero depth.
    Invalid,
    /// No neighbour at its depth: an isolated outlier.
    Outlier,
    /// Behind the nearest surface at an occlusion edge: a flying pixel.
    OcclusionEdge,
    /// On the moved object's mask rim or just outside it: neither object nor obstacle.
    ObjectRim,
    /// Labelled as the object but far from the object's depth (mask bleed).
    ObjectOutlier,
}

impl PointStatus {
    /// Whether the point is used as geometry.
    pub fn is_kept(self) -> bool {
        self == PointStatus::Kept
    }

    /// Why the point was dropped, for a hover read-out.
    pub fn reason(self) -> &'static str {
        match self {
            PointStatus::Kept => "kept",
            PointStatus::Invalid => "invalid point (non-finite, masked out or zero depth)",
            PointStatus::Outlier => "outlier: no neighbour at its depth",
            PointStatus::OcclusionEdge => {
                "flying pixel: behind the nearest surface at an occlusion edge"
            }
            PointStatus::ObjectRim => "object mask rim: neither object nor obstacle",
            PointStatus::ObjectOutlier => "labelled object but far from the object's depth",
        }
    }
}

/// Per-pixel filter result with counts.
#[derive(Clone, Debug, PartialEq)]
pub struct FilteredPoints {
    pub status: Vec<PointStatus>,
    /// The point map after depth smoothing (kept pixels moved along their rays; the
    /// others as given), scene frame; shared with the [`GeometryFilter`] it came from.
    pub points: Arc<Vec<[f32; 3]>>,
    /// Erosion actually used for the object body, pixels.
    pub object_erode_px: u32,
}

impl FilteredPoints {
    /// Number of pixels with `status`.
    pub fn count(&self, status: PointStatus) -> usize {
        self.status.iter().filter(|&&s| s == status).count()
    }

    /// Whether pixel `i` is used as geometry.
    pub fn kept(&self, i: usize) -> bool {
        self.status[i].is_kept()
    }
}

/// The object-independent filters (steps 1 and 2) over a `width`×`height` point map.
pub fn filter_geometry(
    points: &[[f32; 3]],
    valid: &[bool],
    width: usize,
    height: usize,
    settings: &PointFilters,
) -> Vec<PointStatus> {
    debug_assert_eq!(points.len(), width * height);
    let mut status = vec![PointStatus::Invalid; width * height];
    bands_in_parallel(&mut status, width, |rows, band| {
        streamed::geometry_band(points, valid, width, height, settings, rows, band)
    });
    status
}

/// Step 3: marks the object's rim, ring and depth outliers in `status`. Returns the
/// erosion used (reduced when the full one would leave under a third of the object's
/// kept points, or fewer than 12).
pub fn filter_object(
    status: &mut [PointStatus],
    points: &[[f32; 3]],
    label_map: &[u16],
    width: usize,
    height: usize,
    object: u16,
    settings: &PointFilters,
) -> u32 {
    // Work on the object's bounding box plus every window the steps reach: the same
    // result as on the whole image, at the cost of the object's size.
    let (mut x0, mut y0, mut x1, mut y1) = (usize::MAX, usize::MAX, 0, 0);
    for (i, &l) in label_map.iter().enumerate() {
        if l == object {
            let (x, y) = (i % width, i / width);
            x0 = x0.min(x);
            x1 = x1.max(x);
            y0 = y0.min(y);
            y1 = y1.max(y);
        }
    }
    if x0 > x1 {
        return 0;
    }
    let m = (settings.object_band_px + settings.edge_thickness_px.max(1) + 1) as usize;
    let (x0, y0) = (x0.saturating_sub(m), y0.saturating_sub(m));
    let (x1, y1) = ((x1 + m).min(width - 1), (y1 + m).min(height - 1));
    let (sw, sh) = (x1 - x0 + 1, y1 - y0 + 1);
    let at = |i: usize| (y0 + i / sw) * width + x0 + i % sw;
    let mut sub_status: Vec<PointStatus> = (0..sw * sh).map(|i| status[at(i)]).collect();
    let sub_points: Vec<[f32; 3]> = (0..sw * sh).map(|i| points[at(i)]).collect();
    let sub_labels: Vec<u16> = (0..sw * sh).map(|i| label_map[at(i)]).collect();
    let erode_px = filter_object_in(
        &mut sub_status,
        &sub_points,
        &sub_labels,
        sw,
        sh,
        object,
        settings,
    );
    for (i, st) in sub_status.into_iter().enumerate() {
        status[at(i)] = st;
    }
    erode_px
}

/// [`filter_object`] over a whole (cropped) image.
fn filter_object_in(
    status: &mut [PointStatus],
    points: &[[f32; 3]],
    label_map: &[u16],
    width: usize,
    height: usize,
    object: u16,
    settings: &PointFilters,
) -> u32 {
    let n = width * height;
    let mask: Vec<bool> = label_map.iter().map(|&l| l == object).collect();
    let kept_in = |m: &[bool], status: &[PointStatus]| {
        (0..n).filter(|&i| m[i] && status[i].is_kept()).count()
    };
    let total = kept_in(&mask, status);
    if total == 0 {
        return 0;
    }
    let mut erode_px = settings.object_erode_px;
    let interior = loop {
        let interior = erode(&mask, width, height, erode_px as usize);
        let k = kept_in(&interior, status);
        if erode_px == 0 || (3 * k >= total && k >= 12) {
            break interior;
        }
        erode_px -= 1;
    };
    let ring = dilate(&mask, width, height, settings.object_band_px as usize);
    for i in 0..n {
        if status[i].is_kept() && ring[i] && !interior[i] {
            status[i] = PointStatus::ObjectRim;
        }
    }
    // Body pixels behind another body pixel of their window: mask bleed onto what lies
    // behind the object's silhouette (and flying pixels under the object's label).
    let t = settings.edge_thickness_px.max(1) as i64;
    let tol = 1.0 + settings.depth_tol;
    let core: Vec<bool> = (0..n).map(|i| interior[i] && status[i].is_kept()).collect();
    let mut behind = Vec::new();
    for i in 0..n {
        if !core[i] {
            continue;
        }
        let (x, y) = ((i % width) as i64, (i / width) as i64);
        let zi = points[i][2];
        let mut near = zi;
        for yy in (y - t).max(0)..=(y + t).min(height as i64 - 1) {
            for xx in (x - t).max(0)..=(x + t).min(width as i64 - 1) {
                let j = yy as usize * width + xx as usize;
                if core[j] {
                    near = near.min(points[j][2]);
                }
            }
        }
        if zi > tol * near {
            behind.push(i);
        }
    }
    for i in behind {
        status[i] = PointStatus::ObjectOutlier;
    }
    if settings.object_depth_mads > 0.0 {
        let mut zs: Vec<f32> = (0..n)
            .filter(|&i| interior[i] && status[i].is_kept())
            .map(|i| points[i][2])
            .collect();
        if zs.len() >= 8 {
            let med = crate::math::median_in_place(&mut zs);
            let mut dev: Vec<f32> = zs.iter().map(|z| (z - med).abs()).collect();
            let mad = crate::math::median_in_place(&mut dev);
            let bound = settings.object_depth_mads * 1.4826 * mad + settings.depth_tol * med;
            for i in 0..n {
                if interior[i] && status[i].is_kept() && (points[i][2] - med).abs() > bound {
                    status[i] = PointStatus::ObjectOutlier;
                }
            }
        }
    }
    erode_px
}

/// The object-independent steps (1, 2 and 4) of one point map: computed once per scene
/// and setting, reused across object, goal, paint and λ edits.
#[derive(Clone, Debug, PartialEq)]
pub struct GeometryFilter {
    /// The settings' geometry part it was computed with ([`PointFilters::geometry_part`]).
    pub settings: PointFilters,
    pub status: Vec<PointStatus>,
    pub points: Arc<Vec<[f32; 3]>>,
    /// The object whose mask filter (step 3) `status` already holds, with the erosion it
    /// used: a point map reduced after filtering at full resolution is not filtered again.
    pub object_done: Option<(u16, u32)>,
}

impl GeometryFilter {
    /// Whether this filtering holds for `filters` (the same geometry part: the object
    /// and hazard settings do not change it). The one rule for reusing it.
    pub fn serves(&self, filters: &PointFilters) -> bool {
        self.settings == filters.geometry_part()
    }
}

impl PointFilters {
    /// The settings with the object-only ones zeroed: equal for two settings exactly
    /// when their [`GeometryFilter`]s are equal.
    pub fn geometry_part(&self) -> PointFilters {
        PointFilters {
            object_erode_px: 0,
            object_band_px: 0,
            object_depth_mads: 0.0,
            hazard_grow_px: 0,
            repair_radius_m: 0.0,
            ..*self
        }
    }
}

/// Steps 1, 2 and 4 over a `width`×`height` point map.
pub fn filter_scene_geometry(
    points: &[[f32; 3]],
    valid: &[bool],
    width: usize,
    height: usize,
    settings: &PointFilters,
) -> GeometryFilter {
    let status = filter_geometry(points, valid, width, height, settings);
    let smoothed = smooth_depth(points, &status, width, height, settings);
    GeometryFilter {
        object_done: None,
        settings: settings.geometry_part(),
        status,
        points: Arc::new(smoothed),
    }
}

/// Adds step 3 for `object` to a geometry filter of the same point map.
pub fn filter_object_with(
    geometry: &GeometryFilter,
    points: &[[f32; 3]],
    label_map: &[u16],
    width: usize,
    height: usize,
    object: Option<u16>,
    settings: &PointFilters,
) -> FilteredPoints {
    let mut status = geometry.status.clone();
    let object_erode_px = match (object, geometry.object_done) {
        (Some(id), Some((done, erode_px))) if id == done => erode_px,
        (Some(id), _) => filter_object(&mut status, points, label_map, width, height, id, settings),
        (None, _) => 0,
    };
    FilteredPoints {
        status,
        points: geometry.points.clone(),
        object_erode_px,
    }
}

/// All steps for a scene's point map; `object` adds step 3.
pub fn filter_points(
    points: &[[f32; 3]],
    valid: &[bool],
    label_map: &[u16],
    width: usize,
    height: usize,
    object: Option<u16>,
    settings: &PointFilters,
) -> FilteredPoints {
    let geometry = filter_scene_geometry(points, valid, width, height, settings);
    filter_object_with(
        &geometry, points, label_map, width, height, object, settings,
    )
}

/// Step 4: edge-preserving depth smoothing of the kept points (see the module docs).
pub fn smooth_depth(
    points: &[[f32; 3]],
    status: &[PointStatus],
    width: usize,
    height: usize,
    settings: &PointFilters,
) -> Vec<[f32; 3]> {
    let mut out = points.to_vec();
    if settings.smooth_px == 0 {
        return out;
    }
    bands_in_parallel(&mut out, width, |rows, band| {
        streamed::smooth_band(points, status, width, height, settings, rows, band)
    });
    out
}

/// Square dilation by `r` pixels (MoGe's 3×3 dilation `r` times), separable.
pub fn dilate(mask: &[bool], width: usize, height: usize, r: usize) -> Vec<bool> {
    if r == 0 {
        return mask.to_vec();
    }
    morph(mask, width, height, r, true)
}

/// Square erosion by `r` pixels; outside the image counts as outside the mask.
pub fn erode(mask: &[bool], width: usize, height: usize, r: usize) -> Vec<bool> {
    if r == 0 {
        return mask.to_vec();
    }
    morph(mask, width, height, r, false)
}

/// Separable running OR (`any`) or AND over `(2r+1)` windows along rows then columns;
/// the row pass with prefix counts (its cost does not grow with `r`), both passes row by
/// row.
fn morph(mask: &[bool], width: usize, height: usize, r: usize, any: bool) -> Vec<bool> {
    let full = 2 * r + 1;
    let decide = |ones: usize| {
        if any {
            ones > 0
        } else {
            // A window clipped by the border has outside pixels: not all set.
            ones == full
        }
    };
    let mut rows = vec![false; mask.len()];
    rows_in_parallel(&mut rows, width, |y, row| {
        let src = &mask[y * width..(y + 1) * width];
        let mut prefix = vec![0usize; width + 1];
        for x in 0..width {
            prefix[x + 1] = prefix[x] + src[x] as usize;
        }
        for (x, out) in row.iter_mut().enumerate() {
            let (a, b) = (x.saturating_sub(r), (x + r).min(width - 1));
            *out = decide(prefix[b + 1] - prefix[a]);
        }
    });
    let mut out = vec![false; mask.len()];
    rows_in_parallel(&mut out, width, |y, row| {
        let mut ones = vec![0usize; width];
        for yy in y.saturating_sub(r)..=(y + r).min(height - 1) {
            for (o, &v) in ones.iter_mut().zip(&rows[yy * width..(yy + 1) * width]) {
                *o += v as usize;
            }
        }
        for (o, &c) in row.iter_mut().zip(&ones) {
            *o = decide(c);
        }
    });
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A fronto-parallel wall at 2 m with a box at 1 m in the middle.
    fn wall_with_box(w: usize, h: usize) -> Vec<[f32; 3]> {
        (0..w * h)
            .map(|i| {
                let (x, y) = (i % w, i / w);
                let z = if (20..40).contains(&x) && (20..40).contains(&y) {
                    1.0
                } else {
                    2.0
                };
                [
                    (x as f32 - 30.0) * z / 100.0,
                    (y as f32 - 30.0) * z / 100.0,
                    z,
                ]
            })
            .collect()
    }

    #[test]
    fn clean_map_keeps_all_but_the_far_side_of_edges() {
        let (w, h) = (60, 60);
        let pts = wall_with_box(w, h);
        let valid = vec![true; w * h];
        let s = filter_geometry(&pts, &valid, w, h, &PointFilters::default());
        for (i, st) in s.iter().enumerate() {
            let (x, y) = ((i % w) as i64, (i / w) as i64);
            // Distance in pixels (Chebyshev) to the box [20, 40)².
            let gap = (20 - x).max(x - 39).max(20 - y).max(y - 39);
            if gap <= 0 {
                assert!(st.is_kept(), "box pixel ({x}, {y}) dropped");
            } else if gap > 2 * PointFilters::default().edge_thickness_px as i64 {
                assert!(st.is_kept(), "wall pixel ({x}, {y}) dropped");
            }
        }
    }

    #[test]
    fn flying_pixels_and_outliers_are_dropped() {
        let (w, h) = (60, 60);
        let mut pts = wall_with_box(w, h);
        // A flying column left of the box (between 1 m and 2 m) and an outlier.
        for y in 20..40 {
            let i = y * w + 19;
            let k = 1.5 / pts[i][2];
            pts[i] = pts[i].map(|c| c * k);
        }
        let o = 50 * w + 50;
        pts[o] = pts[o].map(|c| c * 0.6);
        let valid = vec![true; w * h];
        let s = filter_geometry(&pts, &valid, w, h, &PointFilters::default());
        assert_eq!(s[o], PointStatus::Outlier);
        for y in 21..39 {
            assert_ne!(s[y * w + 19], PointStatus::Kept, "row {y}");
            // The box's own edge is the near surface: kept.
            assert_eq!(s[y * w + 20], PointStatus::Kept, "row {y}");
        }
    }

    #[test]
    fn a_one_pixel_cable_survives() {
        let (w, h) = (60, 60);
        let mut pts = wall_with_box(w, h);
        for x in 0..w {
            let i = 10 * w + x;
            let k = 1.2 / pts[i][2];
            pts[i] = pts[i].map(|c| c * k);
        }
        let valid = vec![true; w * h];
        let s = filter_geometry(&pts, &valid, w, h, &PointFilters::default());
        for x in 0..w {
            assert_eq!(s[10 * w + x], PointStatus::Kept, "cable pixel {x}");
        }
    }

    /// The cropped object step equals the same step over the whole image.
    #[test]
    fn object_step_on_the_crop_equals_the_whole_image() {
        let (w, h) = (60, 60);
        let mut pts = wall_with_box(w, h);
        let labels: Vec<u16> = (0..w * h)
            .map(|i| {
                let (x, y) = (i % w, i / w);
                // The box's label bleeds 2 px onto the wall on its left.
                if (18..40).contains(&x) && (20..40).contains(&y) {
                    2
                } else {
                    1
                }
            })
            .collect();
        pts[25 * w + 30][2] = 1.5;
        let valid = vec![true; w * h];
        let f = PointFilters::default();
        let geometry = filter_geometry(&pts, &valid, w, h, &f);
        let mut cropped = geometry.clone();
        let mut whole = geometry.clone();
        let a = filter_object(&mut cropped, &pts, &labels, w, h, 2, &f);
        let b = filter_object_in(&mut whole, &pts, &labels, w, h, 2, &f);
        assert_eq!(a, b);
        assert_eq!(cropped, whole);
        assert!(cropped.contains(&PointStatus::ObjectRim));
    }

    #[test]
    fn row_bands_cover_every_row_once() {
        // Large enough for the bands (≥ 2^16 pixels), an odd height.
        let (w, h) = (300, 331);
        let mut out = vec![(0usize, 0usize); w * h];
        rows_in_parallel(&mut out, w, |y, row| {
            for (x, o) in row.iter_mut().enumerate() {
                o.0 += y;
                o.1 += x + 1;
            }
        });
        for (i, &(y, x)) in out.iter().enumerate() {
            assert_eq!((y, x), (i / w, i % w + 1));
        }
    }

    #[test]
    fn morphology_matches_brute_force() {
        let (w, h) = (13, 9);
        let mask: Vec<bool> = (0..w * h).map(|i| (i * 7919) % 5 == 0).collect();
        for r in 0..4usize {
            let d = dilate(&mask, w, h, r);
            let e = erode(&mask, w, h, r);
            for y in 0..h {
                for x in 0..w {
                    let (mut any, mut all) = (false, true);
                    for yy in y as i64 - r as i64..=y as i64 + r as i64 {
                        for xx in x as i64 - r as i64..=x as i64 + r as i64 {
                            let inside = xx >= 0 && yy >= 0 && xx < w as i64 && yy < h as i64;
                            let v = inside && mask[yy as usize * w + xx as usize];
                            any |= v;
                            all &= v;
                        }
                    }
                    assert_eq!(d[y * w + x], any);
                    assert_eq!(e[y * w + x], all);
                }
            }
        }
    }
}
