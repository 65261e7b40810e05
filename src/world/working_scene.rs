//! The scene at the resolution the world is built at: large point maps (a 12-megapixel
//! phone photo) reduced to blocks of `block`×`block` pixels, so that a goal click or a
//! hazard stroke costs the same at every image size.
//!
//! A world of 96³ voxels over a table holds about 1.5 cm per voxel; a 4032×3024 point
//! map puts some 40 pixels across one. The world needs a few points per voxel, not
//! thousands, but it must not lose what is thin: a 1-pixel cable, a screen seen edge-on.
//! So each block keeps **one pixel of the rarest label that holds it** (the label with
//! the fewest pixels in the whole image, counted with the unlabelled ones as one more
//! label: a cable, a phone or the moved object win over the desk they lie on), at that
//! label's median depth among the block's valid pixels (a flying pixel between two
//! surfaces is not the median of either). A label holds a block where it has half of
//! the block's valid pixels, or where it is thinner than a block there (no block beside
//! it is its by half): along the edge of a region, the block goes to the label with the
//! most of it. Had the rarest label won every block it touched, every region would grow
//! by half a block on each side, the moved object's body by a centimetre at 12
//! megapixels, and its plan would pass its obstacles farther out than the frame's own.
//!
//! The point-map filters then run on the blocks, not on the full image: their windows,
//! erosions and edge bands are in pixels, and a frame upsampled to 12 megapixels would
//! otherwise be filtered as a different frame (a mask eroded by 3 of its 40 pixels per
//! voxel keeps its bleed; an occlusion edge spread over 6 interpolated pixels outlasts a
//! 2-pixel band). On the blocks the same frame at any size is filtered alike, and the
//! filters cost what they cost on a frame of the working size.
//!
//! Block size: by pixel count ([`block_for_size`]: 1, the full image, up to 800×800 at
//! the default of [`WORKING_PIXELS`]), and never so large that a block spans more than
//! half a voxel at the scene's typical depth ([`block_for_voxels`]).

use crate::math::vec3;
use crate::parallel::rows_in_parallel;
use crate::scene::point_filter::GeometryFilter;
use crate::scene::{Annotation, Intrinsics, Scene};

use super::error::WorldError;
use super::scene_points::goal_surface_point;

/// How many pixels the world is built from, at most, when the image is larger
/// (`WorldConfig::working_pixels`' default).
pub const WORKING_PIXELS: usize = 160_000;

/// A working pixel with no full-resolution pixel behind it (never valid).
const NONE: u32 = u32::MAX;
/// A block of several labels, not yet given its pixel (see [`WorkingScene::of`]).
const MIXED: u32 = u32::MAX - 1;

/// The block size for a `width`×`height` image by pixel count alone: the largest whole
/// number whose blocks are at most `working_pixels` (1 = the full image, below 4 times
/// that: 800×800 at the default).
pub fn block_for_size(width: usize, height: usize, working_pixels: usize) -> usize {
    (((width * height) as f64 / working_pixels.max(1) as f64)
        .sqrt()
        .floor() as usize)
        .max(1)
}

/// The largest block size (at most `block`) whose blocks span at most half a voxel of
/// `cell_m` at the scene's typical depth (the 75th percentile of the valid depths): the
/// world's voxels keep seeing every surface that crosses them.
pub fn block_for_voxels(scene: &Scene, block: usize, cell_m: f32) -> usize {
    let step = (scene.points.len() / 4099).max(1);
    let mut depths: Vec<f32> = (0..scene.points.len())
        .step_by(step)
        .filter(|&i| scene.valid[i])
        .map(|i| scene.points[i][2].abs())
        .collect();
    if depths.is_empty() {
        return block;
    }
    let depth = crate::math::quantile_in_place(&mut depths, 0.75);
    let footprint = depth / scene.intrinsics.fx.min(scene.intrinsics.fy).max(1e-3);
    let fits = (0.5 * cell_m / footprint.max(1e-9)).floor() as usize;
    block.min(fits.max(1))
}

/// A scene reduced to blocks.
#[derive(Clone, Debug)]
pub struct WorkingScene {
    /// The blocks as a scene: one pixel per block (no colour image: the world needs none).
    pub scene: Scene,
    /// Which full-resolution pixels each working pixel stands for.
    pub blocks: PixelBlocks,
    /// For each working pixel, the full-resolution pixel it took ([`u32::MAX`]: none).
    pub source: Vec<u32>,
}

