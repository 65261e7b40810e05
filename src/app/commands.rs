//! Editor commands: everything a panel, a shortcut, a click or a headless script wants
//! done is a message, one queue per kind, each applied by its own system: annotation
//! edits ([`EditCommand`], undoable, [`apply_edit_commands`]), the scene and its file
//! ([`SessionCommand`], [`apply_session_commands`]), how things are shown
//! ([`ViewCommand`]) and background tasks ([`TaskCommand`]). The UI and scripts share
//! one code path and every edit lands in the undo history.

use std::path::PathBuf;
use std::sync::Arc;

use bevy::prelude::*;

use super::state::{
    ColorMode, Edit, LandscapeMode, PlanState, Prompt, Session, Snapshot, Tool, ViewSettings,
};
use crate::editing::annotation_file::{OpenAnnotation, RecoveryChoice, SaveError};
use crate::editing::label_edit::SceneLabels;
use crate::editing::proposals;
use crate::editing::segment::{GrowOptions, SegmentIndex};
use crate::editing::slice::SliceQuantity;
use crate::plan::Variant;
use crate::scene::{Annotation, Goal, HazardStroke, Role, Scene};

/// A change of the annotation (undoable), of what is planned (variant, goal: they re-plan
/// but are not annotation edits), or undo/redo.
#[derive(Message, Clone, Debug)]
pub enum EditCommand {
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
    /// Make pinned plan `i` current (its weights, variant and goal).
    MakeCurrent(usize),
    /// An edit of the scene's labels (undoable with the annotation; saved to the scene).
    Label(LabelCommand),
    Undo,
    Redo,
}

/// Edits of the scene's labels.
#[derive(Clone, Debug)]
pub enum LabelCommand {
    /// Add pixels as a new label (the Segment tool's accept); `object` also makes it the
    /// object to move.
    Add {
        name: String,
        pixels: Arc<Vec<u32>>,
        object: bool,
    },
    /// Grow a segment from seed pixels and add it (a script's `segment` step).
    Segment {
        seeds: Vec<usize>,
        options: GrowOptions,
        name: String,
        object: bool,
    },
    /// Add every proposed support and object.
    Propose,
    Rename {
        id: u16,
        name: String,
    },
    Delete(u16),
    Merge {
        into: u16,
        from: u16,
    },
    /// Paint pixels into (or out of) a label.
    Paint {
        id: u16,
        pixels: Vec<u32>,
        erase: bool,
    },
}

/// The plane detection of the open scene, computed on first use (segmenting, proposing)
/// and kept until another scene opens.
#[derive(Resource, Default)]
pub struct SegmentCache {
    opened: u64,
    index: Option<Arc<SegmentIndex>>,
}

impl SegmentCache {
    /// The open scene's index.
    pub fn get(&mut self, session: &Session) -> Option<Arc<SegmentIndex>> {
        let scene = session.scene.as_ref()?;
        if self.opened != session.opened || self.index.is_none() {
            self.index = Some(Arc::new(SegmentIndex::new(scene)));
            self.opened = session.opened;
        }
        self.index.clone()
    }
}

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

/// A change of how the editor shows things: never part of the annotation, never undone.
#[derive(Message, Clone, Debug, PartialEq)]
pub enum ViewCommand {
    /// The hazard brush.
    Brush {
        radius_px: f32,
        role: Role,
        risk: f32,
    },
    /// What the landscape slice shows and its height above the start, metres.
    Slice {
        quantity: SliceQuantity,
        offset_m: f32,
    },
    /// Which path overlays are drawn.
    Overlays {
        seed: bool,
        frames: bool,
        path_by_speed: bool,
    },
    /// Show or hide pinned plan `index`.
    PinVisible {
        index: usize,
        visible: bool,
    },
    /// Show or hide the video-editing tracks (source and edited).
    ShowTracks(bool),
    /// Show or hide the side panels and the status bar (the 3D view fills the window).
    ShowPanels(bool),
    /// The tool a click in the 3D view uses.
    Tool(Tool),
    ColorMode(ColorMode),
    Landscape(LandscapeMode),
    /// Show frame `f` of the planned motion (stops playback).
    Frame(usize),
    TogglePlay,
    /// Keep the current plan on screen beside new ones.
    PinPlan,
    ClearPinned,
}

