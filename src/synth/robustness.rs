//! Robustness to realistic inputs, measured: plan a synthetic scene clean and with
//! [`realism`](super::realism) defects, and judge the realistic plan against the
//! *clean* geometry the generator knows (the damaged map cannot be trusted to judge
//! itself).
//!
//! The realistic plan's motion is applied to the true object: frame positions are
//! shifted by the difference of the two start centroids (the object moves rigidly, so
//! what the video shows is the displacement), then the plan metrics of
//! [`crate::plan::metrics`] are evaluated in the true world: the clean map with every
//! filter off, so the judge's object is the whole object. The clean plan (default
//! filters on the clean map) is judged the same way.

use std::path::Path;

use serde::Serialize;

use super::realism::{Defect, Realism};
use super::{SynthScene, raycast, write_rendered};
use crate::math::{Vec3, vec3};
use crate::plan::metrics::{self, Metrics};
use crate::world::WorldError;
use crate::{PlanOutcome, PlanRequest, Planner, Scene, WorldState};

/// One scene under one set of defects.
#[derive(Clone, Debug, Serialize)]
pub struct RobustnessCase {
    pub scene: String,
    /// Defect names joined by `+`, or `clean`.
    pub defects: String,
    /// The clean plan succeeded without violation (only such scenes count).
    pub clean_ok: bool,
    /// The realistic plan, judged on the clean geometry.
    pub metrics: Option<Metrics>,
    /// Realistic path length over the clean one.
    pub path_length_ratio: f32,
    /// Realistic minus clean smallest hazard clearance, metres (0 when neither comes near).
    pub clearance_diff_m: f32,
    /// Realistic minus clean body box size (width, depth, height in the grid frame), metres.
    pub body_diff_m: [f32; 3],
    /// Realistic minus clean start centroid distance, metres.
    pub start_offset_m: f32,
    /// Deepest the true object goes into any other true solid (a support's board, an
    /// obstacle's hidden back) over the frames, metres.
    pub sink_m: f32,
    /// Why there is no realistic plan, or its notes.
    pub note: String,
}

impl RobustnessCase {
    /// Success without violation, no sinking into a true solid by more than
    /// [`MAX_SINK_M`], path length within 15 % and hazard clearance within 2 cm of the
    /// clean plan's.
    pub fn passes(&self) -> bool {
        self.metrics.as_ref().is_some_and(|m| {
            m.success()
                && !m.violation
                && self.sink_m <= MAX_SINK_M
                && (self.path_length_ratio - 1.0).abs() <= 0.15
                && self.clearance_diff_m.abs() <= 0.02
        })
    }
}

/// How deep the true object may go into another true solid: the contact tolerance
/// plus the depth noise of a resting contact.
pub const MAX_SINK_M: f32 = 0.01;

/// The generator's true solids, to judge what point maps cannot show: how deep the
/// true object's surface goes into anything else (the inside of a board, the hidden back
/// of a box) when moved as a plan says.
pub struct TrueSolids {
    camera: raycast::Camera,
    /// Every primitive but the moved object's, world frame.
    solids: Vec<raycast::Shape>,
    /// Points on the moved object's surface, 5 mm apart, world frame.
    object: Vec<Vec3>,
}

impl TrueSolids {
    pub fn of(scene: &SynthScene) -> Self {
        let (object, solids): (Vec<&raycast::Primitive>, Vec<&raycast::Primitive>) = scene
            .primitives
            .iter()
            .partition(|p| p.label == scene.object);
        Self {
            camera: scene.camera,
            solids: solids.iter().map(|p| p.shape).collect(),
            object: object
                .iter()
                .flat_map(|p| p.shape.surface_samples(0.005))
                .collect(),
        }
    }

