//! Conversions between the core's nalgebra types in the scene frame (OpenCV: x right,
//! y down, z forward) and Bevy's glam types in Bevy's world (x right, y up, z back):
//! `bevy = (x, −y, −z)`, a 180° rotation about x. The only file that knows both.

use bevy::math::{Mat4, Vec3};

use crate::math::{Mat4 as NMat4, Vec3 as NVec3};

/// Scene-frame point → Bevy world.
#[inline]
pub fn to_bevy(p: &NVec3) -> Vec3 {
    Vec3::new(p.x, -p.y, -p.z)
}

/// `[f32; 3]` scene point → Bevy world.
#[inline]
pub fn arr_to_bevy(p: [f32; 3]) -> Vec3 {
    Vec3::new(p[0], -p[1], -p[2])
}

/// Bevy world → scene frame.
#[inline]
pub fn to_scene(p: Vec3) -> NVec3 {
    NVec3::new(p.x, -p.y, -p.z)
}

/// A scene-frame rotation (row-major rows) as a Bevy rotation: F·R·F with F = diag(1, −1,
/// −1), the frame change both ways.
pub fn rotation_to_bevy(rows: &[[f32; 3]; 3]) -> bevy::math::Quat {
    let f = [1.0f32, -1.0, -1.0];
    let m = bevy::math::Mat3::from_cols_array_2d(
        &[0, 1, 2].map(|j| [0, 1, 2].map(|i| f[i] * rows[i][j] * f[j])),
    );
    bevy::math::Quat::from_mat3(&m).normalize()
}

/// A Bevy clip-from-world matrix as a clip-from-scene nalgebra matrix.
pub fn clip_from_scene(clip_from_world: Mat4) -> NMat4 {
    let flip = Mat4::from_diagonal(bevy::math::Vec4::new(1.0, -1.0, -1.0, 1.0));
    let m = clip_from_world * flip;
    let c = m.to_cols_array();
    NMat4::from_column_slice(&c)
}
