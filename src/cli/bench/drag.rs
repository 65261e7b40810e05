//! `bench --drag`: what one update of a path drag costs in the editor: the plan after
//! its via-point moved (the world cached, as in a drag), per scene at 96³.

use std::path::PathBuf;
use std::time::Instant;

use optiworld::math::{Vec3, quantile, vec3};
use optiworld::scene::ViaPoint;
use optiworld::{PlanOutcome, PlanRequest, Planner};

use super::super::common::load_scene;
use super::Bench;
use super::timing::p50;

/// Updates per drag: a sweep of the grabbed point sideways, 0 to 15 cm.
const UPDATES: usize = 30;

impl Bench {
    pub(super) fn run_drag(&self, scenes: &[PathBuf]) -> anyhow::Result<()> {
        let mut md = String::from(
            "| scene | updates | planned | update ms p50 | update ms p95 | max ms |\n|---|---|---|---|---|---|\n",
        );
        let mut all = Vec::new();
        for path in scenes {
            let scene = load_scene(path)?;
            let mut req = PlanRequest::new(scene.annotation.clone());
            req.annotation.weights.resolution = 96;
            let mut planner = Planner::new();
            let PlanOutcome::Planned(free) = planner.plan(&scene, &req)? else {
                continue;
            };
            let Some(world) = planner.world().cloned() else {
                continue;
            };
            // Grab the frame a third of the way and drag it sideways (grid x).
            let grabbed = vec3(free.frames[free.frames.len() / 3]);
            let side = world.grid.to_scene(&Vec3::new(1.0, 0.0, 0.0));
            let mut times = Vec::new();
            let mut planned = 0;
            for _ in 0..self.repeats.min(10) {
                for k in 0..UPDATES {
                    let p = grabbed + side * (0.15 * k as f32 / (UPDATES - 1) as f32);
                    req.annotation.via_points = vec![ViaPoint {
                        pixel: None,
                        point: Some([p.x, p.y, p.z]),
                        height_m: 0.0,
                    }];
                    let t = Instant::now();
                    let outcome = planner.plan(&scene, &req)?;
                    times.push(t.elapsed().as_secs_f64() * 1e3);
                    planned += matches!(outcome, PlanOutcome::Planned(_)) as usize;
                }
            }
            md.push_str(&format!(
                "| {} | {} | {} | {:.1} | {:.1} | {:.1} |\n",
                scene.name,
                times.len(),
                planned,
                p50(&times),
                quantile(&times, 0.95),
                times.iter().copied().fold(0.0, f64::max)
            ));
            all.extend(times);
        }
        md.push_str(&format!(
            "| all | {} | | {:.1} | {:.1} | {:.1} |\n",
            all.len(),
            p50(&all),
            quantile(&all, 0.95),
            all.iter().copied().fold(0.0, f64::max)
        ));
        optiworld::files::write_file(self.out.join("drag.md"), &md)?;
        out!("{md}");
        Ok(())
    }
}
