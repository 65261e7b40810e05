//! `optiworld weights`.

use clap::Parser;

/// Prints the table of the planner's weights and parameters (what `--set NAME=VALUE`,
/// `annotation.json`'s `weights` and the editor's sliders take): name, symbol, default,
/// unit, accepted values and meaning.
#[derive(Parser, Debug)]
pub struct WeightsCmd {}

impl WeightsCmd {
    pub fn run(&self) -> anyhow::Result<()> {
        out!("{}", optiworld::scene::weights::markdown_table());
        Ok(())
    }
}
