//! `bench --timing`: open, world build, re-plan and edit times per scene and resolution.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::Context as _;

use optiworld::math::quantile;
use optiworld::plan::planner::InWorld;
use optiworld::{PlanOutcome, PlanRequest, Planner, Scene};

use super::super::common::load_scene;
use super::Bench;

impl Bench {
    pub(super) fn run_timing(&self, scenes: &[PathBuf]) -> anyhow::Result<()> {
        let mut md = String::from(
            "| resolution | voxels | open ms (p50) | world build ms (p50) | re-plan ms p50 | re-plan ms p95 | seed ms p50 | refine ms p50 | point filters ms p50 | rebuild ms p50 | edit ms p50 | edit ms p95 | P(violation) ms p50 | P(violation) ms p95 |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n",
        );
        let mut per_scene = String::from(
            "\n| resolution | scene | image | voxels | A* expansions | open ms p50 | fields ms p50 | seed ms p50 | refine ms p50 | frames + metrics ms p50 | re-plan ms p50 | re-plan ms p95 | edit ms p50 | edit ms p95 |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n",
        );
        let mut phases = String::from(
            "\nWorld rebuild phases (the point-map filters reused), p50 over scenes and builds; obstacle and hazard sides run side by side.\n\n| resolution | roles ms | voxelize ms | obstacle side ms | hazard side ms | rebuild ms |\n|---|---|---|---|---|---|\n",
        );
        let mut work = String::from(
            "\nWork counted per scene (the same on any machine: what `tests/work_counters.rs` holds to its baseline), the last re-plan and the last edit.\n\n| resolution | scene | step | worlds built | world pixels | voxels marked | transform cells | points bucketed | safety cells | field cells | A* expansions | refinement steps | energy evaluations |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|\n",
        );
        let bar = indicatif::ProgressBar::new((scenes.len() * self.resolutions.len()) as u64);
        // Per scene and resolution, for scripts (assets/bench/compare_peer.py).
        let mut rows_json = Vec::new();
        for &res in &self.resolutions {
            let mut all = SceneTiming::default();
            let mut voxels = 0usize;
            for path in scenes {
                let t = self.time_scene(path, res)?;
                voxels = voxels.max(t.voxels);
                writeln!(
                    per_scene,
                    "| {res}³ | {} | {}×{} | {} | {} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} |",
                    t.scene,
                    t.size.0,
                    t.size.1,
                    t.voxels,
                    t.expansions,
                    p50(&t.opens),
                    p50(&t.fields),
                    p50(&t.seeds),
                    p50(&t.refines),
                    p50(&t.frames),
                    p50(&t.replans),
                    quantile(&t.replans, 0.95),
                    p50(&t.edits),
                    quantile(&t.edits, 0.95),
                )?;
                for (step, w) in [("re-plan", &t.replan_work), ("edit", &t.edit_work)] {
                    write!(work, "| {res}³ | {} | {step} |", t.scene)?;
                    for (_, v) in w.named().iter().take(10) {
                        write!(work, " {v} |")?;
                    }
                    writeln!(work)?;
                }
                rows_json.push(serde_json::json!({
                    "scene": t.scene,
                    "folder": path,
                    "resolution": res,
                    "width": t.size.0,
                    "height": t.size.1,
                    "open_ms_p50": p50(&t.opens),
                    "voxels": t.voxels,
                    "expansions": t.expansions,
                    "world_build_ms_p50": p50(&t.builds),
                    "point_filters_ms_p50": p50(&t.filters),
                    "rebuild_ms_p50": p50(&t.rebuilds),
                    "replan_ms_p50": p50(&t.replans),
                    "replan_ms_p95": quantile(&t.replans, 0.95),
                    "seed_ms_p50": p50(&t.seeds),
                    "refine_ms_p50": p50(&t.refines),
                    "edit_ms_p50": p50(&t.edits),
                    "edit_ms_p95": quantile(&t.edits, 0.95),
                    "risk_ms_p50": p50(&t.risks),
                    "risk_ms_p95": quantile(&t.risks, 0.95),
                    "replan_work": t.replan_work,
                    "edit_work": t.edit_work,
                }));
                all.append(t);
                bar.inc(1);
            }
            writeln!(
                md,
                "| {res}³ | {voxels} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} |",
                p50(&all.opens),
                p50(&all.builds),
                p50(&all.replans),
                quantile(&all.replans, 0.95),
                p50(&all.seeds),
                p50(&all.refines),
                p50(&all.filters),
                p50(&all.rebuilds),
                p50(&all.edits),
                quantile(&all.edits, 0.95),
                p50(&all.risks),
                quantile(&all.risks, 0.95)
            )?;
            let phase = |f: fn(&optiworld::world::WorldTiming) -> f64| {
                p50(&all.phases.iter().map(f).collect::<Vec<_>>())
            };
            writeln!(
                phases,
                "| {res}³ | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} |",
                phase(|t| t.roles_ms),
                phase(|t| t.voxelize_ms),
                phase(|t| t.obstacle_ms),
                phase(|t| t.hazard_ms),
                phase(|t| t.total_ms),
            )?;
        }
        bar.finish_and_clear();
        md.push_str(&per_scene);
        md.push_str(&phases);
        md.push_str(&work);
        if let Some(mb) = peak_rss_mb() {
            writeln!(md, "\nPeak resident memory of this run: {mb:.0} MB.")?;
        }
        optiworld::files::write_file(self.out.join("timing.md"), &md)?;
        optiworld::files::write_file(
            self.out.join("timing.json"),
            serde_json::to_string_pretty(&rows_json)?,
        )?;
        out!("{md}");
        Ok(())
    }

