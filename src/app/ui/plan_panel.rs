//! The right panel: the weights and point filters, the plan and its metrics, what is
//! shown, pinned plans to compare, the weight sweep, video tracks and the exports.

use bevy::prelude::*;
use bevy_egui::egui;

use super::overlays::color32;
use crate::app::camera::CameraCommand;
use crate::app::commands::CommandWriters;
use crate::app::edit_commands::EditCommand;
use crate::app::exports::ExportRequest;
use crate::app::session::SessionCommand;
use crate::app::state::{ColorMode, Edit, LandscapeMode, PathColour, PlanState, ViewSettings};
use crate::app::task_commands::TaskCommand;
use crate::app::tracks_view::TracksOverlay;
use crate::app::view_commands::ViewCommand;
use crate::editing::slice::SliceQuantity;
use crate::plan::Variant;
use crate::scene::weights::{WEIGHTS, WeightKind};

/// The variant, the λ sliders and the point-map filters.
pub(super) fn weights_ui(ui: &mut egui::Ui, edit: &Edit, out: &mut CommandWriters) {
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
    let slider =
        |ui: &mut egui::Ui, out: &mut CommandWriters, spec: &crate::scene::weights::WeightSpec| {
            let mut v = spec.get(&w);
            let (lo, hi) = spec.slider;
            let mut slider = egui::Slider::new(&mut v, lo..=hi).text(spec.label());
            if spec.kind == WeightKind::Count {
                slider = slider.integer();
            }
            if ui.add(slider).on_hover_text(spec.doc).changed() {
                out.edit.write(EditCommand::SetWeight {
                    name: spec.name.to_string(),
                    value: v,
                });
            }
        };
    for spec in WEIGHTS.iter().filter(|s| s.is_lambda()) {
        slider(ui, out, spec);
    }
    egui::CollapsingHeader::new("Margins, radii, grid")
        .default_open(false)
        .show(ui, |ui| {
            for spec in WEIGHTS.iter().filter(|s| !s.is_lambda()) {
                slider(ui, out, spec);
            }
        });
    filters_panel(ui, &edit.annotation.filters, &mut out.edit);
}

/// Planning status, timings, notes, metrics, the energy trace and playback.
pub(super) fn plan_result_ui(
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
    let Some(p) = &plan.plan else {
        ui.label(format!("status: {status}"));
        if let Some(problem) = &plan.problem {
            ui.colored_label(egui::Color32::from_rgb(255, 140, 100), problem);
        }
        return;
    };
    let t = p.timing_ms;
    ui.label(format!("status: {status} · {:.0} ms", t.total_ms))
        .on_hover_text(format!(
            "world {:.1} ms · seed {:.1} ms · refine {:.1} ms · total {:.1} ms\n\
             {} expansions, {} refinement steps, grid {}×{}×{}",
            t.world_ms,
            t.seed_ms,
            t.refine_ms,
            t.total_ms,
            p.expansions,
            p.refine_iterations,
            p.grid_dims[0],
            p.grid_dims[1],
            p.grid_dims[2]
        ));
    if let Some(problem) = &plan.problem {
        ui.colored_label(egui::Color32::from_rgb(255, 140, 100), problem);
    }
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
        // The violation flag with its probability over the sampled worlds (the risk
        // tube shows where it is).
        let risk = match &p.risk {
            Some(r) => format!(
                " · P {:.2} ({:.2}–{:.2})",
                r.p_violation, r.interval_90[0], r.interval_90[1]
            ),
            None if plan.risk_for != Some(plan.result_generation) => " · P …".into(),
            None => String::new(),
        };
        for shown in m.shown() {
            let extra = if shown.name == "violation" {
                &risk[..]
            } else {
                ""
            };
            row(shown.name, format!("{}{extra}", shown.with_unit()));
        }
        for (i, v) in p.vias.iter().enumerate() {
            row(
                &format!("via-point {}", i + 1),
                format!("passed at {:.1} cm", v.distance_m * 100.0),
            );
        }
    });
    egui::CollapsingHeader::new("Safety and energy")
        .default_open(false)
        .show(ui, |ui| {
            egui::Grid::new("safety").striped(true).show(ui, |ui| {
                for shown in m.shown_safety() {
                    ui.label(shown.name);
                    ui.label(shown.with_unit());
                    ui.end_row();
                }
            });
            ui.label("energy while refining");
            energy_plot_ui(ui, &p.energy_trace);
        });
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
pub(super) fn view_ui(ui: &mut egui::Ui, view: &ViewSettings, out: &mut CommandWriters) {
    egui::CollapsingHeader::new("View")
        .default_open(false)
        .show(ui, |ui| view_settings_ui(ui, view, out));
}

