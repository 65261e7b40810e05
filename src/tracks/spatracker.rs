//! SpatialTrackerV2's `inference.py` result (`np.savez`): `coords` (T,N,3) tracks in the
//! frame-0 camera frame, `extrinsics` (T,4,4), `intrinsics` (T,3,3), `depths` (T,H,W),
//! `video` (T,3,H,W) in [0,1], `visibs` (T,N,1), optional `unc_metric`/`confs`.
//!
//! Arrays are read as float32 (float64 files are converted). Writing copies every entry
//! except `coords` byte for byte from the source archive, so the edited file keeps the
//! source's keys, shapes and dtypes and any tool that reads SpatialTrackerV2 output reads it.

use std::io::{Read as _, Write as _};
use std::path::{Path, PathBuf};

use npyz::WriterBuilder as _;
use npyz::npz::NpzArchive;

/// Why a tracks file could not be used.
#[derive(Debug, thiserror::Error)]
pub enum TrackError {
    #[error("{path}: cannot read: {reason}")]
    Io { path: PathBuf, reason: String },
    #[error(
        "{path}: missing array `{key}` (SpatialTrackerV2 writes coords, extrinsics, intrinsics, depths, video, visibs)"
    )]
    MissingKey { path: PathBuf, key: String },
    #[error("{path}: `{key}` has shape {got:?}, expected {want}")]
    BadShape {
        path: PathBuf,
        key: String,
        got: Vec<u64>,
        want: String,
    },
    #[error("{path}: `{key}` holds non-finite values (NaN or inf)")]
    NotFinite { path: PathBuf, key: String },
}

/// The arrays the editor uses (row-major).
#[derive(Clone, Debug)]
pub struct Tracks {
    pub path: PathBuf,
    pub frames: usize,
    pub points: usize,
    pub height: usize,
    pub width: usize,
    /// (T, N, 3).
    pub coords: Vec<f32>,
    /// (T, 3, 3) pixel intrinsics.
    pub intrinsics: Vec<f32>,
    /// (T, H, W).
    pub depths: Vec<f32>,
    /// (T, 3, H, W) in [0, 1].
    pub video: Vec<f32>,
    /// (T, N).
    pub visibs: Vec<f32>,
}

/// A scene error's cause without its path (a track error names the path once, in front).
fn reason_only(e: crate::scene::SceneError) -> String {
    match e {
        crate::scene::SceneError::Format { reason, .. } => reason,
        other => other.to_string(),
    }
}

fn read_f32(
    arc: &mut NpzArchive<std::io::BufReader<std::fs::File>>,
    path: &Path,
    key: &str,
) -> Result<Option<(Vec<u64>, Vec<f32>)>, TrackError> {
    let io = |e: std::io::Error| TrackError::Io {
        path: path.to_path_buf(),
        reason: format!("`{key}`: {e}"),
    };
    // The entry's NPY header length, checked before npyz allocates it.
    {
        use std::io::Read as _;
        let Ok(mut entry) = arc.zip_archive().by_name(&format!("{key}.npy")) else {
            return Ok(None);
        };
        let size = entry.size();
        // The prefix and the whole header (at most MAX_NPY_HEADER bytes).
        let mut head = Vec::new();
        (&mut entry)
            .take(12 + crate::scene::limits::MAX_NPY_HEADER)
            .read_to_end(&mut head)
            .map_err(io)?;
        crate::scene::limits::check_npy_header(path, &head, Some(size)).map_err(|e| {
            TrackError::Io {
                path: path.to_path_buf(),
                reason: format!("`{key}`: {}", reason_only(e)),
            }
        })?;
    }
    let Some(npy) = arc.by_name(key).map_err(io)? else {
        return Ok(None);
    };
    let shape = npy.shape().to_vec();
    let dtype = npy.dtype();
    // What the header declares, as f64, against the decode budget before inflating.
    let declared = shape.iter().fold(8u64, |acc, &d| acc.saturating_mul(d));
    crate::scene::limits::check_decode(path, declared, &format!("`{key}` of shape {shape:?}"))
        .map_err(|e| TrackError::Io {
            path: path.to_path_buf(),
            reason: reason_only(e),
        })?;
    let data = match npy.into_vec::<f32>() {
        Ok(v) => v,
        Err(_) => {
            let npy = arc
                .by_name(key)
                .map_err(io)?
                .ok_or_else(|| io(std::io::Error::other("vanished")))?;
            let v: Vec<f64> = npy.into_vec().map_err(|e| TrackError::Io {
                path: path.to_path_buf(),
                reason: format!("`{key}` has dtype {dtype:?}, expected float32/float64: {e}"),
            })?;
            v.into_iter().map(|x| x as f32).collect()
        }
    };
    Ok(Some((shape, data)))
}

