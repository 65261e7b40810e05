//! # OptiWorld Studio
//!
//! Optimal control for video world generation (the OptiWorld paper, §4): from a first
//! frame's metric point map, segmentation and object roles, build a world state; turn
//! goal, safety and efficiency into a Riemannian metric G(q) and a potential V(q) on a
//! voxel grid; find a seed path with A*; refine it as a smooth curve; resample it into
//! 49 frame positions; render that motion as the tracking video that Diffusion as Shader
//! (DaS) takes as its condition.
//!
//! ## Data flow
//!
//! ```text
//! scene  (inputs: point map, image, labels, annotation)          §4.3, app. "Understanding"
//!   → world (voxel grid, C-space occupancy, EDTs, fields φ)      app. "Constraint fields"
//!   → plan  (G, V; A* seed Eq. c_ij; refinement Eq. E(τ);         §4.4, app. "Planning"
//!            time law → τ*; metrics)                              app. "Metric details"
//!   → export (DaS tracking video, DaS dataset, Rerun recording)   §4.5, app. "Generation"
//! ```
//!
//! `app` (the Bevy editor and its headless twin, feature `viewer`) and the CLI sit on
//! top and call the same functions; nothing in the core names Bevy.

pub mod contain;
pub mod editing;
pub mod export;
pub mod files;
pub mod fuzzing;
pub mod http;
pub mod invalid;
pub mod math;
pub mod parallel;
pub mod paths;
pub mod plan;
pub mod scene;
pub mod scratch;
pub mod synth;
pub mod tracks;
pub mod wide;
pub mod world;

#[cfg(feature = "viewer")]
pub mod app;

pub use plan::{Plan, PlanOutcome, PlanRequest, Planner, Variant, Weights};
pub use scene::{Annotation, Scene, SceneError};
pub use world::{WorldConfig, WorldState};
