//! The scene manifest `scene.json`: the project's own, versioned description of a scene
//! folder. It is designed so that a MoGe-2 `infer` output folder *is* a scene: with no
//! manifest, the loader reads `image.jpg`, `points.exr`, `mask.png` and `fov.json`; a
//! manifest only adds what MoGe does not write (labels, up, annotation, overrides).
//!
//! ```json
//! {
//!   "format": "optiworld-scene", "version": 1, "name": "teaser",
//!   "image": "image.jpg", "points": "points.exr", "mask": "mask.png", "fov": "fov.json",
//!   "labels": { "map": "labels.png", "entries": [ { "id": 1, "name": "cup of water" } ] },
//!   "up": [0.0, -0.87, -0.5], "annotation": "annotation.json"
//! }
//! ```
//!
//! Every path is relative to the scene folder and may not leave it.

use std::path::{Component, Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::SceneError;
use super::intrinsics::Intrinsics;
use super::labels::Label;

/// The `format` value of every manifest.
pub const MANIFEST_FORMAT: &str = "optiworld-scene";
/// The manifest version this build writes and the newest it reads.
pub const MANIFEST_VERSION: u32 = 1;
/// The manifest's file name inside a scene folder.
pub const MANIFEST_FILE: &str = "scene.json";
/// The label map label edits save into a scene folder (the editor's and `label`'s).
pub const EDITED_LABEL_MAP: &str = "labels.edited.png";

/// An RGB-D frame as the geometry source instead of a point map.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RgbdSource {
    /// 16-bit depth PNG.
    pub depth: String,
    /// Depth units per metre (TUM 5000, Redwood/Open3D 1000).
    pub depth_scale: f32,
    /// Open3D `PinholeCameraIntrinsic` JSON; alternatively set `intrinsics` in the manifest.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub intrinsics_json: Option<String>,
}

/// One binary mask PNG for one label id.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MaskFile {
    pub file: String,
    pub id: u16,
}

/// Where the per-pixel labels come from, and what each id means.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct LabelSource {
    /// Palettised or grey PNG of ids (SAM 2 `vos_inference.py` style).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub map: Option<String>,
    /// One binary PNG per label.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub masks: Vec<MaskFile>,
    /// NPY bool masks (N,H,W) (SAM 3 style); mask n is id n+1.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub npy: Option<String>,
    /// Names, roles and risks of the ids.
    #[serde(default)]
    pub entries: Vec<Label>,
}

/// The `scene.json` manifest.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    pub format: String,
    pub version: u32,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    /// First-frame colour image (JPEG or PNG).
    #[serde(default = "default_image")]
    pub image: String,
    /// Metric point map EXR (MoGe layout). Absent when `rgbd` is given.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub points: Option<String>,
    /// RGB-D geometry source.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rgbd: Option<RgbdSource>,
    /// Validity mask PNG (0 = invalid).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mask: Option<String>,
    /// MoGe `fov.json`, used when `intrinsics` is absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fov: Option<String>,
    /// Pixel intrinsics (pixel centres at half-integers).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub intrinsics: Option<Intrinsics>,
    #[serde(default)]
    pub labels: LabelSource,
    /// Gravity-up direction in the scene frame; estimated when absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub up: Option<[f32; 3]>,
    /// The annotation file (written by the editor).
    #[serde(default = "default_annotation")]
    pub annotation: String,
    /// Extra obstacle geometry (PLY, scene frame).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub point_cloud: Option<String>,
}

fn default_image() -> String {
    "image.jpg".into()
}

fn default_annotation() -> String {
    "annotation.json".into()
}

impl Manifest {
    /// The implicit manifest of a MoGe `infer` folder.
    pub fn moge_default() -> Self {
        Self {
            format: MANIFEST_FORMAT.into(),
            version: MANIFEST_VERSION,
            name: None,
            image: default_image(),
            points: Some("points.exr".into()),
            rgbd: None,
            mask: Some("mask.png".into()),
            fov: Some("fov.json".into()),
            intrinsics: None,
            labels: LabelSource::default(),
            up: None,
            annotation: default_annotation(),
            point_cloud: None,
        }
    }

