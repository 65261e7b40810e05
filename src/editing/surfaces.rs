//! The things of a frame as surfaces joined where they bulge: a model-free segmentation
//! of an organised point map in the manner of LCCP (Stein et al., "Object Partitioning
//! using Local Convexity", CVPR 2014), on pixels instead of supervoxels, with every
//! tolerance from the frame's measured depth noise ([`DepthNoise`]).
//!
//! 1. Normals and roughness by principal components of the points in a window
//!    (summed-area tables, so each pixel costs the same at any window size).
//! 2. Facets: regions grown from the smoothest pixels over 3D-contiguous neighbours
//!    whose normal stays within 18° of the region's mean normal, so a region stops at a
//!    box's edge however gradually the windowed normals blend across it.
//! 3. Facets joined where they meet convexly (the normals open away from each other:
//!    a box's top and side) or smoothly (a bowl's curved inside); a concave crease (a
//!    box standing on a box, a cup on a saucer) keeps them apart.
//! 4. What is left (crease pixels) takes the segment of its nearest labelled pixel.
//! 5. A segment mostly enclosed by another and not in front of it is its inside (a
//!    bowl's, a tin's); a small fragment joins the segment it mostly borders.
//! 6. Two segments whose large flat faces lie on one plane, with only nearer surfaces
//!    (or the sensor's shadow beside them) between them in the image, are one thing
//!    seen around an occluder.

use std::collections::HashMap;

use crate::math::Vec3;
use crate::scene::depth_noise::DepthNoise;

/// No segment.
pub const NONE: u32 = u32::MAX;

/// Facets whose normals stay within this of their mean normal (degrees).
const FACET_DEG: f32 = 18.0;
/// Facet normals closer than this are one surface whatever the sign of the crease.
const FLAT_DEG: f32 = 12.0;
/// Pixel normals closer than this across a junction make it smooth (a curved surface,
/// not a crease).
const SMOOTH_DEG: f32 = 14.0;

/// Per-pixel normals (towards the camera; `None` where the window holds too few points)
/// and roughness (the standard deviation of the window's points about their plane).
#[derive(Clone, Debug)]
pub struct Normals {
    pub normal: Vec<Option<Vec3>>,
    pub roughness: Vec<f32>,
    /// The window half-size in pixels.
    pub radius: usize,
}

