//! What is drawn over the 3D view: the status bar, the legends, the brush cursor and the
//! help overlay.

use bevy::prelude::*;
use bevy_egui::egui;

use crate::app::landscape::LandscapeLegend;
use crate::app::state::{ColorMode, Edit, LandscapeMode, PlanState, Session, ViewSettings};
use crate::app::tools::Hover;
use crate::editing::slice::heat_color;
use crate::scene::{PointStatus, Role};
use crate::world::roles::resolve_label_roles;

/// Saved state, the frame time, the last message and what is under the cursor (label,
/// role, filter verdict, distances).
pub(super) fn status_bar_ui(
    ui: &mut egui::Ui,
    session: &Session,
    edit: &Edit,
    plan: &PlanState,
    hover: &Hover,
    frames: &crate::app::frame_times::FrameTimes,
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
pub(super) fn brush_cursor_ui(ctx: &egui::Context, view: &ViewSettings, hover: &Hover, left: f32) {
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
pub(super) fn help_ui(ctx: &egui::Context) {
    egui::Window::new("Shortcuts (F1)")
        .collapsible(false)
        .show(ctx, |ui| {
            for (k, v) in crate::app::input::SHORTCUTS {
                ui.horizontal(|ui| {
                    ui.strong(*k);
                    ui.label(*v);
                });
            }
        });
}

/// The colour-mode legend and the landscape's colour bar, top right of the 3D view.
pub(super) fn legends_ui(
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
                (
                    crate::app::cloud::filter_color(s),
                    format!("{name}: {n}{unit}"),
                )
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

pub(super) fn color32(c: [f32; 3]) -> egui::Color32 {
    egui::Color32::from_rgb(
        (c[0] * 255.0) as u8,
        (c[1] * 255.0) as u8,
        (c[2] * 255.0) as u8,
    )
}
