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

use super::EditorPlugin;
use super::camera::OrbitCamera;
use super::commands::CommandWriters;
use super::convert::arr_to_bevy;
use super::edit_commands::{EditCommand, LabelCommand};
use super::exports::{ExportRequest, ExportTasks};
use super::planning::{PlanTask, plan_settled};
use super::script_steps::{camera_command, step_messages};
use super::scripted_input::ScriptedInput;
use super::state::{Edit, PlanState, RenderSurface, Session, ViewSettings};
use super::sweep::Sweep;
use super::task_commands::TaskCommand;
use super::tools::projector;
pub use crate::editing::script::{CameraStep, Script, Step};
use crate::plan::Variant;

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
    /// Projected via-points the plan passes, in order.
    #[serde(default)]
    pub via_px: Vec<[f32; 2]>,
    pub variant: Option<Variant>,
    pub plan: Option<String>,
    /// The side panels' content beyond what they show without scrolling, across and
    /// down, logical pixels (`[left, right]`; ≤ 0 where nothing is cut); `None` while
    /// the panels are hidden.
    #[serde(default)]
    pub panel_overflow: Option<[[f32; 2]; 2]>,
}

#[derive(Resource)]
struct Runner {
    script: Script,
    out: PathBuf,
    step: usize,
    started: Instant,
    phase: Phase,
    /// Sweeps finished before this step started its own.
    sweeps_before: u64,
    /// Exports finished before this step started its own.
    exports_before: u64,
    captured: Arc<Mutex<Option<Image>>>,
    previous: Option<Vec<u8>>,
    captures: usize,
    /// Frames run since the current step started, and when the last frame ran.
    frames: usize,
    last_frame: Instant,
    /// The longest frame of the current step.
    slowest_frame: Duration,
    failure: Option<String>,
    /// The editor's failure count when the script started or last checked (`None`
    /// before the first frame): a step that adds one fails the script.
    failures_seen: Option<u64>,
    /// The step whose commands were sent last (the one a new failure belongs to).
    acting: usize,
    /// When the current step started and what it is, for the [`watchdog`].
    heartbeat: Arc<Mutex<(Instant, String)>>,
}

/// How long past a step's timeout the watchdog waits for the script to end by itself
/// before it ends the process.
const WATCHDOG_GRACE: Duration = Duration::from_secs(5);

