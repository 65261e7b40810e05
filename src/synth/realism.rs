//! Realistic defects for synthetic point maps and masks, seeded: what MoGe-2, SAM and
//! RGB-D cameras really produce (formats.md, "what real maps look like"), so tests and
//! `bench` run on realistic inputs as well as clean renders.
//!
//! | defect | what it does (at level 1) |
//! |---|---|
//! | `flying` | MoGe-style smooth depth ramps across every occlusion edge (±1–2 px), labels kept |
//! | `outliers` | 0.05 % of the valid pixels at 0.5–1.5× their depth |
//! | `metric` | a smooth scale warp of ±1.5 % across the image and 0.5 % per-pixel depth noise |
//! | `masks` | the object's mask bleeds 1–3 px onto its surroundings, every other mask is eroded 1–2 px, small holes |
//! | `holes` | RGB-D zero-depth holes: 0.3 % of the pixels in small blobs, more at depth edges |
//! | `undersegment` | SAM under-segmentation: 30 % of the object's mask (one side of it) is left unlabelled |
//! | `shadow` | the object's mask takes in its cast shadow: a patch of the support beside it half the object's size |
//! | `gap` | the support has no points in a disc as wide as the object next to it, toward the goal (glass, a dark mat) |
//!
//! Level scales the amounts (0 = clean, 2 = twice as bad).

use crate::scene::point_filter::{dilate, erode};

use super::catalog::SplitMix64;

/// One class of defect.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Defect {
    Flying,
    Outliers,
    Metric,
    Masks,
    Holes,
    Undersegment,
    Shadow,
    Gap,
}

impl Defect {
    /// All classes, in the order they are applied.
    pub const ALL: [Defect; 8] = [
        Defect::Flying,
        Defect::Outliers,
        Defect::Metric,
        Defect::Masks,
        Defect::Holes,
        Defect::Undersegment,
        Defect::Shadow,
        Defect::Gap,
    ];

    /// The classes the point-map filters were built for (the first robustness set).
    pub const FILTERED: [Defect; 5] = [
        Defect::Flying,
        Defect::Outliers,
        Defect::Metric,
        Defect::Masks,
        Defect::Holes,
    ];

    /// The name used on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Defect::Flying => "flying",
            Defect::Outliers => "outliers",
            Defect::Metric => "metric",
            Defect::Masks => "masks",
            Defect::Holes => "holes",
            Defect::Undersegment => "undersegment",
            Defect::Shadow => "shadow",
            Defect::Gap => "gap",
        }
    }

    /// Parses a name.
    pub fn parse(s: &str) -> Option<Defect> {
        Self::ALL.into_iter().find(|d| d.name() == s.trim())
    }
}

/// Which defects to apply, how strongly, with which seed.
#[derive(Clone, Debug, PartialEq)]
pub struct Realism {
    pub level: f32,
    pub defects: Vec<Defect>,
    pub seed: u64,
}

impl Realism {
    /// Every defect at `level`.
    pub fn all(level: f32, seed: u64) -> Self {
        Self {
            level,
            defects: Defect::ALL.to_vec(),
            seed,
        }
    }

    /// One defect at `level`.
    pub fn only(defect: Defect, level: f32, seed: u64) -> Self {
        Self {
            level,
            defects: vec![defect],
            seed,
        }
    }

    /// Applies the defects to a render of `scene` (its moved object's mask bleeds, the
    /// gap opens toward its goal).
    pub fn apply_to(&self, rendered: &mut super::raycast::Rendered, scene: &super::SynthScene) {
        let k = scene.camera.intrinsics;
        let goal = k.project(&scene.camera.to_camera(&scene.goal_world));
        let mut map = Map {
            points: &mut rendered.points,
            labels: &mut rendered.labels,
            width: k.width as usize,
            height: k.height as usize,
        };
        apply(self, &mut map, scene.object, goal);
    }

    fn has(&self, d: Defect) -> bool {
        self.level > 0.0 && self.defects.contains(&d)
    }
}

/// A rendered point map (camera frame, +inf where nothing was hit) and its label map,
/// `width`×`height`, row-major.
pub struct Map<'a> {
    pub points: &'a mut [[f32; 3]],
    pub labels: &'a mut [u16],
    pub width: usize,
    pub height: usize,
}

