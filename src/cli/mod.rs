//! Subcommands, one file each. Each is a `clap::Parser` whose doc comments are its `--help`.

/// `println!` that returns the write's error (`?`) instead of panicking: a closed pipe
/// (`optiworld inspect … | head`) ends the command quietly (see `main`).
macro_rules! outln {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        writeln!(std::io::stdout().lock(), $($arg)*)?
    }};
}

/// `print!` as [`outln!`] (with a flush, as the output may be a partial line).
macro_rules! out {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let mut stdout = std::io::stdout().lock();
        write!(stdout, $($arg)*)?;
        stdout.flush()?
    }};
}

mod bench;
mod common;
mod counterfactual;
mod dataset;
mod edit_video;
mod evaluate;
mod export;
mod import;
mod inspect;
mod label;
mod plan;
mod synth;
#[cfg(feature = "viewer")]
mod view;
mod weights;

use clap::{Parser, Subcommand};

/// A batch command finished but some of its cases failed (exit code 2; each failure is
/// recorded where the command says).
#[derive(Debug, thiserror::Error)]
#[error("{failed} of {total} cases failed; see {}", record.display())]
pub struct CasesFailed {
    pub failed: usize,
    pub total: usize,
    pub record: std::path::PathBuf,
}

/// A plan that does not reach the goal, not asked for with `--allow-partial` (exit code
/// 3: the command did its work, but the motion is not what was asked).
#[derive(Debug, thiserror::Error)]
#[error(
    "{why}{}; pass --allow-partial to accept such a plan",
    match written { Some(p) => format!(", written to {} for inspection", p.display()), None => String::new() }
)]
pub struct PartialPlan {
    /// [`optiworld::Plan::unreached`].
    pub why: String,
    pub written: Option<std::path::PathBuf>,
}

/// OptiWorld Studio: plan physically preferable object motion for video generation, and
/// export it as Diffusion-as-Shader inputs. Without a subcommand, opens the editor on the
/// bundled teaser scene.
#[derive(Parser, Debug)]
#[command(name = "optiworld", version, about, long_about = None)]
pub struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Print a scene's size, points, intrinsics, labels and annotation.
    Inspect(inspect::Inspect),
    /// Generate synthetic scenes (the bundled ones, or a seeded benchmark set).
    Synth(synth::Synth),
    /// Turn other tools' outputs into a scene folder (RGB-D frames).
    #[command(subcommand)]
    Import(import::Import),
    /// Label a frame from its geometry: segment a click, propose supports and objects,
    /// rename, delete, merge, list.
    Label(label::Label),
    /// Plan the object's motion on a scene and print its metrics.
    Plan(plan::PlanCmd),
    /// List the planner's weights and parameters: defaults, units, accepted values.
    Weights(weights::WeightsCmd),
    /// Run every variant on every scene (ablation table) or time re-planning.
    Bench(bench::Bench),
    /// One scene, many plans: other goals, a weight sweep or variants, labelled.
    Counterfactual(counterfactual::Counterfactual),
    /// Improve the object motion of a source video from its SpatialTrackerV2 3D tracks.
    EditVideo(edit_video::EditVideo),
    /// Score a generated video from its SpatialTrackerV2 tracks, as the paper does.
    Evaluate(evaluate::Evaluate),
    /// Score many generated videos (a JSONL manifest) into the paper's table.
    EvaluateBench(evaluate::EvaluateBench),
    /// Sharded dataset runs for clusters: cases → run (per shard) → merge; status.
    #[command(subcommand)]
    Dataset(dataset::Dataset),
    /// Export DaS inputs (one plan, or a dataset of many).
    #[command(subcommand)]
    Export(export::Export),
    /// Open the interactive editor on a scene, a MoGe folder, or a folder of scenes.
    #[cfg(feature = "viewer")]
    View(view::View),
    /// Run the editor windowless with a script (screenshots, plans, exports).
    #[cfg(feature = "viewer")]
    Headless(view::Headless),
}

impl Cli {
    /// Whether the command starts the graphics stack (the editor or its headless twin).
    pub fn needs_graphics(&self) -> bool {
        match &self.command {
            None => true,
            #[cfg(feature = "viewer")]
            Some(Command::View(_) | Command::Headless(_)) => true,
            Some(_) => false,
        }
    }

    /// Runs the chosen subcommand.
    pub fn run(&self) -> anyhow::Result<()> {
        // A command that reads one scene and its companions (tracks, a video) decodes
        // them all against one budget; commands that go through scene after scene (and
        // the editor) hold one at a time, each against its own (`Scene::load`).
        let _budget = matches!(
            &self.command,
            Some(
                Command::Inspect(_)
                    | Command::Import(_)
                    | Command::Label(_)
                    | Command::Plan(_)
                    | Command::EditVideo(_)
                    | Command::Evaluate(_)
                    | Command::Export(export::Export::Das(_))
            )
        )
        .then(optiworld::scene::limits::DecodeScope::begin);
        match &self.command {
            Some(Command::Inspect(c)) => c.run(),
            Some(Command::Synth(c)) => c.run(),
            Some(Command::Import(c)) => c.run(),
            Some(Command::Label(c)) => c.run(),
            Some(Command::Plan(c)) => c.run(),
            Some(Command::Weights(c)) => c.run(),
            Some(Command::Bench(c)) => c.run(),
            Some(Command::Export(c)) => c.run(),
            Some(Command::Counterfactual(c)) => c.run(),
            Some(Command::EditVideo(c)) => c.run(),
            Some(Command::Evaluate(c)) => c.run(),
            Some(Command::Dataset(c)) => c.run(),
            Some(Command::EvaluateBench(c)) => c.run(),
            #[cfg(feature = "viewer")]
            Some(Command::View(c)) => c.run(),
            #[cfg(feature = "viewer")]
            Some(Command::Headless(c)) => c.run(),
            None => default_action(),
        }
    }
}

#[cfg(feature = "viewer")]
fn default_action() -> anyhow::Result<()> {
    view::View::default_scene().run()
}

#[cfg(not(feature = "viewer"))]
fn default_action() -> anyhow::Result<()> {
    anyhow::bail!("this build has no editor (feature `viewer` is off); see `optiworld --help`")
}
