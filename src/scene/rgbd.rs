//! RGB-D frames (TUM, Redwood, DROID exports): colour image + 16-bit depth PNG + depth
//! scale + pinhole intrinsics (Open3D `PinholeCameraIntrinsic` JSON or given values).
//!
//! Open3D and OpenCV put pixel centres at integer coordinates; this project (like MoGe)
//! puts them at half-integers, so `cx_here = cx_open3d + 0.5` (likewise `cy`).

use std::path::Path;

use serde::Deserialize;

use super::SceneError;
use super::intrinsics::Intrinsics;
use super::masks::read_png_raw;

#[derive(Deserialize)]
struct Open3dIntrinsic {
    width: u32,
    height: u32,
    /// Column-major 3×3.
    intrinsic_matrix: Vec<f64>,
}

/// Reads Open3D's `PinholeCameraIntrinsic` JSON into half-integer-centre intrinsics.
pub fn read_open3d_intrinsics(path: &Path) -> Result<Intrinsics, SceneError> {
    let text = crate::files::read_text(path).map_err(|e| SceneError::io(path, e))?;
    let o: Open3dIntrinsic = serde_json::from_str(&text).map_err(|e| {
        SceneError::format(
            path,
            format!("expected Open3D PinholeCameraIntrinsic JSON: {e}"),
        )
    })?;
    if o.intrinsic_matrix.len() != 9 {
        return Err(SceneError::format(
            path,
            "intrinsic_matrix must have 9 values (column-major 3x3)",
        ));
    }
    let m = &o.intrinsic_matrix;
    // Column-major: [fx, 0, 0, 0, fy, 0, cx, cy, 1].
    let k = Intrinsics {
        fx: m[0] as f32,
        fy: m[4] as f32,
        cx: m[6] as f32 + 0.5,
        cy: m[7] as f32 + 0.5,
        width: o.width,
        height: o.height,
    };
    if !k.is_sane() {
        return Err(SceneError::format(
            path,
            format!("implausible intrinsics {k:?}"),
        ));
    }
    Ok(k)
}

/// Writes Open3D's `PinholeCameraIntrinsic` JSON (the inverse of [`read_open3d_intrinsics`]).
pub fn write_open3d_intrinsics(path: &Path, k: &Intrinsics) -> Result<(), SceneError> {
    let json = serde_json::json!({
        "width": k.width,
        "height": k.height,
        "intrinsic_matrix": [k.fx, 0.0, 0.0, 0.0, k.fy, 0.0, k.cx - 0.5, k.cy - 0.5, 1.0],
    });
    crate::files::write_atomic(path, json.to_string().as_bytes()).map_err(Into::into)
}

/// Back-projects a 16-bit depth PNG into a point map (0 depth = invalid = `+inf`).
pub fn depth_png_to_points(
    path: &Path,
    depth_scale: f32,
    k: &Intrinsics,
) -> Result<(usize, usize, Vec<[f32; 3]>), SceneError> {
    if !(depth_scale.is_finite() && depth_scale > 0.0) {
        return Err(SceneError::format(
            path,
            format!("depth scale {depth_scale} must be positive"),
        ));
    }
    let (w, h, raw) = read_png_raw(path)?;
    if (w as u32, h as u32) != (k.width, k.height) {
        return Err(SceneError::SizeMismatch {
            path: path.to_path_buf(),
            got_w: w,
            got_h: h,
            want_w: k.width as usize,
            want_h: k.height as usize,
        });
    }
    let mut points = Vec::with_capacity(w * h);
    for y in 0..h {
        for x in 0..w {
            let d = raw[y * w + x];
            if d == 0 {
                points.push([f32::INFINITY; 3]);
                continue;
            }
            let z = d as f32 / depth_scale;
            let r = k.ray(x as f32 + 0.5, y as f32 + 0.5);
            points.push([r.x * z, r.y * z, z]);
        }
    }
    Ok((w, h, points))
}
