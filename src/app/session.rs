//! The open scene and its annotation file ([`SessionCommand`]): switching scenes,
//! loading, saving, autosaving, quitting and the answers to the editor's prompts; and
//! [`SessionPlugin`], which holds the session and applies every command queue in
//! [`EditorSystems::Commands`].

use std::path::PathBuf;
use std::sync::Arc;

use bevy::prelude::*;

use super::edit_commands::{self, EditCommand, apply_edit};
use super::schedule::EditorSystems;
use super::segmenting::{self, SegmentCommand};
use super::state::{
    Edit, PlanState, Prompt, SegmentCache, SegmentTool, Session, UiLayout, ViewSettings,
};
use super::task_commands::{self, TaskCommand};
use super::tracks_view::TracksOverlay;
use super::view_commands::{self, ViewCommand};
use crate::editing::annotation_file::{OpenAnnotation, RecoveryChoice, SaveError};
use crate::editing::label_edit::SceneLabels;
use crate::scene::{Annotation, Scene};

/// The open scene and its annotation file: switching scenes, loading, saving,
/// autosaving, quitting, and the answers to the editor's prompts.
#[derive(Message, Clone, Debug)]
pub enum SessionCommand {
    /// Save to the open file; asks first (a [`Prompt::Conflict`]) when the file changed
    /// on disk since it was opened.
    Save,
    /// Save, then exit once the file is written (not before; not at all if it fails).
    SaveAndQuit,
    /// Exit, dropping unsaved edits and this editor's autosave of them.
    QuitWithoutSaving,
    /// Write the autosave now (what the 5-second timer does; headless scripts use it).
    Autosave,
    /// Save the annotation to another file.
    SaveAs(PathBuf),
    /// Answer a [`Prompt::Recover`].
    ResolveRecovery(RecoveryChoice),
    /// Answer a [`Prompt::Conflict`].
    ResolveConflict(ConflictChoice),
    LoadAnnotation(PathBuf),
    OpenScene(usize),
    NextScene,
    PreviousScene,
}

/// The answers to a [`Prompt::Conflict`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ConflictChoice {
    /// Write this editor's annotation over the file on disk.
    Overwrite,
    /// Leave the file as it is; write this editor's annotation beside it
    /// (`NAME.mine-N.json`).
    SaveCopy,
    Cancel,
}

/// Loads scene `index` of the session.
pub fn open_scene(session: &mut Session, edit: &mut Edit, plan: &mut PlanState, index: usize) {
    let Some(path) = session.paths.get(index).cloned() else {
        return;
    };
    // Unsaved edits of the scene being left are kept in its autosave (offered when it
    // is opened again), never dropped.
    let mut kept = None;
    if edit.dirty
        && let Some(file) = &mut edit.file
        && file.autosave(&edit.annotation).is_ok()
    {
        kept = Some(file.autosave_path());
    }
    session.current = index;
    session.scene_generation += 1;
    session.opened += 1;
    *plan = PlanState::default();
    edit.history.clear();
    edit.dirty = false;
    edit.annotation_revision += 1;
    edit.goal_index = 0;
    edit.prompt = None;
    match Scene::load(&path) {
        Ok(scene) => {
            let file = OpenAnnotation::open(&scene.annotation_path);
            edit.message = format!("opened {}", path.display());
            // Crash recovery: an autosave *newer* than the annotation file is offered
            // (recover / discard / keep both), never applied silently; an older one (the
            // file was saved since) is left alone, and the status line says so.
            if edit.autosave {
                if let Some(r) = file.recovery(&scene.annotation) {
                    edit.message = format!(
                        "found unsaved edits in {}: recover, discard or keep both?",
                        r.autosave.display()
                    );
                    edit.prompt = Some(Prompt::Recover(Box::new(r)));
                } else if file.has_stale_autosave() {
                    edit.message = format!(
                        "opened {}; an older autosave {} was not applied (the annotation was saved after it)",
                        path.display(),
                        file.autosave_path().display()
                    );
                }
            }
            if let Some(k) = &kept {
                edit.message += &format!(
                    "; unsaved edits of the previous scene kept in {}",
                    k.display()
                );
            }
            edit.annotation = scene.annotation.clone();
            edit.file = Some(file);
            let labels = Arc::new(SceneLabels::of(&scene));
            edit.labels = Some(labels.clone());
            session.scene_labels = Some(labels);
            session.scene = Some(Arc::new(scene));
            session.load_error = None;
        }
        Err(e) => {
            session.scene = None;
            session.scene_labels = None;
            edit.labels = None;
            session.load_error = Some(e.to_string());
            edit.file = None;
            edit.message = format!("cannot open scene: {e}");
        }
    }
}