/// Applies `realism` to `map`. `object` is the moved object's label (its mask bleeds;
/// the others erode), `goal` its goal's pixel (the support's gap opens toward it).
pub fn apply(realism: &Realism, map: &mut Map, object: u16, goal: Option<(f32, f32)>) {
    let mut rng = SplitMix64::new(realism.seed ^ 0x5EA1_15E0);
    let level = realism.level;
    // Support damage first: it reads the support under the object as rendered.
    if realism.has(Defect::Gap) {
        support_gap(map, object, goal, level);
    }
    if realism.has(Defect::Shadow) {
        shadow_patch(map, object, level, &mut rng);
    }
    if realism.has(Defect::Undersegment) {
        undersegment(map, object, level, &mut rng);
    }
    let (width, height) = (map.width, map.height);
    let (points, labels) = (&mut *map.points, &mut *map.labels);
    if realism.has(Defect::Masks) {
        damage_masks(labels, width, height, object, level, &mut rng);
    }
    if realism.has(Defect::Flying) {
        flying_pixels(points, width, height, (1.0 + level).round() as usize);
    }
    if realism.has(Defect::Metric) {
        metric_error(points, width, height, level, &mut rng);
    }
    if realism.has(Defect::Outliers) {
        let n = points.len();
        let count = ((n as f32) * 0.0005 * level).round() as usize;
        for _ in 0..count {
            let i = rng.index(n);
            if points[i][2].is_finite() {
                let k = rng.range(0.5, 1.5);
                points[i] = points[i].map(|c| c * k);
            }
        }
    }
    if realism.has(Defect::Holes) {
        zero_depth_holes(points, width, height, level, &mut rng);
    }
}

/// The object's pixels: their indices and centroid.
fn object_pixels(map: &Map, object: u16) -> (Vec<usize>, [f32; 2]) {
    let pixels: Vec<usize> = (0..map.labels.len())
        .filter(|&i| map.labels[i] == object)
        .collect();
    let n = pixels.len().max(1) as f32;
    let (sx, sy) = pixels.iter().fold((0f32, 0f32), |(x, y), &i| {
        (x + (i % map.width) as f32, y + (i / map.width) as f32)
    });
    (pixels, [sx / n, sy / n])
}

/// The label the object stands on: the commonest label just below its mask in the
/// image (0 when there is none).
fn support_label(map: &Map, object: u16) -> u16 {
    let mut counts = std::collections::HashMap::<u16, usize>::new();
    for y in 0..map.height.saturating_sub(3) {
        for x in 0..map.width {
            if map.labels[y * map.width + x] != object {
                continue;
            }
            for dy in 1..=3 {
                let l = map.labels[(y + dy) * map.width + x];
                if l != object && l != 0 {
                    *counts.entry(l).or_default() += 1;
                }
            }
        }
    }
    counts
        .into_iter()
        .max_by_key(|&(l, c)| (c, std::cmp::Reverse(l)))
        .map_or(0, |(l, _)| l)
}

/// The object's size in pixels: the square root of its area.
fn object_size_px(pixels: &[usize]) -> f32 {
    (pixels.len() as f32).sqrt().max(1.0)
}

/// A disc of the support with no points, as wide as the object, beside it toward the goal
/// (or the image centre): a glass top, a dark mat the sensor does not see. The labels
/// stay (segmentation still sees the surface).
fn support_gap(map: &mut Map, object: u16, goal: Option<(f32, f32)>, level: f32) {
    let (pixels, [cx, cy]) = object_pixels(map, object);
    let support = support_label(map, object);
    if pixels.is_empty() || support == 0 {
        return;
    }
    let size = object_size_px(&pixels);
    let (gx, gy) = goal.unwrap_or((map.width as f32 * 0.5, map.height as f32 * 0.5));
    let (dx, dy) = (gx - cx, gy - cy);
    let len = (dx * dx + dy * dy).sqrt().max(1e-3);
    let r = 0.5 * size * level.sqrt();
    let (ox, oy) = (cx + dx / len * (size + r), cy + dy / len * (size + r));
    disc_pixels(map.width, map.height, ox, oy, r, |i| {
        if map.labels[i] == support {
            map.points[i] = [f32::NAN; 3];
        }
    });
}

/// The object's mask takes in the patch of support its shadow falls on: a disc half
/// the object's size beside it, on a side drawn from the seed.
fn shadow_patch(map: &mut Map, object: u16, level: f32, rng: &mut SplitMix64) {
    let (pixels, [cx, cy]) = object_pixels(map, object);
    let support = support_label(map, object);
    if pixels.is_empty() || support == 0 {
        return;
    }
    let size = object_size_px(&pixels);
    let a = rng.range(0.0, std::f32::consts::TAU);
    let r = 0.35 * size * level.sqrt();
    let (ox, oy) = (cx + a.cos() * 0.6 * size, cy + a.sin() * 0.6 * size);
    disc_pixels(map.width, map.height, ox, oy, r, |i| {
        if map.labels[i] == support {
            map.labels[i] = object;
        }
    });
}