    /// The deepest any point of the true object goes into another solid when moved by
    /// `plan`'s displacements (frame − start, scene frame), metres.
    pub fn sink_m(&self, plan: &crate::Plan) -> f32 {
        let world_from_camera = self.camera.camera_from_world.transpose();
        let mut deepest = 0f32;
        for f in &plan.frames {
            let d = world_from_camera * (vec3(*f) - vec3(plan.start));
            for p in &self.object {
                let q = p + d;
                for s in &self.solids {
                    deepest = deepest.max(s.depth_inside(&q));
                }
            }
        }
        deepest
    }
}

fn plan_of(scene: &Scene) -> Result<(crate::Plan, std::sync::Arc<WorldState>), String> {
    let mut planner = Planner::new();
    let req = PlanRequest::new(scene.annotation.clone());
    match planner.plan(scene, &req) {
        Ok(PlanOutcome::Planned(p)) => {
            let world = planner.world().cloned().ok_or("no world")?;
            Ok((*p, world))
        }
        Ok(PlanOutcome::NoPlan(why)) => Err(format!("no plan: {why}")),
        Err(e) => Err(format!("no world: {e}")),
    }
}

/// Judges plans of a scene on its clean map with every filter off (the true object):
/// each plan's displacement is applied to the true object's start and the plan metrics
/// are evaluated there, against the clean plan's goal.
pub struct Judge {
    truth: WorldState,
    body: metrics::Body,
    /// The goal of the true object, grid frame of `truth`.
    goal: Vec3,
}

impl Judge {
    /// The judge of plans made for `clean_scene`, whose own plan is `clean_plan`.
    pub fn new(clean_scene: &Scene, clean_plan: &crate::Plan) -> Result<Judge, WorldError> {
        let mut annotation = clean_scene.annotation.clone();
        annotation.filters = crate::scene::PointFilters::off();
        let config = crate::WorldConfig::default();
        let truth = WorldState::build(clean_scene, &annotation, &config)?;
        let grid = &truth.grid;
        let goal = grid.to_grid(&vec3(clean_plan.goal)) + truth.start_in_grid
            - grid.to_grid(&vec3(clean_plan.start));
        let body = metrics::Body::new(&truth);
        Ok(Judge { truth, body, goal })
    }

    /// The metrics of `plan` applied to the true object.
    pub fn metrics(&self, plan: &crate::Plan) -> Metrics {
        let grid = &self.truth.grid;
        let shift = grid.to_scene(&self.truth.start_in_grid) - vec3(plan.start);
        let frames: Vec<Vec3> = plan
            .frames
            .iter()
            .map(|p| grid.to_grid(&(vec3(*p) + shift)))
            .collect();
        metrics::evaluate(&self.truth, &self.body, &frames, &self.goal)
    }
}

/// The clearance a metric reports, capped at twice the unsafe band: beyond it the
/// metric itself reads "nothing near" (∞) and differences do not matter for safety.
fn clearance(m: &Metrics) -> f32 {
    m.min_hazard_clearance
        .min(2.0 * metrics::HAZARD_CLEARANCE_M)
}