/// The normals of an organised point map over windows of half-size `radius`.
pub fn normals(
    points: &[[f32; 3]],
    valid: &[bool],
    width: usize,
    height: usize,
    radius: usize,
) -> Normals {
    let (w, h) = (width, height);
    // Summed-area tables of 1, x, y, z and their products, about a reference point so
    // that the sums keep their precision.
    let reference = {
        let (mut s, mut n) = (nalgebra::Vector3::<f64>::zeros(), 0f64);
        for (p, _) in points.iter().zip(valid).filter(|(_, v)| **v) {
            s += nalgebra::Vector3::new(p[0] as f64, p[1] as f64, p[2] as f64);
            n += 1.0;
        }
        if n > 0.0 { s / n } else { s }
    };
    let stride = w + 1;
    let mut sat = vec![[0f64; 10]; stride * (h + 1)];
    for y in 0..h {
        let mut row = [0f64; 10];
        for x in 0..w {
            let i = y * w + x;
            if valid[i] {
                let p = points[i];
                let (a, b, c) = (
                    p[0] as f64 - reference.x,
                    p[1] as f64 - reference.y,
                    p[2] as f64 - reference.z,
                );
                let v = [1.0, a, b, c, a * a, a * b, a * c, b * b, b * c, c * c];
                for k in 0..10 {
                    row[k] += v[k];
                }
            }
            let above = sat[y * stride + x + 1];
            let cell = &mut sat[(y + 1) * stride + x + 1];
            for k in 0..10 {
                cell[k] = above[k] + row[k];
            }
        }
    }
    let r = radius as i64;
    let full = ((2 * r + 1) * (2 * r + 1)) as f64;
    let mut normal = vec![None; w * h];
    let mut roughness = vec![f32::NAN; w * h];
    for y in 0..h {
        let (y0, y1) = (
            (y as i64 - r).max(0) as usize,
            (y as i64 + r + 1).min(h as i64) as usize,
        );
        for x in 0..w {
            let i = y * w + x;
            if !valid[i] {
                continue;
            }
            let (x0, x1) = (
                (x as i64 - r).max(0) as usize,
                (x as i64 + r + 1).min(w as i64) as usize,
            );
            let (a, b, c, d) = (
                &sat[y0 * stride + x0],
                &sat[y0 * stride + x1],
                &sat[y1 * stride + x0],
                &sat[y1 * stride + x1],
            );
            let s: [f64; 10] = std::array::from_fn(|k| d[k] - b[k] - c[k] + a[k]);
            let n = s[0];
            if n < 0.6 * full || n < 4.0 {
                continue;
            }
            let m = [s[1] / n, s[2] / n, s[3] / n];
            let cov = [
                [
                    s[4] / n - m[0] * m[0],
                    s[5] / n - m[0] * m[1],
                    s[6] / n - m[0] * m[2],
                ],
                [0.0, s[7] / n - m[1] * m[1], s[8] / n - m[1] * m[2]],
                [0.0, 0.0, s[9] / n - m[2] * m[2]],
            ];
            let Some((lambda, v)) = smallest_eigen(&cov) else {
                continue;
            };
            let mut nv = Vec3::new(v[0] as f32, v[1] as f32, v[2] as f32);
            let p = Vec3::from(points[i]);
            if nv.dot(&p) > 0.0 {
                nv = -nv;
            }
            normal[i] = Some(nv);
            roughness[i] = lambda.max(0.0).sqrt() as f32;
        }
    }
    Normals {
        normal,
        roughness,
        radius,
    }
}

/// The smallest eigenvalue of a symmetric 3×3 matrix (upper triangle given) and its unit
/// eigenvector, in closed form (trigonometric solution of the characteristic cubic).
fn smallest_eigen(c: &[[f64; 3]; 3]) -> Option<(f64, [f64; 3])> {
    let (a00, a01, a02, a11, a12, a22) = (c[0][0], c[0][1], c[0][2], c[1][1], c[1][2], c[2][2]);
    let p1 = a01 * a01 + a02 * a02 + a12 * a12;
    let q = (a00 + a11 + a22) / 3.0;
    let p2 = (a00 - q).powi(2) + (a11 - q).powi(2) + (a22 - q).powi(2) + 2.0 * p1;
    let p = (p2 / 6.0).sqrt();
    if p.is_nan() || p <= 1e-18 {
        return None;
    }
    let b = |v: f64, diag: bool| (if diag { v - q } else { v }) / p;
    let (b00, b01, b02, b11, b12, b22) = (
        b(a00, true),
        b(a01, false),
        b(a02, false),
        b(a11, true),
        b(a12, false),
        b(a22, true),
    );
    let det = b00 * (b11 * b22 - b12 * b12) - b01 * (b01 * b22 - b12 * b02)
        + b02 * (b01 * b12 - b11 * b02);
    let phi = (det / 2.0).clamp(-1.0, 1.0).acos() / 3.0;
    let lambda = q + 2.0 * p * (phi + 2.0 * std::f64::consts::PI / 3.0).cos();
    // The eigenvector is orthogonal to the rows of (A − λI): the largest cross product.
    let rows = [
        [a00 - lambda, a01, a02],
        [a01, a11 - lambda, a12],
        [a02, a12, a22 - lambda],
    ];
    let cross = |u: &[f64; 3], v: &[f64; 3]| {
        [
            u[1] * v[2] - u[2] * v[1],
            u[2] * v[0] - u[0] * v[2],
            u[0] * v[1] - u[1] * v[0],
        ]
    };
    let cands = [
        cross(&rows[0], &rows[1]),
        cross(&rows[0], &rows[2]),
        cross(&rows[1], &rows[2]),
    ];
    let norm = |v: &[f64; 3]| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    let best = cands.iter().max_by(|a, b| norm(a).total_cmp(&norm(b)))?;
    let len = norm(best);
    (len > 0.0 && len.is_finite()).then(|| (lambda, [best[0] / len, best[1] / len, best[2] / len]))
}

