//! Click-to-segment on the organised point map: a region grown from the clicked pixels
//! over 4-neighbours joined by 3D continuity (a depth step within a fraction of the
//! depth) and, optionally, colour, stopping at the scene's planes (the supports the
//! object stands on, the walls behind it) and at depth discontinuities. No network: the
//! geometry of a metric point map separates a thing from what it stands on.
//!
//! [`SegmentIndex`] holds what depends only on the scene (which pixels lie on a detected
//! plane), computed once; each click is then a flood fill over the object's own pixels.

use super::surfaces;
use crate::math::Vec3;
use crate::scene::Scene;
use crate::scene::depth_noise::DepthNoise;
use crate::scene::planes::{self, PlaneDetection};

/// How far a region grows.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GrowOptions {
    /// Largest depth step between neighbours, as a fraction of the depth (0.02 = 2 cm at
    /// 1 m).
    pub depth_step: f32,
    /// Largest colour step between neighbours (max over R, G, B, 0–255); `None` (the
    /// default: texture and printed labels have sharp colour edges) ignores colour.
    pub colour_step: Option<u8>,
    /// How far a neighbour may lie off the surface through the current pixel (its
    /// tangent plane), as a fraction of the depth: small where one thing stands flush on
    /// or against another (a bottle on a shelf's lip), while the surface itself curves
    /// smoothly from pixel to pixel.
    /// `None` (the default) takes it from the point map's own noise.
    pub bend: Option<f32>,
    /// Whether the segment grows across creases (a box's edges, a laptop's hinge).
    pub creases: bool,
}

impl Default for GrowOptions {
    fn default() -> Self {
        Self {
            depth_step: 0.02,
            colour_step: None,
            bend: None,
            creases: true,
        }
    }
}

/// No plane at this pixel.
const NO_PLANE: u8 = u8::MAX;

/// The per-scene part of segmentation: the detected planes and, per pixel, the plane it
/// lies on.
#[derive(Clone, Debug)]
pub struct SegmentIndex {
    pub width: usize,
    pub height: usize,
    pub detection: PlaneDetection,
    /// Per pixel: the index into `detection.planes`, or `u8::MAX`.
    plane_of: Vec<u8>,
    /// The point map's noise: robust spread of a pixel's depth about its neighbour's
    /// tangent plane, as a fraction of the depth.
    pub surface_noise: f32,
    /// The depth noise as a function of depth, measured from the frame.
    pub noise: DepthNoise,
    /// Per pixel on no plane: its surface segment ([`surfaces::segment`]), or
    /// [`surfaces::NONE`].
    segment_of: Vec<u32>,
    /// The pixels of each surface segment, sorted.
    segments: Vec<Vec<u32>>,
}

/// Above this many pixels the index is built on a regular subset of the pixels (every
/// `s`-th in each direction) and carried back to every pixel ([`SegmentIndex::new`]).
const INDEX_PIXELS: usize = 1_400_000;

/// A plane region smaller than this (m²) is part of a thing (a laptop's base, a box's
/// top), not a support or a wall the segment should stop at.
const MIN_SUPPORT_AREA_M2: f32 = 0.12;
const MIN_WALL_AREA_M2: f32 = 0.2;

impl SegmentIndex {
    /// Detects the planes of `scene` and marks their pixels: connected regions grown from
    /// each plane's inliers over pixels within the plane's thickness whose surface normal
    /// agrees, kept where they are large enough to be a support (a horizontal plane) or a
    /// wall (any other), measured in square metres.
    ///
    /// A frame of more than [`INDEX_PIXELS`] pixels (a 12 MP phone photo's point map)
    /// is indexed on every `s`-th pixel in each direction, with `s` the smallest stride
    /// that fits (planes, noise and surfaces are properties of the surfaces, not of the
    /// pixel count), and each pixel then takes the plane or segment of the nearest of
    /// its four surrounding samples in 3D — so a boundary at a depth step stays on the
    /// step, and elsewhere moves by at most half a stride.
    pub fn new(scene: &Scene) -> Self {
        let stride = index_stride(scene.width, scene.height);
        if stride == 1 {
            return Self::build(scene);
        }
        let coarse = Self::build(&crate::scene::resample::decimated(scene, stride));
        coarse.carried_to(scene, stride)
    }

