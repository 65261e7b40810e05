//! Label proposals for a frame that arrives without labels: the supports (each
//! horizontal level's regions: "floor", "support 2", …) and the things
//! standing on them ("object 1", …), so a person names segments instead of drawing them.

use super::segment::SegmentIndex;
use crate::math::Vec3;
use crate::scene::Scene;
use crate::scene::planes;

/// What a proposal is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ProposalKind {
    /// A connected region of a horizontal plane.
    Support,
    /// A thing standing on a support.
    Object,
}

/// A proposed label: a name to accept, change or reject, and its pixels.
#[derive(Clone, Debug, PartialEq)]
pub struct Proposal {
    pub name: String,
    pub kind: ProposalKind,
    /// Pixel indices, sorted.
    pub pixels: Vec<u32>,
}

impl Proposal {
    /// The role the proposal's label is given: a support is one whatever it is called
    /// ("support 2" is no word the role rules know); an object's role is left to the rules,
    /// which read the name the person gives it.
    pub fn role(&self) -> Option<crate::scene::Role> {
        match self.kind {
            ProposalKind::Support => Some(crate::scene::Role::SupportSurface),
            ProposalKind::Object => None,
        }
    }
}

/// What proposing adds to `scene`'s labels: the [`supports`] and the [`objects`], less
/// those already labelled (half or more of their pixels in a label: a segment accepted
/// by hand is not proposed again), each under a name no label has yet ("object 3" when
/// "object 1" and "object 2" are taken, "floor 2" beside an existing "floor").
pub fn new_labels(scene: &Scene, index: &SegmentIndex) -> Vec<Proposal> {
    let mut all = supports(scene, index);
    all.extend(objects(scene, index));
    all.retain(|p| {
        let labelled = p
            .pixels
            .iter()
            .filter(|&&i| scene.label_map[i as usize] != 0)
            .count();
        2 * labelled < p.pixels.len()
    });
    let mut taken: Vec<String> = scene.labels.iter().map(|l| l.name.to_lowercase()).collect();
    let mut objects = 0;
    for p in &mut all {
        let stem = match p.kind {
            ProposalKind::Object => "object".to_string(),
            ProposalKind::Support => p.name.clone(),
        };
        let mut n = match p.kind {
            ProposalKind::Object => {
                objects += 1;
                objects
            }
            ProposalKind::Support => 1,
        };
        let name_for = |n: usize| match (p.kind, n) {
            (ProposalKind::Support, 1) => stem.clone(),
            _ => format!("{stem} {n}"),
        };
        while taken.contains(&name_for(n).to_lowercase()) {
            n += 1;
        }
        p.name = name_for(n);
        if p.kind == ProposalKind::Object {
            objects = n;
        }
        taken.push(p.name.to_lowercase());
    }
    all
}

/// The smallest region worth proposing: 0.05 % of the valid pixels, at least 120.
fn min_pixels(scene: &Scene) -> usize {
    (scene.valid.iter().filter(|v| **v).count() / 2000).max(120)
}

/// The supports: each support level's pixels (the horizontal planes' regions; planes at
/// one height are one level), largest plane first.
/// The lowest level is named "floor" when it lies more than 0.9 m below the camera (a
/// table top seen from standing height is closer), the others "support N".
pub fn supports(scene: &Scene, index: &SegmentIndex) -> Vec<Proposal> {
    let Some(up) = index.detection.up else {
        return Vec::new();
    };
    let min = min_pixels(scene);
    let n = scene.width * scene.height;
    let mut taken = vec![false; n];
    // (height of the plane along up, pixels)
    let mut regions: Vec<(f32, Vec<u32>)> = Vec::new();
    // One proposal per level: every pixel on the plane (a table cut in two by the things
    // standing on it, its near half and its far half, is one support); planes at one
    // height (one level fitted twice) are one level.
    for &k in &index.detection.horizontal {
        let level: Vec<u32> = (0..n)
            .filter(|&i| !taken[i] && index.plane_at(i) == Some(k))
            .map(|i| i as u32)
            .collect();
        if level.len() < min {
            continue;
        }
        for &i in &level {
            taken[i as usize] = true;
        }
        let mean = |px: &[u32]| {
            px.iter()
                .map(|&i| up.dot(&Vec3::from(scene.points[i as usize])))
                .sum::<f32>()
                / px.len() as f32
        };
        let height = mean(&level);
        let z = level
            .iter()
            .map(|&i| scene.points[i as usize][2].abs())
            .sum::<f32>()
            / level.len() as f32;
        let same = 0.02 + 3.0 * index.noise.sigma(z);
        match regions.iter_mut().find(|(h, _)| (h - height).abs() < same) {
            Some((h, px)) => {
                let total = (px.len() + level.len()) as f32;
                *h = (*h * px.len() as f32 + height * level.len() as f32) / total;
                px.extend(level);
                px.sort_unstable();
            }
            None => regions.push((height, level)),
        }
    }
    let lowest = regions
        .iter()
        .enumerate()
        .min_by(|a, b| a.1.0.total_cmp(&b.1.0))
        .map(|(k, r)| (k, r.0));
    let mut out = Vec::new();
    let mut number = 1;
    for (k, (height, pixels)) in regions.into_iter().enumerate() {
        let is_floor = lowest.is_some_and(|(l, _)| l == k) && height < -0.9;
        let name = if is_floor {
            "floor".to_string()
        } else {
            number += 1;
            format!("support {number}")
        };
        out.push(Proposal {
            name,
            kind: ProposalKind::Support,
            pixels,
        });
    }
    out
}

