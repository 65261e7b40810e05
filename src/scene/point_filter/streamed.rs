//! The object-independent filters (steps 1 and 2) and the depth smoothing (step 4),
//! streamed through a band of rows.
//!
//! Each stage keeps only the rows its windows still need (a [`Ring`]) and pulls its
//! inputs row by row, so a band's intermediate images stay in the core's cache instead
//! of travelling through memory as whole images: the whole-image passes these replaced
//! (still in `reference`, which the tests compare against) took about three times as
//! long, most of it moving and allocating a dozen image-sized arrays. Every window sums
//! its taps in the order of the per-pixel definition ([`row_taps`], rows top to bottom),
//! so the result is the same bit for bit whatever the band split.

use std::ops::Range;

use super::{PointFilters, PointStatus};

/// At least the last `k` rows of an image `width` wide (row y in slot y mod a power of
/// two ≥ k), and the next row its stage computes.
struct Ring<T> {
    data: Vec<T>,
    width: usize,
    mask: usize,
    next: usize,
}

impl<T: Clone> Ring<T> {
    fn new(width: usize, k: usize, first: usize, fill: T) -> Self {
        let slots = k.next_power_of_two();
        Self {
            data: vec![fill; width * slots],
            width,
            mask: slots - 1,
            next: first,
        }
    }

    #[inline(always)]
    fn row(&self, y: usize) -> &[T] {
        let s = (y & self.mask) * self.width;
        &self.data[s..s + self.width]
    }

    #[inline(always)]
    fn row_mut(&mut self, y: usize) -> &mut [T] {
        let s = (y & self.mask) * self.width;
        &mut self.data[s..s + self.width]
    }
}

/// The pixels of a `(2t+1)`-wide row window, tap by tap in increasing offset: for each
/// offset k in -t..=t, the pixels x whose neighbour x+k is in a row `width` long and the
/// index of the first one's neighbour (`xs` and `xs.start + k`). Loops over the taps
/// with the pixels inside vectorise; a per-pixel loop over its taps does not.
#[inline(always)]
fn row_taps(width: usize, t: usize) -> impl Iterator<Item = (Range<usize>, usize)> {
    (0..=2 * t).map(move |k| {
        if k < t {
            ((t - k).min(width)..width, 0)
        } else {
            (0..width.saturating_sub(k - t), (k - t).min(width))
        }
    })
}

/// The rows `y-r..=y+r` of an image `height` high, clipped to it.
#[inline(always)]
fn window(y: usize, r: usize, height: usize) -> std::ops::RangeInclusive<usize> {
    y.saturating_sub(r)..=(y + r).min(height - 1)
}

// Step 2's per-pixel flags: a foreground edge (disparity above its window's mean by
// the tolerance), a background edge (below it), and behind the nearest kept surface of
// its window.
const FOREGROUND: u8 = 1;
const BACKGROUND: u8 = 2;
const BEHIND: u8 = 4;

/// The stages of steps 1 and 2 over one band; `*_through(j)` computes a stage's rows up
/// to row j, pulling what it needs from the stage before.
struct GeometryStream<'a> {
    points: &'a [[f32; 3]],
    valid: &'a [bool],
    settings: &'a PointFilters,
    width: usize,
    height: usize,
    /// Support window half-size (0 when step 1 is off).
    w: usize,
    /// Edge window half-size (0 when step 2 is off).
    t: usize,
    /// Depth of valid points, 0 elsewhere.
    z: Ring<f32>,
    /// Status after step 1: kept, invalid or outlier.
    kept: Ring<PointStatus>,
    /// Step 2's row windows of the kept pixels: disparity sum, count and least depth, a
    /// row's three side by side.
    sums: Ring<f32>,
    flags: Ring<u8>,
    /// The edge flags OR-ed over each pixel's row window.
    row_edges: Ring<u8>,
    /// Rows of intermediate values, one per stage at a time (what each holds is named
    /// where it is used).
    scratch: [Vec<f32>; 4],
    counts: Vec<u32>,
    edges: Vec<u8>,
}

