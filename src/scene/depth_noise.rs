//! How noisy a point map's depth is, measured from the frame itself: σ(z), the standard
//! deviation of a depth about the surface through its neighbours, as a function of the
//! depth.
//!
//! Consumer depth sensors measure disparity, so their depth error grows with the square
//! of the depth (Kinect: σ ≈ 1.4·10⁻³ z² m, Khoshelham & Elberink 2012) and their depth is
//! quantised in steps that grow the same way; monocular networks (MoGe) err in
//! proportion to the depth. Both are covered by σ(z) = c₁ z + c₂ z², fitted to the frame:
//! at a regular sample of pixels the depths of the 7×7 window around it are fitted with
//! a plane in the image (z = a + b·du + c·dv), and the residual's standard deviation is
//! collected per depth bin (trimmed of windows across edges); c₁, c₂ ≥ 0 by weighted
//! least squares over the bins. Every geometric test of segmentation (plane membership,
//! continuity, creases) reads its tolerance from σ at the depth it tests.

/// The window half-size of the local fits (7×7 pixels).
const RADIUS: usize = 3;
/// About this many windows are fitted.
const SAMPLES: usize = 20_000;
/// The smallest σ: a tenth of a millimetre (clean rendered depth has none).
const FLOOR_M: f32 = 1e-4;

/// σ(z) = max(c₁ z + c₂ z², floor).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DepthNoise {
    /// Noise proportional to the depth (per metre of depth).
    pub linear: f32,
    /// Noise growing with the square of the depth (per square metre).
    pub quadratic: f32,
}

impl Default for DepthNoise {
    /// No measurable noise.
    fn default() -> Self {
        Self {
            linear: 0.0,
            quadratic: 0.0,
        }
    }
}

impl DepthNoise {
    /// The depth's standard deviation at depth `z` (metres).
    #[inline]
    pub fn sigma(&self, z: f32) -> f32 {
        let z = z.abs();
        (self.linear * z + self.quadratic * z * z).max(FLOOR_M)
    }