    fn build(scene: &Scene) -> Self {
        let (w, h) = (scene.width, scene.height);
        let mut detection = planes::detect(&scene.points, &scene.valid, w, h);
        let noise = DepthNoise::measure(&scene.points, &scene.valid, w, h);
        // Windows of about 3 pixels at 640 wide, as many more as the image is wider.
        let radius = ((3 * w + 320) / 640).max(3);
        let normals = surfaces::normals(&scene.points, &scene.valid, w, h, radius);
        let fx = scene.intrinsics.fx.max(1e-3);
        // Per plane: how far its surface strays from the plane (a consumer sensor's depth
        // bends a flat table by millimetres, correlated over the image: more than the
        // pixel-to-pixel noise says).
        let mut spread = vec![0f32; detection.planes.len()];
        for k in detection.horizontal.clone() {
            spread[k] = refine_support(
                scene,
                &normals,
                &noise,
                detection.stride,
                &mut detection.planes[k],
            );
        }
        let alias = same_supports(&detection);
        // Per pixel: the plane it could lie on.
        let fit = PlaneFit {
            detection: &detection,
            alias: &alias,
            spread: &spread,
            noise: &noise,
            normals: &normals,
        };
        let candidate = plane_candidates(scene, &fit);
        let k_px = &scene.intrinsics;
        let pixel_area = |i: usize, normal: &Vec3| {
            let p = Vec3::from(scene.points[i]);
            let facing = (normal.dot(&p) / p.norm().max(1e-6)).abs().max(0.2);
            p.z * p.z / (k_px.fx * k_px.fy) / facing
        };
        let mut plane_of = vec![NO_PLANE; w * h];
        let mut seen = vec![false; w * h];
        let options = GrowOptions {
            colour_step: None,
            ..GrowOptions::default()
        };
        // Every connected region of each plane's pixels, large enough (a table's near
        // half too, where the plane's RANSAC samples do not reach).
        let mut by_plane: Vec<Vec<usize>> = vec![Vec::new(); detection.planes.len()];
        for (i, &c) in candidate.iter().enumerate() {
            if c != NO_PLANE {
                by_plane[c as usize].push(i);
            }
        }
        for (k, plane) in detection.planes.iter().enumerate() {
            let min_area = if detection.horizontal.contains(&k) {
                MIN_SUPPORT_AREA_M2
            } else {
                MIN_WALL_AREA_M2
            };
            for &s in &by_plane[k] {
                if seen[s] || candidate[s] != k as u8 {
                    continue;
                }
                let region = flood(scene, &candidate, &mut seen, s, &options);
                let area: f32 = region.iter().map(|&i| pixel_area(i, &plane.normal)).sum();
                if area >= min_area {
                    for i in region {
                        plane_of[i] = k as u8;
                    }
                }
            }
        }
        close_support_specks(scene, &detection, &noise, &spread, fx, &mut plane_of);
        let surface_noise = surface_noise(scene);
        // The things on no plane, as surface segments.
        let candidate: Vec<bool> = (0..w * h)
            .map(|i| scene.valid[i] && plane_of[i] == NO_PLANE)
            .collect();
        let frame = surfaces::Frame {
            points: &scene.points,
            valid: &scene.valid,
            width: w,
            height: h,
            focal: fx,
            noise,
            normals: &normals,
        };
        let segment_of = surfaces::segment(&frame, &candidate);
        let count = segment_of
            .iter()
            .filter(|&&l| l != surfaces::NONE)
            .map(|&l| l as usize + 1)
            .max()
            .unwrap_or(0);
        let mut segments = vec![Vec::new(); count];
        for (i, &l) in segment_of.iter().enumerate() {
            if l != surfaces::NONE {
                segments[l as usize].push(i as u32);
            }
        }
        Self {
            width: w,
            height: h,
            detection,
            plane_of,
            surface_noise,
            noise,
            segment_of,
            segments,
        }
    }

    /// This index (built on `resample::decimated(scene, stride)`) for every pixel of
    /// `scene`.
    fn carried_to(self, scene: &Scene, stride: usize) -> Self {
        let (w, h) = (scene.width, scene.height);
        let (cw, ch) = (self.width, self.height);
        let offset = stride / 2;
        // The samples around pixel coordinate `c` along an axis of `n` samples.
        let around = |c: usize, n: usize| {
            let lo = (c.saturating_sub(offset) / stride).min(n - 1);
            [lo, (lo + 1).min(n - 1)]
        };
        let source = |j: usize| {
            let (sx, sy) = (j % cw, j / cw);
            (sy * stride + offset) * w + sx * stride + offset
        };
        let coarse = &self;
        let mut labels = vec![(NO_PLANE, surfaces::NONE); w * h];
        crate::parallel::rows_in_parallel(&mut labels, w, |y, row| {
            let ys = around(y, ch);
            for (x, out) in row.iter_mut().enumerate() {
                let i = y * w + x;
                if !scene.valid[i] {
                    continue;
                }
                let p = Vec3::from(scene.points[i]);
                let xs = around(x, cw);
                let nearest = ys
                    .iter()
                    .flat_map(|&sy| xs.iter().map(move |&sx| sy * cw + sx))
                    .filter(|&j| scene.valid[source(j)])
                    .map(|j| (j, (Vec3::from(scene.points[source(j)]) - p).norm_squared()))
                    .min_by(|a, b| a.1.total_cmp(&b.1));
                if let Some((j, _)) = nearest {
                    *out = (coarse.plane_of[j], coarse.segment_of[j]);
                }
            }
        });
        let (plane_of, segment_of): (Vec<u8>, Vec<u32>) = labels.into_iter().unzip();
        let mut segments = vec![Vec::new(); self.segments.len()];
        for (i, &l) in segment_of.iter().enumerate() {
            if l != surfaces::NONE {
                segments[l as usize].push(i as u32);
            }
        }
        let mut detection = self.detection;
        for plane in &mut detection.planes {
            for j in &mut plane.samples {
                *j = source(*j as usize) as u32;
            }
        }
        detection.stride *= stride;
        Self {
            width: w,
            height: h,
            detection,
            plane_of,
            // The flood runs over every pixel: its bend tolerance is their own noise.
            surface_noise: surface_noise(scene),
            noise: self.noise,
            segment_of,
            segments,
        }
    }