/// Ends the process when a step runs past its timeout and the script could not stop it:
/// work that blocks the frame loop (or a plan that never yields) would otherwise keep
/// the run going forever. The script's own timeout check fails it first when it can.
fn watchdog(heartbeat: Arc<Mutex<(Instant, String)>>, timeout: Duration) {
    std::thread::spawn(move || {
        loop {
            std::thread::sleep(Duration::from_millis(200));
            let Ok(beat) = heartbeat.lock() else { return };
            let (started, step) = (beat.0, beat.1.clone());
            drop(beat);
            if started.elapsed() > timeout + WATCHDOG_GRACE {
                eprintln!(
                    "error: {step} did not complete within {timeout:?}; its work did not \
                     stop, so the run ends here"
                );
                std::process::exit(1);
            }
        }
    });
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
    script.validate().map_err(|e| e.to_string())?;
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
    app.insert_resource(RenderSurface::Image(image, size))
        .insert_resource(super::exports::ExportRoot(out.clone()))
        .add_plugins(super::scripted_input::ScriptedInputPlugin);
    app.add_plugins(EditorPlugin {
        scenes: vec![scene],
        autosave: false,
        tracks,
    });
    let failure = Arc::new(Mutex::new(None::<String>));
    let heartbeat = Arc::new(Mutex::new((Instant::now(), step_name(&script, 0))));
    watchdog(
        heartbeat.clone(),
        Duration::from_secs_f32(script.timeout_s.clamp(1.0, 3600.0)),
    );
    app.insert_resource(Runner {
        script,
        out,
        step: 0,
        started: Instant::now(),
        phase: Phase::Start,
        sweeps_before: 0,
        exports_before: 0,
        captured: Arc::new(Mutex::new(None)),
        previous: None,
        captures: 0,
        frames: 0,
        last_frame: Instant::now(),
        slowest_frame: Duration::ZERO,
        failure: None,
        failures_seen: None,
        acting: 0,
        heartbeat,
    });
    app.insert_resource(FailureSink(failure.clone()));
    app.add_systems(
        Update,
        run_script.after(super::schedule::EditorSystems::Visualise),
    );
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

/// How a step went this frame.
enum Progress {
    /// Not yet: the same step runs again next frame.
    Wait,
    Next,
    Fail(String),
    Quit,
}

/// The editor state a script step reads.
#[derive(bevy::ecs::system::SystemParam)]
struct ScriptView<'w, 's> {
    session: Res<'w, Session>,
    edit: Res<'w, Edit>,
    plan: Res<'w, PlanState>,
    task: Res<'w, PlanTask>,
    view: Res<'w, ViewSettings>,
    sweep: Res<'w, Sweep>,
    exports: Res<'w, ExportTasks>,
    surface: Res<'w, RenderSurface>,
    layout: Res<'w, super::state::UiLayout>,
    cams: Query<'w, 's, (&'static Camera, &'static GlobalTransform), With<OrbitCamera>>,
}

fn run_script(
    mut runner: ResMut<Runner>,
    mut commands: Commands,
    state: ScriptView,
    mut input: ResMut<ScriptedInput>,
    mut out: CommandWriters,
    mut exit: MessageWriter<AppExit>,
    sink: Res<FailureSink>,
) {
    let runner = &mut *runner;
    if runner.phase == Phase::Done {
        return;
    }
    runner.frames += 1;
    runner.slowest_frame = runner.slowest_frame.max(runner.last_frame.elapsed());
    runner.last_frame = Instant::now();
    let seen = *runner.failures_seen.get_or_insert(state.edit.failures);
    let progress = match blocked(runner, &state) {
        Some(why) => Progress::Fail(why),
        // A command of an earlier step (or of this one, still waiting) was refused.
        None if state.edit.failures > seen => Progress::Fail(format!(
            "{} failed: {}",
            step_name(&runner.script, runner.acting),
            state.edit.message
        )),
        None => match runner.script.steps.get(runner.step).cloned() {
            None if state.exports.busy() => Progress::Wait,
            None => Progress::Quit,
            Some(step) => {
                runner.acting = runner.step;
                match run_step(runner, step, &state, &mut commands, &mut out, &mut input) {
                    // Every failure names the step it ended.
                    Progress::Fail(why) => Progress::Fail(format!(
                        "{} failed: {why}",
                        step_name(&runner.script, runner.acting)
                    )),
                    other => other,
                }
            }
        },
    };
    match progress {
        Progress::Wait => {}
        Progress::Next => {
            runner.step += 1;
            runner.started = Instant::now();
            if let Ok(mut beat) = runner.heartbeat.lock() {
                *beat = (runner.started, step_name(&runner.script, runner.step));
            }
            runner.phase = Phase::Start;
            runner.previous = None;
            runner.captures = 0;
            runner.frames = 0;
            runner.slowest_frame = Duration::ZERO;
        }
        Progress::Quit => {
            runner.phase = Phase::Done;
            exit.write(AppExit::Success);
        }
        Progress::Fail(msg) => {
            if let Ok(mut f) = sink.0.lock() {
                *f = Some(msg.clone());
            }
            runner.failure = Some(msg);
            runner.phase = Phase::Done;
            exit.write(AppExit::error());
        }
    }
}

/// Step `i` as the script wrote it, for messages: `step 3 {"set":{"safe":-1.0}}`.
fn step_name(script: &Script, i: usize) -> String {
    let json = script
        .steps
        .get(i)
        .and_then(|s| serde_json::to_string(s).ok())
        .unwrap_or_default();
    format!("step {i} {json}")
}

/// Why the script cannot go on at all: no scene, the step's timeout, or a question (a
/// save refused because the file changed on disk; nothing was overwritten).
fn blocked(runner: &Runner, state: &ScriptView) -> Option<String> {
    if state.session.scene.is_none() {
        let why = state.session.load_error.clone().unwrap_or_default();
        return Some(format!("scene failed to load: {why}"));
    }
    let timeout = Duration::from_secs_f32(runner.script.timeout_s.clamp(1.0, 3600.0));
    if runner.started.elapsed() > timeout {
        return Some(format!(
            "{} did not complete within {:?}",
            step_name(&runner.script, runner.step),
            timeout
        ));
    }
    if let Some(super::state::Prompt::Conflict { .. }) = &state.edit.prompt {
        return Some(state.edit.message.clone());
    }
    None
}

/// One frame of step `step`.
fn run_step(
    runner: &mut Runner,
    step: Step,
    state: &ScriptView,
    commands: &mut Commands,
    out: &mut CommandWriters,
    input: &mut ScriptedInput,
) -> Progress {
    if let Some(messages) = step_messages(&step, &state.view) {
        return match messages {
            Ok(messages) => {
                messages.into_iter().for_each(|m| out.send(m));
                Progress::Next
            }
            Err(why) => Progress::Fail(why),
        };
    }
    let settled = plan_settled(&state.plan, &state.edit, &state.task);
    match step {
        Step::Paint {
            points,
            radius,
            role,
            risk,
            erase,
        } => match paint_pixels(state, &points, radius) {
            Some(pixels) => {
                out.edit.write(EditCommand::Paint {
                    pixels,
                    role,
                    risk,
                    erase,
                });
                Progress::Next
            }
            None => Progress::Wait,
        },
        Step::Segment {
            pixels,
            name,
            object,
            tolerance,
        } => segment_step(state, pixels, name, object, tolerance, out),
        Step::LabelPaint {
            id,
            points,
            radius,
            erase,
        } => match paint_pixels(state, &points, radius) {
            Some(pixels) => {
                out.edit.write(EditCommand::Label(LabelCommand::Paint {
                    id,
                    pixels,
                    erase,
                }));
                Progress::Next
            }
            None => Progress::Wait,
        },
        Step::Camera(c) => match camera_command(c) {
            // Views that depend on the plan wait for it.
            Ok(_) if !settled => Progress::Wait,
            Ok(cmd) => {
                out.camera.write(cmd);
                Progress::Next
            }
            Err(why) => Progress::Fail(why),
        },
        Step::WaitPlan if settled => Progress::Next,
        Step::Sweep { .. } | Step::ExportDas(_) | Step::Screenshot(_) if !settled => Progress::Wait,
        Step::Sweep {
            name,
            start,
            stop,
            steps,
        } => sweep_step(runner, (name, start, stop, steps), state, out),
        Step::ExportDas(dir) => export_step(runner, dir, state, out),
        // Nothing is left half-written.
        Step::Quit if state.exports.busy() => Progress::Wait,
        Step::Quit => Progress::Quit,
        Step::Screenshot(name) => screenshot_step(runner, &name, state, commands),
        Step::WaitPlan => Progress::Wait,
        Step::Key(name) => key_step(runner, &name, input),
        Step::Click {
            at,
            pixel,
            shift,
            ctrl,
        } => click_step(runner, (at, pixel), (shift, ctrl), state, input),
        // Sent above ([`step_messages`]): listed here so that a new step nobody handles
        // does not compile, instead of waiting for its timeout.
        Step::LoadAnnotation(_)
        | Step::SelectObject(_)
        | Step::SetGoal { .. }
        | Step::Via { .. }
        | Step::DragPath { .. }
        | Step::ClearVia {}
        | Step::GoalRotation(_)
        | Step::AllowTilt(_)
        | Step::SketchRoute { .. }
        | Step::Set(_)
        | Step::Variant(_)
        | Step::ColorMode(_)
        | Step::Landscape(_)
        | Step::SliceQuantity(_)
        | Step::Frame(_)
        | Step::PathColor(_)
        | Step::Panels(_)
        | Step::Save
        | Step::Autosave
        | Step::ProposeLabels {}
        | Step::RenameLabel { .. }
        | Step::DeleteLabel { .. } => Progress::Next,
    }
}

/// A segment step: the grow from its seed pixels, as a label command.
fn segment_step(
    state: &ScriptView,
    pixels: Vec<[u32; 2]>,
    name: String,
    object: bool,
    tolerance: Option<f32>,
    out: &mut CommandWriters,
) -> Progress {
    let Some(scene) = state.session.scene.as_ref() else {
        return Progress::Wait;
    };
    let mut seeds = Vec::new();
    for [u, v] in pixels {
        if u as usize >= scene.width || v as usize >= scene.height {
            return Progress::Fail(format!(
                "segment pixel ({u}, {v}) is outside the {}x{} image",
                scene.width, scene.height
            ));
        }
        seeds.push(v as usize * scene.width + u as usize);
    }
    let mut options = crate::editing::segment::GrowOptions::default();
    if let Some(t) = tolerance {
        options.depth_step = t;
    }
    out.edit.write(EditCommand::Label(LabelCommand::Segment {
        seeds,
        options,
        name,
        object,
    }));
    Progress::Next
}

/// A sweep step: the settings and the run sent once, then waiting for it to finish.
fn sweep_step(
    runner: &mut Runner,
    (name, start, stop, steps): (String, f32, f32, usize),
    state: &ScriptView,
    out: &mut CommandWriters,
) -> Progress {
    match runner.phase {
        Phase::Start => {
            out.task.write(TaskCommand::SweepSettings {
                name,
                start,
                stop,
                steps,
            });
            out.task.write(TaskCommand::RunSweep);
            runner.sweeps_before = state.sweep.finished;
            runner.phase = Phase::Capture;
            Progress::Wait
        }
        _ if state.sweep.finished > runner.sweeps_before => {
            println!("sweep: {}", state.sweep.message);
            Progress::Next
        }
        _ => Progress::Wait,
    }
}

/// A DaS export step: the export asked for once, then waiting until it has written.
fn export_step(
    runner: &mut Runner,
    dir: std::path::PathBuf,
    state: &ScriptView,
    out: &mut CommandWriters,
) -> Progress {
    match runner.phase {
        Phase::Start => {
            // Inside --out (the script's validation keeps the name relative), through
            // real folders only: a planted link there would lead the export elsewhere.
            let dir = match crate::files::create_folder_in(&runner.out, &dir) {
                Ok(dir) => dir,
                Err(e) => return Progress::Fail(e.to_string()),
            };
            out.export.write(ExportRequest::Das(Some(dir)));
            runner.exports_before = state.exports.finished;
            runner.phase = Phase::Capture;
            Progress::Wait
        }
        // The export runs on the task pool; the step ends when it has written.
        _ if state.exports.finished > runner.exports_before => Progress::Next,
        _ => Progress::Wait,
    }
}

/// One frame of a key step, pressed as a person presses it: down for one frame, then up.
fn key_step(runner: &Runner, name: &str, input: &mut ScriptedInput) -> Progress {
    let chord = match crate::editing::script::KeyChord::parse(name) {
        Ok(c) => c,
        Err(e) => return Progress::Fail(e),
    };
    let first = runner.frames == 1;
    let done = if first {
        input.press_chord(&chord)
    } else {
        input.release_chord(&chord)
    };
    match done {
        Err(e) => Progress::Fail(e),
        Ok(()) if first => Progress::Wait,
        Ok(()) => Progress::Next,
    }
}

/// One frame of a click step, made as a person makes it: the pointer put there first
/// (the hover picks the point under it), then the left button down for one frame.
fn click_step(
    runner: &Runner,
    (at, pixel): (Option<[f32; 2]>, Option<[u32; 2]>),
    (shift, ctrl): (bool, bool),
    state: &ScriptView,
    input: &mut ScriptedInput,
) -> Progress {
    match runner.frames {
        1 => {
            let point = match (at, pixel) {
                (Some([x, y]), _) => Some(Vec2::new(x, y)),
                (None, Some(px)) => match window_point_of_pixel(state, px) {
                    Ok(p) => p,
                    Err(e) => return Progress::Fail(e),
                },
                (None, None) => None,
            };
            let Some(point) = point else {
                return Progress::Fail("the clicked point is not in the view".into());
            };
            input.pointer = Some(point);
            Progress::Wait
        }
        2 => {
            input.press_left(shift, ctrl);
            Progress::Wait
        }
        _ => {
            input.release_left(shift, ctrl);
            Progress::Next
        }
    }
}

/// Where the 3D view shows image pixel `[u, v]` of the scene, in window coordinates
/// (`None` where it is behind the camera or outside the view).
fn window_point_of_pixel(state: &ScriptView, [u, v]: [u32; 2]) -> Result<Option<Vec2>, String> {
    let scene = state.session.scene.as_ref().ok_or("no scene")?;
    let (u, v) = (u as usize, v as usize);
    if u >= scene.width || v >= scene.height {
        return Err(format!(
            "click pixel ({u}, {v}) is outside the {}x{} image",
            scene.width, scene.height
        ));
    }
    let i = v * scene.width + u;
    if !scene.valid[i] {
        return Err(format!("click pixel ({u}, {v}) has no point"));
    }
    let Ok((camera, t)) = state.cams.single() else {
        return Ok(None);
    };
    let Some(pr) = projector(camera, t) else {
        return Ok(None);
    };
    let left = if state.layout.hidden {
        0.0
    } else {
        state.layout.left
    };
    Ok(pr
        .project(&crate::math::vec3(scene.points[i]))
        .filter(|&(x, y, _)| x >= 0.0 && y >= 0.0 && x < pr.width && y < pr.height)
        .map(|(x, y, _)| Vec2::new(x + left, y)))
}

/// The point-map pixels under a brush stroke given in image pixels.
fn paint_pixels(state: &ScriptView, points: &[[f32; 2]], radius: f32) -> Option<Vec<u32>> {
    let scene = state.session.scene.as_ref()?;
    let (camera, t) = state.cams.single().ok()?;
    let offset = camera
        .viewport
        .as_ref()
        .map_or(Vec2::ZERO, |v| v.physical_position.as_vec2());
    let stroke: Vec<(f32, f32)> = points
        .iter()
        .map(|p| (p[0] - offset.x, p[1] - offset.y))
        .collect();
    super::tools::brush_pixels(scene, None, camera, t, &stroke, radius)
}

/// Captures until two consecutive captures are identical and not blank, then saves.
fn screenshot_step(
    runner: &mut Runner,
    name: &str,
    state: &ScriptView,
    commands: &mut Commands,
) -> Progress {
    let RenderSurface::Image(handle, size) = &*state.surface else {
        return Progress::Wait;
    };
    match runner.phase {
        Phase::Start => {
            request_capture(commands, handle, runner);
            runner.phase = Phase::Capture;
            Progress::Wait
        }
        Phase::Capture => {
            let got = runner.captured.lock().ok().and_then(|mut c| c.take());
            let Some(img) = got else {
                return Progress::Wait;
            };
            runner.captures += 1;
            let data = img.data.clone().unwrap_or_default();
            let blank = data.chunks(4).all(|p| p[..3] == data[..3]);
            if runner.previous.as_ref() == Some(&data) && !blank {
                let variant = state.edit.variant;
                return match save_shot(&runner.out, name, &img, *size, state, variant) {
                    Ok(()) => {
                        println!(
                            "  {:.1} s, {} frames (slowest {:.0} ms), {} captures",
                            runner.started.elapsed().as_secs_f32(),
                            runner.frames,
                            runner.slowest_frame.as_secs_f32() * 1e3,
                            runner.captures
                        );
                        Progress::Next
                    }
                    Err(e) => Progress::Fail(e),
                };
            }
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
            request_capture(commands, handle, runner);
            Progress::Wait
        }
        Phase::Done => Progress::Wait,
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
    state: &ScriptView,
    variant: Variant,
) -> Result<(), String> {
    let (cams, plan, layout) = (&state.cams, &*state.plan, &*state.layout);
    let rgba = img
        .clone()
        .try_into_dynamic()
        .map_err(|e| format!("screenshot conversion: {e}"))?
        .to_rgb8();
    // A name may hold sub-folders: real folders under --out, never a planted link.
    if let Some(parent) = std::path::Path::new(name).parent() {
        crate::files::create_folder_in(out, parent).map_err(|e| e.to_string())?;
    }
    let png = out.join(format!("{name}.png"));
    crate::files::write_png(
        &png,
        rgba.width(),
        rgba.height(),
        ::image::ExtendedColorType::Rgb8,
        rgba.as_raw(),
    )
    .map_err(|e| e.to_string())?;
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
    let mut via_px = Vec::new();
    let mut plan_file = None;
    if let Some(p) = &plan.plan {
        path_px = p.curve.iter().filter_map(|q| project(*q)).collect();
        seed_px = p.seed.iter().filter_map(|q| project(*q)).collect();
        goal_px = project(p.goal_surface).into_iter().collect();
        via_px = p.vias.iter().filter_map(|v| project(v.state)).collect();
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
        via_px,
        variant: Some(variant),
        plan: plan_file,
        panel_overflow: (!layout.hidden).then_some(layout.overflow),
    };
    let json = out.join(format!("{name}.json"));
    crate::files::write_atomic(
        &json,
        serde_json::to_string_pretty(&info)
            .unwrap_or_default()
            .as_bytes(),
    )
    .map_err(|e| e.to_string())?;
    println!("screenshot {}", png.display());
    Ok(())
}
