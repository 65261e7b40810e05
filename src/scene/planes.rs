//! The dominant planes of a point map, found from the geometry alone: sequential RANSAC
//! on an organised sample of the pixels (each hypothesis one point and its surface
//! normal, scored on a fixed subsample, refined by least squares on its inliers), then
//! `up` from the planes that agree with each other — floor, table top and shelf boards
//! are parallel, walls and side panels are perpendicular to them — and the horizontal
//! planes cut into connected regions: the supports.
//!
//! No label name is read here: a frame without labels gets the same `up` and the same
//! supports as one with them.

use crate::math::Vec3;

/// Largest number of planes extracted.
pub const MAX_PLANES: usize = 24;
/// About this many pixels are sampled, on a regular stride.
const SAMPLE_TARGET: usize = 40_000;
/// Hypotheses per plane.
const ITERATIONS: usize = 200;
/// Points each hypothesis is scored on.
const SCORE_POINTS: usize = 2_000;
/// A point's normal must be within this angle of the plane's to be an inlier.
const NORMAL_COS: f32 = 0.9; // ≈ 25°
/// Planes within this angle are parallel; within it of 90°, perpendicular.
const PARALLEL_DEG: f32 = 10.0;

/// The inlier distance at depth `z`: 1 cm plus 0.6 % of the depth (monocular and stereo
/// depth both get noisier with distance).
pub fn tolerance(z: f32) -> f32 {
    0.01 + 0.006 * z.abs()
}

/// One plane: `normal · p = offset`, normal oriented towards the camera's up (−y).
#[derive(Clone, Debug, PartialEq)]
pub struct Plane {
    pub normal: Vec3,
    pub offset: f32,
    /// Sampled pixels (indices into the point map) within tolerance of the plane.
    pub samples: Vec<u32>,
    /// The inliers' spread about the plane relative to their depth (robust standard
    /// deviation of distance / depth): how noisy this surface is in this point map.
    pub noise: f32,
}

impl Plane {
    /// Signed distance of `p` from the plane, along the normal.
    pub fn distance(&self, p: &Vec3) -> f32 {
        self.normal.dot(p) - self.offset
    }

    /// How far from the plane a point at depth `z` still lies on it: three times the
    /// plane's own noise, at least 4 mm (so a 1.5 cm plate is not part of the table it
    /// lies on) and at most [`tolerance`].
    pub fn thickness(&self, z: f32) -> f32 {
        (3.0 * self.noise * z.abs()).clamp(0.004, tolerance(z))
    }
}

/// What the geometry says: planes, largest first, and `up` where they agree on one.
#[derive(Clone, Debug, Default)]
pub struct PlaneDetection {
    pub planes: Vec<Plane>,
    /// The sampling stride in pixels.
    pub stride: usize,
    /// Up, averaged over the horizontal planes, when the planes give one.
    pub up: Option<Vec3>,
    /// Indices into `planes` of the planes parallel to `up` (support levels).
    pub horizontal: Vec<usize>,
}

/// A tiny deterministic generator (splitmix64): the same frame gives the same planes.
struct SplitMix(u64);

