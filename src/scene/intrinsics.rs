//! Pinhole intrinsics in pixels, and their conversions from the tools' conventions.

use serde::{Deserialize, Serialize};

use crate::math::Vec3;

/// Pinhole camera intrinsics in pixels for an image of `width`×`height`.
///
/// Projection of a point `p` in the OpenCV camera frame: `u = fx·x/z + cx`,
/// `v = fy·y/z + cy` (pixel centres at half-integers, as OpenCV).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Intrinsics {
    pub fx: f32,
    pub fy: f32,
    pub cx: f32,
    pub cy: f32,
    pub width: u32,
    pub height: u32,
}

impl Intrinsics {
    /// From MoGe's `fov.json` (degrees): `fx = W / (2 tan(fov_x/2))`, `cx = W/2`.
    pub fn from_fov_deg(fov_x_deg: f32, fov_y_deg: f32, width: u32, height: u32) -> Self {
        let fx = width as f32 / (2.0 * (fov_x_deg.to_radians() * 0.5).tan());
        let fy = height as f32 / (2.0 * (fov_y_deg.to_radians() * 0.5).tan());
        Self {
            fx,
            fy,
            cx: width as f32 * 0.5,
            cy: height as f32 * 0.5,
            width,
            height,
        }
    }

    /// Projects a camera-frame point to continuous pixel coordinates; `None` behind the camera.
    #[inline]
    pub fn project(&self, p: &Vec3) -> Option<(f32, f32)> {
        if p.z <= 1e-6 {
            return None;
        }
        // One division for both coordinates (the world projects every voxel centre).
        let inv_z = 1.0 / p.z;
        Some((
            self.fx * p.x * inv_z + self.cx,
            self.fy * p.y * inv_z + self.cy,
        ))
    }

    /// The camera-frame ray direction (z = 1) through continuous pixel `(u, v)`.
    #[inline]
    pub fn ray(&self, u: f32, v: f32) -> Vec3 {
        Vec3::new((u - self.cx) / self.fx, (v - self.cy) / self.fy, 1.0)
    }

    /// The same camera for the image resized to `width`×`height` (no aspect kept).
    pub fn resized(&self, width: u32, height: u32) -> Self {
        let sx = width as f32 / self.width as f32;
        let sy = height as f32 / self.height as f32;
        Self {
            fx: self.fx * sx,
            fy: self.fy * sy,
            cx: self.cx * sx,
            cy: self.cy * sy,
            width,
            height,
        }
    }

    /// The same camera after cropping the window `(x0, y0, w, h)` out of the image.
    pub fn cropped(&self, x0: f32, y0: f32, width: u32, height: u32) -> Self {
        Self {
            cx: self.cx - x0,
            cy: self.cy - y0,
            width,
            height,
            ..*self
        }
    }

    /// Horizontal field of view in radians.
    pub fn fov_x(&self) -> f32 {
        2.0 * (self.width as f32 / (2.0 * self.fx)).atan()
    }

    /// Vertical field of view in radians.
    pub fn fov_y(&self) -> f32 {
        2.0 * (self.height as f32 / (2.0 * self.fy)).atan()
    }

    /// Whether all values are finite and positive where they must be.
    pub fn is_sane(&self) -> bool {
        self.fx.is_finite()
            && self.fy.is_finite()
            && self.cx.is_finite()
            && self.cy.is_finite()
            && self.fx > 0.0
            && self.fy > 0.0
            && self.width > 0
            && self.height > 0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fov_round_trip() {
        let k = Intrinsics::from_fov_deg(60.0, 45.0, 640, 480);
        assert!((k.fov_x().to_degrees() - 60.0).abs() < 1e-3);
        assert!((k.fov_y().to_degrees() - 45.0).abs() < 1e-3);
        assert_eq!(k.cx, 320.0);
    }

    #[test]
    fn project_ray_inverse() {
        let k = Intrinsics::from_fov_deg(60.0, 45.0, 640, 480);
        let p = k.ray(100.5, 30.25) * 2.0;
        let (u, v) = k.project(&p).expect("in front");
        assert!((u - 100.5).abs() < 1e-3 && (v - 30.25).abs() < 1e-3);
    }
}
