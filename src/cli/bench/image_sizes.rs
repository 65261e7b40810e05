//! `bench --image-sizes`: what the editor's steps cost on the same frame at its own
//! size and upsampled to a phone camera's pixel count (`--megapixels`, default 12), in
//! one run: the segmentation index (the editor builds it in the background as a raw
//! frame opens), a segment click with it ready, the plan after the goal click that
//! follows accepting the object (the world built), and a goal click with the world kept
//! — with how far the two sizes' segments and plans differ.

use std::fmt::Write as _;
use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context as _, bail};

use optiworld::editing::label_edit;
use optiworld::editing::segment::{GrowOptions, SegmentIndex, grow};
use optiworld::math::vec3;
use optiworld::scene::{Goal, Scene, resample};
use optiworld::{Plan, PlanOutcome, PlanRequest, Planner};

use super::super::common::load_scene;
use super::Bench;
use super::timing::p50;

/// One size's measurements (milliseconds, p50 over the repeats).
struct SizeRow {
    width: usize,
    height: usize,
    index_ms: f64,
    click_ms: f64,
    first_plan_ms: f64,
    goal_click_ms: f64,
    /// Why the goal click gave no plan, if it did not.
    no_plan: Option<String>,
    /// The segment's pixels, divided by the pixel-count ratio to the native frame.
    segment_px: f64,
    plan: Option<Box<Plan>>,
}

impl Bench {
    pub(super) fn run_image_sizes(&self, scenes: &[PathBuf]) -> anyhow::Result<()> {
        if !(1.0..=64.0).contains(&self.megapixels) {
            bail!("--megapixels {}: must be within 1..=64", self.megapixels);
        }
        let repeats = self.repeats.clamp(1, 10);
        let mut md = format!(
            "Each step p50 of {repeats} runs, native size and upsampled to {} MP (nearest \
             pixel), one process.\n\n| scene | size | segmentation index ms | segment click ms \
             | goal click, world built ms | goal click ms | segment px (per native px) | \
             plan frames apart, max cm |\n|---|---|---|---|---|---|---|---|\n",
            self.megapixels
        );
        for path in scenes {
            let scene = load_scene(path)?;
            let (click, goal) = self.click_and_goal(&scene)?;
            let native = size_row(&scene, click, goal, 1.0, repeats)
                .with_context(|| format!("{}: native size", scene.name))?;
            let factor =
                (self.megapixels as f64 * 1e6 / (scene.width * scene.height) as f64).sqrt();
            let big_scene = resample::upsampled(&scene, factor as f32);
            let scale = big_scene.width as f64 / scene.width as f64;
            let big = size_row(&big_scene, click, goal, scale, repeats)
                .with_context(|| format!("{}: upsampled", scene.name))?;
            let apart = match (&native.plan, &big.plan) {
                (Some(a), Some(b)) => a
                    .frames
                    .iter()
                    .zip(&b.frames)
                    .map(|(p, q)| (vec3(*p) - vec3(*q)).norm() as f64 * 100.0)
                    .fold(0.0, f64::max),
                _ => f64::NAN,
            };
            for (row, apart) in [(&native, f64::NAN), (&big, apart)] {
                let _ = writeln!(
                    md,
                    "| {} | {}×{} ({:.1} MP) | {:.0} | {:.1} | {:.0} | {:.1} | {:.0} | {} |",
                    scene.name,
                    row.width,
                    row.height,
                    (row.width * row.height) as f64 / 1e6,
                    row.index_ms,
                    row.click_ms,
                    row.first_plan_ms,
                    row.goal_click_ms,
                    row.segment_px,
                    if apart.is_nan() {
                        "".to_string()
                    } else {
                        format!("{apart:.2}")
                    }
                );
            }
            for (row, size) in [(&native, "native"), (&big, "upsampled")] {
                if let Some(why) = &row.no_plan {
                    let _ = writeln!(md, "| {} | {size}: no plan | {why} | | | | | |", scene.name);
                }
            }
            let ratio = |a: f64, b: f64| b / a.max(1e-9);
            let _ = writeln!(
                md,
                "| {} | ratio | {:.1}× | {:.1}× | {:.1}× | {:.1}× | {:.2} | |",
                scene.name,
                ratio(native.index_ms, big.index_ms),
                ratio(native.click_ms, big.click_ms),
                ratio(native.first_plan_ms, big.first_plan_ms),
                ratio(native.goal_click_ms, big.goal_click_ms),
                ratio(native.segment_px, big.segment_px),
            );
        }
        optiworld::files::write_file(self.out.join("image-sizes.md"), &md)?;
        out!("{md}");
        Ok(())
    }

