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
use crate::plan::Plan;
use crate::scene::Scene;

/// Applies [`ExportRequest`]s after the camera moved (a screenshot sees the new view)
/// and collects the finished exports.
pub struct ExportsPlugin;

impl Plugin for ExportsPlugin {
    fn build(&self, app: &mut App) {
        app.add_message::<ExportRequest>()
            .init_resource::<ExportTasks>()
            .init_resource::<PathPrompt>()
            .init_resource::<FileDialogs>()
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
    /// Pick a new file to save a copy of the annotation to.
    SaveAnnotationAsDialog,
    /// Save a copy of the annotation to this new file (a path typed in [`PathPrompt`]; an
    /// existing file is left as it is).
    SaveAnnotationAs(PathBuf),
}

/// Whether the editor asks native file dialogs (the desktop portal, zenity or kdialog,
/// through `rfd`) before its own path prompt: on unless `OPTIWORLD_NO_FILE_DIALOG` is set
/// (a desktop whose dialog hangs or is missing), and never without a window.
#[derive(Resource, Debug)]
pub struct FileDialogs {
    pub native: bool,
}

impl Default for FileDialogs {
    fn default() -> Self {
        Self {
            native: std::env::var_os("OPTIWORLD_NO_FILE_DIALOG").is_none(),
        }
    }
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
    /// A new file for a copy of the annotation.
    AnnotationCopy,
}

impl PathAsk {
    /// The question, for the prompt's title.
    pub fn title(&self) -> &'static str {
        match self.purpose {
            PathPurpose::DasFolder => "Export DaS inputs to",
            PathPurpose::AnnotationFile => "Open the annotation",
            PathPurpose::AnnotationCopy => "Save a copy of the annotation as",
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
            PathPurpose::AnnotationCopy => ExportRequest::SaveAnnotationAs(path),
        })
    }
}

/// What the status bar says when no native dialog gave a path.
const NO_DIALOG: &str =
    "no path chosen in a file dialog (none may open on this desktop): type it in the window";

/// Where exports go when no path is given and no dialog is asked: a headless run puts
/// them in its output folder (it leaves nothing beside the scene); without this
/// resource they go into the scene's folder.
#[derive(Resource, Clone, Debug)]
pub struct ExportRoot(pub PathBuf);

fn default_export_dir(
    scene: &crate::scene::Scene,
    root: Option<&ExportRoot>,
    what: &str,
) -> PathBuf {
    root.map_or(scene.dir.as_path(), |r| r.0.as_path())
        .join(format!("{what}-{}", plan_stamp()))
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
    (root, dialogs): (Option<Res<ExportRoot>>, Res<FileDialogs>),
) {
    let root = root.as_deref();
    for req in reader.read() {
        let Some(scene) = &session.scene else {
            continue;
        };
        let windowed = matches!(*surface, RenderSurface::Window);
        // A native dialog where there is a window and it is not turned off.
        let native = windowed && dialogs.native;
        match req {
            ExportRequest::Das(dir) => {
                let Some(p) = &plan.plan else {
                    edit.fail("no plan to export");
                    continue;
                };
                let dir = match dir {
                    Some(d) => d.clone(),
                    None if windowed => {
                        match native_dialog(native, scene, rfd::FileDialog::new())
                            .and_then(|d| d.pick_folder())
                        {
                            Some(d) => d,
                            None => {
                                let default = default_export_dir(scene, root, "das");
                                ask_path(&mut edit, &mut prompt, PathPurpose::DasFolder, default);
                                continue;
                            }
                        }
                    }
                    None => default_export_dir(scene, root, "das"),
                };
                let mut scene_now = (**scene).clone();
                scene_now.annotation = edit.annotation.clone();
                let plan = p.clone();
                edit.message = format!("exporting DaS inputs to {}…", dir.display());
                exports.spawn(async move { das_job(&scene_now, &plan, &dir) });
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
                exports.spawn(async move { rerun_job(&path, &scene_now, plan.as_deref()) });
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
                exports.spawn(async move { manifest_job(&paths, &path) });
            }
            ExportRequest::OpenAnnotationDialog
            | ExportRequest::SaveAnnotationAsDialog
            | ExportRequest::SaveAnnotationAs(_)
            | ExportRequest::OpenAnnotation(_) => {
                let to = AnnotationFileTo {
                    windowed,
                    native,
                    edit: &mut edit,
                    prompt: &mut prompt,
                    out: &mut out,
                };
                annotation_file_request(req, scene, to);
            }
        }
    }
}

/// Where an annotation-file request goes: the editor's state it reports in and asks
/// through, and the session it sends the open or the save to.
struct AnnotationFileTo<'a, 'w> {
    windowed: bool,
    native: bool,
    edit: &'a mut Edit,
    prompt: &'a mut PathPrompt,
    out: &'a mut MessageWriter<'w, SessionCommand>,
}

