//! `optiworld inspect SCENE [--json]`.

use std::path::PathBuf;

use clap::Parser;
use serde_json::json;

use optiworld::world::roles::resolve_label_roles;

use super::common::load_scene;

/// Print a scene's image size, valid point count, intrinsics, labels (role, risk, points),
/// up vector and annotation summary. Works on scene folders, MoGe `infer` folders and
/// PLY files.
#[derive(Parser, Debug)]
pub struct Inspect {
    /// Scene folder, MoGe output folder, or a .ply file.
    scene: PathBuf,
    /// Print JSON instead of text.
    #[arg(long)]
    json: bool,
}

/// Each label of `scene` as JSON: id, name, resolved role and risk, where the role came
/// from, its point count, and whether it is the object to move.
pub fn label_rows(scene: &optiworld::Scene) -> Vec<serde_json::Value> {
    let roles = resolve_label_roles(scene, &scene.annotation);
    let counts = scene.label_point_counts();
    scene
        .labels
        .iter()
        .zip(&roles)
        .map(|(l, r)| {
            json!({
                "id": l.id, "name": l.name, "role": r.role.as_str(), "risk": r.risk,
                "points": counts[l.id as usize],
                "role_source": r.source.as_str(), "role_reason": r.explain(),
                "object": scene.annotation.object == Some(l.id),
            })
        })
        .collect()
}

impl Inspect {
    pub fn run(&self) -> anyhow::Result<()> {
        if self
            .scene
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("ply"))
        {
            return self.run_ply();
        }
        let scene = load_scene(&self.scene)?;
        let labels = label_rows(&scene);
        let k = scene.intrinsics;
        let a = &scene.annotation;
        let out = json!({
            "name": scene.name,
            "width": scene.width,
            "height": scene.height,
            "valid_points": scene.valid_count(),
            "intrinsics": { "fx": k.fx, "fy": k.fy, "cx": k.cx, "cy": k.cy },
            "labels": labels,
            "up": [scene.up.x, scene.up.y, scene.up.z],
            "up_source": scene.up_source,
            "annotation": {
                "object": a.object,
                "goals": a.goals.len(),
                "instruction": a.instruction,
                "hazard_strokes": a.hazard_strokes.len(),
                "complete": a.is_complete(),
            },
        });
        if self.json {
            outln!("{}", serde_json::to_string_pretty(&out)?);
            return Ok(());
        }
        outln!("scene       {} ({})", scene.name, scene.dir.display());
        outln!("image       {}x{}", scene.width, scene.height);
        outln!(
            "valid       {} of {} points",
            scene.valid_count(),
            scene.width * scene.height
        );
        outln!(
            "intrinsics  fx {:.2} fy {:.2} cx {:.2} cy {:.2}",
            k.fx,
            k.fy,
            k.cx,
            k.cy
        );
        outln!(
            "up          [{:.3}, {:.3}, {:.3}] ({:?})",
            scene.up.x,
            scene.up.y,
            scene.up.z,
            scene.up_source
        );
        outln!("labels");
        for l in &labels {
            outln!(
                "  {:>3}  {:<22} {:<19} risk {:.2}  {:>7} points  ({}: {})",
                l["id"],
                l["name"].as_str().unwrap_or(""),
                l["role"].as_str().unwrap_or(""),
                l["risk"].as_f64().unwrap_or(0.0),
                l["points"],
                l["role_source"].as_str().unwrap_or(""),
                l["role_reason"].as_str().unwrap_or("")
            );
        }
        let object = a
            .object
            .and_then(|o| scene.label(o))
            .map_or("-".to_string(), |l| l.name.clone());
        outln!(
            "annotation  object {object}, {} goal(s), {} hazard stroke(s)",
            a.goals.len(),
            a.hazard_strokes.len()
        );
        if !a.instruction.is_empty() {
            outln!("            \"{}\"", a.instruction);
        }
        Ok(())
    }

    fn run_ply(&self) -> anyhow::Result<()> {
        let cloud = optiworld::scene::ply::read_ply(&self.scene)?;
        let mut lo = [f32::INFINITY; 3];
        let mut hi = [f32::NEG_INFINITY; 3];
        for p in &cloud.points {
            for k in 0..3 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        let out = json!({
            "points": cloud.points.len(),
            "colors": cloud.colors.is_some(),
            "bounds": { "min": lo, "max": hi },
        });
        if self.json {
            outln!("{}", serde_json::to_string_pretty(&out)?);
        } else {
            outln!(
                "point cloud {} ({} points, colours: {})",
                self.scene.display(),
                cloud.points.len(),
                cloud.colors.is_some()
            );
            outln!("bounds      min {lo:?} max {hi:?}");
        }
        Ok(())
    }
}
