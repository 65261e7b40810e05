//! Editing a scene's labels — add a segment as a label, rename, delete, merge, paint
//! pixels in or out — and saving them as the scene's own label map: a 16-bit id PNG
//! (`labels.edited.png`, the format the importer reads) plus the entries in
//! `scene.json`, both written atomically. The files the scene was made from (image,
//! point map, masks given by SAM) are never touched: edits go to the project's own file,
//! and `scene.json` is only replaced when it is still what this scene was loaded from.

use std::path::{Path, PathBuf};

use crate::scene::manifest::{self, LabelSource, Manifest};
use crate::scene::{Annotation, Label, Role, Scene, SceneError};

/// The label map this tool writes into a scene folder.
pub use crate::scene::manifest::EDITED_LABEL_MAP;

/// Why a label edit was refused.
#[derive(Debug, thiserror::Error, PartialEq, Eq)]
pub enum LabelEditError {
    #[error("no label has id {0}")]
    NoSuchLabel(u16),
    #[error("a label needs a name")]
    EmptyName,
    #[error("{0}")]
    TooLong(String),
    #[error("the segment is empty: nothing grew from the clicked pixels")]
    EmptySegment,
    #[error("every label id is taken")]
    NoFreeId,
    #[error("a label cannot be merged into itself")]
    SameLabel,
}

/// A label's name as given: one line, trimmed.
fn clean_name(name: &str) -> Result<String, LabelEditError> {
    let name = name
        .chars()
        .map(|c| if c.is_control() { ' ' } else { c })
        .collect::<String>()
        .split_whitespace()
        .collect::<Vec<_>>()
        .join(" ");
    if name.is_empty() {
        return Err(LabelEditError::EmptyName);
    }
    crate::scene::labels::check_name_length(&name)
        .map_err(|e| LabelEditError::TooLong(e.to_string()))?;
    Ok(name)
}

/// A scene's labels as one value: the entries and the per-pixel id map (what a label
/// edit changes, and what the editor's undo history keeps).
#[derive(Clone, Debug, PartialEq)]
pub struct SceneLabels {
    /// Entries sorted by id.
    pub labels: Vec<Label>,
    /// Per-pixel ids, row-major (0 = unlabelled).
    pub map: Vec<u16>,
}

impl SceneLabels {
    /// The labels of `scene`.
    pub fn of(scene: &Scene) -> Self {
        Self {
            labels: scene.labels.clone(),
            map: scene.label_map.clone(),
        }
    }

    /// Writes these labels into `scene`.
    pub fn apply_to(&self, scene: &mut Scene) {
        scene.labels = self.labels.clone();
        scene.label_map = self.map.clone();
    }

    fn position(&self, id: u16) -> Result<usize, LabelEditError> {
        self.labels
            .iter()
            .position(|l| l.id == id)
            .ok_or(LabelEditError::NoSuchLabel(id))
    }

    /// Adds `pixels` as a new label named `name` (they leave whatever label they had) and
    /// returns its id: one more than the largest in use.
    pub fn add(&mut self, name: &str, pixels: &[u32]) -> Result<u16, LabelEditError> {
        self.add_with_role(name, pixels, None)
    }

    /// [`SceneLabels::add`] with a role set on the label (a proposed support is one,
    /// whatever its name says); `None` leaves the role to the rules.
    pub fn add_with_role(
        &mut self,
        name: &str,
        pixels: &[u32],
        role: Option<Role>,
    ) -> Result<u16, LabelEditError> {
        let name = clean_name(name)?;
        if pixels.is_empty() {
            return Err(LabelEditError::EmptySegment);
        }
        let top = self
            .labels
            .iter()
            .map(|l| l.id)
            .chain(self.map.iter().copied())
            .max()
            .unwrap_or(0);
        let id = top.checked_add(1).ok_or(LabelEditError::NoFreeId)?;
        self.labels.push(Label {
            id,
            name,
            role,
            risk: None,
        });
        self.labels.sort_by_key(|l| l.id);
        self.paint(id, pixels, false)?;
        Ok(id)
    }

    /// Renames label `id`; the role rules read the new name at once.
    pub fn rename(&mut self, id: u16, name: &str) -> Result<(), LabelEditError> {
        let name = clean_name(name)?;
        let k = self.position(id)?;
        self.labels[k].name = name;
        Ok(())
    }

    /// Deletes label `id`: its pixels become unlabelled.
    pub fn delete(&mut self, id: u16) -> Result<(), LabelEditError> {
        let k = self.position(id)?;
        self.labels.remove(k);
        for v in self.map.iter_mut().filter(|v| **v == id) {
            *v = 0;
        }
        Ok(())
    }

    /// Merges label `from` into `into`: its pixels join `into`, its entry goes.
    pub fn merge(&mut self, into: u16, from: u16) -> Result<(), LabelEditError> {
        if into == from {
            return Err(LabelEditError::SameLabel);
        }
        self.position(into)?;
        let k = self.position(from)?;
        self.labels.remove(k);
        for v in self.map.iter_mut().filter(|v| **v == from) {
            *v = into;
        }
        Ok(())
    }

