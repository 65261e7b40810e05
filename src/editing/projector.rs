//! From the scene frame to the viewport: a [`ScreenProjector`] maps scene-frame points to
//! viewport pixels through a view-projection matrix (built by the app from its camera, in
//! the scene frame).

use crate::math::{Mat4, Vec3};

/// Projects scene-frame points to viewport pixels (origin top-left, y down).
#[derive(Clone, Copy, Debug)]
pub struct ScreenProjector {
    /// clip = view_proj · [p, 1] (OpenGL/wgpu style clip space, x right, y up).
    pub view_proj: Mat4,
    /// Viewport size in pixels.
    pub width: f32,
    pub height: f32,
}

impl ScreenProjector {
    /// Pixel coordinates and NDC depth of `p`, or `None` when behind the camera or clipped.
    #[inline]
    pub fn project(&self, p: &Vec3) -> Option<(f32, f32, f32)> {
        let c = self.view_proj * nalgebra::Vector4::new(p.x, p.y, p.z, 1.0);
        if c.w <= 1e-6 {
            return None;
        }
        let (x, y) = (c.x / c.w, c.y / c.w);
        if !(-1.0..=1.0).contains(&x) || !(-1.0..=1.0).contains(&y) {
            return None;
        }
        Some((
            (x + 1.0) * 0.5 * self.width,
            (1.0 - y) * 0.5 * self.height,
            c.w,
        ))
    }
}

/// A camera at the origin looking down +z (scene frame), 90° fov, 200×200 pixels.
#[cfg(test)]
pub fn test_projector() -> ScreenProjector {
    // x_ndc = x/z, y_ndc = -y/z (scene y is down), w = z.
    let m = Mat4::new(
        1.0, 0.0, 0.0, 0.0, //
        0.0, -1.0, 0.0, 0.0, //
        0.0, 0.0, 0.0, 0.1, //
        0.0, 0.0, 1.0, 0.0,
    );
    ScreenProjector {
        view_proj: m,
        width: 200.0,
        height: 200.0,
    }
}
