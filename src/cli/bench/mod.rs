//! `optiworld bench`.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{Context as _, bail};
use clap::Parser;

use optiworld::plan::{Metrics, Variant};
use optiworld::{PlanOutcome, PlanRequest, Planner};

mod calibration;
mod drag;
mod image_sizes;
mod segment_real;
mod studies;
mod timing;
mod turn;

use super::common::{load_scene, scenes_dir};

/// Run every variant on every scene and write the ablation table (table.md, table.csv:
/// Viol.@succ., Accel., Jerk, Energy, goal error, path length), or with --timing measure
/// re-planning after a λ change and world builds at 64³, 96³, 128³ and 192³.
#[derive(Parser, Debug)]
pub struct Bench {
    /// Scene folders, or folders of scenes (e.g. a `synth --bench` output). Default: the bundled scenes.
    scenes: Vec<PathBuf>,
    /// Output folder for table.md / table.csv / timing.md.
    #[arg(long, default_value = "bench-out")]
    out: PathBuf,
    /// Timing mode instead of the ablation table.
    #[arg(long)]
    timing: bool,
    /// Re-plans and edits per scene and resolution in timing mode (world builds: 3 to 10;
    /// at most 10000).
    #[arg(long, default_value_t = 30)]
    repeats: usize,
    /// Grid resolutions timed in timing mode (each within 8..=512, at most 16 of them).
    #[arg(long, value_delimiter = ',', default_values_t = [64u32, 96, 128, 192])]
    resolutions: Vec<u32>,
    /// Write one Rerun recording per scene (full variant) into OUT/rerun/.
    #[arg(long)]
    rerun: bool,
    /// Robustness mode: the bundled scenes (and `--robustness-set N` seeded benchmark
    /// scenes) clean and with each realistic defect alone and all together, judged on
    /// the clean geometry → OUT/robustness.md, robustness.json.
    #[arg(long)]
    robustness: bool,
    /// Calibration mode: N seeded benchmark scenes (`--seed`), each perceived with
    /// errors drawn from the perception model at 1, 2 and 4 times its σs, planned by the
    /// full, euclidean and no-safety variants; the predicted P(violation) against the
    /// violations in the true geometry → OUT/calibration.md, calibration.json.
    #[arg(long, value_name = "N")]
    calibration: Option<usize>,
    /// Seeded benchmark scenes added in robustness mode.
    #[arg(long, default_value_t = 0, value_name = "N")]
    robustness_set: usize,
    /// Which layouts robustness mode studies: the bundled scenes, the furniture / desk /
    /// rolled-camera / far-table layouts that test the world model (`up` not given), or
    /// both.
    #[arg(long, value_enum, default_value_t = Layouts::Bundled)]
    layouts: Layouts,
    /// Defect level in robustness mode (1 = typical MoGe/SAM output).
    #[arg(long, default_value_t = 1.0)]
    level: f32,
    /// Seed of the defects and of the benchmark set in robustness mode.
    #[arg(long, default_value_t = 7)]
    seed: u64,
    /// Segmentation mode: the bundled scenes rendered at `--size` without labels; times
    /// the plane detection (once per scene) and one click per object (p50/p95), with the
    /// IoU of each click's segment → OUT/segment.md.
    #[arg(long)]
    segment: bool,
    /// Real-frame segmentation mode: every labelled organised PCL cloud (.pcd) in DIR
    /// (the mOSD layout: label 0 missing, 1–9 the table, 10·k + part object k) imported,
    /// segmented without its labels, one click per object, proposals, table and `up`
    /// scored → OUT/segment-real.md, segment-real.json.
    #[arg(long, value_name = "DIR")]
    segment_real: Option<PathBuf>,
    /// Image size in segmentation mode.
    #[arg(long, default_value = "1280x720", value_name = "WxH")]
    size: String,
    /// Roles mode: the rule roles of 1000 label names (from the vocabulary and the
    /// WordNet table) under four moved objects and instructions, `--repeats` times; p50
    /// and p95 per 1000 labels → OUT/roles.md.
    #[arg(long)]
    roles: bool,
    /// Drag mode: what one update of a path drag costs (a via-point moved sideways in 30
    /// steps, the world cached as in the editor), per scene at 96³ → OUT/drag.md.
    #[arg(long)]
    drag: bool,
    /// Turn mode: what a re-plan costs with a turn at the goal (its rotation swept 0 to
    /// 180° about up in 30 steps, the world cached as in the editor), next to the same
    /// re-plan without one, per scene at 96³ → OUT/turn.md.
    #[arg(long)]
    turn: bool,
    /// Image-size mode: the editor's steps (the segmentation index, a segment click, the
    /// goal click that builds the world, a goal click with it kept) on each scene at its
    /// own size and upsampled to `--megapixels`, in one run → OUT/image-sizes.md.
    #[arg(long)]
    image_sizes: bool,
    /// The pixel count image-size mode upsamples to, in millions.
    #[arg(long, default_value_t = 12.0, value_name = "MP")]
    megapixels: f32,
    /// Image-size mode: the pixel clicked to segment (default: the middle of the
    /// annotation's object).
    #[arg(long, value_name = "U,V")]
    click: Option<String>,
    /// Image-size mode: the goal pixel (default: the annotation's first goal).
    #[arg(long, value_name = "U,V")]
    goal: Option<String>,
}

