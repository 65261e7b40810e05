//! The editor: Bevy + egui plugins over the planner core (no planning maths here).
//!
//! [`EditorPlugin`] gathers one plugin per feature, each in its own module with its
//! systems, and runs the same with a window ([`run_editor`], which adds the window's
//! dialogs) or without one ([`headless::run_headless`], rendering offscreen into an
//! image). Systems are ordered as [`schedule::EditorSystems`] says.

pub mod benchmark;
pub mod camera;
pub mod cloud;
pub mod commands;
pub mod convert;
pub mod edit_commands;
pub mod exports;
pub mod frame_times;
pub mod headless;
pub mod input;
pub mod landscape;
pub mod modifiers;
pub mod overlay;
pub mod planning;
pub mod schedule;
pub mod script_steps;
pub mod scripted_input;
pub mod segmenting;
pub mod session;
pub mod state;
pub mod steer_tool;
pub mod sweep;
pub mod task_commands;
pub mod tools;
pub mod tracks_view;
pub mod turn_tool;
pub mod ui;
pub mod view_commands;
pub mod viewport;
pub mod vlm_roles;
pub mod window_dialogs;

use std::path::PathBuf;

use bevy::prelude::*;
use bevy_egui::EguiPlugin;

use exports::ExportsPlugin;
use planning::PlanningPlugin;
use schedule::EditorSystems;
use session::SessionPlugin;
use state::RenderSurface;
use tracks_view::TracksOverlay;
use ui::PanelsPlugin;
use viewport::ViewportPlugin;
use window_dialogs::WindowDialogsPlugin;

/// The whole editor, window-independent: one plugin per feature ([`SessionPlugin`]:
/// the annotation and its commands; [`PlanningPlugin`]: live planning, sweeps and VLM
/// roles; [`ViewportPlugin`]: camera, point cloud, landscape and overlays;
/// [`PanelsPlugin`]: the egui panels and shortcuts; [`ExportsPlugin`]: the exports they
/// ask for). The window adds
/// [`WindowDialogsPlugin`] (quit and file questions).
pub struct EditorPlugin {
    pub scenes: Vec<PathBuf>,
    /// Autosave unsaved edits and recover them on open (off for headless runs, which
    /// must neither read nor leave editing state behind).
    pub autosave: bool,
    /// A video-editing session to show instead of scene folders.
    pub tracks: Option<TracksOverlay>,
}

impl Plugin for EditorPlugin {
    fn build(&self, app: &mut App) {
        app.configure_sets(
            Update,
            (
                EditorSystems::Input,
                EditorSystems::Commands,
                EditorSystems::Plan,
                EditorSystems::Visualise,
            )
                .chain(),
        )
        .add_plugins((
            SessionPlugin {
                scenes: self.scenes.clone(),
                autosave: self.autosave,
                tracks: self.tracks.clone(),
            },
            PlanningPlugin,
            ViewportPlugin,
            PanelsPlugin,
            ExportsPlugin,
        ));
    }
}

/// Opens the editor window on `scenes` (the first is shown); `frame_stats` prints the
/// frame times to stderr every so often.
pub fn run_editor(
    scenes: Vec<PathBuf>,
    tracks: Option<TracksOverlay>,
    frame_stats: Option<std::time::Duration>,
) -> AppExit {
    let mut app = App::new();
    if let Some(every) = frame_stats {
        app.insert_resource(frame_times::FrameStatsReport { every });
    }
    app.add_plugins(DefaultPlugins.set(WindowPlugin {
        primary_window: Some(Window {
            title: "OptiWorld Studio".into(),
            resolution: (1600, 960).into(),
            ..default()
        }),
        close_when_requested: false,
        ..default()
    }))
    .add_plugins(EguiPlugin::default())
    .insert_resource(bevy_egui::EguiGlobalSettings {
        auto_create_primary_context: false,
        ..default()
    })
    .insert_resource(RenderSurface::Window)
    .add_plugins((
        EditorPlugin {
            scenes,
            autosave: true,
            tracks,
        },
        WindowDialogsPlugin,
    ))
    .run()
}
