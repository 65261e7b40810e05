//! The planning stage: variants and weights, the A* seed, continuous refinement, the time
//! law and the metrics, tied together by [`Planner`].

pub mod astar;
pub mod coarse_bound;
pub mod cost_field;
pub mod cube_minima;
mod heuristic;
mod instruction_notes;
pub mod metrics;
pub mod neighbourhood;
pub mod orientation;
pub mod outcome;
pub mod plan_file;
pub mod planner;
pub mod refine;
pub mod resting;
pub mod risk;
pub mod risk_of_plan;
mod robust;
pub mod route_sketch;
mod seed_search;
pub mod so3;
pub mod time_law;
pub mod via_points;
pub mod work;
// Weights and variants are part of the annotation file format: they live in `scene`
// (below `world`), re-exported here where the planner's users look for them.
pub use crate::scene::{variant, weights};

pub use cost_field::{Climb, CostField};
pub use metrics::Metrics;
pub use outcome::{NoPlan, PlanOutcome};
pub use plan_file::{Plan, PlanStatus, PlanTiming};
pub use planner::{PlanRequest, Planner};
pub use variant::Variant;
pub use via_points::ViaPassage;
pub use weights::Weights;
pub use work::WorkCounters;
