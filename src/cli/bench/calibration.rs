//! `bench --calibration N`: is P(violation) calibrated, and does the manifold beat the
//! euclidean variant on it (`optiworld::synth::calibration`)?

use std::fmt::Write as _;

use anyhow::bail;

use optiworld::Variant;
use optiworld::synth::calibration::{self, CalibrationCase};

use super::Bench;

/// The perception error levels studied (1: the model's default σs).
const LEVELS: [f32; 3] = [1.0, 2.0, 4.0];
/// Perceived copies per scene and level.
const DRAWS: usize = 2;

impl Bench {
    pub(super) fn run_calibration(&self, scenes: usize) -> anyhow::Result<()> {
        if !(1..=500).contains(&scenes) {
            bail!("--calibration takes 1 to 500 scenes");
        }
        let work = optiworld::scratch::tempdir()?;
        let variants = [Variant::Full, Variant::Euclidean, Variant::NoSafety];
        let study = calibration::Study {
            seed: self.seed,
            scenes,
            size: (480, 320),
            variants: variants.to_vec(),
            model: optiworld::plan::risk::PerceptionModel::default(),
            levels: LEVELS.to_vec(),
            draws: DRAWS,
        };
        let cases = calibration::run(&study, work.path()).map_err(anyhow::Error::msg)?;
        let rows = calibration::reliability(&cases);
        let mut md = format!(
            "Calibration: {} plans ({scenes} benchmark scenes, seed {}, 480×320; perception errors \
             at {LEVELS:?} × the default model, {DRAWS} perceived copies each; variants full, \
             euclidean, no-safety), predicted on the perceived scene, judged on the true one.\n\n",
            cases.len(),
            self.seed
        );
        md += &calibration::render_markdown(&rows);
        md += "\nFull against euclidean, the plans that reach their goal on the perceived scene:\n\n\
               | variant | plans | successes | mean predicted P(violation) | violation rate in the truth |\n|---|---|---|---|---|\n";
        for v in variants {
            let of: Vec<&CalibrationCase> = cases.iter().filter(|c| c.variant == v).collect();
            let succ: Vec<&&CalibrationCase> = of.iter().filter(|c| c.success).collect();
            let n = succ.len().max(1) as f32;
            writeln!(
                md,
                "| {v} | {} | {} | {:.3} | {:.3} |",
                of.len(),
                succ.len(),
                succ.iter().map(|c| c.predicted).sum::<f32>() / n,
                succ.iter().filter(|c| c.violated).count() as f32 / n
            )?;
        }
        optiworld::files::write_file(self.out.join("calibration.md"), &md)?;
        optiworld::files::write_file(
            self.out.join("calibration.json"),
            serde_json::to_string_pretty(&cases)?,
        )?;
        out!("{md}");
        Ok(())
    }
}
