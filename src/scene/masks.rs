//! Segmentation masks as the segmenters write them, turned into a per-pixel label map.
//!
//! - one binary PNG per object (0 = outside, anything else = inside; SAM 2 per-object
//!   output, or any 0/255 mask);
//! - one palettised (indexed) or grey PNG whose pixel value is the object id (SAM 2
//!   `tools/vos_inference.py`); read with the `png` crate without palette expansion so the
//!   raw indices survive;
//! - a NPY bool array `(N,H,W)` or `(N,1,H,W)` (SAM 3 image predictor), object `n` → id `n+1`.

use std::path::Path;

use super::SceneError;
use super::error::check_size;

/// A per-pixel map of label ids, row-major; 0 = unlabelled.
#[derive(Clone, Debug, PartialEq)]
pub struct LabelMap {
    pub width: usize,
    pub height: usize,
    pub ids: Vec<u16>,
}

impl LabelMap {
    /// An all-zero map.
    pub fn empty(width: usize, height: usize) -> Self {
        Self {
            width,
            height,
            ids: vec![0; width * height],
        }
    }

    /// Sets `id` wherever `inside` is true (later masks win on overlap).
    pub fn paint(&mut self, inside: &[bool], id: u16) {
        for (dst, &on) in self.ids.iter_mut().zip(inside) {
            if on {
                *dst = id;
            }
        }
    }

    fn check(&self, path: &Path, w: usize, h: usize) -> Result<(), SceneError> {
        if (w, h) != (self.width, self.height) {
            return Err(SceneError::SizeMismatch {
                path: path.to_path_buf(),
                got_w: w,
                got_h: h,
                want_w: self.width,
                want_h: self.height,
            });
        }
        Ok(())
    }
}

/// Raw PNG samples without palette expansion: `(width, height, values)`, one value per
/// pixel (the first channel when there are several).
pub fn read_png_raw(path: &Path) -> Result<(usize, usize, Vec<u16>), SceneError> {
    let file = std::fs::File::open(path).map_err(|e| SceneError::io(path, e))?;
    let mut decoder = png::Decoder::new(std::io::BufReader::new(file));
    decoder.set_transformations(png::Transformations::IDENTITY);
    let mut reader = decoder
        .read_info()
        .map_err(|e| SceneError::format(path, format!("not a readable PNG: {e}")))?;
    let info = reader.info();
    let (w, h) = (info.width as usize, info.height as usize);
    check_size(path, w, h)?;
    let channels = info.color_type.samples();
    let depth = info.bit_depth;
    let mut buf = vec![
        0;
        reader
            .output_buffer_size()
            .ok_or_else(|| SceneError::format(path, "PNG too large"))?
    ];
    let frame = reader
        .next_frame(&mut buf)
        .map_err(|e| SceneError::format(path, format!("corrupt or truncated PNG: {e}")))?;
    let line = frame.line_size;
    let mut out = Vec::with_capacity(w * h);
    for y in 0..h {
        let row = &buf[y * line..(y + 1) * line];
        for x in 0..w {
            let v = match depth {
                png::BitDepth::Sixteen => {
                    let i = (x * channels) * 2;
                    u16::from_be_bytes([row[i], row[i + 1]])
                }
                png::BitDepth::Eight => row[x * channels] as u16,
                // Sub-byte depths only occur for grey/indexed with one channel.
                d => {
                    let bits = d as usize;
                    let bit = x * bits;
                    let byte = row[bit / 8];
                    let shift = 8 - bits - (bit % 8);
                    ((byte >> shift) & ((1u8 << bits) - 1)) as u16
                }
            };
            out.push(v);
        }
    }
    Ok((w, h, out))
}

/// Reads a binary mask PNG (0 = outside).
pub fn read_binary_png(path: &Path) -> Result<(usize, usize, Vec<bool>), SceneError> {
    let (w, h, v) = read_png_raw(path)?;
    Ok((w, h, v.into_iter().map(|x| x > 0).collect()))
}