    /// The pixel to click (`--click`, else the middle of the annotation's object) and
    /// the goal pixel (`--goal`, else the annotation's first goal), at the native size.
    fn click_and_goal(&self, scene: &Scene) -> anyhow::Result<([u32; 2], [u32; 2])> {
        let pixel = |text: &str, what: &str| -> anyhow::Result<[u32; 2]> {
            let (u, v) = text
                .split_once(',')
                .with_context(|| format!("--{what} {text:?}: expected U,V"))?;
            let p = [u.trim().parse()?, v.trim().parse()?];
            if p[0] as usize >= scene.width || p[1] as usize >= scene.height {
                bail!(
                    "--{what} {text}: outside the {}x{} image",
                    scene.width,
                    scene.height
                );
            }
            Ok(p)
        };
        let click = match &self.click {
            Some(c) => pixel(c, "click")?,
            None => {
                let object = scene
                    .annotation
                    .object
                    .with_context(|| format!("{}: no object; give --click U,V", scene.name))?;
                optiworld::editing::pick::innermost_pixel(scene, |l| l == object)
                    .with_context(|| format!("{}: the object has no pixels", scene.name))?
            }
        };
        let goal = match &self.goal {
            Some(g) => pixel(g, "goal")?,
            None => scene
                .annotation
                .goals
                .first()
                .and_then(|g| g.pixel)
                .with_context(|| format!("{}: no goal pixel; give --goal U,V", scene.name))?,
        };
        Ok((click, goal))
    }
}

/// The clicks on `scene` (native pixels `click`, `goal` scaled by `scale`), `repeats`
/// times each.
fn size_row(
    scene: &Scene,
    click: [u32; 2],
    goal: [u32; 2],
    scale: f64,
    repeats: usize,
) -> anyhow::Result<SizeRow> {
    let at = |[u, v]: [u32; 2]| {
        let x = ((u as f64 + 0.5) * scale) as usize;
        let y = ((v as f64 + 0.5) * scale) as usize;
        [
            x.min(scene.width - 1) as u32,
            y.min(scene.height - 1) as u32,
        ]
    };
    let seed = {
        let [x, y] = at(click);
        y as usize * scene.width + x as usize
    };
    let options = GrowOptions::default();
    let (mut indexing, mut clicks, mut world, mut replan) = (vec![], vec![], vec![], vec![]);
    let (mut pixels, mut plan, mut no_plan) = (Vec::new(), None, None);
    for _ in 0..repeats {
        let t = Instant::now();
        let index = SegmentIndex::new(scene);
        indexing.push(ms(t));
        let t = Instant::now();
        pixels = grow(scene, &index, &[seed], &options);
        clicks.push(ms(t));
        // Accepted as the object, then the goal clicked: the world is built.
        let mut labelled = scene.clone();
        let id = label_edit::add_label(&mut labelled, "object 1", &pixels)?;
        let mut req = PlanRequest::new(labelled.annotation.clone());
        req.annotation.object = Some(id);
        req.annotation.goals = vec![Goal {
            pixel: Some(at(goal)),
            point: None,
        }];
        let mut planner = Planner::new();
        let t = Instant::now();
        let outcome = planner.plan(&labelled, &req)?;
        world.push(ms(t));
        plan = match outcome {
            PlanOutcome::Planned(p) => Some(p),
            PlanOutcome::NoPlan(why) => {
                no_plan = Some(why.to_string());
                break;
            }
        };
        // Another goal click nearby (8 native pixels across), the world kept.
        let [gx, gy] = goal;
        req.annotation.goals = vec![Goal {
            pixel: Some(at([gx + 8, gy])),
            point: None,
        }];
        let t = Instant::now();
        planner.plan(&labelled, &req)?;
        replan.push(ms(t));
    }
    Ok(SizeRow {
        width: scene.width,
        height: scene.height,
        index_ms: p50(&indexing),
        click_ms: p50(&clicks),
        first_plan_ms: p50(&world),
        goal_click_ms: p50(&replan),
        no_plan,
        segment_px: pixels.len() as f64 / (scale * scale),
        plan,
    })
}

fn ms(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1e3
}