/// The layouts of robustness mode.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Layouts {
    Bundled,
    Hard,
    Both,
}

/// Every scene folder under `paths` (a folder with scene.json or points.exr is a scene).
pub fn collect_scenes(paths: &[PathBuf]) -> anyhow::Result<Vec<PathBuf>> {
    let roots = if paths.is_empty() {
        vec![scenes_dir()]
    } else {
        paths.to_vec()
    };
    let is_scene = |p: &Path| p.join("scene.json").is_file() || p.join("points.exr").is_file();
    let mut out = Vec::new();
    for r in roots {
        if is_scene(&r) {
            out.push(r);
            continue;
        }
        let mut subs: Vec<PathBuf> = std::fs::read_dir(&r)
            .with_context(|| format!("cannot read {}", r.display()))?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| is_scene(p))
            .collect();
        subs.sort();
        if subs.is_empty() {
            bail!("{}: no scene folders found", r.display());
        }
        out.extend(subs);
    }
    Ok(out)
}

/// Aggregated metrics of one variant over a set of scenes.
#[derive(Debug, Clone)]
pub struct Row {
    pub plans: usize,
    pub successes: usize,
    pub violations_among_success: usize,
    pub accel: f64,
    pub jerk: f64,
    pub energy: f64,
    pub goal_error: f64,
    pub path_length: f64,
    /// Smallest hazard clearance of any plan (∞ when no plan came within reach of one).
    pub min_hazard_clearance: f64,
    /// Σ P(violation) over the successful plans (`plan::risk`, the default perception
    /// model's 32 worlds).
    pub p_violation_among_success: f64,
}

impl Default for Row {
    fn default() -> Self {
        Self {
            plans: 0,
            successes: 0,
            violations_among_success: 0,
            accel: 0.0,
            jerk: 0.0,
            energy: 0.0,
            goal_error: 0.0,
            path_length: 0.0,
            min_hazard_clearance: f64::INFINITY,
            p_violation_among_success: 0.0,
        }
    }
}

impl Row {
    pub fn add(&mut self, m: &Metrics, risk: Option<&optiworld::plan::risk::Risk>) {
        self.plans += 1;
        if m.success() {
            self.successes += 1;
            if m.violation {
                self.violations_among_success += 1;
            }
            self.p_violation_among_success += risk.map_or(0.0, |r| r.p_violation as f64);
        }
        self.accel += m.acceleration as f64;
        self.jerk += m.jerk as f64;
        self.energy += m.energy as f64;
        self.goal_error += m.goal_error as f64;
        self.path_length += m.path_length as f64;
        self.min_hazard_clearance = self.min_hazard_clearance.min(m.min_hazard_clearance as f64);
    }

    /// The mean P(violation) of the successful plans.
    pub fn p_violation_at_succ(&self) -> f64 {
        if self.successes == 0 {
            f64::NAN
        } else {
            self.p_violation_among_success / self.successes as f64
        }
    }

    pub fn viol_at_succ(&self) -> f64 {
        if self.successes == 0 {
            f64::NAN
        } else {
            self.violations_among_success as f64 / self.successes as f64
        }
    }

    fn mean(&self, v: f64) -> f64 {
        v / self.plans.max(1) as f64
    }
}