impl SplitMix {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

/// A sampled pixel: its point and surface normal.
struct Sample {
    pixel: u32,
    p: Vec3,
    n: Vec3,
}

/// Surface normal at pixel (x, y) from its neighbours `s` pixels away, or `None` at an
/// edge, a hole or a depth discontinuity.
pub fn normal_at(
    points: &[[f32; 3]],
    valid: &[bool],
    width: usize,
    height: usize,
    x: usize,
    y: usize,
    s: usize,
) -> Option<Vec3> {
    let at = |x: usize, y: usize| -> Option<Vec3> {
        let i = y * width + x;
        valid[i].then(|| Vec3::from(points[i]))
    };
    let c = at(x, y)?;
    let pick = |a: Option<Vec3>, b: Option<Vec3>| match (a, b) {
        (Some(a), Some(b)) => Some(b - a),
        (Some(a), None) => Some(c - a),
        (None, Some(b)) => Some(b - c),
        (None, None) => None,
    };
    let left = (x >= s).then(|| at(x - s, y)).flatten();
    let right = (x + s < width).then(|| at(x + s, y)).flatten();
    let up = (y >= s).then(|| at(x, y - s)).flatten();
    let down = (y + s < height).then(|| at(x, y + s)).flatten();
    let dx = pick(left, right)?;
    let dy = pick(up, down)?;
    // A step much longer than the pixel footprint is a depth discontinuity.
    let limit = 0.08 * c.z.abs() * s as f32 + 0.02;
    if dx.norm() > 2.0 * limit || dy.norm() > 2.0 * limit {
        return None;
    }
    let n = dx.cross(&dy);
    let len = n.norm();
    (len > 1e-12 && len.is_finite()).then(|| n / len)
}

/// Least-squares plane through `points` (normal = smallest principal axis).
pub fn fit(points: impl Iterator<Item = Vec3>) -> Option<(Vec3, f32)> {
    let pts: Vec<nalgebra::Vector3<f64>> = points.map(|p| p.cast::<f64>()).collect();
    if pts.len() < 3 {
        return None;
    }
    let mean = pts.iter().sum::<nalgebra::Vector3<f64>>() / pts.len() as f64;
    let mut cov = nalgebra::Matrix3::<f64>::zeros();
    for p in &pts {
        let d = p - mean;
        cov += d * d.transpose();
    }
    let eig = nalgebra::SymmetricEigen::new(cov);
    let (k, _) = eig
        .eigenvalues
        .iter()
        .enumerate()
        .min_by(|a, b| a.1.total_cmp(b.1))?;
    let n = eig.eigenvectors.column(k).into_owned();
    if !n.iter().all(|v| v.is_finite()) {
        return None;
    }
    let n: Vec3 = n.normalize().cast::<f32>();
    Some((n, n.dot(&mean.cast::<f32>())))
}

/// The robust spread (1.4826 × median) of the points' distances to the plane, relative
/// to their depth.
fn relative_noise(samples: &[Sample], members: &[usize], normal: &Vec3, offset: f32) -> f32 {
    let mut rel: Vec<f32> = members
        .iter()
        .map(|&k| {
            let p = &samples[k].p;
            ((normal.dot(p) - offset) / p.z.abs().max(1e-3)).abs()
        })
        .collect();
    1.4826 * crate::math::quantile_in_place(&mut rel, 0.5)
}

fn is_inlier(normal: &Vec3, offset: f32, s: &Sample) -> bool {
    (normal.dot(&s.p) - offset).abs() < tolerance(s.p.z) && normal.dot(&s.n).abs() > NORMAL_COS
}

/// Finds the dominant planes of an organised point map and `up` from them.
pub fn detect(points: &[[f32; 3]], valid: &[bool], width: usize, height: usize) -> PlaneDetection {
    let n_valid = valid.iter().filter(|v| **v).count();
    let stride = ((n_valid as f64 / SAMPLE_TARGET as f64).sqrt().floor() as usize).max(1);
    let mut samples = Vec::new();
    for y in (0..height).step_by(stride) {
        for x in (0..width).step_by(stride) {
            let i = y * width + x;
            if !valid[i] || !points[i].iter().all(|v| v.is_finite()) {
                continue;
            }
            if let Some(n) = normal_at(points, valid, width, height, x, y, stride.max(2)) {
                samples.push(Sample {
                    pixel: i as u32,
                    p: Vec3::from(points[i]),
                    n,
                });
            }
        }
    }
    let min_inliers = (samples.len() / 400).max(100);
    let mut rng = SplitMix(0x005E_ED0F_F1A7);
    let mut remaining: Vec<usize> = (0..samples.len()).collect();
    let mut planes = Vec::new();
    while planes.len() < MAX_PLANES && remaining.len() >= min_inliers {
        let score_set: Vec<usize> = (0..SCORE_POINTS.min(remaining.len()))
            .map(|_| remaining[rng.below(remaining.len())])
            .collect();
        let mut best: Option<(usize, Vec3, f32)> = None;
        for _ in 0..ITERATIONS {
            let s = &samples[remaining[rng.below(remaining.len())]];
            let (normal, offset) = (s.n, s.n.dot(&s.p));
            let score = score_set
                .iter()
                .filter(|&&k| is_inlier(&normal, offset, &samples[k]))
                .count();
            if best.is_none_or(|b| score > b.0) {
                best = Some((score, normal, offset));
            }
        }
        let Some((_, mut normal, mut offset)) = best else {
            break;
        };
        let mut inliers: Vec<usize> = Vec::new();
        for _ in 0..3 {
            inliers = remaining
                .iter()
                .copied()
                .filter(|&k| is_inlier(&normal, offset, &samples[k]))
                .collect();
            match fit(inliers.iter().map(|&k| samples[k].p)) {
                Some((n, d)) => {
                    (normal, offset) = if n.dot(&normal) < 0.0 {
                        (-n, -d)
                    } else {
                        (n, d)
                    }
                }
                None => break,
            }
        }
        if inliers.len() < min_inliers {
            break;
        }
        if normal.y > 0.0 {
            (normal, offset) = (-normal, -offset);
        }
        let mut taken = vec![false; samples.len()];
        for &k in &inliers {
            taken[k] = true;
        }
        remaining.retain(|&k| !taken[k]);
        let noise = relative_noise(&samples, &inliers, &normal, offset);
        planes.push(Plane {
            normal,
            offset,
            samples: inliers.iter().map(|&k| samples[k].pixel).collect(),
            noise,
        });
    }
    planes.sort_by_key(|p| std::cmp::Reverse(p.samples.len()));
    let (up, mut horizontal) = agree_on_up(&planes);
    if let Some(up) = up {
        let taken: Vec<bool> = {
            let mut t = vec![false; samples.len()];
            for &k in &remaining {
                t[k] = true;
            }
            t.iter().map(|r| !r).collect()
        };
        for level in support_levels(&samples, &taken, up, &planes, &horizontal) {
            horizontal.push(planes.len());
            planes.push(level);
        }
    }
    PlaneDetection {
        planes,
        stride,
        up,
        horizontal,
    }
}

/// Support levels RANSAC left out (thin shelf boards, small table tops, seen at a
/// grazing angle): with `up` known, the heights along up of the unclaimed samples whose
/// normal faces up are histogrammed (1 cm bins), and every peak of enough points that is
/// not an existing level becomes a horizontal plane, refined on its points.
fn support_levels(
    samples: &[Sample],
    taken: &[bool],
    up: Vec3,
    planes: &[Plane],
    horizontal: &[usize],
) -> Vec<Plane> {
    const BIN: f32 = 0.01;
    let facing: Vec<usize> = (0..samples.len())
        .filter(|&k| !taken[k] && samples[k].n.dot(&up).abs() > 0.94)
        .collect();
    let min_points = (samples.len() / 500).max(60);
    if facing.len() < min_points {
        return Vec::new();
    }
    let heights: Vec<f32> = facing.iter().map(|&k| up.dot(&samples[k].p)).collect();
    let lo = heights.iter().copied().fold(f32::INFINITY, f32::min);
    let hi = heights.iter().copied().fold(f32::NEG_INFINITY, f32::max);
    let bins = (((hi - lo) / BIN) as usize + 1).min(100_000);
    let mut hist = vec![0usize; bins + 2];
    for h in &heights {
        hist[((h - lo) / BIN) as usize + 1] += 1;
    }
    // Existing levels, as heights along up.
    let mut levels: Vec<f32> = horizontal
        .iter()
        .map(|&k| {
            let p = &planes[k];
            p.offset * p.normal.dot(&up).signum()
        })
        .collect();
    let mut out = Vec::new();
    let mut order: Vec<usize> = (1..=bins).collect();
    // Three adjacent bins together: a level straddling a bin edge counts whole.
    let window = |b: usize| hist[b - 1] + hist[b] + hist[b + 1];
    order.sort_by_key(|&b| std::cmp::Reverse(window(b)));
    for b in order {
        if window(b) < min_points || out.len() >= MAX_PLANES {
            break;
        }
        let centre = lo + (b as f32 - 0.5) * BIN;
        if levels.iter().any(|l| (l - centre).abs() < 0.03) {
            continue;
        }
        let members: Vec<usize> = facing
            .iter()
            .zip(&heights)
            .filter(|(k, h)| (*h - centre).abs() < tolerance(samples[**k].p.z).max(1.5 * BIN))
            .map(|(k, _)| *k)
            .collect();
        if members.len() < min_points {
            continue;
        }
        let Some((mut normal, mut offset)) = fit(members.iter().map(|&k| samples[k].p)) else {
            continue;
        };
        if normal.dot(&up) < 0.0 {
            (normal, offset) = (-normal, -offset);
        }
        // A tilted fit is not a level (two levels averaged, or a ramp).
        if normal.dot(&up) < PARALLEL_DEG.to_radians().cos() {
            continue;
        }
        let noise = relative_noise(samples, &members, &normal, offset);
        levels.push(centre);
        out.push(Plane {
            normal,
            offset,
            samples: members.iter().map(|&k| samples[k].pixel).collect(),
            noise,
        });
    }
    out
}

/// `up` from planes: each plane's normal is a candidate, scored by the points of the
/// planes parallel to it (support levels agree) plus a quarter of those perpendicular to
/// it (walls, panels), times a prior that the camera is not upside down or looking
/// straight down. Only a plane the camera sees from the side its normal points to can
/// give `up` (a floor or a top is seen from above): at a 45° pitch a wall's normal is as
/// close to the camera's −y as a top's, but the camera sees the wall from the other
/// side. The winner's parallel planes are averaged.
fn agree_on_up(planes: &[Plane]) -> (Option<Vec3>, Vec<usize>) {
    let par = PARALLEL_DEG.to_radians().cos();
    let perp = PARALLEL_DEG.to_radians().sin();
    let camera_up = Vec3::new(0.0, -1.0, 0.0);
    let mut best: Option<(f32, usize)> = None;
    for (c, cand) in planes.iter().enumerate() {
        // The camera (the origin) on the side the normal points to: `normal · 0 > offset`.
        if cand.offset >= 0.0 {
            continue;
        }
        let prior = cand.normal.dot(&camera_up);
        // More than 70° from the camera's up: a wall, not a floor (or a view from above,
        // which the planes cannot tell from a wall).
        if prior < 0.34 {
            continue;
        }
        let mut score = 0.0;
        for p in planes {
            let cos = p.normal.dot(&cand.normal).abs();
            if cos > par {
                score += p.samples.len() as f32;
            } else if cos < perp {
                score += 0.25 * p.samples.len() as f32;
            }
        }
        let score = score * (0.25 + 0.75 * prior);
        if best.is_none_or(|b| score > b.0) {
            best = Some((score, c));
        }
    }
    let Some((_, c)) = best else {
        return (None, Vec::new());
    };
    let cand = planes[c].normal;
    let horizontal: Vec<usize> = (0..planes.len())
        .filter(|&k| planes[k].normal.dot(&cand).abs() > par)
        .collect();
    let sum: Vec3 = horizontal
        .iter()
        .map(|&k| {
            let n = planes[k].normal;
            let n = if n.dot(&cand) < 0.0 { -n } else { n };
            n * planes[k].samples.len() as f32
        })
        .sum();
    let up = (sum.norm() > 1e-9).then(|| sum.normalize());
    (up, horizontal)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 200×150 camera looking at a floor 1.2 m below it and a table top 0.45 m below it
    /// in front of a wall, with the camera pitched down by `pitch` and rolled by `roll`.
    fn room(pitch_deg: f32, roll_deg: f32) -> (Vec<[f32; 3]>, Vec<bool>, Vec3) {
        let (w, h) = (200usize, 150usize);
        let f = 160.0;
        let (pitch, roll) = (pitch_deg.to_radians(), roll_deg.to_radians());
        // World: y up; camera at origin looking along +z, pitched down, rolled.
        let rot = nalgebra::Rotation3::from_axis_angle(&Vec3::z_axis(), roll)
            * nalgebra::Rotation3::from_axis_angle(&Vec3::x_axis(), pitch);
        let mut pts = vec![[f32::INFINITY; 3]; w * h];
        let mut valid = vec![false; w * h];
        for y in 0..h {
            for x in 0..w {
                // Camera ray in OpenCV (y down) → world (y up).
                let d_cam = Vec3::new((x as f32 - 100.0) / f, (y as f32 - 75.0) / f, 1.0);
                let d = rot * Vec3::new(d_cam.x, -d_cam.y, d_cam.z);
                let mut best = f32::INFINITY;
                // Floor y = -1.2, table top y = -0.45 for x in [-0.4, 0.4], z in [1, 1.8].
                if d.y < 0.0 {
                    let t = -1.2 / d.y;
                    best = best.min(t);
                    let t2 = -0.45 / d.y;
                    let q = d * t2;
                    if q.x.abs() < 0.4 && (1.0..1.8).contains(&q.z) {
                        best = best.min(t2);
                    }
                }
                // Wall z = 3.
                if d.z > 0.0 {
                    best = best.min(3.0 / d.z);
                }
                if best.is_finite() {
                    let q = d * best;
                    // World → camera: inverse rotation, then y flipped back to OpenCV.
                    let c = rot.inverse() * q;
                    pts[y * w + x] = [c.x, -c.y, c.z];
                    valid[y * w + x] = true;
                }
            }
        }
        let up_world = Vec3::new(0.0, 1.0, 0.0);
        let u = rot.inverse() * up_world;
        (pts, valid, Vec3::new(u.x, -u.y, u.z))
    }

    #[test]
    fn up_comes_from_the_parallel_planes_whatever_the_pitch_and_roll() {
        for (pitch, roll) in [(20.0, 0.0), (45.0, 0.0), (30.0, 30.0), (10.0, -20.0)] {
            let (pts, valid, truth) = room(pitch, roll);
            let d = detect(&pts, &valid, 200, 150);
            let up = d.up.expect("up");
            let err = up.dot(&truth).clamp(-1.0, 1.0).acos().to_degrees();
            assert!(err < 1.0, "pitch {pitch} roll {roll}: up {err:.2}° off");
            assert!(
                d.horizontal.len() >= 2,
                "floor and table: {:?}",
                d.horizontal
            );
        }
    }
}
