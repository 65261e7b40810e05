//! The editor: Bevy + egui plugins over the planner core (no planning maths here).
//!
//! [`EditorPlugin`] gathers one plugin per feature and runs the same with a window
//! ([`run_editor`], which adds the window's dialogs) or without one
//! ([`headless::run_headless`], rendering offscreen into an image). Systems are ordered
//! Input → Commands → Plan → Visualise → Ui.

pub mod benchmark;
pub mod camera;
pub mod cloud;
pub mod commands;
pub mod convert;
pub mod frame_times;
pub mod headless;
pub mod input;
pub mod landscape;
pub mod overlay;
pub mod planning;
pub mod state;
pub mod sweep;
pub mod tools;
pub mod tracks_view;
pub mod ui;
pub mod vlm_roles;

use std::path::PathBuf;
use std::sync::Arc;

use bevy::camera::Viewport;
use bevy::prelude::*;
use bevy::render::view::screenshot::{Screenshot, save_to_disk};
use bevy::window::{PrimaryWindow, WindowCloseRequested};
use bevy_egui::input::{egui_wants_any_keyboard_input, egui_wants_any_pointer_input};
use bevy_egui::{EguiPlugin, EguiPrimaryContextPass};

use camera::{CameraCommand, OrbitCamera};
use commands::{SessionCommand, open_scene};
use state::{Edit, PlanState, Session, ViewSettings};

/// Export and file actions (they may open native dialogs, so they are not edits).
#[derive(Message, Clone, Debug)]
pub enum ExportRequest {
    /// Export DaS inputs to a folder (a dialog asks when `None`).
    Das(Option<PathBuf>),
    /// Save a Rerun recording.
    Rerun(Option<PathBuf>),
    /// Save a screenshot of the window.
    Screenshot(Option<PathBuf>),
    /// Write the benchmark manifest of the session.
    BenchmarkManifest,
    /// Pick an annotation file to open.
    OpenAnnotationDialog,
}

/// Sizes of the egui panels (logical pixels), for the 3D viewport.
#[derive(Resource, Default, Clone, Copy, Debug)]
pub struct UiLayout {
    pub left: f32,
    pub right: f32,
    pub bottom: f32,
    /// Show the side panels (Tab toggles; headless scripts may hide them).
    pub hidden: bool,
    /// Whether a quit with unsaved edits waits for an answer.
    pub confirm_quit: bool,
}

/// System order within a frame.
#[derive(SystemSet, Debug, Clone, PartialEq, Eq, Hash)]
pub enum EditorSystems {
    Input,
    Commands,
    Plan,
    Visualise,
}

/// Whether the app renders to a window or to an offscreen image.
#[derive(Resource, Clone, Debug)]
pub enum RenderSurface {
    Window,
    Image(Handle<Image>, UVec2),
}

/// The whole editor, window-independent: one plugin per feature ([`SessionPlugin`]:
/// the annotation and its commands; [`PlanningPlugin`]: live planning, sweeps and VLM
/// roles; [`ViewportPlugin`]: camera, point cloud, landscape and overlays;
/// [`PanelsPlugin`]: the egui panels, shortcuts and exports). The window adds
/// [`WindowDialogsPlugin`] (quit and file questions).
pub struct EditorPlugin {
    pub scenes: Vec<PathBuf>,
    /// Autosave unsaved edits and recover them on open (off for headless runs, which
    /// must neither read nor leave editing state behind).
    pub autosave: bool,
    /// A video-editing session to show instead of scene folders.
    pub tracks: Option<tracks_view::TracksOverlay>,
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
        ));
    }
}

/// The open scene, the annotation being edited and every command queue, applied in
/// [`EditorSystems::Commands`]; autosave.
pub struct SessionPlugin {
    pub scenes: Vec<PathBuf>,
    pub autosave: bool,
    pub tracks: Option<tracks_view::TracksOverlay>,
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
            .insert_resource(plan)
            .init_resource::<ViewSettings>()
            .init_resource::<UiLayout>()
            .init_resource::<commands::SegmentCache>()
            .init_resource::<state::SegmentTool>()
            .add_message::<SessionCommand>()
            .add_message::<commands::EditCommand>()
            .add_message::<commands::ViewCommand>()
            .add_message::<commands::TaskCommand>()
            .add_message::<commands::SegmentCommand>()
            .add_systems(
                Update,
                (
                    commands::apply_session_commands,
                    commands::apply_segment_commands,
                    commands::apply_edit_commands,
                    commands::sync_scene_labels,
                    commands::apply_view_commands,
                    commands::apply_task_commands,
                    commands::autosave,
                )
                    .chain()
                    .in_set(EditorSystems::Commands),
            );
    }
}

