//! The egui panels: scene/annotation on the left, planning on the right, a status bar,
//! legends over the 3D view and the help overlay. Panels only send commands; they redraw
//! from state every frame.

use bevy::prelude::*;
use bevy_egui::{EguiContexts, egui};

use super::camera::CameraCommand;
use super::commands::{
    CommandWriters, EditCommand, LabelCommand, SegmentCommand, SessionCommand, TaskCommand,
    ViewCommand,
};
use super::landscape::LandscapeLegend;
use super::state::{
    ColorMode, Edit, LandscapeMode, PlanState, SegmentTool, Session, Tool, ViewSettings,
};
use super::tools::Hover;
use super::{ExportRequest, UiLayout};
use crate::editing::slice::{SliceQuantity, heat_color};
use crate::plan::{Variant, Weights};
use crate::scene::{PointStatus, Role, Scene};
use crate::world::roles::resolve_label_roles;

/// Slider ranges of the weights, in `Weights::NAMES` order.
const RANGES: [(f32, f32); 13] = [
    (0.0, 20.0),
    (0.0, 20.0),
    (0.0, 200.0),
    (0.0, 1000.0),
    (0.0, 200.0),
    (0.0, 20.0),
    (-0.02, 0.1),
    (0.002, 0.1),
    (0.0, 0.3),
    (0.005, 0.15),
    (0.005, 0.1),
    (32.0, 192.0),
    (1.0, 3.0),
];

fn color32(c: [f32; 3]) -> egui::Color32 {
    egui::Color32::from_rgb(
        (c[0] * 255.0) as u8,
        (c[1] * 255.0) as u8,
        (c[2] * 255.0) as u8,
    )
}

/// Draws all panels: each panel function reads what it shows and sends commands; none
/// writes editor state itself.
#[allow(clippy::too_many_arguments)]
pub fn editor_ui(
    mut contexts: EguiContexts,
    session: Res<Session>,
    edit: Res<Edit>,
    plan: Res<PlanState>,
    view: Res<ViewSettings>,
    hover: Res<Hover>,
    legend: Res<LandscapeLegend>,
    mut layout: ResMut<UiLayout>,
    mut out: CommandWriters,
    sweep: Res<super::sweep::Sweep>,
    tracks: Option<Res<super::tracks_view::TracksOverlay>>,
    vlm: Res<super::vlm_roles::VlmRoles>,
    frames: Res<super::frame_times::FrameTimes>,
    segment: Res<SegmentTool>,
) -> Result {
    let ctx = contexts.ctx_mut()?;
    if layout.hidden {
        legends_ui(ctx, ctx.viewport_rect(), &view, &legend, &plan);
        return Ok(());
    }
    let mut root = egui::Ui::new(
        ctx.clone(),
        "root".into(),
        egui::UiBuilder::new()
            .layer_id(egui::LayerId::background())
            .max_rect(ctx.viewport_rect()),
    );
    // Each side panel takes at most a quarter of the window, so the 3D view keeps at least
    // half of it (at 960 px wide: 240 px panels, a 480 px view).
    let budget = (0.25 * ctx.viewport_rect().width()).max(120.0);
    let left = egui::Panel::left("scene_panel")
        .resizable(true)
        .default_size(270.0_f32.min(budget))
        .max_size(budget)
        .show(&mut root, |ui| {
            egui::ScrollArea::vertical().show(ui, |ui| {
                ui.heading("Scene");
                if session.paths.len() > 1 {
                    scene_list_ui(ui, &session, &edit, &plan, &mut out);
                }
                let Some(scene) = &session.scene else {
                    ui.colored_label(
                        egui::Color32::LIGHT_RED,
                        session.load_error.as_deref().unwrap_or("no scene"),
                    );
                    return;
                };
                annotation_ui(ui, scene, &edit, &view, &mut out);
                segment_tool_ui(ui, scene, &view, &segment, &mut out);
                ui.separator();
                ui.strong("Labels");
                vlm_row(ui, &vlm, &mut out);
                labels_ui(ui, scene, &edit, &mut out);
                label_edits_ui(ui, scene, &mut out);
            });
        });
    let right = egui::Panel::right("plan_panel")
        .resizable(true)
        .default_size(300.0_f32.min(budget))
        .max_size(budget)
        .show(&mut root, |ui| {
            egui::ScrollArea::vertical().show(ui, |ui| {
                ui.heading("Plan");
                weights_ui(ui, &edit, &mut out);
                ui.separator();
                plan_result_ui(ui, &edit, &plan, &view, &mut out);
                ui.separator();
                view_ui(ui, &view, &mut out);
                ui.separator();
                compare_ui(ui, &view, &mut out);
                ui.separator();
                sweep_ui(ui, &sweep, &mut out);
                if let Some(t) = tracks.as_deref() {
                    super::tracks_view::tracks_ui(ui, t, &mut out.view);
                }
                ui.separator();
                export_ui(ui, &mut out);
            });
        });
    let bottom = egui::Panel::bottom("status").show(&mut root, |ui| {
        status_bar_ui(ui, &session, &edit, &plan, &hover, &frames);
    });

    layout.left = left.response.rect.width();
    layout.right = right.response.rect.width();
    layout.bottom = bottom.response.rect.height();
    let view_rect = egui::Rect::from_min_max(
        egui::pos2(layout.left, 0.0),
        egui::pos2(
            ctx.viewport_rect().max.x - layout.right,
            ctx.viewport_rect().max.y - layout.bottom,
        ),
    );
    legends_ui(ctx, view_rect, &view, &legend, &plan);
    brush_cursor_ui(ctx, &view, &hover, layout.left);
    if view.show_help {
        help_ui(ctx);
    }
    Ok(())
}