/// The frame the segmentation runs on.
pub struct Frame<'a> {
    pub points: &'a [[f32; 3]],
    pub valid: &'a [bool],
    pub width: usize,
    pub height: usize,
    /// Focal length in pixels (the pixel footprint is z / f).
    pub focal: f32,
    pub noise: DepthNoise,
    pub normals: &'a Normals,
}

impl Frame<'_> {
    #[inline]
    fn p(&self, i: usize) -> Vec3 {
        Vec3::from(self.points[i])
    }

    /// Whether neighbouring points `a`, `b` (`pixels` apart) lie on one surface: closer in
    /// 3D than a few pixel footprints and the depth noise allow.
    #[inline]
    fn contiguous(&self, a: usize, b: usize, pixels: f32) -> bool {
        let (pa, pb) = (self.p(a), self.p(b));
        let z = pa.z.abs().max(pb.z.abs());
        (pa - pb).norm() < (pixels + 3.0) * z / self.focal + 4.0 * self.noise.sigma(z)
    }
}

/// The 4-neighbours of pixel `i` in a `w`×`h` grid (left, right, up, down; `None` past
/// the edge).
#[inline]
pub fn neighbours4(i: usize, w: usize, h: usize) -> [Option<usize>; 4] {
    let (x, y) = (i % w, i / w);
    [
        (x > 0).then(|| i - 1),
        (x + 1 < w).then(|| i + 1),
        (y > 0).then(|| i - w),
        (y + 1 < h).then(|| i + w),
    ]
}

/// A minimal union–find.
struct Sets(Vec<u32>);

impl Sets {
    fn new(n: usize) -> Self {
        Self((0..n as u32).collect())
    }

    fn find(&mut self, mut a: u32) -> u32 {
        while self.0[a as usize] != a {
            let up = self.0[self.0[a as usize] as usize];
            self.0[a as usize] = up;
            a = up;
        }
        a
    }

    fn join(&mut self, a: u32, b: u32) {
        let (a, b) = (self.find(a), self.find(b));
        if a != b {
            self.0[a.max(b) as usize] = a.min(b);
        }
    }
}

/// Segments the `candidate` pixels of `frame` (the valid pixels on no support or wall):
/// per pixel a segment id, or [`NONE`].
pub fn segment(frame: &Frame, candidate: &[bool]) -> Vec<u32> {
    let n = frame.width * frame.height;
    let valid_count = frame.valid.iter().filter(|v| **v).count();
    // Sizes scale with the image: 640×480 sensor frames hold ~200 000 valid pixels.
    let scale = (valid_count as f32 / 200_000.0).max(0.05);
    let facets = grow_facets(frame, candidate, ((30.0 * scale) as usize).max(8));
    let mut label = join_facets(frame, &facets);
    // Crease pixels first take their nearest segment, so that segments border each
    // other directly for the two steps after.
    fill(frame, candidate, &mut label);
    absorb(frame, &mut label, ((800.0 * scale) as usize).max(40));
    join_around_occluders(
        frame,
        candidate,
        &facets,
        &mut label,
        ((150.0 * scale) as usize).max(30),
    );
    compact(&mut label);
    debug_assert_eq!(label.len(), n);
    label
}