impl Tracks {
    /// Reads and validates a SpatialTrackerV2 result.
    pub fn load(path: &Path) -> Result<Tracks, TrackError> {
        // Every array of the file against one budget.
        let _budget = crate::scene::limits::DecodeScope::begin();
        let mut arc = NpzArchive::open(path).map_err(|e| TrackError::Io {
            path: path.to_path_buf(),
            reason: format!("not a .npz archive: {e}"),
        })?;
        let mut get = |key: &str| -> Result<(Vec<u64>, Vec<f32>), TrackError> {
            read_f32(&mut arc, path, key)?.ok_or_else(|| TrackError::MissingKey {
                path: path.to_path_buf(),
                key: key.into(),
            })
        };
        let bad = |key: &str, got: &[u64], want: String| TrackError::BadShape {
            path: path.to_path_buf(),
            key: key.into(),
            got: got.to_vec(),
            want,
        };
        let (cs, coords) = get("coords")?;
        let [t, n, 3] = cs.as_slice() else {
            return Err(bad("coords", &cs, "(T, N, 3)".into()));
        };
        let (t, n) = (*t as usize, *n as usize);
        if t < 4 || n == 0 {
            return Err(bad("coords", &cs, "at least 4 frames and 1 track".into()));
        }
        let (ks, intrinsics) = get("intrinsics")?;
        if ks != [t as u64, 3, 3] {
            return Err(bad("intrinsics", &ks, format!("({t}, 3, 3)")));
        }
        let (es, _) = get("extrinsics")?;
        if es != [t as u64, 4, 4] {
            return Err(bad("extrinsics", &es, format!("({t}, 4, 4)")));
        }
        let (vs, visibs) = get("visibs")?;
        if vs != [t as u64, n as u64, 1] && vs != [t as u64, n as u64] {
            return Err(bad("visibs", &vs, format!("({t}, {n}, 1)")));
        }
        let (ds, depths) = get("depths")?;
        let [dt, h, w] = ds.as_slice() else {
            return Err(bad("depths", &ds, "(T, H, W)".into()));
        };
        if *dt as usize != t {
            return Err(bad("depths", &ds, format!("({t}, H, W)")));
        }
        let (h, w) = (*h as usize, *w as usize);
        let (vids, video) = get("video")?;
        if vids != [t as u64, 3, h as u64, w as u64] {
            return Err(bad("video", &vids, format!("({t}, 3, {h}, {w})")));
        }
        for (key, data) in [("coords", &coords), ("intrinsics", &intrinsics)] {
            if data.iter().any(|v| !v.is_finite()) {
                return Err(TrackError::NotFinite {
                    path: path.to_path_buf(),
                    key: key.into(),
                });
            }
        }
        Ok(Tracks {
            path: path.to_path_buf(),
            frames: t,
            points: n,
            height: h,
            width: w,
            coords,
            intrinsics,
            depths,
            video,
            visibs,
        })
    }

    /// Track `n` at frame `t`.
    #[inline]
    pub fn at(&self, t: usize, n: usize) -> [f32; 3] {
        let o = (t * self.points + n) * 3;
        [self.coords[o], self.coords[o + 1], self.coords[o + 2]]
    }

    /// Pixel intrinsics (fx, fy, cx, cy) of frame `t`.
    pub fn k(&self, t: usize) -> (f32, f32, f32, f32) {
        let o = t * 9;
        (
            self.intrinsics[o],
            self.intrinsics[o + 4],
            self.intrinsics[o + 2],
            self.intrinsics[o + 5],
        )
    }

