//! `bench --segment-real DIR`: click-to-segment, supports and proposals on real sensor
//! frames — a folder of labelled organised PCL clouds (the mOSD tabletop frames: label 0
//! missing, 1–9 the table, 10·k + part the parts of object k).
//!
//! Each cloud is imported as `import pcd` does (intrinsics recovered from its points),
//! its labels are set aside as the truth, and the unlabelled frame is segmented: one
//! click per object at the object's pixel farthest from its outline, the proposals
//! matched to the objects (IoU ≥ 0.5), the largest support against the table, `up`
//! against the table's own normal.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context as _, bail};

use optiworld::editing::proposals::{self, Proposal};
use optiworld::editing::segment::{GrowOptions, SegmentIndex, grow, iou};
use optiworld::scene::Scene;
use optiworld::scene::pcd;

use super::Bench;

/// One frame's results.
#[derive(Clone, Debug, Default, serde::Serialize)]
struct Frame {
    name: String,
    category: String,
    /// IoU of each object's one-click segment.
    clicks: Vec<f64>,
    click_ms: Vec<f64>,
    index_ms: f64,
    proposals: usize,
    matched: usize,
    objects: usize,
    table_iou: f64,
    up_error_deg: f64,
}

/// The mOSD learn set's categories by frame number (its README).
fn category(name: &str) -> String {
    let n: Option<usize> = name.strip_prefix("learn").and_then(|n| n.parse().ok());
    match n {
        Some(0..=16) => "boxes",
        Some(17..=24) => "stacked boxes",
        Some(25..=32) => "occluded objects",
        Some(33..=44) => "cylinders",
        _ => "frames",
    }
    .to_string()
}

impl Bench {
    pub(super) fn run_segment_real(&self, dir: &Path) -> anyhow::Result<()> {
        let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
            .with_context(|| format!("cannot read {}", dir.display()))?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|e| e.eq_ignore_ascii_case("pcd")))
            .collect();
        // learn2 before learn10.
        files.sort_by_key(|p| {
            let stem = p.file_stem().map(|s| s.to_string_lossy().into_owned());
            let stem = stem.unwrap_or_default();
            let digits: String = stem.chars().filter(char::is_ascii_digit).collect();
            (
                stem.trim_end_matches(|c: char| c.is_ascii_digit())
                    .to_string(),
                digits.parse::<u64>().unwrap_or(0),
            )
        });
        if files.is_empty() {
            bail!("{}: no .pcd files", dir.display());
        }
        let scratch = optiworld::scratch::tempdir()?;
        let mut frames = Vec::new();
        for (k, file) in files.iter().enumerate() {
            let name = file
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default();
            eprintln!("[{}/{}] {name}", k + 1, files.len());
            frames.push(self.segment_frame(file, &name, &scratch.path().join(&name))?);
        }
        let md = report(&frames);
        optiworld::files::write_file(self.out.join("segment-real.md"), &md)?;
        optiworld::files::write_file(
            self.out.join("segment-real.json"),
            serde_json::to_string_pretty(&frames)?,
        )?;
        out!("{md}");
        Ok(())
    }

    fn segment_frame(&self, file: &Path, name: &str, work: &Path) -> anyhow::Result<Frame> {
        let cloud = pcd::read_pcd(file)?;
        let k = pcd::recover_intrinsics(&cloud)
            .with_context(|| format!("{}: no pinhole intrinsics", file.display()))?;
        let labels = pcd::label_ids(&cloud, "label", file)?;
        optiworld::files::create_folder_in(work, Path::new(""))?;
        pcd::write_scene_folder(&cloud, &k, Some(&labels), Some(name.into()), work)?;
        let truth = Scene::load(work)?;
        let mut raw = truth.clone();
        raw.label_map.iter_mut().for_each(|v| *v = 0);
        raw.labels.clear();
        let t = Instant::now();
        let index = SegmentIndex::new(&raw);
        let index_ms = t.elapsed().as_secs_f64() * 1e3;
        let (w, h) = (truth.width, truth.height);
        let mut objects: std::collections::BTreeMap<u16, Vec<u32>> = Default::default();
        let mut table = Vec::new();
        for i in truth.valid_indices() {
            match truth.label_map[i] {
                1..=9 => table.push(i as u32),
                id if id >= 20 => objects.entry(id / 10).or_default().push(i as u32),
                _ => {}
            }
        }
        let mut frame = Frame {
            name: name.into(),
            category: category(name),
            index_ms,
            objects: objects.len(),
            ..Frame::default()
        };
        let options = GrowOptions::default();
        for mask in objects.values() {
            let seed = deepest_pixel(mask, w, h);
            let mut got = Vec::new();
            for _ in 0..self.repeats.clamp(1, 20) {
                let t = Instant::now();
                got = grow(&raw, &index, &[seed], &options);
                frame.click_ms.push(t.elapsed().as_secs_f64() * 1e3);
            }
            frame.clicks.push(iou(&got, mask));
        }
        let found = proposals::objects(&raw, &index);
        frame.proposals = found.len();
        frame.matched = matched(&found, objects.values());
        let supports = proposals::supports(&raw, &index);
        frame.table_iou = supports
            .iter()
            .map(|s| iou(&s.pixels, &table))
            .fold(0.0, f64::max);
        frame.up_error_deg = match (index.detection.up, plane_normal(&truth, &table)) {
            (Some(up), Some(n)) => (up.dot(&n).abs().min(1.0) as f64).acos().to_degrees(),
            _ => 180.0,
        };
        Ok(frame)
    }
}