impl WorkingScene {
    /// `full` in blocks of `block` pixels (the point-map filters run on the result).
    pub fn of(full: &Scene, block: usize) -> Self {
        let block = block.max(1);
        let (w, h) = (full.width.div_ceil(block), full.height.div_ceil(block));
        let rarity = label_counts(&full.label_map);
        // One pass over the pixels settles the blocks of one label and finds each block's
        // majority label; a second visits only the blocks of several labels, which need
        // their neighbours' majorities (a block's edge, a small part of them).
        let mut first = vec![(NONE, NONE); w * h];
        rows_in_parallel(&mut first, w, |by, row| {
            let mut buffer = vec![(0u16, 0f32, 0u32); block * block];
            let mut counts = Vec::new();
            for (bx, out) in row.iter_mut().enumerate() {
                if block == 2
                    && let Some((label, pixel)) = uniform_pair_block(full, (bx, by))
                {
                    *out = (label as u32, pixel);
                    continue;
                }
                let (n, mixed) = block_pixels(full, block, (bx, by), &mut buffer);
                let valid = &mut buffer[..n];
                let Some(&(label, ..)) = valid.first() else {
                    continue;
                };
                if !mixed {
                    *out = (label as u32, median_pixel(valid).unwrap_or(NONE));
                    continue;
                }
                counts.clear();
                for k in valid.iter() {
                    add_count(&mut counts, k.0);
                }
                let half = counts.iter().find(|c| 2 * c.1 as usize >= valid.len());
                *out = (half.map_or(NONE, |c| c.0 as u32), MIXED);
            }
        });
        let majority: Vec<u32> = first.iter().map(|f| f.0).collect();
        let mut source: Vec<u32> = first.iter().map(|f| f.1).collect();
        rows_in_parallel(&mut source, w, |by, row| {
            let mut buffer = vec![(0u16, 0f32, 0u32); block * block];
            let mut counts = Vec::new();
            for (bx, out) in row.iter_mut().enumerate().filter(|(_, s)| **s == MIXED) {
                let (n, _) = block_pixels(full, block, (bx, by), &mut buffer);
                let valid = &mut buffer[..n];
                // A label is thin here where no block beside this one is its by half.
                let beside = [
                    (bx > 0).then(|| majority[by * w + bx - 1]),
                    (bx + 1 < w).then(|| majority[by * w + bx + 1]),
                    (by > 0).then(|| majority[(by - 1) * w + bx]),
                    (by + 1 < h).then(|| majority[(by + 1) * w + bx]),
                ];
                let thin = |l: u16| !beside.contains(&Some(l as u32));
                *out = pick(valid, &rarity, thin, &mut counts).unwrap_or(NONE);
            }
        });
        let at = |s: u32| (s != NONE).then_some(s as usize);
        let nan = [f32::NAN; 3];
        let scene = Scene {
            name: full.name.clone(),
            dir: full.dir.clone(),
            width: w,
            height: h,
            image: image::RgbImage::new(0, 0),
            valid: source.iter().map(|&s| s != NONE).collect(),
            label_map: source
                .iter()
                .map(|&s| at(s).map_or(0, |i| full.label_map[i]))
                .collect(),
            points: source
                .iter()
                .map(|&s| at(s).map_or(nan, |i| full.points[i]))
                .collect(),
            intrinsics: blocks_intrinsics(&full.intrinsics, block, w, h),
            labels: full.labels.clone(),
            up: full.up,
            up_source: full.up_source,
            extra_points: full.extra_points.clone(),
            annotation_path: full.annotation_path.clone(),
            annotation: full.annotation.clone(),
            manifest: full.manifest.clone(),
        };
        Self {
            scene,
            blocks: PixelBlocks {
                block,
                full_width: full.width,
                width: w,
            },
            source,
        }
    }