    /// The surface segment pixel `i` lies in (pixels on no plane only).
    pub fn segment_at(&self, i: usize) -> Option<&[u32]> {
        let l = *self.segment_of.get(i)?;
        (l != surfaces::NONE).then(|| self.segments[l as usize].as_slice())
    }

    /// Every surface segment's pixels (sorted), in no particular order.
    pub fn segments(&self) -> &[Vec<u32>] {
        &self.segments
    }

    /// The bend tolerance `options` ask for: as given, or three times the point map's
    /// noise (at least 0.03 % of the depth).
    pub fn bend(&self, options: &GrowOptions) -> f32 {
        options
            .bend
            .unwrap_or_else(|| (3.0 * self.surface_noise).max(0.0003))
    }

    /// The plane pixel `i` lies on.
    pub fn plane_at(&self, i: usize) -> Option<usize> {
        let k = self.plane_of[i];
        (k != NO_PLANE).then_some(k as usize)
    }

    /// Whether plane `k` is a support level (parallel to up).
    pub fn is_support_plane(&self, k: usize) -> bool {
        self.detection.horizontal.contains(&k)
    }
}

/// The stride [`SegmentIndex::new`] samples a `w`×`h` frame at (1: every pixel).
fn index_stride(w: usize, h: usize) -> usize {
    let mut s = 1;
    while (w / s) * (h / s) > INDEX_PIXELS {
        s += 1;
    }
    s
}

/// What a pixel's plane is judged by: the detected planes (those not an alias of
/// another support), how far each plane's surface strays from it, the depth noise and
/// the surface normals.
struct PlaneFit<'a> {
    detection: &'a PlaneDetection,
    alias: &'a [usize],
    spread: &'a [f32],
    noise: &'a DepthNoise,
    normals: &'a surfaces::Normals,
}

/// Per pixel: the plane it could lie on ([`NO_PLANE`] for none).
fn plane_candidates(scene: &Scene, fit: &PlaneFit) -> Vec<u8> {
    let (w, h) = (scene.width, scene.height);
    let fx = scene.intrinsics.fx.max(1e-3);
    let mut candidate = vec![NO_PLANE; w * h];
    crate::parallel::rows_in_parallel(&mut candidate, w, |y, row| {
        for (x, out) in row.iter_mut().enumerate() {
            let i = y * w + x;
            if !scene.valid[i] {
                continue;
            }
            let p = Vec3::from(scene.points[i]);
            // On a plane within its own thickness, or within the depth noise at this
            // depth (three σ and a pixel footprint: consumer depth is noisier near
            // than a plane's average says, and quantised far).
            let sigma = fit.noise.sigma(p.z);
            let footprint = p.z.abs() / fx;
            let normal = fit.normals.normal[i]
                .or_else(|| planes::normal_at(&scene.points, &scene.valid, w, h, x, y, 2));
            // Of the planes it lies on, the one its surface faces like (a noisy
            // strip of table also lies within a steep plane fitted through it), then
            // the nearest.
            let facing = |pl: &planes::Plane| normal.map_or(1.0, |n| n.dot(&pl.normal).abs());
            let Some((k, d, near, _)) = fit
                .detection
                .planes
                .iter()
                .enumerate()
                .filter(|(k, _)| fit.alias[*k] == *k)
                .map(|(k, pl)| {
                    let dist = pl.distance(&p).abs();
                    let by_noise = dist / (3.0 * sigma.max(fit.spread[k]) + footprint);
                    let d = (dist / pl.thickness(p.z)).min(by_noise);
                    let near = dist < 1.5 * sigma + 0.5 * footprint;
                    (k, d, near, facing(pl))
                })
                .filter(|(_, d, _, _)| *d < 1.0)
                .max_by(|a, b| {
                    // Facing within 5° counts as alike; then the nearer.
                    let (fa, fb) = ((a.3 * 200.0).round(), (b.3 * 200.0).round());
                    fa.total_cmp(&fb).then(b.1.total_cmp(&a.1))
                })
            else {
                continue;
            };
            // Right on the plane, or near it with a surface normal that agrees.
            let agrees = d < 0.5
                || near
                || normal.is_some_and(|n| n.dot(&fit.detection.planes[k].normal).abs() > 0.8);
            if agrees {
                *out = k as u8;
            }
        }
    });
    candidate
}