/// Settings and starts of the editor's background tasks besides planning.
#[derive(Message, Clone, Debug, PartialEq)]
pub enum TaskCommand {
    /// The weight sweep: which weight, from, to, steps.
    SweepSettings {
        name: String,
        start: f32,
        stop: f32,
        steps: usize,
    },
    /// Run the sweep on the current annotation.
    RunSweep,
    /// The VLM endpoint and model for role suggestions.
    VlmEndpoint { url: String, model: String },
    /// Ask the VLM for the labels' roles.
    AskVlm,
}

/// One message to any of the editor's command queues.
#[derive(Clone, Debug)]
pub enum Emit {
    Edit(EditCommand),
    Session(SessionCommand),
    View(ViewCommand),
    Task(TaskCommand),
    Camera(super::camera::CameraCommand),
    Export(super::ExportRequest),
}

/// The writers of every command queue: what panels and scripts send through.
#[derive(bevy::ecs::system::SystemParam)]
pub struct CommandWriters<'w> {
    pub edit: MessageWriter<'w, EditCommand>,
    pub session: MessageWriter<'w, SessionCommand>,
    pub view: MessageWriter<'w, ViewCommand>,
    pub task: MessageWriter<'w, TaskCommand>,
    pub camera: MessageWriter<'w, super::camera::CameraCommand>,
    pub export: MessageWriter<'w, super::ExportRequest>,
    pub segment: MessageWriter<'w, SegmentCommand>,
}

/// Settings of the Segment tool and the label brush (not edits: nothing is undone).
#[derive(Message, Clone, Debug)]
pub enum SegmentCommand {
    /// The name the segment will be accepted under.
    Name(String),
    /// How the segment grows (it regrows at once), and whether accepting it also makes
    /// it the object to move.
    Options {
        options: GrowOptions,
        as_object: bool,
    },
    /// Accept the segment as a label (then clear it).
    Accept,
    /// Drop the segment.
    Clear,
    /// The label the label brush paints into, and whether it erases.
    Brush { label: Option<u16>, erase: bool },
}

/// Applies [`SegmentCommand`]s.
pub fn apply_segment_commands(
    mut commands: MessageReader<SegmentCommand>,
    session: Res<Session>,
    mut segment: ResMut<super::state::SegmentTool>,
    mut segments: ResMut<SegmentCache>,
    mut edits: MessageWriter<EditCommand>,
) {
    for cmd in commands.read() {
        match cmd.clone() {
            SegmentCommand::Name(n) => segment.name = n,
            SegmentCommand::Options { options, as_object } => {
                segment.as_object = as_object;
                if options != segment.options {
                    segment.options = options;
                    if let Some(scene) = &session.scene {
                        super::tools::regrow(scene, &session, &mut segment, &mut segments);
                    }
                }
            }
            SegmentCommand::Accept => {
                if segment.pixels.is_empty() {
                    continue;
                }
                edits.write(EditCommand::Label(LabelCommand::Add {
                    name: segment.name.clone(),
                    pixels: segment.pixels.clone(),
                    object: segment.as_object,
                }));
                *segment = super::state::SegmentTool {
                    options: segment.options,
                    brush_label: segment.brush_label,
                    brush_erase: segment.brush_erase,
                    revision: segment.revision + 1,
                    ..Default::default()
                };
            }
            SegmentCommand::Clear => {
                segment.seeds.clear();
                segment.cuts.clear();
                segment.pixels = Arc::new(Vec::new());
                segment.revision += 1;
            }
            SegmentCommand::Brush { label, erase } => {
                segment.brush_label = label;
                segment.brush_erase = erase;
            }
        }
    }
}

impl CommandWriters<'_> {
    /// Sends `e` to its queue.
    pub fn send(&mut self, e: Emit) {
        match e {
            Emit::Edit(c) => {
                self.edit.write(c);
            }
            Emit::Session(c) => {
                self.session.write(c);
            }
            Emit::View(c) => {
                self.view.write(c);
            }
            Emit::Task(c) => {
                self.task.write(c);
            }
            Emit::Camera(c) => {
                self.camera.write(c);
            }
            Emit::Export(c) => {
                self.export.write(c);
            }
        }
    }
}

