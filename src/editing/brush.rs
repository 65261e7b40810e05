//! The hazard brush: a screen-space disc that selects the *visible* points under it.
//!
//! Visibility comes from a coarse depth buffer: every valid point is splatted into a
//! buffer of `cell_px` pixels and a point counts as visible when it is within
//! `depth_tolerance` (relative) of the nearest depth in its cell — so painting never reaches
//! through surfaces to the points behind them.

use super::pixel_bounds::PixelBounds;
use super::projector::ScreenProjector;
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
    select_among(projector, points, valid, stroke, brush, |_| {
        (0..points.len() as u32).collect()
    })
}

/// [`select`] over the pixels of the blocks `bounds` finds near the stroke only (the same
/// pixels: a point that projects outside the stroke's reach and its depth cells neither
/// is painted nor hides one that is), at a cost that grows with what the stroke covers, not with the map.
pub fn select_in(
    projector: &ScreenProjector,
    points: &[[f32; 3]],
    valid: &[bool],
    bounds: &PixelBounds,
    stroke: &[(f32, f32)],
    brush: &Brush,
) -> Vec<u32> {
    select_among(projector, points, valid, stroke, brush, |reach| {
        bounds.candidates(projector, reach)
    })
}

/// The brush over the pixels `candidates` gives for the stroke's reach (increasing).
fn select_among(
    projector: &ScreenProjector,
    points: &[[f32; 3]],
    valid: &[bool],
    stroke: &[(f32, f32)],
    brush: &Brush,
    candidates: impl FnOnce([f32; 4]) -> Vec<u32>,
) -> Vec<u32> {
    if stroke.is_empty() {
        return Vec::new();
    }
    let discs = StrokeIndex::new(stroke, brush.radius_px, projector.width, projector.height);
    if discs.points.is_empty() {
        return Vec::new();
    }
    // Every point of a depth cell the reach touches: those hide each other.
    let [x0, y0, x1, y1] = discs.reach;
    let c = brush.cell_px;
    let pixels = candidates([x0 - c, y0 - c, x1 + c, y1 + c]);
    let cw = (projector.width / brush.cell_px).ceil().max(1.0) as usize;
    let ch = (projector.height / brush.cell_px).ceil().max(1.0) as usize;
    let mut depth = vec![f32::INFINITY; cw * ch];
    let mut projected: Vec<(u32, (f32, f32, f32))> = Vec::with_capacity(pixels.len());
    let cell_of = |x: f32, y: f32| -> usize {
        let cx = ((x / brush.cell_px) as usize).min(cw - 1);
        let cy = ((y / brush.cell_px) as usize).min(ch - 1);
        cy * cw + cx
    };
    for i in pixels {
        if !valid[i as usize] {
            continue;
        }
        let p = points[i as usize];
        if let Some((x, y, w)) = projector.project(&Vec3::new(p[0], p[1], p[2])) {
            let c = cell_of(x, y);
            depth[c] = depth[c].min(w);
            projected.push((i, (x, y, w)));
        }
    }
    let r2 = brush.radius_px * brush.radius_px;
    let mut out = Vec::new();
    for &(i, (x, y, w)) in &projected {
        if w > depth[cell_of(x, y)] * (1.0 + brush.depth_tolerance) {
            continue;
        }
        if discs
            .near(x, y, brush.radius_px)
            .any(|s| (x - s.0).powi(2) + (y - s.1).powi(2) <= r2)
        {
            out.push(i);
        }
    }
    out
}

/// The stroke's points bucketed in a grid over the viewport (cells at least one brush
/// radius wide; points farther than the radius outside the viewport dropped, as nothing
/// there is drawn), so a pixel is tested against the points of the 3×3 cells around it
/// only, not against the whole stroke: a long stroke costs the pixels plus its length,
/// not their product. Pixels outside the stroke's bounding box are rejected first.
struct StrokeIndex {
    cell: f32,
    /// Grid size in cells.
    cols: usize,
    rows: usize,
    /// The stroke's bounding box grown by the radius: (min x, min y, max x, max y).
    reach: [f32; 4],
    /// Cell `c` holds `points[starts[c]..starts[c + 1]]` (counting sort by cell).
    starts: Vec<usize>,
    points: Vec<(f32, f32)>,
}

impl StrokeIndex {
    /// At most this many cells a side (a 1-px brush on an 8192-px viewport still gets a
    /// grid of a few MB).
    const MAX_SIDE: f32 = 1024.0;

    fn new(stroke: &[(f32, f32)], radius: f32, width: f32, height: f32) -> StrokeIndex {
        let cell = radius.max(1.0).max(width.max(height) / Self::MAX_SIDE);
        let inside = |&&(x, y): &&(f32, f32)| {
            (-radius..=width + radius).contains(&x) && (-radius..=height + radius).contains(&y)
        };
        let kept: Vec<(f32, f32)> = stroke.iter().filter(inside).copied().collect();
        let cols = ((width + 2.0 * radius) / cell).ceil() as usize + 1;
        let rows = ((height + 2.0 * radius) / cell).ceil() as usize + 1;
        let mut reach = [
            f32::INFINITY,
            f32::INFINITY,
            f32::NEG_INFINITY,
            f32::NEG_INFINITY,
        ];
        let cell_of = |(x, y): (f32, f32)| {
            let cx = (((x + radius) / cell) as usize).min(cols - 1);
            let cy = (((y + radius) / cell) as usize).min(rows - 1);
            cy * cols + cx
        };
        let mut starts = vec![0usize; cols * rows + 1];
        for &p in &kept {
            starts[cell_of(p) + 1] += 1;
            reach = [
                reach[0].min(p.0 - radius),
                reach[1].min(p.1 - radius),
                reach[2].max(p.0 + radius),
                reach[3].max(p.1 + radius),
            ];
        }
        for c in 1..starts.len() {
            starts[c] += starts[c - 1];
        }
        let mut cursor = starts.clone();
        let mut points = vec![(0.0, 0.0); kept.len()];
        for &p in &kept {
            let c = cell_of(p);
            points[cursor[c]] = p;
            cursor[c] += 1;
        }
        StrokeIndex {
            cell,
            cols,
            rows,
            reach,
            starts,
            points,
        }
    }