    /// Reads and checks a manifest file.
    pub fn load(path: &Path) -> Result<Self, SceneError> {
        let text = crate::files::read_text(path).map_err(|e| SceneError::io(path, e))?;
        let m: Manifest =
            serde_json::from_str(&text).map_err(|e| SceneError::json(path, "scene manifest", e))?;
        if m.format != MANIFEST_FORMAT {
            return Err(SceneError::format(
                path,
                format!("format is {:?}, expected {MANIFEST_FORMAT:?}", m.format),
            ));
        }
        if m.version == 0 || m.version > MANIFEST_VERSION {
            return Err(SceneError::format(
                path,
                format!(
                    "unsupported manifest version {} (this build reads 1..={MANIFEST_VERSION})",
                    m.version
                ),
            ));
        }
        let mut m = m;
        if m.points.is_none() && m.rgbd.is_none() {
            // A manifest beside a MoGe `infer` folder may only add labels: default to
            // the MoGe files present, as a folder without a manifest does.
            let dir = path.parent().unwrap_or(Path::new("."));
            if dir.join("points.exr").is_file() {
                m.points = Some("points.exr".into());
                if m.mask.is_none() && dir.join("mask.png").is_file() {
                    m.mask = Some("mask.png".into());
                }
                if m.fov.is_none() && m.intrinsics.is_none() && dir.join("fov.json").is_file() {
                    m.fov = Some("fov.json".into());
                }
            } else {
                return Err(SceneError::format(
                    path,
                    "manifest needs `points` or `rgbd` (and there is no MoGe points.exr beside it)",
                ));
            }
        }
        // The annotation is written by the editor and `label`: it may not be one of the
        // scene's inputs, the manifest, or the label map those save.
        m.check_output_name(path, "annotation", &m.annotation, None)?;
        if normal_name(&m.annotation) == EDITED_LABEL_MAP {
            return Err(SceneError::format(
                path,
                format!(
                    "annotation {:?} is the label map label edits save; name another file",
                    m.annotation
                ),
            ));
        }
        for l in &m.labels.entries {
            crate::scene::labels::check_name_length(&l.name).map_err(|e| {
                SceneError::format(path, format!("labels.entries id {}: {e}", l.id))
            })?;
        }
        if let Some(up) = m.up {
            let v = up.map(f64::from);
            let norm = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
            if !norm.is_finite() || up.iter().any(|c| !c.is_finite()) {
                return Err(SceneError::format(
                    path,
                    format!("`up` {up:?} is not a finite direction"),
                ));
            }
            if norm < 1e-6 {
                return Err(SceneError::format(
                    path,
                    format!(
                        "`up` {up:?} is zero: give the gravity-up direction, or leave it out to estimate it"
                    ),
                ));
            }
            // Normalised here (in f64) so that huge components cannot overflow later.
            m.up = Some(v.map(|c| (c / norm) as f32));
        }
        Ok(m)
    }