    /// Writes `coords` into a copy of the source archive at `out` (other entries copied
    /// byte for byte, numpy's uncompressed `savez` layout).
    pub fn write_with_coords(&self, out: &Path, coords: &[f32]) -> Result<(), TrackError> {
        let io = |e: &dyn std::fmt::Display| TrackError::Io {
            path: out.to_path_buf(),
            reason: e.to_string(),
        };
        let mut src = NpzArchive::open(&self.path).map_err(|e| io(&e))?;
        let names: Vec<String> = src.zip_archive().file_names().map(String::from).collect();
        let bytes = {
            let mut dst = npyz::npz::NpzWriter::new(std::io::Cursor::new(Vec::new()));
            let opts = npyz::zip::write::FileOptions::default()
                .compression_method(npyz::zip::CompressionMethod::Stored);
            for name in &names {
                if name == "coords.npy" {
                    let mut w = dst
                        .array::<f32>("coords", opts)
                        .map_err(|e| io(&e))?
                        .default_dtype()
                        .shape(&[self.frames as u64, self.points as u64, 3])
                        .begin_nd()
                        .map_err(|e| io(&e))?;
                    w.extend(coords.iter().copied()).map_err(|e| io(&e))?;
                    w.finish().map_err(|e| io(&e))?;
                } else {
                    let mut bytes = Vec::new();
                    src.zip_archive()
                        .by_name(name)
                        .map_err(|e| io(&e))?
                        .read_to_end(&mut bytes)
                        .map_err(|e| io(&e))?;
                    dst.zip_writer()
                        .start_file(name.clone(), opts)
                        .map_err(|e| io(&e))?;
                    dst.zip_writer().write_all(&bytes).map_err(|e| io(&e))?;
                }
            }
            dst.zip_writer().finish().map_err(|e| io(&e))?.into_inner()
        };
        crate::files::write_atomic(out, &bytes).map_err(|e| io(&e))
    }
}

/// The arrays of a SpatialTrackerV2 result, row-major float32, for [`write_result`].
pub struct ResultArrays<'a> {
    /// (T, N, 3)
    pub coords: &'a [f32],
    /// (T, 4, 4)
    pub extrinsics: &'a [f32],
    /// (T, 3, 3)
    pub intrinsics: &'a [f32],
    /// (T, H, W)
    pub depths: &'a [f32],
    /// (T, 3, H, W)
    pub video: &'a [f32],
    /// (T, N) (written as (T, N, 1))
    pub visibs: &'a [f32],
}

/// Writes a whole SpatialTrackerV2 result of `t` frames, `n` tracks at `h`×`w` with the
/// keys and shapes `inference.py` saves (tests, fuzz seeds, synthetic sources).
pub fn write_result(
    path: &Path,
    (t, n, h, w): (usize, usize, usize, usize),
    a: &ResultArrays,
) -> Result<(), TrackError> {
    let (t, n, h, w) = (t as u64, n as u64, h as u64, w as u64);
    write_npz(
        path,
        &[
            ("coords", vec![t, n, 3], a.coords),
            ("extrinsics", vec![t, 4, 4], a.extrinsics),
            ("intrinsics", vec![t, 3, 3], a.intrinsics),
            ("depths", vec![t, h, w], a.depths),
            ("video", vec![t, 3, h, w], a.video),
            ("visibs", vec![t, n, 1], a.visibs),
        ],
    )
}

/// Writes a SpatialTrackerV2-style result (for tests and synthetic sources), as
/// `np.savez` does (uncompressed, `NAME.npy` entries, float32).
pub fn write_npz(path: &Path, arrays: &[(&str, Vec<u64>, &[f32])]) -> Result<(), TrackError> {
    let io = |e: &dyn std::fmt::Display| TrackError::Io {
        path: path.to_path_buf(),
        reason: e.to_string(),
    };
    let mut dst = npyz::npz::NpzWriter::new(std::io::Cursor::new(Vec::new()));
    let opts = npyz::zip::write::FileOptions::default()
        .compression_method(npyz::zip::CompressionMethod::Stored);
    for (name, shape, data) in arrays {
        let mut w = dst
            .array::<f32>(name, opts)
            .map_err(|e| io(&e))?
            .default_dtype()
            .shape(shape)
            .begin_nd()
            .map_err(|e| io(&e))?;
        w.extend(data.iter().copied()).map_err(|e| io(&e))?;
        w.finish().map_err(|e| io(&e))?;
    }
    let bytes = dst.zip_writer().finish().map_err(|e| io(&e))?.into_inner();
    crate::files::write_atomic(path, &bytes).map_err(|e| io(&e))
}
