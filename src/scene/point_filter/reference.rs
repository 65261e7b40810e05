//! The whole-image, per-pixel passes of steps 1, 2 and 4 as they were before they were
//! streamed (`super::streamed`): what the streamed passes must equal bit for bit.

use super::{PointFilters, PointStatus, dilate};
use crate::parallel::rows_in_parallel;

/// Depth used by the filters: z when in front of the camera, else none.
fn depth(p: &[f32; 3]) -> Option<f32> {
    (p[2] > 1e-6 && p[2].is_finite()).then_some(p[2])
}

/// The object-independent filters (steps 1 and 2) over a `width`×`height` point map.
pub fn filter_geometry(
    points: &[[f32; 3]],
    valid: &[bool],
    width: usize,
    height: usize,
    settings: &PointFilters,
) -> Vec<PointStatus> {
    let n = width * height;
    debug_assert_eq!(points.len(), n);
    let z: Vec<f32> = (0..n)
        .map(|i| {
            if valid[i] {
                depth(&points[i]).unwrap_or(0.0)
            } else {
                0.0
            }
        })
        .collect();
    let mut status: Vec<PointStatus> = z
        .iter()
        .map(|&d| {
            if d > 0.0 {
                PointStatus::Kept
            } else {
                PointStatus::Invalid
            }
        })
        .collect();
    let w = settings.window_px as usize;
    if settings.outliers && settings.min_support > 0 {
        let tol = settings.depth_tol;
        let mut support = vec![true; n];
        rows_in_parallel(&mut support, width, |y, row| {
            let (y0, y1) = (y.saturating_sub(w), (y + w).min(height - 1));
            for (x, out) in row.iter_mut().enumerate() {
                let zi = z[y * width + x];
                if zi <= 0.0 {
                    continue;
                }
                let (x0, x1) = (x.saturating_sub(w), (x + w).min(width - 1));
                let (lo, hi) = (zi * (1.0 - tol), zi * (1.0 + tol));
                let mut count = 0u32;
                for yy in y0..=y1 {
                    for &zj in &z[yy * width + x0..=yy * width + x1] {
                        count += (zj >= lo && zj <= hi) as u32;
                    }
                }
                // The pixel itself is counted once above.
                *out = count > settings.min_support;
            }
        });
        for i in 0..n {
            if !support[i] {
                status[i] = PointStatus::Outlier;
            }
        }
    }

    if settings.occlusion_edges && settings.edge_thickness_px > 0 {
        let m: Vec<bool> = status.iter().map(|s| s.is_kept()).collect();
        let disp: Vec<f32> = (0..n)
            .map(|i| if m[i] { 1.0 / z[i] } else { 0.0 })
            .collect();
        let t = settings.edge_thickness_px as i64;
        let (mean, near) = window_mean_and_min(&disp, &z, &m, width, height, t);
        let tol = 1.0 + settings.edge_tol;
        let fg: Vec<bool> = (0..n).map(|i| m[i] && disp[i] > tol * mean[i]).collect();
        let bg: Vec<bool> = (0..n).map(|i| m[i] && mean[i] > tol * disp[i]).collect();
        let fg = dilate(&fg, width, height, t as usize);
        let bg = dilate(&bg, width, height, t as usize);
        let keep_tol = 1.0 + settings.depth_tol.max(settings.edge_tol);
        for i in 0..n {
            if m[i] && fg[i] && bg[i] && z[i] > keep_tol * near[i] {
                status[i] = PointStatus::OcclusionEdge;
            }
        }
    }
    status
}

