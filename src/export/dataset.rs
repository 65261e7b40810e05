//! DaS's dataset layout (DaS `assets/dataset.md`), the one writer of every dataset the
//! project makes (`export das-dataset`, `dataset merge`, `counterfactual --das`):
//! `prompt.txt`, `images.txt`, `trackings.txt`, `videos.txt` (one line per sample, paths
//! relative to the root), `images/00000.png`, `tracking/00000_tracking.mp4`,
//! `videos/00000.mp4`, plus our `labels.jsonl` with each sample's scene, goal, weights,
//! variant, metrics and prompt.
//!
//! DaS's loaders open every file listed: its evaluation reads the videos, its training
//! also takes the first frame from the video. A plan has no real video yet, so
//! `videos/NNNNN.mp4` is a placeholder of the same shape: the first frame held for 49
//! frames at 720×480. That makes the folder loadable for inference and evaluation as it
//! is; to train on it, each placeholder must be replaced by the real video of its sample
//! (the labels say `"video_placeholder": true` until then).

use std::io::Write as _;
use std::path::{Path, PathBuf};

use serde::Serialize;

use super::ExportError;
use super::das::{DAS_FPS, DAS_FRAMES, DAS_HEIGHT, DAS_WIDTH, DasOptions, das_prompt, one_line};
use crate::plan::{Metrics, Plan, Variant, Weights};
use crate::scene::Scene;

/// One line of `labels.jsonl` for a plan rendered by [`DatasetWriter::add`].
#[derive(Clone, Debug, Serialize)]
pub struct SampleLabel {
    pub scene: String,
    pub case: String,
    pub goal_index: usize,
    pub goal: [f32; 3],
    pub variant: Variant,
    pub weights: Weights,
    pub metrics: Metrics,
}

/// An open dataset folder being written sample by sample.
pub struct DatasetWriter {
    root: PathBuf,
    prompts: Vec<String>,
    images: Vec<String>,
    trackings: Vec<String>,
    videos: Vec<String>,
    labels: Vec<serde_json::Value>,
}

impl DatasetWriter {
    /// Creates `root/images`, `root/tracking` and `root/videos`.
    pub fn create(root: &Path) -> Result<Self, ExportError> {
        crate::files::create_output_folders(root, &["images", "tracking", "videos"])
            .map_err(ExportError::folder)?;
        Ok(Self::labels_only(root))
    }

    /// A writer of `labels.jsonl` alone (a run without DaS inputs).
    pub fn labels_only(root: &Path) -> Self {
        Self {
            root: root.to_path_buf(),
            prompts: Vec::new(),
            images: Vec::new(),
            trackings: Vec::new(),
            videos: Vec::new(),
            labels: Vec::new(),
        }
    }

    /// Adds one sample of `plan` on `scene`: first frame, tracking video, placeholder
    /// video, and its label.
    pub fn add(
        &mut self,
        scene: &Scene,
        plan: &Plan,
        case: &str,
        options: &DasOptions,
    ) -> Result<(), ExportError> {
        let prompt = match &options.prompt {
            Some(text) => one_line(text),
            None => das_prompt(scene, plan, options.prompt_from),
        };
        let label = SampleLabel {
            scene: scene.name.clone(),
            case: case.to_string(),
            goal_index: plan.goal_index,
            goal: plan.goal,
            variant: plan.variant,
            weights: plan.weights,
            metrics: plan.metrics,
        };
        let label = serde_json::to_value(&label)
            .map_err(|e| ExportError::format(&self.root, e.to_string()))?;
        let (image, tracking) = self.next_names();
        super::das::write_das_sample(
            scene,
            plan,
            options.fit,
            &self.root.join(&image),
            &self.root.join(&tracking),
        )?;
        self.push(&prompt, label)
    }

    /// Adds one sample rendered elsewhere (a run's case folder): its files are copied.
    pub fn add_rendered(
        &mut self,
        first_frame: &Path,
        tracking_video: &Path,
        prompt: &str,
        label: serde_json::Value,
    ) -> Result<(), ExportError> {
        let (image, tracking) = self.next_names();
        for (from, to) in [(first_frame, &image), (tracking_video, &tracking)] {
            let to = self.root.join(to);
            crate::files::copy_plain(from, &to, 1 << 30).map_err(|e| match e {
                crate::files::CopyError::Read { path, source } => ExportError::read(&path, source),
                crate::files::CopyError::Write(w) => w.into(),
            })?;
        }
        self.push(prompt, label)
    }

