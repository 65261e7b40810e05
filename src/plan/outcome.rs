//! What planning answers: a plan, or why there is none ([`NoPlan`]: an outcome, not an
//! error).

use serde::Serialize;

use super::metrics::HAZARD_CLEARANCE_M;
use super::plan_file::Plan;

/// Why no plan exists. "No path" is an outcome, not an error.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub enum NoPlan {
    /// The object's start is inside an obstacle (no free state within the repair
    /// radius); `blockers` says what overlaps it.
    StartInObstacle {
        radius_m: f32,
        blockers: String,
        /// No point overlaps the body: only the grid's one-voxel conservatism blocks it.
        grid_only: bool,
    },
    /// The goal (object resting on the chosen surface) collides with an obstacle.
    GoalInObstacle {
        radius_m: f32,
        blockers: String,
        grid_only: bool,
    },
    /// A via-point (the object's state there) collides with an obstacle, with no free
    /// state within the repair radius.
    ViaInObstacle {
        index: usize,
        radius_m: f32,
        blockers: String,
        grid_only: bool,
    },
    /// The object would touch a hazard at a via-point, with no hazard-free state within
    /// the repair radius.
    ViaInHazard {
        index: usize,
        radius_m: f32,
        clearance_m: f32,
        risk: f32,
    },
    /// A via-point lies outside the planning workspace around start and goal.
    ViaOutside { index: usize },
    /// No free way leads to a via-point from the one before it (or from the start).
    ViaUnreachable { index: usize },
}

impl NoPlan {
    /// Whether only the grid's conservatism blocks the plan (a finer grid may not).
    pub fn grid_only(&self) -> bool {
        match self {
            NoPlan::StartInObstacle { grid_only, .. }
            | NoPlan::GoalInObstacle { grid_only, .. }
            | NoPlan::ViaInObstacle { grid_only, .. } => *grid_only,
            NoPlan::ViaOutside { .. }
            | NoPlan::ViaUnreachable { .. }
            | NoPlan::ViaInHazard { .. } => false,
        }
    }
}

impl std::fmt::Display for NoPlan {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            NoPlan::StartInObstacle {
                radius_m, blockers, ..
            } => write!(
                f,
                "the object's start is inside an obstacle, with no free state within {:.0} cm: \
                 {blockers}; erase those points with the brush, fix the label's role or the \
                 object mask, or check the up direction",
                radius_m * 100.0
            ),
            NoPlan::GoalInObstacle {
                radius_m, blockers, ..
            } => write!(
                f,
                "the goal is inside an obstacle, with no free state within {:.0} cm: {blockers}; \
                 the object does not fit there: pick another surface point",
                radius_m * 100.0
            ),
            NoPlan::ViaInObstacle {
                index,
                radius_m,
                blockers,
                ..
            } => write!(
                f,
                "via-point {} is inside an obstacle, with no free state within {:.0} cm: \
                 {blockers}; raise it, move it, or delete it",
                index + 1,
                radius_m * 100.0
            ),
            NoPlan::ViaInHazard {
                index,
                radius_m,
                clearance_m,
                risk,
            } => write!(
                f,
                "via-point {} puts the object {:.1} cm from a hazard (risk {risk:.2}), with no \
                 state {:.0} cm clear of it within {:.0} cm; move it away from the hazard, \
                 raise it, or delete it",
                index + 1,
                clearance_m * 100.0,
                HAZARD_CLEARANCE_M * 100.0,
                radius_m * 100.0
            ),
            NoPlan::ViaOutside { index } => write!(
                f,
                "via-point {} lies outside the workspace around the start and the goal; move \
                 it closer to them",
                index + 1
            ),
            NoPlan::ViaUnreachable { index } => write!(
                f,
                "no free way leads to via-point {}{}; move it or delete it",
                index + 1,
                if *index == 0 {
                    " from the start".to_string()
                } else {
                    format!(" from via-point {index}")
                }
            ),
        }
    }
}

/// Result of planning.
#[derive(Clone, Debug, PartialEq)]
pub enum PlanOutcome {
    Planned(Box<Plan>),
    NoPlan(NoPlan),
}

impl PlanOutcome {
    /// The plan, if any.
    pub fn plan(&self) -> Option<&Plan> {
        match self {
            PlanOutcome::Planned(p) => Some(p),
            PlanOutcome::NoPlan(_) => None,
        }
    }
}