/// Refits a support plane from the windowed normals: RANSAC scores its planes on sparse
/// pixel normals, which quantised consumer depth turns to noise, and on such a sensor's
/// table the plane it keeps fits the far half only. Here each hypothesis is one sampled
/// pixel of this level (normal within 10° of the plane's, within 5 × [`planes::tolerance`]
/// of it) with its windowed normal, scored by the samples within 3σ + 3 mm of it whose
/// normal agrees within 16°; the best is refitted by least squares on its inliers three
/// times. Returns the robust spread (m) of the last inliers about the plane (0 when the
/// plane was kept as it was).
fn refine_support(
    scene: &Scene,
    normals: &surfaces::Normals,
    noise: &DepthNoise,
    stride: usize,
    plane: &mut planes::Plane,
) -> f32 {
    let (w, h) = (scene.width, scene.height);
    let step = stride.max(1);
    let samples: Vec<(Vec3, Vec3)> = (0..h)
        .step_by(step)
        .flat_map(|y| (0..w).step_by(step).map(move |x| y * w + x))
        .filter(|&i| scene.valid[i])
        .filter_map(|i| Some((Vec3::from(scene.points[i]), normals.normal[i]?)))
        .collect();
    if samples.len() < 100 {
        return 0.0;
    }
    let inlier = |n: &Vec3, d: f32, (p, pn): &(Vec3, Vec3)| {
        (n.dot(p) - d).abs() < 3.0 * noise.sigma(p.z) + 0.003 && pn.dot(n).abs() > 0.96
    };
    let cos10 = 10f32.to_radians().cos();
    let level: Vec<usize> = (0..samples.len())
        .filter(|&k| {
            let (p, pn) = &samples[k];
            pn.dot(&plane.normal).abs() > cos10
                && plane.distance(p).abs() < 5.0 * planes::tolerance(p.z)
        })
        .collect();
    if level.len() < 50 {
        return 0.0;
    }
    // A fixed generator (splitmix64): the same frame gives the same support.
    let mut state = 0x0000_05EE_D0F7_AB1E_u64;
    let mut next = |n: usize| {
        state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) % n.max(1) as u64) as usize
    };
    let score_set: Vec<usize> = (0..2000.min(samples.len()))
        .map(|_| next(samples.len()))
        .collect();
    let score = |n: &Vec3, d: f32| {
        score_set
            .iter()
            .filter(|&&k| inlier(n, d, &samples[k]))
            .count()
    };
    let mut best = (
        score(&plane.normal, plane.offset),
        plane.normal,
        plane.offset,
    );
    for _ in 0..200 {
        let (p, n) = samples[level[next(level.len())]];
        if n.dot(&plane.normal).abs() < cos10 {
            continue;
        }
        let d = n.dot(&p);
        let s = score(&n, d);
        if s > best.0 {
            best = (s, n, d);
        }
    }
    let (_, mut n, mut d) = best;
    let mut spread = 0.0;
    for _ in 0..3 {
        let members: Vec<Vec3> = samples
            .iter()
            .filter(|s| inlier(&n, d, s))
            .map(|s| s.0)
            .collect();
        if members.len() < 100 {
            break;
        }
        let Some((m, o)) = planes::fit(members.iter().copied()) else {
            break;
        };
        let (m, o) = if m.dot(&n) < 0.0 { (-m, -o) } else { (m, o) };
        n = m;
        d = o;
        let mut dist: Vec<f32> = members.iter().map(|p| (n.dot(p) - d).abs()).collect();
        spread = 1.4826 * crate::math::quantile_in_place(&mut dist, 0.5);
    }
    // A support stays the level it was found as (never a jump to another one).
    let (n, d) = if n.dot(&plane.normal) < 0.0 {
        (-n, -d)
    } else {
        (n, d)
    };
    if n.dot(&plane.normal) < cos10 || spread == 0.0 {
        return 0.0;
    }
    plane.normal = n;
    plane.offset = d;
    spread
}

/// Closes the specks of a support: a small patch of pixels on no plane (at most 1 % of
/// the support's pixels), bordered only by the support (or by pixels without depth), all
/// within twice the membership distance of it — a consumer sensor's outliers, not a
/// thing standing on it (a thing rises above that).
fn close_support_specks(
    scene: &Scene,
    detection: &PlaneDetection,
    noise: &DepthNoise,
    spread: &[f32],
    fx: f32,
    plane_of: &mut [u8],
) {
    let (w, h) = (scene.width, scene.height);
    let n = w * h;
    let mut count = vec![0usize; detection.planes.len()];
    for &k in plane_of.iter() {
        if k != NO_PLANE {
            count[k as usize] += 1;
        }
    }
    let mut seen = vec![false; n];
    for start in 0..n {
        if seen[start] || !scene.valid[start] || plane_of[start] != NO_PLANE {
            continue;
        }
        seen[start] = true;
        let mut patch = vec![start];
        let mut border: Option<u8> = None;
        let mut enclosed = true;
        let mut k = 0;
        while k < patch.len() {
            let i = patch[k];
            k += 1;
            let nbrs = surfaces::neighbours4(i, w, h);
            if nbrs.iter().any(Option::is_none) {
                enclosed = false;
            }
            for j in nbrs.into_iter().flatten() {
                if !scene.valid[j] {
                    continue;
                }
                match plane_of[j] {
                    NO_PLANE => {
                        if !seen[j] {
                            seen[j] = true;
                            patch.push(j);
                        }
                    }
                    p if border.is_none_or(|b| b == p) => border = Some(p),
                    _ => enclosed = false,
                }
            }
        }
        let Some(b) = border else { continue };
        if !enclosed
            || !detection.horizontal.contains(&(b as usize))
            || 100 * patch.len() > count[b as usize]
        {
            continue;
        }
        let plane = &detection.planes[b as usize];
        let near = patch.iter().all(|&i| {
            let p = Vec3::from(scene.points[i]);
            let within = 3.0 * noise.sigma(p.z).max(spread[b as usize]) + p.z.abs() / fx;
            plane.distance(&p).abs() < 2.0 * within
        });
        if near {
            for &i in &patch {
                plane_of[i] = b;
            }
        }
    }
}