/// Applies [`SessionCommand`]s. Exits are written only after the save they wait for
/// has succeeded.
pub fn apply_session_commands(
    mut commands: MessageReader<SessionCommand>,
    mut session: ResMut<Session>,
    mut edit: ResMut<Edit>,
    mut view: ResMut<ViewSettings>,
    mut plan: ResMut<PlanState>,
    mut exit: MessageWriter<AppExit>,
) {
    for cmd in commands.read() {
        if !apply_file_command(cmd, &mut edit, &mut exit) {
            apply_scene_command(cmd.clone(), &mut session, &mut edit, &mut view, &mut plan);
        }
    }
}

/// Saving, autosaving, quitting and the answers to prompts; `false` for the scene
/// commands.
fn apply_file_command(
    cmd: &SessionCommand,
    edit: &mut Edit,
    exit: &mut MessageWriter<AppExit>,
) -> bool {
    match cmd {
        SessionCommand::Save => {
            save_open_file(edit, false, false, exit);
        }
        SessionCommand::SaveAndQuit => {
            save_open_file(edit, false, true, exit);
        }
        SessionCommand::QuitWithoutSaving => {
            // Discarded edits must not be offered again on the next open.
            if let Some(file) = &mut edit.file {
                file.remove_own_autosave();
            }
            exit.write(AppExit::Success);
        }
        SessionCommand::Autosave => write_autosave(edit),
        SessionCommand::SaveAs(path) => match edit.annotation.save(path) {
            Ok(()) => edit.message = format!("saved a copy as {}", path.display()),
            Err(e) => edit.fail(format!("save failed: {e}")),
        },
        SessionCommand::ResolveRecovery(choice) => {
            let (Some(Prompt::Recover(r)), Some(file)) = (edit.prompt.take(), &mut edit.file)
            else {
                return true;
            };
            match file.resolve(*r, *choice, edit.annotation.clone()) {
                Ok((annotation, dirty, message)) => {
                    edit.annotation = annotation;
                    edit.dirty = dirty;
                    edit.history.clear();
                    edit.annotation_revision += 1;
                    edit.message = message;
                }
                Err(e) => edit.fail(format!("could not keep both: {e}")),
            }
        }
        SessionCommand::ResolveConflict(choice) => {
            let Some(Prompt::Conflict { then_quit }) = edit.prompt.take() else {
                return true;
            };
            match choice {
                ConflictChoice::Overwrite => save_open_file(edit, true, then_quit, exit),
                ConflictChoice::SaveCopy => {
                    let Some(file) = &edit.file else { return true };
                    match file.save_copy(&edit.annotation, "mine") {
                        Ok(p) => {
                            edit.message = format!(
                                "the file on disk was left as it is; yours is saved as {} (still unsaved here)",
                                p.display()
                            )
                        }
                        Err(e) => edit.fail(format!("save failed: {e}")),
                    }
                }
                ConflictChoice::Cancel => edit.message = "not saved".into(),
            }
        }
        _ => return false,
    }
    true
}

/// Saves to the open file (asking first when it changed on disk, unless `overwrite`),
/// then exits if `then_quit` and the save succeeded.
fn save_open_file(
    edit: &mut Edit,
    overwrite: bool,
    then_quit: bool,
    exit: &mut MessageWriter<AppExit>,
) {
    let Some(file) = &mut edit.file else {
        if then_quit {
            exit.write(AppExit::Success);
        }
        return;
    };
    match file.save(&edit.annotation, overwrite) {
        Ok(()) => {
            edit.dirty = false;
            edit.message = format!("saved {}", file.path.display());
            if then_quit {
                exit.write(AppExit::Success);
            }
        }
        Err(e @ SaveError::ChangedOnDisk { .. }) => {
            edit.message = e.to_string();
            edit.prompt = Some(Prompt::Conflict { then_quit });
        }
        Err(e) => edit.fail(if then_quit {
            format!("save failed, not quitting: {e}")
        } else {
            format!("save failed: {e}")
        }),
    }
}