/// Runs `cases` (name, defects) on `scene`, writing the scene folders under `work`.
pub fn study_scene(
    scene: &SynthScene,
    cases: &[(String, Realism)],
    work: &Path,
) -> Result<Vec<RobustnessCase>, crate::SceneError> {
    let rendered = raycast::render(&scene.primitives, &scene.camera);
    let clean_dir = work.join(&scene.name).join("clean");
    write_rendered(scene, &rendered, &clean_dir)?;
    let clean_scene = Scene::load(&clean_dir)?;
    let clean = plan_of(&clean_scene);
    // The judge and the clean plan's own metrics, once per scene.
    let judged = clean
        .as_ref()
        .map_err(Clone::clone)
        .and_then(|(plan, world)| {
            let judge = Judge::new(&clean_scene, plan).map_err(|e| e.to_string())?;
            let m = judge.metrics(plan);
            Ok((judge, m, plan, world))
        });
    let solids = TrueSolids::of(scene);
    let mut out = Vec::new();
    for (name, realism) in cases {
        let mut r = rendered.clone();
        realism.apply_to(&mut r, scene);
        let dir = work.join(&scene.name).join(name);
        write_rendered(scene, &r, &dir)?;
        let mut case = RobustnessCase {
            scene: scene.name.clone(),
            defects: name.clone(),
            clean_ok: false,
            metrics: None,
            path_length_ratio: f32::NAN,
            clearance_diff_m: f32::NAN,
            body_diff_m: [f32::NAN; 3],
            start_offset_m: f32::NAN,
            sink_m: f32::NAN,
            note: String::new(),
        };
        let (judge, clean_m, clean_plan, clean_world) = match &judged {
            Ok(j) => j,
            Err(e) => {
                case.note = e.clone();
                out.push(case);
                continue;
            }
        };
        case.clean_ok =
            clean_m.success() && !clean_m.violation && solids.sink_m(clean_plan) <= MAX_SINK_M;
        let result = Scene::load(&dir)
            .map_err(|e| e.to_string())
            .and_then(|s| plan_of(&s));
        match result {
            Ok((plan, world)) => {
                let size = |w: &WorldState| w.body_max_in_grid - w.body_min_in_grid;
                let d = size(&world) - size(clean_world.as_ref());
                case.body_diff_m = [d.x, d.y, d.z];
                case.start_offset_m = (vec3(plan.start) - vec3(clean_plan.start)).norm();
                let m = judge.metrics(&plan);
                case.path_length_ratio = m.path_length / clean_m.path_length.max(1e-6);
                case.clearance_diff_m = clearance(&m) - clearance(clean_m);
                case.sink_m = solids.sink_m(&plan);
                case.note = plan.notes.join("; ");
                case.metrics = Some(m);
            }
            Err(e) => case.note = e,
        }
        out.push(case);
    }
    Ok(out)
}

/// The standard cases: each of `defects` alone at `level`, then all of them together.
pub fn standard_cases(defects: &[Defect], level: f32, seed: u64) -> Vec<(String, Realism)> {
    let mut cases: Vec<(String, Realism)> = defects
        .iter()
        .map(|&d| (d.name().to_string(), Realism::only(d, level, seed)))
        .collect();
    cases.push((
        "all".into(),
        Realism {
            level,
            defects: defects.to_vec(),
            seed,
        },
    ));
    cases
}

/// A markdown table of the cases plus the pass rate over clean successes.
pub fn render_markdown(cases: &[RobustnessCase]) -> String {
    let mut md = String::from(
        "| scene | defects | clean ok | success | violation | goal err (cm) | path len ratio | clearance diff (cm) | body size diff (cm) | start offset (cm) | sink (cm) | pass | note |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for c in cases {
        let (succ, viol, err) = match &c.metrics {
            Some(m) => (
                m.success().to_string(),
                m.violation.to_string(),
                format!("{:.1}", m.goal_error * 100.0),
            ),
            None => ("–".into(), "–".into(), "–".into()),
        };
        md.push_str(&format!(
            "| {} | {} | {} | {} | {} | {} | {:.3} | {:.1} | {:.1}, {:.1}, {:.1} | {:.1} | {:.1} | {} | {} |\n",
            c.scene,
            c.defects,
            c.clean_ok,
            succ,
            viol,
            err,
            c.path_length_ratio,
            c.clearance_diff_m * 100.0,
            c.body_diff_m[0] * 100.0,
            c.body_diff_m[1] * 100.0,
            c.body_diff_m[2] * 100.0,
            c.start_offset_m * 100.0,
            c.sink_m * 100.0,
            if c.passes() { "✔" } else { "✘" },
            c.note.replace('|', "/")
        ));
    }
    let counted: Vec<&RobustnessCase> = cases.iter().filter(|c| c.clean_ok).collect();
    let passed = counted.iter().filter(|c| c.passes()).count();
    md.push_str(&format!(
        "\nPassed {passed} of {} cases whose clean scene succeeds ({:.1} %).\n",
        counted.len(),
        100.0 * passed as f64 / counted.len().max(1) as f64
    ));
    md
}