    /// One scene at one resolution: `repeats` (3 to 10) world builds, each fresh and then
    /// rebuilt reusing the point-map filters, `repeats` re-plans after a λ change and
    /// `repeats` edits (world rebuild + plan after a goal click or a hazard stroke).
    fn time_scene(&self, path: &Path, res: u32) -> anyhow::Result<SceneTiming> {
        let ms = |t: Instant| t.elapsed().as_secs_f64() * 1e3;
        // Opening, as the editor opens a scene: decode, point-map filters, first world,
        // first plan (a fresh planner each time).
        let mut opens = Vec::new();
        let mut loaded = None;
        for _ in 0..3 {
            // One scene in memory at a time.
            drop(loaded.take());
            let start = Instant::now();
            let scene: Scene = load_scene(path)?;
            let mut ann = scene.annotation.clone();
            ann.weights.resolution = res;
            let _ = Planner::new().plan(&scene, &PlanRequest::new(ann))?;
            opens.push(ms(start));
            loaded = Some(scene);
        }
        let scene = loaded.context("no scene")?;
        let mut ann = scene.annotation.clone();
        ann.weights.resolution = res;
        let mut t = SceneTiming {
            scene: scene.name.clone(),
            size: (scene.width, scene.height),
            opens,
            ..Default::default()
        };
        let req = PlanRequest::new(ann.clone());
        for _ in 0..self.repeats.clamp(3, 10) {
            // A world from nothing, as the planner builds it (large images in blocks).
            let start = Instant::now();
            let mut fresh = Planner::new();
            let (w, _) = fresh.world_for(&scene, &req)?;
            t.builds.push(ms(start));
            t.voxels = t.voxels.max(w.grid.len());
            // The object-independent filtering (once per scene and setting; of the blocks
            // where the world is built from blocks) and a rebuild that reuses it (a goal
            // click or a hazard stroke).
            let working = (w.blocks.block > 1)
                .then(|| optiworld::world::WorkingScene::of(&scene, w.blocks.block));
            let filtered = working.as_ref().map_or(&scene, |w| &w.scene);
            let start = Instant::now();
            let _ = optiworld::scene::point_filter::filter_scene_geometry(
                &filtered.points,
                &filtered.valid,
                filtered.width,
                filtered.height,
                &ann.filters,
            );
            t.filters.push(ms(start));
            let (w, rebuild_ms) = fresh.rebuild_world(&scene, &req)?;
            t.rebuilds.push(rebuild_ms);
            t.phases.push(w.timing);
        }
        let mut planner = Planner::new();
        let mut req = PlanRequest::new(ann.clone());
        let _ = planner.plan(&scene, &req)?;
        for i in 0..self.repeats {
            // A λ change, as a slider drag makes it.
            req.annotation.weights.lambda_safe =
                ann.weights.lambda_safe * (0.5 + (i % 10) as f32 * 0.1);
            if let PlanOutcome::Planned(p) = planner.plan(&scene, &req)? {
                t.replans.push(p.timing_ms.total_ms);
                t.seeds.push(p.timing_ms.seed_ms);
                t.refines.push(p.timing_ms.refine_ms);
                t.expansions = t.expansions.max(p.expansions);
                t.fields.push(p.timing_ms.fields_ms);
                t.frames.push(p.timing_ms.resample_ms);
                t.replan_work = planner.work();
            }
        }
        // The violation probability of the last plan as the editor estimates it after a
        // re-plan, off its UI thread: the frame's noise and the body's hull taken afresh,
        // the default perception model's 32 worlds.
        if let InWorld::Planned(planned) = planner.plan_in_world(&scene, &req)? {
            let model = optiworld::plan::risk::PerceptionModel::default();
            for _ in 0..self.repeats.clamp(3, 10) {
                let start = Instant::now();
                let _ = optiworld::plan::risk_of_plan::of_plan(
                    &scene,
                    &planned.world,
                    &planned.plan,
                    &model,
                );
                t.risks.push(ms(start));
            }
        }
        // Edit-to-path latency: what a person waits for after a goal click (some clicks
        // enlarge the grid) or a hazard stroke: world rebuild + plan.
        req.annotation.weights.lambda_safe = ann.weights.lambda_safe;
        for i in 0..self.repeats {
            req.annotation = edit_of(&scene, &ann, i);
            let start = Instant::now();
            let _ = planner.plan(&scene, &req)?;
            t.edits.push(ms(start));
            t.edit_work = planner.work();
        }
        t.voxels = planner.world().map_or(t.voxels, |w| w.grid.len());
        Ok(t)
    }
}

