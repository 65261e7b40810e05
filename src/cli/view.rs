//! `optiworld view` and `optiworld headless`.

use std::path::PathBuf;

use anyhow::{Context as _, bail};
use clap::Parser;

use super::bench::collect_scenes;
use super::common::scenes_dir;

/// Open the editor on a scene, a MoGe folder, or a folder of scenes (a benchmark
/// annotation session: PageDown/PageUp move between examples).
#[derive(Parser, Debug)]
pub struct View {
    /// Scene folder or folder of scenes (default: the bundled teaser scene).
    scene: Option<PathBuf>,
}

impl View {
    /// The editor on the bundled teaser scene (what `cargo run --release` opens).
    pub fn default_scene() -> Self {
        Self {
            scene: Some(scenes_dir().join("teaser")),
        }
    }

    pub fn run(&self) -> anyhow::Result<()> {
        let root = self
            .scene
            .clone()
            .unwrap_or_else(|| scenes_dir().join("teaser"));
        let scenes = collect_scenes(std::slice::from_ref(&root))?;
        optiworld::app::run_editor(scenes);
        Ok(())
    }
}

/// Run the editor without a window: render offscreen (Vulkan/GL, lavapipe works) and
/// perform a script of steps (select, goal, paint, weights, views, screenshots, exports).
/// See assets/headless_example.json.
#[derive(Parser, Debug)]
pub struct Headless {
    scene: PathBuf,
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
        if !self.scene.is_dir() {
            bail!("{}: no such scene folder", self.scene.display());
        }
        optiworld::app::headless::run_headless(
            self.scene.clone(),
            self.annotation.clone(),
            script,
            self.out.clone(),
        )
        .map_err(anyhow::Error::msg)
    }
}
