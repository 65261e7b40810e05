//! Scene inputs: a first frame, its metric point map, labels and annotation.
//!
//! A scene is a folder (see [`manifest`]); [`Scene::load`] reads it, whatever tool made
//! its files (MoGe `infer`, an RGB-D camera, SAM masks), into one in-memory [`Scene`].

pub mod annotation;
pub mod depth_noise;
pub mod error;
pub mod exr_io;
pub mod gravity;
pub mod groups;
pub mod intrinsics;
pub mod labels;
pub mod limits;
pub mod manifest;
pub mod masks;
pub mod moge;
pub mod pcd;
pub mod planes;
pub mod ply;
pub mod point_filter;
pub mod resample;
pub mod rgbd;
pub mod variant;
pub mod vocabulary;
pub mod weights;
pub mod wordnet;

use std::path::{Path, PathBuf};

pub use annotation::{
    Annotation, Goal, GoalRotation, HazardStroke, LabelOverride, RouteSketch, ViaPoint,
};
pub use error::SceneError;
pub use gravity::UpSource;
pub use intrinsics::Intrinsics;
pub use labels::{Label, Role};
pub use manifest::Manifest;
pub use masks::LabelMap;
pub use point_filter::{PointFilters, PointStatus};

use crate::math::{Vec3, is_finite3, vec3};

/// A loaded scene: everything the planner and the viewer need from the first frame.
#[derive(Clone, Debug)]
pub struct Scene {
    pub name: String,
    /// The folder it was loaded from (annotation saves go here).
    pub dir: PathBuf,
    pub width: usize,
    pub height: usize,
    /// First-frame colour image, `width`×`height`.
    pub image: image::RgbImage,
    /// Metric point map, row-major, scene frame; invalid pixels are non-finite.
    pub points: Vec<[f32; 3]>,
    /// Finite and inside the validity mask.
    pub valid: Vec<bool>,
    pub intrinsics: Intrinsics,
    /// Per-pixel label ids (0 = unlabelled).
    pub label_map: Vec<u16>,
    /// The labels named by the scene, sorted by id.
    pub labels: Vec<Label>,
    /// Unit gravity-up direction in the scene frame.
    pub up: Vec3,
    pub up_source: UpSource,
    /// Extra obstacle geometry (PLY) in the scene frame.
    pub extra_points: Vec<[f32; 3]>,
    /// The annotation file path (may not exist yet).
    pub annotation_path: PathBuf,
    /// The annotation read from `annotation_path`, or the default.
    pub annotation: Annotation,
    /// The manifest as read (or MoGe's implicit one).
    pub manifest: Manifest,
}

impl Scene {
    /// Loads a scene folder: `scene.json` if present, else a MoGe `infer` folder.
    pub fn load(dir: &Path) -> Result<Scene, SceneError> {
        // Every file of the scene against one decode budget.
        let _budget = limits::DecodeScope::begin();
        if !dir.is_dir() {
            return Err(SceneError::io(
                dir,
                std::io::Error::new(std::io::ErrorKind::NotFound, "no such scene folder"),
            ));
        }
        let manifest_path = dir.join(manifest::MANIFEST_FILE);
        manifest::confine(dir, &manifest_path)?;
        let manifest = if manifest_path.is_file() {
            Manifest::load(&manifest_path)?
        } else if dir.join("points.exr").is_file() {
            Manifest::moge_default()
        } else {
            return Err(SceneError::NotAScene {
                path: dir.to_path_buf(),
            });
        };
        Self::from_manifest(dir, &manifest_path, manifest)
    }

