//! `bench --turn`: what a re-plan costs with a turn at the goal, next to the same re-plan
//! without one: the goal rotation swept as a drag of the turn ring makes it (0 to 180°
//! about up in 30 steps; the world cached, as in the editor), per scene at 96³.

use std::path::PathBuf;
use std::time::Instant;

use optiworld::math::quantile;
use optiworld::scene::GoalRotation;
use optiworld::{PlanOutcome, PlanRequest, Planner};

use super::super::common::load_scene;
use super::Bench;
use super::timing::p50;

/// Updates per sweep of the ring.
const UPDATES: usize = 30;

impl Bench {
    pub(super) fn run_turn(&self, scenes: &[PathBuf]) -> anyhow::Result<()> {
        let mut md = String::from(
            "| scene | re-plans | re-plan ms p50 / p95 (no turn) | with a turn p50 / p95 | \
             ratio p50 | turned in the whole motion | largest final error (°) |\n\
             |---|---|---|---|---|---|---|\n",
        );
        let (mut all_plain, mut all_turn) = (Vec::new(), Vec::new());
        for path in scenes {
            let scene = load_scene(path)?;
            let mut req = PlanRequest::new(scene.annotation.clone());
            req.annotation.weights.resolution = 96;
            req.annotation.goal_rotation = None;
            let mut planner = Planner::new();
            let PlanOutcome::Planned(_) = planner.plan(&scene, &req)? else {
                continue;
            };
            let (mut plain, mut turned) = (Vec::new(), Vec::new());
            let (mut whole, mut planned, mut worst) = (0, 0, 0f32);
            for _ in 0..self.repeats.min(10) {
                for k in 0..UPDATES {
                    // The same λ change in both: the weights move as a slider would.
                    let goal = 4.0 + 0.1 * (k % 2) as f32;
                    req.annotation.weights.lambda_goal = goal;
                    req.annotation.goal_rotation = None;
                    let t = Instant::now();
                    planner.plan(&scene, &req)?;
                    plain.push(t.elapsed().as_secs_f64() * 1e3);
                    let yaw = 180.0 * (k + 1) as f32 / UPDATES as f32;
                    req.annotation.goal_rotation = Some(GoalRotation::YawDeg(yaw));
                    let t = Instant::now();
                    let outcome = planner.plan(&scene, &req)?;
                    turned.push(t.elapsed().as_secs_f64() * 1e3);
                    if let PlanOutcome::Planned(p) = outcome {
                        planned += 1;
                        whole += p
                            .turn
                            .is_some_and(|t| t.window.start == 0.0 && t.window.end == 1.0)
                            as usize;
                        if let Some(o) = p.metrics.orientation {
                            worst = worst.max(o.final_error_deg);
                        }
                    }
                }
            }
            md.push_str(&row(
                &scene.name,
                &plain,
                &turned,
                &format!("{whole} of {planned} | {worst:.2}"),
            ));
            all_plain.extend(plain);
            all_turn.extend(turned);
        }
        md.push_str(&row("all", &all_plain, &all_turn, " | "));
        optiworld::files::write_file(self.out.join("turn.md"), &md)?;
        out!("{md}");
        Ok(())
    }
}

/// One row of the table: re-plan times without and with a turn (p50 / p95), their
/// ratio, then `rest` (the last two columns).
fn row(name: &str, plain: &[f64], turned: &[f64], rest: &str) -> String {
    format!(
        "| {name} | {} | {:.1} / {:.1} | {:.1} / {:.1} | {:.2} | {rest} |\n",
        turned.len(),
        p50(plain),
        quantile(plain, 0.95),
        p50(turned),
        quantile(turned, 0.95),
        p50(turned) / p50(plain).max(1e-9),
    )
}