    /// Adds a label without DaS files.
    pub fn add_label(&mut self, label: serde_json::Value) {
        self.labels.push(label);
    }

    fn next_names(&self) -> (String, String) {
        let i = self.images.len();
        (
            format!("images/{i:05}.png"),
            format!("tracking/{i:05}_tracking.mp4"),
        )
    }

    /// Records a sample whose image and tracking video are in place: writes its
    /// placeholder video and the index lines.
    fn push(&mut self, prompt: &str, mut label: serde_json::Value) -> Result<(), ExportError> {
        let (image, tracking) = self.next_names();
        let prompt = one_line(prompt);
        if prompt.is_empty() {
            return Err(ExportError::format(
                self.root.join("prompt.txt"),
                format!(
                    "sample {}: the prompt is empty; DaS drops empty prompt lines and then \
                     refuses the dataset",
                    self.images.len()
                ),
            ));
        }
        super::das::check_prompt_length(&prompt, &self.root.join("prompt.txt"))?;
        let video = format!("videos/{:05}.mp4", self.images.len());
        write_placeholder_video(&self.root.join(&image), &self.root.join(&video))?;
        label["index"] = serde_json::json!(self.labels.len());
        label["prompt"] = serde_json::json!(prompt);
        label["image"] = serde_json::json!(image);
        label["tracking"] = serde_json::json!(tracking);
        label["video"] = serde_json::json!(video);
        label["video_placeholder"] = serde_json::json!(true);
        self.prompts.push(prompt);
        self.images.push(image);
        self.trackings.push(tracking);
        self.videos.push(video);
        self.labels.push(label);
        Ok(())
    }

    /// Number of DaS samples so far.
    pub fn len(&self) -> usize {
        self.images.len()
    }

    /// Whether no DaS sample was added.
    pub fn is_empty(&self) -> bool {
        self.images.is_empty()
    }

    /// Writes the index files (when there are DaS samples) and `labels.jsonl`.
    pub fn finish(self) -> Result<Vec<serde_json::Value>, ExportError> {
        let write_lines = |name: &str, lines: &[String]| -> Result<(), ExportError> {
            let mut text = lines.join("\n");
            text.push('\n');
            crate::files::write_atomic(&self.root.join(name), text.as_bytes()).map_err(Into::into)
        };
        if !self.images.is_empty() {
            write_lines("prompt.txt", &self.prompts)?;
            write_lines("images.txt", &self.images)?;
            write_lines("trackings.txt", &self.trackings)?;
            write_lines("videos.txt", &self.videos)?;
        }
        let path = self.root.join("labels.jsonl");
        let mut buf = Vec::new();
        for l in &self.labels {
            writeln!(buf, "{l}").map_err(|e| ExportError::format(&path, e.to_string()))?;
        }
        crate::files::write_atomic(&path, &buf)?;
        Ok(self.labels)
    }
}

/// A sample's stand-in video: its first frame (720×480) held for DaS's 49 frames.
fn write_placeholder_video(first_frame: &Path, video: &Path) -> Result<(), ExportError> {
    let image = image::open(first_frame)
        .map_err(|e| ExportError::format(first_frame, format!("cannot read PNG: {e}")))?
        .to_rgb8();
    if (image.width(), image.height()) != (DAS_WIDTH, DAS_HEIGHT) {
        return Err(ExportError::format(
            first_frame,
            format!(
                "the first frame is {}×{}; DaS takes {DAS_WIDTH}×{DAS_HEIGHT}",
                image.width(),
                image.height()
            ),
        ));
    }
    let frame = image.into_raw();
    let frames = vec![frame; DAS_FRAMES];
    super::video::write_mp4(
        video,
        DAS_WIDTH as usize,
        DAS_HEIGHT as usize,
        DAS_FPS,
        &frames,
    )
    .map_err(|e| ExportError::format(video, e.to_string()))
}