impl GeometryStream<'_> {
    #[inline(always)]
    fn z_through(&mut self, j: usize) {
        while self.z.next <= j {
            let y = self.z.next;
            let line = y * self.width..(y + 1) * self.width;
            let (points, valid) = (&self.points[line.clone()], &self.valid[line]);
            // `depth` without its branches: in front of the camera and finite.
            for ((z, p), &v) in self.z.row_mut(y).iter_mut().zip(points).zip(valid) {
                let d = p[2];
                *z = if v & (d > 1e-6) & (d < f32::INFINITY) {
                    d
                } else {
                    0.0
                };
            }
            self.z.next += 1;
        }
    }

    #[inline(always)]
    fn kept_through(&mut self, j: usize) {
        while self.kept.next <= j {
            let y = self.kept.next;
            self.z_through((y + self.w).min(self.height - 1));
            self.support_row(y);
            if self.t > 0 {
                self.sums_row(y);
            }
            self.kept.next += 1;
        }
    }

    /// Step 1 for row y: a valid point needs more than `min_support` points (itself
    /// included) within `depth_tol` of its depth in its window.
    #[inline(always)]
    fn support_row(&mut self, y: usize) {
        let width = self.width;
        let zl = self.z.row(y);
        let out = self.kept.row_mut(y);
        for (o, &zi) in out.iter_mut().zip(zl) {
            *o = if zi > 0.0 {
                PointStatus::Kept
            } else {
                PointStatus::Invalid
            };
        }
        if self.settings.outliers && self.settings.min_support > 0 {
            let tol = self.settings.depth_tol;
            let [lo, hi, ..] = &mut self.scratch;
            for ((lo, hi), &zi) in lo.iter_mut().zip(hi.iter_mut()).zip(zl) {
                *lo = zi * (1.0 - tol);
                *hi = zi * (1.0 + tol);
            }
            let count = &mut self.counts;
            count.fill(0);
            for yy in window(y, self.w, self.height) {
                let zo = self.z.row(yy);
                for (xs, first) in row_taps(width, self.w) {
                    let near = &zo[first..first + xs.len()];
                    let (c, lo, hi) = (&mut count[xs.clone()], &lo[xs.clone()], &hi[xs]);
                    for (((c, &zj), &lo), &hi) in c.iter_mut().zip(near).zip(lo).zip(hi) {
                        *c += ((zj >= lo) & (zj <= hi)) as u32;
                    }
                }
            }
            for ((o, &zi), &c) in out.iter_mut().zip(zl).zip(&*count) {
                if zi > 0.0 && c <= self.settings.min_support {
                    *o = PointStatus::Outlier;
                }
            }
        }
    }

    /// Step 2's row windows for row y.
    #[inline(always)]
    fn sums_row(&mut self, y: usize) {
        let width = self.width;
        let (kl, zl) = (self.kept.row(y), self.z.row(y));
        // Disparity, 1 and depth of the kept pixels; 0, 0 and ∞ elsewhere.
        let [disp, ones, depth, _] = &mut self.scratch;
        for (o, &k) in ones.iter_mut().zip(kl) {
            *o = k.is_kept() as u8 as f32;
        }
        // Every quotient computed and the unwanted ones dropped, so the loop vectorises.
        for (((d, zk), &o), &z) in disp.iter_mut().zip(depth.iter_mut()).zip(&*ones).zip(zl) {
            let inv = 1.0 / z;
            *d = if o > 0.0 { inv } else { 0.0 };
            *zk = if o > 0.0 { z } else { f32::INFINITY };
        }
        let line = self.sums.row_mut(y);
        let (sum, rest) = line.split_at_mut(width);
        let (count, least) = rest.split_at_mut(width);
        sum.fill(0.0);
        count.fill(0.0);
        least.fill(f32::INFINITY);
        for (xs, first) in row_taps(width, self.t) {
            let near = first..first + xs.len();
            for (s, &d) in sum[xs.clone()].iter_mut().zip(&disp[near.clone()]) {
                *s += d;
            }
            for (c, &k) in count[xs.clone()].iter_mut().zip(&ones[near.clone()]) {
                *c += k;
            }
            for (m, &zj) in least[xs].iter_mut().zip(&depth[near]) {
                *m = m.min(zj);
            }
        }
    }

    #[inline(always)]
    fn flags_through(&mut self, j: usize) {
        while self.flags.next <= j {
            let y = self.flags.next;
            self.kept_through((y + self.t).min(self.height - 1));
            self.flags_row(y);
            self.flags.next += 1;
        }
    }

    /// Step 2's flags of row y from its column window of row windows, and those flags'
    /// edge bits OR-ed over the row window.
    #[inline(always)]
    fn flags_row(&mut self, y: usize) {
        let width = self.width;
        let [sum, count, least, disp] = &mut self.scratch;
        sum.fill(0.0);
        count.fill(0.0);
        least.fill(f32::INFINITY);
        for yy in window(y, self.t, self.height) {
            let line = self.sums.row(yy);
            let (hs, rest) = line.split_at(width);
            let (hc, hm) = rest.split_at(width);
            for (s, &v) in sum.iter_mut().zip(hs) {
                *s += v;
            }
            for (c, &v) in count.iter_mut().zip(hc) {
                *c += v;
            }
            for (m, &v) in least.iter_mut().zip(hm) {
                *m = m.min(v);
            }
        }
        let tol = 1.0 + self.settings.edge_tol;
        let keep_tol = 1.0 + self.settings.depth_tol.max(self.settings.edge_tol);
        // The window means and the pixels' disparities first (vectorised divisions).
        for (s, &c) in sum.iter_mut().zip(&*count) {
            let mean = *s / c;
            *s = if c > 0.0 { mean } else { 0.0 };
        }
        let (kl, zl) = (self.kept.row(y), self.z.row(y));
        for ((d, &k), &z) in disp.iter_mut().zip(kl).zip(zl) {
            let inv = 1.0 / z;
            *d = if k.is_kept() { inv } else { 0.0 };
        }
        let flags = self.flags.row_mut(y);
        for (x, f) in flags.iter_mut().enumerate() {
            let (mean, disp, k) = (sum[x], disp[x], kl[x].is_kept());
            let bit = |on: bool, flag: u8| (k & on) as u8 * flag;
            *f = bit(disp > tol * mean, FOREGROUND)
                | bit(mean > tol * disp, BACKGROUND)
                | bit(zl[x] > keep_tol * least[x], BEHIND);
        }
        let flags = self.flags.row(y);
        let edges = self.row_edges.row_mut(y);
        edges.fill(0);
        for (xs, first) in row_taps(width, self.t) {
            let near = &flags[first..first + xs.len()];
            for (e, &f) in edges[xs].iter_mut().zip(near) {
                *e |= f & (FOREGROUND | BACKGROUND);
            }
        }
    }

    /// The final status of row y: step 1's, or an occlusion edge where both edge kinds
    /// reach the pixel and it lies behind the nearest surface.
    #[inline(always)]
    fn status_row(&mut self, y: usize, out: &mut [PointStatus]) {
        if self.t == 0 {
            self.kept_through(y);
            out.copy_from_slice(self.kept.row(y));
            return;
        }
        self.flags_through((y + self.t).min(self.height - 1));
        let edges = &mut self.edges;
        edges.fill(0);
        for yy in window(y, self.t, self.height) {
            for (e, &v) in edges.iter_mut().zip(self.row_edges.row(yy)) {
                *e |= v;
            }
        }
        let (kl, fl) = (self.kept.row(y), self.flags.row(y));
        for (((o, &k), &e), &f) in out.iter_mut().zip(kl).zip(&*edges).zip(fl) {
            *o = if k.is_kept() && e == FOREGROUND | BACKGROUND && f & BEHIND != 0 {
                PointStatus::OcclusionEdge
            } else {
                k
            };
        }
    }
}