/// Opening an annotation file or saving a copy: through a native dialog where there is
/// one, the editor's own path prompt where not; a typed path is checked first (a copy
/// never replaces a file).
fn annotation_file_request(req: &ExportRequest, scene: &Scene, to: AnnotationFileTo) {
    match req {
        ExportRequest::OpenAnnotationDialog if to.windowed => {
            let picked = native_dialog(
                to.native,
                scene,
                rfd::FileDialog::new().add_filter("annotation", &["json"]),
            )
            .and_then(|d| d.pick_file());
            match picked {
                Some(f) => {
                    to.out.write(SessionCommand::LoadAnnotation(f));
                }
                None => ask_path(
                    to.edit,
                    to.prompt,
                    PathPurpose::AnnotationFile,
                    scene.annotation_path.clone(),
                ),
            }
        }
        ExportRequest::SaveAnnotationAsDialog if to.windowed => {
            let name = format!("annotation-{}.json", plan_stamp());
            let picked = native_dialog(
                to.native,
                scene,
                rfd::FileDialog::new()
                    .add_filter("annotation", &["json"])
                    .set_file_name(&name),
            )
            .and_then(|d| d.save_file());
            match picked {
                // The native dialog asked before replacing a file.
                Some(f) => {
                    to.out.write(SessionCommand::SaveAs(f));
                }
                None => ask_path(
                    to.edit,
                    to.prompt,
                    PathPurpose::AnnotationCopy,
                    scene.dir.join(name),
                ),
            }
        }
        ExportRequest::SaveAnnotationAs(f) => {
            if f.exists() {
                to.edit.fail(format!(
                    "{}: the file exists; a copy goes to a new file (Save writes the open one)",
                    f.display()
                ));
            } else {
                to.out.write(SessionCommand::SaveAs(f.clone()));
            }
        }
        ExportRequest::OpenAnnotation(f) => {
            if f.is_file() {
                to.out.write(SessionCommand::LoadAnnotation(f.clone()));
            } else {
                to.edit
                    .fail(format!("{}: no such annotation file", f.display()));
            }
        }
        // Dialogs need a window.
        ExportRequest::OpenAnnotationDialog | ExportRequest::SaveAnnotationAsDialog => {}
        // Not about annotation files: [`handle_exports`] runs them.
        ExportRequest::Das(_)
        | ExportRequest::Rerun(_)
        | ExportRequest::Screenshot(_)
        | ExportRequest::BenchmarkManifest => {}
    }
}

/// The native dialog, opened in the scene's folder, where one is wanted (`native`).
fn native_dialog(native: bool, scene: &Scene, d: rfd::FileDialog) -> Option<rfd::FileDialog> {
    native.then_some(d.set_directory(&scene.dir))
}

/// No native dialog: the editor's own path prompt asks instead, with `text` filled in.
fn ask_path(edit: &mut Edit, prompt: &mut PathPrompt, purpose: PathPurpose, text: PathBuf) {
    warn!("{NO_DIALOG}");
    edit.message = NO_DIALOG.into();
    prompt.ask = Some(PathAsk {
        purpose,
        text: text.display().to_string(),
    });
}

/// The DaS export, run on the task pool.
fn das_job(scene: &Scene, plan: &Plan, dir: &std::path::Path) -> Result<String, String> {
    let options = crate::export::das::DasOptions::default();
    match crate::export::das::export_das(scene, plan, &options, dir) {
        Ok(r) => Ok(format!(
            "DaS inputs written to {} ({:.0} ms)",
            r.dir.display(),
            r.render_ms + r.encode_ms
        )),
        Err(e) => Err(format!("export failed: {e}")),
    }
}

/// The Rerun recording, run on the task pool.
fn rerun_job(path: &std::path::Path, scene: &Scene, plan: Option<&Plan>) -> Result<String, String> {
    match crate::export::rerun_log::write_recording(path, scene, plan, None) {
        Ok(()) => Ok(format!("Rerun recording written to {}", path.display())),
        Err(e) => Err(e.to_string()),
    }
}