    /// `annotation` (of the full scene) for the blocks: a goal clicked on a pixel is the
    /// full-resolution surface point there, at the depth the filters gave its block
    /// (`geometry`, the blocks' filtering) where the block kept a point of the same
    /// surface (its label, within the filters' depth tolerance); else the pixel's own
    /// point, or a pixel outside the image or with no point near it is refused as the
    /// full scene would refuse it. A hazard stroke covers the blocks its pixels fall in.
    pub fn annotation(
        &self,
        full: &Scene,
        geometry: &GeometryFilter,
        annotation: &Annotation,
    ) -> Result<Annotation, WorldError> {
        let mut a = annotation.clone();
        // Hazard masks grow by at least one block where they grew at all.
        let grow = a.filters.hazard_grow_px as usize;
        a.filters.hazard_grow_px = grow.div_ceil(self.blocks.block) as u32;
        let tol = annotation.filters.depth_tol;
        for (i, g) in a.goals.iter_mut().enumerate() {
            let (None, Some([u, v])) = (g.point, g.pixel) else {
                continue;
            };
            let (u, v) = (u as usize, v as usize);
            let inside = u < full.width && v < full.height;
            let b = self
                .blocks
                .pixel(v.min(full.height - 1) * full.width + u.min(full.width - 1));
            let own = inside.then_some(v * full.width + u);
            let same_surface = own.filter(|&p| {
                let z = full.points[p][2];
                geometry.status[b].is_kept()
                    && full.valid[p]
                    && full.label_map[p] == self.scene.label_map[b]
                    && (geometry.points[b][2] - z).abs() <= tol * z.abs()
            });
            // The pixel's own point moved along its ray to the block's filtered depth.
            let point = match same_surface {
                Some(p) => vec3(full.points[p]) * (geometry.points[b][2] / full.points[p][2]),
                None => goal_surface_point(full, g, i)?,
            };
            g.pixel = Some([(b % self.scene.width) as u32, (b / self.scene.width) as u32]);
            g.point = Some([point.x, point.y, point.z]);
        }
        for stroke in &mut a.hazard_strokes {
            let mut blocks: Vec<u32> = stroke
                .pixels
                .iter()
                .filter(|&&p| (p as usize) < full.points.len())
                .map(|&p| self.blocks.pixel(p as usize) as u32)
                .collect();
            blocks.sort_unstable();
            blocks.dedup();
            stroke.pixels = blocks;
        }
        Ok(a)
    }
}

/// Pixels per label id.
fn label_counts(labels: &[u16]) -> Vec<u32> {
    let mut counts = vec![0u32; labels.iter().copied().max().unwrap_or(0) as usize + 1];
    for &l in labels {
        counts[l as usize] += 1;
    }
    counts
}

/// The valid pixels of block (`bx`, `by`) as (label, depth, pixel), into the start of
/// `out` (`block`² long); how many, and whether they hold more than one label.
fn block_pixels(
    full: &Scene,
    block: usize,
    (bx, by): (usize, usize),
    out: &mut [(u16, f32, u32)],
) -> (usize, bool) {
    // Without branches on the pixels: every pixel is written at `out[n]` and counted
    // only where valid (validity and labels have no pattern to predict at an edge).
    let (mut n, mut first, mut mixed) = (0, u32::MAX, false);
    let xs = bx * block..((bx + 1) * block).min(full.width);
    for y in by * block..((by + 1) * block).min(full.height) {
        let span = y * full.width + xs.start..y * full.width + xs.end;
        let (ok, labels, points) = (
            &full.valid[span.clone()],
            &full.label_map[span.clone()],
            &full.points[span.clone()],
        );
        for (x, ((&ok, &label), p)) in ok.iter().zip(labels).zip(points).enumerate() {
            out[n] = (label, p[2], (span.start + x) as u32);
            n += ok as usize;
            first = if ok & (first == u32::MAX) {
                label as u32
            } else {
                first
            };
            mixed |= ok & (first != label as u32);
        }
    }
    (n, mixed)
}

/// Block (`bx`, `by`) of 2×2 pixels (a 1280×720 image's) where it lies inside the image
/// with its four pixels valid and of one label, as most blocks do: that label and the
/// pixel at its median depth, read straight from the four (`None`: the general path).
fn uniform_pair_block(full: &Scene, (bx, by): (usize, usize)) -> Option<(u16, u32)> {
    let w = full.width;
    if 2 * bx + 1 >= w || 2 * by + 1 >= full.height {
        return None;
    }
    let i = 2 * (by * w + bx);
    let four = [i, i + 1, i + w, i + w + 1];
    let label = full.label_map[i];
    if !four
        .iter()
        .all(|&p| full.valid[p] & (full.label_map[p] == label))
    {
        return None;
    }
    let at = |k: usize| (label, full.points[four[k]][2], four[k] as u32);
    let pixels = [at(0), at(1), at(2), at(3)];
    if pixels.iter().any(|p| p.1.is_nan()) {
        return None;
    }
    Some((label, rank_two_of_four(pixels)))
}