/// SAM under-segmentation: the part of the object's mask beyond a line through it (30 %
/// of its pixels at level 1, on a side drawn from the seed) is left unlabelled.
fn undersegment(map: &mut Map, object: u16, level: f32, rng: &mut SplitMix64) {
    let (pixels, _) = object_pixels(map, object);
    if pixels.len() < 10 {
        return;
    }
    let a = rng.range(0.0, std::f32::consts::TAU);
    let (ux, uy) = (a.cos(), a.sin());
    let mut along: Vec<(f32, usize)> = pixels
        .iter()
        .map(|&i| {
            let (x, y) = ((i % map.width) as f32, (i / map.width) as f32);
            (x * ux + y * uy, i)
        })
        .collect();
    along.sort_by(|a, b| b.0.total_cmp(&a.0));
    let cut = ((0.3 * level).min(0.6) * pixels.len() as f32) as usize;
    for &(_, i) in &along[..cut] {
        map.labels[i] = 0;
    }
}

/// Calls `f` with every pixel of the disc at (`cx`, `cy`), radius `r`, inside the image.
fn disc_pixels(width: usize, height: usize, cx: f32, cy: f32, r: f32, mut f: impl FnMut(usize)) {
    let (y0, y1) = (
        (cy - r).floor().max(0.0),
        (cy + r).ceil().min(height as f32 - 1.0),
    );
    let (x0, x1) = (
        (cx - r).floor().max(0.0),
        (cx + r).ceil().min(width as f32 - 1.0),
    );
    if y0 > y1 || x0 > x1 {
        return;
    }
    for y in y0 as usize..=y1 as usize {
        for x in x0 as usize..=x1 as usize {
            let (dx, dy) = (x as f32 + 0.5 - cx, y as f32 + 0.5 - cy);
            if dx * dx + dy * dy <= r * r {
                f(y * width + x);
            }
        }
    }
}

fn is_valid(p: &[f32; 3]) -> bool {
    p.iter().all(|c| c.is_finite()) && p[2] > 0.0
}

/// Replaces depths within `r` px of every depth discontinuity (> 5 % between
/// neighbours) by the inverse of the window's mean disparity: the smooth ramp a network
/// draws across an edge. Each point moves along its own ray.
fn flying_pixels(points: &mut [[f32; 3]], width: usize, height: usize, r: usize) {
    let n = width * height;
    let z: Vec<f32> = points
        .iter()
        .map(|p| if is_valid(p) { p[2] } else { 0.0 })
        .collect();
    let mut edge = vec![false; n];
    for y in 0..height {
        for x in 0..width {
            let i = y * width + x;
            if z[i] <= 0.0 {
                continue;
            }
            for (dx, dy) in [(1usize, 0usize), (0, 1)] {
                let (xx, yy) = (x + dx, y + dy);
                if xx >= width || yy >= height {
                    continue;
                }
                let j = yy * width + xx;
                if z[j] > 0.0 && (z[i] / z[j]).max(z[j] / z[i]) > 1.05 {
                    edge[i] = true;
                    edge[j] = true;
                }
            }
        }
    }
    let zone = dilate(&edge, width, height, r.saturating_sub(1));
    let ri = r as i64;
    for y in 0..height {
        for x in 0..width {
            let i = y * width + x;
            if !zone[i] || z[i] <= 0.0 {
                continue;
            }
            let (mut s, mut c) = (0f32, 0f32);
            for yy in (y as i64 - ri).max(0)..=(y as i64 + ri).min(height as i64 - 1) {
                for xx in (x as i64 - ri).max(0)..=(x as i64 + ri).min(width as i64 - 1) {
                    let zj = z[yy as usize * width + xx as usize];
                    if zj > 0.0 {
                        s += 1.0 / zj;
                        c += 1.0;
                    }
                }
            }
            let k = (c / s) / z[i];
            points[i] = points[i].map(|v| v * k);
        }
    }
}

/// A smooth scale warp (two low-frequency waves, ±1.5 % at level 1) times per-pixel
/// Gaussian depth noise (σ = 0.5 % at level 1); points move along their rays.
fn metric_error(
    points: &mut [[f32; 3]],
    width: usize,
    height: usize,
    level: f32,
    rng: &mut SplitMix64,
) {
    let tau = std::f32::consts::TAU;
    let (p1, p2) = (rng.range(0.0, tau), rng.range(0.0, tau));
    let (f1, f2) = (rng.range(0.5, 1.2), rng.range(0.5, 1.2));
    let amp = 0.015 * level;
    let sigma = 0.005 * level;
    for y in 0..height {
        for x in 0..width {
            let i = y * width + x;
            if !is_valid(&points[i]) {
                continue;
            }
            let (u, v) = (x as f32 / width as f32, y as f32 / height as f32);
            let warp = 1.0 + amp * 0.5 * ((tau * f1 * u + p1).sin() + (tau * f2 * v + p2).cos());
            let k = warp * (1.0 + sigma * gaussian(rng));
            points[i] = points[i].map(|c| c * k);
        }
    }
}

