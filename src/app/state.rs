//! Editor resources: the open session, the annotation being edited, view settings and
//! the planning state. Plain data; systems in the other files read and change it.

use std::path::PathBuf;
use std::sync::Arc;

use bevy::prelude::*;

use crate::editing::History;
use crate::editing::annotation_file::{OpenAnnotation, Recovery};
use crate::editing::label_edit::SceneLabels;
use crate::editing::segment::SegmentIndex;
use crate::editing::slice::SliceQuantity;
use crate::plan::CostField;
use crate::plan::{Plan, Variant};
use crate::scene::{Annotation, Role, Scene};
use crate::world::WorldState;

/// The scenes of this session (one scene, or a benchmark folder) and the open one.
#[derive(Resource)]
pub struct Session {
    pub paths: Vec<PathBuf>,
    pub current: usize,
    pub scene: Option<Arc<Scene>>,
    /// Why the current scene failed to load, shown in the UI.
    pub load_error: Option<String>,
    /// Bumped whenever another scene is opened or the open one's labels change.
    pub scene_generation: u64,
    /// Bumped whenever another scene is opened (the camera fits it anew).
    pub opened: u64,
    /// The labels `scene` was built with (compared with the edited ones by identity).
    pub scene_labels: Option<Arc<SceneLabels>>,
    /// The other scenes' saved annotation status, for the scene list.
    pub statuses: super::benchmark::StatusCache,
}

impl Session {
    /// Whether scene `index` is annotated and valid (`open`: the annotation being edited
    /// and whether it has a plan, for the open scene).
    pub fn example_status(&self, index: usize, open: Option<(&Annotation, bool)>) -> bool {
        self.paths
            .get(index)
            .is_some_and(|p| self.statuses.status(p, open))
    }
}

/// The tool under the left mouse button.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Tool {
    /// Click a point of the object to move.
    SelectObject,
    /// Click a surface point to set the goal (shift adds a goal).
    #[default]
    Goal,
    /// Paint hazard with the brush.
    Paint,
    /// Erase hazard paint.
    Erase,
    /// Click to grow a segment (Shift adds a seed, Ctrl removes the region under the
    /// cursor); accept it as a label.
    Segment,
    /// Paint pixels into (or out of) a label with the brush.
    LabelBrush,
    /// Drag a point of the path (or a via-point) across the surfaces to steer it; Alt
    /// drags the height.
    Steer,
    /// Draw the route on the surfaces: the plan follows it where it is safe.
    Sketch,
    /// Drag to turn the object at the goal (Shift: tilt).
    Turn,
}

impl Tool {
    pub const ALL: [Tool; 9] = [
        Tool::SelectObject,
        Tool::Goal,
        Tool::Steer,
        Tool::Sketch,
        Tool::Turn,
        Tool::Paint,
        Tool::Erase,
        Tool::Segment,
        Tool::LabelBrush,
    ];

    pub fn label(self) -> &'static str {
        match self {
            Tool::SelectObject => "Object (O)",
            Tool::Goal => "Goal (G)",
            Tool::Paint => "Paint hazard (B)",
            Tool::Erase => "Erase paint (E)",
            Tool::Segment => "Segment (S)",
            Tool::LabelBrush => "Label brush (K)",
            Tool::Steer => "Steer the path (V)",
            Tool::Sketch => "Sketch the route (D)",
            Tool::Turn => "Turn at the goal (Y)",
        }
    }

    /// Whether the tool paints with the brush.
    pub fn is_brush(self) -> bool {
        matches!(self, Tool::Paint | Tool::Erase | Tool::LabelBrush)
    }
}

/// The segment being grown with the Segment tool, before it is accepted as a label.
#[derive(Resource, Clone, Debug)]
pub struct SegmentTool {
    /// Seeds (pixel indices) and the regions cut out of the segment (Ctrl+click).
    pub seeds: Vec<usize>,
    pub cuts: Vec<usize>,
    /// The grown segment, sorted pixel indices.
    pub pixels: Arc<Vec<u32>>,
    /// Bumped when `pixels` changes (the cloud's highlight).
    pub revision: u64,
    pub name: String,
    pub options: crate::editing::segment::GrowOptions,
    /// Accepting also makes it the object to move.
    pub as_object: bool,
    /// How long the last grow took, ms.
    pub last_ms: f64,
    /// The label the label brush paints into, and whether it erases.
    pub brush_label: Option<u16>,
    pub brush_erase: bool,
}

impl Default for SegmentTool {
    fn default() -> Self {
        Self {
            seeds: Vec::new(),
            cuts: Vec::new(),
            pixels: Arc::new(Vec::new()),
            revision: 0,
            name: String::new(),
            options: Default::default(),
            as_object: false,
            last_ms: 0.0,
            brush_label: None,
            brush_erase: false,
        }
    }
}

/// What one undo step restores: the annotation and the scene's labels (shared; two
/// snapshots hold the same labels when they hold the same `Arc`).
#[derive(Clone, Debug)]
pub struct Snapshot {
    pub annotation: Annotation,
    pub labels: Option<Arc<SceneLabels>>,
}

