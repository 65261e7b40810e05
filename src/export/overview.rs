//! A side-by-side overview of several plans: the first frame with every plan's refined
//! path projected in its own colour, goal markers, and a numbered colour legend (the
//! numbers are drawn with a tiny built-in 3×5 digit font, so no font file is needed; the
//! names behind the numbers go to a Markdown table beside the image).

use crate::math::vec3;
use crate::plan::Plan;
use crate::scene::Scene;

/// Colours of plans shown side by side, here and in the editor's pinned plans: distinct
/// from each other, from the editor's orange current path and from wood and table tones;
/// they repeat after a dozen.
pub const PALETTE: [[u8; 3]; 12] = [
    [230, 77, 230],
    [77, 230, 230],
    [230, 230, 77],
    [128, 153, 255],
    [255, 128, 77],
    [102, 255, 128],
    [255, 77, 102],
    [204, 204, 204],
    [180, 120, 255],
    [0, 200, 120],
    [255, 200, 220],
    [40, 120, 255],
];

/// Colour `i` of [`PALETTE`] (repeating) as 0–1 sRGB floats.
pub fn palette_color(i: usize) -> [f32; 3] {
    PALETTE[i % PALETTE.len()].map(|c| c as f32 / 255.0)
}

const DIGITS: [[u8; 5]; 10] = [
    [0b111, 0b101, 0b101, 0b101, 0b111],
    [0b010, 0b110, 0b010, 0b010, 0b111],
    [0b111, 0b001, 0b111, 0b100, 0b111],
    [0b111, 0b001, 0b111, 0b001, 0b111],
    [0b101, 0b101, 0b111, 0b001, 0b001],
    [0b111, 0b100, 0b111, 0b001, 0b111],
    [0b111, 0b100, 0b111, 0b101, 0b111],
    [0b111, 0b001, 0b010, 0b010, 0b010],
    [0b111, 0b101, 0b111, 0b101, 0b111],
    [0b111, 0b101, 0b111, 0b001, 0b111],
];

/// The part of segment `a`–`b` inside the box `[lo, hi]` (Liang–Barsky), if any.
fn clip_segment(
    a: (f32, f32),
    b: (f32, f32),
    lo: (f32, f32),
    hi: (f32, f32),
) -> Option<((f32, f32), (f32, f32))> {
    if ![a.0, a.1, b.0, b.1].iter().all(|v| v.is_finite()) {
        return None;
    }
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let (mut t0, mut t1) = (0f32, 1f32);
    for (p, q) in [
        (-dx, a.0 - lo.0),
        (dx, hi.0 - a.0),
        (-dy, a.1 - lo.1),
        (dy, hi.1 - a.1),
    ] {
        if p == 0.0 {
            if q < 0.0 {
                return None;
            }
        } else {
            let r = q / p;
            if p < 0.0 {
                t0 = t0.max(r);
            } else {
                t1 = t1.min(r);
            }
        }
    }
    (t0 <= t1).then_some((
        (a.0 + t0 * dx, a.1 + t0 * dy),
        (a.0 + t1 * dx, a.1 + t1 * dy),
    ))
}

fn disc(img: &mut image::RgbImage, x: f32, y: f32, r: f32, c: [u8; 3]) {
    let (w, h) = (img.width() as i32, img.height() as i32);
    let ri = r.ceil() as i32;
    for dy in -ri..=ri {
        for dx in -ri..=ri {
            if (dx * dx + dy * dy) as f32 <= r * r {
                let (px, py) = (x as i32 + dx, y as i32 + dy);
                if px >= 0 && py >= 0 && px < w && py < h {
                    img.put_pixel(px as u32, py as u32, image::Rgb(c));
                }
            }
        }
    }
}

