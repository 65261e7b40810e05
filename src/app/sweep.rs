//! The sweep tool: vary one weight over N steps off the main thread, pin every resulting
//! path (its own colour) and plot how the metrics change with the weight.

use std::sync::Arc;

use bevy::prelude::*;
use bevy::tasks::futures::check_ready;
use bevy::tasks::{AsyncComputeTaskPool, Task};

use super::state::{Edit, Session, ViewSettings};
use crate::plan::{Plan, PlanOutcome, PlanRequest, Planner};
use crate::scene::weights::WeightSweep;

/// Sweep settings and results.
#[derive(Resource)]
pub struct Sweep {
    pub name: String,
    pub start: f32,
    pub stop: f32,
    pub steps: usize,
    pub results: Vec<(f32, Arc<Plan>)>,
    pub message: String,
    /// Sweeps finished so far (scripts wait for the one they started).
    pub finished: u64,
    task: Option<Task<Vec<(f32, Result<Plan, String>)>>>,
}

impl Default for Sweep {
    fn default() -> Self {
        Self {
            name: "safe".into(),
            start: 0.0,
            stop: 3.0,
            steps: 5,
            results: Vec::new(),
            message: String::new(),
            finished: 0,
            task: None,
        }
    }
}

impl Sweep {
    /// Whether a sweep is running.
    pub fn running(&self) -> bool {
        self.task.is_some()
    }

    /// Starts a sweep of the current annotation (replacing earlier results).
    pub fn start(&mut self, session: &Session, edit: &Edit) {
        let Some(scene) = session.scene.clone() else {
            return;
        };
        let (name, a, b, n) = (self.name.clone(), self.start, self.stop, self.steps.max(1));
        let req = PlanRequest::for_goal(edit.annotation.clone(), edit.variant, edit.goal_index);
        self.results.clear();
        self.message = format!("sweeping {name} over {n} steps…");
        self.task = Some(AsyncComputeTaskPool::get().spawn(async move {
            let mut planner = Planner::new();
            let sweep = WeightSweep::new(&name, a, b, n);
            sweep
                .values
                .iter()
                .map(|&v| {
                    let mut r = req.clone();
                    let out = match r.annotation.weights.set(&name, v) {
                        Err(e) => Err(e.to_string()),
                        Ok(()) => match planner.plan(&scene, &r) {
                            Ok(PlanOutcome::Planned(p)) => Ok(*p),
                            Ok(PlanOutcome::NoPlan(why)) => Err(why.to_string()),
                            Err(e) => Err(e.to_string()),
                        },
                    };
                    (v, out)
                })
                .collect()
        }));
    }
}

/// Collects a finished sweep and pins its plans.
pub fn drive_sweep(mut sweep: ResMut<Sweep>, mut view: ResMut<ViewSettings>) {
    let Some(task) = sweep.task.as_mut() else {
        return;
    };
    let Some(done) = check_ready(task) else {
        return;
    };
    sweep.task = None;
    sweep.finished += 1;
    let name = sweep.name.clone();
    let mut failed = 0;
    for (v, r) in done {
        match r {
            Ok(p) => {
                let p = Arc::new(p);
                let c = crate::export::overview::palette_color(view.pinned.len());
                view.pinned.push(super::state::Pinned {
                    name: format!("{name}={v:.3}"),
                    plan: p.clone(),
                    color: c,
                    visible: true,
                });
                sweep.results.push((v, p));
            }
            Err(_) => failed += 1,
        }
    }
    sweep.message = format!(
        "{} plans pinned{}",
        sweep.results.len(),
        if failed > 0 {
            format!(", {failed} without a plan")
        } else {
            String::new()
        }
    );
}