/// What [`Bench::time_scene`] measured, milliseconds per sample.
#[derive(Default)]
struct SceneTiming {
    scene: String,
    size: (usize, usize),
    opens: Vec<f64>,
    voxels: usize,
    expansions: usize,
    builds: Vec<f64>,
    filters: Vec<f64>,
    rebuilds: Vec<f64>,
    phases: Vec<optiworld::world::WorldTiming>,
    replans: Vec<f64>,
    seeds: Vec<f64>,
    refines: Vec<f64>,
    fields: Vec<f64>,
    frames: Vec<f64>,
    edits: Vec<f64>,
    /// The violation-probability estimate after a plan.
    risks: Vec<f64>,
    /// What the last re-plan and the last edit did, counted.
    replan_work: optiworld::plan::WorkCounters,
    edit_work: optiworld::plan::WorkCounters,
}

impl SceneTiming {
    /// Pools another scene's samples into these.
    fn append(&mut self, mut other: SceneTiming) {
        self.opens.append(&mut other.opens);
        self.builds.append(&mut other.builds);
        self.filters.append(&mut other.filters);
        self.rebuilds.append(&mut other.rebuilds);
        self.phases.append(&mut other.phases);
        self.replans.append(&mut other.replans);
        self.seeds.append(&mut other.seeds);
        self.refines.append(&mut other.refines);
        self.fields.append(&mut other.fields);
        self.frames.append(&mut other.frames);
        self.edits.append(&mut other.edits);
        self.risks.append(&mut other.risks);
    }
}

/// This process's peak resident memory, megabytes (Linux: `VmHWM` in
/// `/proc/self/status`; elsewhere none).
fn peak_rss_mb() -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb / 1024.0)
}

/// The median of `v` (NaN when empty).
pub(super) fn p50(v: &[f64]) -> f64 {
    quantile(v, 0.5)
}

/// The `i`-th edit of the latency benchmark, alternating as a person works: even `i` a
/// goal click on another surface pixel (up to ±60 px from the annotated goal, so some
/// clicks enlarge the grid), odd `i` a hazard stroke (a 12-px disc) on a pixel between
/// the object and the goal. Deterministic.
fn edit_of(scene: &Scene, base: &optiworld::Annotation, i: usize) -> optiworld::Annotation {
    let mut a = base.clone();
    let (w, h) = (scene.width as i64, scene.height as i64);
    let goal_px = a
        .goals
        .first()
        .and_then(|g| {
            g.pixel.map(|p| (p[0] as i64, p[1] as i64)).or_else(|| {
                let p = g.point?;
                let (u, v) = scene.intrinsics.project(&optiworld::math::vec3(p))?;
                Some((u as i64, v as i64))
            })
        })
        .unwrap_or((w / 2, h / 2));
    let object_px = a
        .object
        .and_then(|id| {
            let (mut su, mut sv, mut n) = (0i64, 0i64, 0i64);
            for (k, &l) in scene.label_map.iter().enumerate() {
                if l == id && scene.valid[k] {
                    su += k as i64 % w;
                    sv += k as i64 / w;
                    n += 1;
                }
            }
            (n > 0).then(|| (su / n, sv / n))
        })
        .unwrap_or(goal_px);
    // A fixed low-discrepancy walk (golden-ratio steps), the same on every run.
    let f = |k: usize, m: f64| ((k as f64 * m).fract() * 2.0 - 1.0) * 60.0;
    let pick = |u: i64, v: i64| -> Option<u32> {
        let (u, v) = (u.clamp(0, w - 1), v.clamp(0, h - 1));
        let k = (v * w + u) as usize;
        (scene.valid[k] && Some(scene.label_map[k]) != a.object).then_some(k as u32)
    };
    if i.is_multiple_of(2) {
        for k in i..i + 50 {
            let (u, v) = (
                goal_px.0 + f(k, 0.618_034) as i64,
                goal_px.1 + f(k, 0.754_878) as i64 / 2,
            );
            if let Some(p) = pick(u, v) {
                a.goals = vec![optiworld::scene::Goal {
                    pixel: Some([p % w as u32, p / w as u32]),
                    point: None,
                }];
                break;
            }
        }
    } else {
        let t = 0.3 + 0.4 * ((i as f64 * 0.618_034).fract());
        let cu = object_px.0 + ((goal_px.0 - object_px.0) as f64 * t) as i64;
        let cv = object_px.1 + ((goal_px.1 - object_px.1) as f64 * t) as i64 - 10;
        let pixels: Vec<u32> = (-12i64..=12)
            .flat_map(|dv| (-12i64..=12).map(move |du| (du, dv)))
            .filter(|(du, dv)| du * du + dv * dv <= 144)
            .filter_map(|(du, dv)| pick(cu + du, cv + dv))
            .collect();
        a.hazard_strokes.push(optiworld::scene::HazardStroke {
            role: optiworld::scene::Role::SafetyHazard,
            risk: 0.9,
            erase: false,
            pixels,
        });
    }
    a
}
