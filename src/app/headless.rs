//! Headless mode: the same editor plugins without a window, rendering offscreen into an
//! image (any Vulkan/GL adapter, Mesa's lavapipe included; no X server), driven by a
//! script whose steps go through the same commands the UI sends.
//!
//! Waits are on real readiness, never on frame counts: "plan settled" means the newest
//! edit has been planned and shown; a screenshot is taken once two consecutive captures
//! are identical and not blank (render pipelines compiled, meshes uploaded). A step that
//! does not complete within its timeout fails with a message and exit code 1.
//!
//! Each screenshot `NAME.png` comes with `NAME.json`: the camera's clip-from-scene matrix,
//! the 3D viewport rectangle in image pixels, and the projected refined path, seed and
//! goal, so tests can check pixels where things must appear. Each plan taken is saved as
//! `NAME.plan.json`.

use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use bevy::app::ScheduleRunnerPlugin;
use bevy::asset::RenderAssetUsages;
use bevy::prelude::*;
use bevy::render::render_resource::{Extent3d, TextureDimension, TextureFormat, TextureUsages};
use bevy::render::view::screenshot::{Screenshot, ScreenshotCaptured};
use bevy::window::ExitCondition;
use bevy_egui::{EguiGlobalSettings, EguiPlugin};
use serde::{Deserialize, Serialize};

use super::camera::{CameraCommand, OrbitCamera};
use super::commands::EditorCommand;
use super::convert::arr_to_bevy;
use super::planning::{PlanTask, plan_settled};
use super::state::{ColorMode, Edit, LandscapeMode, PlanState, Session, ViewSettings};
use super::tools::projector;
use super::{EditorPlugin, ExportRequest, RenderSurface, UiLayout};
pub use crate::editing::script::{CameraStep, Script, Step};
use crate::plan::Variant;
use crate::scene::Goal;

/// What the sidecar of a screenshot holds.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct ShotInfo {
    pub image: String,
    pub size: [u32; 2],
    /// x, y, width, height of the 3D view in image pixels.
    pub viewport: [f32; 4],
    /// Column-major clip-from-scene matrix of the camera.
    pub clip_from_scene: Vec<f32>,
    /// Projected points (image pixels) of the refined curve, the seed and the goal(s).
    pub path_px: Vec<[f32; 2]>,
    pub seed_px: Vec<[f32; 2]>,
    pub goal_px: Vec<[f32; 2]>,
    pub variant: Option<Variant>,
    pub plan: Option<String>,
}

#[derive(Resource)]
struct Runner {
    script: Script,
    out: PathBuf,
    step: usize,
    started: Instant,
    phase: Phase,
    captured: Arc<Mutex<Option<Image>>>,
    previous: Option<Vec<u8>>,
    captures: usize,
    /// Frames run since the current step started, and when the last frame ran.
    frames: usize,
    last_frame: Instant,
    /// The longest frame of the current step.
    slowest_frame: Duration,
    failure: Option<String>,
}

#[derive(PartialEq, Debug)]
enum Phase {
    Start,
    Capture,
    Done,
}

/// Runs `script` on `scene` headless, writing into `out`. Returns an error message on failure.
pub fn run_headless(
    scene: PathBuf,
    annotation: Option<PathBuf>,
    tracks: Option<super::tracks_view::TracksOverlay>,
    script: Script,
    out: PathBuf,
) -> Result<(), String> {
    script.validate()?;
    std::fs::create_dir_all(&out).map_err(|e| format!("{}: {e}", out.display()))?;
    let size = UVec2::new(script.size[0].max(64), script.size[1].max(64));
    let mut script = script;
    if let Some(a) = annotation {
        script.steps.insert(0, Step::LoadAnnotation(a));
    }
    let mut app = App::new();
    app.add_plugins(
        DefaultPlugins
            .set(WindowPlugin {
                primary_window: None,
                exit_condition: ExitCondition::DontExit,
                close_when_requested: false,
                ..default()
            })
            .disable::<bevy::winit::WinitPlugin>(),
    )
    .add_plugins(ScheduleRunnerPlugin::run_loop(Duration::from_millis(2)))
    .add_plugins(EguiPlugin::default());
    app.world_mut()
        .resource_mut::<EguiGlobalSettings>()
        .auto_create_primary_context = false;
    let image = {
        let mut img = Image::new_fill(
            Extent3d {
                width: size.x,
                height: size.y,
                depth_or_array_layers: 1,
            },
            TextureDimension::D2,
            &[0, 0, 0, 255],
            TextureFormat::Rgba8UnormSrgb,
            RenderAssetUsages::default(),
        );
        img.texture_descriptor.usage = TextureUsages::TEXTURE_BINDING
            | TextureUsages::COPY_SRC
            | TextureUsages::COPY_DST
            | TextureUsages::RENDER_ATTACHMENT;
        app.world_mut().resource_mut::<Assets<Image>>().add(img)
    };
    app.insert_resource(RenderSurface::Image(image, size));
    app.add_plugins(EditorPlugin {
        scenes: vec![scene],
        autosave: false,
        tracks,
    });
    let failure = Arc::new(Mutex::new(None::<String>));
    app.insert_resource(Runner {
        script,
        out,
        step: 0,
        started: Instant::now(),
        phase: Phase::Start,
        captured: Arc::new(Mutex::new(None)),
        previous: None,
        captures: 0,
        frames: 0,
        last_frame: Instant::now(),
        slowest_frame: Duration::ZERO,
        failure: None,
    });
    app.insert_resource(FailureSink(failure.clone()));
    app.add_systems(Update, run_script.after(super::EditorSystems::Visualise));
    let exit = app.run();
    if let Some(f) = failure.lock().ok().and_then(|f| f.clone()) {
        return Err(f);
    }
    match exit {
        AppExit::Success => Ok(()),
        AppExit::Error(c) => Err(format!("headless run failed (code {c})")),
    }
}

