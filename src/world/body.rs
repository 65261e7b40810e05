//! The moved object's body as the world sees it: the pixels of its mask that the
//! point-map filters kept, corrected from the geometry where segmentation is wrong.
//!
//! 1. **The support it rests on**: the commonest height (grid z, along up) of the kept
//!    points in a ring around the mask, at or a little below the body's lowest point.
//!    The body's bottom is that height: the object stands on its support even where its
//!    lowest rim was filtered or never seen.
//! 2. **Trimmed**: mask pixels at the support's height (a cast shadow or mask bleed
//!    onto the support) are the support, not the object; they stay in the world as the
//!    support's surface (unless that would leave less than half the mask: a flat object).
//! 3. **Completed**: unlabelled pixels joined to the mask over continuous depth, above the
//!    support, within the object's reach (an under-segmented mask misses a side of the
//!    object) are the object's, never an obstacle fused to it.

use crate::math::{Mat3, Vec3, quantile_in_place, vec3};
use crate::scene::PointFilters;
use crate::scene::PointStatus;
use crate::scene::Scene;
use crate::scene::point_filter::FilteredPoints;

/// Height band above the support that counts as the support itself, metres: three times
/// the support's own height noise, at least this (a 1.2 cm knife keeps most of its
/// points) and at most [`MAX_SUPPORT_BAND_M`].
const SUPPORT_BAND_M: f32 = 0.006;
const MAX_SUPPORT_BAND_M: f32 = 0.025;

/// The support under the object: its height (grid z) and the band above it that is
/// still its surface.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Support {
    pub height: f32,
    pub band: f32,
}

/// How far below the body's lowest point a support is looked for, metres.
const SUPPORT_BELOW_M: f32 = 0.06;

/// Depth step between neighbours that still joins a completed pixel to the body: a
/// fraction of the depth plus a constant (noise), like the segment grower's.
const DEPTH_STEP: f32 = 0.02;
const DEPTH_STEP_M: f32 = 0.005;

/// The body's pixels and what the geometry changed about them.
#[derive(Clone, Debug, Default)]
pub struct BodyPixels {
    /// Pixels of the body, increasing.
    pub pixels: Vec<usize>,
    /// The support the object rests on, when one was found.
    pub support: Option<Support>,
    /// Mask pixels at the support's height: the support's surface, not the object.
    pub trimmed: Vec<usize>,
    /// Unlabelled pixels joined to the body.
    pub completed: Vec<usize>,
}

/// The body of `object` in `scene` after the point-map filters (`filtered`), heights
/// taken along grid z (`grid_from_scene`); with the `filters`' `body_from_geometry` off,
/// the mask's kept pixels as they are.
pub fn body_pixels(
    scene: &Scene,
    filtered: &FilteredPoints,
    object: u16,
    grid_from_scene: Mat3,
    filters: &PointFilters,
) -> BodyPixels {
    let masked: Vec<usize> = (0..scene.label_map.len())
        .filter(|&i| scene.label_map[i] == object && scene.valid[i])
        .collect();
    let kept: Vec<usize> = masked
        .iter()
        .copied()
        .filter(|&i| filtered.kept(i))
        .collect();
    // A tiny object the filters left nothing of: every valid pixel, as they are.
    if kept.is_empty() || !filters.body_from_geometry {
        let pixels = if kept.is_empty() { masked } else { kept };
        return BodyPixels {
            pixels,
            ..Default::default()
        };
    }
    let height = |i: usize| (grid_from_scene * vec3(filtered.points[i])).z;
    let mut heights: Vec<f32> = kept.iter().map(|&i| height(i)).collect();
    // The 2nd percentile: one stray point is not the bottom.
    let lowest = quantile_in_place(&mut heights, 0.02);
    // Between the kept object pixels and the kept pixels around them lie the mask's
    // eroded rim and the ring the filters drop around the mask.
    let rim_px = (filtered.object_erode_px + filters.object_band_px) as usize;
    let rest = rest_height(scene, filtered, object, (&kept, rim_px), lowest, &height);
    let mut body = BodyPixels {
        pixels: kept,
        support: rest,
        ..Default::default()
    };
    let Some(support) = rest else {
        return body;
    };
    let (on_support, above): (Vec<usize>, Vec<usize>) = body
        .pixels
        .iter()
        .partition(|&&i| height(i) < support.height + support.band);
    if !on_support.is_empty() && above.len() * 2 >= body.pixels.len() {
        body.trimmed = on_support;
        body.pixels = above;
    }
    body.completed = complete(
        scene,
        filtered,
        &body.pixels,
        &masked,
        support,
        grid_from_scene,
    );
    if !body.completed.is_empty() {
        body.pixels.extend_from_slice(&body.completed);
        body.pixels.sort_unstable();
    }
    body
}

