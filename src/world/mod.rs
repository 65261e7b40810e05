//! World state and fields: the voxel grid, C-space occupancy (box dilations), exact
//! distance transforms, role rules, and the λ-free safety fields φ_obs, φ_haz (the
//! planner's cost field turns them into the metric G and the potential V).

pub mod blockers;
pub mod body;
pub mod dilation;
pub mod edt;
mod fields;
pub mod grid;
pub mod instruction;
pub mod point_buckets;
pub mod roles;
pub mod safety_fields;
pub mod unseen;
pub mod vlm;
mod voxels;
pub mod working_scene;
pub mod world_state;

pub use grid::Grid;
pub use working_scene::PixelBlocks;
pub use working_scene::WorkingScene;
pub use world_state::{WorldConfig, WorldError, WorldState, WorldTiming};