#[derive(Resource)]
struct FailureSink(Arc<Mutex<Option<String>>>);

#[allow(clippy::too_many_arguments)]
fn run_script(
    mut runner: ResMut<Runner>,
    mut commands: Commands,
    session: Res<Session>,
    edit: Res<Edit>,
    plan: Res<PlanState>,
    task: Res<PlanTask>,
    mut view: ResMut<ViewSettings>,
    mut layout: ResMut<UiLayout>,
    surface: Res<RenderSurface>,
    cams: Query<(&Camera, &GlobalTransform), With<OrbitCamera>>,
    mut out: MessageWriter<EditorCommand>,
    mut cam_out: MessageWriter<CameraCommand>,
    mut export: MessageWriter<ExportRequest>,
    mut exit: MessageWriter<AppExit>,
    sink: Res<FailureSink>,
    mut sweep: ResMut<super::sweep::Sweep>,
) {
    let runner = &mut *runner;
    if runner.phase == Phase::Done {
        return;
    }
    runner.frames += 1;
    runner.slowest_frame = runner.slowest_frame.max(runner.last_frame.elapsed());
    runner.last_frame = Instant::now();
    let fail = |runner: &mut Runner, exit: &mut MessageWriter<AppExit>, msg: String| {
        eprintln!("headless: {msg}");
        if let Ok(mut f) = sink.0.lock() {
            *f = Some(msg.clone());
        }
        runner.failure = Some(msg);
        runner.phase = Phase::Done;
        exit.write(AppExit::error());
    };
    if session.scene.is_none() {
        let why = session.load_error.clone().unwrap_or_default();
        fail(runner, &mut exit, format!("scene failed to load: {why}"));
        return;
    }
    let timeout = Duration::from_secs_f32(runner.script.timeout_s.clamp(1.0, 3600.0));
    if runner.started.elapsed() > timeout {
        let step = runner.script.steps.get(runner.step).cloned();
        fail(
            runner,
            &mut exit,
            format!(
                "step {} {:?} did not complete within {:?}",
                runner.step, step, timeout
            ),
        );
        return;
    }
    // A script cannot answer questions: a save refused because the file changed on disk
    // fails the run (nothing was overwritten).
    if let Some(super::state::Prompt::Conflict { .. }) = &edit.prompt {
        fail(runner, &mut exit, edit.message.clone());
        return;
    }
    let Some(step) = runner.script.steps.get(runner.step).cloned() else {
        runner.phase = Phase::Done;
        exit.write(AppExit::Success);
        return;
    };
    let settled = plan_settled(&plan, &edit, &task);
    let next = |runner: &mut Runner| {
        runner.step += 1;
        runner.started = Instant::now();
        runner.phase = Phase::Start;
        runner.previous = None;
        runner.captures = 0;
        runner.frames = 0;
        runner.slowest_frame = Duration::ZERO;
    };
    match step {
        Step::LoadAnnotation(p) => {
            out.write(EditorCommand::LoadAnnotation(p));
            next(runner);
        }
        Step::SelectObject(id) => {
            out.write(EditorCommand::SelectObject(id));
            next(runner);
        }
        Step::SetGoal { pixel, point, add } => {
            out.write(EditorCommand::SetGoal {
                goal: Goal { pixel, point },
                add,
            });
            next(runner);
        }
        Step::Paint {
            points,
            radius,
            role,
            risk,
            erase,
        } => {
            let Some(scene) = &session.scene else { return };
            let Ok((camera, t)) = cams.single() else {
                return;
            };
            let offset = camera
                .viewport
                .as_ref()
                .map_or(Vec2::ZERO, |v| v.physical_position.as_vec2());
            let stroke: Vec<(f32, f32)> = points
                .iter()
                .map(|p| (p[0] - offset.x, p[1] - offset.y))
                .collect();
            let Some(pixels) = super::tools::brush_pixels(scene, camera, t, &stroke, radius) else {
                return;
            };
            out.write(EditorCommand::Paint {
                pixels,
                role,
                risk,
                erase,
            });
            next(runner);
        }
        Step::Set(map) => {
            for (name, value) in map {
                out.write(EditorCommand::SetWeight { name, value });
            }
            next(runner);
        }
        Step::Variant(v) => {
            out.write(EditorCommand::SetVariant(v));
            next(runner);
        }
        Step::ColorMode(m) => match ColorMode::parse(&m) {
            Some(m) => {
                out.write(EditorCommand::SetColorMode(m));
                next(runner);
            }
            None => fail(
                runner,
                &mut exit,
                format!("unknown colour mode {m:?} (photo, role, risk, cost)"),
            ),
        },
        Step::Landscape(m) => {
            let mode = match m.as_str() {
                "off" => LandscapeMode::Off,
                "slice" => LandscapeMode::Slice,
                "terrain" => LandscapeMode::Terrain,
                _ => {
                    return fail(
                        runner,
                        &mut exit,
                        format!("unknown landscape {m:?} (off, slice, terrain)"),
                    );
                }
            };
            out.write(EditorCommand::SetLandscape(mode));
            next(runner);
        }
        Step::SliceQuantity(q) => {
            view.slice_quantity = match q.as_str() {
                "potential" => crate::editing::slice::SliceQuantity::Potential,
                "stretch" => crate::editing::slice::SliceQuantity::Stretch,
                _ => return fail(runner, &mut exit, format!("unknown slice quantity {q:?}")),
            };
            next(runner);
        }
        Step::Camera(c) => {
            let cmd = match c {
                CameraStep::Named(n) if n == "photo" => CameraCommand::Photo,
                CameraStep::Named(n) if n == "top" => CameraCommand::TopDown,
                CameraStep::Named(n) if n == "focus" => CameraCommand::FocusObject,
                CameraStep::Named(n) => {
                    return fail(
                        runner,
                        &mut exit,
                        format!("unknown camera {n:?} (photo, top, focus or {{yaw, pitch}})"),
                    );
                }
                CameraStep::Orbit {
                    yaw,
                    pitch,
                    distance,
                } => CameraCommand::Orbit {
                    yaw_deg: yaw,
                    pitch_deg: pitch,
                    distance,
                },
            };
            // Views that depend on the plan wait for it.
            if !settled {
                return;
            }
            cam_out.write(cmd);
            next(runner);
        }
        Step::Frame(f) => {
            out.write(EditorCommand::SetFrame(f));
            next(runner);
        }
        Step::PathColor(c) => {
            view.path_by_speed = c != "flat";
            next(runner);
        }
        Step::Panels(show) => {
            layout.hidden = !show;
            next(runner);
        }
        Step::WaitPlan => {
            if settled {
                next(runner);
            }
        }
        Step::Sweep {
            name,
            start,
            stop,
            steps,
        } => {
            if !settled {
                return;
            }
            match runner.phase {
                Phase::Start => {
                    sweep.name = name;
                    sweep.start = start;
                    sweep.stop = stop;
                    sweep.steps = steps;
                    sweep.start(&session, &edit);
                    runner.phase = Phase::Capture;
                }
                _ => {
                    if !sweep.running() {
                        println!("sweep: {}", sweep.message);
                        next(runner);
                    }
                }
            }
        }
        Step::ExportDas(dir) => {
            if settled {
                export.write(ExportRequest::Das(Some(dir)));
                next(runner);
            }
        }
        Step::Save => {
            out.write(EditorCommand::Save);
            next(runner);
        }
        Step::Autosave => {
            out.write(EditorCommand::Autosave);
            next(runner);
        }
        Step::Quit => {
            runner.phase = Phase::Done;
            exit.write(AppExit::Success);
        }
        Step::Screenshot(name) => {
            if !settled {
                return;
            }
            let RenderSurface::Image(handle, size) = &*surface else {
                return;
            };
            match runner.phase {
                Phase::Start => {
                    request_capture(&mut commands, handle, runner);
                    runner.phase = Phase::Capture;
                }
                Phase::Capture => {
                    let got = runner.captured.lock().ok().and_then(|mut c| c.take());
                    let Some(img) = got else { return };
                    runner.captures += 1;
                    let data = img.data.clone().unwrap_or_default();
                    let blank = data.chunks(4).all(|p| p[..3] == data[..3]);
                    let stable = runner.previous.as_ref() == Some(&data) && !blank;
                    if stable {
                        match save_shot(&runner.out, &name, &img, *size, &cams, &plan, edit.variant)
                        {
                            Ok(()) => {
                                println!(
                                    "  {:.1} s, {} frames (slowest {:.0} ms), {} captures",
                                    runner.started.elapsed().as_secs_f32(),
                                    runner.frames,
                                    runner.slowest_frame.as_secs_f32() * 1e3,
                                    runner.captures
                                );
                                next(runner)
                            }
                            Err(e) => fail(runner, &mut exit, e),
                        }
                    } else {
                        if runner.captures.is_multiple_of(10) {
                            let diff = runner
                                .previous
                                .as_ref()
                                .map_or(0, |p| p.iter().zip(&data).filter(|(a, b)| a != b).count());
                            eprintln!(
                                "headless: waiting for a stable frame ({} captures, {diff} bytes changed)",
                                runner.captures
                            );
                        }
                        runner.previous = Some(data);
                        request_capture(&mut commands, handle, runner);
                    }
                }
                Phase::Done => {}
            }
        }
    }
}

