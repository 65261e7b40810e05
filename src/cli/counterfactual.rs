//! `optiworld counterfactual`.

use std::fmt::Write as _;
use std::path::PathBuf;

use anyhow::{Context as _, bail};
use clap::Parser;

use optiworld::export::dataset::DatasetWriter;
use optiworld::export::overview::{PALETTE, render_overview};
use optiworld::scene::weights::WeightSweep;
use optiworld::scene::{Goal, ViaPoint};
use optiworld::{Plan, PlanOutcome, PlanRequest, Planner, Variant};

use super::common::{DasArgs, load_scene};

/// Counterfactual exploration (paper §5.4): one scene, one plan per case where only the
/// goal, the via-points, the turn at the goal, one weight, or the variant changes. Writes one plan per case, `labels.jsonl`
/// (parameters and metrics), `overview.png` (all paths over the first frame, numbered
/// legend) with `overview.md`, and with --das a DaS dataset of every case.
#[derive(Parser, Debug)]
pub struct Counterfactual {
    scene: PathBuf,
    /// JSON list of goals ([{"pixel": [u, v]} | {"point": [x, y, z]}, …]); `annotation` uses the annotated goals.
    #[arg(long, conflicts_with_all = ["sweep", "variants", "via_sets", "yaws"])]
    goals: Option<String>,
    /// Comma-separated turns at the goal about up, degrees (e.g. 0,45,90): one case each.
    #[arg(
        long,
        value_name = "DEG,…",
        allow_hyphen_values = true,
        value_delimiter = ',',
        conflicts_with_all = ["sweep", "variants", "via_sets"]
    )]
    yaws: Option<Vec<f32>>,
    /// JSON list of via-point lists, one case each ([[{"pixel": [u, v], "height_m": 0.05}, …], [], …];
    /// `[]` plans without via-points).
    #[arg(long, value_name = "FILE.json", conflicts_with_all = ["sweep", "variants"])]
    via_sets: Option<PathBuf>,
    /// Sweep one weight: NAME=START:STOP:N (N cases, inclusive).
    #[arg(long, conflicts_with = "variants")]
    sweep: Option<String>,
    /// Comma-separated variants.
    #[arg(long, value_delimiter = ',', value_parser = super::common::variant_value())]
    variants: Option<Vec<Variant>>,
    /// Also export every case as DaS inputs (dataset layout) into OUT/das.
    #[arg(long)]
    das: bool,
    #[command(flatten)]
    das_style: DasArgs,
    #[arg(long)]
    out: PathBuf,
}

struct Case {
    name: String,
    request: PlanRequest,
}

impl Counterfactual {
    fn cases(&self, base: &PlanRequest) -> anyhow::Result<Vec<Case>> {
        let mut cases = Vec::new();
        if let Some(g) = &self.goals {
            let goals: Vec<Goal> = if g == "annotation" {
                base.annotation.goals.clone()
            } else {
                let text = optiworld::files::read_text(std::path::Path::new(g))
                    .with_context(|| format!("cannot read {g}"))?;
                serde_json::from_str(&text)
                    .with_context(|| format!("{g}: expected a JSON list of goals"))?
            };
            if goals.is_empty() {
                bail!("no goals to plan to");
            }
            check_case_count(goals.len(), "--goals")?;
            for (i, goal) in goals.into_iter().enumerate() {
                let mut r = base.clone();
                r.annotation.goals = vec![goal];
                r.goal_index = 0;
                cases.push(Case {
                    name: format!("goal {i}"),
                    request: r,
                });
            }
        } else if let Some(path) = &self.via_sets {
            let text = optiworld::files::read_text(path)
                .with_context(|| format!("cannot read {}", path.display()))?;
            let sets: Vec<Vec<ViaPoint>> = serde_json::from_str(&text).with_context(|| {
                format!(
                    "{}: expected a JSON list of via-point lists",
                    path.display()
                )
            })?;
            if sets.is_empty() {
                bail!("{}: no via-point lists", path.display());
            }
            check_case_count(sets.len(), "--via-sets")?;
            for (i, vias) in sets.into_iter().enumerate() {
                let mut r = base.clone();
                r.annotation.via_points = vias;
                r.annotation
                    .validate()
                    .with_context(|| format!("{}: list {i}", path.display()))?;
                cases.push(Case {
                    name: format!("via-points {i} ({})", r.annotation.via_points.len()),
                    request: r,
                });
            }
        } else if let Some(yaws) = &self.yaws {
            check_case_count(yaws.len(), "--yaws")?;
            for &deg in yaws {
                let mut r = base.clone();
                let rotation = optiworld::scene::GoalRotation::YawDeg(deg);
                rotation
                    .validate()
                    .with_context(|| format!("--yaws {deg}"))?;
                r.annotation.goal_rotation = (deg != 0.0).then_some(rotation);
                cases.push(Case {
                    name: format!("yaw {deg}°"),
                    request: r,
                });
            }
        } else if let Some(s) = &self.sweep {
            let sweep = WeightSweep::parse(s).map_err(|e| anyhow::anyhow!("--{e}"))?;
            let name = &sweep.name;
            check_case_count(sweep.values.len(), "--sweep")?;
            for &v in &sweep.values {
                let mut r = base.clone();
                r.annotation
                    .weights
                    .set(name, v)
                    .with_context(|| format!("--sweep {name}={v}"))?;
                cases.push(Case {
                    name: format!("{name}={v:.3}"),
                    request: r,
                });
            }
        } else if let Some(variants) = &self.variants {
            check_case_count(variants.len(), "--variants")?;
            for &variant in variants {
                let mut r = base.clone();
                r.variant = variant;
                cases.push(Case {
                    name: variant.to_string(),
                    request: r,
                });
            }
        } else {
            bail!("give --goals, --via-sets, --yaws, --sweep or --variants");
        }
        Ok(cases)
    }