/// Step 2: facets (ids dense from 0), small ones dropped to [`NONE`].
fn grow_facets(frame: &Frame, candidate: &[bool], min_pixels: usize) -> Vec<u32> {
    let (w, h) = (frame.width, frame.height);
    let n = w * h;
    let nr = frame.normals;
    let smoothness = |i: usize| {
        let z = frame.points[i][2].abs();
        nr.roughness[i] / frame.noise.sigma(z)
    };
    let mut order: Vec<u32> = (0..n)
        .filter(|&i| candidate[i] && nr.normal[i].is_some())
        .map(|i| i as u32)
        .collect();
    order.sort_by(|&a, &b| smoothness(a as usize).total_cmp(&smoothness(b as usize)));
    let cos_max = FACET_DEG.to_radians().cos();
    let mut label = vec![NONE; n];
    let mut sizes: Vec<usize> = Vec::new();
    let mut queue = std::collections::VecDeque::new();
    for &s in &order {
        let s = s as usize;
        if label[s] != NONE {
            continue;
        }
        let id = sizes.len() as u32;
        label[s] = id;
        let mut sum = nr.normal[s].unwrap_or_default();
        let mut size = 1;
        queue.push_back(s);
        while let Some(i) = queue.pop_front() {
            let nbrs = neighbours4(i, w, h);
            for j in nbrs.into_iter().flatten() {
                if label[j] != NONE || !candidate[j] {
                    continue;
                }
                let Some(nj) = nr.normal[j] else { continue };
                if !frame.contiguous(i, j, 1.0) {
                    continue;
                }
                if nj.dot(&sum) < cos_max * sum.norm() {
                    continue;
                }
                label[j] = id;
                sum += nj;
                size += 1;
                queue.push_back(j);
            }
        }
        sizes.push(size);
    }
    for l in label.iter_mut() {
        if *l != NONE && sizes[*l as usize] < min_pixels {
            *l = NONE;
        }
    }
    label
}

/// The mean normal of each id of `label`.
fn mean_normals(frame: &Frame, label: &[u32], count: usize) -> Vec<Vec3> {
    let mut sums = vec![Vec3::zeros(); count];
    for (i, &l) in label.iter().enumerate() {
        if l != NONE
            && let Some(nv) = frame.normals.normal[i]
        {
            sums[l as usize] += nv;
        }
    }
    sums.into_iter()
        .map(|s| {
            let len = s.norm();
            if len > 0.0 { s / len } else { s }
        })
        .collect()
}

/// Step 3: facets joined where they meet convexly or smoothly.
fn join_facets(frame: &Frame, facets: &[u32]) -> Vec<u32> {
    let (w, h) = (frame.width, frame.height);
    let count = facets
        .iter()
        .filter(|&&l| l != NONE)
        .map(|&l| l + 1)
        .max()
        .unwrap_or(0) as usize;
    let means = mean_normals(frame, facets, count);
    let gap = frame.normals.radius.max(2) as i64;
    let offsets: Vec<(i64, i64)> = (0..=gap)
        .flat_map(|dy| (-gap..=gap).map(move |dx| (dx, dy)))
        .filter(|&(dx, dy)| (dy > 0 || dx > 0) && dx * dx + dy * dy <= gap * gap)
        .collect();
    let (cos_flat, cos_smooth) = (FLAT_DEG.to_radians().cos(), SMOOTH_DEG.to_radians().cos());
    // (facet a < facet b) → [pairs, convex pairs, smooth pairs]
    let mut pairs: HashMap<(u32, u32), [u32; 3]> = HashMap::new();
    for y in 0..h as i64 {
        for x in 0..w as i64 {
            let a = (y as usize) * w + x as usize;
            let la = facets[a];
            if la == NONE {
                continue;
            }
            for &(dx, dy) in &offsets {
                let (bx, by) = (x + dx, y + dy);
                if bx < 0 || by < 0 || bx >= w as i64 || by >= h as i64 {
                    continue;
                }
                let b = by as usize * w + bx as usize;
                let lb = facets[b];
                if lb == NONE || lb == la {
                    continue;
                }
                let dist = ((dx * dx + dy * dy) as f32).sqrt();
                if !frame.contiguous(a, b, dist) {
                    continue;
                }
                let (na, nb) = (means[la as usize], means[lb as usize]);
                let (pa, pb) = (frame.p(a), frame.p(b));
                let convex = (na - nb).dot(&(pa - pb)) > 0.0 || na.dot(&nb) > cos_flat;
                let smooth = match (frame.normals.normal[a], frame.normals.normal[b]) {
                    (Some(x), Some(y)) => x.dot(&y) > cos_smooth,
                    _ => false,
                };
                let key = if la < lb { (la, lb) } else { (lb, la) };
                let e = pairs.entry(key).or_insert([0; 3]);
                e[0] += 1;
                e[1] += convex as u32;
                e[2] += smooth as u32;
            }
        }
    }
    let mut sets = Sets::new(count);
    let mut keys: Vec<_> = pairs.into_iter().collect();
    keys.sort_unstable_by_key(|(k, _)| *k);
    for ((a, b), [total, convex, smooth]) in keys {
        if total >= 3 && (2 * convex > total || 10 * smooth > 7 * total) {
            sets.join(a, b);
        }
    }
    facets
        .iter()
        .map(|&l| if l == NONE { NONE } else { sets.find(l) })
        .collect()
}

