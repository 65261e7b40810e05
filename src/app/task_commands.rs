//! The editor's background tasks besides planning ([`TaskCommand`]): the weight sweep
//! and VLM role requests.

use bevy::prelude::*;

use super::state::{Edit, Session};
use super::sweep::Sweep;
use super::vlm_roles::VlmRoles;

/// Settings and starts of the editor's background tasks besides planning.
#[derive(Message, Clone, Debug, PartialEq)]
pub enum TaskCommand {
    /// The weight sweep: which weight, from, to, steps.
    SweepSettings {
        name: String,
        start: f32,
        stop: f32,
        steps: usize,
    },
    /// Run the sweep on the current annotation.
    RunSweep,
    /// The VLM endpoint and model for role suggestions.
    VlmEndpoint { url: String, model: String },
    /// Ask the VLM for the labels' roles.
    AskVlm,
}

/// Applies [`TaskCommand`]s (starting a sweep or a VLM request).
pub fn apply_task_commands(
    mut commands: MessageReader<TaskCommand>,
    session: Res<Session>,
    edit: Res<Edit>,
    mut sweep: ResMut<Sweep>,
    mut vlm: ResMut<VlmRoles>,
) {
    for cmd in commands.read() {
        match cmd.clone() {
            TaskCommand::SweepSettings {
                name,
                start,
                stop,
                steps,
            } => {
                sweep.name = name;
                sweep.start = start;
                sweep.stop = stop;
                sweep.steps = steps.clamp(1, 12);
            }
            TaskCommand::RunSweep => {
                if !sweep.running() {
                    sweep.start(&session, &edit);
                }
            }
            TaskCommand::VlmEndpoint { url, model } => {
                vlm.url = url;
                vlm.model = model;
            }
            TaskCommand::AskVlm => {
                if !vlm.busy() {
                    vlm.ask(&session, &edit);
                }
            }
        }
    }
}
