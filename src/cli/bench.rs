//! `optiworld bench`.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context as _, bail};
use clap::Parser;

use optiworld::math::quantile;
use optiworld::plan::{Metrics, Variant};
use optiworld::{PlanOutcome, PlanRequest, Planner, Scene};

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
    /// Image size in segmentation mode.
    #[arg(long, default_value = "1280x720", value_name = "WxH")]
    size: String,
    /// Roles mode: the rule roles of 1000 label names (from the vocabulary and the
    /// WordNet table) under four moved objects and instructions, `--repeats` times; p50
    /// and p95 per 1000 labels → OUT/roles.md.
    #[arg(long)]
    roles: bool,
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
        }
    }
}

impl Row {
    pub fn add(&mut self, m: &Metrics) {
        self.plans += 1;
        if m.success() {
            self.successes += 1;
            if m.violation {
                self.violations_among_success += 1;
            }
        }
        self.accel += m.acceleration as f64;
        self.jerk += m.jerk as f64;
        self.energy += m.energy as f64;
        self.goal_error += m.goal_error as f64;
        self.path_length += m.path_length as f64;
        self.min_hazard_clearance = self.min_hazard_clearance.min(m.min_hazard_clearance as f64);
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
        if self.segment {
            return self.run_segment();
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
                match planner.plan(&scene, &req) {
                    Ok(PlanOutcome::Planned(p)) => {
                        rows[vi].add(&p.metrics);
                        if self.rerun && *v == Variant::Full {
                            let dir = self.out.join("rerun");
                            std::fs::create_dir_all(&dir)?;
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
        std::fs::write(self.out.join("table.md"), &md)?;
        std::fs::write(self.out.join("table.csv"), &csv)?;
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

    fn run_segment(&self) -> anyhow::Result<()> {
        use optiworld::editing::segment::{GrowOptions, SegmentIndex, grow, iou};
        use optiworld::synth::catalog;
        let (w, h) = self
            .size
            .split_once('x')
            .and_then(|(w, h)| Some((w.parse::<u32>().ok()?, h.parse::<u32>().ok()?)))
            .filter(|&(w, h)| (64..=8192).contains(&w) && (64..=8192).contains(&h))
            .with_context(|| format!("--size {:?}: expected WxH, each 64..=8192", self.size))?;
        let work = self.out.join("segment-scenes");
        let mut clicks: Vec<f64> = Vec::new();
        let mut rows = String::from(
            "| scene | plane detection ms | object | pixels | click ms (p50 of repeats) | IoU |\n|---|---|---|---|---|---|\n",
        );
        for name in catalog::BUNDLED {
            let Some(s) = catalog::bundled(name, (w, h)) else {
                continue;
            };
            let dir = work.join(name);
            optiworld::synth::write_scene(&s, &dir)?;
            let truth = load_scene(&dir)?;
            let mut raw = truth.clone();
            raw.label_map.iter_mut().for_each(|v| *v = 0);
            raw.labels.clear();
            let t = std::time::Instant::now();
            let index = SegmentIndex::new(&raw);
            let index_ms = t.elapsed().as_secs_f64() * 1e3;
            for l in &truth.labels {
                let mask: Vec<u32> = truth
                    .valid_indices()
                    .filter(|&i| truth.label_map[i] == l.id)
                    .map(|i| i as u32)
                    .collect();
                if mask.len() < 80 || index.plane_at(mask[mask.len() / 2] as usize).is_some() {
                    continue;
                }
                let seed = mask[mask.len() / 2] as usize;
                let mut times = Vec::new();
                let mut got = Vec::new();
                for _ in 0..self.repeats.clamp(1, 50) {
                    let t = std::time::Instant::now();
                    got = grow(&raw, &index, &[seed], &GrowOptions::default());
                    times.push(t.elapsed().as_secs_f64() * 1e3);
                }
                times.sort_by(f64::total_cmp);
                let p50 = times[times.len() / 2];
                clicks.extend(&times);
                rows.push_str(&format!(
                    "| {name} | {index_ms:.1} | {} | {} | {p50:.2} | {:.3} |\n",
                    l.name,
                    mask.len(),
                    iou(&got, &mask)
                ));
            }
        }
        clicks.sort_by(f64::total_cmp);
        let pct = |q: f64| {
            clicks
                .get(((clicks.len() as f64 - 1.0) * q) as usize)
                .copied()
                .unwrap_or(0.0)
        };
        let text = format!(
            "# Click-to-segment at {w}x{h}\n\n{rows}\nAll clicks: p50 {:.2} ms, p95 {:.2} ms ({} clicks).\n",
            pct(0.5),
            pct(0.95),
            clicks.len()
        );
        std::fs::write(self.out.join("segment.md"), &text)?;
        out!("{text}");
        Ok(())
    }

    fn run_robustness(&self) -> anyhow::Result<()> {
        use optiworld::synth::{catalog, robustness};
        if !self.level.is_finite() || !(0.0..=4.0).contains(&self.level) {
            bail!("--level must be within 0..=4");
        }
        let size = (480, 320);
        let mut scenes: Vec<_> = Vec::new();
        if self.layouts != Layouts::Hard {
            scenes.extend(
                catalog::BUNDLED
                    .iter()
                    .filter_map(|n| catalog::bundled(n, size)),
            );
        }
        if self.layouts != Layouts::Bundled {
            scenes.extend(
                optiworld::synth::hard::LAYOUTS
                    .iter()
                    .filter_map(|n| optiworld::synth::hard::layout(n, size)),
            );
        }
        scenes.extend((0..self.robustness_set).map(|i| catalog::bench_scene(self.seed, i, size)));
        let cases = robustness::standard_cases(
            &optiworld::synth::realism::Defect::ALL,
            self.level,
            self.seed,
        );
        let work = self.out.join("robustness-scenes");
        let bar = indicatif::ProgressBar::new(scenes.len() as u64);
        let mut all = Vec::new();
        let t = Instant::now();
        for s in &scenes {
            all.extend(
                robustness::study_scene(s, &cases, &work)
                    .with_context(|| format!("robustness study of {}", s.name))?,
            );
            bar.inc(1);
        }
        bar.finish_and_clear();
        let md = robustness::render_markdown(&all);
        std::fs::write(self.out.join("robustness.md"), &md)?;
        std::fs::write(
            self.out.join("robustness.json"),
            serde_json::to_string_pretty(&all)?,
        )?;
        out!("{md}");
        outln!(
            "wrote {}/robustness.md and robustness.json ({} scenes × {} cases, {:.1} s; scenes in {})",
            self.out.display(),
            scenes.len(),
            cases.len(),
            t.elapsed().as_secs_f64(),
            work.display()
        );
        Ok(())
    }

    fn run_roles(&self) -> anyhow::Result<()> {
        use optiworld::world::instruction::Intent;
        use optiworld::world::roles::{Move, rule_in};
        let vocabulary: Vec<&str> = optiworld::scene::vocabulary::VOCABULARY
            .iter()
            .flat_map(|(_, names)| names.iter().copied())
            .collect();
        let wordnet: Vec<&str> = optiworld::scene::wordnet::lemmas().collect();
        // Half names the vocabulary knows, half WordNet's (spread over the table).
        let names: Vec<&str> = (0..500)
            .map(|i| vocabulary[i * vocabulary.len() / 500])
            .chain((0..500).map(|i| wordnet[i * wordnet.len() / 500]))
            .collect();
        let moves = [
            (
                "cup of water",
                "Move the cup of water to the tray, but do not go near the laptop.",
            ),
            (
                "lit candle",
                "Put the lit candle on the table, away from the curtains.",
            ),
            ("knife", "Put the knife on the cutting board past the hand."),
            ("book", "Put the book back in its place on the shelf."),
        ];
        let start = Instant::now();
        let _ = optiworld::scene::wordnet::lookup("table");
        let load_ms = start.elapsed().as_secs_f64() * 1e3;
        let mut per_thousand = Vec::new();
        let mut hazards = 0usize;
        for _ in 0..self.repeats {
            for (object, instruction) in moves {
                let start = Instant::now();
                let intent = Intent::parse(instruction);
                let mv = Move::new(object, instruction, &intent);
                for name in &names {
                    hazards += rule_in(name, &mv).role.is_hazard() as usize;
                }
                per_thousand.push(start.elapsed().as_secs_f64() * 1e3);
            }
        }
        let md = format!(
            "| labels | moves × repeats | ms per 1000 labels p50 | p95 | WordNet table load ms (once) |\n|---|---|---|---|---|\n| {} | {} | {:.2} | {:.2} | {:.1} |\n\n{} hazard or buffer roles in all.\n",
            names.len(),
            per_thousand.len(),
            p50(&per_thousand),
            quantile(&per_thousand, 0.95),
            load_ms,
            hazards
        );
        std::fs::write(self.out.join("roles.md"), &md)?;
        out!("{md}");
        Ok(())
    }

    fn run_timing(&self, scenes: &[PathBuf]) -> anyhow::Result<()> {
        let mut md = String::from(
            "| resolution | voxels | open ms (p50) | world build ms (p50) | re-plan ms p50 | re-plan ms p95 | seed ms p50 | refine ms p50 | point filters ms p50 | rebuild ms p50 | edit ms p50 | edit ms p95 |\n|---|---|---|---|---|---|---|---|---|---|---|---|\n",
        );
        let mut per_scene = String::from(
            "\n| resolution | scene | image | voxels | A* expansions | open ms p50 | fields ms p50 | seed ms p50 | refine ms p50 | frames + metrics ms p50 | re-plan ms p50 | re-plan ms p95 | edit ms p50 | edit ms p95 |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n",
        );
        let mut phases = String::from(
            "\nWorld rebuild phases (the point-map filters reused), p50 over scenes and builds; obstacle and hazard sides run side by side.\n\n| resolution | roles ms | voxelize ms | obstacle side ms | hazard side ms | rebuild ms |\n|---|---|---|---|---|---|\n",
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
                }));
                all.append(t);
                bar.inc(1);
            }
            writeln!(
                md,
                "| {res}³ | {voxels} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} |",
                p50(&all.opens),
                p50(&all.builds),
                p50(&all.replans),
                quantile(&all.replans, 0.95),
                p50(&all.seeds),
                p50(&all.refines),
                p50(&all.filters),
                p50(&all.rebuilds),
                p50(&all.edits),
                quantile(&all.edits, 0.95)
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
        if let Some(mb) = peak_rss_mb() {
            writeln!(md, "\nPeak resident memory of this run: {mb:.0} MB.")?;
        }
        std::fs::write(self.out.join("timing.md"), &md)?;
        std::fs::write(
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
            // The object-independent filtering (once per scene and setting) and a rebuild
            // that reuses it (a goal click or a hazard stroke).
            let start = Instant::now();
            let _ = optiworld::scene::point_filter::filter_scene_geometry(
                &scene.points,
                &scene.valid,
                scene.width,
                scene.height,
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
fn p50(v: &[f64]) -> f64 {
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

/// The ablation table in the paper's form, as Markdown and CSV.
pub fn render_table(rows: &[Row]) -> (String, String) {
    let mut md = String::from(
        "| Variant | Viol.@succ. ↓ | Accel. ↓ (1e-4) | Jerk ↓ (1e-4) | Energy ↓ (1e-4) | Goal err. ↓ (m) | Path len. (m) | Min. hazard clearance ↑ (m) | Success |\n|---|---|---|---|---|---|---|---|---|\n",
    );
    let mut csv = String::from(
        "variant,viol_at_succ,accel,jerk,energy,goal_error,path_length,min_hazard_clearance,successes,plans\n",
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
            "| {v} | {:.3} | {:.2} | {:.2} | {:.2} | {:.4} | {:.3} | {clear_md} | {}/{} |",
            r.viol_at_succ(),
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
            "{v},{},{},{},{},{},{},{clear_csv},{},{}",
            r.viol_at_succ(),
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
