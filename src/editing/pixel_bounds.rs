//! Bounds of a point map's pixel blocks in the scene frame. The points a screen rectangle
//! can show come from the blocks whose projected bounds meet it, so picking under the
//! cursor and painting a stroke cost the blocks plus the pixels near them, not the whole
//! map: at 12 megapixels, 47 k blocks instead of 12 M projections per cursor move.

use super::projector::ScreenProjector;
use crate::math::Vec3;

/// Pixels a block a side.
const BLOCK: usize = 16;

/// Scene-frame boxes of the valid points of each `BLOCK`×`BLOCK` block of pixels.
#[derive(Clone, Debug)]
pub struct PixelBounds {
    width: usize,
    height: usize,
    cols: usize,
    /// Per block: (min, max) corners; empty blocks have min > max.
    boxes: Vec<(Vec3, Vec3)>,
}

impl PixelBounds {
    /// The bounds of a `width`×`height` point map.
    pub fn new(points: &[[f32; 3]], valid: &[bool], width: usize, height: usize) -> Self {
        let (cols, rows) = (width.div_ceil(BLOCK), height.div_ceil(BLOCK));
        let empty = (Vec3::repeat(f32::INFINITY), Vec3::repeat(f32::NEG_INFINITY));
        let mut boxes = vec![empty; cols * rows];
        for y in 0..height {
            let row = &mut boxes[(y / BLOCK) * cols..(y / BLOCK + 1) * cols];
            for x in 0..width {
                let i = y * width + x;
                if !valid[i] {
                    continue;
                }
                let p = Vec3::from(points[i]);
                let b = &mut row[x / BLOCK];
                b.0 = b.0.inf(&p);
                b.1 = b.1.sup(&p);
            }
        }
        Self {
            width,
            height,
            cols,
            boxes,
        }
    }

    /// Whether these are the bounds of a `width`×`height` map.
    pub fn fits(&self, width: usize, height: usize) -> bool {
        (self.width, self.height) == (width, height)
    }

    /// The pixels (increasing) of every block whose points may project into the viewport
    /// rectangle `[x0, y0, x1, y1]` under `projector`: a superset of the pixels that do.
    pub fn candidates(&self, projector: &ScreenProjector, [x0, y0, x1, y1]: [f32; 4]) -> Vec<u32> {
        let mut out = Vec::new();
        for (b, (lo, hi)) in self.boxes.iter().enumerate() {
            if lo.x > hi.x || !may_project_into(projector, lo, hi, [x0, y0, x1, y1]) {
                continue;
            }
            let (bx, by) = (b % self.cols, b / self.cols);
            for y in by * BLOCK..((by + 1) * BLOCK).min(self.height) {
                let row = y * self.width;
                let xs = bx * BLOCK..((bx + 1) * BLOCK).min(self.width);
                out.extend(xs.map(|x| (row + x) as u32));
            }
        }
        out.sort_unstable();
        out
    }
}

/// Whether a point of the box `[lo, hi]` may project into the viewport rectangle: the
/// box's corners all in front of the camera, their projections' bounding rectangle (which
/// holds the box's whole projection) meets it; any corner behind the camera, maybe.
fn may_project_into(pr: &ScreenProjector, lo: &Vec3, hi: &Vec3, rect: [f32; 4]) -> bool {
    let (mut min, mut max) = (
        (f32::INFINITY, f32::INFINITY),
        (f32::NEG_INFINITY, f32::NEG_INFINITY),
    );
    for k in 0..8 {
        let c = Vec3::new(
            if k & 1 == 0 { lo.x } else { hi.x },
            if k & 2 == 0 { lo.y } else { hi.y },
            if k & 4 == 0 { lo.z } else { hi.z },
        );
        let clip = pr.view_proj * nalgebra::Vector4::new(c.x, c.y, c.z, 1.0);
        if clip.w <= 1e-6 {
            return true;
        }
        let x = (clip.x / clip.w + 1.0) * 0.5 * pr.width;
        let y = (1.0 - clip.y / clip.w) * 0.5 * pr.height;
        min = (min.0.min(x), min.1.min(y));
        max = (max.0.max(x), max.1.max(y));
    }
    max.0 >= rect[0] && min.0 <= rect[2] && max.1 >= rect[1] && min.1 <= rect[3]
}