/// Step 4: edge-preserving depth smoothing of the kept points (see the module docs).
pub fn smooth_depth(
    points: &[[f32; 3]],
    status: &[PointStatus],
    width: usize,
    height: usize,
    settings: &PointFilters,
) -> Vec<[f32; 3]> {
    let r = settings.smooth_px as i64;
    if r == 0 {
        return points.to_vec();
    }
    let tol = settings.depth_tol;
    let z: Vec<f32> = (0..points.len())
        .map(|i| {
            if status[i].is_kept() {
                points[i][2]
            } else {
                0.0
            }
        })
        .collect();
    let disp: Vec<f32> = z
        .iter()
        .map(|&d| if d > 0.0 { 1.0 / d } else { 0.0 })
        .collect();
    // Separable: a gated mean of disparity along rows, then of those means along
    // columns, both gated by the original depth (exact on planes like the 2D window,
    // 2r+1 taps a pass instead of (2r+1)²). Both passes walk the image row by row.
    let r = r as usize;
    let gate = |zi: f32, zj: f32| zj >= zi * (1.0 - tol) && zj <= zi * (1.0 + tol);
    let mut rows = vec![0f32; disp.len()];
    rows_in_parallel(&mut rows, width, |y, row| {
        let line = y * width..(y + 1) * width;
        let (zl, dl) = (&z[line.clone()], &disp[line]);
        for (x, out) in row.iter_mut().enumerate() {
            let zi = zl[x];
            if zi <= 0.0 {
                continue;
            }
            let (mut s, mut c) = (0f32, 0f32);
            for xx in x.saturating_sub(r)..=(x + r).min(width - 1) {
                if gate(zi, zl[xx]) {
                    s += dl[xx];
                    c += 1.0;
                }
            }
            *out = s / c;
        }
    });
    let mut both = vec![0f32; disp.len()];
    rows_in_parallel(&mut both, width, |y, row| {
        let zl = &z[y * width..(y + 1) * width];
        let mut count = vec![0f32; width];
        for yy in y.saturating_sub(r)..=(y + r).min(height - 1) {
            let other = yy * width..(yy + 1) * width;
            let (zo, ro) = (&z[other.clone()], &rows[other]);
            for x in 0..width {
                if zl[x] > 0.0 && gate(zl[x], zo[x]) {
                    row[x] += ro[x];
                    count[x] += 1.0;
                }
            }
        }
        for (out, c) in row.iter_mut().zip(&count) {
            if *c > 0.0 {
                *out /= c;
            }
        }
    });
    let mut out = points.to_vec();
    for i in 0..points.len() {
        if z[i] > 0.0 && both[i] > 0.0 {
            let k = (1.0 / both[i]) / z[i];
            out[i] = points[i].map(|v| v * k);
        }
    }
    out
}

/// Mask-weighted window mean of `disp` and window minimum of `z` over masked pixels,
/// `(2t+1)²` windows clipped at the image border (separable passes).
fn window_mean_and_min(
    disp: &[f32],
    z: &[f32],
    m: &[bool],
    width: usize,
    height: usize,
    t: i64,
) -> (Vec<f32>, Vec<f32>) {
    let n = width * height;
    let t = t.max(0) as usize;
    // Horizontal pass: sum of disparity, count and minimum depth per row window, over
    // masked copies (0 / ∞ outside the mask) so the loops have no branch.
    let dm: Vec<f32> = disp
        .iter()
        .zip(m)
        .map(|(&d, &k)| if k { d } else { 0.0 })
        .collect();
    let cm: Vec<f32> = m.iter().map(|&k| k as u8 as f32).collect();
    let zm: Vec<f32> = z
        .iter()
        .zip(m)
        .map(|(&d, &k)| if k { d } else { f32::INFINITY })
        .collect();
    let mut horizontal = vec![(0f32, 0f32, f32::INFINITY); n];
    rows_in_parallel(&mut horizontal, width, |y, row| {
        let line = y * width..(y + 1) * width;
        let (dl, cl, zl) = (&dm[line.clone()], &cm[line.clone()], &zm[line]);
        for (x, out) in row.iter_mut().enumerate() {
            let (x0, x1) = (x.saturating_sub(t), (x + t).min(width - 1));
            let s: f32 = dl[x0..=x1].iter().sum();
            let c: f32 = cl[x0..=x1].iter().sum();
            let mn = zl[x0..=x1].iter().fold(f32::INFINITY, |a, &b| a.min(b));
            *out = (s, c, mn);
        }
    });
    let mut both = vec![(0f32, f32::INFINITY); n];
    rows_in_parallel(&mut both, width, |y, row| {
        let (y0, y1) = (y.saturating_sub(t), (y + t).min(height - 1));
        for (x, out) in row.iter_mut().enumerate() {
            let (mut s, mut c, mut mn) = (0f32, 0f32, f32::INFINITY);
            for yy in y0..=y1 {
                let (hs, hc, hm) = horizontal[yy * width + x];
                s += hs;
                c += hc;
                mn = mn.min(hm);
            }
            *out = (if c > 0.0 { s / c } else { 0.0 }, mn);
        }
    });
    both.into_iter().unzip()
}