fn request_capture(commands: &mut Commands, handle: &Handle<Image>, runner: &Runner) {
    let sink = runner.captured.clone();
    commands.spawn(Screenshot::image(handle.clone())).observe(
        move |shot: On<ScreenshotCaptured>| {
            if let Ok(mut s) = sink.lock() {
                *s = Some(shot.image.clone());
            }
        },
    );
}

fn save_shot(
    out: &Path,
    name: &str,
    img: &Image,
    size: UVec2,
    cams: &Query<(&Camera, &GlobalTransform), With<OrbitCamera>>,
    plan: &PlanState,
    variant: Variant,
) -> Result<(), String> {
    let rgba = img
        .clone()
        .try_into_dynamic()
        .map_err(|e| format!("screenshot conversion: {e}"))?
        .to_rgb8();
    let png = out.join(format!("{name}.png"));
    rgba.save(&png)
        .map_err(|e| format!("{}: {e}", png.display()))?;
    let (camera, t) = cams.single().map_err(|e| e.to_string())?;
    let pr = projector(camera, t).ok_or("camera has no viewport")?;
    let offset = camera
        .viewport
        .as_ref()
        .map_or(Vec2::ZERO, |v| v.physical_position.as_vec2());
    let project = |p: [f32; 3]| -> Option<[f32; 2]> {
        let (x, y, _) = pr.project(&crate::math::vec3(p))?;
        Some([x + offset.x, y + offset.y])
    };
    let (mut path_px, mut seed_px, mut goal_px) = (Vec::new(), Vec::new(), Vec::new());
    let mut plan_file = None;
    if let Some(p) = &plan.plan {
        path_px = p.curve.iter().filter_map(|q| project(*q)).collect();
        seed_px = p.seed.iter().filter_map(|q| project(*q)).collect();
        goal_px = project(p.goal_surface).into_iter().collect();
        let f = out.join(format!("{name}.plan.json"));
        p.save(&f).map_err(|e| e.to_string())?;
        plan_file = Some(f.display().to_string());
    }
    let _ = arr_to_bevy;
    let info = ShotInfo {
        image: png.display().to_string(),
        size: [size.x, size.y],
        viewport: [offset.x, offset.y, pr.width, pr.height],
        clip_from_scene: pr.view_proj.as_slice().to_vec(),
        path_px,
        seed_px,
        goal_px,
        variant: Some(variant),
        plan: plan_file,
    };
    let json = out.join(format!("{name}.json"));
    std::fs::write(
        &json,
        serde_json::to_string_pretty(&info).unwrap_or_default(),
    )
    .map_err(|e| format!("{}: {e}", json.display()))?;
    println!("screenshot {}", png.display());
    Ok(())
}

#[cfg(test)]
mod script_tests {
    use super::*;

    fn script(json: &str) -> Result<(), String> {
        let s: Script = serde_json::from_str(json).map_err(|e| e.to_string())?;
        s.validate()
    }

    #[test]
    fn hostile_scripts_are_refused() {
        assert!(script(r#"{"steps": []}"#).is_ok());
        assert!(script(r#"{"timeout_s": 1e20, "steps": []}"#).is_err());
        assert!(script(r#"{"timeout_s": -1, "steps": []}"#).is_err());
        assert!(script(r#"{"size": [100000, 100000], "steps": []}"#).is_err());
        let sweep = r#"{"steps": [{"sweep": {"name": "safe", "start": 0, "stop": 3, "steps": 100000000}}]}"#;
        assert!(script(sweep).is_err());
        assert!(script(r#"{"steps": [{"screenshot": "../../x"}]}"#).is_err());
        assert!(script(r#"{"steps": [{"screenshot": "/tmp/x"}]}"#).is_err());
        assert!(script(r#"{"steps": [{"screenshot": "shot"}]}"#).is_ok());
    }
}