impl Bench {
    pub fn run(&self) -> anyhow::Result<()> {
        if self.resolutions.is_empty()
            || self.resolutions.len() > 16
            || self.resolutions.iter().any(|r| !(8..=512).contains(r))
        {
            bail!(
                "--resolutions {:?}: 1 to 16 values, each within 8..=512",
                self.resolutions
            );
        }
        if !(1..=10_000).contains(&self.repeats) {
            bail!("--repeats {}: must be within 1..=10000", self.repeats);
        }
        let scenes = if self.robustness {
            Vec::new()
        } else {
            collect_scenes(&self.scenes)?
        };
        let inputs: Vec<_> = scenes
            .iter()
            .map(|d| optiworld::files::Input::Folder(d))
            .collect();
        optiworld::files::check_output_folder("--out", &self.out, &inputs)?;
        std::fs::create_dir_all(&self.out)
            .with_context(|| format!("cannot create {}", self.out.display()))?;
        if self.robustness {
            return self.run_robustness();
        }
        if let Some(n) = self.calibration {
            return self.run_calibration(n);
        }
        if self.turn {
            return self.run_turn(&scenes);
        }
        if self.drag {
            return self.run_drag(&scenes);
        }
        if self.image_sizes {
            return self.run_image_sizes(&scenes);
        }
        if self.segment {
            return self.run_segment();
        }
        if let Some(dir) = &self.segment_real {
            return self.run_segment_real(dir);
        }
        if self.roles {
            return self.run_roles();
        }
        if self.timing {
            return self.run_timing(&scenes);
        }
        let bar = indicatif::ProgressBar::new((scenes.len() * Variant::ALL.len()) as u64);
        let mut rows: Vec<Row> = vec![Row::default(); Variant::ALL.len()];
        let mut failures = Vec::new();
        for path in &scenes {
            let scene = load_scene(path)?;
            let mut planner = Planner::new();
            for (vi, v) in Variant::ALL.iter().enumerate() {
                let mut req = PlanRequest::new(scene.annotation.clone());
                req.variant = *v;
                req.risk = Some(optiworld::plan::risk::PerceptionModel::default());
                match planner.plan(&scene, &req) {
                    Ok(PlanOutcome::Planned(p)) => {
                        rows[vi].add(&p.metrics, p.risk.as_ref());
                        if self.rerun && *v == Variant::Full {
                            let dir = optiworld::files::create_folder_in(
                                &self.out,
                                std::path::Path::new("rerun"),
                            )?;
                            optiworld::export::rerun_log::write_recording(
                                &dir.join(format!(
                                    "{}.rrd",
                                    optiworld::paths::file_stem(&scene.name)
                                )),
                                &scene,
                                Some(&p),
                                None,
                            )?;
                        }
                    }
                    Ok(PlanOutcome::NoPlan(why)) => {
                        failures.push(format!("{} {v}: {why}", scene.name))
                    }
                    Err(e) => failures.push(format!("{} {v}: {e}", scene.name)),
                }
                bar.inc(1);
            }
        }
        bar.finish_and_clear();
        let (md, csv) = render_table(&rows);
        optiworld::files::write_file(self.out.join("table.md"), &md)?;
        optiworld::files::write_file(self.out.join("table.csv"), &csv)?;
        out!("{md}");
        for f in &failures {
            outln!("failed: {f}");
        }
        outln!(
            "wrote {}/table.md and table.csv ({} scenes)",
            self.out.display(),
            scenes.len()
        );
        Ok(())
    }
}

/// The ablation table in the paper's form, as Markdown and CSV.
pub fn render_table(rows: &[Row]) -> (String, String) {
    let mut md = String::from(
        "| Variant | Viol.@succ. ↓ | P(viol.)@succ. ↓ | Accel. ↓ (1e-4) | Jerk ↓ (1e-4) | Energy ↓ (1e-4) | Goal err. ↓ (m) | Path len. (m) | Min. hazard clearance ↑ (m) | Success |\n|---|---|---|---|---|---|---|---|---|---|\n",
    );
    let mut csv = String::from(
        "variant,viol_at_succ,p_violation_at_succ,accel,jerk,energy,goal_error,path_length,min_hazard_clearance,successes,plans\n",
    );
    for (v, r) in Variant::ALL.iter().zip(rows) {
        // ∞: no plan came within reach (10 cm) of a risky hazard.
        let (clear_md, clear_csv) = if r.min_hazard_clearance.is_finite() {
            (
                format!("{:.3}", r.min_hazard_clearance),
                r.min_hazard_clearance.to_string(),
            )
        } else {
            ("—".to_string(), String::new())
        };
        let _ = writeln!(
            md,
            "| {v} | {:.3} | {:.3} | {:.2} | {:.2} | {:.2} | {:.4} | {:.3} | {clear_md} | {}/{} |",
            r.viol_at_succ(),
            r.p_violation_at_succ(),
            r.mean(r.accel) * 1e4,
            r.mean(r.jerk) * 1e4,
            r.mean(r.energy) * 1e4,
            r.mean(r.goal_error),
            r.mean(r.path_length),
            r.successes,
            r.plans
        );
        let _ = writeln!(
            csv,
            "{v},{},{},{},{},{},{},{},{clear_csv},{},{}",
            r.viol_at_succ(),
            r.p_violation_at_succ(),
            r.mean(r.accel),
            r.mean(r.jerk),
            r.mean(r.energy),
            r.mean(r.goal_error),
            r.mean(r.path_length),
            r.successes,
            r.plans
        );
    }
    (md, csv)
}
