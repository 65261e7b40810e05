//! Plans already made, written in DaS's dataset layout (DaS `assets/dataset.md`):
//! `prompt.txt`, `images.txt`, `trackings.txt` (one line per sample, paths relative to
//! the root), `images/00000.png`, `tracking/00000_tracking.mp4`, plus our `labels.jsonl`
//! with each sample's scene, goal, weights, variant and metrics. `counterfactual --das`
//! uses it (its cases have free goal points); datasets of scenes × goals × variants ×
//! sweeps go through [`super::batch`], which renders samples with the same function.

use std::io::Write as _;
use std::path::{Path, PathBuf};

use serde::Serialize;

use super::ExportError;
use super::das::Fit;
use crate::plan::{Metrics, Plan, Variant, Weights};
use crate::scene::Scene;

/// One line of `labels.jsonl`.
#[derive(Clone, Debug, Serialize)]
pub struct SampleLabel {
    pub index: usize,
    pub scene: String,
    pub case: String,
    pub goal_index: usize,
    pub goal: [f32; 3],
    pub variant: Variant,
    pub weights: Weights,
    pub metrics: Metrics,
    pub prompt: String,
    pub image: String,
    pub tracking: String,
}

/// An open dataset folder being written sample by sample.
pub struct DatasetWriter {
    root: PathBuf,
    prompts: Vec<String>,
    images: Vec<String>,
    trackings: Vec<String>,
    labels: Vec<SampleLabel>,
    fit: Fit,
}

impl DatasetWriter {
    /// Creates `root/images` and `root/tracking`.
    pub fn create(root: &Path, fit: Fit) -> Result<Self, ExportError> {
        for sub in ["images", "tracking"] {
            let d = root.join(sub);
            std::fs::create_dir_all(&d).map_err(|e| ExportError::create_folder(&d, e))?;
        }
        Ok(Self {
            root: root.to_path_buf(),
            prompts: Vec::new(),
            images: Vec::new(),
            trackings: Vec::new(),
            labels: Vec::new(),
            fit,
        })
    }

    /// Adds one sample: the scene's first frame and the plan's tracking video.
    pub fn add(
        &mut self,
        scene: &Scene,
        plan: &Plan,
        case: &str,
        prompt: &str,
    ) -> Result<(), ExportError> {
        let i = self.labels.len();
        let image = format!("images/{i:05}.png");
        let tracking = format!("tracking/{i:05}_tracking.mp4");
        super::batch::write_das_sample(
            scene,
            plan,
            self.fit,
            &self.root.join(&image),
            &self.root.join(&tracking),
        )?;
        let prompt = super::das::one_line(prompt);
        self.prompts.push(prompt.clone());
        self.images.push(image.clone());
        self.trackings.push(tracking.clone());
        self.labels.push(SampleLabel {
            index: i,
            scene: scene.name.clone(),
            case: case.to_string(),
            goal_index: plan.goal_index,
            goal: plan.goal,
            variant: plan.variant,
            weights: plan.weights,
            metrics: plan.metrics,
            prompt,
            image,
            tracking,
        });
        Ok(())
    }

    /// Number of samples so far.
    pub fn len(&self) -> usize {
        self.labels.len()
    }

    /// Whether no sample was added.
    pub fn is_empty(&self) -> bool {
        self.labels.is_empty()
    }

    /// Writes the index files and `labels.jsonl`.
    pub fn finish(self) -> Result<Vec<SampleLabel>, ExportError> {
        let write_lines = |name: &str, lines: &[String]| -> Result<(), ExportError> {
            let mut text = lines.join("\n");
            text.push('\n');
            crate::files::write_atomic(&self.root.join(name), text.as_bytes()).map_err(Into::into)
        };
        write_lines("prompt.txt", &self.prompts)?;
        write_lines("images.txt", &self.images)?;
        write_lines("trackings.txt", &self.trackings)?;
        let path = self.root.join("labels.jsonl");
        let mut buf = Vec::new();
        for l in &self.labels {
            let line =
                serde_json::to_string(l).map_err(|e| ExportError::format(&path, e.to_string()))?;
            writeln!(buf, "{line}").map_err(|e| ExportError::format(&path, e.to_string()))?;
        }
        crate::files::write_atomic(&path, &buf)?;
        Ok(self.labels)
    }
}