/// The session's scenes with their annotation status (multi-scene sessions).
fn scene_list_ui(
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
fn annotation_ui(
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
    for t in Tool::ALL {
        if ui.radio(view.tool == t, t.label()).clicked() {
            out.view.write(ViewCommand::Tool(t));
        }
    }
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

/// The Segment tool's segment (name, growth settings, accept) and the label brush's label.
fn segment_tool_ui(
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
            let mut percent = options.depth_step * 100.0;
            ui.add(egui::Slider::new(&mut percent, 0.2..=10.0).text("depth step % of depth"));
            options.depth_step = percent / 100.0;
            let mut use_colour = options.colour_step.is_some();
            let mut colour = options.colour_step.unwrap_or(48);
            ui.horizontal(|ui| {
                ui.checkbox(&mut use_colour, "colour step");
                ui.add_enabled(use_colour, egui::Slider::new(&mut colour, 4..=255));
            });
            options.colour_step = use_colour.then_some(colour);
            ui.checkbox(&mut as_object, "the object to move");
            if options != segment.options || as_object != segment.as_object {
                out.segment
                    .write(SegmentCommand::Options { options, as_object });
            }
            let mut name = segment.name.clone();
            ui.horizontal(|ui| {
                ui.label("name");
                if ui.text_edit_singleline(&mut name).changed() {
                    out.segment.write(SegmentCommand::Name(name.clone()));
                }
            });
            ui.label(format!(
                "{} pixels ({:.0} ms)",
                segment.pixels.len(),
                segment.last_ms
            ));
            ui.horizontal(|ui| {
                let ready = !segment.pixels.is_empty() && !name.trim().is_empty();
                if ui
                    .add_enabled(ready, egui::Button::new("Accept as label"))
                    .on_disabled_hover_text("click a point and type a name first")
                    .clicked()
                {
                    out.segment.write(SegmentCommand::Accept);
                }
                if ui.button("Clear").clicked() {
                    out.segment.write(SegmentCommand::Clear);
                }
            });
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

/// Proposals, renames, merges and deletions of labels.
fn label_edits_ui(ui: &mut egui::Ui, scene: &Scene, out: &mut CommandWriters) {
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
fn labels_ui(ui: &mut egui::Ui, scene: &Scene, edit: &Edit, out: &mut CommandWriters) {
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

/// The variant, the λ sliders and the point-map filters.
fn weights_ui(ui: &mut egui::Ui, edit: &Edit, out: &mut CommandWriters) {
    let mut variant = edit.variant;
    egui::ComboBox::from_label("variant")
        .selected_text(variant.as_str())
        .show_ui(ui, |ui| {
            for v in Variant::ALL {
                ui.selectable_value(&mut variant, v, v.as_str());
            }
        });
    if variant != edit.variant {
        out.edit.write(EditCommand::SetVariant(variant));
    }
    let w = edit.annotation.weights;
    for (name, (lo, hi)) in Weights::NAMES.iter().zip(RANGES) {
        let mut v = w.get(name).unwrap_or(0.0);
        let label = match *name {
            "goal" => "λ_goal",
            "safe" => "λ_safe",
            "eff" => "λ_eff",
            "up" => "λ_up",
            "dyn" => "λ_dyn",
            "anchor" => "λ_anchor",
            other => other,
        };
        let mut slider = egui::Slider::new(&mut v, lo..=hi).text(label);
        if *name == "resolution" {
            slider = slider.integer();
        }
        if ui.add(slider).changed() {
            out.edit.write(EditCommand::SetWeight {
                name: name.to_string(),
                value: v,
            });
        }
    }
    filters_panel(ui, &edit.annotation.filters, &mut out.edit);
}

/// Planning status, timings, notes, metrics, the energy trace and playback.
fn plan_result_ui(
    ui: &mut egui::Ui,
    edit: &Edit,
    plan: &PlanState,
    view: &ViewSettings,
    out: &mut CommandWriters,
) {
    let status = if plan.running_annotation_revision.is_some() {
        "planning…"
    } else if plan.is_current(edit.annotation_revision) {
        "current"
    } else {
        "pending"
    };
    ui.label(format!("status: {status}"));
    if let Some(problem) = &plan.problem {
        ui.colored_label(egui::Color32::from_rgb(255, 140, 100), problem);
    }
    let Some(p) = &plan.plan else {
        return;
    };
    let t = p.timing_ms;
    ui.label(format!(
        "world {:.1} ms · seed {:.1} ms · refine {:.1} ms · total {:.1} ms",
        t.world_ms, t.seed_ms, t.refine_ms, t.total_ms
    ));
    ui.label(format!(
        "{} expansions, {} refinement steps, grid {}×{}×{}",
        p.expansions, p.refine_iterations, p.grid_dims[0], p.grid_dims[1], p.grid_dims[2]
    ));
    for n in &p.notes {
        ui.colored_label(egui::Color32::YELLOW, n);
    }
    let m = p.metrics;
    egui::Grid::new("metrics").striped(true).show(ui, |ui| {
        let mut row = |k: &str, v: String| {
            ui.label(k);
            ui.label(v);
            ui.end_row();
        };
        for shown in m.shown().iter().chain(&m.shown_safety()) {
            row(shown.name, shown.with_unit());
        }
    });
    energy_plot_ui(ui, &p.energy_trace);
    let n = p.frames.len();
    ui.horizontal(|ui| {
        if ui.button(if view.playing { "⏸" } else { "▶" }).clicked() {
            out.view.write(ViewCommand::TogglePlay);
        }
        let mut f = view.frame;
        if ui
            .add(egui::Slider::new(&mut f, 0..=n.saturating_sub(1)).text("frame"))
            .changed()
        {
            out.view.write(ViewCommand::Frame(f));
        }
    });
}

/// Colour mode, landscape, slice, overlays and camera presets.
fn view_ui(ui: &mut egui::Ui, view: &ViewSettings, out: &mut CommandWriters) {
    ui.strong("View");
    ui.horizontal_wrapped(|ui| {
        for m in ColorMode::ALL {
            if ui
                .selectable_label(view.color_mode == m, m.label())
                .clicked()
            {
                out.view.write(ViewCommand::ColorMode(m));
            }
        }
    });
    ui.horizontal(|ui| {
        for (m, name) in [
            (LandscapeMode::Off, "no landscape"),
            (LandscapeMode::Slice, "slice (L)"),
            (LandscapeMode::Terrain, "top view (T)"),
        ] {
            if ui.selectable_label(view.landscape == m, name).clicked() {
                out.view.write(ViewCommand::Landscape(m));
            }
        }
    });
    let (mut quantity, mut offset_m) = (view.slice_quantity, view.slice_offset_m);
    ui.horizontal(|ui| {
        ui.selectable_value(&mut quantity, SliceQuantity::Potential, "V");
        ui.selectable_value(&mut quantity, SliceQuantity::Stretch, "metric stretch");
    });
    ui.add(egui::Slider::new(&mut offset_m, -0.1..=0.4).text("slice height (m)"));
    if (quantity, offset_m) != (view.slice_quantity, view.slice_offset_m) {
        out.view.write(ViewCommand::Slice { quantity, offset_m });
    }
    let (mut seed, mut frames, mut path_by_speed) =
        (view.show_seed, view.show_frames, view.path_by_speed);
    ui.checkbox(&mut seed, "show A* seed");
    ui.checkbox(&mut frames, "show the frame positions");
    ui.checkbox(&mut path_by_speed, "colour path by speed");
    if (seed, frames, path_by_speed) != (view.show_seed, view.show_frames, view.path_by_speed) {
        out.view.write(ViewCommand::Overlays {
            seed,
            frames,
            path_by_speed,
        });
    }
    ui.horizontal(|ui| {
        if ui.button("Photo view (P)").clicked() {
            out.camera.write(CameraCommand::Photo);
        }
        if ui.button("Focus (F)").clicked() {
            out.camera.write(CameraCommand::FocusObject);
        }
        if ui.button("Top").clicked() {
            out.camera.write(CameraCommand::TopDown);
        }
    });
}

/// Pinned plans side by side: visibility, metrics, "use".
fn compare_ui(ui: &mut egui::Ui, view: &ViewSettings, out: &mut CommandWriters) {
    ui.strong("Compare");
    ui.horizontal(|ui| {
        if ui.button("Pin plan").clicked() {
            out.view.write(ViewCommand::PinPlan);
        }
        if ui.button("Clear").clicked() {
            out.view.write(ViewCommand::ClearPinned);
        }
    });
    egui::Grid::new("pinned").striped(true).show(ui, |ui| {
        ui.label("");
        ui.label("plan");
        ui.label(crate::plan::metrics::shown_headers().join(" · "));
        ui.label("");
        ui.end_row();
        for (index, pin) in view.pinned.iter().enumerate() {
            let mut visible = pin.visible;
            if ui.checkbox(&mut visible, "").changed() {
                out.view.write(ViewCommand::PinVisible { index, visible });
            }
            ui.colored_label(color32(pin.color), &pin.name);
            let shown = pin.plan.metrics.shown();
            let values: Vec<&str> = shown.iter().map(|s| s.value.as_str()).collect();
            ui.label(values.join(" · "));
            if ui
                .small_button("use")
                .on_hover_text("make this plan's weights current")
                .clicked()
            {
                out.edit.write(EditCommand::MakeCurrent(index));
            }
            ui.end_row();
        }
    });
}

/// The weight sweep's settings, its button and its plot.
fn sweep_ui(ui: &mut egui::Ui, sweep: &super::sweep::Sweep, out: &mut CommandWriters) {
    ui.strong("Sweep");
    let (mut name, mut start, mut stop, mut steps) =
        (sweep.name.clone(), sweep.start, sweep.stop, sweep.steps);
    ui.horizontal(|ui| {
        egui::ComboBox::from_id_salt("sweep_name")
            .selected_text(name.clone())
            .show_ui(ui, |ui| {
                for n in Weights::NAMES.iter().filter(|n| **n != "resolution") {
                    ui.selectable_value(&mut name, n.to_string(), *n);
                }
            });
        ui.add(egui::DragValue::new(&mut start).speed(0.05).prefix("from "));
        ui.add(egui::DragValue::new(&mut stop).speed(0.05).prefix("to "));
        ui.add(egui::DragValue::new(&mut steps).range(1..=12).prefix("n "));
    });
    if (&name, start, stop, steps) != (&sweep.name, sweep.start, sweep.stop, sweep.steps) {
        out.task.write(TaskCommand::SweepSettings {
            name,
            start,
            stop,
            steps,
        });
    }
    ui.horizontal(|ui| {
        let run = ui.add_enabled(!sweep.running(), egui::Button::new("Run sweep"));
        if run.clicked() {
            out.task.write(TaskCommand::RunSweep);
        }
        ui.label(&sweep.message);
    });
    sweep_plot_ui(ui, sweep);
}

/// DaS, Rerun and screenshot exports; save and open.
fn export_ui(ui: &mut egui::Ui, out: &mut CommandWriters) {
    ui.strong("Export");
    ui.horizontal_wrapped(|ui| {
        if ui.button("DaS inputs (Ctrl+E)").clicked() {
            out.export.write(ExportRequest::Das(None));
        }
        if ui.button("Rerun .rrd").clicked() {
            out.export.write(ExportRequest::Rerun(None));
        }
        if ui.button("Screenshot (F12)").clicked() {
            out.export.write(ExportRequest::Screenshot(None));
        }
    });
    ui.horizontal(|ui| {
        if ui.button("Save (Ctrl+S)").clicked() {
            out.session.write(SessionCommand::Save);
        }
        if ui.button("Open… (Ctrl+O)").clicked() {
            out.export.write(ExportRequest::OpenAnnotationDialog);
        }
    });
}

/// Saved state, the frame time, the last message and what is under the cursor (label,
/// role, filter verdict, distances).
fn status_bar_ui(
    ui: &mut egui::Ui,
    session: &Session,
    edit: &Edit,
    plan: &PlanState,
    hover: &Hover,
    frames: &super::frame_times::FrameTimes,
) {
    ui.horizontal(|ui| {
        ui.label(if edit.dirty { "* unsaved" } else { "saved" });
        if let Some(text) = frames.status_text() {
            ui.separator();
            ui.label(text);
        }
        ui.separator();
        ui.label(&edit.message);
        ui.separator();
        let (Some(scene), Some(px)) = (&session.scene, hover.pixel) else {
            return;
        };
        let id = scene.label_map[px];
        let name = scene.label(id).map_or("unlabelled", |l| l.name.as_str());
        let p = scene.points[px];
        let mut text = format!("{name}  ({:.3}, {:.3}, {:.3})", p[0], p[1], p[2]);
        if let Some(i) = scene.labels.iter().position(|l| l.id == id) {
            let rr = resolve_label_roles(scene, &edit.annotation)[i];
            text += &format!("  {} r={:.2}", rr.role.as_str(), rr.risk);
        }
        if let Some(world) = &plan.world {
            let status = world.status_at(px);
            if !status.is_kept() {
                text += &format!("  dropped: {}", status.reason());
            }
            let q = world.grid.to_grid(&crate::math::vec3(p));
            text += &format!(
                "  d_obs {:.3} d_haz {:.3}",
                world.grid.sample(&world.d_obs, &q),
                world.grid.sample(&world.d_haz, &q).min(99.0)
            );
        }
        ui.label(text);
    });
}

/// The brush outline at the cursor while painting or erasing.
fn brush_cursor_ui(ctx: &egui::Context, view: &ViewSettings, hover: &Hover, left: f32) {
    let (true, Some(c)) = (view.tool.is_brush(), hover.cursor) else {
        return;
    };
    let painter = ctx.layer_painter(egui::LayerId::new(
        egui::Order::Foreground,
        egui::Id::new("brush"),
    ));
    painter.circle_stroke(
        egui::pos2(c.x + left, c.y),
        view.brush_radius_px,
        egui::Stroke::new(1.5, egui::Color32::from_rgb(255, 90, 90)),
    );
}

/// The shortcuts window (F1).
fn help_ui(ctx: &egui::Context) {
    egui::Window::new("Shortcuts (F1)")
        .collapsible(false)
        .show(ctx, |ui| {
            for (k, v) in super::input::SHORTCUTS {
                ui.horizontal(|ui| {
                    ui.strong(*k);
                    ui.label(*v);
                });
            }
        });
}

/// Metrics against the swept weight: path length (orange), acceleration (cyan), and red
/// ticks where a plan violates.
fn sweep_plot_ui(ui: &mut egui::Ui, sweep: &super::sweep::Sweep) {
    if sweep.results.len() < 2 {
        return;
    }
    let (rect, _) =
        ui.allocate_exact_size(egui::vec2(ui.available_width(), 70.0), egui::Sense::hover());
    let painter = ui.painter_at(rect);
    painter.rect_filled(rect, 3.0, egui::Color32::from_gray(25));
    let xs: Vec<f32> = sweep.results.iter().map(|(v, _)| *v).collect();
    let (x0, x1) = (
        xs.iter().copied().fold(f32::INFINITY, f32::min),
        xs.iter().copied().fold(f32::NEG_INFINITY, f32::max),
    );
    let series = |f: &dyn Fn(&crate::plan::Metrics) -> f32, color: egui::Color32| {
        let ys: Vec<f32> = sweep.results.iter().map(|(_, p)| f(&p.metrics)).collect();
        let (lo, hi) = (
            ys.iter().copied().fold(f32::INFINITY, f32::min),
            ys.iter().copied().fold(f32::NEG_INFINITY, f32::max),
        );
        let pts: Vec<egui::Pos2> = xs
            .iter()
            .zip(&ys)
            .map(|(x, y)| {
                let px = rect.left() + 6.0 + (rect.width() - 12.0) * (x - x0) / (x1 - x0).max(1e-9);
                let py =
                    rect.bottom() - 6.0 - (rect.height() - 20.0) * (y - lo) / (hi - lo).max(1e-9);
                egui::pos2(px, py)
            })
            .collect();
        painter.add(egui::Shape::line(pts, egui::Stroke::new(1.5, color)));
    };
    series(&|m| m.path_length, egui::Color32::from_rgb(255, 170, 0));
    series(&|m| m.acceleration, egui::Color32::from_rgb(80, 200, 255));
    for (v, p) in &sweep.results {
        if p.metrics.violation {
            let px = rect.left() + 6.0 + (rect.width() - 12.0) * (v - x0) / (x1 - x0).max(1e-9);
            painter.line_segment(
                [
                    egui::pos2(px, rect.top() + 2.0),
                    egui::pos2(px, rect.top() + 10.0),
                ],
                egui::Stroke::new(2.0, egui::Color32::RED),
            );
        }
    }
    painter.text(
        rect.left_top() + egui::vec2(4.0, 2.0),
        egui::Align2::LEFT_TOP,
        format!(
            "{}: path length (orange), accel (cyan), violation (red)",
            sweep.name
        ),
        egui::FontId::proportional(10.0),
        egui::Color32::LIGHT_GRAY,
    );
}

fn energy_plot_ui(ui: &mut egui::Ui, trace: &[f32]) {
    if trace.len() < 2 {
        return;
    }
    let (rect, _) =
        ui.allocate_exact_size(egui::vec2(ui.available_width(), 60.0), egui::Sense::hover());
    let painter = ui.painter_at(rect);
    painter.rect_filled(rect, 3.0, egui::Color32::from_gray(25));
    let (lo, hi) = trace
        .iter()
        .fold((f32::INFINITY, f32::NEG_INFINITY), |(a, b), &v| {
            (a.min(v), b.max(v))
        });
    let span = (hi - lo).max(1e-9);
    let pts: Vec<egui::Pos2> = trace
        .iter()
        .enumerate()
        .map(|(i, v)| {
            let x = rect.left() + rect.width() * i as f32 / (trace.len() - 1) as f32;
            let y = rect.bottom() - 4.0 - (rect.height() - 8.0) * (v - lo) / span;
            egui::pos2(x, y)
        })
        .collect();
    painter.add(egui::Shape::line(
        pts,
        egui::Stroke::new(1.5, egui::Color32::from_rgb(255, 170, 0)),
    ));
    painter.text(
        rect.left_top() + egui::vec2(4.0, 2.0),
        egui::Align2::LEFT_TOP,
        format!("E: {hi:.3} -> {lo:.3}"),
        egui::FontId::proportional(11.0),
        egui::Color32::LIGHT_GRAY,
    );
}

/// The colour-mode legend and the landscape's colour bar, top right of the 3D view.
fn legends_ui(
    ctx: &egui::Context,
    view_rect: egui::Rect,
    view: &ViewSettings,
    legend: &LandscapeLegend,
    plan: &PlanState,
) {
    let painter = ctx.layer_painter(egui::LayerId::new(
        egui::Order::Foreground,
        egui::Id::new("legend"),
    ));
    let origin = view_rect.right_top() + egui::vec2(-190.0, 10.0);
    let y = match view.color_mode {
        ColorMode::Role => {
            let items: Vec<([u8; 3], String)> = Role::ALL
                .iter()
                .map(|r| (r.color(), r.as_str().to_string()))
                .collect();
            swatch_list(&painter, origin, 170.0, &items, None)
        }
        ColorMode::Risk => heat_bar(&painter, "risk r", 0.0, 1.0, origin),
        ColorMode::Cost => {
            let max = if plan.field.is_some() {
                plan.cost_scale
            } else {
                1.0
            };
            heat_bar(&painter, "V at rest (no goal term)", 0.0, max, origin)
        }
        ColorMode::Filters => {
            let filtered = plan.world.as_ref().map(|w| &w.filtered);
            // A large scene's world is built from blocks of pixels: the counts are blocks.
            let unit = match plan.world.as_ref().map(|w| w.blocks.block) {
                Some(k) if k > 1 => format!(" ({k}×{k}-pixel blocks)"),
                _ => String::new(),
            };
            let items: Vec<([u8; 3], String)> = [
                (PointStatus::OcclusionEdge, "flying pixel (occlusion edge)"),
                (PointStatus::Outlier, "outlier (no support)"),
                (PointStatus::ObjectRim, "object mask rim"),
                (PointStatus::ObjectOutlier, "object depth outlier"),
            ]
            .into_iter()
            .map(|(s, name)| {
                let n = filtered.map_or(0, |f| f.count(s));
                (super::cloud::filter_color(s), format!("{name}: {n}{unit}"))
            })
            .collect();
            swatch_list(&painter, origin, 230.0, &items, Some("kept points dimmed"))
        }
        ColorMode::Photo => 0.0,
    };
    if view.landscape != LandscapeMode::Off && legend.slice.is_some() {
        heat_bar(
            &painter,
            &format!("landscape: {}", legend.label),
            legend.min,
            legend.max,
            origin + egui::vec2(0.0, y),
        );
    }
}

/// A labelled heat-colour bar from `lo` to `hi` at `at`; returns the height it takes.
fn heat_bar(painter: &egui::Painter, label: &str, lo: f32, hi: f32, at: egui::Pos2) -> f32 {
    let rect = egui::Rect::from_min_size(at, egui::vec2(170.0, 56.0));
    painter.rect_filled(rect, 4.0, egui::Color32::from_black_alpha(190));
    painter.text(
        rect.left_top() + egui::vec2(6.0, 4.0),
        egui::Align2::LEFT_TOP,
        label,
        egui::FontId::proportional(12.0),
        egui::Color32::WHITE,
    );
    let n = 32;
    for i in 0..n {
        let t = i as f32 / (n - 1) as f32;
        let x0 = rect.left() + 8.0 + (rect.width() - 16.0) * i as f32 / n as f32;
        let x1 = rect.left() + 8.0 + (rect.width() - 16.0) * (i + 1) as f32 / n as f32;
        let r = egui::Rect::from_min_max(
            egui::pos2(x0, rect.top() + 22.0),
            egui::pos2(x1 + 0.5, rect.top() + 36.0),
        );
        painter.rect_filled(r, 0.0, color32(heat_color(t)));
    }
    for (text, anchor, corner, dx) in [
        (
            format!("{lo:.2}"),
            egui::Align2::LEFT_BOTTOM,
            rect.left_bottom(),
            8.0,
        ),
        (
            format!("{hi:.2}"),
            egui::Align2::RIGHT_BOTTOM,
            rect.right_bottom(),
            -8.0,
        ),
    ] {
        painter.text(
            corner + egui::vec2(dx, -4.0),
            anchor,
            text,
            egui::FontId::proportional(11.0),
            egui::Color32::LIGHT_GRAY,
        );
    }
    64.0
}

/// Colour swatches with their names (and a grey footer line) in a box `width` wide at
/// `origin`; returns the height it takes.
fn swatch_list(
    painter: &egui::Painter,
    origin: egui::Pos2,
    width: f32,
    items: &[([u8; 3], String)],
    footer: Option<&str>,
) -> f32 {
    let lines = items.len() + usize::from(footer.is_some());
    let rect = egui::Rect::from_min_size(origin, egui::vec2(width, 16.0 * lines as f32 + 10.0));
    painter.rect_filled(rect, 4.0, egui::Color32::from_black_alpha(190));
    for (i, (c, name)) in items.iter().enumerate() {
        let p = origin + egui::vec2(10.0, 8.0 + 16.0 * i as f32);
        painter.rect_filled(
            egui::Rect::from_min_size(p, egui::vec2(10.0, 10.0)),
            2.0,
            egui::Color32::from_rgb(c[0], c[1], c[2]),
        );
        painter.text(
            p + egui::vec2(16.0, -1.0),
            egui::Align2::LEFT_TOP,
            name,
            egui::FontId::proportional(12.0),
            egui::Color32::WHITE,
        );
    }
    if let Some(text) = footer {
        painter.text(
            origin + egui::vec2(10.0, 8.0 + 16.0 * items.len() as f32),
            egui::Align2::LEFT_TOP,
            text,
            egui::FontId::proportional(12.0),
            egui::Color32::LIGHT_GRAY,
        );
    }
    rect.height() + 8.0
}

/// The point-map filter settings (scene::point_filter); any change is one undoable edit.
fn filters_panel(
    ui: &mut egui::Ui,
    filters: &crate::scene::PointFilters,
    out: &mut MessageWriter<EditCommand>,
) {
    egui::CollapsingHeader::new("Point-map filters")
        .default_open(false)
        .show(ui, |ui| {
            let mut f = *filters;
            ui.checkbox(
                &mut f.occlusion_edges,
                "drop flying pixels at occlusion edges",
            )
            .on_hover_text("MoGe's occlusion-edge criterion; keeps the nearest surface");
            ui.add(egui::Slider::new(&mut f.edge_tol, 0.005..=0.2).text("edge tol"));
            ui.add(egui::Slider::new(&mut f.edge_thickness_px, 1..=6).text("edge band px"));
            ui.checkbox(&mut f.outliers, "drop outliers without local support");
            ui.add(egui::Slider::new(&mut f.depth_tol, 0.005..=0.2).text("depth tol"));
            ui.add(egui::Slider::new(&mut f.min_support, 0..=12).text("min support"));
            ui.add(egui::Slider::new(&mut f.window_px, 1..=6).text("window px"));
            ui.add(egui::Slider::new(&mut f.object_erode_px, 0..=8).text("object erode px"));
            ui.add(egui::Slider::new(&mut f.object_band_px, 0..=8).text("object band px"));
            ui.add(
                egui::Slider::new(&mut f.object_depth_mads, 0.0..=10.0).text("object depth MADs"),
            );
            ui.add(egui::Slider::new(&mut f.hazard_grow_px, 0..=6).text("hazard grow px"));
            ui.add(egui::Slider::new(&mut f.smooth_px, 0..=6).text("depth smoothing px"));
            ui.add(
                egui::Slider::new(&mut f.repair_radius_m, 0.0..=0.2).text("start/goal repair m"),
            );
            ui.checkbox(&mut f.body_from_geometry, "object body from the geometry")
                .on_hover_text(
                    "rests on its support, sheds the support its mask holds, completes an \
                     under-segmented mask",
                );
            ui.checkbox(&mut f.unseen_occupied, "unseen space is occupied")
                .on_hover_text(
                    "space behind the surfaces the camera sees is not planned through; off \
                     in clutter where it leaves no way",
                );
            ui.horizontal(|ui| {
                if ui.button("defaults").clicked() {
                    f = crate::scene::PointFilters::default();
                }
                if ui.button("all off").clicked() {
                    f = crate::scene::PointFilters::off();
                }
            });
            if f != *filters {
                out.write(EditCommand::SetFilters(f));
            }
            ui.label("Colour mode Filters (5) shows what they drop.");
        });
}

/// "Roles from a VLM" (collapsed by default): endpoint, model, and the button (greyed
/// while a request runs). Stacked, so the panel keeps its width.
fn vlm_row(ui: &mut egui::Ui, vlm: &super::vlm_roles::VlmRoles, out: &mut CommandWriters) {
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