/// Support planes that one refit made the same (normals within 3°, within 1 cm of each
/// other): each maps to the first of them, so that one table found as two levels is one
/// plane again.
fn same_supports(detection: &PlaneDetection) -> Vec<usize> {
    let mut alias: Vec<usize> = (0..detection.planes.len()).collect();
    let cos3 = 3f32.to_radians().cos();
    for (a, &ka) in detection.horizontal.iter().enumerate() {
        if alias[ka] != ka {
            continue;
        }
        let pa = &detection.planes[ka];
        for &kb in &detection.horizontal[a + 1..] {
            let pb = &detection.planes[kb];
            // The gap between them at the point of `b` nearest the camera's centre.
            let gap = pa.distance(&(pb.normal * pb.offset)).abs();
            if pa.normal.dot(&pb.normal).abs() > cos3 && gap < 0.01 {
                alias[kb] = ka;
            }
        }
    }
    alias
}

/// The 4-neighbours of pixel `i` in a `w`×`h` grid.
#[inline]
fn neighbours(i: usize, w: usize, h: usize, mut visit: impl FnMut(usize)) {
    let (x, y) = (i % w, i / w);
    if x > 0 {
        visit(i - 1);
    }
    if x + 1 < w {
        visit(i + 1);
    }
    if y > 0 {
        visit(i - w);
    }
    if y + 1 < h {
        visit(i + w);
    }
}

/// The 4-connected region of pixels with `candidate[seed]`'s value around `seed`, joined
/// by depth continuity; marks them in `seen`.
fn flood(
    scene: &Scene,
    candidate: &[u8],
    seen: &mut [bool],
    seed: usize,
    options: &GrowOptions,
) -> Vec<usize> {
    let want = candidate[seed];
    let w = scene.width;
    let mut region = Vec::new();
    let mut stack = vec![seed];
    seen[seed] = true;
    while let Some(i) = stack.pop() {
        region.push(i);
        neighbours(i, w, scene.height, |j| {
            if !seen[j] && candidate[j] == want && joined(scene, options, i, j) {
                seen[j] = true;
                stack.push(j);
            }
        });
    }
    region
}

/// Whether neighbours `a` and `b` belong together.
fn joined(scene: &Scene, options: &GrowOptions, a: usize, b: usize) -> bool {
    if !scene.valid[b] {
        return false;
    }
    let (za, zb) = (scene.points[a][2], scene.points[b][2]);
    if (za - zb).abs() > options.depth_step * za.abs().max(zb.abs()) + 0.002 {
        return false;
    }
    if let Some(step) = options.colour_step {
        let rgb = scene.image.as_raw();
        let (ca, cb) = (&rgb[a * 3..a * 3 + 3], &rgb[b * 3..b * 3 + 3]);
        if ca.iter().zip(cb).any(|(x, y)| x.abs_diff(*y) > step) {
            return false;
        }
    }
    true
}

/// How a neighbour relates to the surface being grown.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Join {
    /// It continues the surface (or meets it at a crease): joined.
    Yes,
    /// A step off the surface: an occlusion or another thing.
    No,
    /// A crease onto an up-facing surface below: what the thing stands on, unless that
    /// surface turns out to be small (a laptop's base below its screen).
    Support,
}