/// Step 5: insides of containers and small fragments join the segment around them.
fn absorb(frame: &Frame, label: &mut [u32], small: usize) {
    let (w, h) = (frame.width, frame.height);
    for _ in 0..3 {
        let mut size: HashMap<u32, usize> = HashMap::new();
        for &l in label.iter() {
            if l != NONE {
                *size.entry(l).or_default() += 1;
            }
        }
        // src → (boundary pairs, and per neighbour: pairs, pairs where src is not in front)
        let mut border: HashMap<u32, (u32, HashMap<u32, (u32, u32)>)> = HashMap::new();
        let mut visit = |s: usize, o: usize| {
            let ls = label[s];
            if ls == NONE || label[o] == ls {
                return;
            }
            let e = border.entry(ls).or_default();
            e.0 += 1;
            let lo = label[o];
            if lo == NONE {
                return;
            }
            let (zs, zo) = (frame.points[s][2], frame.points[o][2]);
            let behind = zs - zo > -3.0 * frame.noise.sigma(zs);
            let c = e.1.entry(lo).or_default();
            c.0 += 1;
            c.1 += behind as u32;
        };
        for y in 0..h {
            for x in 0..w {
                let i = y * w + x;
                if x + 1 < w {
                    visit(i, i + 1);
                    visit(i + 1, i);
                }
                if y + 1 < h {
                    visit(i, i + w);
                    visit(i + w, i);
                }
            }
        }
        let mut moves: Vec<(u32, u32)> = Vec::new();
        let mut srcs: Vec<_> = border.into_iter().collect();
        srcs.sort_unstable_by_key(|(k, _)| *k);
        for (src, (total, nbrs)) in srcs {
            if total < 20 {
                continue;
            }
            let Some((&dst, &(pairs, behind))) = nbrs
                .iter()
                .max_by_key(|(l, (pairs, _))| (*pairs, std::cmp::Reverse(**l)))
            else {
                continue;
            };
            let frac = pairs as f32 / total as f32;
            let (s_size, d_size) = (size[&src], size[&dst]);
            let inside = frac > 0.6 && behind as f32 > 0.7 * pairs as f32;
            let fragment = s_size < small && frac > 0.4 && d_size > s_size;
            if inside || fragment {
                moves.push((src, dst));
            }
        }
        if moves.is_empty() {
            break;
        }
        // Chains (a → b → c) resolve to their end; a pair pointing at each other keeps
        // the larger.
        let map: HashMap<u32, u32> = moves.into_iter().collect();
        let resolve = |mut l: u32| {
            for _ in 0..8 {
                match map.get(&l) {
                    Some(&next) if next != l => l = next,
                    _ => break,
                }
            }
            l
        };
        for l in label.iter_mut() {
            if *l != NONE {
                *l = resolve(*l);
            }
        }
    }
}

