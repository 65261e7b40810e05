//! Editor commands: everything a panel, a shortcut, a click or a headless script wants
//! done goes through [`EditorCommand`], applied in one place ([`apply_commands`]), so
//! the UI and scripts share one code path and every edit lands in the undo history.

use std::path::PathBuf;
use std::sync::Arc;

use bevy::prelude::*;

use super::state::{ColorMode, Edit, LandscapeMode, PlanState, Session, Tool, ViewSettings};
use crate::plan::Variant;
use crate::scene::{Annotation, Goal, HazardStroke, Role, Scene};

/// A request to change the editor's state.
#[derive(Message, Clone, Debug)]
pub enum EditorCommand {
    SelectObject(u16),
    /// Set the goal to a surface pixel/point; `add` keeps the other goals.
    SetGoal {
        goal: Goal,
        add: bool,
    },
    ClearGoals,
    /// Paint (or erase) hazard on point-map pixels.
    Paint {
        pixels: Vec<u32>,
        role: Role,
        risk: f32,
        erase: bool,
    },
    SetWeight {
        name: String,
        value: f32,
    },
    /// Replace the point-map filter settings (rebuilds the world).
    SetFilters(crate::scene::PointFilters),
    SetVariant(Variant),
    SetGoalIndex(usize),
    SetInstruction(String),
    SetLabel {
        id: u16,
        role: Option<Role>,
        risk: Option<f32>,
    },
    ReplaceAnnotation(Box<Annotation>, String),
    Undo,
    Redo,
    Save,
    /// Save the annotation to another file.
    SaveAs(PathBuf),
    LoadAnnotation(PathBuf),
    OpenScene(usize),
    NextScene,
    PreviousScene,
    SetTool(Tool),
    SetColorMode(ColorMode),
    SetLandscape(LandscapeMode),
    SetFrame(usize),
    TogglePlay,
    /// Keep the current plan on screen beside new ones.
    PinPlan,
    /// Make pinned plan `i` current (its weights, variant and goal).
    MakeCurrent(usize),
    ClearPinned,
}

/// Loads scene `index` of the session.
pub fn open_scene(session: &mut Session, edit: &mut Edit, plan: &mut PlanState, index: usize) {
    let Some(path) = session.paths.get(index).cloned() else {
        return;
    };
    // Unsaved edits of the scene being left are kept in its autosave (recovered when it
    // is opened again), never dropped.
    let mut kept = None;
    if edit.dirty
        && let Some(scene) = &session.scene
    {
        let auto = autosave_path(&scene.annotation_path);
        if let Ok(text) = serde_json::to_string_pretty(&edit.annotation)
            && crate::scene::annotation::write_atomic(&auto, text.as_bytes()).is_ok()
        {
            kept = Some(auto);
        }
    }
    session.current = index;
    session.generation += 1;
    *plan = PlanState::default();
    edit.history.clear();
    edit.dirty = false;
    edit.revision += 1;
    edit.goal_index = 0;
    match Scene::load(&path) {
        Ok(scene) => {
            let mut annotation = scene.annotation.clone();
            // Crash recovery: an autosave *newer* than the annotation file is recovered,
            // and says so; an older one (the file was saved since) is left alone, and
            // says that too.
            let auto = autosave_path(&scene.annotation_path);
            let newer = autosave_is_newer(&auto, &scene.annotation_path);
            edit.message = format!("opened {}", path.display());
            if edit.autosave
                && let Ok(text) = std::fs::read_to_string(&auto)
                && let Ok(recovered) = serde_json::from_str::<Annotation>(&text)
                && recovered.validate().is_ok()
                && recovered != annotation
            {
                if newer {
                    annotation = recovered;
                    edit.dirty = true;
                    edit.message = format!(
                        "recovered unsaved edits from {} (save to keep them, undo history starts here)",
                        auto.display()
                    );
                } else {
                    edit.message = format!(
                        "opened {}; an older autosave {} was not applied (the annotation was saved after it)",
                        path.display(),
                        auto.display()
                    );
                }
            }
            if let Some(k) = &kept {
                edit.message += &format!(
                    "; unsaved edits of the previous scene kept in {}",
                    k.display()
                );
            }
            edit.annotation = annotation;
            session.scene = Some(Arc::new(scene));
            session.load_error = None;
        }
        Err(e) => {
            session.scene = None;
            session.load_error = Some(e.to_string());
            edit.message = format!("cannot open scene: {e}");
        }
    }
}

/// Whether the autosave exists and was written after the annotation file (or the file
/// does not exist).
pub fn autosave_is_newer(auto: &std::path::Path, annotation: &std::path::Path) -> bool {
    let modified = |p: &std::path::Path| std::fs::metadata(p).and_then(|m| m.modified()).ok();
    match (modified(auto), modified(annotation)) {
        (Some(a), Some(f)) => a > f,
        (Some(_), None) => true,
        _ => false,
    }
}

