//! `optiworld synth`.

use std::path::PathBuf;

use anyhow::{Context as _, bail};
use clap::Parser;

use optiworld::synth::realism::{Defect, Realism};
use optiworld::synth::{catalog, write_scene_with};

/// The most scenes one benchmark set holds (`--bench`).
const MAX_BENCH_SCENES: usize = 10_000;

/// Generate synthetic scenes with the built-in ray caster: the bundled scenes by name
/// (default: all six into ./scenes), or a seeded benchmark set with --bench N.
#[derive(Parser, Debug)]
pub struct Synth {
    /// Bundled scene names (teaser, outlet, chair, clutter, shelf, droid); all when empty.
    names: Vec<String>,
    /// Output folder (one sub-folder per scene).
    #[arg(long, default_value = "scenes")]
    out: PathBuf,
    /// Make a benchmark set of N varied scenes instead (1 to 10000).
    #[arg(long, value_name = "N")]
    bench: Option<usize>,
    /// Seed of the benchmark set.
    #[arg(long, default_value_t = 7)]
    seed: u64,
    /// Render size WxH.
    #[arg(long, default_value = "480x320")]
    size: String,
    /// Apply realistic defects at this level (0 = clean, 1 = typical MoGe-2/SAM output,
    /// 2 = twice as bad); the clean scene is kept in each folder's `clean/`.
    #[arg(long, default_value_t = 0.0, value_name = "LEVEL")]
    realism: f32,
    /// Which defects with --realism: flying, outliers, metric, masks, holes (default: all).
    #[arg(long, value_delimiter = ',')]
    defects: Vec<String>,
}

impl Synth {
    pub fn run(&self) -> anyhow::Result<()> {
        let (w, h) = self
            .size
            .split_once('x')
            .and_then(|(w, h)| Some((w.parse::<u32>().ok()?, h.parse::<u32>().ok()?)))
            .with_context(|| format!("--size {:?}: expected WxH, e.g. 480x320", self.size))?;
        if w < 16 || h < 16 || w > 4096 || h > 4096 || w % 2 != 0 || h % 2 != 0 {
            bail!("--size must be even sides within 16..=4096");
        }
        if let Some(n) = self.bench
            && !(1..=MAX_BENCH_SCENES).contains(&n)
        {
            bail!("--bench {n}: must be within 1..={MAX_BENCH_SCENES}");
        }
        let scenes: Vec<_> = if let Some(n) = self.bench {
            (0..n)
                .map(|i| catalog::bench_scene(self.seed, i, (w, h)))
                .collect()
        } else if self.names.is_empty() {
            catalog::BUNDLED
                .iter()
                .filter_map(|n| catalog::bundled(n, (w, h)))
                .collect()
        } else {
            self.names
                .iter()
                .map(|n| {
                    catalog::bundled(n, (w, h)).with_context(|| {
                        format!(
                            "unknown scene {n:?}; known: {}",
                            catalog::BUNDLED.join(", ")
                        )
                    })
                })
                .collect::<anyhow::Result<_>>()?
        };
        if !self.realism.is_finite() || !(0.0..=4.0).contains(&self.realism) {
            bail!("--realism must be within 0..=4");
        }
        let realism = if self.realism > 0.0 {
            let defects = if self.defects.is_empty() {
                Defect::ALL.to_vec()
            } else {
                self.defects
                    .iter()
                    .map(|d| {
                        Defect::parse(d).with_context(|| {
                            format!(
                                "unknown defect {d:?}; known: {}",
                                Defect::ALL.map(|d| d.name()).join(", ")
                            )
                        })
                    })
                    .collect::<anyhow::Result<_>>()?
            };
            Some(Realism {
                level: self.realism,
                defects,
                seed: self.seed,
            })
        } else {
            None
        };
        let bar = indicatif::ProgressBar::new(scenes.len() as u64);
        for (i, s) in scenes.iter().enumerate() {
            let dir = self.out.join(&s.name);
            let realism = realism.as_ref().map(|r| Realism {
                seed: r.seed ^ (i as u64).wrapping_mul(0x9E37_79B9),
                ..r.clone()
            });
            write_scene_with(s, &dir, realism.as_ref())
                .with_context(|| format!("writing {}", dir.display()))?;
            bar.inc(1);
        }
        bar.finish_and_clear();
        outln!("wrote {} scene(s) to {}", scenes.len(), self.out.display());
        Ok(())
    }
}
