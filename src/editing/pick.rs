//! Screen-space picking: which scene point is under the cursor. Picking takes the
//! front-most point within a pixel radius of the cursor, as a [`ScreenProjector`] sees it.
//! And where a person clicks on a region of the image: [`innermost_pixel`].

use super::pixel_bounds::PixelBounds;
use super::projector::ScreenProjector;
use crate::math::Vec3;

/// The valid pixel of the labels `of` picks that lies farthest from their outline (by
/// repeated 4-neighbour erosion): where a person clicks in the middle of a thing, or on
/// the most open part of a table. `None` when no valid pixel has such a label.
pub fn innermost_pixel(scene: &crate::scene::Scene, of: impl Fn(u16) -> bool) -> Option<[u32; 2]> {
    let (w, h) = (scene.width, scene.height);
    let mut inside: Vec<bool> = (0..w * h)
        .map(|i| scene.valid[i] && of(scene.label_map[i]))
        .collect();
    loop {
        let kept: Vec<usize> = (0..w * h).filter(|&i| inside[i]).collect();
        let &middle = kept.get(kept.len() / 2)?;
        let before = inside.clone();
        for &i in &kept {
            let (x, y) = (i % w, i / w);
            let edge = x == 0 || y == 0 || x + 1 == w || y + 1 == h;
            if edge || !before[i - 1] || !before[i + 1] || !before[i - w] || !before[i + w] {
                inside[i] = false;
            }
        }
        if !inside.iter().any(|&v| v) {
            return Some([(middle % w) as u32, (middle / w) as u32]);
        }
    }
}

/// The index of the front-most valid point within `radius_px` of `cursor`.
///
/// Front-most is by view distance (clip w); among points within a few millimetres of the
/// front-most, the one nearest the cursor wins.
pub fn pick_point(
    projector: &ScreenProjector,
    points: &[[f32; 3]],
    valid: &[bool],
    cursor: (f32, f32),
    radius_px: f32,
) -> Option<usize> {
    front_most(projector, points, valid, 0..points.len(), cursor, radius_px)
}

/// [`pick_point`] over the pixels of the blocks `bounds` finds near the cursor only (the
/// same answer at a cost that does not grow with the map).
pub fn pick_point_in(
    projector: &ScreenProjector,
    points: &[[f32; 3]],
    valid: &[bool],
    bounds: &PixelBounds,
    cursor: (f32, f32),
    radius_px: f32,
) -> Option<usize> {
    let (x, y, r) = (cursor.0, cursor.1, radius_px);
    let near = bounds.candidates(projector, [x - r, y - r, x + r, y + r]);
    front_most(
        projector,
        points,
        valid,
        near.into_iter().map(|i| i as usize),
        cursor,
        radius_px,
    )
}

/// The front-most of the valid points `indices` (increasing) within `radius_px` of
/// `cursor`.
fn front_most(
    projector: &ScreenProjector,
    points: &[[f32; 3]],
    valid: &[bool],
    indices: impl Iterator<Item = usize>,
    cursor: (f32, f32),
    radius_px: f32,
) -> Option<usize> {
    let r2 = radius_px * radius_px;
    let mut best: Option<(f32, f32, usize)> = None;
    for i in indices {
        if !valid[i] {
            continue;
        }
        let p = points[i];
        let Some((x, y, w)) = projector.project(&Vec3::new(p[0], p[1], p[2])) else {
            continue;
        };
        let d2 = (x - cursor.0).powi(2) + (y - cursor.1).powi(2);
        if d2 > r2 {
            continue;
        }
        let better = match best {
            None => true,
            Some((bw, bd, _)) => w < bw - 0.005 || (w < bw + 0.005 && d2 < bd),
        };
        if better {
            best = Some((w, d2, i));
        }
    }
    best.map(|(_, _, i)| i)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::editing::projector::test_projector;

    #[test]
    fn picks_front_most_under_cursor() {
        let pr = test_projector();
        let pts = [
            [0.0, 0.0, 2.0],
            [0.0, 0.0, 1.0],
            [0.5, 0.0, 1.0],
            [0.0, 0.0, -1.0],
        ];
        let valid = [true; 4];
        assert_eq!(pick_point(&pr, &pts, &valid, (100.0, 100.0), 3.0), Some(1));
        // (0.5, 0, 1) projects to x = 150.
        assert_eq!(pick_point(&pr, &pts, &valid, (150.0, 100.0), 3.0), Some(2));
        assert_eq!(pick_point(&pr, &pts, &valid, (10.0, 10.0), 3.0), None);
        let only_far = [true, false, false, false];
        assert_eq!(
            pick_point(&pr, &pts, &only_far, (100.0, 100.0), 3.0),
            Some(0)
        );
    }
}
