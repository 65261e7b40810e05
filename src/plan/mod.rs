//! The planning stage: variants and weights, the A* seed, continuous refinement, the time
//! law and the metrics, tied together by [`Planner`].

pub mod astar;
pub mod coarse_bound;
pub mod cost_field;
pub mod metrics;
pub mod planner;
pub mod refine;
pub mod time_law;
// Weights and variants are part of the annotation file format: they live in `scene`
// (below `world`), re-exported here where the planner's users look for them.
pub use crate::scene::{variant, weights};

pub use cost_field::{Climb, CostField};
pub use metrics::Metrics;
pub use planner::{NoPlan, Plan, PlanOutcome, PlanRequest, PlanStatus, PlanTiming, Planner};
pub use variant::Variant;
pub use weights::Weights;