impl PartialEq for Snapshot {
    fn eq(&self, other: &Self) -> bool {
        self.annotation == other.annotation
            && match (&self.labels, &other.labels) {
                (Some(a), Some(b)) => Arc::ptr_eq(a, b),
                (None, None) => true,
                _ => false,
            }
    }
}

/// How points are coloured.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum ColorMode {
    #[default]
    Photo,
    Role,
    Risk,
    Cost,
    /// What the point-map filters dropped, coloured by reason; kept points dimmed.
    Filters,
}

impl ColorMode {
    pub const ALL: [ColorMode; 5] = [
        ColorMode::Photo,
        ColorMode::Role,
        ColorMode::Risk,
        ColorMode::Cost,
        ColorMode::Filters,
    ];

    pub fn label(self) -> &'static str {
        match self {
            ColorMode::Photo => "Photo (1)",
            ColorMode::Role => "Role (2)",
            ColorMode::Risk => "Risk (3)",
            ColorMode::Cost => "Cost (4)",
            ColorMode::Filters => "Filters (5)",
        }
    }

    /// Whether the colours come from the latest plan result (world or field).
    pub fn needs_plan(self) -> bool {
        matches!(self, ColorMode::Cost | ColorMode::Filters)
    }

    pub fn parse(s: &str) -> Option<ColorMode> {
        Some(match s {
            "photo" => ColorMode::Photo,
            "role" => ColorMode::Role,
            "risk" => ColorMode::Risk,
            "cost" => ColorMode::Cost,
            "filters" => ColorMode::Filters,
            _ => return None,
        })
    }
}

/// How the cost landscape is shown.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum LandscapeMode {
    #[default]
    Off,
    /// A flat heat-map slice.
    Slice,
    /// The slice lifted into a height field.
    Terrain,
}

/// A plan kept on screen for comparison.
#[derive(Clone, Debug)]
pub struct Pinned {
    pub name: String,
    pub plan: Arc<Plan>,
    pub color: [f32; 3],
    pub visible: bool,
}

/// How the refined path is coloured.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PathColour {
    /// One colour.
    Flat,
    /// By the speed between frames.
    Speed,
    /// By each frame's violation probability over the perception model's sampled
    /// worlds (the speed colours until the estimate arrives).
    Risk,
}

impl PathColour {
    /// Every colouring, in the panel's order.
    pub const ALL: [PathColour; 3] = [PathColour::Speed, PathColour::Risk, PathColour::Flat];

    /// Its name on the panel and in scripts (`path_color`).
    pub fn as_str(self) -> &'static str {
        match self {
            PathColour::Flat => "flat",
            PathColour::Speed => "speed",
            PathColour::Risk => "risk",
        }
    }
}

/// What the view shows and how.
#[derive(Resource)]
pub struct ViewSettings {
    pub tool: Tool,
    pub color_mode: ColorMode,
    pub landscape: LandscapeMode,
    pub slice_quantity: SliceQuantity,
    /// Slice height offset from the object's start height, metres.
    pub slice_offset_m: f32,
    pub show_seed: bool,
    pub show_frames: bool,
    /// How the refined path is coloured.
    pub path_colour: PathColour,
    /// The scrubbed frame.
    pub frame: usize,
    pub playing: bool,
    pub play_time: f32,
    pub brush_radius_px: f32,
    pub paint_role: Role,
    pub paint_risk: f32,
    pub show_help: bool,
    /// Pinned plans shown beside the current one.
    pub pinned: Vec<Pinned>,
}

impl Default for ViewSettings {
    fn default() -> Self {
        Self {
            tool: Tool::Goal,
            color_mode: ColorMode::Photo,
            landscape: LandscapeMode::Off,
            slice_quantity: SliceQuantity::Potential,
            slice_offset_m: 0.0,
            show_seed: true,
            show_frames: true,
            path_colour: PathColour::Speed,
            frame: 0,
            playing: false,
            play_time: 0.0,
            brush_radius_px: 18.0,
            paint_role: Role::SafetyHazard,
            paint_risk: 0.9,
            show_help: false,
            pinned: Vec::new(),
        }
    }
}

/// The annotation being edited, with its history.
#[derive(Resource, Default)]
pub struct Edit {
    pub annotation: Annotation,
    /// The scene's labels as edited (the scene is rebuilt from them when they change).
    pub labels: Option<Arc<SceneLabels>>,
    pub variant: Variant,
    pub goal_index: usize,
    pub history: History<Snapshot>,
    /// Unsaved changes.
    pub dirty: bool,
    /// Bumped on every change that needs a re-plan.
    pub annotation_revision: u64,
    /// Seconds since the last autosave check.
    pub autosave_timer: f32,
    /// Last message for the status line.
    pub message: String,
    /// Whether unsaved edits are autosaved and recovered.
    pub autosave: bool,
    /// The annotation file being edited: its state on disk and its autosave.
    pub file: Option<OpenAnnotation>,
    /// A question waiting for the user (recover an autosave, overwrite a changed file).
    pub prompt: Option<Prompt>,
    /// Commands refused or failed so far (a script step that adds one fails).
    pub failures: u64,
    /// The annotation a drag of the path previews (planned, not recorded), while it lasts.
    pub preview: Option<Annotation>,
}

