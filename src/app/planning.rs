//! Live re-planning off the main thread: every edit bumps the revision; when no task is
//! running the newest revision is planned on Bevy's `AsyncComputeTaskPool`. The planner
//! (and with it the cached world and search buffers) travels into the task and back, so
//! a λ change re-plans without rebuilding the distance transforms. Results for stale
//! revisions are kept off screen: the newest request always wins.

use std::sync::Arc;
use std::time::Instant;

use bevy::prelude::*;
use bevy::tasks::futures::check_ready;
use bevy::tasks::{AsyncComputeTaskPool, Task};

use super::schedule::EditorSystems;
use super::state::{Edit, PlanState, Session};
use super::sweep::{Sweep, drive_sweep};
use super::vlm_roles::{VlmRoles, finish_vlm_request};
use crate::plan::CostField;
use crate::plan::cost_field::POTENTIAL;
use crate::plan::planner::{InWorld, PlanRequest, PlannedInWorld};
use crate::plan::risk::{PerceptionModel, Risk};
use crate::plan::risk_of_plan;
use crate::plan::{Plan, Planner};
use crate::scene::Scene;
use crate::world::WorldState;

struct Finished {
    planner: Planner,
    revision: u64,
    scene_generation: u64,
    result: Result<Planned, String>,
    ms: f64,
}

/// What a plan shows in the editor.
struct Planned {
    plan: Arc<Plan>,
    world: Arc<WorldState>,
    field: Arc<CostField>,
    cost_scale: f32,
}

/// The running task and the planner when idle.
#[derive(Resource, Default)]
pub struct PlanTask {
    task: Option<Task<Finished>>,
    planner: Option<Planner>,
    planner_scene: u64,
}

fn run_plan(
    mut planner: Planner,
    scene: Arc<Scene>,
    req: PlanRequest,
    revision: u64,
    scene_generation: u64,
) -> Finished {
    let t = Instant::now();
    let result = match planner.plan_in_world(&scene, &req) {
        Ok(InWorld::Planned(PlannedInWorld { plan, world, field })) => {
            // The colour scale of cost views, once per result, off the main thread.
            let cost_scale = super::cloud::legend_max(field.cells.iter().map(|c| c[POTENTIAL]));
            Ok(Planned {
                plan: Arc::new(*plan),
                world,
                field,
                cost_scale,
            })
        }
        Ok(InWorld::NoPlan(why)) => Err(format!("no plan: {why}")),
        Err(e) => Err(e.to_string()),
    };
    Finished {
        planner,
        revision,
        scene_generation,
        result,
        ms: t.elapsed().as_secs_f64() * 1e3,
    }
}

/// Starts a task for the newest revision when idle, and collects finished ones.
pub fn drive_planning(
    mut task: ResMut<PlanTask>,
    session: Res<Session>,
    edit: Res<Edit>,
    mut state: ResMut<PlanState>,
) {
    if let Some(t) = task.task.as_mut()
        && let Some(done) = check_ready(t)
    {
        task.task = None;
        task.planner = Some(done.planner);
        task.planner_scene = done.scene_generation;
        state.running_annotation_revision = None;
        if done.scene_generation == session.scene_generation {
            state.answered_annotation_revision = Some(done.revision);
            state.last_ms = done.ms;
            state.result_generation += 1;
            match done.result {
                Ok(p) => {
                    state.problem = None;
                    state.plan = Some(p.plan);
                    state.world = Some(p.world);
                    state.field = Some(p.field);
                    state.cost_scale = p.cost_scale;
                }
                Err(why) => {
                    state.problem = Some(why);
                    state.plan = None;
                }
            }
        }
    }
    if task.task.is_some() || state.answered_annotation_revision == Some(edit.annotation_revision) {
        return;
    }
    let Some(scene) = session.scene.clone() else {
        return;
    };
    let ann = edit.planned();
    if ann.object.is_none() || ann.goals.is_empty() {
        if state.answered_annotation_revision != Some(edit.annotation_revision) {
            state.answered_annotation_revision = Some(edit.annotation_revision);
            state.plan = None;
            state.problem = Some(if ann.object.is_none() {
                "select the object to move (tool O, click one of its points)".into()
            } else {
                "set a goal (tool G, click a surface point)".into()
            });
            state.result_generation += 1;
        }
        return;
    }
    let planner = match task.planner.take() {
        Some(p) if task.planner_scene == session.scene_generation => p,
        _ => Planner::new(),
    };
    let req = PlanRequest::for_goal(ann.clone(), edit.variant, edit.goal_index);
    let (revision, generation) = (edit.annotation_revision, session.scene_generation);
    state.running_annotation_revision = Some(revision);
    task.task = Some(
        AsyncComputeTaskPool::get()
            .spawn(async move { run_plan(planner, scene, req, revision, generation) }),
    );
}

