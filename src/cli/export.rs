//! `optiworld export das` and `optiworld export das-dataset`.

use std::path::PathBuf;

use anyhow::{Context as _, bail};
use clap::{Parser, Subcommand};

use optiworld::export::das::{DAS_FRAMES, export_das};
use optiworld::files::{Input, check_output_file, check_output_folder};
use optiworld::{Plan, PlanOutcome, Planner};

use super::bench::collect_scenes;
use super::common::{DasArgs, PlannerArgs, load_scene};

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

#[derive(Parser, Debug)]
pub struct Das {
    scene: PathBuf,
    /// Use this plan instead of planning.
    #[arg(long)]
    plan: Option<PathBuf>,
    #[command(flatten)]
    planner: PlannerArgs,
    #[command(flatten)]
    das: DasArgs,
    /// The prompt as written (default: see --prompt-from).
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
        let options = self.das.options(self.prompt.clone())?;
        let scene = load_scene(&self.scene)?;
        let mut inputs = vec![Input::Folder(&scene.dir)];
        if let Some(p) = &self.plan {
            inputs.push(Input::File(p));
        }
        inputs.extend(self.planner.input_files().into_iter().map(Input::File));
        check_output_folder("--out", &self.out, &inputs)?;
        if let Some(rrd) = &self.rerun {
            check_output_file("--rerun", rrd, &inputs)?;
            // Not one of the export's own files either.
            let das_files: Vec<PathBuf> = optiworld::export::das::DAS_FILES
                .iter()
                .map(|f| self.out.join(f))
                .collect();
            let mut outputs: Vec<(&str, &std::path::Path)> =
                das_files.iter().map(|f| ("--out", f.as_path())).collect();
            outputs.push(("--rerun", rrd.as_path()));
            optiworld::files::check_distinct_outputs(&outputs)?;
        }
        if self.planner.frames != DAS_FRAMES {
            bail!(
                "--frames {}: DaS takes {DAS_FRAMES} frames (leave --frames out)",
                self.planner.frames
            );
        }
        let plan: Plan = match &self.plan {
            Some(p) => {
                let plan = Plan::load(p)?;
                if plan.frames.len() != DAS_FRAMES {
                    bail!(
                        "{}: the plan has {} frame positions; DaS takes {DAS_FRAMES}",
                        p.display(),
                        plan.frames.len()
                    );
                }
                plan
            }
            None => {
                let req = self.planner.request_with_roles(&scene)?;
                match Planner::new().plan(&scene, &req)? {
                    PlanOutcome::Planned(p) => *p,
                    PlanOutcome::NoPlan(why) => bail!("no plan: {why}"),
                }
            }
        };
        // A video of a motion that does not get there is not what was asked for.
        self.planner.accept(&plan, None)?;
        let r = export_das(&scene, &plan, &options, &self.out)?;
        if let Some(rrd) = &self.rerun {
            let k = options.fit.intrinsics(&scene.intrinsics);
            let points = optiworld::export::das::tracking_points(&scene, options.fit, |i| {
                scene.label_map[i] == plan.object
            });
            let frames = optiworld::export::das::render_motions(
                &points,
                &k,
                &optiworld::export::das::plan_motions(&plan),
            );
            optiworld::export::rerun_log::write_recording(
                rrd,
                &scene,
                Some(&plan),
                Some((&frames, [k.width, k.height])),
            )?;
        }
        outln!(
            "wrote DaS inputs to {} ({} frames; render {:.0} ms, encode {:.0} ms)",
            r.dir.display(),
            r.frames,
            r.render_ms,
            r.encode_ms
        );
        outln!(
            "run DaS with: DAS_ROOT=/path/to/DiffusionAsShader sh {}",
            r.dir.join("das_command.txt").display()
        );
        Ok(())
    }
}

#[derive(Parser, Debug)]
pub struct DasDataset {
    /// Scene folders or folders of scenes.
    scenes: Vec<PathBuf>,
    /// Variants per scene (comma-separated), e.g. full,no-safety.
    #[arg(long, default_value = "full", value_delimiter = ',', value_parser = super::common::variant_value())]
    variants: Vec<optiworld::plan::Variant>,
    /// Also one sample per annotated goal (counterfactual goals).
    #[arg(long)]
    all_goals: bool,
    #[command(flatten)]
    das: DasArgs,
    #[arg(long)]
    out: PathBuf,
}

impl DasDataset {
    /// One code path with `dataset cases/run/merge`: the cases of these scenes run into
    /// `--out` (per-case folders under `cases/`), then merge into the DaS layout; cases
    /// without a plan are reported and left out.
    pub fn run(&self) -> anyhow::Result<()> {
        use optiworld::export::batch;
        let scenes = collect_scenes(&self.scenes)?;
        let variants = self.variants.clone();
        let style = self.das.options(None)?;
        let cases = batch::expand(&scenes, &variants, self.all_goals, &[])?;
        batch::check_run(&cases, &self.out)?;
        std::fs::create_dir_all(&self.out)
            .with_context(|| format!("cannot create {}", self.out.display()))?;
        batch::write_cases(&self.out.join("cases.jsonl"), &cases)?;
        let bar = indicatif::ProgressBar::new(cases.len() as u64);
        let jobs = optiworld::parallel::cores();
        batch::run(&cases, &self.out, true, &style, jobs, &|k, _| {
            bar.set_position(k as u64)
        })?;
        bar.finish_and_clear();
        let (_, failed, _) = batch::status(&cases, &self.out);
        for id in &failed {
            let f = self.out.join("failures").join(format!("{id}.json"));
            let why = std::fs::read_to_string(&f).unwrap_or_default();
            eprintln!("skipped case {id}: {why}");
        }
        let kept: Vec<_> = cases
            .into_iter()
            .filter(|c| batch::is_done(&self.out, &c.id))
            .collect();
        let n = batch::merge(&kept, &self.out).map_err(anyhow::Error::msg)?;
        outln!("wrote {n} samples to {}", self.out.display());
        Ok(())
    }
}
