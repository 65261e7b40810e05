//! World state and fields: the voxel grid, C-space occupancy (box dilations), exact
//! distance transforms, role rules, and the λ-free safety fields φ_obs, φ_haz (the
//! planner's cost field turns them into the metric G and the potential V).

pub mod blockers;
pub mod body;
mod config;
pub mod dilation;
pub mod edt;
mod error;
mod fields;
pub mod grid;
pub mod instruction;
pub mod point_buckets;
pub mod roles;
pub mod safety_fields;
mod scene_points;
pub mod task;
pub mod unseen;
pub mod vlm;
mod voxels;
pub mod working_scene;
pub mod world_state;

pub use blockers::Blocker;
pub use config::WorldConfig;
pub use error::WorldError;
pub use grid::Grid;
pub use point_buckets::PointBuckets;
pub use scene_points::{
    ObjectBodyPoints, goal_surface_point, object_body_points, state_above, via_surface_points,
};
pub use task::Task;
pub use working_scene::PixelBlocks;
pub use working_scene::WorkingScene;
pub use world_state::{EXTRA_POINT_LABEL, Resolved, WorldState, WorldTiming, WorldWork};