/// A large flat face of a segment: its plane and its pixels' centre in the image.
struct Face {
    segment: u32,
    normal: Vec3,
    centroid: Vec3,
    pixel: (f32, f32),
}

/// Step 6: segments whose large flat faces lie on one plane with only nearer surfaces
/// between them in the image.
fn join_around_occluders(
    frame: &Frame,
    candidate: &[bool],
    facets: &[u32],
    label: &mut [u32],
    min_face: usize,
) {
    let w = frame.width;
    // Facets by pixels, with the segment they ended in.
    let mut members: HashMap<u32, Vec<usize>> = HashMap::new();
    for (i, &f) in facets.iter().enumerate() {
        if f != NONE && label[i] != NONE {
            members.entry(f).or_default().push(i);
        }
    }
    let mut faces: Vec<Face> = Vec::new();
    let mut keys: Vec<_> = members.keys().copied().collect();
    keys.sort_unstable();
    for f in keys {
        let px = &members[&f];
        if px.len() < min_face {
            continue;
        }
        let pts: Vec<nalgebra::Vector3<f64>> =
            px.iter().map(|&i| frame.p(i).cast::<f64>()).collect();
        let mean = pts.iter().sum::<nalgebra::Vector3<f64>>() / pts.len() as f64;
        let mut cov = nalgebra::Matrix3::<f64>::zeros();
        for p in &pts {
            let d = p - mean;
            cov += d * d.transpose();
        }
        cov /= pts.len() as f64;
        let c = [
            [cov[(0, 0)], cov[(0, 1)], cov[(0, 2)]],
            [0.0, cov[(1, 1)], cov[(1, 2)]],
            [0.0, 0.0, cov[(2, 2)]],
        ];
        let Some((lambda, v)) = smallest_eigen(&c) else {
            continue;
        };
        let centroid = mean.cast::<f32>();
        let flat_within = (3.0 * frame.noise.sigma(centroid.z)).max(0.004) as f64;
        if lambda.max(0.0).sqrt() > flat_within {
            continue;
        }
        let (sx, sy) = px.iter().fold((0f64, 0f64), |(a, b), &i| {
            (a + (i % w) as f64, b + (i / w) as f64)
        });
        faces.push(Face {
            segment: label[px[0]],
            normal: Vec3::new(v[0] as f32, v[1] as f32, v[2] as f32),
            centroid,
            pixel: ((sx / px.len() as f64) as f32, (sy / px.len() as f64) as f32),
        });
    }
    let mut sets: HashMap<u32, u32> = HashMap::new();
    let find = |sets: &HashMap<u32, u32>, mut s: u32| {
        while let Some(&p) = sets.get(&s) {
            if p == s {
                break;
            }
            s = p;
        }
        s
    };
    let cos_par = 8f32.to_radians().cos();
    for (ia, a) in faces.iter().enumerate() {
        for b in &faces[ia + 1..] {
            let (sa, sb) = (find(&sets, a.segment), find(&sets, b.segment));
            if sa == sb {
                continue;
            }
            let tol = 0.01 + 3.0 * frame.noise.sigma(a.centroid.z.max(b.centroid.z));
            if a.normal.dot(&b.normal).abs() < cos_par
                || a.normal.dot(&(b.centroid - a.centroid)).abs() > tol
                || b.normal.dot(&(a.centroid - b.centroid)).abs() > tol
            {
                continue;
            }
            if occluded_between(frame, candidate, label, a, b) {
                sets.insert(sa.max(sb), sa.min(sb));
            }
        }
    }
    if sets.is_empty() {
        return;
    }
    for l in label.iter_mut() {
        if *l != NONE {
            *l = find(&sets, *l);
        }
    }
}

