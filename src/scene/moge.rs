//! MoGe / MoGe-2 `infer` output: `fov.json` → pixel intrinsics, and a writer that lays out
//! a folder exactly as `moge infer` does (used by tests and by `optiworld synth`).

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::SceneError;
use super::exr_io;
use super::intrinsics::Intrinsics;

/// MoGe's `fov.json`: `{"fov_x": deg, "fov_y": deg}`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct FovJson {
    pub fov_x: f32,
    pub fov_y: f32,
}

/// Reads `fov.json` and derives pixel intrinsics (fx = W / (2 tan(fov_x/2)), cx = W/2).
pub fn read_fov_json(path: &Path, width: u32, height: u32) -> Result<Intrinsics, SceneError> {
    let text = crate::files::read_text(path).map_err(|e| SceneError::io(path, e))?;
    let fov: FovJson = serde_json::from_str(&text).map_err(|e| {
        SceneError::format(
            path,
            format!("expected {{\"fov_x\": deg, \"fov_y\": deg}}: {e}"),
        )
    })?;
    let ok = |v: f32| v.is_finite() && v > 0.0 && v < 180.0;
    if !ok(fov.fov_x) || !ok(fov.fov_y) {
        return Err(SceneError::format(
            path,
            format!(
                "field of view ({}, {}) must be in (0, 180) degrees",
                fov.fov_x, fov.fov_y
            ),
        ));
    }
    Ok(Intrinsics::from_fov_deg(
        fov.fov_x, fov.fov_y, width, height,
    ))
}

/// Writes a MoGe `infer`-style folder: `image.jpg`, `points.exr`, `depth.exr`, `mask.png`
/// (0/255), `fov.json` (two decimals). Invalid points must already be `+inf`.
pub fn write_moge_folder(
    dir: &Path,
    image: &image::RgbImage,
    points: &[[f32; 3]],
    intrinsics: &Intrinsics,
) -> Result<(), SceneError> {
    std::fs::create_dir_all(dir).map_err(|e| SceneError::io(dir, e))?;
    let (w, h) = (image.width() as usize, image.height() as usize);
    let img_path = dir.join("image.jpg");
    let mut jpeg = Vec::new();
    image::codecs::jpeg::JpegEncoder::new_with_quality(&mut jpeg, 92)
        .encode_image(image)
        .map_err(|e| SceneError::format(&img_path, format!("cannot encode JPEG: {e}")))?;
    crate::files::write_atomic(&img_path, &jpeg)?;
    exr_io::write_points_exr(&dir.join("points.exr"), w, h, points)?;
    let depth: Vec<f32> = points.iter().map(|p| p[2]).collect();
    exr_io::write_depth_exr(&dir.join("depth.exr"), w, h, &depth)?;
    let mask = image::GrayImage::from_fn(w as u32, h as u32, |x, y| {
        let p = points[y as usize * w + x as usize];
        image::Luma([if crate::math::is_finite3(&p) { 255 } else { 0 }])
    });
    let mask_path = dir.join("mask.png");
    crate::files::write_png(
        &mask_path,
        mask.width(),
        mask.height(),
        image::ExtendedColorType::L8,
        mask.as_raw(),
    )?;
    let fov = format!(
        "{{\"fov_x\": {:.2}, \"fov_y\": {:.2}}}",
        intrinsics.fov_x().to_degrees(),
        intrinsics.fov_y().to_degrees()
    );
    let fov_path = dir.join("fov.json");
    crate::files::write_atomic(&fov_path, fov.as_bytes())?;
    Ok(())
}