    /// The stroke points within one cell of (x, y) in each axis (a superset of those
    /// within the radius); none outside the stroke's reach.
    fn near(&self, x: f32, y: f32, radius: f32) -> impl Iterator<Item = &(f32, f32)> {
        let [x0, y0, x1, y1] = self.reach;
        let hit = (x0..=x1).contains(&x) && (y0..=y1).contains(&y);
        let cx = (((x + radius) / self.cell).max(0.0) as usize).min(self.cols - 1);
        let cy = (((y + radius) / self.cell).max(0.0) as usize).min(self.rows - 1);
        let (c0, c1) = (cx.saturating_sub(1), (cx + 1).min(self.cols - 1));
        let rows = if hit {
            cy.saturating_sub(1)..(cy + 2).min(self.rows)
        } else {
            0..0
        };
        rows.flat_map(move |r| {
            let (a, b) = (r * self.cols + c0, r * self.cols + c1 + 1);
            &self.points[self.starts[a]..self.starts[b]]
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::editing::pick::{pick_point, pick_point_in};
    use crate::editing::projector::test_projector;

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
        let sel = select(&test_projector(), &pts, &valid, &[(100.0, 100.0)], &brush);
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

    /// The bucketed search picks exactly what testing every stroke point would, for
    /// strokes inside, across and far outside the viewport and radii from 1 px to wider
    /// than the viewport.
    #[test]
    fn bucketed_strokes_select_what_the_full_scan_selects() {
        let pr = test_projector();
        let mut pts = Vec::new();
        for i in 0..4000u32 {
            let (u, v) = ((i % 63) as f32 / 63.0, (i / 63) as f32 / 64.0);
            pts.push([1.8 * u - 0.9, 1.8 * v - 0.9, 1.0 + 0.001 * (i % 7) as f32]);
        }
        let valid = vec![true; pts.len()];
        let mut seed = 7u64;
        let mut rand = move || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 33) as f32 / (1u64 << 31) as f32
        };
        for radius in [1.0f32, 4.5, 18.0, 300.0] {
            let stroke: Vec<(f32, f32)> = (0..200)
                .map(|_| (rand() * 600.0 - 200.0, rand() * 600.0 - 200.0))
                .collect();
            let brush = Brush {
                radius_px: radius,
                depth_tolerance: 1.0,
                ..Default::default()
            };
            let got = select(&pr, &pts, &valid, &stroke, &brush);
            let want: Vec<u32> = (0..pts.len() as u32)
                .filter(|&i| {
                    let p = pts[i as usize];
                    pr.project(&Vec3::new(p[0], p[1], p[2]))
                        .is_some_and(|(x, y, _)| {
                            stroke
                                .iter()
                                .any(|s| (x - s.0).powi(2) + (y - s.1).powi(2) <= radius * radius)
                        })
                })
                .collect();
            assert_eq!(got, want, "radius {radius}");
        }
    }

    /// A 100×80 map of two slanted walls, a few holes.
    fn map() -> (Vec<[f32; 3]>, Vec<bool>, usize, usize) {
        let (w, h) = (100, 80);
        let mut pts = Vec::new();
        let mut valid = Vec::new();
        for y in 0..h {
            for x in 0..w {
                let z = if x < 50 { 1.0 + 0.004 * x as f32 } else { 2.0 };
                let (u, v) = ((x as f32 - 50.0) / 60.0, (y as f32 - 40.0) / 60.0);
                pts.push([u * z, v * z, z]);
                valid.push((x * 7 + y * 3) % 11 != 0);
            }
        }
        (pts, valid, w, h)
    }

    #[test]
    fn picking_through_the_bounds_finds_what_picking_everything_finds() {
        let (pts, valid, w, h) = map();
        let bounds = PixelBounds::new(&pts, &valid, w, h);
        let pr = test_projector();
        for cx in (0..200).step_by(7) {
            for cy in (0..200).step_by(9) {
                let c = (cx as f32, cy as f32);
                assert_eq!(
                    pick_point_in(&pr, &pts, &valid, &bounds, c, 6.0),
                    pick_point(&pr, &pts, &valid, c, 6.0),
                    "cursor {c:?}"
                );
            }
        }
        // Painting: the same pixels, strokes across both walls and the occlusion edge.
        for radius in [2.0f32, 9.0, 40.0] {
            let brush = Brush {
                radius_px: radius,
                ..Default::default()
            };
            for k in 0..12 {
                let stroke: Vec<(f32, f32)> = (0..30)
                    .map(|j| (10.0 + 15.0 * k as f32 + j as f32, 30.0 + 4.0 * j as f32))
                    .collect();
                assert_eq!(
                    select_in(&pr, &pts, &valid, &bounds, &stroke, &brush),
                    select(&pr, &pts, &valid, &stroke, &brush),
                    "radius {radius}, stroke {k}"
                );
            }
        }
        // A far rectangle holds no candidate.
        assert!(
            bounds
                .candidates(&pr, [-500.0, -500.0, -400.0, -400.0])
                .is_empty()
        );
    }
}
