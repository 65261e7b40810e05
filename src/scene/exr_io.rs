//! OpenEXR float maps as MoGe writes them through OpenCV: `points.exr` with float32
//! channels R,G,B = x,y,z and `depth.exr` with one float32 channel (OpenCV names it `Y`).
//!
//! Uses the `exr` crate; OpenCV stores channels sorted by name (B, G, R), ZIP-compressed
//! scanlines, which is also what [`write_points_exr`] produces for test fixtures.

use std::path::Path;

use exr::prelude::*;

use super::SceneError;
use super::error::check_size;

/// A float image read from an EXR file, channels by name, samples row-major.
struct FloatChannels {
    width: usize,
    height: usize,
    channels: Vec<(String, Vec<f32>)>,
}

fn read_channels(path: &Path) -> std::result::Result<FloatChannels, SceneError> {
    if !path.is_file() {
        return Err(SceneError::io(
            path,
            std::io::Error::new(std::io::ErrorKind::NotFound, "no such file"),
        ));
    }
    let meta = exr::meta::MetaData::read_from_file(path, false)
        .map_err(|e| SceneError::format(path, format!("not a readable OpenEXR file: {e}")))?;
    let header = meta
        .headers
        .first()
        .ok_or_else(|| SceneError::format(path, "OpenEXR file has no layer"))?;
    let size = header.layer_size;
    check_size(path, size.0, size.1)?;
    // Every layer, channel and level the reader would decode, as f32 (and as read).
    let mut declared: u64 = 0;
    for h in &meta.headers {
        let px = (h.layer_size.0 as u64).saturating_mul(h.layer_size.1 as u64);
        let channels = h.channels.list.len() as u64;
        declared = declared.saturating_add(px.saturating_mul(channels).saturating_mul(8));
    }
    super::limits::check_decode(path, declared, "the OpenEXR header's layers")?;

    let image = read()
        .no_deep_data()
        .largest_resolution_level()
        .all_channels()
        .first_valid_layer()
        .all_attributes()
        .from_file(path)
        .map_err(|e| SceneError::format(path, format!("corrupt OpenEXR data: {e}")))?;
    let layer = image.layer_data;
    let (width, height) = (layer.size.0, layer.size.1);
    let channels = layer
        .channel_data
        .list
        .into_iter()
        .map(|c| {
            // f32 samples are taken as they are (a 12-megapixel map is 48 MB a channel).
            let values: Vec<f32> = match c.sample_data {
                FlatSamples::F32(v) => v,
                other => other.values_as_f32().collect(),
            };
            (c.name.to_string(), values)
        })
        .collect();
    Ok(FloatChannels {
        width,
        height,
        channels,
    })
}

impl FloatChannels {
    fn take(&mut self, name: &str) -> Option<Vec<f32>> {
        let i = self.channels.iter().position(|(n, _)| n == name)?;
        Some(self.channels.swap_remove(i).1)
    }
}

/// Reads a point map: `(width, height, points)` with points row-major, x,y,z from R,G,B.
pub fn read_points_exr(
    path: &Path,
) -> std::result::Result<(usize, usize, Vec<[f32; 3]>), SceneError> {
    let mut img = read_channels(path)?;
    let names: Vec<String> = img.channels.iter().map(|(n, _)| n.clone()).collect();
    let (Some(r), Some(g), Some(b)) = (img.take("R"), img.take("G"), img.take("B")) else {
        return Err(SceneError::format(
            path,
            format!("expected channels R,G,B (x,y,z), found {names:?}"),
        ));
    };
    let n = img.width * img.height;
    if r.len() != n || g.len() != n || b.len() != n {
        return Err(SceneError::format(path, "channel sizes disagree"));
    }
    let points = (0..n).map(|i| [r[i], g[i], b[i]]).collect();
    Ok((img.width, img.height, points))
}

fn write_layer(
    path: &Path,
    width: usize,
    height: usize,
    channels: Vec<AnyChannel<FlatSamples>>,
) -> std::result::Result<(), SceneError> {
    let encoding = Encoding {
        compression: Compression::ZIP16,
        blocks: Blocks::ScanLines,
        line_order: LineOrder::Increasing,
    };
    let layer = Layer::new(
        (width, height),
        LayerAttributes::default(),
        encoding,
        AnyChannels::sort(SmallVec::from_vec(channels)),
    );
    let mut bytes = std::io::Cursor::new(Vec::new());
    Image::from_layer(layer)
        .write()
        .to_buffered(&mut bytes)
        .map_err(|e| SceneError::format(path, format!("cannot write OpenEXR: {e}")))?;
    crate::files::write_atomic(path, bytes.get_ref()).map_err(Into::into)
}

/// Writes a point map the way `cv2.imwrite` does for MoGe (`B,G,R` float32, ZIP).
pub fn write_points_exr(
    path: &Path,
    width: usize,
    height: usize,
    points: &[[f32; 3]],
) -> std::result::Result<(), SceneError> {
    let channel = |name: &str, k: usize| {
        AnyChannel::new(
            name,
            FlatSamples::F32(points.iter().map(|p| p[k]).collect()),
        )
    };
    write_layer(
        path,
        width,
        height,
        vec![channel("R", 0), channel("G", 1), channel("B", 2)],
    )
}

/// Writes a one-channel float map (OpenCV's single-channel name `Y`).
pub fn write_depth_exr(
    path: &Path,
    width: usize,
    height: usize,
    depth: &[f32],
) -> std::result::Result<(), SceneError> {
    write_layer(
        path,
        width,
        height,
        vec![AnyChannel::new("Y", FlatSamples::F32(depth.to_vec()))],
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn points_round_trip_keeps_inf() {
        let dir = crate::scratch::tempdir().expect("tempdir");
        let path = dir.path().join("points.exr");
        let pts = vec![
            [1.0, 2.0, 3.0],
            [f32::INFINITY; 3],
            [-0.5, 0.25, 4.0],
            [0.0, 0.0, 1.0],
            [9.0, 8.0, 7.0],
            [1.5, 1.5, 1.5],
        ];
        write_points_exr(&path, 3, 2, &pts).expect("write");
        let (w, h, back) = read_points_exr(&path).expect("read");
        assert_eq!((w, h), (3, 2));
        assert_eq!(back[0], pts[0]);
        assert!(back[1][0].is_infinite());
        assert_eq!(back[5], pts[5]);
    }

    #[test]
    fn truncated_file_is_an_error() {
        let dir = crate::scratch::tempdir().expect("tempdir");
        let path = dir.path().join("points.exr");
        let pts = vec![[1.0, 2.0, 3.0]; 64 * 64];
        write_points_exr(&path, 64, 64, &pts).expect("write");
        let bytes = std::fs::read(&path).expect("read");
        std::fs::write(&path, &bytes[..bytes.len() / 2]).expect("truncate");
        let err = read_points_exr(&path).expect_err("truncated").to_string();
        assert!(err.contains("points.exr"), "{err}");
        std::fs::write(&path, b"garbage").expect("garbage");
        assert!(read_points_exr(&path).is_err());
    }
}