/// Where unsaved edits are autosaved.
pub fn autosave_path(annotation: &std::path::Path) -> PathBuf {
    let name = annotation
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    annotation.with_file_name(format!(".{name}.autosave"))
}

/// Applies every pending command.
pub fn apply_commands(
    mut commands: MessageReader<EditorCommand>,
    mut session: ResMut<Session>,
    mut edit: ResMut<Edit>,
    mut view: ResMut<ViewSettings>,
    mut plan: ResMut<PlanState>,
) {
    for cmd in commands.read() {
        apply_one(cmd.clone(), &mut session, &mut edit, &mut view, &mut plan);
    }
}

fn apply_one(
    cmd: EditorCommand,
    session: &mut Session,
    edit: &mut Edit,
    view: &mut ViewSettings,
    plan: &mut PlanState,
) {
    let mut next = edit.annotation.clone();
    let what: &str = match cmd {
        EditorCommand::SelectObject(id) => {
            next.object = Some(id);
            "select object"
        }
        EditorCommand::SetGoal { goal, add } => {
            if !add {
                next.goals.clear();
            }
            next.goals.push(goal);
            if !add {
                edit.goal_index = 0;
            }
            "set goal"
        }
        EditorCommand::ClearGoals => {
            next.goals.clear();
            edit.goal_index = 0;
            "clear goals"
        }
        EditorCommand::Paint {
            pixels,
            role,
            risk,
            erase,
        } => {
            if pixels.is_empty() {
                return;
            }
            next.hazard_strokes.push(HazardStroke {
                role,
                risk,
                erase,
                pixels,
            });
            if erase { "erase paint" } else { "paint hazard" }
        }
        EditorCommand::SetWeight { name, value } => {
            if let Err(e) = next.weights.set(&name, value) {
                edit.message = e.to_string();
                return;
            }
            "change weight"
        }
        EditorCommand::SetFilters(f) => {
            if let Err(e) = f.validate() {
                edit.message = e;
                return;
            }
            next.filters = f;
            "change point filters"
        }
        EditorCommand::SetVariant(v) => {
            edit.variant = v;
            edit.revision += 1;
            return;
        }
        EditorCommand::SetGoalIndex(i) => {
            edit.goal_index = i.min(edit.annotation.goals.len().saturating_sub(1));
            edit.revision += 1;
            return;
        }
        EditorCommand::SetInstruction(text) => {
            next.instruction = text;
            "edit instruction"
        }
        EditorCommand::SetLabel { id, role, risk } => {
            let entry = next.label_overrides.entry(id).or_default();
            if role.is_some() {
                entry.role = role;
            }
            if let Some(r) = risk {
                entry.risk = Some(r.clamp(0.0, 1.0));
            }
            "edit label"
        }
        EditorCommand::ReplaceAnnotation(a, why) => {
            next = *a;
            edit.message = why;
            "load annotation"
        }
        EditorCommand::Undo | EditorCommand::Redo => {
            let undo = matches!(cmd, EditorCommand::Undo);
            let mut a = edit.annotation.clone();
            let done = if undo {
                edit.history.undo(&mut a)
            } else {
                edit.history.redo(&mut a)
            };
            edit.message = match (done, undo) {
                (Some(w), true) => format!("undid {w}"),
                (Some(w), false) => format!("redid {w}"),
                (None, true) => "nothing to undo".into(),
                (None, false) => "nothing to redo".into(),
            };
            edit.annotation = a;
            edit.dirty = true;
            edit.revision += 1;
            return;
        }
        EditorCommand::Save => {
            if let Some(scene) = &session.scene {
                save_to(edit, &scene.annotation_path.clone());
            }
            return;
        }
        EditorCommand::SaveAs(path) => {
            save_to(edit, &path);
            return;
        }
        EditorCommand::LoadAnnotation(path) => {
            match Annotation::load(&path) {
                Ok(a) => apply_one(
                    EditorCommand::ReplaceAnnotation(
                        Box::new(a),
                        format!("loaded {}", path.display()),
                    ),
                    session,
                    edit,
                    view,
                    plan,
                ),
                Err(e) => edit.message = e.to_string(),
            }
            return;
        }
        EditorCommand::OpenScene(i) => {
            open_scene(session, edit, plan, i);
            view.pinned.clear();
            return;
        }
        EditorCommand::NextScene => {
            let n = session.paths.len();
            if n > 1 {
                let i = (session.current + 1) % n;
                apply_one(EditorCommand::OpenScene(i), session, edit, view, plan);
            }
            return;
        }
        EditorCommand::PreviousScene => {
            let n = session.paths.len();
            if n > 1 {
                let i = (session.current + n - 1) % n;
                apply_one(EditorCommand::OpenScene(i), session, edit, view, plan);
            }
            return;
        }
        EditorCommand::SetTool(t) => {
            view.tool = t;
            return;
        }
        EditorCommand::SetColorMode(m) => {
            view.color_mode = m;
            return;
        }
        EditorCommand::SetLandscape(m) => {
            view.landscape = m;
            return;
        }
        EditorCommand::SetFrame(f) => {
            view.frame = f;
            view.playing = false;
            return;
        }
        EditorCommand::TogglePlay => {
            view.playing = !view.playing;
            view.play_time = 0.0;
            return;
        }
        EditorCommand::PinPlan => {
            if let Some(p) = &plan.plan {
                let color = crate::export::overview::palette_color(view.pinned.len());
                let name = format!("{} λ_safe={:.2}", p.variant, p.weights.safe);
                view.pinned.push(super::state::Pinned {
                    name,
                    plan: p.clone(),
                    color,
                    visible: true,
                });
            }
            return;
        }
        EditorCommand::MakeCurrent(i) => {
            let Some(pinned) = view.pinned.get(i).cloned() else {
                return;
            };
            edit.variant = pinned.plan.variant;
            edit.goal_index = pinned.plan.goal_index;
            next.weights = pinned.plan.weights;
            "use pinned plan's weights"
        }
        EditorCommand::ClearPinned => {
            view.pinned.clear();
            return;
        }
    };
    let mut current = edit.annotation.clone();
    if edit.history.apply(what, &mut current, next) {
        edit.annotation = current;
        edit.dirty = true;
        edit.revision += 1;
        edit.message = what.to_string();
    }
}