/// Applies [`ViewCommand`]s.
pub fn apply_view_commands(
    mut commands: MessageReader<ViewCommand>,
    mut view: ResMut<ViewSettings>,
    plan: Res<PlanState>,
    mut tracks: Option<ResMut<super::tracks_view::TracksOverlay>>,
    mut layout: ResMut<super::UiLayout>,
) {
    for cmd in commands.read() {
        match cmd.clone() {
            ViewCommand::Brush {
                radius_px,
                role,
                risk,
            } => {
                view.brush_radius_px = radius_px.clamp(2.0, 200.0);
                view.paint_role = role;
                view.paint_risk = risk.clamp(0.0, 1.0);
            }
            ViewCommand::Slice { quantity, offset_m } => {
                view.slice_quantity = quantity;
                view.slice_offset_m = offset_m;
            }
            ViewCommand::Overlays {
                seed,
                frames,
                path_by_speed,
            } => {
                view.show_seed = seed;
                view.show_frames = frames;
                view.path_by_speed = path_by_speed;
            }
            ViewCommand::PinVisible { index, visible } => {
                if let Some(pin) = view.pinned.get_mut(index) {
                    pin.visible = visible;
                }
            }
            ViewCommand::ShowTracks(show) => {
                if let Some(t) = tracks.as_deref_mut() {
                    t.show = show;
                }
            }
            ViewCommand::ShowPanels(show) => layout.hidden = !show,
            ViewCommand::Tool(t) => view.tool = t,
            ViewCommand::ColorMode(m) => view.color_mode = m,
            ViewCommand::Landscape(m) => view.landscape = m,
            ViewCommand::Frame(f) => {
                view.frame = f;
                view.playing = false;
            }
            ViewCommand::TogglePlay => {
                view.playing = !view.playing;
                view.play_time = 0.0;
            }
            ViewCommand::PinPlan => pin_plan(&mut view, &plan),
            ViewCommand::ClearPinned => view.pinned.clear(),
        }
    }
}

/// Keeps the current plan on screen in its own colour.
fn pin_plan(view: &mut ViewSettings, plan: &PlanState) {
    if let Some(p) = &plan.plan {
        let color = crate::export::overview::palette_color(view.pinned.len());
        let name = format!("{} λ_safe={:.2}", p.variant, p.weights.lambda_safe);
        view.pinned.push(super::state::Pinned {
            name,
            plan: p.clone(),
            color,
            visible: true,
        });
    }
}

