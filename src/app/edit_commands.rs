//! Annotation edits ([`EditCommand`]): undoable, each recorded in the history, plus the
//! plan choices (variant, goal index) that re-plan without being edits; label edits
//! ([`LabelCommand`]) are saved into the scene folder.

use std::sync::Arc;

use bevy::prelude::*;

use super::state::{Edit, PlanState, SegmentCache, Session, Snapshot, ViewSettings};
use crate::editing::label_edit::{self, SceneLabels};
use crate::editing::proposals;
use crate::editing::segment::GrowOptions;
use crate::editing::steering;
use crate::plan::Variant;
use crate::scene::{Annotation, Goal, GoalRotation, HazardStroke, Role, RouteSketch, ViaPoint};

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
    /// Append a via-point.
    AddVia(ViaPoint),
    /// Replace the via-points: with `preview`, only planned (a drag in progress, not
    /// recorded); else one undoable edit named `what` (the drag's release, a reorder).
    SetVias {
        vias: Vec<ViaPoint>,
        preview: bool,
        what: &'static str,
    },
    /// Drag frame position `frame` of the current plan to `via` (a script's `drag_path`):
    /// a via-point inserted where the path passes that frame.
    DragFrame {
        frame: usize,
        via: ViaPoint,
    },
    ClearVias,
    /// Set (or remove) the sketched route.
    SetRoute(Option<RouteSketch>),
    /// Set (or remove) the goal rotation: with `preview`, only planned (a drag of the
    /// turn ring in progress, not recorded); else one undoable edit.
    SetGoalRotation {
        rotation: Option<GoalRotation>,
        preview: bool,
    },
    /// Let an object that carries liquid tilt (pouring), or hold it upright.
    SetAllowTilt(bool),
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