/// The pixel of rank 2 of four (finite depths) by (depth, pixel), as [`median_pixel`]
/// ranks them: from two ordered pairs, without a sort.
#[inline]
fn rank_two_of_four(four: [(u16, f32, u32); 4]) -> u32 {
    let below =
        |a: &(u16, f32, u32), b: &(u16, f32, u32)| (a.1 < b.1) | ((a.1 == b.1) & (a.2 < b.2));
    let pair = |a: (u16, f32, u32), b: (u16, f32, u32)| if below(&b, &a) { (b, a) } else { (a, b) };
    let (lo0, hi0) = pair(four[0], four[1]);
    let (lo1, hi1) = pair(four[2], four[3]);
    // Sorted, the four are min(lo) ≤ {max(lo), min(hi)} ≤ max(hi): rank 2 is the
    // larger of the middle two.
    let second_low = if below(&lo0, &lo1) { lo1 } else { lo0 };
    let first_high = if below(&hi0, &hi1) { hi0 } else { hi1 };
    if below(&second_low, &first_high) {
        first_high.2
    } else {
        second_low.2
    }
}

/// One more pixel of `label` in a block's (label, pixels) list.
fn add_count(counts: &mut Vec<(u16, u32)>, label: u16) {
    match counts.iter_mut().find(|c| c.0 == label) {
        Some(c) => c.1 += 1,
        None => counts.push((label, 1)),
    }
}

/// The kept pixel a block keeps: of the rarest label that holds it (ties: the lower id;
/// a label holds it with half of its `kept` pixels, or where it is `thin`; where none
/// does, the label with the most of them), the one at that label's median depth in the
/// block. `counts` is scratch.
fn pick(
    kept: &mut [(u16, f32, u32)],
    rarity: &[u32],
    thin: impl Fn(u16) -> bool,
    counts: &mut Vec<(u16, u32)>,
) -> Option<u32> {
    let first = kept.first()?.0;
    // Most blocks hold one label: no rarity to compare.
    if kept.iter().all(|k| k.0 == first) {
        return median_pixel(kept);
    }
    counts.clear();
    for k in kept.iter() {
        add_count(counts, k.0);
    }
    let holds = |&&(l, c): &&(u16, u32)| 2 * c as usize >= kept.len() || thin(l);
    let label = match counts
        .iter()
        .filter(holds)
        .min_by_key(|c| (rarity[c.0 as usize], c.0))
    {
        Some(&(l, _)) => l,
        None => {
            counts
                .iter()
                .max_by_key(|c| (c.1, std::cmp::Reverse(rarity[c.0 as usize])))?
                .0
        }
    };
    let mut n = 0;
    for i in 0..kept.len() {
        if kept[i].0 == label {
            kept.swap(n, i);
            n += 1;
        }
    }
    median_pixel(&mut kept[..n])
}

/// The pixel of `same` (one label's) at its median depth (ties: the lower pixel).
fn median_pixel(same: &mut [(u16, f32, u32)]) -> Option<u32> {
    let n = same.len();
    if n == 0 {
        return None;
    }
    let mid = n / 2;
    if n == 4 && same.iter().all(|k| !k.1.is_nan()) {
        return Some(rank_two_of_four([same[0], same[1], same[2], same[3]]));
    }
    if n <= 9 {
        // Blocks of up to 3×3 pixels: the element of rank `mid` by (depth, pixel),
        // counted without branches (a sort's comparisons mispredict on noisy depths:
        // the reduction took longer than the world it feeds at 1280×720).
        for &(_, d, p) in same.iter() {
            let below = same
                .iter()
                .map(|&(_, e, q)| ((e < d) | ((e == d) & (q < p))) as usize)
                .sum::<usize>();
            if below == mid {
                return Some(p);
            }
        }
    }
    if n <= 16 {
        // Insertion sort by depth, then pixel (a block of 4×4 pixels: cheaper than a
        // selection's partitions; non-finite depths end here too).
        for i in 1..n {
            let mut j = i;
            while j > 0
                && same[j - 1]
                    .1
                    .total_cmp(&same[j].1)
                    .then(same[j - 1].2.cmp(&same[j].2))
                    .is_gt()
            {
                same.swap(j - 1, j);
                j -= 1;
            }
        }
    } else {
        same.select_nth_unstable_by(mid, |a, b| a.1.total_cmp(&b.1).then(a.2.cmp(&b.2)));
    }
    Some(same[mid].2)
}