impl Edit {
    /// The state an undo step restores.
    pub fn snapshot(&self) -> Snapshot {
        Snapshot {
            annotation: self.annotation.clone(),
            labels: self.labels.clone(),
        }
    }

    /// What is planned: the drag's preview while one lasts, else the annotation.
    pub fn planned(&self) -> &Annotation {
        self.preview.as_ref().unwrap_or(&self.annotation)
    }

    /// A command failed: says why on the status line and counts it.
    pub fn fail(&mut self, why: impl Into<String>) {
        self.message = why.into();
        self.failures += 1;
    }
}

/// A question the editor must ask before going on; nothing is decided silently.
#[derive(Clone, Debug)]
pub enum Prompt {
    /// An autosave newer than the file was found when the scene was opened.
    Recover(Box<Recovery>),
    /// A save found the file changed on disk since it was opened; `then_quit` when the
    /// save came from "Save and quit".
    Conflict { then_quit: bool },
}

/// Planning results and the task state.
#[derive(Resource, Default)]
pub struct PlanState {
    /// The newest result (plan or message) and the revision it answers.
    pub plan: Option<Arc<Plan>>,
    pub world: Option<Arc<WorldState>>,
    pub field: Option<Arc<CostField>>,
    /// Top of the colour scale of V in cost views (98th percentile of `field`).
    pub cost_scale: f32,
    pub answered_annotation_revision: Option<u64>,
    /// Why there is no plan (unreachable, no object, …).
    pub problem: Option<String>,
    /// Annotation revision currently being planned.
    pub running_annotation_revision: Option<u64>,
    /// Wall time of the last plan, ms.
    pub last_ms: f64,
    /// Bumped when a new result arrives (views rebuild on change).
    pub result_generation: u64,
    /// The result whose violation probability is in `plan` (estimated off the UI thread
    /// once the plan is current; see `planning::drive_risk`), or that has no plan.
    pub risk_for: Option<u64>,
}

impl PlanState {
    /// Whether the shown plan answers the latest edit.
    pub fn is_current(&self, revision: u64) -> bool {
        self.answered_annotation_revision == Some(revision)
            && self.running_annotation_revision.is_none()
    }
}

/// The segmentation index of the open scene (planes, surface segments): built in the
/// background as a raw frame opens (no object yet: segmenting is what comes next), else
/// on first use (segmenting, proposing), and kept until another scene opens.
#[derive(Resource, Default)]
pub struct SegmentCache {
    opened: u64,
    index: Option<Arc<SegmentIndex>>,
    /// The build under way, for the scene opened as `.0`.
    building: Option<(u64, bevy::tasks::Task<SegmentIndex>)>,
}

impl SegmentCache {
    /// Starts building the open scene's index on the task pool, unless it is built or
    /// being built.
    pub fn prepare(&mut self, session: &Session) {
        let Some(scene) = session.scene.clone() else {
            return;
        };
        let ready = self.opened == session.opened && self.index.is_some();
        let started = self
            .building
            .as_ref()
            .is_some_and(|(o, _)| *o == session.opened);
        if ready || started {
            return;
        }
        let task = bevy::tasks::AsyncComputeTaskPool::get()
            .spawn(async move { SegmentIndex::new(&scene) });
        self.building = Some((session.opened, task));
    }

    /// Takes a finished background build (the next click finds it ready).
    pub fn poll(&mut self) {
        let Some((opened, task)) = &mut self.building else {
            return;
        };
        if let Some(index) = bevy::tasks::futures::check_ready(task) {
            (self.opened, self.index) = (*opened, Some(Arc::new(index)));
            self.building = None;
        }
    }

    /// The open scene's index: kept, or the background build waited for, or built now.
    pub fn get(&mut self, session: &Session) -> Option<Arc<SegmentIndex>> {
        let scene = session.scene.as_ref()?;
        if self.opened == session.opened && self.index.is_some() {
            return self.index.clone();
        }
        let index = match self.building.take() {
            Some((opened, task)) if opened == session.opened => bevy::tasks::block_on(task),
            _ => SegmentIndex::new(scene),
        };
        (self.opened, self.index) = (session.opened, Some(Arc::new(index)));
        self.index.clone()
    }
}

/// Sizes of the egui panels (logical pixels), for the 3D viewport.
#[derive(Resource, Default, Clone, Copy, Debug)]
pub struct UiLayout {
    pub left: f32,
    pub right: f32,
    pub bottom: f32,
    /// How far the left and right panels' content reaches past their view, across and
    /// down (≤ 0: nothing cut, nothing to scroll to).
    pub overflow: [[f32; 2]; 2],
    /// Show the side panels (Tab toggles; headless scripts may hide them).
    pub hidden: bool,
    /// Whether a quit with unsaved edits waits for an answer.
    pub confirm_quit: bool,
}

/// Whether the app renders to a window or to an offscreen image.
#[derive(Resource, Clone, Debug)]
pub enum RenderSurface {
    Window,
    Image(Handle<Image>, UVec2),
}