/// The mask's bounding box in pixels, grown by `r` and clipped to the image.
fn bounding_box(scene: &Scene, pixels: &[usize], r: usize) -> [usize; 4] {
    let w = scene.width;
    let (mut x0, mut y0, mut x1, mut y1) = (usize::MAX, usize::MAX, 0, 0);
    for &i in pixels {
        let (x, y) = (i % w, i / w);
        x0 = x0.min(x);
        y0 = y0.min(y);
        x1 = x1.max(x);
        y1 = y1.max(y);
    }
    [
        x0.saturating_sub(r),
        y0.saturating_sub(r),
        (x1 + r).min(w - 1),
        (y1 + r).min(scene.height - 1),
    ]
}

/// The support under the object: the densest 5 mm height bin of the kept non-object
/// points within a few pixels of the mask past the `rim_px` the filters drop between the
/// body's `pixels` and their surroundings, between [`SUPPORT_BELOW_M`] below the body's
/// `lowest` point and 2 cm above it; the median of that bin and its neighbours.
fn rest_height(
    scene: &Scene,
    filtered: &FilteredPoints,
    object: u16,
    (pixels, rim_px): (&[usize], usize),
    lowest: f32,
    height: &impl Fn(usize) -> f32,
) -> Option<Support> {
    let w = scene.width;
    // Past the filtered rim just outside the mask, by a few pixels: at 320×240 the rim
    // (3 px eroded, 3 px dropped) is wider than a fiftieth of the image, and a support
    // looked for inside it was never found (the object ended 2 cm into the table).
    let r = (scene.width.max(scene.height) / 50)
        .clamp(6, 48)
        .max(rim_px + 3);
    let [x0, y0, x1, y1] = bounding_box(scene, pixels, r);
    let (bw, bh) = (x1 - x0 + 1, y1 - y0 + 1);
    let mut near = vec![false; bw * bh];
    for &i in pixels {
        let (x, y) = (i % w - x0, i / w - y0);
        for yy in y.saturating_sub(r)..=(y + r).min(bh - 1) {
            near[yy * bw + x.saturating_sub(r)..=yy * bw + (x + r).min(bw - 1)].fill(true);
        }
    }
    const BIN: f32 = 0.005;
    let lo = lowest - SUPPORT_BELOW_M;
    let bins = ((SUPPORT_BELOW_M + 0.02) / BIN).ceil() as usize;
    let mut hist = vec![0usize; bins];
    let mut heights = Vec::new();
    for yy in 0..bh {
        for xx in 0..bw {
            let i = (y0 + yy) * w + x0 + xx;
            if !near[yy * bw + xx] || scene.label_map[i] == object {
                continue;
            }
            if !scene.valid[i] || !filtered.kept(i) {
                continue;
            }
            let h = height(i);
            let b = ((h - lo) / BIN).floor();
            if b >= 0.0 && (b as usize) < bins {
                hist[b as usize] += 1;
                heights.push(h);
            }
        }
    }
    // The densest bin of three (noise spreads a support over a few).
    let (best, count) = (0..bins)
        .map(|b| {
            (
                b,
                hist[b.saturating_sub(1)..(b + 2).min(bins)]
                    .iter()
                    .sum::<usize>(),
            )
        })
        .max_by_key(|&(b, c)| (c, b))?;
    if count < 12 {
        return None;
    }
    let centre = lo + (best as f32 + 0.5) * BIN;
    let mut band: Vec<f32> = heights
        .into_iter()
        .filter(|h| (h - centre).abs() <= 0.02)
        .collect();
    let rest = quantile_in_place(&mut band, 0.5);
    let mut spread: Vec<f32> = band.iter().map(|h| (h - rest).abs()).collect();
    let sigma = 1.4826 * quantile_in_place(&mut spread, 0.5);
    Some(Support {
        height: rest,
        band: (3.0 * sigma).clamp(SUPPORT_BAND_M, MAX_SUPPORT_BAND_M),
    })
}

