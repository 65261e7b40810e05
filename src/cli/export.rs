//! `optiworld export das` and `optiworld export das-dataset`.

use std::path::PathBuf;

use anyhow::{Context as _, bail};
use clap::{Parser, Subcommand};

use optiworld::export::das::{DasOptions, Fit, export_das};
use optiworld::export::dataset::DatasetWriter;
use optiworld::{Plan, PlanOutcome, Planner};

use super::bench::collect_scenes;
use super::common::{PlannerArgs, load_scene, parse_variant};

#[derive(Subcommand, Debug)]
// Parsed once per run: the size difference of the variants costs nothing.
#[allow(clippy::large_enum_variant)]
pub enum Export {
    /// Write DaS inputs for one plan: first_frame.png, tracking.mp4 (49×720×480 H.264),
    /// prompt.txt, object_motions.json, plan.json, das_command.txt.
    Das(Das),
    /// Write many samples in DaS's dataset layout, with labels.jsonl.
    DasDataset(DasDataset),
}

impl Export {
    pub fn run(&self) -> anyhow::Result<()> {
        match self {
            Export::Das(d) => d.run(),
            Export::DasDataset(d) => d.run(),
        }
    }
}

fn parse_fit(s: &str) -> anyhow::Result<Fit> {
    Fit::parse(s).with_context(|| format!("--fit {s:?}: expected stretch or crop"))
}

#[derive(Parser, Debug)]
pub struct Das {
    scene: PathBuf,
    /// Use this plan instead of planning.
    #[arg(long)]
    plan: Option<PathBuf>,
    #[command(flatten)]
    planner: PlannerArgs,
    /// stretch (DaS's own resize, default) or crop (centre crop to 3:2, intrinsics adjusted).
    #[arg(long, default_value = "stretch")]
    fit: String,
    /// Prompt (default: the annotation's instruction).
    #[arg(long)]
    prompt: Option<String>,
    /// Also write a Rerun recording with the tracking frames.
    #[arg(long)]
    rerun: Option<PathBuf>,
    #[arg(long)]
    out: PathBuf,
}

impl Das {
    pub fn run(&self) -> anyhow::Result<()> {
        let scene = load_scene(&self.scene)?;
        let plan: Plan = match &self.plan {
            Some(p) => Plan::load(p)?,
            None => {
                let req = self.planner.request(&scene)?;
                match Planner::new().plan(&scene, &req)? {
                    PlanOutcome::Planned(p) => *p,
                    PlanOutcome::NoPlan(why) => bail!("no plan: {why}"),
                }
            }
        };
        let options = DasOptions {
            fit: parse_fit(&self.fit)?,
            prompt: self.prompt.clone(),
        };
        let r = export_das(&scene, &plan, &options, &self.out)?;
        if let Some(rrd) = &self.rerun {
            let k = options.fit.intrinsics(&scene.intrinsics);
            let points = optiworld::export::das::tracking_points(&scene, |i| {
                scene.label_map[i] == plan.object
            });
            let frames = optiworld::export::das::render_frames(
                &points,
                &k,
                &optiworld::export::das::plan_shifts(&plan),
            );
            optiworld::export::rerun_log::write_recording(
                rrd,
                &scene,
                Some(&plan),
                Some((&frames, [k.width, k.height])),
            )?;
        }
        println!(
            "wrote DaS inputs to {} ({} frames; render {:.0} ms, encode {:.0} ms)",
            r.dir.display(),
            r.frames,
            r.render_ms,
            r.encode_ms
        );
        println!(
            "run DaS with: (cd {} && sh das_command.txt)",
            r.dir.display()
        );
        Ok(())
    }
}

#[derive(Parser, Debug)]
pub struct DasDataset {
    /// Scene folders or folders of scenes.
    scenes: Vec<PathBuf>,
    /// Variants per scene (comma-separated), e.g. full,no-safety.
    #[arg(long, default_value = "full")]
    variants: String,
    /// Also one sample per annotated goal (counterfactual goals).
    #[arg(long)]
    all_goals: bool,
    #[arg(long, default_value = "stretch")]
    fit: String,
    #[arg(long)]
    out: PathBuf,
}

impl DasDataset {
    pub fn run(&self) -> anyhow::Result<()> {
        let scenes = collect_scenes(&self.scenes)?;
        let variants: Vec<_> = self
            .variants
            .split(',')
            .map(|v| parse_variant(v.trim()))
            .collect::<anyhow::Result<_>>()?;
        let mut writer = DatasetWriter::create(&self.out, parse_fit(&self.fit)?)?;
        let bar = indicatif::ProgressBar::new(scenes.len() as u64);
        for path in &scenes {
            let scene = load_scene(path)?;
            let goals = if self.all_goals {
                scene.annotation.goals.len().max(1)
            } else {
                1
            };
            let mut planner = Planner::new();
            for g in 0..goals {
                for v in &variants {
                    let mut req = optiworld::PlanRequest::new(scene.annotation.clone());
                    req.variant = *v;
                    req.goal_index = g;
                    match planner.plan(&scene, &req)? {
                        PlanOutcome::Planned(p) => {
                            writer.add(
                                &scene,
                                &p,
                                &format!("goal{g}-{v}"),
                                &scene.annotation.instruction,
                            )?;
                        }
                        PlanOutcome::NoPlan(why) => {
                            eprintln!("skipped {} goal {g} {v}: {why}", scene.name)
                        }
                    }
                }
            }
            bar.inc(1);
        }
        bar.finish_and_clear();
        let n = writer.len();
        writer.finish()?;
        println!("wrote {n} samples to {}", self.out.display());
        Ok(())
    }
}
