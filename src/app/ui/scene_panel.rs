//! The left panel: the session's scenes, the annotation (object, goals, instruction),
//! the Segment tool and the labels with their roles.

use bevy::prelude::*;
use bevy_egui::egui;

use crate::app::commands::CommandWriters;
use crate::app::edit_commands::{EditCommand, LabelCommand};
use crate::app::exports::ExportRequest;
use crate::app::segmenting::SegmentCommand;
use crate::app::session::SessionCommand;
use crate::app::state::{Edit, PlanState, SegmentTool, Session, Tool, ViewSettings};
use crate::app::task_commands::TaskCommand;
use crate::app::view_commands::ViewCommand;
use crate::scene::{Role, Scene};
use crate::world::roles::resolve_label_roles;

/// The session's scenes with their annotation status (multi-scene sessions).
pub(super) fn scene_list_ui(
    ui: &mut egui::Ui,
    session: &Session,
    edit: &Edit,
    plan: &PlanState,
    out: &mut CommandWriters,
) {
    ui.horizontal(|ui| {
        if ui.button("◀ PgUp").clicked() {
            out.session.write(SessionCommand::PreviousScene);
        }
        ui.label(format!("{}/{}", session.current + 1, session.paths.len()));
        if ui.button("PgDn ▶").clicked() {
            out.session.write(SessionCommand::NextScene);
        }
    });
    egui::ScrollArea::vertical()
        .id_salt("scene_list")
        .max_height(140.0)
        .show(ui, |ui| {
            for (i, p) in session.paths.iter().enumerate() {
                let name = p
                    .file_name()
                    .map(|n| n.to_string_lossy().into_owned())
                    .unwrap_or_default();
                let current =
                    (i == session.current).then_some((&edit.annotation, plan.plan.is_some()));
                let mark = if session.example_status(i, current) {
                    "✔"
                } else {
                    "✖"
                };
                if ui
                    .selectable_label(i == session.current, format!("{mark} {name}"))
                    .clicked()
                {
                    out.session.write(SessionCommand::OpenScene(i));
                }
            }
        });
    if ui.button("Export benchmark manifest").clicked() {
        out.export.write(ExportRequest::BenchmarkManifest);
    }
    ui.separator();
}

/// Scene facts, the object, goals, instruction and the tools with the brush.
pub(super) fn annotation_ui(
    ui: &mut egui::Ui,
    scene: &Scene,
    edit: &Edit,
    view: &ViewSettings,
    out: &mut CommandWriters,
) {
    ui.label(format!(
        "{}  ({}×{}, {} points)",
        scene.name,
        scene.width,
        scene.height,
        scene.valid_count()
    ));
    ui.separator();
    ui.strong("Object");
    let current = edit
        .annotation
        .object
        .and_then(|o| scene.label(o))
        .map_or("— none —".to_string(), |l| l.name.clone());
    egui::ComboBox::from_id_salt("object")
        .selected_text(current)
        .show_ui(ui, |ui| {
            for l in &scene.labels {
                if ui
                    .selectable_label(edit.annotation.object == Some(l.id), &l.name)
                    .clicked()
                {
                    out.edit.write(EditCommand::SelectObject(l.id));
                }
            }
        });
    ui.strong("Goals");
    for (i, g) in edit.annotation.goals.iter().enumerate() {
        let text = match (g.pixel, g.point) {
            (Some(px), _) => format!("#{i} pixel ({}, {})", px[0], px[1]),
            (None, Some(p)) => format!("#{i} ({:.2}, {:.2}, {:.2})", p[0], p[1], p[2]),
            _ => format!("#{i}"),
        };
        if ui.selectable_label(i == edit.goal_index, text).clicked() {
            out.edit.write(EditCommand::SetGoalIndex(i));
        }
    }
    if !edit.annotation.goals.is_empty() && ui.small_button("clear goals").clicked() {
        out.edit.write(EditCommand::ClearGoals);
    }
    via_points_ui(ui, edit, out);
    turn_ui(ui, scene, edit, out);
    ui.strong("Instruction");
    let mut text = edit.annotation.instruction.clone();
    if ui
        .add(
            egui::TextEdit::multiline(&mut text)
                .desired_rows(2)
                .desired_width(f32::INFINITY),
        )
        .changed()
    {
        out.edit.write(EditCommand::SetInstruction(text));
    }
    ui.separator();
    ui.strong("Tool");
    ui.horizontal_wrapped(|ui| {
        for t in Tool::ALL {
            if ui.selectable_label(view.tool == t, t.label()).clicked() {
                out.view.write(ViewCommand::Tool(t));
            }
        }
    });
    if view.tool.is_brush() {
        let (mut radius_px, mut role, mut risk) =
            (view.brush_radius_px, view.paint_role, view.paint_risk);
        ui.add(egui::Slider::new(&mut radius_px, 2.0..=200.0).text("brush px (Ctrl+scroll)"));
        egui::ComboBox::from_id_salt("paint_role")
            .selected_text(role.as_str())
            .show_ui(ui, |ui| {
                for r in [Role::SafetyHazard, Role::SafetyBuffer, Role::Obstacle] {
                    ui.selectable_value(&mut role, r, r.as_str());
                }
            });
        ui.add(egui::Slider::new(&mut risk, 0.0..=1.0).text("risk"));
        if (radius_px, role, risk) != (view.brush_radius_px, view.paint_role, view.paint_risk) {
            out.view.write(ViewCommand::Brush {
                radius_px,
                role,
                risk,
            });
        }
    }
}