/// The benchmark manifest of the session's examples, run on the task pool.
fn manifest_job(paths: &[PathBuf], path: &std::path::Path) -> Result<String, String> {
    match benchmark::write_manifest(paths, path) {
        Ok(n) => Ok(format!(
            "benchmark manifest with {n} examples → {}",
            path.display()
        )),
        Err(e) => Err(format!("manifest failed: {e}")),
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
    use std::sync::Arc;

    /// An app with the export systems, the teaser scene (a copy) and its plan, on a
    /// window surface whose native dialogs are off: what a desktop with no portal, no
    /// zenity and no kdialog gives.
    fn app_without_dialogs(dir: &std::path::Path) -> App {
        let src = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scenes/teaser");
        let scene_dir = dir.join("teaser");
        std::fs::create_dir_all(&scene_dir).expect("mkdir");
        for e in std::fs::read_dir(&src).expect("read_dir").flatten() {
            std::fs::copy(e.path(), scene_dir.join(e.file_name())).expect("copy");
        }
        let scene = crate::scene::Scene::load(&scene_dir).expect("scene");
        let request = crate::plan::PlanRequest::new(scene.annotation.clone());
        let crate::plan::PlanOutcome::Planned(plan) = crate::plan::Planner::new()
            .plan(&scene, &request)
            .expect("plan")
        else {
            panic!("no plan");
        };
        bevy::tasks::AsyncComputeTaskPool::get_or_init(bevy::tasks::TaskPool::default);
        let mut app = App::new();
        app.insert_resource(Session {
            paths: vec![scene_dir],
            current: 0,
            scene: Some(Arc::new(scene)),
            load_error: None,
            scene_generation: 1,
            opened: 1,
            scene_labels: None,
            statuses: Default::default(),
        })
        .insert_resource(PlanState {
            plan: Some(Arc::new(*plan)),
            ..Default::default()
        })
        .insert_resource(Edit::default())
        .insert_resource(RenderSurface::Window)
        .insert_resource(FileDialogs { native: false })
        .init_resource::<PathPrompt>()
        .init_resource::<ExportTasks>()
        .add_message::<ExportRequest>()
        .add_message::<SessionCommand>()
        .add_systems(Update, (handle_exports, finish_exports).chain());
        app
    }

    /// The path prompt asked for `purpose`; the request its typed `text` makes.
    fn answer(app: &mut App, purpose: PathPurpose, text: &std::path::Path) -> ExportRequest {
        let mut prompt = app.world_mut().resource_mut::<PathPrompt>();
        let mut ask = prompt.ask.take().expect("the editor asks for the path");
        assert_eq!(ask.purpose, purpose);
        ask.text = text.display().to_string();
        ask.request().expect("a request")
    }

    fn session_commands(app: &mut App) -> Vec<SessionCommand> {
        let mut messages = app.world_mut().resource_mut::<Messages<SessionCommand>>();
        messages.drain().collect()
    }

    /// Export, Open and Save as with no native dialog: each asks for its path in the
    /// editor's own prompt, from a default beside the scene, says so in the status bar,
    /// and does what it was asked with the typed path; a copy never replaces a file.
    #[test]
    fn export_open_and_save_as_work_without_a_dialog() {
        let dir = crate::scratch::tempdir().expect("tmp");
        let mut app = app_without_dialogs(dir.path());
        let scene_dir = dir.path().join("teaser");

        app.world_mut().write_message(ExportRequest::Das(None));
        app.update();
        assert_eq!(app.world().resource::<Edit>().message, NO_DIALOG);
        let default = app
            .world()
            .resource::<PathPrompt>()
            .ask
            .clone()
            .expect("asked");
        assert!(
            default.text.starts_with(&scene_dir.display().to_string()),
            "{default:?}"
        );
        let folder = dir.path().join("das inputs");
        let request = answer(&mut app, PathPurpose::DasFolder, &folder);
        app.world_mut().write_message(request);
        let started = std::time::Instant::now();
        while app.world().resource::<ExportTasks>().finished == 0 {
            assert!(
                started.elapsed().as_secs() < 120,
                "the export did not finish"
            );
            app.update();
            std::thread::sleep(std::time::Duration::from_millis(5));
        }
        let edit = app.world().resource::<Edit>();
        assert_eq!(edit.failures, 0, "{}", edit.message);
        assert!(folder.join("tracking.mp4").is_file() && folder.join("first_frame.png").is_file());

        app.world_mut()
            .write_message(ExportRequest::OpenAnnotationDialog);
        app.update();
        let annotation = scene_dir.join("annotation.json");
        let request = answer(&mut app, PathPurpose::AnnotationFile, &annotation);
        app.world_mut().write_message(request);
        app.update();
        assert!(matches!(
            session_commands(&mut app).as_slice(),
            [SessionCommand::LoadAnnotation(p)] if *p == annotation
        ));

        app.world_mut()
            .write_message(ExportRequest::SaveAnnotationAsDialog);
        app.update();
        let copy = dir.path().join("copy.json");
        let request = answer(&mut app, PathPurpose::AnnotationCopy, &copy);
        app.world_mut().write_message(request);
        app.update();
        assert!(matches!(
            session_commands(&mut app).as_slice(),
            [SessionCommand::SaveAs(p)] if *p == copy
        ));
        // An existing file is refused, not replaced.
        let before = std::fs::read(&annotation).expect("annotation");
        app.world_mut()
            .write_message(ExportRequest::SaveAnnotationAs(annotation.clone()));
        app.update();
        assert!(session_commands(&mut app).is_empty());
        assert_eq!(app.world().resource::<Edit>().failures, 1);
        assert_eq!(std::fs::read(&annotation).expect("annotation"), before);
    }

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
