//! How the editor shows things ([`ViewCommand`]): never part of the annotation, never
//! undone.

use bevy::prelude::*;

use super::state::{ColorMode, LandscapeMode, Pinned, PlanState, Tool, UiLayout, ViewSettings};
use super::tracks_view::TracksOverlay;
use crate::editing::slice::SliceQuantity;
use crate::scene::Role;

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
        path_colour: super::state::PathColour,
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

/// Applies [`ViewCommand`]s.
pub fn apply_view_commands(
    mut commands: MessageReader<ViewCommand>,
    mut view: ResMut<ViewSettings>,
    plan: Res<PlanState>,
    mut tracks: Option<ResMut<TracksOverlay>>,
    mut layout: ResMut<UiLayout>,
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
                path_colour,
            } => {
                view.show_seed = seed;
                view.show_frames = frames;
                view.path_colour = path_colour;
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
        view.pinned.push(Pinned {
            name,
            plan: p.clone(),
            color,
            visible: true,
        });
    }
}
