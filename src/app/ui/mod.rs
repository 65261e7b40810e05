//! The egui panels ([`PanelsPlugin`]): scene/annotation on the left, planning on the
//! right, a status bar, legends over the 3D view and the help overlay. Panels only send commands; they redraw
//! from state every frame.

mod overlays;
mod plan_panel;
mod scene_panel;

use bevy::prelude::*;
use bevy_egui::input::egui_wants_any_keyboard_input;
use bevy_egui::{EguiContexts, EguiPrimaryContextPass, egui};

use super::commands::CommandWriters;
use super::frame_times::FrameTimes;
use super::landscape::LandscapeLegend;
use super::schedule::EditorSystems;
use super::state::{Edit, PlanState, SegmentTool, Session, UiLayout, ViewSettings};
use super::sweep::Sweep;
use super::tools::Hover;
use super::tracks_view::TracksOverlay;
use super::vlm_roles::VlmRoles;
use overlays::{brush_cursor_ui, help_ui, legends_ui, status_bar_ui};
use plan_panel::{compare_ui, export_ui, plan_result_ui, sweep_ui, view_ui, weights_ui};
use scene_panel::{
    annotation_ui, label_edits_ui, labels_ui, scene_list_ui, segment_tool_ui, vlm_row,
};

/// The egui panels and the keyboard shortcuts.
pub struct PanelsPlugin;

impl Plugin for PanelsPlugin {
    fn build(&self, app: &mut App) {
        app.add_systems(
            Update,
            super::input::keyboard_shortcuts
                .run_if(not(egui_wants_any_keyboard_input))
                .in_set(EditorSystems::Input),
        )
        .add_systems(EguiPrimaryContextPass, editor_ui);
    }
}

/// The side panels' widths (logical pixels), each at most a quarter of the window.
const LEFT_WIDTH: f32 = 270.0;
const RIGHT_WIDTH: f32 = 300.0;

/// How far a panel's content reaches past what its scroll area shows, across and down
/// (logical pixels; ≤ 0 where all of it is in view without scrolling).
fn overflow<R>(out: &egui::scroll_area::ScrollAreaOutput<R>) -> [f32; 2] {
    let shown = out.inner_rect.size();
    [out.content_size.x - shown.x, out.content_size.y - shown.y]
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
    sweep: Res<Sweep>,
    tracks: Option<Res<TracksOverlay>>,
    vlm: Res<VlmRoles>,
    frames: Res<FrameTimes>,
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
    // Each side panel has a fixed width, at most a quarter of the window, so the 3D view
    // keeps at least half of it (at 960 px wide: 240 px panels, a 480 px view) and no
    // tool's options move the view under the cursor; what is taller than the window
    // scrolls.
    let budget = (0.25 * ctx.viewport_rect().width()).max(120.0);
    let left = egui::Panel::left("scene_panel")
        .exact_size(LEFT_WIDTH.min(budget))
        .show(&mut root, |ui| {
            egui::ScrollArea::vertical()
                .auto_shrink(false)
                .show(ui, |ui| {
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
                })
        });
    let right = egui::Panel::right("plan_panel")
        .exact_size(RIGHT_WIDTH.min(budget))
        .show(&mut root, |ui| {
            egui::ScrollArea::vertical()
                .auto_shrink(false)
                .show(ui, |ui| {
                    ui.heading("Plan");
                    weights_ui(ui, &edit, &mut out);
                    ui.separator();
                    plan_result_ui(ui, &edit, &plan, &view, &mut out);
                    ui.separator();
                    export_ui(ui, &mut out);
                    ui.separator();
                    view_ui(ui, &view, &mut out);
                    compare_ui(ui, &view, &mut out);
                    sweep_ui(ui, &sweep, &mut out);
                    if let Some(t) = tracks.as_deref() {
                        plan_panel::tracks_ui(ui, t, &mut out.view);
                    }
                })
        });
    let bottom = egui::Panel::bottom("status").show(&mut root, |ui| {
        status_bar_ui(ui, &session, &edit, &plan, &hover, &frames);
    });

    layout.left = left.response.rect.width();
    layout.right = right.response.rect.width();
    layout.overflow = [overflow(&left.inner), overflow(&right.inner)];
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
