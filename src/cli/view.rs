//! `optiworld view` and `optiworld headless`.

use std::path::PathBuf;

use anyhow::{Context as _, bail};
use clap::Parser;

use optiworld::files::{Input, check_output_folder};

use super::bench::collect_scenes;
use super::common::scenes_dir;

/// Open the editor on a scene, a MoGe folder, or a folder of scenes (a benchmark
/// annotation session: PageDown/PageUp move between examples).
#[derive(Parser, Debug)]
pub struct View {
    /// Scene folder or folder of scenes (default: the bundled teaser scene).
    scene: Option<PathBuf>,
    #[command(flatten)]
    tracks: TracksArgs,
    /// Print the frame times (median, 95th percentile) to stderr every SECONDS.
    #[arg(long, value_name = "SECONDS")]
    frame_stats: Option<f32>,
}

/// A video-editing session to open instead of a scene.
#[derive(clap::Args, Debug, Default)]
pub struct TracksArgs {
    /// SpatialTrackerV2 result: show its source vs edited object motion side by side.
    #[arg(long)]
    tracks: Option<PathBuf>,
    /// Foreground mask PNG for --tracks.
    #[arg(long, requires = "tracks")]
    mask: Option<PathBuf>,
    /// Name of the foreground object for --tracks.
    #[arg(long, default_value = "object")]
    object_name: String,
}

impl TracksArgs {
    /// Runs the edit and packs what the editor shows.
    pub fn overlay(&self) -> anyhow::Result<Option<optiworld::app::tracks_view::TracksOverlay>> {
        let Some(path) = &self.tracks else {
            return Ok(None);
        };
        let mask_path = self.mask.as_ref().context("--tracks needs --mask")?;
        let tracks = optiworld::tracks::Tracks::load(path)?;
        let (w, h, mask) = optiworld::scene::masks::read_binary_png(mask_path)?;
        if (w, h) != (tracks.width, tracks.height) {
            bail!(
                "{}: mask is {w}x{h}, the tracks are {}x{}",
                mask_path.display(),
                tracks.width,
                tracks.height
            );
        }
        let options = optiworld::tracks::EditOptions {
            object_name: self.object_name.clone(),
            ..Default::default()
        };
        let result = optiworld::tracks::edit_tracks(&tracks, &mask, None, &options)?;
        Ok(Some(optiworld::app::tracks_view::TracksOverlay::new(
            &result,
            &tracks.coords,
            tracks.frames,
            tracks.points,
        )))
    }
}

impl View {
    /// The editor on the bundled teaser scene (what `cargo run --release` opens).
    pub fn default_scene() -> Self {
        Self {
            scene: Some(scenes_dir().join("teaser")),
            tracks: TracksArgs::default(),
            frame_stats: None,
        }
    }

    pub fn run(&self) -> anyhow::Result<()> {
        let overlay = self.tracks.overlay()?;
        let scenes = if overlay.is_some() {
            Vec::new()
        } else {
            let root = self
                .scene
                .clone()
                .unwrap_or_else(|| scenes_dir().join("teaser"));
            collect_scenes(std::slice::from_ref(&root))?
        };
        // Without a display winit can only panic; say what to do instead.
        if cfg!(target_os = "linux")
            && std::env::var_os("DISPLAY").is_none()
            && std::env::var_os("WAYLAND_DISPLAY").is_none()
        {
            bail!(
                "no display (neither DISPLAY nor WAYLAND_DISPLAY is set): the editor needs a \
                 window; use `optiworld headless` for offscreen work"
            );
        }
        let frame_stats = match self.frame_stats {
            Some(s) if s.is_finite() && s > 0.0 => Some(std::time::Duration::from_secs_f32(s)),
            Some(s) => bail!("--frame-stats must be a positive number of seconds, not {s}"),
            None => None,
        };
        optiworld::app::run_editor(scenes, overlay, frame_stats);
        Ok(())
    }
}

/// Run the editor without a window: render offscreen (Vulkan/GL, lavapipe works) and
/// perform a script of steps (select, goal, paint, weights, views, screenshots, exports).
/// See assets/headless_example.json.
#[derive(Parser, Debug)]
pub struct Headless {
    /// Scene folder (not needed with --tracks).
    #[arg(required_unless_present = "tracks")]
    scene: Option<PathBuf>,
    #[command(flatten)]
    tracks: TracksArgs,
    /// Annotation to load first.
    #[arg(long)]
    annotation: Option<PathBuf>,
    /// Script (JSON).
    #[arg(long)]
    script: PathBuf,
    /// Output folder for screenshots, their sidecars and plans.
    #[arg(long)]
    out: PathBuf,
    /// Render size WxH (overrides the script's).
    #[arg(long)]
    size: Option<String>,
}

impl Headless {
    pub fn run(&self) -> anyhow::Result<()> {
        let mut script =
            optiworld::app::headless::Script::load(&self.script).map_err(anyhow::Error::msg)?;
        if let Some(s) = &self.size {
            let (w, h) = s
                .split_once('x')
                .and_then(|(w, h)| Some((w.parse().ok()?, h.parse().ok()?)))
                .with_context(|| format!("--size {s:?}: expected WxH"))?;
            script.size = [w, h];
        }
        let overlay = self.tracks.overlay()?;
        let scene = self.scene.clone().unwrap_or_default();
        if overlay.is_none() && !scene.is_dir() {
            bail!("{}: no such scene folder", scene.display());
        }
        // Screenshots, sidecars and exports go into --out: not into the scene, and not
        // onto the script or annotation file if those lie in --out.
        if scene.is_dir() {
            check_output_folder("--out", &self.out, &[Input::Folder(&scene)])?;
        }
        let files: Vec<&std::path::Path> = std::iter::once(self.script.as_path())
            .chain(self.annotation.as_deref())
            .collect();
        check_script_outputs(&script, &self.out, &files)?;
        optiworld::app::headless::run_headless(
            scene,
            self.annotation.clone(),
            overlay,
            script,
            self.out.clone(),
        )
        .map_err(anyhow::Error::msg)
    }
}

/// Refuses a script whose outputs (`NAME.png`, `NAME.json`, `NAME.plan.json`, export
/// folders) would replace one of `inputs`.
fn check_script_outputs(
    script: &optiworld::app::headless::Script,
    out: &std::path::Path,
    inputs: &[&std::path::Path],
) -> anyhow::Result<()> {
    use optiworld::app::headless::Step;
    use optiworld::files::resolve;
    let inputs: Vec<_> = inputs.iter().map(|p| (resolve(p), *p)).collect();
    for (i, step) in script.steps.iter().enumerate() {
        let written: Vec<PathBuf> = match step {
            Step::Screenshot(name) => ["png", "json", "plan.json"]
                .iter()
                .map(|ext| out.join(format!("{name}.{ext}")))
                .collect(),
            Step::ExportDas(dir) => vec![out.join(dir)],
            _ => continue,
        };
        for w in written {
            let w = resolve(&w);
            if let Some((_, input)) = inputs.iter().find(|(r, _)| r.starts_with(&w)) {
                bail!(
                    "step {i}: it would write {} over the input {}; rename the step's output",
                    w.display(),
                    input.display()
                );
            }
        }
    }
    Ok(())
}
