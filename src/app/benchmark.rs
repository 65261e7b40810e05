//! Benchmark annotation sessions (OptiBench-I2V style): per-example status and the
//! benchmark manifest (one JSONL line per example with its annotation).

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::SystemTime;

use crate::scene::{Annotation, Scene};

/// Whether an example is annotated and valid: object, goal and instruction set, and (for
/// the open scene) a plan found. Other scenes are judged from their saved annotation.
pub fn example_status(path: &Path, open: Option<(&Annotation, bool)>) -> bool {
    match open {
        Some((a, planned)) => a.is_complete() && planned,
        None => saved_status(path),
    }
}

fn saved_status(path: &Path) -> bool {
    Annotation::load(&path.join("annotation.json"))
        .map(|a| a.is_complete())
        .unwrap_or(false)
}

/// The saved status of the session's other scenes, read again only when a scene's
/// annotation.json changes (modification time and length): the scene list is drawn every
/// frame and used to parse every annotation each time.
#[derive(Default)]
pub struct StatusCache {
    entries: Mutex<HashMap<PathBuf, ((Option<SystemTime>, u64), bool)>>,
}

impl StatusCache {
    /// [`example_status`], from the cache where the file is unchanged.
    pub fn status(&self, path: &Path, open: Option<(&Annotation, bool)>) -> bool {
        if open.is_some() {
            return example_status(path, open);
        }
        let stamp = std::fs::metadata(path.join("annotation.json"))
            .map_or((None, 0), |m| (m.modified().ok(), m.len()));
        let Ok(mut entries) = self.entries.lock() else {
            return saved_status(path);
        };
        match entries.get(path) {
            Some((s, ok)) if *s == stamp => *ok,
            _ => {
                let ok = saved_status(path);
                entries.insert(path.to_path_buf(), (stamp, ok));
                ok
            }
        }
    }
}

/// Writes `manifest.jsonl`: one line per scene with its name, path, image and annotation.
pub fn write_manifest(paths: &[std::path::PathBuf], out: &Path) -> Result<usize, String> {
    let mut text = String::new();
    let mut n = 0;
    for p in paths {
        let line = match Scene::load(p) {
            Ok(scene) => serde_json::json!({
                "scene": scene.name,
                "path": p.display().to_string(),
                "image": scene.dir.join(&scene.manifest.image).display().to_string(),
                "width": scene.width,
                "height": scene.height,
                "object": scene.annotation.object.and_then(|o| scene.label(o)).map(|l| l.name.clone()),
                "complete": scene.annotation.is_complete(),
                "annotation": scene.annotation,
            }),
            Err(e) => {
                serde_json::json!({ "path": p.display().to_string(), "error": e.to_string() })
            }
        };
        text.push_str(&line.to_string());
        text.push('\n');
        n += 1;
    }
    crate::files::write_atomic(out, text.as_bytes()).map_err(|e| e.to_string())?;
    Ok(n)
}
