//! Is the violation probability calibrated? On generated scenes the true geometry is
//! known, so a plan's predicted P(violation) can be held against what happens to it in
//! the true world.
//!
//! Each case: a benchmark scene ([`super::catalog::bench_scene`]) is rendered (the
//! truth); a *perceived* copy is made by perturbing the render as the perception model
//! says perception errs ([`perceive`]: one depth scale for the whole map, per-pixel depth
//! noise along the rays, the object's mask grown or shrunk by whole pixels); the plan is
//! made on the perceived copy and its P(violation) estimated there (`plan::risk`), as a
//! person's plan would be. The plan's motion (its displacement) is then applied to the
//! true object and judged in the truth: the metrics' unsafe set on the clean map with
//! every filter off ([`super::robustness::Judge`]), and the true solids' insides
//! ([`super::robustness::TrueSolids`]: the hidden back of a box counts).
//!
//! The perturbation here is written against the rendered map, apart from the estimator,
//! which perturbs the planning world's points: two implementations of one model.

use std::path::Path;

use serde::Serialize;

use super::catalog::{SplitMix64, bench_scene};
use super::realism::gaussian;
use super::robustness::{Judge, MAX_SINK_M, TrueSolids};
use super::{raycast, write_rendered};
use crate::plan::risk::PerceptionModel;
use crate::{PlanOutcome, PlanRequest, Planner, Scene, Variant};

/// One judged plan: what was predicted and what happened in the truth.
#[derive(Clone, Debug, Serialize)]
pub struct CalibrationCase {
    pub scene: String,
    pub variant: Variant,
    /// The perception error's scale (1: the model's default σs).
    pub level: f32,
    /// The plan reached its goal on the perceived scene.
    pub success: bool,
    /// P(violation) as estimated on the perceived scene.
    pub predicted: f32,
    /// The plan violated in the true world: the unsafe set of the metrics there, or a
    /// true solid entered deeper than the contact tolerance.
    pub violated: bool,
    /// What the truth found: unsafe frames, deepest penetration, smallest hazard
    /// clearance (metres; ∞ as `null`), deepest sink into a true solid.
    pub truth_unsafe_frames: usize,
    pub truth_penetration_m: f32,
    #[serde(with = "crate::plan::metrics::infinite_as_null")]
    pub truth_clearance_m: f32,
    pub truth_sink_m: f32,
}

/// One row of the reliability table: the cases whose prediction falls in `[lo, hi)`.
#[derive(Clone, Debug, Serialize)]
pub struct ReliabilityRow {
    pub lo: f32,
    pub hi: f32,
    pub cases: usize,
    pub mean_predicted: f32,
    pub violation_rate: f32,
}

/// The perceived copy of a render: `points` scaled by `k` about the camera, moved along
/// their rays by per-pixel noise, the `object`'s mask grown (or shrunk) by `grow_px`.
pub fn perceive(
    r: &mut raycast::Rendered,
    width: usize,
    object: u16,
    model: &PerceptionModel,
    seed: u64,
) {
    let mut rng = SplitMix64::new(seed ^ 0xCA11_B8A7);
    let k = (model.depth_scale * gaussian(&mut rng)).exp();
    let grow_px = (model.mask_px * gaussian(&mut rng)).round() as i32;
    for p in r.points.iter_mut() {
        if !p[2].is_finite() {
            continue;
        }
        // σ = depth_noise × the depth, along the ray.
        let noisy = 1.0 + model.depth_noise * gaussian(&mut rng);
        *p = p.map(|c| c * k * noisy);
    }
    let height = r.labels.len() / width.max(1);
    for _ in 0..grow_px.unsigned_abs() {
        let before = r.labels.clone();
        let is_object = |x: usize, y: usize| before[y * width + x] == object;
        for y in 0..height {
            for x in 0..width {
                let i = y * width + x;
                let near = [(-1i32, 0i32), (1, 0), (0, -1), (0, 1)]
                    .iter()
                    .any(|&(dx, dy)| {
                        let (nx, ny) = (x as i32 + dx, y as i32 + dy);
                        nx >= 0
                            && ny >= 0
                            && (nx as usize) < width
                            && (ny as usize) < height
                            && is_object(nx as usize, ny as usize) != is_object(x, y)
                    });
                if !near {
                    continue;
                }
                if grow_px > 0 && !is_object(x, y) && r.points[i][2].is_finite() {
                    r.labels[i] = object;
                } else if grow_px < 0 && is_object(x, y) {
                    r.labels[i] = 0;
                }
            }
        }
    }
}

/// The model with every σ scaled by `level`.
pub fn at_level(model: &PerceptionModel, level: f32) -> PerceptionModel {
    PerceptionModel {
        depth_scale: model.depth_scale * level,
        depth_noise: model.depth_noise * level,
        mask_px: model.mask_px * level,
        thickness: model.thickness * level,
        ..*model
    }
}