/// The things standing on a support: the surface segments of the pixels on no plane
/// ([`SegmentIndex::segments`]), touching a support plane in the image with their lowest
/// point within 4 cm of it and rising above it by more than the depth noise (a bump of
/// the table is no thing), neither tiny nor a quarter of the frame.
pub fn objects(scene: &Scene, index: &SegmentIndex) -> Vec<Proposal> {
    let min = min_pixels(scene);
    let valid = scene.valid.iter().filter(|v| **v).count();
    let max = valid / 4;
    let w = scene.width;
    let mut found: Vec<Vec<u32>> = index
        .segments()
        .iter()
        .filter(|r| r.len() >= min && r.len() <= max)
        .filter(|r| {
            stands_on_support(scene, index, r, w).is_some_and(|k| rises_above(scene, index, r, k))
        })
        .cloned()
        .collect();
    // Left to right, as a person reads the frame.
    found.sort_by_key(|r| {
        r.iter().map(|&i| (i as usize % w) as u64).sum::<u64>() / r.len().max(1) as u64
    });
    found
        .into_iter()
        .enumerate()
        .map(|(k, pixels)| Proposal {
            name: format!("object {}", k + 1),
            kind: ProposalKind::Object,
            pixels,
        })
        .collect()
}

/// Whether a region's top (its 98th percentile of height above support plane `k`) rises
/// above the plane by more than 1 cm and six times the depth noise there.
fn rises_above(scene: &Scene, index: &SegmentIndex, region: &[u32], k: usize) -> bool {
    let plane = &index.detection.planes[k];
    let mut heights: Vec<f32> = region
        .iter()
        .map(|&i| plane.distance(&Vec3::from(scene.points[i as usize])))
        .collect();
    if heights.is_empty() {
        return false;
    }
    let mean_z = region
        .iter()
        .map(|&i| scene.points[i as usize][2].abs())
        .sum::<f32>()
        / region.len() as f32;
    let top = crate::math::quantile_in_place(&mut heights, 0.98);
    top > 0.01f32.max(6.0 * index.noise.sigma(mean_z))
}

/// The support plane a region touches in the image where it is within 4 cm of that
/// plane (it rests on it rather than hanging in front of it), if any.
fn stands_on_support(
    scene: &Scene,
    index: &SegmentIndex,
    region: &[u32],
    w: usize,
) -> Option<usize> {
    let h = scene.height;
    let mut contacts = 0;
    for &i in region {
        let i = i as usize;
        let (x, y) = (i % w, i / w);
        let p = Vec3::from(scene.points[i]);
        // Below and beside (the contact line of a thing on a support).
        for (dx, dy) in [(0i64, 1i64), (0, 2), (-1, 1), (1, 1), (-1, 0), (1, 0)] {
            let (nx, ny) = (x as i64 + dx, y as i64 + dy);
            if nx < 0 || ny < 0 || nx >= w as i64 || ny >= h as i64 {
                continue;
            }
            let j = ny as usize * w + nx as usize;
            let Some(k) = index.plane_at(j) else { continue };
            if !index.is_support_plane(k) {
                continue;
            }
            let plane = &index.detection.planes[k];
            let d = plane.distance(&p);
            // The normal points towards the camera's up: a thing on the plane is above.
            if d > -planes::tolerance(p.z) && d < 0.04 + planes::tolerance(p.z) {
                contacts += 1;
                if contacts >= 3 {
                    return Some(k);
                }
                break;
            }
        }
    }
    None
}
