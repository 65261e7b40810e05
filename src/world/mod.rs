//! World state and fields: the voxel grid, C-space occupancy (box dilations), exact
//! distance transforms, role rules, and the λ-free safety fields φ_obs, φ_haz (the
//! planner's cost field turns them into the metric G and the potential V).

pub mod body;
pub mod dilation;
pub mod edt;
pub mod grid;
pub mod instruction;
pub mod roles;
pub mod safety_fields;
pub mod unseen;
pub mod vlm;
pub mod working_scene;
pub mod world_state;

pub use grid::Grid;
pub use working_scene::WorkingScene;
pub use world_state::{PixelBlocks, WorldConfig, WorldError, WorldState, WorldTiming};