/// Whether pixel `b` continues the surface of pixel `a` (normal `normal`): it lies on
/// `a`'s tangent plane within the bend tolerance (the depth where `b`'s ray meets that
/// plane against `b`'s depth), or the two meet at a crease (their normals more than 35°
/// apart: a box's edge, a laptop's hinge). A small step between parallel surfaces is an
/// occlusion — a bottle behind the shelf's lip it stands on — and stops the segment.
/// No normal (an edge, a hole) leaves the plain depth step to decide.
fn on_surface(
    scene: &Scene,
    index: &SegmentIndex,
    bend: f32,
    creases: bool,
    a: usize,
    normal: Option<Vec3>,
    b: usize,
) -> Join {
    let Some(n) = normal else {
        return Join::Yes;
    };
    let pa = Vec3::from(scene.points[a]);
    let pb = Vec3::from(scene.points[b]);
    if pb.z.abs() < 1e-6 {
        return Join::Yes;
    }
    let ray = pb / pb.z;
    let denom = n.dot(&ray);
    // A ray grazing the tangent plane (a silhouette) cannot predict a depth: only a
    // crease joins there.
    if denom.abs() >= 0.1 * ray.norm()
        && (pb.z - n.dot(&pa) / denom).abs() <= bend * pb.z.abs() + 0.0005
    {
        return Join::Yes;
    }
    if !creases {
        return Join::No;
    }
    // Faces meeting at a crease touch: the step is a few pixel footprints, not the gap
    // between a silhouette and what lies behind it.
    let footprint = pb.z.abs() / scene.intrinsics.fx.max(1e-3);
    if (pb - pa).norm() > 3.0 * footprint + 0.001 {
        return Join::No;
    }
    // The normals a few pixels back on either side, clear of the crease itself (normals
    // at the crease blend both faces).
    let (w, h) = (scene.width as i64, scene.height as i64);
    let (ax, ay) = ((a % scene.width) as i64, (a / scene.width) as i64);
    let (dx, dy) = ((b % scene.width) as i64 - ax, (b / scene.width) as i64 - ay);
    let normal_at = |x: i64, y: i64| {
        (x >= 0 && y >= 0 && x < w && y < h)
            .then(|| {
                planes::normal_at(
                    &scene.points,
                    &scene.valid,
                    scene.width,
                    scene.height,
                    x as usize,
                    y as usize,
                    1,
                )
            })
            .flatten()
    };
    let (Some(back), Some(ahead)) = (
        normal_at(ax - 3 * dx, ay - 3 * dy),
        normal_at(ax + 4 * dx, ay + 4 * dy),
    ) else {
        return Join::No;
    };
    if back.dot(&ahead).abs() >= CREASE_COS {
        return Join::No;
    }
    match index.detection.up {
        Some(up) if ahead.dot(&up).abs() > SUPPORT_COS && up.dot(&(pb - pa)) < 0.0 => Join::Support,
        _ => Join::Yes,
    }
}

/// An up-facing surface: normal within 25° of up.
const SUPPORT_COS: f32 = 0.9;

/// Normals further apart than this (35°) meet at a crease.
const CREASE_COS: f32 = 0.82;

/// Off-surface residual of a right neighbour, relative to depth: `None` where there is
/// no neighbour, no normal or the ray grazes.
fn residual(scene: &Scene, x: usize, y: usize) -> Option<f32> {
    let w = scene.width;
    if x + 1 >= w {
        return None;
    }
    let (a, b) = (y * w + x, y * w + x + 1);
    if !scene.valid[a] || !scene.valid[b] {
        return None;
    }
    let n = planes::normal_at(&scene.points, &scene.valid, w, scene.height, x, y, 2)?;
    let pa = Vec3::from(scene.points[a]);
    let pb = Vec3::from(scene.points[b]);
    let ray = pb / pb.z;
    let denom = n.dot(&ray);
    if denom.abs() < 0.1 * ray.norm() {
        return None;
    }
    Some(((pb.z - n.dot(&pa) / denom) / pb.z).abs())
}

/// The point map's relative noise: 1.4826 × the median tangent-plane residual over a
/// regular sample of about 20 000 pixels.
fn surface_noise(scene: &Scene) -> f32 {
    let n = scene.width * scene.height;
    let step = ((n as f64 / 20_000.0).sqrt() as usize).max(1);
    let mut r: Vec<f32> = (0..scene.height)
        .step_by(step)
        .flat_map(|y| (0..scene.width).step_by(step).map(move |x| (x, y)))
        .filter_map(|(x, y)| residual(scene, x, y))
        .collect();
    if r.is_empty() {
        return 0.0;
    }
    1.4826 * crate::math::quantile_in_place(&mut r, 0.5)
}

/// Grows a region from `seeds` (pixel indices). A seed on a plane grows over that
/// plane's pixels (clicking a table top selects the table top); any other seed grows
/// over pixels on no plane. Returns the region's pixel indices, sorted.
pub fn grow(
    scene: &Scene,
    index: &SegmentIndex,
    seeds: &[usize],
    options: &GrowOptions,
) -> Vec<u32> {
    grow_in(
        scene,
        index,
        seeds,
        options,
        &mut vec![false; scene.width * scene.height],
    )
}