/// What a calibration study plans: `scenes` benchmark scenes of seed `seed` at `size`,
/// each perceived `draws` times with errors drawn from `model` at every one of `levels`
/// (its σs times the level), planned by each of `variants`.
#[derive(Clone, Debug)]
pub struct Study {
    pub seed: u64,
    pub scenes: usize,
    pub size: (u32, u32),
    pub variants: Vec<Variant>,
    pub model: PerceptionModel,
    pub levels: Vec<f32>,
    pub draws: usize,
}

/// Runs `study`, writing the scene folders under `work`.
pub fn run(study: &Study, work: &Path) -> Result<Vec<CalibrationCase>, String> {
    let Study {
        seed,
        scenes,
        size,
        ref variants,
        ref levels,
        draws,
        ..
    } = *study;
    let mut out = Vec::new();
    for i in 0..scenes {
        let scene = bench_scene(seed, i, size);
        let rendered = raycast::render(&scene.primitives, &scene.camera);
        let clean_dir = work.join(&scene.name).join("clean");
        write_rendered(&scene, &rendered, &clean_dir).map_err(|e| e.to_string())?;
        let clean = Scene::load(&clean_dir).map_err(|e| e.to_string())?;
        let solids = TrueSolids::of(&scene);
        // The judge needs the clean plan's start and goal: the truth's own frame.
        let Ok(PlanOutcome::Planned(clean_plan)) =
            Planner::new().plan(&clean, &PlanRequest::new(clean.annotation.clone()))
        else {
            continue;
        };
        let judge = Judge::new(&clean, &clean_plan).map_err(|e| e.to_string())?;
        for &level in levels {
            let model = at_level(&study.model, level);
            for d in 0..draws {
                let mut r = rendered.clone();
                let draw_seed = seed ^ ((i * 7919 + d) as u64).wrapping_mul(0x9E37_79B9);
                perceive(&mut r, size.0 as usize, scene.object, &model, draw_seed);
                let dir = work.join(&scene.name).join(format!("l{level}-d{d}"));
                write_rendered(&scene, &r, &dir).map_err(|e| e.to_string())?;
                let seen = Scene::load(&dir).map_err(|e| e.to_string())?;
                for &variant in variants {
                    let req = PlanRequest {
                        variant,
                        risk: Some(model),
                        ..PlanRequest::new(seen.annotation.clone())
                    };
                    let Ok(PlanOutcome::Planned(plan)) = Planner::new().plan(&seen, &req) else {
                        continue;
                    };
                    let truth = judge.metrics(&plan);
                    let sink = solids.sink_m(&plan);
                    let violated = truth.violation || sink > MAX_SINK_M;
                    out.push(CalibrationCase {
                        scene: scene.name.clone(),
                        variant,
                        level,
                        success: plan.metrics.success(),
                        predicted: plan.risk.as_ref().map_or(0.0, |r| r.p_violation),
                        violated,
                        truth_unsafe_frames: truth.unsafe_frames,
                        truth_penetration_m: truth.max_penetration,
                        truth_clearance_m: truth.min_hazard_clearance,
                        truth_sink_m: sink,
                    });
                }
            }
        }
    }
    Ok(out)
}

/// The reliability table of `cases`: ten bins of the prediction, [0, 0.1) … [0.9, 1].
pub fn reliability(cases: &[CalibrationCase]) -> Vec<ReliabilityRow> {
    (0..10)
        .map(|b| {
            let (lo, hi) = (b as f32 / 10.0, (b + 1) as f32 / 10.0);
            let inside: Vec<&CalibrationCase> = cases
                .iter()
                .filter(|c| {
                    c.predicted >= lo && (c.predicted < hi || (b == 9 && c.predicted <= 1.0))
                })
                .collect();
            let n = inside.len();
            let mean = |f: &dyn Fn(&CalibrationCase) -> f32| {
                if n == 0 {
                    f32::NAN
                } else {
                    inside.iter().map(|c| f(c)).sum::<f32>() / n as f32
                }
            };
            ReliabilityRow {
                lo,
                hi,
                cases: n,
                mean_predicted: mean(&|c| c.predicted),
                violation_rate: mean(&|c| c.violated as u8 as f32),
            }
        })
        .collect()
}

/// The reliability table as Markdown.
pub fn render_markdown(rows: &[ReliabilityRow]) -> String {
    let mut md = String::from(
        "| predicted P(violation) | cases | mean predicted | violation rate in the truth | difference (pp) |\n|---|---|---|---|---|\n",
    );
    for r in rows {
        if r.cases == 0 {
            md += &format!("| {:.1}–{:.1} | 0 | – | – | – |\n", r.lo, r.hi);
            continue;
        }
        md += &format!(
            "| {:.1}–{:.1} | {} | {:.3} | {:.3} | {:+.1} |\n",
            r.lo,
            r.hi,
            r.cases,
            r.mean_predicted,
            r.violation_rate,
            (r.violation_rate - r.mean_predicted) * 100.0
        );
    }
    md
}