crate::wide::with_avx2_copy! {
    /// Steps 1 and 2 for the image rows `rows`, written to `out` (those rows).
    pub(super) fn geometry_band(
        points: &[[f32; 3]],
        valid: &[bool],
        width: usize,
        height: usize,
        settings: &PointFilters,
        rows: Range<usize>,
        out: &mut [PointStatus],
    ) {
        let w = if settings.outliers && settings.min_support > 0 {
            settings.window_px as usize
        } else {
            0
        };
        let t = if settings.occlusion_edges {
            settings.edge_thickness_px as usize
        } else {
            0
        };
        // The first row each stage needs for this band, and how many rows it keeps: the
        // farthest reach back of the stages that read it.
        let first_flags = rows.start.saturating_sub(t);
        let first_kept = first_flags.saturating_sub(t);
        let first_z = first_kept.saturating_sub(w);
        let mut stream = GeometryStream {
            points,
            valid,
            settings,
            width,
            height,
            w,
            t,
            z: Ring::new(width, 2 * w + t + 1, first_z, 0.0),
            kept: Ring::new(width, 2 * t + 1, first_kept, PointStatus::Invalid),
            sums: Ring::new(3 * width, 2 * t + 1, first_kept, 0.0),
            flags: Ring::new(width, t + 1, first_flags, 0),
            row_edges: Ring::new(width, 2 * t + 1, first_flags, 0),
            scratch: std::array::from_fn(|_| vec![0.0; width]),
            counts: vec![0; width],
            edges: vec![0; width],
        };
        for (y, line) in rows.zip(out.chunks_mut(width)) {
            stream.status_row(y, line);
        }
    }
}