/// Unlabelled pixels joined to the mask (`masked`, its filtered rim included) over
/// 4-neighbours with continuous depth, above the support (`rest` + the band), whose
/// points lie within the reach of the body's box (`pixels`), sideways and in depth (so a
/// growth never runs over a whole unlabelled table, nor down a flying edge).
fn complete(
    scene: &Scene,
    filtered: &FilteredPoints,
    pixels: &[usize],
    masked: &[usize],
    support: Support,
    grid_from_scene: Mat3,
) -> Vec<usize> {
    if pixels.is_empty() {
        return Vec::new();
    }
    let w = scene.width;
    let at = |i: usize| grid_from_scene * vec3(filtered.points[i]);
    let (mut lo, mut hi) = (Vec3::repeat(f32::INFINITY), Vec3::repeat(f32::NEG_INFINITY));
    for &i in pixels {
        let p = at(i);
        lo = lo.inf(&p);
        hi = hi.sup(&p);
    }
    // A mask missing up to a third of the object misses at most half the box's size on
    // a side.
    let reach = (0.5 * (hi - lo).xy().max()).max(0.02);
    let (lo_xy, hi_xy) = (lo.xy().add_scalar(-reach), hi.xy().add_scalar(reach));
    let top = hi.z + reach;
    // The object's depth range, as far again as that reach: a smooth ramp of flying
    // pixels between the object and what lies behind it is continuous in depth too.
    let depths = pixels.iter().map(|&i| filtered.points[i][2]);
    let near = depths.clone().fold(f32::INFINITY, f32::min) - reach;
    let far = depths.fold(f32::NEG_INFINITY, f32::max) + reach;
    let mut inside = std::collections::HashSet::with_capacity(masked.len() * 2);
    inside.extend(masked.iter().copied());
    // Each queued pixel carries the depth continuity is judged from: its own, or through
    // the filtered rim (flying pixels between the object and what lies behind it) the
    // depth of the last pixel before the rim, so a growth never walks along a flying edge
    // onto the background.
    let mut queue: Vec<(usize, f32)> = masked.iter().map(|&i| (i, filtered.points[i][2])).collect();
    let mut added = Vec::new();
    while let Some((i, zi)) = queue.pop() {
        let (x, y) = (i % w, i / w);
        let step = DEPTH_STEP * zi.abs() + DEPTH_STEP_M;
        let mut try_join = |j: usize| {
            // The mask's filtered rim runs on both sides of its edge: crossed, not added.
            let rim = filtered.status[j] == PointStatus::ObjectRim;
            if scene.label_map[j] != 0 || !scene.valid[j] || !(rim || filtered.kept(j)) {
                return;
            }
            let zj = filtered.points[j][2];
            if inside.contains(&j) || (zj - zi).abs() > step || zj < near || zj > far {
                return;
            }
            let p = at(j);
            let within = p.x >= lo_xy.x && p.y >= lo_xy.y && p.x <= hi_xy.x && p.y <= hi_xy.y;
            if !within || p.z < support.height + support.band || p.z > top {
                return;
            }
            inside.insert(j);
            if rim {
                queue.push((j, zi));
            } else {
                added.push(j);
                queue.push((j, zj));
            }
        };
        if x > 0 {
            try_join(i - 1);
        }
        if x + 1 < w {
            try_join(i + 1);
        }
        if y > 0 {
            try_join(i - w);
        }
        if y + 1 < scene.height {
            try_join(i + w);
        }
    }
    added.sort_unstable();
    added
}
