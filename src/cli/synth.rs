//! `optiworld synth`.

use std::path::PathBuf;

use anyhow::{Context as _, bail};
use clap::Parser;

use optiworld::synth::{catalog, write_scene};

/// Generate synthetic scenes with the built-in ray caster: the bundled scenes by name
/// (default: all six into ./scenes), or a seeded benchmark set with --bench N.
#[derive(Parser, Debug)]
pub struct Synth {
    /// Bundled scene names (teaser, outlet, chair, clutter, shelf, droid); all when empty.
    names: Vec<String>,
    /// Output folder (one sub-folder per scene).
    #[arg(long, default_value = "scenes")]
    out: PathBuf,
    /// Make a benchmark set of N varied scenes instead.
    #[arg(long, value_name = "N")]
    bench: Option<usize>,
    /// Seed of the benchmark set.
    #[arg(long, default_value_t = 7)]
    seed: u64,
    /// Render size WxH.
    #[arg(long, default_value = "480x320")]
    size: String,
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
        let bar = indicatif::ProgressBar::new(scenes.len() as u64);
        for s in &scenes {
            let dir = self.out.join(&s.name);
            write_scene(s, &dir).with_context(|| format!("writing {}", dir.display()))?;
            bar.inc(1);
        }
        bar.finish_and_clear();
        println!("wrote {} scene(s) to {}", scenes.len(), self.out.display());
        Ok(())
    }
}