/// Live re-planning on the task pool, weight sweeps and VLM role requests.
pub struct PlanningPlugin;

impl Plugin for PlanningPlugin {
    fn build(&self, app: &mut App) {
        app.init_resource::<planning::PlanTask>()
            .init_resource::<sweep::Sweep>()
            .init_resource::<vlm_roles::VlmRoles>()
            .add_systems(
                Update,
                (
                    planning::drive_planning,
                    sweep::drive_sweep,
                    vlm_roles::finish_vlm_request,
                )
                    .in_set(EditorSystems::Plan),
            );
    }
}

/// The 3D view: camera and its commands, the point cloud and the object ghost, the cost
/// landscape, path overlays, video tracks, picking tools and the viewport beside the
/// panels.
pub struct ViewportPlugin;

impl Plugin for ViewportPlugin {
    fn build(&self, app: &mut App) {
        cloud::register_material(app);
        app.init_resource::<tools::Hover>()
            .init_resource::<landscape::LandscapeLegend>()
            .init_resource::<frame_times::FrameTimes>()
            .insert_resource(ClearColor(Color::srgb(0.07, 0.075, 0.09)))
            .add_message::<CameraCommand>()
            .init_gizmo_group::<overlay::PathGizmos>()
            .add_systems(Startup, (overlay::configure_gizmos, spawn_camera))
            .add_systems(
                Update,
                (
                    frame_times::record_frame_time,
                    frame_times::report_frame_times
                        .after(frame_times::record_frame_time)
                        .run_if(resource_exists::<frame_times::FrameStatsReport>),
                    (
                        (camera::orbit_input, tools::tool_input)
                            .run_if(not(egui_wants_any_pointer_input)),
                        tools::update_hover,
                    )
                        .in_set(EditorSystems::Input),
                    camera::apply_camera_commands
                        .after(commands::apply_edit_commands)
                        .in_set(EditorSystems::Commands),
                    (
                        camera::fit_camera_to_scene,
                        camera::sync_camera_transform,
                        cloud::update_point_cloud,
                        cloud::update_object_ghost,
                        landscape::update_landscape,
                        overlay::animate_playback,
                        overlay::draw_overlays,
                        tracks_view::draw_tracks,
                        landscape::draw_path_on_terrain,
                        apply_viewport,
                    )
                        .chain()
                        .in_set(EditorSystems::Visualise),
                ),
            );
    }
}

/// The egui panels, keyboard shortcuts and the exports they ask for (on the task pool).
pub struct PanelsPlugin;

impl Plugin for PanelsPlugin {
    fn build(&self, app: &mut App) {
        app.add_message::<ExportRequest>()
            .init_resource::<ExportTasks>()
            .add_systems(
                Update,
                (
                    input::keyboard_shortcuts
                        .run_if(not(egui_wants_any_keyboard_input))
                        .in_set(EditorSystems::Input),
                    handle_exports
                        .after(camera::apply_camera_commands)
                        .before(commands::autosave)
                        .in_set(EditorSystems::Commands),
                    finish_exports.in_set(EditorSystems::Plan),
                ),
            )
            .add_systems(EguiPrimaryContextPass, ui::editor_ui);
    }
}

/// The questions only a window asks: quitting with unsaved edits, an autosave found on
/// open, a file changed on disk under a save (headless scripts fail instead).
pub struct WindowDialogsPlugin;

impl Plugin for WindowDialogsPlugin {
    fn build(&self, app: &mut App) {
        app.add_systems(EguiPrimaryContextPass, file_dialogs);
    }
}