fn save_to(edit: &mut Edit, path: &std::path::Path) {
    match edit.annotation.save(path) {
        Ok(()) => {
            edit.dirty = false;
            let _ = std::fs::remove_file(autosave_path(path));
            edit.message = format!("saved {}", path.display());
        }
        Err(e) => edit.message = format!("save failed: {e}"),
    }
}

/// Writes unsaved edits to the autosave file every few seconds.
pub fn autosave(time: Res<Time>, session: Res<Session>, mut edit: ResMut<Edit>) {
    edit.autosave_timer += time.delta_secs();
    if edit.autosave_timer < 5.0 || !edit.dirty || !edit.autosave {
        return;
    }
    edit.autosave_timer = 0.0;
    if let Some(scene) = &session.scene {
        let path = autosave_path(&scene.annotation_path);
        if let Ok(text) = serde_json::to_string_pretty(&edit.annotation) {
            let _ = crate::scene::annotation::write_atomic(&path, text.as_bytes());
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn teaser_copy(root: &std::path::Path, name: &str) -> PathBuf {
        let src = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scenes/teaser");
        let dst = root.join(name);
        std::fs::create_dir_all(&dst).expect("mkdir");
        for e in std::fs::read_dir(&src).expect("read_dir").flatten() {
            std::fs::copy(e.path(), dst.join(e.file_name())).expect("copy");
        }
        dst
    }

    fn session(paths: Vec<PathBuf>) -> (Session, Edit, PlanState) {
        let session = Session {
            paths,
            current: 0,
            scene: None,
            load_error: None,
            generation: 0,
        };
        let edit = Edit {
            autosave: true,
            ..Default::default()
        };
        (session, edit, PlanState::default())
    }

    /// An autosave older than the annotation file is not applied; a newer one is; the
    /// unsaved edits of a scene being left are kept in its autosave.
    #[test]
    fn autosaves_recover_only_newer_work_and_scene_switches_keep_edits() {
        let dir = crate::scratch::tempdir().expect("tmp");
        let a = teaser_copy(dir.path(), "a");
        let b = teaser_copy(dir.path(), "b");
        let ann_path = a.join("annotation.json");
        let auto = autosave_path(&ann_path);
        let mut stale = Annotation::load(&ann_path).expect("annotation");
        stale.instruction = "stale autosave".into();
        std::fs::write(&auto, serde_json::to_string(&stale).expect("json")).expect("write");
        // The annotation saved after the autosave.
        std::thread::sleep(std::time::Duration::from_millis(20));
        let saved = std::fs::read_to_string(&ann_path).expect("read");
        std::fs::write(&ann_path, saved).expect("touch");
        let (mut s, mut e, mut p) = session(vec![a.clone(), b.clone()]);
        open_scene(&mut s, &mut e, &mut p, 0);
        assert_ne!(e.annotation.instruction, "stale autosave", "{}", e.message);
        assert!(e.message.contains("older autosave"), "{}", e.message);

        // A newer autosave is recovered.
        std::thread::sleep(std::time::Duration::from_millis(20));
        stale.instruction = "newer autosave".into();
        std::fs::write(&auto, serde_json::to_string(&stale).expect("json")).expect("write");
        open_scene(&mut s, &mut e, &mut p, 0);
        assert_eq!(e.annotation.instruction, "newer autosave");
        assert!(e.dirty);

        // Switching to b keeps a's unsaved edits in a's autosave.
        e.annotation.instruction = "unsaved edit".into();
        open_scene(&mut s, &mut e, &mut p, 1);
        let kept: Annotation =
            serde_json::from_str(&std::fs::read_to_string(&auto).expect("autosave")).expect("json");
        assert_eq!(kept.instruction, "unsaved edit");
        assert!(e.message.contains("kept in"), "{}", e.message);
    }
}
