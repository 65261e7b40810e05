//! `optiworld evaluate` and `optiworld evaluate-bench`: score generated videos from their
//! SpatialTrackerV2 tracks, one video or a manifest of them in the paper's table layout.

use std::path::{Path, PathBuf};

use anyhow::Context as _;
use clap::Parser;

use optiworld::plan::Plan;
use optiworld::tracks::Tracks;
use optiworld::tracks::evaluate::{MethodRow, VideoMetrics, evaluate_video, render_table};

use super::common::load_scene;

/// Score a generated video as the paper does: read the SpatialTrackerV2 result of the
/// video, align its tracks to the scene (shared camera; metric scale estimated from the
/// frame-0 depths), build the object's representative track and compute goal error,
/// violation, acceleration, jerk, path length, energy (and track deviation against
/// --source), hazard clearance and deviation from --plan. Writes metrics.json and
/// report.md into --out.
#[derive(Parser, Debug)]
pub struct Evaluate {
    /// The scene the video was generated from (its first frame is frame 0).
    scene: PathBuf,
    /// SpatialTrackerV2 result of the generated video (.npz).
    #[arg(long)]
    tracks: PathBuf,
    /// Object mask on frame 0 at the tracks' resolution (PNG, non-zero = object);
    /// default: the scene's object label.
    #[arg(long)]
    mask: Option<PathBuf>,
    /// The plan the video was made from (plan.json): goal, weights, and the deviation.
    #[arg(long)]
    plan: Option<PathBuf>,
    /// Tracks of the source video (V2V): adds the track deviation.
    #[arg(long)]
    source: Option<PathBuf>,
    #[arg(long)]
    out: PathBuf,
    /// The generated video (H.264 MP4, as DaS writes it): adds VBench's temporal
    /// flickering score.
    #[arg(long)]
    video: Option<PathBuf>,
    /// Also write a Rerun recording of the aligned track beside the plan (out/evaluate.rrd).
    #[arg(long)]
    rerun: bool,
}

/// Inputs of one evaluation, as a manifest row names them.
struct Case<'a> {
    scene: &'a Path,
    tracks: &'a Path,
    mask: Option<&'a Path>,
    plan: Option<&'a Path>,
    source: Option<&'a Path>,
}

/// Runs one evaluation: the metrics, the aligned track, and the scene and plan used.
fn run_case(
    case: &Case,
) -> anyhow::Result<(
    optiworld::tracks::evaluate::VideoEvaluation,
    optiworld::Scene,
    Option<Plan>,
)> {
    let scene = load_scene(case.scene)?;
    let tracks = Tracks::load(case.tracks)?;
    let mask = match case.mask {
        Some(p) => {
            let (w, h, m) = optiworld::scene::masks::read_binary_png(p)?;
            if (w, h) != (tracks.width, tracks.height) {
                anyhow::bail!(
                    "{}: mask is {w}×{h}, the tracks are {}×{}",
                    p.display(),
                    tracks.width,
                    tracks.height
                );
            }
            Some(m)
        }
        None => None,
    };
    let plan = case.plan.map(Plan::load).transpose()?;
    let source = case.source.map(Tracks::load).transpose()?;
    let eval = evaluate_video(
        &scene,
        &scene.annotation,
        &tracks,
        mask.as_deref(),
        plan.as_ref(),
        source.as_ref(),
    )
    .with_context(|| format!("cannot evaluate {}", case.tracks.display()))?;
    Ok((eval, scene, plan))
}

impl Evaluate {
    pub fn run(&self) -> anyhow::Result<()> {
        let case = Case {
            scene: &self.scene,
            tracks: &self.tracks,
            mask: self.mask.as_deref(),
            plan: self.plan.as_deref(),
            source: self.source.as_deref(),
        };
        let mut inputs = vec![
            optiworld::files::Input::Folder(&self.scene),
            optiworld::files::Input::File(&self.tracks),
        ];
        for f in [&self.mask, &self.plan, &self.source, &self.video]
            .into_iter()
            .flatten()
        {
            inputs.push(optiworld::files::Input::File(f));
        }
        optiworld::files::check_output_folder("--out", &self.out, &inputs)?;
        let (mut eval, scene, plan) = run_case(&case)?;
        if let Some(v) = &self.video {
            let decoded = optiworld::export::video::read_mp4(v)?;
            eval.metrics.temporal_flickering =
                optiworld::tracks::evaluate::temporal_flickering(&decoded.frames).map(|(s, _)| s);
        }
        std::fs::create_dir_all(&self.out)
            .with_context(|| format!("cannot create {}", self.out.display()))?;
        let m = &eval.metrics;
        optiworld::files::write_atomic(
            &self.out.join("metrics.json"),
            serde_json::to_string_pretty(m)?.as_bytes(),
        )?;
        let report = report_md(&self.tracks, m);
        optiworld::files::write_atomic(&self.out.join("report.md"), report.as_bytes())?;
        if self.rerun {
            // The aligned track is logged as the plan's frames of a copy of the plan (or
            // of an empty one), beside the scene.
            let mut shown = plan.clone();
            if let Some(p) = &mut shown {
                p.frames = eval.track.iter().map(|v| [v.x, v.y, v.z]).collect();
            }
            optiworld::export::rerun_log::write_recording(
                &self.out.join("evaluate.rrd"),
                &scene,
                shown.as_ref().or(plan.as_ref()),
                None,
            )?;
        }
        out!("{report}");
        outln!("wrote {}/metrics.json and report.md", self.out.display());
        Ok(())
    }
}