fn spawn_camera(
    mut commands: Commands,
    surface: Res<RenderSurface>,
    adapter: Option<Res<bevy::render::renderer::RenderAdapterInfo>>,
) {
    // 4× MSAA multiplied a software rasteriser's frame time by 2.7 (lavapipe, teaser);
    // GPUs keep it for smooth gizmo lines.
    let msaa = if cloud::is_software_adapter(adapter.as_deref()) {
        Msaa::Off
    } else {
        Msaa::Sample4
    };
    let target = match &*surface {
        RenderSurface::Image(handle, _) => {
            Some(bevy::camera::RenderTarget::Image(handle.clone().into()))
        }
        RenderSurface::Window => None,
    };
    let mut e = commands.spawn((
        Camera3d::default(),
        Camera { ..default() },
        Projection::Perspective(PerspectiveProjection::default()),
        bevy::core_pipeline::tonemapping::Tonemapping::None,
        msaa,
        OrbitCamera::default(),
        Transform::IDENTITY,
    ));
    if let Some(t) = &target {
        e.insert(t.clone());
    }
    // egui gets its own full-size camera drawn on top, so shrinking the 3D viewport
    // never changes the size egui lays out in.
    let mut ui = commands.spawn((
        Camera2d,
        Camera {
            order: 1,
            clear_color: ClearColorConfig::None,
            ..default()
        },
        bevy::camera::visibility::RenderLayers::none(),
        bevy_egui::PrimaryEguiContext,
        msaa,
    ));
    if let Some(t) = target {
        ui.insert(t);
    }
}

/// Keeps the 3D viewport out from under the side panels.
fn apply_viewport(
    layout: Res<UiLayout>,
    surface: Res<RenderSurface>,
    window: Query<&Window, With<PrimaryWindow>>,
    mut cams: Query<&mut Camera, With<OrbitCamera>>,
) {
    let (size, scale) = match &*surface {
        RenderSurface::Window => match window.single() {
            Ok(w) => (
                UVec2::new(w.physical_width(), w.physical_height()),
                w.scale_factor(),
            ),
            Err(_) => return,
        },
        RenderSurface::Image(_, size) => (*size, 1.0),
    };
    let (left, right, bottom) = if layout.hidden {
        (0.0, 0.0, 0.0)
    } else {
        (layout.left, layout.right, layout.bottom)
    };
    // Inside the target whatever the panels claim (panels wider than a small render
    // target once put the viewport past its edge: a wgpu validation error).
    let min = UVec2::new(16, 16).min(size);
    let pos = UVec2::new(((left * scale) as u32).min(size.x - min.x), 0);
    let cut = UVec2::new(((left + right) * scale) as u32, (bottom * scale) as u32);
    let view = size
        .saturating_sub(cut)
        .max(min)
        .min(size.saturating_sub(pos));
    for mut cam in &mut cams {
        let want = Some(Viewport {
            physical_position: pos,
            physical_size: view,
            ..default()
        });
        if cam
            .viewport
            .as_ref()
            .map(|v| (v.physical_position, v.physical_size))
            != want
                .as_ref()
                .map(|v| (v.physical_position, v.physical_size))
        {
            cam.viewport = want;
        }
    }
}

fn default_export_dir(scene: &crate::scene::Scene, what: &str) -> PathBuf {
    scene.dir.join(format!("{what}-{}", plan_stamp()))
}

fn plan_stamp() -> String {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    format!("{secs}")
}

/// Exports running on the task pool (DaS render and encode, Rerun recordings, the
/// benchmark manifest): the editor stays responsive while they write. Each ends with
/// its status message.
#[derive(Resource, Default)]
pub struct ExportTasks {
    running: Vec<bevy::tasks::Task<Result<String, String>>>,
    /// Exports finished so far (scripts wait for theirs).
    pub finished: u64,
}

impl ExportTasks {
    fn spawn(
        &mut self,
        job: impl std::future::Future<Output = Result<String, String>> + Send + 'static,
    ) {
        self.running
            .push(bevy::tasks::AsyncComputeTaskPool::get().spawn(job));
    }

    /// Whether an export is still writing.
    pub fn busy(&self) -> bool {
        !self.running.is_empty()
    }
}