/// [`grow`] with the caller's per-pixel scratch (all `false`, left all `false`): a caller
/// growing region after region (the proposals) pays for the pixels grown, not the image.
///
/// With the default options, a click on no plane is checked against its surface segment
/// ([`SegmentIndex::segment_at`]): the flood's stopping rules read one depth step and one
/// bend for the whole frame, and on a consumer sensor's noisy depth it runs on across the
/// concave creases where a thing meets what it stands on or leans against. A flood that
/// holds the seeds' segments and more than half as much again has leaked, and the
/// segments are the answer.
pub fn grow_in(
    scene: &Scene,
    index: &SegmentIndex,
    seeds: &[usize],
    options: &GrowOptions,
    inside: &mut [bool],
) -> Vec<u32> {
    let flood = grow_flood(scene, index, seeds, options, inside);
    let n = scene.width * scene.height;
    if *options != GrowOptions::default()
        || seeds.is_empty()
        || !seeds
            .iter()
            .all(|&s| s < n && scene.valid[s] && index.segment_at(s).is_some())
    {
        return flood;
    }
    let mut segment: Vec<u32> = seeds
        .iter()
        .filter_map(|&s| index.segment_at(s))
        .flatten()
        .copied()
        .collect();
    segment.sort_unstable();
    segment.dedup();
    let shared = segment
        .iter()
        .filter(|i| flood.binary_search(i).is_ok())
        .count();
    let leaked = 2 * flood.len() > 3 * segment.len() && 5 * shared >= 4 * segment.len();
    // The segment also holds a part the flood cannot reach, with no border between them
    // in the image: the same thing seen on the far side of an occluder.
    let around = 5 * shared >= 4 * flood.len() && apart_part(scene, &segment, &flood);
    if leaked || around { segment } else { flood }
}

/// Whether `segment` holds a connected part outside `flood`, at least a fifth of it,
/// that borders no pixel of `flood` (both sorted).
fn apart_part(scene: &Scene, segment: &[u32], flood: &[u32]) -> bool {
    let (w, h) = (scene.width, scene.height);
    let in_flood = |j: usize| flood.binary_search(&(j as u32)).is_ok();
    let in_rest = |j: usize| segment.binary_search(&(j as u32)).is_ok() && !in_flood(j);
    let mut seen = std::collections::HashSet::new();
    for &s in segment {
        let s = s as usize;
        if in_flood(s) || !seen.insert(s) {
            continue;
        }
        let (mut size, mut touches) = (0usize, false);
        let mut stack = vec![s];
        while let Some(i) = stack.pop() {
            size += 1;
            let nbrs = surfaces::neighbours4(i, w, h);
            for j in nbrs.into_iter().flatten() {
                if in_flood(j) {
                    touches = true;
                } else if in_rest(j) && seen.insert(j) {
                    stack.push(j);
                }
            }
        }
        if !touches && 5 * size >= segment.len() {
            return true;
        }
    }
    false
}

/// The region growing of [`grow_in`] alone.
fn grow_flood(
    scene: &Scene,
    index: &SegmentIndex,
    seeds: &[usize],
    options: &GrowOptions,
    inside: &mut [bool],
) -> Vec<u32> {
    let n = scene.width * scene.height;
    let mut region: Vec<u32> = Vec::new();
    for &seed in seeds {
        if seed >= n || !scene.valid[seed] || inside[seed] {
            continue;
        }
        let own_plane = index.plane_of[seed];
        let mut grower = Grower {
            scene,
            index,
            options,
            bend: index.bend(options),
            own_plane,
        };
        inside[seed] = true;
        let mut part = vec![seed];
        let mut deferred = Vec::new();
        grower.flood(&mut part, inside, &mut deferred, None);
        // Up-facing surfaces below the thing join it when they are its own (a laptop's
        // base below its screen: no larger than twice what the click grew, no wider than
        // it in the image), not when they are what it stands on (a shelf board, a tray).
        let cap = 2 * part.len();
        let width = |px: &[usize]| {
            let (lo, hi) = px.iter().fold((usize::MAX, 0), |(lo, hi), &i| {
                let x = i % scene.width;
                (lo.min(x), hi.max(x))
            });
            hi.saturating_sub(lo) + 1
        };
        let own_width = width(&part);
        let mut rejected: Vec<usize> = Vec::new();
        for _ in 0..4 {
            let mut merged = false;
            for j in std::mem::take(&mut deferred) {
                if inside[j] || rejected.binary_search(&j).is_ok() {
                    continue;
                }
                inside[j] = true;
                let mut extra = vec![j];
                let mut beyond = Vec::new();
                let fits = grower.flood(&mut extra, inside, &mut beyond, Some(cap))
                    && part.len() + extra.len() <= cap + part.len() / 2
                    && 2 * width(&extra) <= 3 * own_width + 4;
                if fits {
                    part.extend(&extra);
                    deferred.extend(beyond);
                    merged = true;
                } else {
                    // Not the thing's own: undo, and skip what it reached.
                    for &p in &extra {
                        inside[p] = false;
                    }
                    rejected.extend(extra);
                    rejected.sort_unstable();
                    rejected.dedup();
                }
            }
            if !merged {
                break;
            }
        }
        region.extend(part.iter().map(|&i| i as u32));
    }
    for &i in &region {
        inside[i as usize] = false;
    }
    region.sort_unstable();
    region.dedup();
    // A plane region (a table top clicked) keeps its holes: they are the things on it.
    if seeds
        .iter()
        .any(|&s| s < n && index.plane_of[s] != NO_PLANE)
    {
        return region;
    }
    fill_holes(scene, &region)
}

