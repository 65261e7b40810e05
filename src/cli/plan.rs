//! `optiworld plan`.

use std::path::PathBuf;

use anyhow::Context as _;
use clap::Parser;

use optiworld::files::{Input, check_output_file};
use optiworld::{PlanOutcome, Planner};

use super::common::{PlannerArgs, load_scene};

/// Plan the object's motion: world → fields → A* seed → refinement → 49 frames. Prints
/// the metrics; writes plan.json with --out and a Rerun recording with --rerun.
#[derive(Parser, Debug)]
pub struct PlanCmd {
    /// Scene folder (or MoGe folder with an annotation).
    scene: PathBuf,
    #[command(flatten)]
    planner: PlannerArgs,
    /// Write the plan as JSON.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Write a Rerun recording (.rrd).
    #[arg(long)]
    rerun: Option<PathBuf>,
    /// Print the plan summary as JSON.
    #[arg(long)]
    json: bool,
}

impl PlanCmd {
    pub fn run(&self) -> anyhow::Result<()> {
        let scene = load_scene(&self.scene)?;
        let mut inputs = vec![Input::Folder(&scene.dir)];
        inputs.extend(self.planner.input_files().into_iter().map(Input::File));
        let mut outputs = Vec::new();
        if let Some(out) = &self.out {
            check_output_file("--out", out, &inputs)?;
            outputs.push(("--out", out.as_path()));
        }
        if let Some(rrd) = &self.rerun {
            check_output_file("--rerun", rrd, &inputs)?;
            outputs.push(("--rerun", rrd.as_path()));
        }
        optiworld::files::check_distinct_outputs(&outputs)?;
        let req = self.planner.request_with_roles(&scene)?;
        let mut planner = Planner::new();
        let outcome = planner
            .plan(&scene, &req)
            .with_context(|| format!("cannot plan on {}", self.scene.display()))?;
        let plan = match outcome {
            PlanOutcome::Planned(p) => p,
            PlanOutcome::NoPlan(why) => anyhow::bail!("no plan: {why}"),
        };
        if let Some(out) = &self.out {
            plan.save(out)?;
        }
        if let Some(rrd) = &self.rerun {
            optiworld::export::rerun_log::write_recording(rrd, &scene, Some(&plan), None)?;
        }
        let m = plan.metrics;
        if self.json {
            outln!(
                "{}",
                serde_json::to_string_pretty(&serde_json::json!({
                    "status": plan.status, "variant": plan.variant, "metrics": m,
                    "timing_ms": plan.timing_ms, "expansions": plan.expansions, "notes": plan.notes,
                    "vias": plan.vias, "turn": plan.turn, "risk": plan.risk,
                }))?
            );
            return self.planner.accept(&plan, self.out.as_deref());
        }
        let line = |key: &str, value: String| -> std::io::Result<()> {
            outln!("{key:<16} {value}");
            Ok(())
        };
        line(
            "scene",
            format!(
                "{} ({}), variant {}",
                scene.name,
                self.scene.display(),
                plan.variant
            ),
        )?;
        line("status", format!("{:?}", plan.status))?;
        for n in &plan.notes {
            line("note", n.clone())?;
        }
        for shown in m.shown().iter().chain(&m.shown_safety()) {
            line(shown.name, shown.with_unit())?;
        }
        for (i, v) in plan.vias.iter().enumerate() {
            line(
                &format!("via-point {}", i + 1),
                format!("passed at {:.2} cm", v.distance_m * 100.0),
            )?;
        }
        if let Some(risk) = &plan.risk {
            line("P(violation)", risk.describe())?;
        }
        if let (Some(turn), Some(o)) = (&plan.turn, &m.orientation) {
            let last = plan.frames.len().saturating_sub(1) as f32;
            let angle = optiworld::plan::so3::log(&optiworld::plan::plan_file::from_rows(
                &turn.goal_rotation,
            ))
            .norm()
            .to_degrees();
            line(
                "turn",
                format!(
                    "{angle:.1}° from frame {:.0} to {:.0}; ends {:.2}° from the goal rotation, \
                     tilt at most {:.1}°{}, angular accel {:.2e} rad/frame²",
                    turn.window.start * last,
                    turn.window.end * last,
                    o.final_error_deg,
                    o.max_tilt_deg,
                    turn.upright_limit_deg
                        .map_or(String::new(), |l| format!(" (held within {l:.0}°)")),
                    o.angular_acceleration
                ),
            )?;
        }
        line("timing", timing(&plan))?;
        line(
            "grid",
            format!(
                "{}x{}x{} at {:.1} mm",
                plan.grid_dims[0],
                plan.grid_dims[1],
                plan.grid_dims[2],
                plan.cell_m * 1000.0
            ),
        )?;
        self.planner.accept(&plan, self.out.as_deref())
    }
}

/// The plan's stage timings, one line.
fn timing(plan: &optiworld::Plan) -> String {
    let t = plan.timing_ms;
    format!(
        "world {:.1} ms, fields {:.1} ms, seed {:.1} ms ({} expansions), refine {:.1} ms ({} \
         iterations), total {:.1} ms{}",
        t.world_ms,
        t.fields_ms,
        t.seed_ms,
        plan.expansions,
        t.refine_ms,
        plan.refine_iterations,
        t.total_ms,
        if plan.risk.is_some() {
            format!("; P(violation) {:.1} ms", t.risk_ms)
        } else {
            String::new()
        }
    )
}
