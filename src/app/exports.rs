//! The exports and file actions the panels and scripts ask for ([`ExportRequest`],
//! [`ExportsPlugin`]): DaS inputs, Rerun recordings, screenshots and the benchmark
//! manifest, written on the task pool so the editor stays responsive.

use std::path::PathBuf;

use bevy::prelude::*;
use bevy::render::view::screenshot::{Screenshot, ScreenshotCaptured};

use super::benchmark;
use super::camera::apply_camera_commands;
use super::schedule::EditorSystems;
use super::session::{SessionCommand, autosave};
use super::state::{Edit, PlanState, RenderSurface, Session};

/// Applies [`ExportRequest`]s after the camera moved (a screenshot sees the new view)
/// and collects the finished exports.
pub struct ExportsPlugin;

impl Plugin for ExportsPlugin {
    fn build(&self, app: &mut App) {
        app.add_message::<ExportRequest>()
            .init_resource::<ExportTasks>()
            .init_resource::<PathPrompt>()
            .add_systems(
                Update,
                (
                    handle_exports
                        .after(apply_camera_commands)
                        .before(autosave)
                        .in_set(EditorSystems::Commands),
                    finish_exports.in_set(EditorSystems::Plan),
                ),
            );
    }
}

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
    /// Open this annotation file (a path typed in [`PathPrompt`]).
    OpenAnnotation(PathBuf),
}

/// A path the editor asks for in its own window: where no native file dialog can open
/// (no desktop portal, no zenity or kdialog), or the one that opened was closed without a
/// choice, the action does not end there — the path is typed in, from a default beside
/// the scene ([`super::window_dialogs`] shows it).
#[derive(Resource, Default, Debug)]
pub struct PathPrompt {
    pub ask: Option<PathAsk>,
}

/// One path asked for: what it is for and the text typed so far.
#[derive(Clone, Debug, PartialEq)]
pub struct PathAsk {
    pub purpose: PathPurpose,
    pub text: String,
}

/// What a typed path is for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PathPurpose {
    /// The folder DaS inputs are exported to.
    DasFolder,
    /// An annotation file to open.
    AnnotationFile,
}

impl PathAsk {
    /// The question, for the prompt's title.
    pub fn title(&self) -> &'static str {
        match self.purpose {
            PathPurpose::DasFolder => "Export DaS inputs to",
            PathPurpose::AnnotationFile => "Open the annotation",
        }
    }

    /// The request the typed path makes (`None` while it is empty).
    pub fn request(&self) -> Option<ExportRequest> {
        let text = self.text.trim();
        if text.is_empty() {
            return None;
        }
        let path = PathBuf::from(text);
        Some(match self.purpose {
            PathPurpose::DasFolder => ExportRequest::Das(Some(path)),
            PathPurpose::AnnotationFile => ExportRequest::OpenAnnotation(path),
        })
    }
}

/// What the status bar says when no native dialog gave a path.
const NO_DIALOG: &str =
    "no path chosen in a file dialog (none may open on this desktop): type it in the window";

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
    mut prompt: ResMut<PathPrompt>,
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
                        None => {
                            warn!("{NO_DIALOG}");
                            edit.message = NO_DIALOG.into();
                            prompt.ask = Some(PathAsk {
                                purpose: PathPurpose::DasFolder,
                                text: default_export_dir(scene, "das").display().to_string(),
                            });
                            continue;
                        }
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
                commands.spawn(shot).observe(save_png(path.clone()));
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
                if !windowed {
                    continue;
                }
                match rfd::FileDialog::new()
                    .add_filter("annotation", &["json"])
                    .set_directory(&scene.dir)
                    .pick_file()
                {
                    Some(f) => {
                        out.write(SessionCommand::LoadAnnotation(f));
                    }
                    None => {
                        warn!("{NO_DIALOG}");
                        edit.message = NO_DIALOG.into();
                        prompt.ask = Some(PathAsk {
                            purpose: PathPurpose::AnnotationFile,
                            text: scene.annotation_path.display().to_string(),
                        });
                    }
                }
            }
            ExportRequest::OpenAnnotation(f) => {
                if f.is_file() {
                    out.write(SessionCommand::LoadAnnotation(f.clone()));
                } else {
                    edit.fail(format!("{}: no such annotation file", f.display()));
                }
            }
        }
    }
}

/// Writes a captured screenshot as PNG through `files::write_atomic` (Bevy's
/// `save_to_disk` writes to the path directly, through any link planted there).
fn save_png(path: PathBuf) -> impl FnMut(On<ScreenshotCaptured>) {
    move |shot: On<ScreenshotCaptured>| {
        let written = shot
            .image
            .clone()
            .try_into_dynamic()
            .map_err(|e| e.to_string())
            .and_then(|img| {
                let rgb = img.to_rgb8();
                crate::files::write_png(
                    &path,
                    rgb.width(),
                    rgb.height(),
                    ::image::ExtendedColorType::Rgb8,
                    rgb.as_raw(),
                )
                .map_err(|e| e.to_string())
            });
        match written {
            Ok(()) => info!("screenshot written to {}", path.display()),
            Err(e) => error!("screenshot {}: {e}", path.display()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_typed_path_makes_its_request_and_an_empty_one_none() {
        let mut ask = PathAsk {
            purpose: PathPurpose::DasFolder,
            text: "  /tmp/out/das  ".into(),
        };
        assert!(matches!(
            ask.request(),
            Some(ExportRequest::Das(Some(p))) if p == std::path::Path::new("/tmp/out/das")
        ));
        ask.purpose = PathPurpose::AnnotationFile;
        assert!(matches!(
            ask.request(),
            Some(ExportRequest::OpenAnnotation(_))
        ));
        ask.text = "   ".into();
        assert!(ask.request().is_none());
    }
}