fn report_md(tracks: &Path, m: &VideoMetrics) -> String {
    let opt = |v: Option<f32>| v.map_or("—".to_string(), |x| format!("{x:.4}"));
    format!(
        "# Evaluation of {}\n\n\
         | metric | value |\n|---|---|\n\
         | frames | {} |\n| foreground tracks | {} |\n\
         | scale (scene m per tracker unit) | {:.4} (spread {:.1} %, {} px) |\n\
         | goal error (m) | {:.4} |\n| success | {} |\n| violation | {} ({} unsafe frames) |\n\
         | acceleration (m/frame²) | {:.3e} |\n| jerk (m/frame³) | {:.3e} |\n\
         | final orientation error (°) | {:.2} |\n| angular acceleration (rad/frame²) | {:.3e} |\n\
         | path length (m) | {:.4} |\n| energy (m²) | {:.3e} |\n\
         | min hazard clearance (m) | {} |\n| max penetration (m) | {:.4} |\n\
         | track deviation vs source (m) | {} |\n\
         | plan deviation mean / max (m) | {} / {} |\n\
         | temporal flickering (VBench, 1 = none) | {} |\n",
        tracks.display(),
        m.frames,
        m.foreground_tracks,
        m.scale,
        m.scale_spread * 100.0,
        m.scale_samples,
        m.goal_error_m,
        m.success,
        m.violation,
        m.unsafe_frames,
        m.acceleration_m,
        m.jerk_m,
        m.final_orientation_error_deg,
        m.angular_acceleration,
        m.path_length_m,
        m.energy_m2,
        if m.min_hazard_clearance_m.is_finite() {
            format!("{:.4}", m.min_hazard_clearance_m)
        } else {
            "— (none within reach)".into()
        },
        m.max_penetration_m,
        opt(m.track_deviation_m),
        opt(m.plan_deviation_mean_m),
        opt(m.plan_deviation_max_m),
        opt(m.temporal_flickering),
    )
}

/// Score many generated videos and tabulate them by method, in the layout of the
/// paper's Table 1 (mean ± std; Viol.@succ. among successful cases). MANIFEST is JSONL,
/// one row per video: {"scene": DIR, "tracks": NPZ, "method": NAME, "mask"?: PNG,
/// "plan"?: JSON, "source"?: NPZ}; relative paths are relative to the manifest.
/// Writes table.md, table.csv and cases.jsonl (each row's metrics) into --out.
#[derive(Parser, Debug)]
pub struct EvaluateBench {
    manifest: PathBuf,
    #[arg(long)]
    out: PathBuf,
}

#[derive(serde::Deserialize)]
struct Row {
    scene: PathBuf,
    tracks: PathBuf,
    method: String,
    #[serde(default)]
    mask: Option<PathBuf>,
    #[serde(default)]
    plan: Option<PathBuf>,
    #[serde(default)]
    source: Option<PathBuf>,
}

impl EvaluateBench {
    pub fn run(&self) -> anyhow::Result<()> {
        optiworld::files::check_output_folder(
            "--out",
            &self.out,
            &[optiworld::files::Input::File(&self.manifest)],
        )?;
        let text = optiworld::files::read_text(&self.manifest)
            .with_context(|| format!("cannot read {}", self.manifest.display()))?;
        let base = self.manifest.parent().unwrap_or(Path::new("."));
        let at = |p: &Path| {
            if p.is_absolute() {
                p.to_path_buf()
            } else {
                base.join(p)
            }
        };
        let mut methods: Vec<String> = Vec::new();
        let mut results: Vec<(String, VideoMetrics)> = Vec::new();
        let mut lines = String::new();
        for (i, line) in text
            .lines()
            .enumerate()
            .filter(|(_, l)| !l.trim().is_empty())
        {
            let row: Row = serde_json::from_str(line).with_context(|| {
                format!(
                    "{} line {}: not a manifest row",
                    self.manifest.display(),
                    i + 1
                )
            })?;
            let (scene, tracks) = (at(&row.scene), at(&row.tracks));
            let (mask, plan, source) = (
                row.mask.as_deref().map(at),
                row.plan.as_deref().map(at),
                row.source.as_deref().map(at),
            );
            optiworld::files::check_output_folder(
                "--out",
                &self.out,
                &[optiworld::files::Input::Folder(&scene)],
            )
            .with_context(|| format!("{} line {}", self.manifest.display(), i + 1))?;
            let case = Case {
                scene: &scene,
                tracks: &tracks,
                mask: mask.as_deref(),
                plan: plan.as_deref(),
                source: source.as_deref(),
            };
            let (eval, _, _) = run_case(&case)
                .with_context(|| format!("{} line {}", self.manifest.display(), i + 1))?;
            if !methods.contains(&row.method) {
                methods.push(row.method.clone());
            }
            lines.push_str(&serde_json::to_string(&serde_json::json!({
                "method": row.method, "tracks": tracks, "metrics": eval.metrics,
            }))?);
            lines.push('\n');
            results.push((row.method, eval.metrics));
        }
        let rows: Vec<MethodRow> = methods
            .iter()
            .map(|m| {
                let of: Vec<&VideoMetrics> = results
                    .iter()
                    .filter(|(k, _)| k == m)
                    .map(|(_, v)| v)
                    .collect();
                MethodRow::of(m, &of)
            })
            .collect();
        let (md, csv) = render_table(&rows);
        std::fs::create_dir_all(&self.out)
            .with_context(|| format!("cannot create {}", self.out.display()))?;
        let w = |name: &str, s: &str| {
            optiworld::files::write_atomic(&self.out.join(name), s.as_bytes())
        };
        w("table.md", &md)?;
        w("table.csv", &csv)?;
        w("cases.jsonl", &lines)?;
        out!("{md}");
        Ok(())
    }
}