/// Whether the newest edit is planned and shown, its violation probability with it
/// (used by headless waits).
pub fn plan_settled(state: &PlanState, edit: &Edit, task: &PlanTask) -> bool {
    plan_current(state, edit, task) && state.risk_for == Some(state.result_generation)
}

/// Whether the newest edit is planned and shown.
fn plan_current(state: &PlanState, edit: &Edit, task: &PlanTask) -> bool {
    task.task.is_none() && state.answered_annotation_revision == Some(edit.annotation_revision)
}

/// The running violation-probability estimate: the result it is for and its answer.
#[derive(Resource, Default)]
pub struct RiskTask {
    task: Option<Task<(u64, Risk)>>,
}

/// Estimates the shown plan's violation probability ([`crate::plan::risk`]) on the task
/// pool once the plan answers the newest edit (so that it never slows a live re-plan: a
/// drag estimates where it stops), and puts it into the plan when it still is the shown
/// one. A plan that carries one already (the robust variant's) keeps it.
pub fn drive_risk(
    mut task: ResMut<RiskTask>,
    plans: Res<PlanTask>,
    session: Res<Session>,
    edit: Res<Edit>,
    mut state: ResMut<PlanState>,
) {
    if let Some(t) = task.task.as_mut()
        && let Some((generation, risk)) = check_ready(t)
    {
        task.task = None;
        if generation == state.result_generation
            && let Some(plan) = &state.plan
        {
            let mut with_risk = (**plan).clone();
            with_risk.risk = Some(risk);
            state.plan = Some(Arc::new(with_risk));
            state.risk_for = Some(generation);
        }
    }
    let generation = state.result_generation;
    if task.task.is_some() || state.risk_for == Some(generation) {
        return;
    }
    let (Some(plan), Some(world), Some(scene)) = (
        state.plan.clone(),
        state.world.clone(),
        session.scene.clone(),
    ) else {
        state.risk_for = Some(generation);
        return;
    };
    if plan.risk.is_some() {
        state.risk_for = Some(generation);
        return;
    }
    if !plan_current(&state, &edit, &plans) {
        return;
    }
    let model = PerceptionModel::default();
    task.task = Some(AsyncComputeTaskPool::get().spawn(async move {
        (
            generation,
            risk_of_plan::of_plan(&scene, &world, &plan, &model),
        )
    }));
}

/// Live re-planning on the task pool, weight sweeps and VLM role requests.
pub struct PlanningPlugin;

impl Plugin for PlanningPlugin {
    fn build(&self, app: &mut App) {
        app.init_resource::<PlanTask>()
            .init_resource::<RiskTask>()
            .init_resource::<Sweep>()
            .init_resource::<VlmRoles>()
            .add_systems(
                Update,
                (
                    drive_planning,
                    drive_risk.after(drive_planning),
                    drive_sweep,
                    finish_vlm_request,
                )
                    .in_set(EditorSystems::Plan),
            );
    }
}