/// Paints one binary mask PNG into `map` as `id`.
pub fn apply_binary_png(map: &mut LabelMap, path: &Path, id: u16) -> Result<(), SceneError> {
    let (w, h, inside) = read_binary_png(path)?;
    map.check(path, w, h)?;
    map.paint(&inside, id);
    Ok(())
}

/// Reads an id PNG (palettised or grey, 8 or 16 bit) as a label map.
pub fn read_id_png(path: &Path) -> Result<LabelMap, SceneError> {
    let (width, height, ids) = read_png_raw(path)?;
    Ok(LabelMap { width, height, ids })
}

/// Reads SAM 3-style NPY bool masks `(N,H,W)` or `(N,1,H,W)`: mask `n` gets id `n+1`.
pub fn read_npy_masks(path: &Path, width: usize, height: usize) -> Result<LabelMap, SceneError> {
    let bytes = std::fs::read(path).map_err(|e| SceneError::io(path, e))?;
    super::limits::check_npy_header(path, &bytes, Some(bytes.len() as u64))?;
    let npy = npyz::NpyFile::new(&bytes[..])
        .map_err(|e| SceneError::format(path, format!("not a NPY file: {e}")))?;
    let shape: Vec<u64> = npy.shape().to_vec();
    let declared = shape.iter().fold(8u64, |acc, &d| acc.saturating_mul(d));
    super::limits::check_decode(path, declared, &format!("masks of shape {shape:?}"))?;
    let (n, h, w) = match shape.as_slice() {
        [n, h, w] => (*n, *h, *w),
        [n, 1, h, w] => (*n, *h, *w),
        [h, w] => (1, *h, *w),
        _ => {
            return Err(SceneError::format(
                path,
                format!("expected bool masks of shape (N,H,W) or (N,1,H,W), got {shape:?}"),
            ));
        }
    };
    let mut map = LabelMap::empty(width, height);
    map.check(path, w as usize, h as usize)?;
    if n > u16::MAX as u64 - 1 {
        return Err(SceneError::format(path, format!("{n} masks is too many")));
    }
    let values: Vec<bool> = npy
        .into_vec()
        .map_err(|e| SceneError::format(path, format!("expected a bool array (|b1): {e}")))?;
    let per = (w * h) as usize;
    if values.len() != per * n as usize {
        return Err(SceneError::format(path, "truncated NPY data"));
    }
    for k in 0..n as usize {
        map.paint(&values[k * per..(k + 1) * per], k as u16 + 1);
    }
    Ok(map)
}

/// Writes NPY bool masks `(N,H,W)` the way numpy's `np.save` does.
pub fn write_npy_masks(
    path: &Path,
    width: usize,
    height: usize,
    masks: &[Vec<bool>],
) -> Result<(), SceneError> {
    use npyz::WriterBuilder as _;
    crate::files::write_atomic_with(path, |file| {
        let mut file = std::io::BufWriter::new(file);
        let mut writer = npyz::WriteOptions::new()
            .default_dtype()
            .shape(&[masks.len() as u64, height as u64, width as u64])
            .writer(&mut file)
            .begin_nd()?;
        for m in masks {
            writer.extend(m.iter().copied())?;
        }
        writer.finish()?;
        std::io::Write::flush(&mut file)
    })?;
    Ok(())
}

/// A 16-bit grey PNG of ids, written atomically (the label map format scenes read).
pub fn write_id_png(
    path: &Path,
    width: usize,
    height: usize,
    ids: &[u16],
) -> Result<(), SceneError> {
    let mut bytes = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut bytes, width as u32, height as u32);
        enc.set_color(png::ColorType::Grayscale);
        enc.set_depth(png::BitDepth::Sixteen);
        let err =
            |e: png::EncodingError| SceneError::format(path, format!("cannot encode PNG: {e}"));
        let mut w = enc.write_header().map_err(err)?;
        let data: Vec<u8> = ids.iter().flat_map(|v| v.to_be_bytes()).collect();
        w.write_image_data(&data).map_err(err)?;
    }
    crate::files::write_atomic(path, &bytes)?;
    Ok(())
}