    /// Measures the noise of an organised point map (row-major, `width`×`height`).
    pub fn measure(points: &[[f32; 3]], valid: &[bool], width: usize, height: usize) -> Self {
        let (w, h) = (width, height);
        if w < 2 * RADIUS + 1 || h < 2 * RADIUS + 1 {
            return Self::default();
        }
        let n_valid = valid.iter().filter(|v| **v).count();
        let stride = ((n_valid as f64 / SAMPLES as f64).sqrt() as usize).max(1);
        let r = RADIUS as i64;
        let k = (2 * RADIUS + 1) as f64;
        let n = k * k;
        // Σ du² over the window (= Σ dv²).
        let suu: f64 = (-r..=r).map(|d| (d * d) as f64).sum::<f64>() * k;
        let mut fits: Vec<(f32, f32)> = Vec::new();
        for y in (RADIUS..h - RADIUS).step_by(stride) {
            'window: for x in (RADIUS..w - RADIUS).step_by(stride) {
                let (mut sz, mut szz, mut szu, mut szv) = (0f64, 0f64, 0f64, 0f64);
                for dv in -r..=r {
                    for du in -r..=r {
                        let i = (y as i64 + dv) as usize * w + (x as i64 + du) as usize;
                        if !valid[i] {
                            continue 'window;
                        }
                        let z = points[i][2] as f64;
                        sz += z;
                        szz += z * z;
                        szu += z * du as f64;
                        szv += z * dv as f64;
                    }
                }
                let mean = sz / n;
                let var = szz - sz * mean - szu * szu / suu - szv * szv / suu;
                let sigma = (var.max(0.0) / (n - 3.0)).sqrt();
                if mean > 0.0 && sigma.is_finite() {
                    fits.push((mean as f32, sigma as f32));
                }
            }
        }
        Self::fit(&mut fits)
    }

    /// c₁, c₂ from (depth, σ) window fits.
    fn fit(fits: &mut [(f32, f32)]) -> Self {
        if fits.len() < 100 {
            return Self::default();
        }
        fits.sort_by(|a, b| a.0.total_cmp(&b.0));
        // Bins of equal count (at least 300 windows each, at most 16 bins).
        let bins = (fits.len() / 300).clamp(1, 16);
        let (len, per) = (fits.len(), fits.len() / bins);
        let mut rows: Vec<(f64, f64, f64)> = Vec::new(); // (z, σ, weight)
        for b in 0..bins {
            let chunk = &fits[b * per..((b + 1) * per).min(len)];
            let mut s: Vec<f32> = chunk.iter().map(|f| f.1).collect();
            let median = crate::math::quantile_in_place(&mut s, 0.5);
            // Windows across an edge or a crease are not noise.
            let kept: Vec<f32> = s.into_iter().filter(|&v| v <= 3.0 * median).collect();
            if kept.is_empty() {
                continue;
            }
            let rms =
                (kept.iter().map(|v| (*v as f64).powi(2)).sum::<f64>() / kept.len() as f64).sqrt();
            let z = chunk.iter().map(|f| f.0 as f64).sum::<f64>() / chunk.len() as f64;
            rows.push((z, rms, kept.len() as f64));
        }
        // Weighted least squares for σ = c₁ z + c₂ z², each ≥ 0.
        let (mut a11, mut a12, mut a22, mut b1, mut b2) = (0f64, 0f64, 0f64, 0f64, 0f64);
        for &(z, s, wt) in &rows {
            let (p, q) = (z, z * z);
            a11 += wt * p * p;
            a12 += wt * p * q;
            a22 += wt * q * q;
            b1 += wt * p * s;
            b2 += wt * q * s;
        }
        let det = a11 * a22 - a12 * a12;
        let (mut c1, mut c2) = if det.abs() > 1e-18 {
            ((b1 * a22 - b2 * a12) / det, (a11 * b2 - a12 * b1) / det)
        } else {
            (0.0, 0.0)
        };
        if c1 < 0.0 || det.abs() <= 1e-18 {
            c1 = 0.0;
            c2 = if a22 > 0.0 { (b2 / a22).max(0.0) } else { 0.0 };
        }
        if c2 < 0.0 {
            c2 = 0.0;
            c1 = if a11 > 0.0 { (b1 / a11).max(0.0) } else { 0.0 };
        }
        Self {
            linear: c1 as f32,
            quadratic: c2 as f32,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A tilted plane seen by a 320×240 camera with depth noise `sigma(z)` (a
    /// deterministic hash as the noise) and depth rounded to `step` metres.
    fn plane(sigma: impl Fn(f32) -> f32, step: f32) -> (Vec<[f32; 3]>, Vec<bool>) {
        let (w, h) = (320usize, 240usize);
        let mut pts = Vec::with_capacity(w * h);
        for y in 0..h {
            for x in 0..w {
                let z0 = 0.6 + 1.2 * y as f32 / h as f32;
                // A uniform hash in [0, 1): (u − ½)·2√3 has standard deviation 1.
                let mut v = (y * w + x) as u64 ^ 0x9E37_79B9_7F4A_7C15;
                v = (v ^ (v >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
                v = (v ^ (v >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
                let u = ((v ^ (v >> 31)) >> 40) as f32 / (1u64 << 24) as f32;
                let mut z = z0 + (u - 0.5) * 2.0 * 3f32.sqrt() * sigma(z0);
                if step > 0.0 {
                    z = (z / step).round() * step;
                }
                pts.push([
                    (x as f32 - 160.0) / 300.0 * z,
                    (y as f32 - 120.0) / 300.0 * z,
                    z,
                ]);
            }
        }
        let valid = vec![true; w * h];
        (pts, valid)
    }

    #[test]
    fn quadratic_sensor_noise_is_measured() {
        let (pts, valid) = plane(|z| 1.4e-3 * z * z, 0.001);
        let n = DepthNoise::measure(&pts, &valid, 320, 240);
        for z in [0.8f32, 1.2, 1.6] {
            let s = n.sigma(z);
            let want = 1.4e-3 * z * z;
            assert!(
                (s / want - 1.0).abs() < 0.35,
                "z {z}: measured {s}, expected {want} ({n:?})"
            );
        }
        assert!(n.sigma(1.6) > 2.5 * n.sigma(0.8), "grows with depth: {n:?}");
    }

    #[test]
    fn clean_depth_has_the_floor_only() {
        let (pts, valid) = plane(|_| 0.0, 0.0);
        let n = DepthNoise::measure(&pts, &valid, 320, 240);
        assert!(n.sigma(1.0) < 3e-4, "{n:?}");
    }
}