    fn from_manifest(
        dir: &Path,
        manifest_path: &Path,
        manifest: Manifest,
    ) -> Result<Scene, SceneError> {
        let resolve = |entry: &str| manifest::resolve_in(dir, manifest_path, entry);

        let image_path = resolve(&manifest.image)?;
        let (iw, ih) = image_dimensions(&image_path)?;
        // The colour image decodes beside the point map (on this thread, in the decode
        // budget's scope): a 12-megapixel JPEG costs as much as the EXR's last fifth.
        let (geometry, image) = crate::parallel::side_by_side(
            || read_geometry(&manifest, manifest_path, &image_path, (iw, ih), &resolve),
            || read_rgb(&image_path),
        );
        let image = image?;
        let (width, height, points, intrinsics) = geometry?;
        if !intrinsics.is_sane()
            || (intrinsics.width as usize, intrinsics.height as usize) != (width, height)
        {
            return Err(SceneError::format(
                manifest_path,
                format!("intrinsics {intrinsics:?} do not fit the {width}x{height} point map"),
            ));
        }

        let valid = valid_points(&points, &manifest, (width, height), &resolve)?;
        if !valid.iter().any(|&v| v) {
            let path = manifest
                .points
                .as_deref()
                .map_or(dir.to_path_buf(), |p| dir.join(p));
            return Err(SceneError::NoValidPoints { path });
        }

        let label_map = read_labels(&manifest, width, height, &resolve)?;
        let labels = complete_labels(&manifest, &label_map.ids, manifest_path)?;

        let extra_points = match &manifest.point_cloud {
            Some(entry) => {
                let pts: Vec<[f32; 3]> = ply::read_ply(&resolve(entry)?)?
                    .points
                    .into_iter()
                    .filter(is_finite3)
                    .collect();
                to_camera_axes(pts)
            }
            None => Vec::new(),
        };

        let annotation_path = resolve(&manifest.annotation)?;
        let annotation = if annotation_path.is_file() {
            Annotation::load(&annotation_path)?
        } else {
            Annotation::default()
        };

        let mut scene = Scene {
            name: manifest.name.clone().unwrap_or_else(|| {
                dir.file_name()
                    .map_or("scene".into(), |n| n.to_string_lossy().into_owned())
            }),
            dir: dir.to_path_buf(),
            width,
            height,
            image,
            points,
            valid,
            intrinsics,
            label_map: label_map.ids,
            labels,
            up: gravity::camera_up(),
            up_source: UpSource::CameraFallback,
            extra_points,
            annotation_path,
            annotation,
            manifest,
        };
        scene.settle_up();
        Ok(scene)
    }

    /// Sets `up` from the manifest, the point map's planes, a support label's plane, or
    /// the camera fallback.
    fn settle_up(&mut self) {
        if let Some(up) = self.manifest.up {
            let up = vec3(up);
            if up.norm() > 1e-6 && up.iter().all(|v| v.is_finite()) {
                self.up = up.normalize();
                self.up_source = UpSource::Given;
                return;
            }
        }
        if let Some(up) = planes::detect(&self.points, &self.valid, self.width, self.height).up {
            self.up = up;
            self.up_source = UpSource::Planes;
            return;
        }
        // The largest support label gives the plane.
        let support_ids: Vec<u16> = self
            .labels
            .iter()
            .filter(|l| {
                l.role == Some(Role::SupportSurface)
                    || (l.role.is_none() && labels::is_support_name(&l.name))
            })
            .map(|l| l.id)
            .collect();
        let counts = self.label_point_counts();
        let best = support_ids
            .iter()
            .map(|&id| (id, counts[id as usize]))
            .max_by_key(|&(id, n)| (n, std::cmp::Reverse(id)));
        if let Some((id, _)) = best {
            let pts: Vec<Vec3> = self
                .valid_indices()
                .filter(|&i| self.label_map[i] == id)
                .map(|i| vec3(self.points[i]))
                .collect();
            if let Some(up) = gravity::fit_up(&pts) {
                self.up = up;
                self.up_source = UpSource::SupportPlane;
            }
        }
    }

    /// The files the scene was read from (the manifest, every file it names, the
    /// annotation): what no output may replace.
    pub fn input_files(&self) -> Vec<PathBuf> {
        let m = &self.manifest;
        let mut names: Vec<&str> = vec![
            manifest::MANIFEST_FILE,
            m.image.as_str(),
            m.annotation.as_str(),
        ];
        names.extend(m.points.as_deref());
        names.extend(m.mask.as_deref());
        names.extend(m.fov.as_deref());
        names.extend(m.point_cloud.as_deref());
        names.extend(m.labels.map.as_deref());
        names.extend(m.labels.npy.as_deref());
        names.extend(m.labels.masks.iter().map(|f| f.file.as_str()));
        if let Some(r) = &m.rgbd {
            names.push(r.depth.as_str());
            names.extend(r.intrinsics_json.as_deref());
        }
        let mut files: Vec<PathBuf> = names.into_iter().map(|n| self.dir.join(n)).collect();
        files.push(self.annotation_path.clone());
        files
    }

