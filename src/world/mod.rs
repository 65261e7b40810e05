//! World state and fields: the voxel grid, C-space occupancy, exact distance transforms,
//! role rules, and the constraint fields that induce the metric G and the potential V.

pub mod edt;
pub mod fields;
pub mod grid;
pub mod instruction;
pub mod roles;
pub mod vlm;
pub mod world_state;

pub use fields::{Climb, CostField};
pub use grid::Grid;
pub use world_state::{WorldConfig, WorldError, WorldState, WorldTiming};