/// The turn at the goal: yaw (dragged, or typed in degrees), the tilt it carries, remove;
/// whether an object that carries liquid may tilt. The Turn tool (Y) drags it.
fn turn_ui(ui: &mut egui::Ui, scene: &Scene, edit: &Edit, out: &mut CommandWriters) {
    use crate::editing::turning;
    ui.strong("Turn at the goal").on_hover_text(
        "how the object is turned by the goal: drag with the Turn tool (Y), Shift+drag to \
         tilt; it turns where there is room along the way",
    );
    let rotation = edit.annotation.goal_rotation;
    let m = turning::goal_matrix(rotation.as_ref(), &scene.up);
    let (yaw, tilt) = turning::yaw_and_tilt(&m, &scene.up);
    ui.horizontal(|ui| {
        let mut deg = yaw;
        let changed = ui
            .add(
                egui::DragValue::new(&mut deg)
                    .range(-180.0..=180.0)
                    .speed(1.0)
                    .suffix("° yaw"),
            )
            .on_hover_text("counter-clockwise seen from above")
            .changed();
        if changed {
            let side = scene.up.cross(&crate::math::Vec3::z());
            out.edit.write(EditCommand::SetGoalRotation {
                rotation: Some(turning::dragged(&m, &scene.up, &side, deg - yaw, 0.0)),
                preview: false,
            });
        }
        if tilt > 0.05 {
            ui.label(format!("tilt {tilt:.0}°"));
        }
        if rotation.is_some() && ui.small_button("no turn").clicked() {
            out.edit.write(EditCommand::SetGoalRotation {
                rotation: None,
                preview: false,
            });
        }
    });
    let mut allow = edit.annotation.allow_tilt;
    if ui
        .checkbox(&mut allow, "allow tilting (pouring)")
        .on_hover_text(
            "an object that carries liquid is held within max_tilt of upright unless this is \
             on or the instruction says to pour",
        )
        .changed()
    {
        out.edit.write(EditCommand::SetAllowTilt(allow));
    }
}