/// Standard normal sample (Box–Muller).
pub(super) fn gaussian(rng: &mut SplitMix64) -> f32 {
    let u1 = rng.range(1e-7, 1.0);
    let u2 = rng.range(0.0, 1.0);
    (-2.0 * u1.ln()).sqrt() * (std::f32::consts::TAU * u2).cos()
}

/// SAM-like mask errors: the object's mask bleeds 1–3 px onto whatever surrounds it,
/// every other label is eroded by 1–2 px (the rim becomes unlabelled), and a few
/// one-pixel holes open in every mask.
fn damage_masks(
    labels: &mut [u16],
    width: usize,
    height: usize,
    object: u16,
    level: f32,
    rng: &mut SplitMix64,
) {
    let n = width * height;
    let bleed = ((1.0 + rng.range(0.0, 2.99)) * level)
        .round()
        .clamp(0.0, 6.0) as usize;
    let obj: Vec<bool> = labels.iter().map(|&l| l == object).collect();
    let grown = dilate(&obj, width, height, bleed);
    let erode_px = ((1.0 + rng.range(0.0, 1.99)) * level)
        .round()
        .clamp(0.0, 4.0) as usize;
    let mut ids: Vec<u16> = labels.iter().copied().filter(|&l| l != 0).collect();
    ids.sort_unstable();
    ids.dedup();
    let original = labels.to_vec();
    for &id in &ids {
        if id == object {
            continue;
        }
        let m: Vec<bool> = original.iter().map(|&l| l == id).collect();
        let e = erode(&m, width, height, erode_px);
        for i in 0..n {
            if m[i] && !e[i] {
                labels[i] = 0;
            }
        }
    }
    for i in 0..n {
        if grown[i] {
            labels[i] = object;
        }
    }
    let holes = ((n as f32) * 0.0005 * level).round() as usize;
    for _ in 0..holes {
        let i = rng.index(n);
        if labels[i] != 0 {
            labels[i] = 0;
        }
    }
}

/// Zero-depth holes of RGB-D sensors: small blobs (radius 0–1 px) over 0.3 % of the
/// image at level 1, half of them on depth edges where sensors fail most.
fn zero_depth_holes(
    points: &mut [[f32; 3]],
    width: usize,
    height: usize,
    level: f32,
    rng: &mut SplitMix64,
) {
    let n = width * height;
    let blobs = ((n as f32) * 0.003 * level / 5.0).round() as usize;
    let edges: Vec<usize> = (0..n)
        .filter(|&i| {
            let (x, y) = (i % width, i / width);
            x + 1 < width
                && is_valid(&points[i])
                && is_valid(&points[i + 1])
                && (points[i][2] / points[i + 1][2]).max(points[i + 1][2] / points[i][2]) > 1.05
                && y < height
        })
        .collect();
    for b in 0..blobs {
        let c = if b % 2 == 0 && !edges.is_empty() {
            edges[rng.index(edges.len())]
        } else {
            rng.index(n)
        };
        let r = rng.index(2) as i64;
        let (cx, cy) = ((c % width) as i64, (c / width) as i64);
        for y in (cy - r).max(0)..=(cy + r).min(height as i64 - 1) {
            for x in (cx - r).max(0)..=(cx + r).min(width as i64 - 1) {
                points[y as usize * width + x as usize] = [f32::NAN; 3];
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defects_are_seeded_and_change_the_map() {
        let (w, h) = (40, 30);
        let base: Vec<[f32; 3]> = (0..w * h)
            .map(|i| {
                let z = if (10..20).contains(&(i % w)) {
                    1.0
                } else {
                    2.0
                };
                [0.0, 0.0, z]
            })
            .collect();
        let labels: Vec<u16> = (0..w * h)
            .map(|i| if (10..20).contains(&(i % w)) { 2 } else { 1 })
            .collect();
        let run = |seed| {
            let (mut p, mut l) = (base.clone(), labels.clone());
            let mut map = Map {
                points: &mut p,
                labels: &mut l,
                width: w,
                height: h,
            };
            apply(&Realism::all(1.0, seed), &mut map, 2, None);
            (p, l)
        };
        let (a, la) = run(3);
        let (b, lb) = run(3);
        assert_eq!(la, lb);
        assert!(
            a.iter()
                .zip(&b)
                .all(|(x, y)| x.iter().zip(y).all(|(u, v)| u.to_bits() == v.to_bits()))
        );
        // Flying pixels between 1 m and 2 m next to the box.
        assert!(a.iter().any(|p| p[2] > 1.1 && p[2] < 1.8));
        // The object's mask bled.
        assert!(
            la.iter().filter(|&&l| l == 2).count() > labels.iter().filter(|&&l| l == 2).count()
        );
    }
}