    /// The files the manifest names as inputs, with what each is (the annotation, an
    /// output of the editor and of `label`, is not among them).
    pub fn input_names(&self) -> Vec<(&'static str, &str)> {
        let mut names: Vec<(&'static str, &str)> = vec![("image", self.image.as_str())];
        names.extend(self.points.as_deref().map(|n| ("points", n)));
        names.extend(self.mask.as_deref().map(|n| ("mask", n)));
        names.extend(self.fov.as_deref().map(|n| ("fov", n)));
        names.extend(self.point_cloud.as_deref().map(|n| ("point_cloud", n)));
        names.extend(self.labels.map.as_deref().map(|n| ("labels.map", n)));
        names.extend(self.labels.npy.as_deref().map(|n| ("labels.npy", n)));
        names.extend(
            self.labels
                .masks
                .iter()
                .map(|f| ("labels.masks", f.file.as_str())),
        );
        if let Some(r) = &self.rgbd {
            names.push(("rgbd.depth", r.depth.as_str()));
            names.extend(
                r.intrinsics_json
                    .as_deref()
                    .map(|n| ("rgbd.intrinsics_json", n)),
            );
        }
        names
    }

    /// Refuses an output file name inside the scene folder that the manifest names as
    /// an input (or that is the manifest itself): `what` says which output it is.
    /// `except` names the one input role the output may replace (`labels.map`: the map an
    /// earlier label save wrote).
    pub fn check_output_name(
        &self,
        manifest_path: &Path,
        what: &str,
        name: &str,
        except: Option<&str>,
    ) -> Result<(), SceneError> {
        let key = normal_name(name);
        if key == MANIFEST_FILE {
            return Err(SceneError::format(
                manifest_path,
                format!(
                    "{what} {name:?} is the manifest itself; writing it would replace the \
                     scene's description: name another file"
                ),
            ));
        }
        for (role, input) in self.input_names() {
            if normal_name(input) == key && except != Some(role) {
                return Err(SceneError::format(
                    manifest_path,
                    format!(
                        "{what} {name:?} is also the scene's `{role}` input; writing it \
                         would replace that file: name another file"
                    ),
                ));
            }
        }
        Ok(())
    }

    /// Writes the manifest atomically.
    pub fn save(&self, path: &Path) -> Result<(), SceneError> {
        let text = serde_json::to_string_pretty(self)
            .map_err(|e| SceneError::format(path, format!("cannot serialise: {e}")))?;
        crate::files::write_atomic(path, text.as_bytes()).map_err(Into::into)
    }
}

/// A manifest entry by its names alone (`./a//b.png` is `a/b.png`), to compare entries.
fn normal_name(entry: &str) -> String {
    Path::new(entry)
        .components()
        .filter_map(|c| match c {
            Component::Normal(n) => Some(n.to_string_lossy().into_owned()),
            _ => None,
        })
        .collect::<Vec<_>>()
        .join("/")
}

/// Resolves a manifest entry inside `dir`, refusing absolute paths and `..`.
pub fn resolve_in(dir: &Path, manifest_path: &Path, entry: &str) -> Result<PathBuf, SceneError> {
    let rel = Path::new(entry);
    let escapes = rel.is_absolute()
        || rel.components().any(|c| {
            matches!(
                c,
                Component::ParentDir | Component::RootDir | Component::Prefix(_)
            )
        });
    if escapes || entry.is_empty() {
        return Err(SceneError::PathEscapes {
            path: manifest_path.to_path_buf(),
            entry: entry.to_string(),
        });
    }
    let path = dir.join(rel);
    confine(dir, &path)?;
    Ok(path)
}

/// Checks that `path`, if it exists, is a regular file inside `dir` once symbolic links
/// are resolved: a link out of the scene folder is refused (it would be read and
/// exported), and so are FIFOs, devices and folders (reading them hangs or never ends).
pub fn confine(dir: &Path, path: &Path) -> Result<(), SceneError> {
    let Ok(meta) = std::fs::metadata(path) else {
        // Absent (an annotation not saved yet): the reader reports it if it needs it.
        return Ok(());
    };
    let real = std::fs::canonicalize(path).map_err(|e| SceneError::io(path, e))?;
    let root = std::fs::canonicalize(dir).map_err(|e| SceneError::io(dir, e))?;
    if !real.starts_with(&root) {
        return Err(SceneError::format(
            path,
            format!(
                "resolves to {} outside the scene folder {} (a symbolic link?): copy the file into the folder",
                real.display(),
                root.display()
            ),
        ));
    }
    if !meta.is_file() {
        return Err(SceneError::format(
            path,
            "not a regular file (a folder, FIFO or device): scene files must be plain files",
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn escaping_paths_are_refused() {
        let dir = Path::new("/scenes/a");
        let m = Path::new("/scenes/a/scene.json");
        assert!(resolve_in(dir, m, "points.exr").is_ok());
        assert!(resolve_in(dir, m, "sub/points.exr").is_ok());
        assert!(matches!(
            resolve_in(dir, m, "../b/points.exr"),
            Err(SceneError::PathEscapes { .. })
        ));
        assert!(matches!(
            resolve_in(dir, m, "/etc/passwd"),
            Err(SceneError::PathEscapes { .. })
        ));
    }
}
