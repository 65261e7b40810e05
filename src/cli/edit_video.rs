//! `optiworld edit-video`.

use std::fmt::Write as _;
use std::path::PathBuf;

use anyhow::{Context as _, bail};
use clap::Parser;

use optiworld::export::das::{DasOptions, export_das};
use optiworld::files::{Input, check_output_folder};
use optiworld::scene::masks::read_binary_png;
use optiworld::tracks::{EditOptions, RotationEdit, Tracks, edit_tracks};

use super::common::load_scene;

/// What `--rotation` asks for.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
enum RotationArg {
    Smooth,
    Keep,
    Drop,
}

impl From<RotationArg> for RotationEdit {
    fn from(r: RotationArg) -> Self {
        match r {
            RotationArg::Smooth => RotationEdit::Smooth,
            RotationArg::Keep => RotationEdit::Keep,
            RotationArg::Drop => RotationEdit::Drop,
        }
    }
}

/// Video dynamics editing: improve the object motion of a SpatialTrackerV2 result.
/// Writes the edited tracks (same npz keys/layout), DaS inputs for the edited motion and a
/// source-vs-edited metrics table (track deviation, acceleration, jerk, path length, energy).
#[derive(Parser, Debug)]
pub struct EditVideo {
    /// SpatialTrackerV2 result (`inference.py` → results/NAME_result.npz).
    tracks: PathBuf,
    /// Foreground/arm mask PNG (frame 0, tracks' resolution) selecting the editable tracks.
    #[arg(long)]
    mask: PathBuf,
    /// A scene for the same first frame (else built from the npz's depth and intrinsics).
    #[arg(long)]
    scene: Option<PathBuf>,
    /// Set a weight, e.g. --set anchor=6 (repeatable); `anchor` is λ_anchor toward the
    /// source track (default 4: video editing keeps the source's intent).
    #[arg(long = "set", value_name = "NAME=VALUE")]
    set: Vec<String>,
    /// Name of the foreground object (drives role rules, e.g. "cup of water").
    #[arg(long, default_value = "object")]
    object_name: String,
    /// The object's rotation in the source video (Kabsch over its tracks): smooth it,
    /// keep it as tracked, or drop it (carry the object without turning).
    #[arg(long, value_enum, default_value_t = RotationArg::Smooth)]
    rotation: RotationArg,
    #[arg(long)]
    out: PathBuf,
}

impl EditVideo {
    pub fn run(&self) -> anyhow::Result<()> {
        let tracks = Tracks::load(&self.tracks)?;
        let (mw, mh, mask) = read_binary_png(&self.mask)?;
        if (mw, mh) != (tracks.width, tracks.height) {
            bail!(
                "{}: mask is {mw}x{mh}, the tracks are {}x{}",
                self.mask.display(),
                tracks.width,
                tracks.height
            );
        }
        let scene = match &self.scene {
            Some(s) => {
                let sc = load_scene(s)?;
                if (sc.width, sc.height) != (mw, mh) {
                    bail!(
                        "{}: scene is {}x{}, the mask {mw}x{mh}",
                        s.display(),
                        sc.width,
                        sc.height
                    );
                }
                Some(sc)
            }
            None => None,
        };
        let mut options = edit_options(&self.set, &self.object_name)?;
        options.rotation = self.rotation.into();
        let mut inputs = vec![Input::File(&self.tracks), Input::File(&self.mask)];
        if let Some(s) = &self.scene {
            inputs.push(Input::Folder(s));
        }
        check_output_folder("--out", &self.out, &inputs)?;
        let result = edit_tracks(&tracks, &mask, scene, &options)?;
        std::fs::create_dir_all(&self.out)
            .with_context(|| format!("cannot create {}", self.out.display()))?;
        let stem = self
            .tracks
            .file_stem()
            .map_or("tracks".into(), |s| s.to_string_lossy().into_owned());
        let npz = self.out.join(format!("{stem}_edited.npz"));
        tracks.write_with_coords(&npz, &result.coords)?;
        export_das(
            &result.scene,
            &result.plan,
            &DasOptions::default(),
            &self.out.join("das"),
        )?;
        let (s, e) = (result.source_metrics, result.edited_metrics);
        let mut md = String::from(
            "| track | Track dev. ↓ (m) | Accel. ↓ | Jerk ↓ | Path len. ↓ (m) | Energy ↓ | Ang. accel. ↓ (rad) |\n|---|---|---|---|---|---|---|\n",
        );
        for (name, m) in [("source", s), ("edited", e)] {
            writeln!(
                md,
                "| {name} | {:.4} | {:.3e} | {:.3e} | {:.4} | {:.3e} | {:.3e} |",
                m.track_deviation,
                m.acceleration,
                m.jerk,
                m.path_length,
                m.energy,
                m.angular_acceleration
            )?;
        }
        optiworld::files::write_file(self.out.join("metrics.md"), &md)?;
        optiworld::files::write_file(
            self.out.join("metrics.json"),
            serde_json::to_string_pretty(
                &serde_json::json!({ "source": s, "edited": e, "foreground_tracks": result.foreground.iter().filter(|f| **f).count() }),
            )?,
        )?;
        out!("{md}");
        outln!(
            "wrote {} and DaS inputs to {}",
            npz.display(),
            self.out.join("das").display()
        );
        Ok(())
    }
}

/// The editing options from `--set NAME=VALUE` settings: `anchor` is the edit's λ_anchor
/// (toward the source track), every other name a planner weight.
fn edit_options(sets: &[String], object_name: &str) -> anyhow::Result<EditOptions> {
    let mut options = EditOptions {
        object_name: object_name.to_string(),
        ..Default::default()
    };
    for s in sets {
        let mut weights = options.annotation.weights;
        weights
            .set_from_str(s)
            .with_context(|| format!("--set {s}"))?;
        if s.split('=').next().map(str::trim) == Some("anchor") {
            options.anchor = weights.lambda_anchor;
        } else {
            options.annotation.weights = weights;
        }
    }
    Ok(options)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn anchor_sets_the_edit_anchor_whatever_its_value() {
        let default = edit_options(&[], "cup").expect("default");
        assert_eq!(default.anchor, 4.0);
        // Below the default too (it was the max of the two and ignored this).
        let low = edit_options(&["anchor=1".into()], "cup").expect("low");
        assert_eq!(low.anchor, 1.0);
        let high = edit_options(&["anchor=6".into(), "safe=2".into()], "cup").expect("high");
        assert_eq!(high.anchor, 6.0);
        assert_eq!(high.annotation.weights.lambda_safe, 2.0);
        assert!(edit_options(&["nonsense=1".into()], "cup").is_err());
    }
}
