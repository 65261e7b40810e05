//! `optiworld label`: labels for a frame that arrived without them — grow a segment from
//! clicked pixels, accept the proposed supports and objects, rename, delete, merge, list.

use std::path::PathBuf;

use anyhow::{Context as _, bail};
use clap::Parser;
use serde_json::json;

use optiworld::editing::label_edit::{self, save_labels};
use optiworld::editing::proposals;
use optiworld::editing::segment::{GrowOptions, SegmentIndex, grow};

use optiworld::scene::Scene;

use super::common::{load_scene, parse_floats};

/// Label a scene from its geometry: `--segment U,V --name NAME [--object]` grows a segment
/// from the clicked pixel(s) and adds it as a label; `--propose` adds the detected
/// supports ("floor", "support 2", …) and the things standing on them ("object 1", …);
/// `--rename ID=NAME`, `--delete ID`, `--merge INTO,FROM` edit labels; `--list` prints
/// them. Labels are saved as the scene's `labels.edited.png` and `scene.json` entries;
/// no input file is changed.
#[derive(Parser, Debug)]
pub struct Label {
    scene: PathBuf,
    /// A pixel to grow the segment from (repeat for more seeds).
    #[arg(long, value_name = "U,V")]
    segment: Vec<String>,
    /// The new label's name (with --segment).
    #[arg(long)]
    name: Option<String>,
    /// Also make the new label the annotation's object to move.
    #[arg(long, requires = "segment")]
    object: bool,
    /// Largest depth step between neighbouring pixels, as a fraction of the depth.
    #[arg(long, default_value_t = 0.02)]
    tolerance: f32,
    /// Largest colour step between neighbouring pixels (1–255); 0 (default) ignores colour.
    #[arg(long, default_value_t = 0)]
    colour_step: u8,
    /// How far a neighbour may lie off the surface through a pixel, as a fraction of the
    /// depth (default: three times the point map's own noise).
    #[arg(long)]
    bend: Option<f32>,
    /// Add the proposed supports and objects as labels.
    #[arg(long, conflicts_with = "segment")]
    propose: bool,
    /// Rename a label.
    #[arg(long, value_name = "ID=NAME")]
    rename: Vec<String>,
    /// Delete a label (its pixels become unlabelled).
    #[arg(long, value_name = "ID")]
    delete: Vec<u16>,
    /// Merge label FROM into label INTO.
    #[arg(long, value_name = "INTO,FROM")]
    merge: Vec<String>,
    /// Print the labels (after any edit).
    #[arg(long)]
    list: bool,
    /// Print JSON.
    #[arg(long)]
    json: bool,
}