    /// Indices of valid pixels.
    pub fn valid_indices(&self) -> impl Iterator<Item = usize> + '_ {
        self.valid
            .iter()
            .enumerate()
            .filter(|(_, v)| **v)
            .map(|(i, _)| i)
    }

    /// Number of valid points.
    pub fn valid_count(&self) -> usize {
        self.valid.iter().filter(|&&v| v).count()
    }

    /// The label with `id` (labels are sorted by id, each id once).
    pub fn label(&self, id: u16) -> Option<&Label> {
        self.labels
            .binary_search_by_key(&id, |l| l.id)
            .ok()
            .map(|i| &self.labels[i])
    }

    /// Number of valid points of label `id` (one pass over the pixels; for many labels
    /// use [`Scene::label_point_counts`]).
    pub fn label_point_count(&self, id: u16) -> usize {
        self.label_map
            .iter()
            .zip(&self.valid)
            .filter(|(l, v)| **l == id && **v)
            .count()
    }

    /// Number of valid points of every label id, indexed by id (one pass for all).
    pub fn label_point_counts(&self) -> Vec<usize> {
        let mut counts = vec![0usize; u16::MAX as usize + 1];
        for (&l, &v) in self.label_map.iter().zip(&self.valid) {
            counts[l as usize] += usize::from(v);
        }
        counts
    }

    /// The valid point at pixel `(x, y)`.
    pub fn point_at(&self, x: u32, y: u32) -> Option<Vec3> {
        let (x, y) = (x as usize, y as usize);
        if x >= self.width || y >= self.height {
            return None;
        }
        let i = y * self.width + x;
        self.valid[i].then(|| vec3(self.points[i]))
    }
}

/// Extra points in the scene's OpenCV axes (x right, y down, z forward). MoGe's
/// `pointcloud.ply` is written in OpenGL axes (x right, y up, z back): a cloud whose
/// points lie mostly behind the camera (z < 0) is that, and is turned into OpenCV axes
/// (y and z negated) so it lines up with `points.exr`.
pub fn to_camera_axes(points: Vec<[f32; 3]>) -> Vec<[f32; 3]> {
    let behind = points.iter().filter(|p| p[2] < 0.0).count();
    if points.is_empty() || 2 * behind <= points.len() {
        return points;
    }
    points.into_iter().map(|[x, y, z]| [x, -y, -z]).collect()
}

/// Reads the first image (PNG or JPEG, format guessed from the bytes) as RGB, refusing
/// sizes above the pixel cap before decoding.
pub fn read_rgb(path: &Path) -> Result<image::RgbImage, SceneError> {
    image_dimensions(path)?;
    let img = image::ImageReader::open(path)
        .map_err(|e| SceneError::io(path, e))?
        .with_guessed_format()
        .map_err(|e| SceneError::io(path, e))?
        .decode()
        .map_err(|e| SceneError::format(path, format!("corrupt or truncated image: {e}")))?;
    Ok(img.to_rgb8())
}

/// An image's size from its header, refused above the pixel cap.
fn image_dimensions(path: &Path) -> Result<(usize, usize), SceneError> {
    let reader = image::ImageReader::open(path)
        .map_err(|e| SceneError::io(path, e))?
        .with_guessed_format()
        .map_err(|e| SceneError::io(path, e))?;
    let (w, h) = reader
        .into_dimensions()
        .map_err(|e| SceneError::format(path, format!("not a readable image: {e}")))?;
    error::check_size(path, w as usize, h as usize)?;
    Ok((w as usize, h as usize))
}

fn mismatch(path: &Path, w: usize, h: usize, want_w: usize, want_h: usize) -> SceneError {
    SceneError::SizeMismatch {
        path: path.to_path_buf(),
        got_w: w,
        got_h: h,
        want_w,
        want_h,
    }
}

/// The point map and intrinsics: a MoGe-style `points` EXR (intrinsics given or from
/// `fov`), or an RGB-D depth PNG unprojected with its intrinsics; sized like the image.
fn read_geometry(
    manifest: &Manifest,
    manifest_path: &Path,
    image_path: &Path,
    (iw, ih): (usize, usize),
    resolve: &dyn Fn(&str) -> Result<PathBuf, SceneError>,
) -> Result<(usize, usize, Vec<[f32; 3]>, Intrinsics), SceneError> {
    let geometry = if let Some(points_entry) = &manifest.points {
        let points_path = resolve(points_entry)?;
        let (w, h, points) = exr_io::read_points_exr(&points_path)?;
        size_must_match(image_path, iw, ih, w, h)?;
        let intrinsics = match (&manifest.intrinsics, &manifest.fov) {
            (Some(k), _) => *k,
            (None, Some(fov)) => moge::read_fov_json(&resolve(fov)?, w as u32, h as u32)?,
            (None, None) => {
                return Err(SceneError::format(
                    manifest_path,
                    "needs `intrinsics` or `fov`",
                ));
            }
        };
        (w, h, points, intrinsics)
    } else if let Some(rgbd) = &manifest.rgbd {
        let intrinsics = match (&manifest.intrinsics, &rgbd.intrinsics_json) {
            (Some(k), _) => *k,
            (None, Some(j)) => rgbd::read_open3d_intrinsics(&resolve(j)?)?,
            (None, None) => {
                return Err(SceneError::format(
                    manifest_path,
                    "rgbd needs `intrinsics` or `intrinsics_json`",
                ));
            }
        };
        let depth_path = resolve(&rgbd.depth)?;
        let (w, h, points) = rgbd::depth_png_to_points(&depth_path, rgbd.depth_scale, &intrinsics)?;
        size_must_match(image_path, iw, ih, w, h)?;
        (w, h, points, intrinsics)
    } else {
        return Err(SceneError::format(
            manifest_path,
            "manifest needs `points` or `rgbd`",
        ));
    };
    Ok(geometry)
}