crate::wide::with_avx2_copy! {
    /// Step 4 for the image rows `rows` of `out` (a copy of those rows of `points`): each
    /// kept point moves along its ray to the gated mean disparity of its row window, then
    /// of those means' column window.
    pub(super) fn smooth_band(
        points: &[[f32; 3]],
        status: &[PointStatus],
        width: usize,
        height: usize,
        settings: &PointFilters,
        rows: Range<usize>,
        out: &mut [[f32; 3]],
    ) {
        let r = settings.smooth_px as usize;
        let tol = settings.depth_tol;
        let (lo, hi) = (1.0 - tol, 1.0 + tol);
        let first = rows.start.saturating_sub(r);
        // Depth of kept points (0 elsewhere) and the row pass's gated means.
        let mut z = Ring::new(width, 2 * r + 1, first, 0f32);
        let mut means = Ring::new(width, 2 * r + 1, first, 0f32);
        let (mut lower, mut upper) = (vec![0f32; width], vec![0f32; width]);
        let (mut disp, mut count) = (vec![0f32; width], vec![0f32; width]);
        let (mut col_sum, mut col_count) = (vec![0f32; width], vec![0f32; width]);
        let (mut col_lower, mut col_upper) = (vec![0f32; width], vec![0f32; width]);
        for (y, line) in rows.zip(out.chunks_mut(width)) {
            // The row pass, through the last row this row's column window reads. Written
            // here, not as a closure: a closure is its own function, compiled without the
            // band's AVX2.
            while z.next <= (y + r).min(height - 1) {
                let next = z.next;
                let span = next * width..(next + 1) * width;
                let zl = z.row_mut(next);
                for ((zi, p), s) in zl.iter_mut().zip(&points[span.clone()]).zip(&status[span]) {
                    *zi = if s.is_kept() { p[2] } else { 0.0 };
                }
                let zl = z.row(next);
                for (((d, l), u), &zi) in disp
                    .iter_mut()
                    .zip(lower.iter_mut())
                    .zip(upper.iter_mut())
                    .zip(zl)
                {
                    *d = if zi > 0.0 { 1.0 / zi } else { 0.0 };
                    *l = zi * lo;
                    *u = zi * hi;
                }
                // Gated, so a neighbour outside the gate adds 0 (no branch, the same sums).
                let sum = means.row_mut(next);
                sum.fill(0.0);
                count.fill(0.0);
                for (xs, first) in row_taps(width, r) {
                    let near = first..first + xs.len();
                    let (s, c) = (&mut sum[xs.clone()], &mut count[xs.clone()]);
                    for ((((s, c), (&zj, &dj)), &lo), &hi) in s
                        .iter_mut()
                        .zip(c.iter_mut())
                        .zip(zl[near.clone()].iter().zip(&disp[near]))
                        .zip(&lower[xs.clone()])
                        .zip(&upper[xs])
                    {
                        let inside = (zj >= lo) & (zj <= hi);
                        *s += if inside { dj } else { 0.0 };
                        *c += inside as u8 as f32;
                    }
                }
                for ((s, &c), &zi) in sum.iter_mut().zip(&count).zip(zl) {
                    *s = if zi > 0.0 { *s / c } else { 0.0 };
                }
                z.next += 1;
                means.next += 1;
            }
            let zl = z.row(y);
            for ((l, u), &zi) in col_lower.iter_mut().zip(col_upper.iter_mut()).zip(zl) {
                *l = zi * lo;
                *u = zi * hi;
            }
            col_sum.fill(0.0);
            col_count.fill(0.0);
            for yy in window(y, r, height) {
                let (zo, ro) = (z.row(yy), means.row(yy));
                for (((((s, c), &zi), (&zj, &rj)), &lo), &hi) in col_sum
                    .iter_mut()
                    .zip(col_count.iter_mut())
                    .zip(zl)
                    .zip(zo.iter().zip(ro))
                    .zip(&col_lower)
                    .zip(&col_upper)
                {
                    let inside = (zi > 0.0) & (zj >= lo) & (zj <= hi);
                    *s += if inside { rj } else { 0.0 };
                    *c += inside as u8 as f32;
                }
            }
            // The scale along each ray (0: the point stays), computed for the whole row first
            // so the divisions vectorise.
            for ((s, &c), &zi) in col_sum.iter_mut().zip(&col_count).zip(zl) {
                let mean = if c > 0.0 { *s / c } else { 0.0 };
                *s = if zi > 0.0 && mean > 0.0 {
                    (1.0 / mean) / zi
                } else {
                    0.0
                };
            }
            for (p, &k) in line.iter_mut().zip(&col_sum) {
                if k > 0.0 {
                    *p = p.map(|v| v * k);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::{PointFilters, PointStatus, filter_geometry, reference, smooth_depth};

    /// A noisy point map: two planes and a box at other depths, flying pixels between
    /// them, isolated outliers and invalid pixels, from a seeded generator.
    fn noisy_map(width: usize, height: usize, seed: u64) -> (Vec<[f32; 3]>, Vec<bool>) {
        let mut s = seed;
        let mut unit = move || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (s >> 40) as f32 / (1u64 << 24) as f32
        };
        let (mut points, mut valid) = (Vec::new(), Vec::new());
        for i in 0..width * height {
            let (x, y) = ((i % width) as f32, (i / width) as f32);
            let (u, v) = (x / width as f32, y / height as f32);
            let mut z = if v > 0.6 { 1.0 + 0.8 * v } else { 2.5 };
            if (0.3..0.55).contains(&u) && (0.25..0.7).contains(&v) {
                z = 1.2;
            }
            z *= 1.0 + 0.01 * (unit() - 0.5);
            let roll = unit();
            if roll < 0.03 {
                z = 1.2 + 1.3 * unit();
            }
            points.push([(x - width as f32 / 2.0) * z / 300.0, y * z / 300.0, z]);
            valid.push(roll < 0.98);
        }
        (points, valid)
    }

    #[test]
    fn streamed_bands_equal_the_whole_image_passes_bit_for_bit() {
        let base = PointFilters::default();
        let settings = [
            base,
            PointFilters {
                edge_thickness_px: 1,
                smooth_px: 1,
                ..base
            },
            PointFilters {
                window_px: 2,
                min_support: 4,
                edge_thickness_px: 4,
                smooth_px: 3,
                depth_tol: 0.005,
                ..base
            },
            PointFilters {
                outliers: false,
                ..base
            },
            PointFilters {
                occlusion_edges: false,
                ..base
            },
            PointFilters {
                edge_thickness_px: 0,
                min_support: 0,
                ..base
            },
            PointFilters::off(),
        ];
        // Tiny, thin and one image large enough to split into bands (≥ 2^16 pixels).
        let sizes = [(1, 1), (7, 1), (1, 9), (3, 40), (61, 47), (300, 231)];
        for (n, &(width, height)) in sizes.iter().enumerate() {
            let (points, valid) = noisy_map(width, height, 17 + n as u64);
            for f in &settings {
                let status = filter_geometry(&points, &valid, width, height, f);
                let expected = reference::filter_geometry(&points, &valid, width, height, f);
                assert_eq!(status, expected, "{width}×{height}, {f:?}");
                if width * height > 1000 && *f == base {
                    // Not a vacuous comparison: every kind of drop occurs.
                    for kind in [
                        PointStatus::Invalid,
                        PointStatus::Outlier,
                        PointStatus::OcclusionEdge,
                    ] {
                        assert!(status.contains(&kind), "{width}×{height}: no {kind:?}");
                    }
                }
                let smoothed = smooth_depth(&points, &status, width, height, f);
                let expected = reference::smooth_depth(&points, &status, width, height, f);
                for (i, (a, b)) in smoothed.iter().zip(&expected).enumerate() {
                    assert_eq!(
                        a.map(f32::to_bits),
                        b.map(f32::to_bits),
                        "{width}×{height} pixel {i}, {f:?}"
                    );
                }
            }
        }
    }
}