/// Writes a palettised 8-bit PNG of ids, the way SAM 2's `vos_inference.py` saves masks.
pub fn write_palettised_png(
    path: &Path,
    width: usize,
    height: usize,
    ids: &[u16],
) -> Result<(), SceneError> {
    let mut bytes = Vec::new();
    let mut enc = png::Encoder::new(&mut bytes, width as u32, height as u32);
    enc.set_color(png::ColorType::Indexed);
    enc.set_depth(png::BitDepth::Eight);
    // A DAVIS-style palette: id 0 black, then distinct colours.
    let mut palette = Vec::with_capacity(256 * 3);
    for i in 0..256u32 {
        let (mut r, mut g, mut b) = (0u8, 0u8, 0u8);
        let mut c = i;
        for j in 0..8 {
            r |= ((c & 1) as u8) << (7 - j);
            g |= (((c >> 1) & 1) as u8) << (7 - j);
            b |= (((c >> 2) & 1) as u8) << (7 - j);
            c >>= 3;
        }
        palette.extend_from_slice(&[r, g, b]);
    }
    enc.set_palette(palette);
    let mut w = enc
        .write_header()
        .map_err(|e| SceneError::format(path, format!("cannot write PNG: {e}")))?;
    if let Some(bad) = ids.iter().find(|&&v| v > 255) {
        return Err(SceneError::format(
            path,
            format!("id {bad} does not fit a palettised PNG"),
        ));
    }
    let data: Vec<u8> = ids.iter().map(|&v| v as u8).collect();
    w.write_image_data(&data)
        .map_err(|e| SceneError::format(path, format!("cannot write PNG: {e}")))?;
    w.finish()
        .map_err(|e| SceneError::format(path, format!("cannot write PNG: {e}")))?;
    crate::files::write_atomic(path, &bytes)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn palettised_png_keeps_raw_ids() {
        let dir = crate::scratch::tempdir().expect("tempdir");
        let path = dir.path().join("00000.png");
        let ids: Vec<u16> = (0..12).map(|i| (i % 4) as u16).collect();
        write_palettised_png(&path, 4, 3, &ids).expect("write");
        let map = read_id_png(&path).expect("read");
        assert_eq!(map.ids, ids);
    }

    #[test]
    fn npy_masks_and_shape_errors() {
        let dir = crate::scratch::tempdir().expect("tempdir");
        let path = dir.path().join("masks.npy");
        let a = vec![true, false, false, false, false, false];
        let b = vec![false, false, false, false, false, true];
        write_npy_masks(&path, 3, 2, &[a, b]).expect("write");
        let map = read_npy_masks(&path, 3, 2).expect("read");
        assert_eq!(map.ids, vec![1, 0, 0, 0, 0, 2]);
        let err = read_npy_masks(&path, 4, 2).expect_err("size").to_string();
        assert!(
            err.contains("masks.npy") && err.contains("does not match"),
            "{err}"
        );
        std::fs::write(&path, b"\x93NUMPY garbage").expect("write");
        assert!(read_npy_masks(&path, 3, 2).is_err());
    }

    #[test]
    fn binary_png_0_255() {
        let dir = crate::scratch::tempdir().expect("tempdir");
        let path = dir.path().join("cup.png");
        let img =
            image::GrayImage::from_fn(4, 2, |x, _| image::Luma([if x < 2 { 255 } else { 0 }]));
        img.save(&path).expect("save");
        let mut map = LabelMap::empty(4, 2);
        apply_binary_png(&mut map, &path, 7).expect("apply");
        assert_eq!(map.ids, vec![7, 7, 0, 0, 7, 7, 0, 0]);
        let mut small = LabelMap::empty(3, 2);
        assert!(matches!(
            apply_binary_png(&mut small, &path, 1),
            Err(SceneError::SizeMismatch { .. })
        ));
    }
}