/// Writes unsaved edits to the open file's autosave.
fn write_autosave(edit: &mut Edit) {
    if !edit.dirty {
        return;
    }
    if let Some(file) = &mut edit.file
        && let Err(e) = file.autosave(&edit.annotation)
    {
        edit.fail(format!("autosave failed: {e}"));
    }
}

/// Scene switching and loading an annotation (an undoable replacement).
fn apply_scene_command(
    cmd: SessionCommand,
    session: &mut Session,
    edit: &mut Edit,
    view: &mut ViewSettings,
    plan: &mut PlanState,
) {
    let n = session.paths.len();
    let open = match cmd {
        SessionCommand::OpenScene(i) => Some(i),
        SessionCommand::NextScene if n > 1 => Some((session.current + 1) % n),
        SessionCommand::PreviousScene if n > 1 => Some((session.current + n - 1) % n),
        _ => None,
    };
    if let Some(i) = open {
        open_scene(session, edit, plan, i);
        view.pinned.clear();
        return;
    }
    if let SessionCommand::LoadAnnotation(path) = cmd {
        match Annotation::load(&path) {
            Ok(a) => {
                let why = format!("loaded {}", path.display());
                apply_edit(EditCommand::ReplaceAnnotation(Box::new(a), why), edit, view);
            }
            Err(e) => edit.fail(e.to_string()),
        }
    }
}

/// Writes unsaved edits to the autosave file every few seconds.
pub fn autosave(time: Res<Time>, mut edit: ResMut<Edit>) {
    edit.autosave_timer += time.delta_secs();
    if edit.autosave_timer < 5.0 || !edit.dirty || !edit.autosave {
        return;
    }
    edit.autosave_timer = 0.0;
    write_autosave(&mut edit);
}

/// The open scene, the annotation being edited and every command queue, applied in
/// [`EditorSystems::Commands`]; autosave.
pub struct SessionPlugin {
    pub scenes: Vec<PathBuf>,
    pub autosave: bool,
    pub tracks: Option<TracksOverlay>,
}

impl Plugin for SessionPlugin {
    fn build(&self, app: &mut App) {
        let mut session = Session {
            paths: self.scenes.clone(),
            current: 0,
            scene: None,
            load_error: None,
            scene_generation: 0,
            opened: 0,
            scene_labels: None,
            statuses: Default::default(),
        };
        let mut edit = Edit::default();
        let mut plan = PlanState::default();
        edit.autosave = self.autosave;
        match &self.tracks {
            Some(t) => {
                edit.annotation = t.scene.annotation.clone();
                edit.message = "video editing session: source (blue) vs edited (green)".into();
                let labels = Arc::new(crate::editing::label_edit::SceneLabels::of(&t.scene));
                edit.labels = Some(labels.clone());
                session.scene_labels = Some(labels);
                session.scene = Some(t.scene.clone());
                session.scene_generation = 1;
                session.opened = 1;
                edit.autosave = false;
                edit.file = Some(crate::editing::annotation_file::OpenAnnotation::open(
                    &t.scene.annotation_path,
                ));
                app.insert_resource(t.clone());
            }
            None => open_scene(&mut session, &mut edit, &mut plan, 0),
        }
        app.insert_resource(session)
            .insert_resource(edit)
            .insert_resource(plan);
        add_session_commands(app);
    }
}