fn view_settings_ui(ui: &mut egui::Ui, view: &ViewSettings, out: &mut CommandWriters) {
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
    ui.horizontal_wrapped(|ui| {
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
    let (mut seed, mut frames, mut path_colour) =
        (view.show_seed, view.show_frames, view.path_colour);
    ui.checkbox(&mut seed, "show A* seed");
    ui.checkbox(&mut frames, "show the frame positions");
    egui::ComboBox::from_label("path colour")
        .selected_text(path_colour.as_str())
        .show_ui(ui, |ui| {
            for c in PathColour::ALL {
                ui.selectable_value(&mut path_colour, c, c.as_str());
            }
        });
    if (seed, frames, path_colour) != (view.show_seed, view.show_frames, view.path_colour) {
        out.view.write(ViewCommand::Overlays {
            seed,
            frames,
            path_colour,
        });
    }
    ui.horizontal_wrapped(|ui| {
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
pub(super) fn compare_ui(ui: &mut egui::Ui, view: &ViewSettings, out: &mut CommandWriters) {
    egui::CollapsingHeader::new(format!("Compare ({} pinned)", view.pinned.len()))
        .id_salt("compare")
        .default_open(false)
        .show(ui, |ui| pinned_ui(ui, view, out));
}

/// Each pinned plan: shown or not, its name in its colour, "use", and its metrics
/// wrapped to the panel's width below.
fn pinned_ui(ui: &mut egui::Ui, view: &ViewSettings, out: &mut CommandWriters) {
    ui.horizontal(|ui| {
        if ui.button("Pin plan").clicked() {
            out.view.write(ViewCommand::PinPlan);
        }
        if ui.button("Clear").clicked() {
            out.view.write(ViewCommand::ClearPinned);
        }
    });
    let headers = crate::plan::metrics::shown_headers();
    for (index, pin) in view.pinned.iter().enumerate() {
        ui.horizontal(|ui| {
            let mut visible = pin.visible;
            if ui.checkbox(&mut visible, "").changed() {
                out.view.write(ViewCommand::PinVisible { index, visible });
            }
            ui.colored_label(color32(pin.color), &pin.name);
            if ui
                .small_button("use")
                .on_hover_text("make this plan's weights current")
                .clicked()
            {
                out.edit.write(EditCommand::MakeCurrent(index));
            }
        });
        let shown = pin.plan.metrics.shown();
        let values: Vec<String> = headers
            .iter()
            .zip(&shown)
            .map(|(h, s)| format!("{h} {}", s.value))
            .collect();
        ui.add(egui::Label::new(egui::RichText::new(values.join(" · ")).small()).wrap());
    }
}

/// The weight sweep's settings, its button and its plot.
pub(super) fn sweep_ui(
    ui: &mut egui::Ui,
    sweep: &crate::app::sweep::Sweep,
    out: &mut CommandWriters,
) {
    egui::CollapsingHeader::new("Sweep a weight")
        .default_open(false)
        .show(ui, |ui| sweep_settings_ui(ui, sweep, out));
}

fn sweep_settings_ui(
    ui: &mut egui::Ui,
    sweep: &crate::app::sweep::Sweep,
    out: &mut CommandWriters,
) {
    let (mut name, mut start, mut stop, mut steps) =
        (sweep.name.clone(), sweep.start, sweep.stop, sweep.steps);
    ui.horizontal_wrapped(|ui| {
        egui::ComboBox::from_id_salt("sweep_name")
            .selected_text(name.clone())
            .show_ui(ui, |ui| {
                for s in WEIGHTS.iter().filter(|s| s.kind == WeightKind::Real) {
                    ui.selectable_value(&mut name, s.name.to_string(), s.label());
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
    let run = ui.add_enabled(!sweep.running(), egui::Button::new("Run sweep"));
    if run.clicked() {
        out.task.write(TaskCommand::RunSweep);
    }
    ui.add(egui::Label::new(&sweep.message).wrap());
    sweep_plot_ui(ui, sweep);
}

/// DaS, Rerun and screenshot exports; save and open.
pub(super) fn export_ui(ui: &mut egui::Ui, out: &mut CommandWriters) {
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
    ui.horizontal_wrapped(|ui| {
        if ui.button("Save (Ctrl+S)").clicked() {
            out.session.write(SessionCommand::Save);
        }
        if ui.button("Save as…").clicked() {
            out.export.write(ExportRequest::SaveAnnotationAsDialog);
        }
        if ui.button("Open… (Ctrl+O)").clicked() {
            out.export.write(ExportRequest::OpenAnnotationDialog);
        }
    });
}

/// Metrics against the swept weight: path length (orange), acceleration (cyan), and red
/// ticks where a plan violates.
pub(super) fn sweep_plot_ui(ui: &mut egui::Ui, sweep: &crate::app::sweep::Sweep) {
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

pub(super) fn energy_plot_ui(ui: &mut egui::Ui, trace: &[f32]) {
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

/// The source-vs-edited table (in the plan panel).
pub fn tracks_ui(ui: &mut egui::Ui, overlay: &TracksOverlay, out: &mut MessageWriter<ViewCommand>) {
    ui.separator();
    ui.strong("Video editing: source vs edited");
    let mut show = overlay.show;
    if ui
        .checkbox(&mut show, "show tracks (source blue, edited green)")
        .changed()
    {
        out.write(ViewCommand::ShowTracks(show));
    }
    egui::Grid::new("tracks_metrics")
        .striped(true)
        .show(ui, |ui| {
            for h in ["", "track dev.", "accel", "jerk", "path", "energy"] {
                ui.label(h);
            }
            ui.end_row();
            for (name, m) in [
                ("source", overlay.source_metrics),
                ("edited", overlay.edited_metrics),
            ] {
                ui.label(name);
                ui.label(format!("{:.3}", m.track_deviation));
                ui.label(format!("{:.1e}", m.acceleration));
                ui.label(format!("{:.1e}", m.jerk));
                ui.label(format!("{:.3}", m.path_length));
                ui.label(format!("{:.1e}", m.energy));
                ui.end_row();
            }
        });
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