/// Which points are usable: finite, inside the optional validity mask, not absurdly far.
fn valid_points(
    points: &[[f32; 3]],
    manifest: &Manifest,
    (width, height): (usize, usize),
    resolve: &dyn Fn(&str) -> Result<PathBuf, SceneError>,
) -> Result<Vec<bool>, SceneError> {
    let mut valid: Vec<bool> = points.iter().map(is_finite3).collect();
    if let Some(mask_entry) = &manifest.mask {
        let mask_path = resolve(mask_entry)?;
        if mask_path.is_file() {
            let (mw, mh, mask) = masks::read_binary_png(&mask_path)?;
            size_must_match(&mask_path, width, height, mw, mh)
                .map_err(|_| mismatch(&mask_path, mw, mh, width, height))?;
            for (v, m) in valid.iter_mut().zip(mask) {
                *v &= m;
            }
        }
    }
    // Absurd values (a corrupt map) would blow up the workspace bounds.
    for (v, p) in valid.iter_mut().zip(points) {
        if *v && p.iter().any(|c| c.abs() > 1.0e4) {
            *v = false;
        }
    }
    Ok(valid)
}

/// The manifest's labels plus one for every id of the label map it does not name,
/// sorted by id; risks must lie in [0, 1].
fn complete_labels(
    manifest: &Manifest,
    ids: &[u16],
    manifest_path: &Path,
) -> Result<Vec<Label>, SceneError> {
    let mut labels = manifest.labels.entries.clone();
    let mut named = vec![false; u16::MAX as usize + 1];
    for l in &labels {
        if std::mem::replace(&mut named[l.id as usize], true) {
            return Err(SceneError::format(
                manifest_path,
                format!(
                    "label id {} is named twice in labels.entries; each id once",
                    l.id
                ),
            ));
        }
    }
    for id in distinct_ids(ids) {
        if !named[id as usize] {
            labels.push(Label {
                id,
                name: format!("object {id}"),
                role: None,
                risk: None,
            });
        }
    }
    labels.sort_by_key(|l| l.id);
    for l in &labels {
        if let Some(r) = l.risk
            && !(0.0..=1.0).contains(&r)
        {
            return Err(SceneError::format(
                manifest_path,
                format!("label {:?} has risk {r}, must be within [0, 1]", l.name),
            ));
        }
    }
    Ok(labels)
}

fn size_must_match(
    path: &Path,
    want_w: usize,
    want_h: usize,
    w: usize,
    h: usize,
) -> Result<(), SceneError> {
    if (w, h) != (want_w, want_h) {
        return Err(mismatch(path, want_w, want_h, w, h));
    }
    Ok(())
}

fn read_labels(
    manifest: &Manifest,
    width: usize,
    height: usize,
    resolve: &dyn Fn(&str) -> Result<PathBuf, SceneError>,
) -> Result<LabelMap, SceneError> {
    let src = &manifest.labels;
    let mut map = LabelMap::empty(width, height);
    if let Some(entry) = &src.map {
        let path = resolve(entry)?;
        let m = masks::read_id_png(&path)?;
        if (m.width, m.height) != (width, height) {
            return Err(mismatch(&path, m.width, m.height, width, height));
        }
        map = m;
    }
    if let Some(entry) = &src.npy {
        let path = resolve(entry)?;
        let m = masks::read_npy_masks(&path, width, height)?;
        for (dst, id) in map.ids.iter_mut().zip(m.ids) {
            if id != 0 {
                *dst = id;
            }
        }
    }
    for mask in &src.masks {
        masks::apply_binary_png(&mut map, &resolve(&mask.file)?, mask.id)?;
    }
    Ok(map)
}

fn distinct_ids(ids: &[u16]) -> Vec<u16> {
    let mut seen = vec![false; u16::MAX as usize + 1];
    for &id in ids {
        seen[id as usize] = true;
    }
    (1..=u16::MAX).filter(|&i| seen[i as usize]).collect()
}