fn number(img: &mut image::RgbImage, mut x: u32, y: u32, n: usize, scale: u32, c: [u8; 3]) {
    for ch in n.to_string().bytes() {
        let glyph = DIGITS[(ch - b'0') as usize];
        for (row, bits) in glyph.iter().enumerate() {
            for col in 0..3 {
                if bits & (0b100 >> col) != 0 {
                    for sy in 0..scale {
                        for sx in 0..scale {
                            let (px, py) = (x + col * scale + sx, y + row as u32 * scale + sy);
                            if px < img.width() && py < img.height() {
                                img.put_pixel(px, py, image::Rgb(c));
                            }
                        }
                    }
                }
            }
        }
        x += 4 * scale;
    }
}

/// Draws `plans` over the scene's first frame (upscaled ×`scale`), case `i` in `PALETTE[i]`.
pub fn render_overview(scene: &Scene, plans: &[&Plan], scale: u32) -> image::RgbImage {
    let scale = scale.max(1);
    let (w, h) = (scene.width as u32 * scale, scene.height as u32 * scale);
    let mut img =
        image::imageops::resize(&scene.image, w, h, image::imageops::FilterType::Triangle);
    // Dim the photo so the paths stand out.
    for p in img.pixels_mut() {
        for c in p.0.iter_mut() {
            *c = (*c as u32 * 3 / 5) as u8;
        }
    }
    let k = scene.intrinsics.resized(w, h);
    for (i, plan) in plans.iter().enumerate() {
        let c = PALETTE[i % PALETTE.len()];
        let pts: Vec<(f32, f32)> = plan
            .curve
            .iter()
            .filter_map(|p| k.project(&vec3(*p)))
            .collect();
        let margin = 2.0 * scale as f32;
        let (lo, hi) = (
            (-margin, -margin),
            (w as f32 + margin, img.height() as f32 + margin),
        );
        for seg in pts.windows(2) {
            // Only the visible part: a point projected far away (near the camera plane)
            // would otherwise be stepped to pixel by pixel.
            let Some((a, b)) = clip_segment(seg[0], seg[1], lo, hi) else {
                continue;
            };
            let n = ((b.0 - a.0).hypot(b.1 - a.1).ceil() as usize).max(1);
            for s in 0..=n {
                let t = s as f32 / n as f32;
                disc(
                    &mut img,
                    a.0 + (b.0 - a.0) * t,
                    a.1 + (b.1 - a.1) * t,
                    1.5 * scale as f32,
                    c,
                );
            }
        }
        if let Some((x, y)) = k.project(&vec3(plan.goal_surface)) {
            disc(&mut img, x, y, 4.0 * scale as f32, [255, 255, 255]);
            disc(&mut img, x, y, 3.0 * scale as f32, c);
        }
    }
    // Legend: a swatch and the case number per plan, top-left.
    let s = 2 * scale;
    for i in 0..plans.len() {
        let y = 6 + i as u32 * 8 * s;
        for dy in 0..6 * s {
            for dx in 0..(18 * s).min(w) {
                if 4 + dx < w && y + dy < h {
                    img.put_pixel(4 + dx, y + dy, image::Rgb([0, 0, 0]));
                }
            }
        }
        for dy in 1..5 * s {
            for dx in 1..5 * s {
                if 4 + dx < w && y + dy < h {
                    img.put_pixel(4 + dx, y + dy, image::Rgb(PALETTE[i % PALETTE.len()]));
                }
            }
        }
        number(&mut img, 4 + 6 * s, y + s / 2, i, s, [255, 255, 255]);
    }
    img
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn far_segments_are_clipped_to_the_image() {
        let (lo, hi) = ((0.0, 0.0), (100.0, 50.0));
        let c = clip_segment((-1e19, 25.0), (1e19, 25.0), lo, hi).expect("crosses");
        assert!(c.0.0.abs() < 1e3 && (c.1.0 - 100.0).abs() < 1e3, "{c:?}");
        assert!(clip_segment((-10.0, -10.0), (-5.0, 200.0), lo, hi).is_none());
        assert!(clip_segment((f32::NAN, 0.0), (1.0, 1.0), lo, hi).is_none());
        assert_eq!(
            clip_segment((10.0, 10.0), (20.0, 20.0), lo, hi),
            Some(((10.0, 10.0), (20.0, 20.0)))
        );
    }
}