/// `region` with its enclosed holes filled where they lie at the region's own depths
/// (the sockets of a power strip, a sticker on a bottle), not where they look through
/// it (the background seen through a mug's handle).
fn fill_holes(scene: &Scene, region: &[u32]) -> Vec<u32> {
    if region.is_empty() {
        return Vec::new();
    }
    let w = scene.width;
    let (mut x0, mut y0, mut x1, mut y1) = (usize::MAX, usize::MAX, 0, 0);
    let (mut z0, mut z1) = (f32::INFINITY, f32::NEG_INFINITY);
    for &i in region {
        let i = i as usize;
        let (x, y) = (i % w, i / w);
        (x0, y0, x1, y1) = (x0.min(x), y0.min(y), x1.max(x), y1.max(y));
        let z = scene.points[i][2];
        (z0, z1) = (z0.min(z), z1.max(z));
    }
    let (bw, bh) = (x1 - x0 + 1, y1 - y0 + 1);
    // 0 = unknown, 1 = region, 2 = outside (reached from the box's border).
    let mut state = vec![0u8; bw * bh];
    for &i in region {
        let i = i as usize;
        state[(i / w - y0) * bw + (i % w - x0)] = 1;
    }
    let mut stack: Vec<usize> = (0..bw * bh)
        .filter(|&k| {
            let (x, y) = (k % bw, k / bw);
            state[k] == 0 && (x == 0 || y == 0 || x + 1 == bw || y + 1 == bh)
        })
        .collect();
    for &k in &stack {
        state[k] = 2;
    }
    while let Some(k) = stack.pop() {
        neighbours(k, bw, bh, |n| {
            if state[n] == 0 {
                state[n] = 2;
                stack.push(n);
            }
        });
    }
    let margin = 0.02 + 0.01 * z1.abs();
    let mut out: Vec<u32> = region.to_vec();
    for (k, &st) in state.iter().enumerate() {
        if st != 0 {
            continue;
        }
        let i = (k / bw + y0) * w + (k % bw + x0);
        let z = scene.points[i][2];
        if scene.valid[i] && z >= z0 - margin && z <= z1 + margin {
            out.push(i as u32);
        }
    }
    out.sort_unstable();
    out
}

/// One seed's flood fill.
struct Grower<'a> {
    scene: &'a Scene,
    index: &'a SegmentIndex,
    options: &'a GrowOptions,
    bend: f32,
    own_plane: u8,
}

impl Grower<'_> {
    /// Grows `part` (pixels already in `inside`): joined neighbours are added, support
    /// creases go to `deferred`. With a `cap`, gives up
    /// (returns `false`) once `part` holds more pixels.
    fn flood(
        &mut self,
        part: &mut Vec<usize>,
        inside: &mut [bool],
        deferred: &mut Vec<usize>,
        cap: Option<usize>,
    ) -> bool {
        let scene = self.scene;
        let (w, h) = (scene.width, scene.height);
        let mut stack: Vec<usize> = part.clone();
        while let Some(i) = stack.pop() {
            if cap.is_some_and(|c| part.len() > c) {
                return false;
            }
            let (x, y) = (i % w, i / w);
            let normal = planes::normal_at(&scene.points, &scene.valid, w, h, x, y, 2);
            neighbours(i, w, h, |j| {
                if inside[j]
                    || self.index.plane_of[j] != self.own_plane
                    || !joined(scene, self.options, i, j)
                {
                    return;
                }
                match on_surface(
                    scene,
                    self.index,
                    self.bend,
                    self.options.creases,
                    i,
                    normal,
                    j,
                ) {
                    Join::Yes => {
                        inside[j] = true;
                        part.push(j);
                        stack.push(j);
                    }
                    Join::Support => deferred.push(j),
                    Join::No => {}
                }
            });
        }
        true
    }
}

/// `region` without the part grown from `seed` within it (Ctrl+click).
pub fn subtract(
    scene: &Scene,
    index: &SegmentIndex,
    region: &[u32],
    seed: usize,
    options: &GrowOptions,
) -> Vec<u32> {
    let cut = grow(scene, index, &[seed], options);
    region
        .iter()
        .copied()
        .filter(|i| cut.binary_search(i).is_err())
        .collect()
}

/// Intersection over union of two sorted pixel lists.
pub fn iou(a: &[u32], b: &[u32]) -> f64 {
    let (mut i, mut j, mut both) = (0, 0, 0usize);
    while i < a.len() && j < b.len() {
        match a[i].cmp(&b[j]) {
            std::cmp::Ordering::Less => i += 1,
            std::cmp::Ordering::Greater => j += 1,
            std::cmp::Ordering::Equal => {
                both += 1;
                i += 1;
                j += 1;
            }
        }
    }
    let union = a.len() + b.len() - both;
    if union == 0 {
        1.0
    } else {
        both as f64 / union as f64
    }
}
