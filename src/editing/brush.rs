//! The hazard brush: a screen-space disc that selects the *visible* points under it.
//!
//! Visibility comes from a coarse depth buffer: every valid point is splatted into a
//! buffer of `cell_px` pixels and a point counts as visible when it is within
//! `depth_tolerance` (relative) of the nearest depth in its cell — so painting never reaches
//! through surfaces to the points behind them.

use super::pick::ScreenProjector;
use crate::math::Vec3;

/// Brush settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Brush {
    pub radius_px: f32,
    /// Size of a depth-buffer cell in pixels.
    pub cell_px: f32,
    /// Relative depth slack for visibility (0.03 = 3 % of the view distance).
    pub depth_tolerance: f32,
}

impl Default for Brush {
    fn default() -> Self {
        Self {
            radius_px: 20.0,
            cell_px: 3.0,
            depth_tolerance: 0.03,
        }
    }
}

/// Pixel indices of visible valid points whose projection lies within the brush of any
/// of `stroke` (screen points, pixels).
pub fn select(
    projector: &ScreenProjector,
    points: &[[f32; 3]],
    valid: &[bool],
    stroke: &[(f32, f32)],
    brush: &Brush,
) -> Vec<u32> {
    if stroke.is_empty() {
        return Vec::new();
    }
    let cw = (projector.width / brush.cell_px).ceil().max(1.0) as usize;
    let ch = (projector.height / brush.cell_px).ceil().max(1.0) as usize;
    let mut depth = vec![f32::INFINITY; cw * ch];
    let mut projected: Vec<Option<(f32, f32, f32)>> = Vec::with_capacity(points.len());
    let cell_of = |x: f32, y: f32| -> usize {
        let cx = ((x / brush.cell_px) as usize).min(cw - 1);
        let cy = ((y / brush.cell_px) as usize).min(ch - 1);
        cy * cw + cx
    };
    for (i, p) in points.iter().enumerate() {
        let pr = if valid[i] {
            projector.project(&Vec3::new(p[0], p[1], p[2]))
        } else {
            None
        };
        if let Some((x, y, w)) = pr {
            let c = cell_of(x, y);
            depth[c] = depth[c].min(w);
        }
        projected.push(pr);
    }
    let r2 = brush.radius_px * brush.radius_px;
    let discs = StrokeIndex::new(stroke, brush.radius_px);
    let mut out = Vec::new();
    for (i, pr) in projected.iter().enumerate() {
        let Some((x, y, w)) = *pr else { continue };
        if w > depth[cell_of(x, y)] * (1.0 + brush.depth_tolerance) {
            continue;
        }
        if discs
            .near(x, y)
            .any(|s| (x - s.0).powi(2) + (y - s.1).powi(2) <= r2)
        {
            out.push(i as u32);
        }
    }
    out
}

/// The stroke's points bucketed in square cells one brush radius wide, so a pixel is
/// tested against the points of the 3×3 cells around it only, not against the whole
/// stroke (a long stroke costs the pixels plus its length, not their product).
struct StrokeIndex {
    cell: f32,
    buckets: std::collections::HashMap<(i64, i64), Vec<(f32, f32)>>,
}

impl StrokeIndex {
    fn new(stroke: &[(f32, f32)], radius: f32) -> StrokeIndex {
        let cell = radius.max(1.0);
        let mut buckets: std::collections::HashMap<(i64, i64), Vec<(f32, f32)>> =
            std::collections::HashMap::new();
        for &(x, y) in stroke
            .iter()
            .filter(|(x, y)| x.is_finite() && y.is_finite())
        {
            buckets
                .entry(((x / cell).floor() as i64, (y / cell).floor() as i64))
                .or_default()
                .push((x, y));
        }
        StrokeIndex { cell, buckets }
    }

    /// The stroke points within one cell of (x, y) in each axis (a superset of those
    /// within the radius).
    fn near(&self, x: f32, y: f32) -> impl Iterator<Item = &(f32, f32)> {
        let (cx, cy) = (
            (x / self.cell).floor() as i64,
            (y / self.cell).floor() as i64,
        );
        (-1..=1)
            .flat_map(move |dy| (-1..=1).map(move |dx| (cx + dx, cy + dy)))
            .filter_map(|k| self.buckets.get(&k))
            .flatten()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::Mat4;

    fn projector() -> ScreenProjector {
        let m = Mat4::new(
            1.0, 0.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.1, 0.0, 0.0, 1.0, 0.0,
        );
        ScreenProjector {
            view_proj: m,
            width: 200.0,
            height: 200.0,
        }
    }

    #[test]
    fn selects_inside_radius_and_not_through_surfaces() {
        // A front wall at z=1 covering the centre, and a back wall at z=2 behind it.
        let mut pts = Vec::new();
        for z in [1.0f32, 2.0] {
            for i in -10..=10 {
                for j in -10..=10 {
                    pts.push([i as f32 * 0.02 * z, j as f32 * 0.02 * z, z]);
                }
            }
        }
        let valid = vec![true; pts.len()];
        let brush = Brush {
            radius_px: 10.0,
            ..Default::default()
        };
        let sel = select(&projector(), &pts, &valid, &[(100.0, 100.0)], &brush);
        assert!(!sel.is_empty());
        assert!(
            sel.iter().all(|&i| pts[i as usize][2] == 1.0),
            "brush reached the hidden wall"
        );
        for &i in &sel {
            let p = pts[i as usize];
            let (x, y) = (100.0 + 100.0 * p[0] / p[2], 100.0 - 100.0 * p[1] / p[2]);
            assert!((x - 100.0).powi(2) + (y - 100.0).powi(2) <= 100.0 + 1e-3);
        }
    }
}
