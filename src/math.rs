//! The scalar, point and vector types, chosen once for the whole core.
//!
//! Everything geometric is `f32` in metres. Points are in the *scene frame* (the
//! first image's OpenCV camera frame: x right, y down, z forward) unless a name
//! says otherwise (`*_in_grid` for the gravity-aligned voxel-grid frame).

/// A 3D vector or point, metres.
pub type Vec3 = nalgebra::Vector3<f32>;
/// A 3×3 matrix (rotations between frames).
pub type Mat3 = nalgebra::Matrix3<f32>;
/// A 4×4 homogeneous transform.
pub type Mat4 = nalgebra::Matrix4<f32>;

/// Converts a `[f32; 3]` into a [`Vec3`].
#[inline]
pub fn vec3(p: [f32; 3]) -> Vec3 {
    Vec3::new(p[0], p[1], p[2])
}

/// Whether all three coordinates are finite.
#[inline]
pub fn is_finite3(p: &[f32; 3]) -> bool {
    p[0].is_finite() && p[1].is_finite() && p[2].is_finite()
}

/// The median of `v` (the upper middle for an even count), reordering `v`; NaN when empty.
pub fn median_in_place(v: &mut [f32]) -> f32 {
    if v.is_empty() {
        return f32::NAN;
    }
    let mid = v.len() / 2;
    let (_, m, _) = v.select_nth_unstable_by(mid, f32::total_cmp);
    *m
}