    pub fn run(&self) -> anyhow::Result<()> {
        let style = self.das_style.options(None)?;
        let scene = load_scene(&self.scene)?;
        // Every file this command reads is an input no output may replace.
        let mut inputs = vec![optiworld::files::Input::Folder(&scene.dir)];
        let goals_file = self
            .goals
            .as_deref()
            .filter(|g| *g != "annotation")
            .map(std::path::Path::new);
        inputs.extend(goals_file.map(optiworld::files::Input::File));
        inputs.extend(self.via_sets.as_deref().map(optiworld::files::Input::File));
        optiworld::files::check_output_folder("--out", &self.out, &inputs)?;
        let base = PlanRequest::new(scene.annotation.clone());
        let cases = self.cases(&base)?;
        std::fs::create_dir_all(&self.out)
            .with_context(|| format!("cannot create {}", self.out.display()))?;
        let mut planner = Planner::new();
        let mut plans: Vec<(String, Plan)> = Vec::new();
        let mut labels = String::new();
        let headers = optiworld::plan::metrics::shown_headers();
        let mut table = format!(
            "| # | case | variant | {} |\n|---|---|---|{}\n",
            headers.join(" | "),
            "---|".repeat(headers.len())
        );
        let bar = indicatif::ProgressBar::new(cases.len() as u64);
        for (i, case) in cases.iter().enumerate() {
            match planner.plan(&scene, &case.request)? {
                PlanOutcome::Planned(p) => {
                    let file = format!("case_{i:02}.plan.json");
                    p.save(&self.out.join(&file))?;
                    let m = p.metrics;
                    let line = serde_json::json!({
                        "index": i, "case": case.name, "plan": file, "variant": p.variant,
                        "goal": p.goal, "goal_surface": p.goal_surface, "weights": p.weights, "metrics": m,
                        "turn": p.turn,
                    });
                    writeln!(labels, "{line}")?;
                    let c = PALETTE[plans.len() % PALETTE.len()];
                    writeln!(
                        table,
                        "| {} <span style=\"color:#{:02x}{:02x}{:02x}\">■</span> | {} | {} | {} |",
                        plans.len(),
                        c[0],
                        c[1],
                        c[2],
                        case.name,
                        p.variant,
                        m.shown().map(|s| s.value).join(" | ")
                    )?;
                    plans.push((case.name.clone(), *p));
                }
                PlanOutcome::NoPlan(why) => eprintln!("case {i} ({}): no plan: {why}", case.name),
            }
            bar.inc(1);
        }
        bar.finish_and_clear();
        optiworld::files::write_file(self.out.join("labels.jsonl"), &labels)?;
        optiworld::files::write_file(self.out.join("overview.md"), &table)?;
        let refs: Vec<&Plan> = plans.iter().map(|(_, p)| p).collect();
        let img = render_overview(&scene, &refs, 2);
        optiworld::files::write_png(
            &self.out.join("overview.png"),
            img.width(),
            img.height(),
            image::ExtendedColorType::Rgb8,
            img.as_raw(),
        )
        .context("writing overview.png")?;
        if self.das {
            let mut writer = DatasetWriter::create(&self.out.join("das"))?;
            for (name, p) in &plans {
                writer.add(&scene, p, name, &style)?;
            }
            writer.finish()?;
        }
        out!("{table}");
        outln!("wrote {} case(s) to {}", plans.len(), self.out.display());
        let _ = Variant::Full;
        Ok(())
    }
}

/// The most cases one counterfactual run plans (each is a plan, a row of the table and
/// a path in the overview): larger studies are datasets (`optiworld dataset`).
pub const MAX_COUNTERFACTUAL_CASES: usize = 256;

fn check_case_count(n: usize, flag: &str) -> anyhow::Result<()> {
    if n > MAX_COUNTERFACTUAL_CASES {
        bail!(
            "{flag}: {n} cases; a counterfactual plans at most {MAX_COUNTERFACTUAL_CASES} \
             (use `optiworld dataset` for larger studies)"
        );
    }
    Ok(())
}