/// Applies [`TaskCommand`]s (starting a sweep or a VLM request).
pub fn apply_task_commands(
    mut commands: MessageReader<TaskCommand>,
    session: Res<Session>,
    edit: Res<Edit>,
    mut sweep: ResMut<super::sweep::Sweep>,
    mut vlm: ResMut<super::vlm_roles::VlmRoles>,
) {
    for cmd in commands.read() {
        match cmd.clone() {
            TaskCommand::SweepSettings {
                name,
                start,
                stop,
                steps,
            } => {
                sweep.name = name;
                sweep.start = start;
                sweep.stop = stop;
                sweep.steps = steps.clamp(1, 12);
            }
            TaskCommand::RunSweep => {
                if !sweep.running() {
                    sweep.start(&session, &edit);
                }
            }
            TaskCommand::VlmEndpoint { url, model } => {
                vlm.url = url;
                vlm.model = model;
            }
            TaskCommand::AskVlm => {
                if !vlm.busy() {
                    vlm.ask(&session, &edit);
                }
            }
        }
    }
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

/// Applies [`EditCommand`]s.
pub fn apply_edit_commands(
    mut commands: MessageReader<EditCommand>,
    mut edit: ResMut<Edit>,
    view: Res<ViewSettings>,
    session: Res<Session>,
    mut segments: ResMut<SegmentCache>,
) {
    for cmd in commands.read() {
        if let EditCommand::Label(label) = cmd {
            if let Some((what, next)) =
                label_edit(label.clone(), &mut edit, &session, &mut segments)
            {
                record(what, next, &mut edit);
            }
            continue;
        }
        apply_edit(cmd.clone(), &mut edit, &view);
    }
}

/// The snapshot after a label edit, and what it is called; `None` (with the reason on
/// the status line) when it is refused.
fn label_edit(
    cmd: LabelCommand,
    edit: &mut Edit,
    session: &Session,
    segments: &mut SegmentCache,
) -> Option<(&'static str, Snapshot)> {
    let scene = session.scene.as_ref()?;
    let mut labels = edit.labels.as_deref()?.clone();
    let mut annotation = edit.annotation.clone();
    let mut add = |labels: &mut SceneLabels, name: &str, pixels: &[u32], object: bool| {
        labels.add(name, pixels).map(|id| {
            if object {
                annotation.object = Some(id);
            }
        })
    };
    let result = match cmd {
        LabelCommand::Add {
            name,
            pixels,
            object,
        } => add(&mut labels, &name, &pixels, object).map(|_| "add label"),
        LabelCommand::Segment {
            seeds,
            options,
            name,
            object,
        } => {
            let index = segments.get(session)?;
            let pixels = crate::editing::segment::grow(scene, &index, &seeds, &options);
            add(&mut labels, &name, &pixels, object).map(|_| "add label")
        }
        LabelCommand::Propose => {
            let index = segments.get(session)?;
            let mut all = proposals::supports(scene, &index);
            all.extend(proposals::objects(scene, &index));
            if all.is_empty() {
                edit.fail("no supports or objects found in the geometry");
                return None;
            }
            all.iter()
                .try_for_each(|p| {
                    labels
                        .add_with_role(&p.name, &p.pixels, p.role())
                        .map(|_| ())
                })
                .map(|_| "add proposed labels")
        }
        LabelCommand::Rename { id, name } => labels.rename(id, &name).map(|_| "rename label"),
        LabelCommand::Delete(id) => labels.delete(id).map(|_| {
            if annotation.object == Some(id) {
                annotation.object = None;
            }
            annotation.label_overrides.remove(&id);
            "delete label"
        }),
        LabelCommand::Merge { into, from } => labels.merge(into, from).map(|_| {
            if annotation.object == Some(from) {
                annotation.object = Some(into);
            }
            annotation.label_overrides.remove(&from);
            "merge labels"
        }),
        LabelCommand::Paint { id, pixels, erase } => labels.paint(id, &pixels, erase).map(|_| {
            if erase {
                "erase label pixels"
            } else {
                "paint label"
            }
        }),
    };
    match result {
        Ok(what) => Some((
            what,
            Snapshot {
                annotation,
                labels: Some(Arc::new(labels)),
            },
        )),
        Err(e) => {
            edit.fail(e.to_string());
            None
        }
    }
}

/// Records an undoable edit to `next`.
fn record(what: &'static str, next: Snapshot, edit: &mut Edit) {
    let mut current = edit.snapshot();
    if edit.history.apply(what, &mut current, next) {
        restore(edit, current);
        edit.message = what.to_string();
    }
}

/// Makes `s` the edited state: dirty, re-planned.
fn restore(edit: &mut Edit, s: Snapshot) {
    edit.annotation = s.annotation;
    edit.labels = s.labels;
    edit.dirty = true;
    edit.annotation_revision += 1;
}

/// Rebuilds the open scene when its labels were edited (an edit, an undo) and saves
/// them into the scene folder (`labels.edited.png`, `scene.json`).
pub fn sync_scene_labels(mut session: ResMut<Session>, mut edit: ResMut<Edit>) {
    let (Some(scene), Some(labels)) = (session.scene.as_ref(), edit.labels.as_ref()) else {
        return;
    };
    if session
        .scene_labels
        .as_ref()
        .is_some_and(|l| Arc::ptr_eq(l, labels))
    {
        return;
    }
    let labels = labels.clone();
    let mut next = (**scene).clone();
    labels.apply_to(&mut next);
    match crate::editing::label_edit::save_labels(&mut next) {
        Ok(path) => edit.message = format!("{}; labels saved to {}", edit.message, path.display()),
        Err(e) => edit.fail(format!("labels not saved: {e}")),
    }
    session.scene_labels = Some(labels);
    session.scene = Some(Arc::new(next));
    session.scene_generation += 1;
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

/// Applies one edit: the plan choices, undo/redo, or an undoable annotation edit.
fn apply_edit(cmd: EditCommand, edit: &mut Edit, view: &ViewSettings) {
    match cmd {
        EditCommand::SetVariant(v) => {
            edit.variant = v;
            edit.annotation_revision += 1;
        }
        EditCommand::SetGoalIndex(i) => {
            edit.goal_index = i.min(edit.annotation.goals.len().saturating_sub(1));
            edit.annotation_revision += 1;
        }
        EditCommand::Undo | EditCommand::Redo => {
            undo_or_redo(matches!(cmd, EditCommand::Undo), edit)
        }
        _ => {
            if let Some((what, annotation)) = annotation_edit(cmd, edit, view) {
                let next = Snapshot {
                    annotation,
                    labels: edit.labels.clone(),
                };
                record(what, next, edit);
            }
        }
    }
}

/// Steps the history back (`undo`) or forward; nothing to step is no edit.
fn undo_or_redo(undo: bool, edit: &mut Edit) {
    let mut a = edit.snapshot();
    let done = if undo {
        edit.history.undo(&mut a)
    } else {
        edit.history.redo(&mut a)
    };
    edit.message = match (done.as_deref(), undo) {
        (Some(w), true) => format!("undid {w}"),
        (Some(w), false) => format!("redid {w}"),
        (None, true) => "nothing to undo".into(),
        (None, false) => "nothing to redo".into(),
    };
    // Nothing undone is no edit: not dirty, nothing to re-plan.
    if done.is_some() {
        restore(edit, a);
    }
}

/// The undoable edits: the next annotation and what the edit is called in the history;
/// `None` when there is nothing to change (the message says why, if anything is wrong).
fn annotation_edit(
    cmd: EditCommand,
    edit: &mut Edit,
    view: &ViewSettings,
) -> Option<(&'static str, Annotation)> {
    let mut next = edit.annotation.clone();
    let what = match cmd {
        EditCommand::SelectObject(id) => {
            next.object = Some(id);
            "select object"
        }
        EditCommand::SetGoal { goal, add } => {
            if !add {
                next.goals.clear();
                edit.goal_index = 0;
            }
            next.goals.push(goal);
            "set goal"
        }
        EditCommand::ClearGoals => {
            next.goals.clear();
            edit.goal_index = 0;
            "clear goals"
        }
        EditCommand::Paint {
            pixels,
            role,
            risk,
            erase,
        } => {
            if pixels.is_empty() {
                return None;
            }
            next.hazard_strokes.push(HazardStroke {
                role,
                risk,
                erase,
                pixels,
            });
            if erase { "erase paint" } else { "paint hazard" }
        }
        EditCommand::SetWeight { name, value } => {
            if let Err(e) = next.weights.set(&name, value) {
                edit.fail(e.to_string());
                return None;
            }
            "change weight"
        }
        EditCommand::SetFilters(f) => {
            if let Err(e) = f.validate() {
                edit.fail(e);
                return None;
            }
            next.filters = f;
            "change point filters"
        }
        EditCommand::SetInstruction(text) => {
            next.instruction = text;
            "edit instruction"
        }
        EditCommand::SetLabel { id, role, risk } => {
            let entry = next.label_overrides.entry(id).or_default();
            // A person's edit: no longer the model's answer.
            entry.source = None;
            entry.reason = None;
            if role.is_some() {
                entry.role = role;
            }
            if let Some(r) = risk {
                entry.risk = Some(r.clamp(0.0, 1.0));
            }
            "edit label"
        }
        EditCommand::ReplaceAnnotation(a, why) => {
            next = *a;
            edit.message = why;
            "load annotation"
        }
        EditCommand::MakeCurrent(i) => {
            let pinned = view.pinned.get(i)?;
            edit.variant = pinned.plan.variant;
            edit.goal_index = pinned.plan.goal_index;
            next.weights = pinned.plan.weights;
            "use pinned plan's weights"
        }
        _ => return None,
    };
    Some((what, next))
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

    /// An app with the command systems and the editor's resources, no window or GPU.
    fn command_app() -> App {
        let (session, edit, plan) = session(Vec::new());
        let mut app = App::new();
        app.insert_resource(session)
            .insert_resource(edit)
            .insert_resource(plan)
            .init_resource::<ViewSettings>()
            .init_resource::<super::super::UiLayout>()
            .init_resource::<SegmentCache>()
            .add_message::<EditCommand>()
            .add_message::<SessionCommand>()
            .add_message::<ViewCommand>()
            .add_message::<SegmentCommand>()
            .add_message::<AppExit>()
            .add_systems(
                Update,
                (
                    apply_session_commands,
                    apply_edit_commands,
                    apply_view_commands,
                )
                    .chain(),
            );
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
        assert!(app.world().resource::<super::super::UiLayout>().hidden);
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
        // The annotation saved after the autosave.
        std::thread::sleep(std::time::Duration::from_millis(20));
        let saved = std::fs::read_to_string(&ann_path).expect("read");
        std::fs::write(&ann_path, saved).expect("touch");
        let (mut s, mut e, mut p) = session(vec![a.clone(), b.clone()]);
        open_scene(&mut s, &mut e, &mut p, 0);
        assert_ne!(e.annotation.instruction, "stale autosave", "{}", e.message);
        assert!(e.message.contains("older autosave"), "{}", e.message);
        assert!(e.prompt.is_none());

        // A newer autosave is offered, not applied.
        std::thread::sleep(std::time::Duration::from_millis(20));
        stale.instruction = "newer autosave".into();
        std::fs::write(&auto, serde_json::to_string(&stale).expect("json")).expect("write");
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
}