/// Applies [`EditCommand`]s.
pub fn apply_edit_commands(
    mut commands: MessageReader<EditCommand>,
    mut edit: ResMut<Edit>,
    view: Res<ViewSettings>,
    session: Res<Session>,
    plan: Res<PlanState>,
    mut segments: ResMut<SegmentCache>,
) {
    for cmd in commands.read() {
        if let EditCommand::DragFrame { frame, via } = cmd {
            let Some(current) = plan.plan.as_deref() else {
                edit.fail("drag_path: there is no plan to drag yet");
                continue;
            };
            if *frame >= current.frames.len() {
                edit.fail(format!(
                    "drag_path: frame {frame} does not exist (the plan has {})",
                    current.frames.len()
                ));
                continue;
            }
            let at = steering::insertion_index(current, *frame);
            let vias = steering::dragged(
                &edit.annotation.via_points,
                steering::Grab::Frame(*frame),
                at,
                via.clone(),
            );
            let set = EditCommand::SetVias {
                vias,
                preview: false,
                what: "drag path",
            };
            apply_edit(set, &mut edit, &view);
            continue;
        }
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
            let all = proposals::new_labels(scene, &index);
            if all.is_empty() {
                edit.fail("no supports or objects found in the geometry that are not labelled yet");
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
            label_edit::forget_label(&mut annotation, id);
            "delete label"
        }),
        LabelCommand::Merge { into, from } => labels.merge(into, from).map(|_| {
            label_edit::merged_label(&mut annotation, into, from);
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

/// Applies one edit: the plan choices, undo/redo, or an undoable annotation edit.
pub(super) fn apply_edit(cmd: EditCommand, edit: &mut Edit, view: &ViewSettings) {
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
        // Label edits change the labels too: [`apply_edit_commands`] runs them.
        EditCommand::Label(_) => {}
        EditCommand::SelectObject(_)
        | EditCommand::SetGoal { .. }
        | EditCommand::ClearGoals
        | EditCommand::AddVia(_)
        | EditCommand::SetVias { .. }
        | EditCommand::DragFrame { .. }
        | EditCommand::ClearVias
        | EditCommand::SetRoute(_)
        | EditCommand::SetGoalRotation { .. }
        | EditCommand::SetAllowTilt(_)
        | EditCommand::Paint { .. }
        | EditCommand::SetWeight { .. }
        | EditCommand::SetFilters(_)
        | EditCommand::SetInstruction(_)
        | EditCommand::SetLabel { .. }
        | EditCommand::ReplaceAnnotation(..)
        | EditCommand::MakeCurrent(_) => {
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

/// One step of a drag (the Steer tool's path, the Turn tool's ring): while it lasts
/// (`preview`), `next` is only planned, not recorded; at its release the preview ends and
/// `next` is the edit to record, unless the drag ended where it started (nothing to
/// record, the plan is back to the annotation's).
fn drag_step(edit: &mut Edit, next: Annotation, preview: bool) -> Option<Annotation> {
    if preview {
        edit.preview = Some(next);
        edit.annotation_revision += 1;
        return None;
    }
    edit.preview = None;
    if next == edit.annotation {
        // Released where it started: the plan goes back to the annotation's.
        edit.annotation_revision += 1;
        return None;
    }
    Some(next)
}

/// A route sketch set or removed (a sketch that does not validate is no edit).
fn set_route(
    route: Option<RouteSketch>,
    edit: &mut Edit,
    mut next: Annotation,
) -> Option<(&'static str, Annotation)> {
    if let Some(Err(e)) = route.as_ref().map(RouteSketch::validate) {
        edit.fail(e.to_string());
        return None;
    }
    let what = if route.is_some() {
        "sketch route"
    } else {
        "remove route"
    };
    next.route = route;
    Some((what, next))
}

/// A hazard stroke painted or erased (an empty stroke is no edit).
fn paint(stroke: HazardStroke, mut next: Annotation) -> Option<(&'static str, Annotation)> {
    if stroke.pixels.is_empty() {
        return None;
    }
    let what = if stroke.erase {
        "erase paint"
    } else {
        "paint hazard"
    };
    next.hazard_strokes.push(stroke);
    Some((what, next))
}

/// The turn at the goal set (the identity removes it), as one step of a drag where it
/// is a `preview`.
fn set_goal_rotation(
    rotation: Option<GoalRotation>,
    preview: bool,
    edit: &mut Edit,
    mut next: Annotation,
) -> Option<(&'static str, Annotation)> {
    if let Some(Err(e)) = rotation.as_ref().map(GoalRotation::validate) {
        edit.fail(e.to_string());
        return None;
    }
    next.goal_rotation = rotation.filter(|r| !r.is_identity());
    let next = drag_step(edit, next, preview)?;
    let what = if next.goal_rotation.is_some() {
        "turn at the goal"
    } else {
        "remove goal rotation"
    };
    Some((what, next))
}

/// A person's role or risk for a label: no longer the model's answer.
fn set_label(next: &mut Annotation, id: u16, role: Option<Role>, risk: Option<f32>) {
    let entry = next.label_overrides.entry(id).or_default();
    entry.source = None;
    entry.reason = None;
    if role.is_some() {
        entry.role = role;
    }
    if let Some(r) = risk {
        entry.risk = Some(r.clamp(0.0, 1.0));
    }
}

/// Pinned plan `i` made current: its variant and goal, and its weights as the edit.
fn make_current(
    i: usize,
    view: &ViewSettings,
    edit: &mut Edit,
    mut next: Annotation,
) -> Option<(&'static str, Annotation)> {
    let pinned = view.pinned.get(i)?;
    edit.variant = pinned.plan.variant;
    edit.goal_index = pinned.plan.goal_index;
    next.weights = pinned.plan.weights;
    Some(("use pinned plan's weights", next))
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
        EditCommand::AddVia(via) => {
            next.via_points.push(via);
            "add via-point"
        }
        EditCommand::SetVias {
            vias,
            preview,
            what,
        } => {
            next.via_points = vias;
            next = drag_step(edit, next, preview)?;
            what
        }
        EditCommand::DragFrame { .. } => {
            // Turned into `SetVias` against the current plan by `apply_edit_commands`.
            edit.fail("no plan to drag");
            return None;
        }
        EditCommand::SetRoute(route) => return set_route(route, edit, next),
        EditCommand::ClearVias => {
            if next.via_points.is_empty() {
                return None;
            }
            next.via_points.clear();
            "clear via-points"
        }
        EditCommand::Paint {
            pixels,
            role,
            risk,
            erase,
        } => {
            let stroke = HazardStroke {
                role,
                risk,
                erase,
                pixels,
            };
            return paint(stroke, next);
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
                edit.fail(e.to_string());
                return None;
            }
            next.filters = f;
            "change point filters"
        }
        EditCommand::SetInstruction(text) => {
            next.instruction = text;
            "edit instruction"
        }
        EditCommand::SetGoalRotation { rotation, preview } => {
            return set_goal_rotation(rotation, preview, edit, next);
        }
        EditCommand::SetAllowTilt(allow) => {
            if next.allow_tilt == allow {
                return None;
            }
            next.allow_tilt = allow;
            if allow {
                "allow tilting"
            } else {
                "hold upright"
            }
        }
        EditCommand::SetLabel { id, role, risk } => {
            set_label(&mut next, id, role, risk);
            "edit label"
        }
        EditCommand::ReplaceAnnotation(a, why) => {
            next = *a;
            edit.message = why;
            "load annotation"
        }
        EditCommand::MakeCurrent(i) => return make_current(i, view, edit, next),
        // Not annotation edits: the plan choices and undo/redo ([`apply_edit`]) and the
        // label edits ([`label_edit`]). Listed so that a new command nobody handles does
        // not compile instead of vanishing.
        EditCommand::SetVariant(_)
        | EditCommand::SetGoalIndex(_)
        | EditCommand::Undo
        | EditCommand::Redo
        | EditCommand::Label(_) => return None,
    };
    Some((what, next))
}