/// The sketched route (remove) and the via-points in order: reorder (▲ ▼), delete (✕),
/// clear; the Steer tool (V) drags the path to add them, the Sketch tool (D) draws it.
fn via_points_ui(ui: &mut egui::Ui, edit: &Edit, out: &mut CommandWriters) {
    if let Some(route) = &edit.annotation.route {
        ui.horizontal(|ui| {
            ui.label(format!(
                "route: {} points, +{:.0} cm",
                route.points.len(),
                route.height_m * 100.0
            ))
            .on_hover_text("drawn green where it is safe, red where the plan must leave it");
            if ui.small_button("remove route").clicked() {
                out.edit.write(EditCommand::SetRoute(None));
            }
        });
    }
    let vias = &edit.annotation.via_points;
    ui.strong("Via-points").on_hover_text(
        "points the path passes in order: drag the path with the Steer tool (V), Alt+drag for \
         the height",
    );
    if vias.is_empty() {
        ui.weak("none: drag the path with the Steer tool (V)");
        return;
    }
    let mut next: Option<(Vec<crate::scene::ViaPoint>, &'static str)> = None;
    for (i, v) in vias.iter().enumerate() {
        ui.horizontal(|ui| {
            let place = match (v.pixel, v.point) {
                (Some(px), _) => format!("pixel ({}, {})", px[0], px[1]),
                (None, Some(p)) => format!("({:.2}, {:.2}, {:.2})", p[0], p[1], p[2]),
                _ => String::new(),
            };
            ui.label(format!("{} {place} +{:.0} cm", i + 1, v.height_m * 100.0));
            if ui
                .add_enabled(i > 0, egui::Button::new("▲").small())
                .clicked()
            {
                let mut l = vias.clone();
                l.swap(i, i - 1);
                next = Some((l, "reorder via-points"));
            }
            if ui
                .add_enabled(i + 1 < vias.len(), egui::Button::new("▼").small())
                .clicked()
            {
                let mut l = vias.clone();
                l.swap(i, i + 1);
                next = Some((l, "reorder via-points"));
            }
            if ui.small_button("✕").on_hover_text("delete").clicked() {
                let mut l = vias.clone();
                l.remove(i);
                next = Some((l, "delete via-point"));
            }
        });
    }
    if let Some((vias, what)) = next {
        out.edit.write(EditCommand::SetVias {
            vias,
            preview: false,
            what,
        });
    }
    if ui.small_button("clear via-points").clicked() {
        out.edit.write(EditCommand::ClearVias);
    }
}

/// The Segment tool's segment (name, growth settings, accept) and the label brush's label.
pub(super) fn segment_tool_ui(
    ui: &mut egui::Ui,
    scene: &Scene,
    view: &ViewSettings,
    segment: &SegmentTool,
    out: &mut CommandWriters,
) {
    match view.tool {
        Tool::Segment => {
            ui.label("Click a point: its segment grows over the surface; Shift+click adds a seed, Ctrl+click cuts.");
            let mut options = segment.options;
            let mut as_object = segment.as_object;
            ui.checkbox(&mut as_object, "the object to move");
            egui::CollapsingHeader::new("How it grows")
                .default_open(false)
                .show(ui, |ui| {
                    let mut percent = options.depth_step * 100.0;
                    ui.add(egui::Slider::new(&mut percent, 0.2..=10.0).text("depth step %"))
                        .on_hover_text("largest depth step between neighbours, % of the depth");
                    options.depth_step = percent / 100.0;
                    let mut use_colour = options.colour_step.is_some();
                    let mut colour = options.colour_step.unwrap_or(48);
                    ui.checkbox(&mut use_colour, "stop at colour steps");
                    ui.add_enabled(
                        use_colour,
                        egui::Slider::new(&mut colour, 4..=255).text("colour step"),
                    );
                    options.colour_step = use_colour.then_some(colour);
                });
            if options != segment.options || as_object != segment.as_object {
                out.segment
                    .write(SegmentCommand::Options { options, as_object });
            }
            segment_accept_ui(ui, scene, segment, out, "Accept as label");
        }
        Tool::SelectObject if !segment.pixels.is_empty() => {
            ui.label(
                "The clicked thing's segment: Enter or a second click on it makes it the \
                 object; another click grows another, Esc drops it.",
            );
            segment_accept_ui(ui, scene, segment, out, "Accept as the object");
        }
        Tool::SelectObject => {
            ui.weak("Click the thing to move: a label selects it, an unlabelled point grows it.");
        }
        Tool::LabelBrush => {
            let current = segment
                .brush_label
                .and_then(|id| scene.label(id))
                .map_or("— pick a label —".to_string(), |l| l.name.clone());
            let mut label = segment.brush_label;
            let mut erase = segment.brush_erase;
            egui::ComboBox::from_id_salt("brush_label")
                .selected_text(current)
                .show_ui(ui, |ui| {
                    for l in &scene.labels {
                        ui.selectable_value(&mut label, Some(l.id), &l.name);
                    }
                });
            ui.checkbox(&mut erase, "erase (pixels leave the label)");
            if label != segment.brush_label || erase != segment.brush_erase {
                out.segment.write(SegmentCommand::Brush { label, erase });
            }
        }
        _ => {}
    }
}

/// The grown segment's name (the proposed one shown until one is typed), its size and
/// the accept and clear buttons.
fn segment_accept_ui(
    ui: &mut egui::Ui,
    scene: &Scene,
    segment: &SegmentTool,
    out: &mut CommandWriters,
    accept: &str,
) {
    let mut name = segment.name.clone();
    ui.horizontal(|ui| {
        ui.label("name");
        let field = egui::TextEdit::singleline(&mut name)
            .hint_text(crate::app::segmenting::proposed_name(scene))
            .desired_width(ui.available_width());
        let field = ui.add(field);
        if field.changed() {
            out.segment.write(SegmentCommand::Name(name.clone()));
        }
        // Enter in the field accepts too (the shortcut is not heard while it has focus).
        if field.lost_focus() && ui.input(|i| i.key_pressed(egui::Key::Enter)) {
            out.segment.write(SegmentCommand::Accept);
        }
    });
    ui.label(format!(
        "{} pixels ({:.0} ms)",
        segment.pixels.len(),
        segment.last_ms
    ));
    ui.horizontal(|ui| {
        if ui
            .add_enabled(!segment.pixels.is_empty(), egui::Button::new(accept))
            .on_disabled_hover_text("click a point first")
            .on_hover_text("Enter; without a typed name, under the one shown greyed")
            .clicked()
        {
            out.segment.write(SegmentCommand::Accept);
        }
        if ui.button("Clear").on_hover_text("Esc").clicked() {
            out.segment.write(SegmentCommand::Clear);
        }
    });
}

/// Proposals, renames, merges and deletions of labels.
pub(super) fn label_edits_ui(ui: &mut egui::Ui, scene: &Scene, out: &mut CommandWriters) {
    if ui
        .button("Propose labels from the geometry")
        .on_hover_text(
            "supports (floor, support 2, …) and the things standing on them (object 1, …)",
        )
        .clicked()
    {
        out.edit.write(EditCommand::Label(LabelCommand::Propose));
    }
    egui::CollapsingHeader::new("Edit labels").show(ui, |ui| {
        for l in &scene.labels {
            ui.horizontal(|ui| {
                let id = ui.make_persistent_id(("rename", l.id));
                let mut name = ui
                    .data_mut(|d| d.get_temp::<String>(id))
                    .unwrap_or_else(|| l.name.clone());
                let r = ui.add(egui::TextEdit::singleline(&mut name).desired_width(110.0));
                if r.changed() {
                    ui.data_mut(|d| d.insert_temp(id, name.clone()));
                }
                if r.lost_focus() {
                    ui.data_mut(|d| d.remove::<String>(id));
                    if name.trim() != l.name && !name.trim().is_empty() {
                        out.edit.write(EditCommand::Label(LabelCommand::Rename {
                            id: l.id,
                            name: name.clone(),
                        }));
                    }
                }
                egui::ComboBox::from_id_salt(("merge", l.id))
                    .width(60.0)
                    .selected_text("merge")
                    .show_ui(ui, |ui| {
                        for other in scene.labels.iter().filter(|o| o.id != l.id) {
                            if ui
                                .selectable_label(false, format!("into {}", other.name))
                                .clicked()
                            {
                                out.edit.write(EditCommand::Label(LabelCommand::Merge {
                                    into: other.id,
                                    from: l.id,
                                }));
                            }
                        }
                    });
                if ui.small_button("delete").clicked() {
                    out.edit
                        .write(EditCommand::Label(LabelCommand::Delete(l.id)));
                }
            });
        }
    });
}

/// Every label's role and risk, with where the role came from; changes are edits.
pub(super) fn labels_ui(ui: &mut egui::Ui, scene: &Scene, edit: &Edit, out: &mut CommandWriters) {
    // Many labels (a frame's proposals) scroll in their own list, in the room left above
    // the panel's last rows (the proposal button and the label edits), so those stay in
    // view.
    let room = ui.clip_rect().bottom() - ui.cursor().top() - LAST_ROWS_PX;
    egui::ScrollArea::vertical()
        .id_salt("labels")
        .max_height(room.max(MIN_LABEL_LIST_PX))
        .show(ui, |ui| label_roles_grid(ui, scene, edit, out));
}

/// What the left panel shows below the labels list, and the least the list is given.
const LAST_ROWS_PX: f32 = 64.0;
const MIN_LABEL_LIST_PX: f32 = 66.0;

fn label_roles_grid(ui: &mut egui::Ui, scene: &Scene, edit: &Edit, out: &mut CommandWriters) {
    let roles = resolve_label_roles(scene, &edit.annotation);
    egui::Grid::new("labels").striped(true).show(ui, |ui| {
        for (l, r) in scene.labels.iter().zip(&roles) {
            // Where the role came from and the rule that fired.
            ui.label(&l.name)
                .on_hover_text(format!("{}: {}", r.source.as_str(), r.explain()));
            let mut role = r.role;
            egui::ComboBox::from_id_salt(("role", l.id))
                .width(110.0)
                .selected_text(role.as_str())
                .show_ui(ui, |ui| {
                    for cand in Role::ALL {
                        ui.selectable_value(&mut role, cand, cand.as_str());
                    }
                });
            if role != r.role {
                out.edit.write(EditCommand::SetLabel {
                    id: l.id,
                    role: Some(role),
                    risk: None,
                });
            }
            let mut risk = r.risk;
            if ui
                .add(egui::DragValue::new(&mut risk).range(0.0..=1.0).speed(0.01))
                .changed()
            {
                out.edit.write(EditCommand::SetLabel {
                    id: l.id,
                    role: None,
                    risk: Some(risk),
                });
            }
            ui.end_row();
        }
    });
}

/// "Roles from a VLM" (collapsed by default): endpoint, model, and the button (greyed
/// while a request runs). Stacked, so the panel keeps its width.
pub(super) fn vlm_row(
    ui: &mut egui::Ui,
    vlm: &crate::app::vlm_roles::VlmRoles,
    out: &mut CommandWriters,
) {
    ui.collapsing("Roles from a VLM", |ui| {
        let w = ui.available_width().min(220.0);
        let (mut url, mut model) = (vlm.url.clone(), vlm.model.clone());
        ui.add(
            egui::TextEdit::singleline(&mut url)
                .desired_width(w)
                .hint_text("http://host:port/v1"),
        )
        .on_hover_text("OpenAI-compatible endpoint (vLLM, Ollama, llama.cpp server)");
        ui.add(egui::TextEdit::singleline(&mut model).desired_width(w))
            .on_hover_text("model name");
        if (&url, &model) != (&vlm.url, &vlm.model) {
            out.task.write(TaskCommand::VlmEndpoint { url, model });
        }
        let busy = vlm.busy();
        if ui
            .add_enabled(
                !busy,
                egui::Button::new(if busy { "asking…" } else { "Ask VLM" }),
            )
            .on_hover_text("roles from the model: the first frame, the labels and the instruction")
            .clicked()
        {
            out.task.write(TaskCommand::AskVlm);
        }
    });
}