    /// Paints `pixels` into label `id`, or (`erase`) out of it (they become unlabelled;
    /// pixels of other labels are left alone).
    pub fn paint(&mut self, id: u16, pixels: &[u32], erase: bool) -> Result<(), LabelEditError> {
        self.position(id)?;
        for &i in pixels {
            let Some(v) = self.map.get_mut(i as usize) else {
                continue;
            };
            if !erase {
                *v = id;
            } else if *v == id {
                *v = 0;
            }
        }
        Ok(())
    }
}

/// [`SceneLabels::add`] on a scene.
pub fn add_label(scene: &mut Scene, name: &str, pixels: &[u32]) -> Result<u16, LabelEditError> {
    edit(scene, |l| l.add(name, pixels))
}

/// [`SceneLabels::add_with_role`] on a scene.
pub fn add_label_with_role(
    scene: &mut Scene,
    name: &str,
    pixels: &[u32],
    role: Option<Role>,
) -> Result<u16, LabelEditError> {
    edit(scene, |l| l.add_with_role(name, pixels, role))
}

/// [`SceneLabels::rename`] on a scene.
pub fn rename_label(scene: &mut Scene, id: u16, name: &str) -> Result<(), LabelEditError> {
    edit(scene, |l| l.rename(id, name))
}

/// [`SceneLabels::delete`] on a scene.
pub fn delete_label(scene: &mut Scene, id: u16) -> Result<(), LabelEditError> {
    edit(scene, |l| l.delete(id))
}

/// [`SceneLabels::merge`] on a scene.
pub fn merge_labels(scene: &mut Scene, into: u16, from: u16) -> Result<(), LabelEditError> {
    edit(scene, |l| l.merge(into, from))
}

/// What deleting label `id` does to the annotation: it is no longer the object to move
/// (there is none until one is chosen) and its role override goes with it.
pub fn forget_label(annotation: &mut Annotation, id: u16) {
    if annotation.object == Some(id) {
        annotation.object = None;
    }
    annotation.label_overrides.remove(&id);
}

/// What merging label `from` into `into` does to the annotation: the object to move, if
/// it was `from`, is `into`; `from`'s role override goes (`into`'s stands).
pub fn merged_label(annotation: &mut Annotation, into: u16, from: u16) {
    if annotation.object == Some(from) {
        annotation.object = Some(into);
    }
    annotation.label_overrides.remove(&from);
}

/// Runs one edit on the scene's labels (each edit checks its arguments before it
/// changes anything, so on an error nothing has changed).
fn edit<T>(
    scene: &mut Scene,
    f: impl FnOnce(&mut SceneLabels) -> Result<T, LabelEditError>,
) -> Result<T, LabelEditError> {
    let mut labels = SceneLabels {
        labels: std::mem::take(&mut scene.labels),
        map: std::mem::take(&mut scene.label_map),
    };
    let result = f(&mut labels);
    scene.labels = labels.labels;
    scene.label_map = labels.map;
    result
}

/// Why the labels could not be saved.
#[derive(Debug, thiserror::Error)]
pub enum SaveLabelsError {
    #[error(
        "{path}: changed on disk since the scene was opened; reopen the scene (your label \
         edits are not saved)"
    )]
    ChangedOnDisk { path: PathBuf },
    #[error(transparent)]
    Scene(#[from] SceneError),
    #[error(transparent)]
    Write(#[from] crate::files::WriteError),
}

/// Saves the scene's labels into its folder: `labels.edited.png` (16-bit grey, one id per
/// pixel) and `scene.json` naming it with the entries. Refused when `scene.json` changed
/// on disk since the scene was loaded. Returns the manifest path.
pub fn save_labels(scene: &mut Scene) -> Result<PathBuf, SaveLabelsError> {
    let manifest_path = scene.dir.join(manifest::MANIFEST_FILE);
    manifest::confine(&scene.dir, &manifest_path)?;
    if manifest_path.exists() {
        let on_disk = Manifest::load(&manifest_path)?;
        if on_disk != scene.manifest {
            return Err(SaveLabelsError::ChangedOnDisk {
                path: manifest_path,
            });
        }
    }
    // The edited map may replace the map an earlier label save wrote, never a file the
    // manifest names as another input (its colour image, a SAM mask…).
    scene.manifest.check_output_name(
        &manifest_path,
        "the edited label map",
        EDITED_LABEL_MAP,
        Some("labels.map"),
    )?;
    let map_path = scene.dir.join(EDITED_LABEL_MAP);
    write_id_png(&map_path, scene.width, scene.height, &scene.label_map)?;
    let mut next = scene.manifest.clone();
    next.labels = LabelSource {
        map: Some(EDITED_LABEL_MAP.to_string()),
        masks: Vec::new(),
        npy: None,
        entries: scene.labels.clone(),
    };
    next.save(&manifest_path)?;
    scene.manifest = next;
    Ok(manifest_path)
}

/// A 16-bit grey PNG of ids, written atomically.
fn write_id_png(
    path: &Path,
    width: usize,
    height: usize,
    ids: &[u16],
) -> Result<(), SaveLabelsError> {
    crate::scene::masks::write_id_png(path, width, height, ids).map_err(Into::into)
}