/// Collects finished exports and shows their messages.
fn finish_exports(mut exports: ResMut<ExportTasks>, mut edit: ResMut<Edit>) {
    let exports = &mut *exports;
    let mut i = 0;
    while i < exports.running.len() {
        match bevy::tasks::futures::check_ready(&mut exports.running[i]) {
            Some(result) => {
                match result {
                    Ok(message) => edit.message = message,
                    Err(why) => edit.fail(why),
                }
                drop(exports.running.swap_remove(i));
                exports.finished += 1;
            }
            None => i += 1,
        }
    }
}

fn handle_exports(
    mut reader: MessageReader<ExportRequest>,
    mut commands: Commands,
    session: Res<Session>,
    plan: Res<PlanState>,
    surface: Res<RenderSurface>,
    mut edit: ResMut<Edit>,
    mut out: MessageWriter<SessionCommand>,
    mut exports: ResMut<ExportTasks>,
) {
    for req in reader.read() {
        let Some(scene) = &session.scene else {
            continue;
        };
        let windowed = matches!(*surface, RenderSurface::Window);
        match req {
            ExportRequest::Das(dir) => {
                let Some(p) = &plan.plan else {
                    edit.fail("no plan to export");
                    continue;
                };
                let dir = match dir {
                    Some(d) => d.clone(),
                    None if windowed => match rfd::FileDialog::new()
                        .set_directory(&scene.dir)
                        .pick_folder()
                    {
                        Some(d) => d,
                        None => continue,
                    },
                    None => default_export_dir(scene, "das"),
                };
                let mut scene_now = (**scene).clone();
                scene_now.annotation = edit.annotation.clone();
                let plan = p.clone();
                edit.message = format!("exporting DaS inputs to {}…", dir.display());
                exports.spawn(async move {
                    let options = crate::export::das::DasOptions::default();
                    match crate::export::das::export_das(&scene_now, &plan, &options, &dir) {
                        Ok(r) => Ok(format!(
                            "DaS inputs written to {} ({:.0} ms)",
                            r.dir.display(),
                            r.render_ms + r.encode_ms
                        )),
                        Err(e) => Err(format!("export failed: {e}")),
                    }
                });
            }
            ExportRequest::Rerun(path) => {
                let path = path.clone().unwrap_or_else(|| {
                    scene
                        .dir
                        .join(format!("{}-{}.rrd", scene.name, plan_stamp()))
                });
                let mut scene_now = (**scene).clone();
                scene_now.annotation = edit.annotation.clone();
                let plan = plan.plan.clone();
                edit.message = format!("writing the Rerun recording {}…", path.display());
                exports.spawn(async move {
                    match crate::export::rerun_log::write_recording(
                        &path,
                        &scene_now,
                        plan.as_deref(),
                        None,
                    ) {
                        Ok(()) => Ok(format!("Rerun recording written to {}", path.display())),
                        Err(e) => Err(e.to_string()),
                    }
                });
            }
            ExportRequest::Screenshot(path) => {
                let path = path
                    .clone()
                    .unwrap_or_else(|| PathBuf::from(format!("optiworld-{}.png", plan_stamp())));
                let shot = match &*surface {
                    RenderSurface::Window => Screenshot::primary_window(),
                    RenderSurface::Image(h, _) => Screenshot::image(h.clone()),
                };
                commands.spawn(shot).observe(save_to_disk(path.clone()));
                edit.message = format!("screenshot → {}", path.display());
            }
            ExportRequest::BenchmarkManifest => {
                let path = session
                    .paths
                    .first()
                    .and_then(|p| p.parent())
                    .map_or(PathBuf::from("manifest.jsonl"), |d| {
                        d.join("manifest.jsonl")
                    });
                let paths = session.paths.clone();
                edit.message = "writing the benchmark manifest…".into();
                exports.spawn(async move {
                    match benchmark::write_manifest(&paths, &path) {
                        Ok(n) => Ok(format!(
                            "benchmark manifest with {n} examples → {}",
                            path.display()
                        )),
                        Err(e) => Err(format!("manifest failed: {e}")),
                    }
                });
            }
            ExportRequest::OpenAnnotationDialog => {
                if windowed
                    && let Some(f) = rfd::FileDialog::new()
                        .add_filter("annotation", &["json"])
                        .set_directory(&scene.dir)
                        .pick_file()
                {
                    out.write(SessionCommand::LoadAnnotation(f));
                }
            }
        }
    }
}

