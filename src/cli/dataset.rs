//! `optiworld dataset cases|run|merge|status`: sharded batch runs for clusters.

use std::io::IsTerminal as _;
use std::path::PathBuf;
use std::time::Instant;

use anyhow::Context as _;
use clap::{Parser, Subcommand};

use optiworld::export::batch;
use optiworld::files::{Input, check_output_file};
use optiworld::scene::weights::WeightSweep;

use super::bench::collect_scenes;
use super::common::DasArgs;

#[derive(Subcommand, Debug)]
pub enum Dataset {
    /// Expand scenes × goals × variants × sweep values into cases.jsonl (stable ids).
    Cases(Cases),
    /// Run the cases of one shard into DIR/cases/<id>/ (resumable; failures recorded in
    /// DIR/failures/). Exit code 0: every case done; 2: some cases failed; 1: an error.
    Run(Run),
    /// Check every case is complete and write labels.jsonl and the DaS layout.
    Merge(Merge),
    /// Done / failed / missing counts, per shard.
    Status(Status),
}

impl Dataset {
    pub fn run(&self) -> anyhow::Result<()> {
        match self {
            Dataset::Cases(c) => c.run(),
            Dataset::Run(c) => c.run(),
            Dataset::Merge(c) => c.run(),
            Dataset::Status(c) => c.run(),
        }
    }
}

#[derive(Parser, Debug)]
pub struct Cases {
    /// Scene folders or folders of scenes.
    scenes: Vec<PathBuf>,
    /// Variants (comma-separated).
    #[arg(long, default_value = "full", value_delimiter = ',', value_parser = super::common::variant_value())]
    variants: Vec<optiworld::plan::Variant>,
    /// `annotation` (the first annotated goal) or `all` (every annotated goal).
    #[arg(long, default_value = "annotation", value_parser = ["annotation", "all"])]
    goals: String,
    /// A weight sweep NAME=A:B:N (repeatable; the product of all sweeps; at most 1000000
    /// cases in all).
    #[arg(long = "sweep", value_name = "NAME=A:B:N")]
    sweeps: Vec<String>,
    #[arg(long)]
    out: PathBuf,
}

impl Cases {
    fn run(&self) -> anyhow::Result<()> {
        let scenes = collect_scenes(&self.scenes)?;
        let variants = self.variants.clone();
        let sweeps: Vec<WeightSweep> = self
            .sweeps
            .iter()
            .map(|s| WeightSweep::parse(s).map_err(anyhow::Error::msg))
            .collect::<anyhow::Result<_>>()?;
        // Every value as the cases will apply it (a count must be whole).
        for s in &sweeps {
            for v in &s.values {
                optiworld::Weights::default()
                    .set_from_str(&format!("{}={v}", s.name))
                    .with_context(|| format!("--sweep {}", s.name))?;
            }
        }
        let inputs: Vec<_> = scenes.iter().map(|d| Input::Folder(d)).collect();
        check_output_file("--out", &self.out, &inputs)?;
        let cases = batch::expand(&scenes, &variants, self.goals == "all", &sweeps)?;
        batch::write_cases(&self.out, &cases)?;
        outln!("wrote {} cases to {}", cases.len(), self.out.display());
        Ok(())
    }
}

#[derive(Parser, Debug)]
pub struct Run {
    /// The case list (from `dataset cases`).
    cases: PathBuf,
    #[arg(long)]
    out: PathBuf,
    /// Shard I/N; default from SLURM_ARRAY_TASK_ID/COUNT or JOB_COMPLETION_INDEX with
    /// --shard-count / OPTIWORLD_SHARD_COUNT, else 0/1.
    #[arg(long)]
    shard: Option<String>,
    /// Shard count for Kubernetes Indexed Jobs (JOB_COMPLETION_INDEX).
    #[arg(long)]
    shard_count: Option<usize>,
    /// Also write the DaS inputs of each case.
    #[arg(long)]
    das: bool,
    #[command(flatten)]
    das_style: DasArgs,
    /// Worker threads (default: the machine's cores).
    #[arg(long)]
    jobs: Option<usize>,
}

