//! `bench --segment`, `--robustness` and `--roles`: what the Segment tool, the planner
//! under input defects and the role reader get right, over the synthetic catalogue.

use std::time::Instant;

use anyhow::{Context as _, bail};
use optiworld::math::quantile;

use super::super::common::load_scene;
use super::timing::p50;
use super::{Bench, Layouts};

impl Bench {
    pub(super) fn run_segment(&self) -> anyhow::Result<()> {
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
        optiworld::files::write_file(self.out.join("segment.md"), &text)?;
        out!("{text}");
        Ok(())
    }

    pub(super) fn run_robustness(&self) -> anyhow::Result<()> {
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
        optiworld::files::write_file(self.out.join("robustness.md"), &md)?;
        optiworld::files::write_file(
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

    pub(super) fn run_roles(&self) -> anyhow::Result<()> {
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
        optiworld::files::write_file(self.out.join("roles.md"), &md)?;
        out!("{md}");
        Ok(())
    }
}
