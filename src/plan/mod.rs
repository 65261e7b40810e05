//! The planning stage: variants and weights, the A* seed, continuous refinement, the time
//! law and the metrics, tied together by [`Planner`].

pub mod astar;
pub mod metrics;
pub mod planner;
pub mod refine;
pub mod time_law;
pub mod variant;
pub mod weights;

pub use metrics::Metrics;
pub use planner::{NoPlan, Plan, PlanOutcome, PlanRequest, PlanStatus, PlanTiming, Planner};
pub use variant::Variant;
pub use weights::Weights;
