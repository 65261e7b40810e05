//! The order of the editor's systems within a frame: Input → Commands → Plan →
//! Visualise (the egui panels run in egui's own pass).

use bevy::prelude::*;

/// System order within a frame.
#[derive(SystemSet, Debug, Clone, PartialEq, Eq, Hash)]
pub enum EditorSystems {
    Input,
    Commands,
    Plan,
    Visualise,
}