/// The session's resources, command queues and command systems (after its [`Session`],
/// [`Edit`] and [`PlanState`]): what [`SessionPlugin`] adds, and what its tests run.
fn add_session_commands(app: &mut App) {
    app.init_resource::<ViewSettings>()
        .init_resource::<UiLayout>()
        .init_resource::<SegmentCache>()
        .init_resource::<SegmentTool>()
        .add_message::<SessionCommand>()
        .add_message::<EditCommand>()
        .add_message::<ViewCommand>()
        .add_message::<TaskCommand>()
        .add_message::<SegmentCommand>()
        .add_systems(
            Update,
            (
                apply_session_commands,
                segmenting::prepare_segment_index,
                segmenting::apply_segment_commands,
                edit_commands::apply_edit_commands,
                edit_commands::sync_scene_labels,
                view_commands::apply_view_commands,
                task_commands::apply_task_commands,
                autosave,
            )
                .chain()
                .in_set(EditorSystems::Commands),
        );
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::app::edit_commands::LabelCommand;
    use crate::plan::Variant;
    use crate::scene::Role;

    fn teaser_copy(root: &std::path::Path, name: &str) -> PathBuf {
        let src = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scenes/teaser");
        let dst = root.join(name);
        std::fs::create_dir_all(&dst).expect("mkdir");
        for e in std::fs::read_dir(&src).expect("read_dir").flatten() {
            std::fs::copy(e.path(), dst.join(e.file_name())).expect("copy");
        }
        dst
    }

    /// An app with the session's command systems as the editor wires them (and what
    /// other plugins give them: the task pool, time, the sweep and VLM state), no window
    /// or GPU.
    fn command_app() -> App {
        let (session, edit, plan) = session(Vec::new());
        app_with(session, edit, plan)
    }

    /// [`command_app`] with `scene` open, as the editor opens it.
    fn scene_app(scene: PathBuf) -> App {
        let (mut session, mut edit, mut plan) = session(vec![scene]);
        edit.autosave = false;
        open_scene(&mut session, &mut edit, &mut plan, 0);
        assert!(session.scene.is_some(), "{}", edit.message);
        app_with(session, edit, plan)
    }

    fn app_with(session: Session, edit: Edit, plan: PlanState) -> App {
        let mut app = App::new();
        app.add_plugins(bevy::app::TaskPoolPlugin::default())
            .init_resource::<Time>()
            .init_resource::<crate::app::sweep::Sweep>()
            .init_resource::<crate::app::vlm_roles::VlmRoles>()
            .add_message::<AppExit>()
            .insert_resource(session)
            .insert_resource(edit)
            .insert_resource(plan);
        add_session_commands(&mut app);
        app
    }

    #[test]
    fn undo_and_redo_with_empty_history_leave_the_annotation_clean() {
        let mut app = command_app();
        app.world_mut().write_message(EditCommand::Undo);
        app.world_mut().write_message(EditCommand::Redo);
        app.update();
        let edit = app.world().resource::<Edit>();
        assert!(!edit.dirty);
        assert_eq!(edit.annotation_revision, 0);
        assert!(!edit.history.can_redo());
    }

    #[test]
    fn an_edit_is_undoable_and_a_view_command_is_not_an_edit() {
        let mut app = command_app();
        app.world_mut().write_message(EditCommand::SetInstruction(
            "put the cup on the shelf".into(),
        ));
        app.world_mut().write_message(ViewCommand::Brush {
            radius_px: 900.0,
            role: Role::SafetyBuffer,
            risk: 0.4,
        });
        app.world_mut()
            .write_message(ViewCommand::ShowPanels(false));
        app.update();
        let edit = app.world().resource::<Edit>();
        assert!(edit.dirty);
        assert_eq!(edit.annotation_revision, 1);
        assert_eq!(edit.annotation.instruction, "put the cup on the shelf");
        let view = app.world().resource::<ViewSettings>();
        assert_eq!(view.brush_radius_px, 200.0, "clamped to the slider's range");
        assert_eq!(view.paint_role, Role::SafetyBuffer);
        assert!(app.world().resource::<UiLayout>().hidden);
        app.world_mut().write_message(EditCommand::Undo);
        app.update();
        let edit = app.world().resource::<Edit>();
        assert_eq!(edit.annotation.instruction, "");
        assert_eq!(
            edit.annotation_revision, 2,
            "an undo is a new revision to plan"
        );
    }

    #[test]
    fn plan_choices_replan_without_entering_the_history() {
        let mut app = command_app();
        app.world_mut()
            .write_message(EditCommand::SetVariant(Variant::NoSafety));
        app.world_mut().write_message(ViewCommand::TogglePlay);
        app.update();
        let edit = app.world().resource::<Edit>();
        assert_eq!(edit.variant, Variant::NoSafety);
        assert_eq!(edit.annotation_revision, 1, "a new variant is planned");
        assert!(!edit.dirty, "a variant is not an annotation edit");
        assert!(app.world().resource::<ViewSettings>().playing);
        app.world_mut().write_message(EditCommand::Undo);
        app.world_mut().write_message(ViewCommand::Frame(3));
        app.update();
        let edit = app.world().resource::<Edit>();
        assert_eq!(edit.variant, Variant::NoSafety, "nothing to undo");
        assert_eq!(edit.annotation_revision, 1);
        let view = app.world().resource::<ViewSettings>();
        assert_eq!(view.frame, 3);
        assert!(!view.playing, "choosing a frame stops playback");
    }

    fn session(paths: Vec<PathBuf>) -> (Session, Edit, PlanState) {
        let session = Session {
            paths,
            current: 0,
            scene: None,
            load_error: None,
            scene_generation: 0,
            opened: 0,
            scene_labels: None,
            statuses: Default::default(),
        };
        let edit = Edit {
            autosave: true,
            ..Default::default()
        };
        (session, edit, PlanState::default())
    }

    /// An autosave older than the annotation file is not offered; a newer one is asked
    /// about (recover / discard / keep both), never applied silently; the unsaved edits
    /// of a scene being left are kept in its autosave.
    #[test]
    fn autosaves_are_asked_about_only_when_newer_and_scene_switches_keep_edits() {
        use crate::editing::annotation_file::autosave_path;
        let dir = crate::scratch::tempdir().expect("tmp");
        let a = teaser_copy(dir.path(), "a");
        let b = teaser_copy(dir.path(), "b");
        let ann_path = a.join("annotation.json");
        let auto = autosave_path(&ann_path);
        let mut stale = Annotation::load(&ann_path).expect("annotation");
        stale.instruction = "stale autosave".into();
        std::fs::write(&auto, serde_json::to_string(&stale).expect("json")).expect("write");
        // The annotation saved after the autosave (times set, not waited for).
        let now = std::time::SystemTime::now();
        let at = |p: &std::path::Path, t: std::time::SystemTime| {
            std::fs::File::options()
                .write(true)
                .open(p)
                .and_then(|f| f.set_modified(t))
                .expect("set mtime");
        };
        at(&auto, now - std::time::Duration::from_secs(60));
        at(&ann_path, now - std::time::Duration::from_secs(30));
        let (mut s, mut e, mut p) = session(vec![a.clone(), b.clone()]);
        open_scene(&mut s, &mut e, &mut p, 0);
        assert_ne!(e.annotation.instruction, "stale autosave", "{}", e.message);
        assert!(e.message.contains("older autosave"), "{}", e.message);
        assert!(e.prompt.is_none());

        // A newer autosave is offered, not applied.
        stale.instruction = "newer autosave".into();
        std::fs::write(&auto, serde_json::to_string(&stale).expect("json")).expect("write");
        at(&auto, now);
        open_scene(&mut s, &mut e, &mut p, 0);
        assert_ne!(e.annotation.instruction, "newer autosave");
        assert!(
            matches!(e.prompt, Some(Prompt::Recover(_))),
            "{}",
            e.message
        );
        assert!(!e.dirty);

        // Switching to b keeps a's unsaved edits in a's autosave.
        e.annotation.instruction = "unsaved edit".into();
        e.dirty = true;
        open_scene(&mut s, &mut e, &mut p, 1);
        let kept: Annotation =
            serde_json::from_str(&std::fs::read_to_string(&auto).expect("autosave")).expect("json");
        assert_eq!(kept.instruction, "unsaved edit");
        assert!(e.message.contains("kept in"), "{}", e.message);
        assert!(e.prompt.is_none(), "b has no autosave");
    }

    fn via(x: f32) -> crate::scene::ViaPoint {
        crate::scene::ViaPoint {
            pixel: None,
            point: Some([x, 0.1, 1.5]),
            height_m: 0.03,
        }
    }

    fn send(app: &mut App, cmd: EditCommand) -> &Edit {
        app.world_mut().write_message(cmd);
        app.update();
        app.world().resource::<Edit>()
    }

    /// A path drag's updates are planned (the preview) but not recorded; its release is
    /// one edit, undone in one step back to before the drag; a release where the drag
    /// started records nothing.
    #[test]
    fn a_drag_is_previewed_then_recorded_once_at_its_release() {
        let mut app = command_app();
        let drag = |vias: Vec<crate::scene::ViaPoint>, preview| EditCommand::SetVias {
            vias,
            preview,
            what: "drag path",
        };
        for x in [0.1, 0.2, 0.3] {
            let edit = send(&mut app, drag(vec![via(x)], true));
            assert_eq!(
                edit.planned().via_points,
                vec![via(x)],
                "the preview is planned"
            );
            assert!(edit.annotation.via_points.is_empty() && !edit.dirty);
        }
        let edit = send(&mut app, drag(vec![via(0.4)], false));
        assert!(edit.preview.is_none());
        assert_eq!(edit.annotation.via_points, vec![via(0.4)]);
        assert!(edit.dirty);
        let edit = send(&mut app, EditCommand::Undo);
        assert!(
            edit.annotation.via_points.is_empty(),
            "one undo goes back to before the drag, past its previews"
        );
        let edit = send(&mut app, EditCommand::Redo);
        assert_eq!(edit.annotation.via_points, vec![via(0.4)]);

        // A drag released where it started: the preview ends, nothing is recorded.
        send(&mut app, drag(vec![via(0.4), via(0.5)], true));
        let edit = send(&mut app, drag(vec![via(0.4)], false));
        assert!(edit.preview.is_none());
        assert_eq!(edit.planned().via_points, vec![via(0.4)]);
        let edit = send(&mut app, EditCommand::Undo);
        assert!(
            edit.annotation.via_points.is_empty(),
            "the undo undid the first drag: the second recorded nothing"
        );
    }

    /// Label edits are undone with the annotation they changed: renaming, deleting the
    /// object's label (no object then, its role override gone) and merging it into
    /// another (the object follows), each undone to the labels and annotation before.
    #[test]
    fn label_edits_and_their_side_effects_are_undone_together() {
        let dir = crate::scratch::tempdir().expect("tmp");
        let mut app = scene_app(teaser_copy(dir.path(), "teaser"));
        let before = app.world().resource::<Edit>().snapshot();
        let object = before.annotation.object.expect("the teaser's object");
        let labels = || -> Vec<crate::scene::Label> {
            let edit = app.world().resource::<Edit>();
            edit.labels.as_ref().expect("labels").labels.clone()
        };
        let other = labels()
            .iter()
            .map(|l| l.id)
            .find(|&id| id != object)
            .expect("another label");
        let name_of = |edit: &Edit, id: u16| {
            let labels = &edit.labels.as_ref().expect("labels").labels;
            labels.iter().find(|l| l.id == id).map(|l| l.name.clone())
        };
        let old_name = name_of(app.world().resource::<Edit>(), other).expect("name");

        let rename = LabelCommand::Rename {
            id: other,
            name: "fruit bowl".into(),
        };
        let edit = send(&mut app, EditCommand::Label(rename));
        assert_eq!(name_of(edit, other).as_deref(), Some("fruit bowl"));
        let edit = send(&mut app, EditCommand::Undo);
        assert_eq!(name_of(edit, other), Some(old_name.clone()));
        let edit = send(&mut app, EditCommand::Redo);
        assert_eq!(name_of(edit, other).as_deref(), Some("fruit bowl"));
        send(&mut app, EditCommand::Undo);

        // A role override on the object's label, then the label deleted.
        let set = EditCommand::SetLabel {
            id: object,
            role: Some(Role::Obstacle),
            risk: Some(0.3),
        };
        let with_override = send(&mut app, set).snapshot();
        assert!(
            with_override
                .annotation
                .label_overrides
                .contains_key(&object)
        );
        let edit = send(&mut app, EditCommand::Label(LabelCommand::Delete(object)));
        assert_eq!(
            edit.annotation.object, None,
            "no object once its label is gone"
        );
        assert!(!edit.annotation.label_overrides.contains_key(&object));
        assert_eq!(name_of(edit, object), None);
        let map = &edit.labels.as_ref().expect("labels").map;
        assert!(!map.contains(&object), "its pixels are unlabelled");
        let edit = send(&mut app, EditCommand::Undo);
        assert_eq!(
            edit.snapshot(),
            with_override,
            "the delete undone, side effects too"
        );

        // Merged into another label: the object is that label now.
        let merge = LabelCommand::Merge {
            into: other,
            from: object,
        };
        let edit = send(&mut app, EditCommand::Label(merge));
        assert_eq!(edit.annotation.object, Some(other));
        assert!(!edit.annotation.label_overrides.contains_key(&object));
        let map = &edit.labels.as_ref().expect("labels").map;
        assert!(!map.contains(&object));
        let edit = send(&mut app, EditCommand::Undo);
        assert_eq!(
            edit.snapshot(),
            with_override,
            "the merge undone, side effects too"
        );
        let edit = send(&mut app, EditCommand::Undo);
        assert_eq!(edit.snapshot(), before);
    }
}