/// Whether the image line between faces `a` and `b` crosses only nearer surfaces of
/// other segments (or pixels without depth, the sensor's shadow beside an occluder) and
/// at least one nearer surface.
fn occluded_between(frame: &Frame, candidate: &[bool], label: &[u32], a: &Face, b: &Face) -> bool {
    let (w, h) = (frame.width, frame.height);
    let (ra, rb) = (a.segment, b.segment);
    let mut nearer = false;
    let plane_offset = a.normal.dot(&a.centroid);
    for k in 0..=40 {
        let t = k as f32 / 40.0;
        let (u, v) = (
            a.pixel.0 + (b.pixel.0 - a.pixel.0) * t,
            a.pixel.1 + (b.pixel.1 - a.pixel.1) * t,
        );
        let (x, y) = (u.round() as i64, v.round() as i64);
        if x < 0 || y < 0 || x >= w as i64 || y >= h as i64 {
            return false;
        }
        let j = y as usize * w + x as usize;
        if label[j] == ra || label[j] == rb {
            continue;
        }
        if !frame.valid[j] {
            continue;
        }
        if !candidate[j] || label[j] == NONE {
            return false;
        }
        // The depth of a's plane along this pixel's ray (the ray through the point).
        let p = frame.p(j);
        let ray = p / p.z;
        let denom = a.normal.dot(&ray);
        if denom.abs() < 1e-6 {
            return false;
        }
        let z_plane = plane_offset / denom;
        if p.z >= z_plane - 0.01 {
            return false;
        }
        nearer = true;
    }
    nearer
}

/// Step 4: candidate pixels without a segment take their nearest segment's (a
/// breadth-first flood from the labelled pixels over the candidates).
fn fill(frame: &Frame, candidate: &[bool], label: &mut [u32]) {
    let (w, h) = (frame.width, frame.height);
    let mut queue: std::collections::VecDeque<usize> =
        (0..w * h).filter(|&i| label[i] != NONE).collect();
    while let Some(i) = queue.pop_front() {
        let nbrs = neighbours4(i, w, h);
        for j in nbrs.into_iter().flatten() {
            if label[j] == NONE && candidate[j] {
                label[j] = label[i];
                queue.push_back(j);
            }
        }
    }
}

/// Renumbers segments 0, 1, … in order of first appearance.
fn compact(label: &mut [u32]) {
    let mut map: HashMap<u32, u32> = HashMap::new();
    for l in label.iter_mut() {
        if *l != NONE {
            let next = map.len() as u32;
            *l = *map.entry(*l).or_insert(next);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_closed_form_eigenvector_is_the_plane_normal() {
        // Points spread on the plane z = 0.5 x: covariance with a null direction.
        let n = Vec3::new(-0.5, 0.0, 1.0).normalize();
        let mut cov = [[0f64; 3]; 3];
        let pts: Vec<Vec3> = (0..50)
            .map(|k| {
                let (a, b) = ((k % 7) as f32 - 3.0, (k / 7) as f32 - 3.0);
                Vec3::new(a, b, 0.5 * a)
            })
            .collect();
        let mean = pts.iter().sum::<Vec3>() / pts.len() as f32;
        for p in &pts {
            let d = (p - mean).cast::<f64>();
            for r in 0..3 {
                for c in r..3 {
                    cov[r][c] += d[r] * d[c] / pts.len() as f64;
                }
            }
        }
        let (lambda, v) = smallest_eigen(&cov).expect("eigen");
        assert!(lambda.abs() < 1e-9, "{lambda}");
        let v = Vec3::new(v[0] as f32, v[1] as f32, v[2] as f32);
        assert!(v.dot(&n).abs() > 0.9999, "{v:?}");
    }
}