impl Run {
    fn run(&self) -> anyhow::Result<()> {
        let all = batch::read_cases(&self.cases)?;
        let (i, n) = match &self.shard {
            Some(s) => batch::parse_shard(s).map_err(anyhow::Error::msg)?,
            None => batch::shard_from_env(self.shard_count).map_err(anyhow::Error::msg)?,
        };
        batch::check_run(&all, &self.out)?;
        std::fs::create_dir_all(&self.out)
            .with_context(|| format!("cannot create {}", self.out.display()))?;
        // The case list travels with the run (merge reads it); a different list for the
        // same folder is refused.
        let copy = self.out.join("cases.jsonl");
        if copy.exists() {
            let existing = batch::read_cases(&copy)
                .with_context(|| format!("{} is not this run's case list", copy.display()))?;
            if existing != all {
                anyhow::bail!(
                    "{} holds another case list; use a fresh --out",
                    copy.display()
                );
            }
        } else {
            batch::write_cases(&copy, &all)?;
        }
        let cases = batch::shard(&all, i, n);
        let style = self.das_style.options(None)?;
        let jobs = self
            .jobs
            .unwrap_or_else(optiworld::parallel::cores)
            .clamp(1, 256);
        let t = Instant::now();
        let terminal = std::io::stderr().is_terminal();
        let bar = indicatif::ProgressBar::new(cases.len() as u64);
        if terminal {
            bar.set_style(
                indicatif::ProgressStyle::with_template(
                    "{bar:40} {pos}/{len} cases  {per_sec}  eta {eta}",
                )
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
            );
        } else {
            bar.set_draw_target(indicatif::ProgressDrawTarget::hidden());
        }
        let step = (cases.len() / 20).max(1);
        let progress = |k: usize, total: usize| {
            bar.set_position(k as u64);
            if !terminal && (k.is_multiple_of(step) || k == total) {
                let s = t.elapsed().as_secs_f64();
                eprintln!(
                    "shard {i}/{n}: {k}/{total} cases, {:.2} cases/s",
                    k as f64 / s.max(1e-9)
                );
            }
        };
        let summary = batch::run(&cases, &self.out, self.das, &style, jobs, &progress)?;
        bar.finish_and_clear();
        // Each failure by its case id, for a cluster job's log.
        for (id, why) in &summary.failures {
            eprintln!("shard {i}/{n}: case {id} failed: {why}");
        }
        let failed = summary.failed;
        let s = t.elapsed().as_secs_f64();
        outln!(
            "shard {i}/{n}: {} done, {} already complete, {} failed in {s:.1} s ({:.2} cases/s, {jobs} jobs)",
            summary.done,
            summary.skipped,
            summary.failed,
            summary.done as f64 / s.max(1e-9)
        );
        if failed > 0 {
            return Err(crate::cli::CasesFailed {
                failed,
                total: cases.len(),
                record: self.out.join("failures"),
            }
            .into());
        }
        Ok(())
    }
}

#[derive(Parser, Debug)]
pub struct Merge {
    /// The run folder.
    dir: PathBuf,
}

impl Merge {
    fn run(&self) -> anyhow::Result<()> {
        let cases = batch::read_cases(&self.dir.join("cases.jsonl"))?;
        let n = batch::merge(&cases, &self.dir).map_err(anyhow::Error::msg)?;
        outln!("merged {n} cases into {}", self.dir.display());
        Ok(())
    }
}

#[derive(Parser, Debug)]
pub struct Status {
    /// The run folder.
    dir: PathBuf,
    /// Shards to report (default 1: the whole list; at most 100000).
    #[arg(long, default_value_t = 1)]
    shards: usize,
}

impl Status {
    fn run(&self) -> anyhow::Result<()> {
        if !(1..=batch::MAX_SHARDS).contains(&self.shards) {
            anyhow::bail!(
                "--shards {}: must be within 1..={}",
                self.shards,
                batch::MAX_SHARDS
            );
        }
        let cases = batch::read_cases(&self.dir.join("cases.jsonl"))?;
        // One pass over the cases, counted into their shards (k mod N).
        let mut rows = vec![[0usize; 4]; self.shards.min(cases.len()).max(1)];
        let (done, failed, _) = batch::status(&cases, &self.dir);
        let (done, failed): (std::collections::HashSet<_>, std::collections::HashSet<_>) =
            (done.into_iter().collect(), failed.into_iter().collect());
        for (k, c) in cases.iter().enumerate() {
            let row = &mut rows[k % self.shards];
            row[0] += 1;
            let col = if done.contains(&c.id) {
                1
            } else if failed.contains(&c.id) {
                2
            } else {
                3
            };
            row[col] += 1;
        }
        outln!("| shard | cases | done | failed | missing |\n|---|---|---|---|---|");
        for i in 0..self.shards {
            // Shards past the list's length hold no cases: one line says so.
            if i >= rows.len() {
                outln!(
                    "| {i}..{}/{} | 0 | 0 | 0 | 0 |",
                    self.shards - 1,
                    self.shards
                );
                break;
            }
            let [n, d, f, m] = rows[i];
            outln!("| {i}/{} | {n} | {d} | {f} | {m} |", self.shards);
        }
        let debris = batch::leftovers(&self.dir);
        if !debris.is_empty() {
            outln!(
                "{} temporary file(s) left by killed shards (e.g. {}); `dataset merge` removes them",
                debris.len(),
                debris[0].display()
            );
        }
        Ok(())
    }
}