impl Label {
    pub fn run(&self) -> anyhow::Result<()> {
        if !(self.tolerance.is_finite() && self.tolerance > 0.0 && self.tolerance <= 1.0) {
            bail!("--tolerance must be in (0, 1] (a fraction of the depth)");
        }
        if let Some(b) = self.bend
            && !(b.is_finite() && b > 0.0 && b <= 1.0)
        {
            bail!("--bend must be in (0, 1] (a fraction of the depth)");
        }
        // Read, edit and write back under the scene's lock: a second `label` on the same
        // scene waits and then edits what this one saved (no edit is lost).
        let _lock = optiworld::files::lock_folder(&self.scene)
            .with_context(|| format!("cannot lock scene {}", self.scene.display()))?;
        let mut scene = load_scene(&self.scene)?;
        let options = GrowOptions {
            depth_step: self.tolerance,
            colour_step: (self.colour_step > 0).then_some(self.colour_step),
            bend: self.bend,
            ..GrowOptions::default()
        };
        let mut changed = false;
        let mut report = Vec::new();
        if !self.segment.is_empty() {
            let Some(name) = &self.name else {
                bail!("--segment needs --name (what the segment is)");
            };
            let seeds = self.segment_seeds(&scene)?;
            let index = SegmentIndex::new(&scene);
            let t = std::time::Instant::now();
            let pixels = grow(&scene, &index, &seeds, &options);
            let ms = t.elapsed().as_secs_f64() * 1e3;
            let id = label_edit::add_label(&mut scene, name, &pixels)?;
            if self.object {
                scene.annotation.object = Some(id);
            }
            report.push(json!({"added": id, "name": name, "pixels": pixels.len(), "ms": ms}));
            changed = true;
        }
        if self.propose {
            let index = SegmentIndex::new(&scene);
            let all = proposals::new_labels(&scene, &index);
            if all.is_empty() {
                bail!("no supports or objects found in the geometry that are not labelled yet");
            }
            for p in &all {
                let id = label_edit::add_label_with_role(&mut scene, &p.name, &p.pixels, p.role())?;
                report.push(json!({"added": id, "name": p.name, "pixels": p.pixels.len()}));
            }
            changed = true;
        }
        for r in &self.rename {
            let (id, name) = r
                .split_once('=')
                .with_context(|| format!("--rename {r:?}: expected ID=NAME"))?;
            let id: u16 = id
                .trim()
                .parse()
                .with_context(|| format!("--rename {r:?}: {id:?} is not a label id"))?;
            label_edit::rename_label(&mut scene, id, name)?;
            changed = true;
        }
        for &id in &self.delete {
            label_edit::delete_label(&mut scene, id)?;
            label_edit::forget_label(&mut scene.annotation, id);
            changed = true;
        }
        for m in &self.merge {
            let ids: Vec<u16> = m
                .split(',')
                .map(|t| t.trim().parse())
                .collect::<Result<_, _>>()
                .ok()
                .filter(|v: &Vec<u16>| v.len() == 2)
                .with_context(|| format!("--merge {m:?}: expected INTO,FROM (two label ids)"))?;
            let (into, from) = (ids[0], ids[1]);
            label_edit::merge_labels(&mut scene, into, from)?;
            label_edit::merged_label(&mut scene.annotation, into, from);
            changed = true;
        }
        if changed {
            let manifest = save_labels(&mut scene)?;
            if self.object || !self.delete.is_empty() || !self.merge.is_empty() {
                scene.annotation.save(&scene.annotation_path)?;
            }
            for r in &report {
                if !self.json {
                    outln!(
                        "added label {} \"{}\" ({} pixels)",
                        r["added"],
                        r["name"].as_str().unwrap_or(""),
                        r["pixels"]
                    );
                }
            }
            if !self.json {
                outln!("saved labels to {}", manifest.display());
            }
        } else if !self.list {
            bail!(
                "nothing to do: give --segment, --propose, --rename, --delete, --merge or --list"
            );
        }
        if self.list || self.json {
            self.print_labels(&scene, report)?;
        }
        Ok(())
    }

    /// The pixels of `--segment`, checked: inside the image, with depth.
    fn segment_seeds(&self, scene: &Scene) -> anyhow::Result<Vec<usize>> {
        let mut seeds = Vec::new();
        for s in &self.segment {
            let [u, v] = parse_floats::<2>(s, "--segment")?;
            if !(u >= 0.0 && v >= 0.0 && (u as usize) < scene.width && (v as usize) < scene.height)
            {
                bail!(
                    "--segment {s}: outside the {}x{} image",
                    scene.width,
                    scene.height
                );
            }
            let i = v as usize * scene.width + u as usize;
            if !scene.valid[i] {
                bail!("--segment {s}: the pixel has no depth; click a point of the object");
            }
            seeds.push(i);
        }
        Ok(seeds)
    }

    /// The scene's labels after the edits: a table, or with `--json` the edits too.
    fn print_labels(&self, scene: &Scene, report: Vec<serde_json::Value>) -> anyhow::Result<()> {
        let labels = super::inspect::label_rows(scene);
        if self.json {
            let out = json!({"edits": report, "labels": labels, "up": [scene.up.x, scene.up.y, scene.up.z],
                             "up_source": scene.up_source});
            outln!("{}", serde_json::to_string_pretty(&out)?);
        } else {
            for l in &labels {
                outln!(
                    "{:>5}  {:<24} {:<10} {:>8} points{}",
                    l["id"],
                    l["name"].as_str().unwrap_or(""),
                    l["role"].as_str().unwrap_or(""),
                    l["points"],
                    if l["object"] == true {
                        "  (object to move)"
                    } else {
                        ""
                    }
                );
            }
        }
        Ok(())
    }
}
