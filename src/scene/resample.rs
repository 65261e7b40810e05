//! The same frame at another image size: every `s`-th pixel ([`decimated`], what a
//! large point map's per-scene analyses run on) or each pixel repeated ([`upsampled`],
//! a frame at a phone camera's 12 MP, to check that what the product does depends on
//! the scene and not on its pixel count). Both keep the camera: the intrinsics project
//! the same points onto the new pixels.

use super::{Intrinsics, Scene};

/// Every `stride`-th pixel of `scene` in each direction (from `stride / 2`), as a scene
/// of its own with the intrinsics that project onto it.
pub fn decimated(scene: &Scene, stride: usize) -> Scene {
    let (w, h) = (scene.width / stride, scene.height / stride);
    let offset = stride / 2;
    let pick = |x: usize, y: usize| (y * stride + offset) * scene.width + x * stride + offset;
    let source = |j: usize| pick(j % w, j / w);
    let points: Vec<[f32; 3]> = (0..w * h).map(|j| scene.points[source(j)]).collect();
    let k = &scene.intrinsics;
    let (s, o) = (stride as f32, offset as f32);
    // Pixel centres at half-integers: the sample of pixel x' is the centre of pixel
    // s·x' + o, at s·x' + o + 0.5.
    let intrinsics = Intrinsics {
        fx: k.fx / s,
        fy: k.fy / s,
        cx: (k.cx - o - 0.5) / s + 0.5,
        cy: (k.cy - o - 0.5) / s + 0.5,
        width: w as u32,
        height: h as u32,
    };
    with_pixels(scene, (w, h), source, points, intrinsics)
}

/// `scene` at `factor` times its size per side, with the intrinsics of the larger image:
/// each new pixel takes the colour, validity and label of the pixel it falls in (nearest
/// pixel); its point lies on its own ray at the depth interpolated on the surface there
/// (the nearest pixel's across an edge), as a larger sensor would see it.
pub fn upsampled(scene: &Scene, factor: f32) -> Scene {
    let factor = factor.max(1.0);
    let w = ((scene.width as f32 * factor).round() as usize).max(1);
    let h = ((scene.height as f32 * factor).round() as usize).max(1);
    let source_x: Vec<usize> = (0..w)
        .map(|x| (((x as f32 + 0.5) / factor) as usize).min(scene.width - 1))
        .collect();
    let source_y: Vec<usize> = (0..h)
        .map(|y| (((y as f32 + 0.5) / factor) as usize).min(scene.height - 1))
        .collect();
    let source = |i: usize| source_y[i / w] * scene.width + source_x[i % w];
    let k = &scene.intrinsics;
    let (sx, sy) = (
        w as f32 / scene.width as f32,
        h as f32 / scene.height as f32,
    );
    let points: Vec<[f32; 3]> = (0..w * h)
        .map(|i| {
            let (x, y) = (i % w, i / w);
            let [px, py, pz] = scene.points[source(i)];
            // The new pixel's centre in source pixel coordinates, and its offset from the
            // centre of the source pixel it falls in.
            let (u, v) = ((x as f32 + 0.5) / sx - 0.5, (y as f32 + 0.5) / sy - 0.5);
            let (du, dv) = (u - source_x[x] as f32, v - source_y[y] as f32);
            let z = interpolated_depth(scene, u, v).unwrap_or(pz);
            // The source point's ray moved by that offset, at the new depth.
            [(px / pz + du / k.fx) * z, (py / pz + dv / k.fy) * z, z]
        })
        .collect();
    let intrinsics = Intrinsics {
        fx: k.fx * sx,
        fy: k.fy * sy,
        // Pixel centres at half-integers: a new pixel's centre x' + 0.5 is source
        // coordinate (x' + 0.5) / factor.
        cx: k.cx * sx,
        cy: k.cy * sy,
        width: w as u32,
        height: h as u32,
    };
    with_pixels(scene, (w, h), source, points, intrinsics)
}

/// A `w`×`h` scene whose pixel `j` has the colour, validity and label of `scene`'s
/// pixel `source(j)`, the point `points[j]` and the camera `intrinsics`; everything else
/// (labels, up, annotation, extra geometry) as `scene`'s.
fn with_pixels(
    scene: &Scene,
    (w, h): (usize, usize),
    source: impl Fn(usize) -> usize,
    points: Vec<[f32; 3]>,
    intrinsics: Intrinsics,
) -> Scene {
    let image = image::RgbImage::from_fn(w as u32, h as u32, |x, y| {
        let i = source(y as usize * w + x as usize);
        *scene
            .image
            .get_pixel((i % scene.width) as u32, (i / scene.width) as u32)
    });
    Scene {
        name: scene.name.clone(),
        dir: scene.dir.clone(),
        width: w,
        height: h,
        image,
        points,
        valid: (0..w * h).map(|j| scene.valid[source(j)]).collect(),
        intrinsics,
        label_map: (0..w * h).map(|j| scene.label_map[source(j)]).collect(),
        labels: scene.labels.clone(),
        up: scene.up,
        up_source: scene.up_source,
        extra_points: scene.extra_points.clone(),
        annotation_path: scene.annotation_path.clone(),
        annotation: scene.annotation.clone(),
        manifest: scene.manifest.clone(),
    }
}

/// The depth at source pixel coordinates (`u`, `v`), bilinear between the four pixels
/// around, where all four are valid and on one surface (within 2 % of each other's
/// depth); `None` elsewhere (an edge keeps its nearest pixel's depth, never one between
/// the two sides).
fn interpolated_depth(scene: &Scene, u: f32, v: f32) -> Option<f32> {
    let (u, v) = (u.max(0.0), v.max(0.0));
    let (x0, y0) = (u.floor() as usize, v.floor() as usize);
    let (x1, y1) = (
        (x0 + 1).min(scene.width - 1),
        (y0 + 1).min(scene.height - 1),
    );
    let (fx, fy) = (u - x0 as f32, v - y0 as f32);
    let z = |x: usize, y: usize| {
        let i = y * scene.width + x;
        scene.valid[i].then(|| scene.points[i][2])
    };
    let (a, b, c, d) = (z(x0, y0)?, z(x1, y0)?, z(x0, y1)?, z(x1, y1)?);
    let (lo, hi) = (a.min(b).min(c).min(d), a.max(b).max(c).max(d));
    if hi - lo > 0.02 * lo.abs() {
        return None;
    }
    Some((a * (1.0 - fx) + b * fx) * (1.0 - fy) + (c * (1.0 - fx) + d * fx) * fy)
}