/// The pixel of `mask` farthest from its outline (two-pass chamfer distance): where a
/// person clicks on a thing.
fn deepest_pixel(mask: &[u32], w: usize, h: usize) -> usize {
    let mut d = vec![0u32; w * h];
    for &i in mask {
        d[i as usize] = u32::MAX / 2;
    }
    for y in 0..h {
        for x in 0..w {
            let i = y * w + x;
            if d[i] == 0 {
                continue;
            }
            let left = if x > 0 { d[i - 1] } else { 0 };
            let up = if y > 0 { d[i - w] } else { 0 };
            d[i] = d[i].min(left + 1).min(up + 1);
        }
    }
    for y in (0..h).rev() {
        for x in (0..w).rev() {
            let i = y * w + x;
            if d[i] == 0 {
                continue;
            }
            let right = if x + 1 < w { d[i + 1] } else { 0 };
            let down = if y + 1 < h { d[i + w] } else { 0 };
            d[i] = d[i].min(right + 1).min(down + 1);
        }
    }
    mask.iter()
        .map(|&i| i as usize)
        .max_by_key(|&i| (d[i], std::cmp::Reverse(i)))
        .unwrap_or(0)
}

/// Objects matched one-to-one by a proposal with IoU ≥ 0.5.
fn matched<'a>(found: &[Proposal], objects: impl Iterator<Item = &'a Vec<u32>>) -> usize {
    let mut used = vec![false; found.len()];
    let mut n = 0;
    for mask in objects {
        if let Some(k) = (0..found.len()).find(|&k| !used[k] && iou(&found[k].pixels, mask) >= 0.5)
        {
            used[k] = true;
            n += 1;
        }
    }
    n
}

/// The least-squares normal of the table's points.
fn plane_normal(scene: &Scene, pixels: &[u32]) -> Option<optiworld::math::Vec3> {
    optiworld::scene::planes::fit(
        pixels
            .iter()
            .map(|&i| optiworld::math::Vec3::from(scene.points[i as usize])),
    )
    .map(|(n, _)| n)
}

fn pct(v: &mut [f64], q: f64) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    v.sort_by(f64::total_cmp);
    v[((v.len() as f64 - 1.0) * q).round() as usize]
}

/// The per-category table.
fn report(frames: &[Frame]) -> String {
    let mut cats: Vec<String> = Vec::new();
    for f in frames {
        if !cats.contains(&f.category) {
            cats.push(f.category.clone());
        }
    }
    cats.push("all".into());
    let mut md = String::from(
        "# Click-to-segment on real sensor frames\n\n| category | frames | objects | mean IoU | \
         IoU ≥ 0.85 | proposals P | R | F1 | table IoU (min) | up error (max) | click ms p50 / \
         p95 | index ms p50 |\n|---|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for c in &cats {
        let fs: Vec<&Frame> = frames
            .iter()
            .filter(|f| c == "all" || &f.category == c)
            .collect();
        let mut ious: Vec<f64> = fs.iter().flat_map(|f| f.clicks.iter().copied()).collect();
        let objects: usize = fs.iter().map(|f| f.objects).sum();
        let props: usize = fs.iter().map(|f| f.proposals).sum();
        let tp: usize = fs.iter().map(|f| f.matched).sum();
        let p = tp as f64 / props.max(1) as f64;
        let r = tp as f64 / objects.max(1) as f64;
        let f1 = if p + r > 0.0 {
            2.0 * p * r / (p + r)
        } else {
            0.0
        };
        let mean = ious.iter().sum::<f64>() / ious.len().max(1) as f64;
        let good = ious.iter().filter(|&&v| v >= 0.85).count() as f64 / ious.len().max(1) as f64;
        let table = fs.iter().map(|f| f.table_iou).fold(f64::INFINITY, f64::min);
        let up = fs.iter().map(|f| f.up_error_deg).fold(0.0, f64::max);
        let mut clicks: Vec<f64> = fs.iter().flat_map(|f| f.click_ms.iter().copied()).collect();
        let mut index: Vec<f64> = fs.iter().map(|f| f.index_ms).collect();
        let _ = writeln!(
            md,
            "| {c} | {} | {objects} | {mean:.3} | {:.0} % | {p:.2} | {r:.2} | {f1:.2} | {table:.3} | \
             {up:.2}° | {:.2} / {:.2} | {:.0} |",
            fs.len(),
            good * 100.0,
            pct(&mut clicks, 0.5),
            pct(&mut clicks, 0.95),
            pct(&mut index, 0.5),
        );
        pct(&mut ious, 0.5);
    }
    md.push_str(
        "\nOne click per object at its pixel farthest from its outline; proposals matched to \
         objects at IoU ≥ 0.5; the table is the best support proposal; `up` against the \
         table's least-squares normal.\n",
    );
    md
}