/// The questions the editor asks in its window: quitting with unsaved edits, an
/// autosave found on open, a file changed on disk under a save. Each answer is an
/// [`SessionCommand`]; nothing here writes files or exits by itself.
fn file_dialogs(
    mut contexts: bevy_egui::EguiContexts,
    mut close: MessageReader<WindowCloseRequested>,
    mut layout: ResMut<UiLayout>,
    edit: Res<Edit>,
    mut out: MessageWriter<SessionCommand>,
    mut exit: MessageWriter<AppExit>,
) -> Result {
    for _ in close.read() {
        if edit.dirty {
            layout.confirm_quit = true;
        } else {
            exit.write(AppExit::Success);
        }
    }
    let ctx = contexts.ctx_mut()?;
    use bevy_egui::egui;
    let modal = |title: &str| {
        egui::Window::new(title.to_string())
            .collapsible(false)
            .resizable(false)
            .anchor(egui::Align2::CENTER_CENTER, egui::Vec2::ZERO)
    };
    match &edit.prompt {
        Some(state::Prompt::Recover(r)) => {
            modal("Unsaved edits found").show(ctx, |ui| {
                ui.label(format!(
                    "{} holds edits that were not saved{}, newer than {}.",
                    r.autosave.display(),
                    r.modified.map(age_text).unwrap_or_default(),
                    edit.file
                        .as_ref()
                        .map_or(String::new(), |f| f.path.display().to_string())
                ));
                ui.horizontal(|ui| {
                    use crate::editing::annotation_file::RecoveryChoice as C;
                    for (label, hint, choice) in [
                        ("Recover", "continue with the autosave's edits", C::Recover),
                        ("Discard", "delete the autosave, keep the file", C::Discard),
                        (
                            "Keep both",
                            "keep the file; write the edits to a copy beside it",
                            C::KeepBoth,
                        ),
                    ] {
                        if ui.button(label).on_hover_text(hint).clicked() {
                            out.write(SessionCommand::ResolveRecovery(choice));
                        }
                    }
                });
            });
            return Ok(());
        }
        Some(state::Prompt::Conflict { .. }) => {
            modal("File changed on disk").show(ctx, |ui| {
                ui.label(format!(
                    "{} was changed since it was opened (another editor or a script). \
                     Saving now would replace those changes.",
                    edit.file
                        .as_ref()
                        .map_or(String::new(), |f| f.path.display().to_string())
                ));
                ui.horizontal(|ui| {
                    use commands::ConflictChoice as C;
                    for (label, choice) in [
                        ("Overwrite", C::Overwrite),
                        ("Save mine as a copy", C::SaveCopy),
                        ("Cancel", C::Cancel),
                    ] {
                        if ui.button(label).clicked() {
                            out.write(SessionCommand::ResolveConflict(choice));
                        }
                    }
                });
            });
            return Ok(());
        }
        None => {}
    }
    if !layout.confirm_quit {
        return Ok(());
    }
    modal("Unsaved changes").show(ctx, |ui| {
        ui.label("The annotation has unsaved edits.");
        ui.horizontal(|ui| {
            // The exit is written by the command once the file is saved (a failed or
            // refused save does not quit).
            if ui.button("Save and quit").clicked() {
                out.write(SessionCommand::SaveAndQuit);
                layout.confirm_quit = false;
            }
            if ui.button("Quit without saving").clicked() {
                out.write(SessionCommand::QuitWithoutSaving);
            }
            if ui.button("Cancel").clicked() {
                layout.confirm_quit = false;
            }
        });
    });
    Ok(())
}

/// ", N minutes ago" for a file time.
fn age_text(t: std::time::SystemTime) -> String {
    match std::time::SystemTime::now().duration_since(t) {
        Ok(d) if d.as_secs() < 120 => format!(", {} s ago", d.as_secs()),
        Ok(d) if d.as_secs() < 7200 => format!(", {} min ago", d.as_secs() / 60),
        Ok(d) => format!(", {} h ago", d.as_secs() / 3600),
        Err(_) => String::new(),
    }
}

/// Opens the editor window on `scenes` (the first is shown); `frame_stats` prints the
/// frame times to stderr every so often.
pub fn run_editor(
    scenes: Vec<PathBuf>,
    tracks: Option<tracks_view::TracksOverlay>,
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