/// The intrinsics of the block image: block (bx, by) covers full pixels
/// `[bx·block, (bx + 1)·block)`, so its centre is at `(bx + ½)·block − ½`.
fn blocks_intrinsics(k: &Intrinsics, block: usize, width: usize, height: usize) -> Intrinsics {
    let b = block as f32;
    Intrinsics {
        fx: k.fx / b,
        fy: k.fy / b,
        cx: (k.cx + 0.5) / b - 0.5,
        cy: (k.cy + 0.5) / b - 0.5,
        width: width as u32,
        height: height as u32,
    }
}

/// How the pixels of the image a world was built from map to the scene's own pixels:
/// blocks of `block`×`block` ([`super::working_scene`]; 1 when built from the scene
/// itself).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PixelBlocks {
    pub block: usize,
    /// Width of the scene's own image.
    pub full_width: usize,
    /// Width of the image the world was built from.
    pub width: usize,
}

impl PixelBlocks {
    /// Each pixel its own block.
    pub fn identity(width: usize) -> Self {
        Self {
            block: 1,
            full_width: width,
            width,
        }
    }

    /// The world pixel holding the scene's pixel `full_px`.
    pub fn pixel(&self, full_px: usize) -> usize {
        let (x, y) = (full_px % self.full_width, full_px / self.full_width);
        (y / self.block) * self.width + x / self.block
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::Vec3;

    /// The tests' deterministic numbers (Marsaglia's xorshift64).
    fn xorshift(state: &mut u64) -> u64 {
        *state ^= *state << 13;
        *state ^= *state >> 7;
        *state ^= *state << 17;
        *state
    }

    #[test]
    fn rank_two_of_four_is_the_third_by_depth_then_pixel() {
        // Depths from a small set, so that ties (broken by the pixel) are common.
        let mut state = 0x2545_F491_4F6C_DD1Du64;
        let mut next = || xorshift(&mut state);
        for _ in 0..5000 {
            let mut four = [(0u16, 0f32, 0u32); 4];
            for (k, p) in four.iter_mut().enumerate() {
                *p = (
                    1,
                    (next() % 4) as f32 * 0.5,
                    (next() % 8) as u32 * 4 + k as u32,
                );
            }
            let mut sorted = four;
            sorted.sort_by(|a, b| a.1.total_cmp(&b.1).then(a.2.cmp(&b.2)));
            assert_eq!(rank_two_of_four(four), sorted[2].2, "{four:?}");
            assert_eq!(median_pixel(&mut four.clone()), Some(sorted[2].2));
        }
    }

    #[test]
    fn a_block_keeps_its_rarest_label_at_its_median_depth() {
        // Label 1 everywhere but a 1-pixel line of label 2: every block on the line
        // keeps label 2.
        let rarity = vec![0, 100, 3];
        let mut kept = vec![
            (1, 1.0, 0),
            (2, 1.3, 1),
            (1, 0.9, 2),
            (2, 1.1, 3),
            (2, 1.2, 4),
        ];
        let mut counts = Vec::new();
        assert_eq!(pick(&mut kept, &rarity, |_| true, &mut counts), Some(4));
        assert_eq!(pick(&mut [], &rarity, |_| true, &mut counts), None);
    }

    #[test]
    fn along_a_region_edge_the_block_goes_to_the_label_with_most_of_it() {
        // Label 2 (rare) holds two of five pixels; it is a region's edge (a block beside
        // is label 2's by half), so label 1 keeps the block; a line of label 2 (no block
        // beside is its) keeps it.
        let rarity = vec![0, 100, 3];
        let block = || {
            vec![
                (1, 1.0, 0),
                (2, 1.3, 1),
                (1, 0.9, 2),
                (2, 1.1, 3),
                (1, 1.2, 4),
            ]
        };
        let mut counts = Vec::new();
        assert_eq!(
            pick(&mut block(), &rarity, |l| l != 2, &mut counts),
            Some(0)
        );
        assert_eq!(pick(&mut block(), &rarity, |_| true, &mut counts), Some(1));
        // Neither thin nor half: the label with the most pixels.
        assert_eq!(pick(&mut block(), &rarity, |_| false, &mut counts), Some(0));
    }

    #[test]
    fn a_region_keeps_its_size_in_blocks() {
        // A 37-pixel-wide square of a rare label on a background, in blocks of 8: it
        // covers 37 / 8 ≈ 4.6 blocks a side, so 4 or 5 of them, not the 6 it touches.
        let (w, h) = (96, 96);
        let label_map: Vec<u16> = (0..w * h)
            .map(|i| {
                let (x, y) = (i % w, i / w);
                if (29..66).contains(&x) && (29..66).contains(&y) {
                    2
                } else {
                    1
                }
            })
            .collect();
        let points = (0..w * h)
            .map(|i| [(i % w) as f32, (i / w) as f32, 1.0])
            .collect();
        let scene = test_scene((w, h), label_map, points, vec![true; w * h]);
        let working = WorkingScene::of(&scene, 8);
        let side = working.scene.label_map.iter().filter(|&&l| l == 2).count();
        assert!((16..=25).contains(&side), "{side} blocks of the square");
    }

    #[test]
    fn block_sizes_grow_with_the_image_and_shrink_with_the_voxels() {
        let at = |w, h| block_for_size(w, h, WORKING_PIXELS);
        assert_eq!(at(480, 320), 1);
        assert_eq!(at(640, 480), 1);
        assert_eq!(at(1280, 720), 2);
        assert_eq!(at(1920, 1080), 3);
        assert_eq!(at(4032, 3024), 8);
        assert_eq!(block_for_size(4032, 3024, usize::MAX), 1);
    }

    /// A `w`×`h` scene of these pixels (no colour image, the default annotation).
    fn test_scene(
        (w, h): (usize, usize),
        label_map: Vec<u16>,
        points: Vec<[f32; 3]>,
        valid: Vec<bool>,
    ) -> Scene {
        let intrinsics = Intrinsics {
            fx: 100.0,
            fy: 100.0,
            cx: w as f32 / 2.0,
            cy: h as f32 / 2.0,
            width: w as u32,
            height: h as u32,
        };
        Scene {
            name: "test".into(),
            dir: Default::default(),
            width: w,
            height: h,
            image: image::RgbImage::new(0, 0),
            points,
            valid,
            intrinsics,
            label_map,
            labels: Vec::new(),
            up: Vec3::new(0.0, -1.0, 0.0),
            up_source: crate::scene::UpSource::Given,
            extra_points: Vec::new(),
            annotation_path: Default::default(),
            annotation: Default::default(),
            manifest: crate::scene::Manifest::moge_default(),
        }
    }

    #[test]
    fn two_pixel_blocks_of_one_label_keep_what_the_general_path_keeps() {
        // Odd sides (edge blocks of one or two pixels), three labels in patches, some
        // invalid pixels, depths with ties: the 2×2 reading straight from the pixels
        // keeps the pixel the general path keeps, block by block.
        let (w, h) = (61, 47);
        let mut state = 0x9E37_79B9_7F4A_7C15u64;
        let mut next = || xorshift(&mut state);
        let label_map: Vec<u16> = (0..w * h)
            .map(|i| 1 + ((i % w) / 9 + (i / w) / 7) as u16 % 3)
            .collect();
        let points = (0..w * h)
            .map(|i| {
                [
                    (i % w) as f32,
                    (i / w) as f32,
                    1.0 + (next() % 5) as f32 * 0.01,
                ]
            })
            .collect();
        let valid = (0..w * h).map(|_| next() % 11 != 0).collect();
        let scene = test_scene((w, h), label_map, points, valid);
        let working = WorkingScene::of(&scene, 2);
        let mut buffer = vec![(0u16, 0f32, 0u32); 4];
        let (bw, bh) = (w.div_ceil(2), h.div_ceil(2));
        let mut uniform = 0;
        for by in 0..bh {
            for bx in 0..bw {
                let (n, mixed) = block_pixels(&scene, 2, (bx, by), &mut buffer);
                if n == 0 || mixed {
                    continue;
                }
                uniform += (n == 4) as usize;
                let expected = median_pixel(&mut buffer[..n]).unwrap_or(NONE);
                assert_eq!(working.source[by * bw + bx], expected, "block {bx}, {by}");
            }
        }
        assert!(uniform > 300, "{uniform} full blocks of one label");
    }
}
