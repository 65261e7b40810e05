//! The 3D view ([`ViewportPlugin`]): the camera and its commands, the point cloud and
//! the object ghost, the cost landscape, path overlays, video tracks, picking tools, and
//! the viewport kept beside the panels.

use bevy::camera::Viewport;
use bevy::prelude::*;
use bevy::window::PrimaryWindow;
use bevy_egui::input::egui_wants_any_pointer_input;

use super::camera::{self, CameraCommand, OrbitCamera};
use super::edit_commands::apply_edit_commands;
use super::schedule::EditorSystems;
use super::state::{RenderSurface, UiLayout};
use super::{cloud, frame_times, landscape, overlay, steer_tool, tools, tracks_view, turn_tool};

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
            .init_resource::<steer_tool::SteerDrag>()
            .init_resource::<steer_tool::SketchStroke>()
            .init_resource::<turn_tool::TurnDrag>()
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
                        (
                            camera::orbit_input,
                            tools::tool_input
                                .after(tools::update_hover)
                                .after(tools::first_tool_for_scene),
                            steer_tool::steer_input.after(tools::update_hover),
                            steer_tool::sketch_input.after(tools::update_hover),
                            turn_tool::turn_input,
                        )
                            .run_if(not(egui_wants_any_pointer_input)),
                        tools::update_hover,
                        tools::first_tool_for_scene,
                    )
                        .in_set(EditorSystems::Input),
                    camera::apply_camera_commands
                        .after(apply_edit_commands)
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
