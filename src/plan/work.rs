//! What a plan did, counted rather than timed: voxels marked, transform cells, field cells,
//! A* expansions, refinement steps. The same inputs give the same counts on any machine
//! and under any load, so a test can hold them to a committed baseline where a timing
//! test would only measure the noise (`tests/work_counters.rs`).

use serde::{Deserialize, Serialize};

use crate::world::WorldWork;

/// The work of one [`super::Planner::plan`] call: its world build (zeros when the cached
/// world was used), its fields, its seed search and its refinement, over every grid and
/// turn it tried.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct WorkCounters {
    /// Worlds built (0: the cached one was used).
    pub worlds_built: u64,
    /// Pixels the world builds read (the blocks of a large scene, else every pixel).
    pub world_pixels: u64,
    /// Obstacle, unseen and hazard voxels the world builds marked, before the C-space
    /// dilation.
    pub voxels_marked: u64,
    /// Grid cells the world builds' distance transforms computed (a transform kept from
    /// the previous world counts none).
    pub transform_cells: u64,
    /// Points the world builds bucketed by voxel (obstacle and hazard points).
    pub points_bucketed: u64,
    /// Cells of the λ-scaled safety fields and of their coarse-cube minima computed (0
    /// while the weights they depend on are unchanged).
    pub safety_cells: u64,
    /// Cells of the cost field evaluated.
    pub field_cells: u64,
    /// A* expansions of the seeds taken (every try and leg they cost; the helper's
    /// coarse-bound try only where its result was used).
    pub expansions: u64,
    /// Refinement steps, over every rung of the control-point ladder.
    pub refine_iterations: u64,
    /// Energy and feasibility evaluations of the refinement.
    pub energy_evaluations: u64,
    /// Frames the metrics checked the body at.
    pub metric_frames: u64,
}

impl WorkCounters {
    /// The counters by name, in a fixed order (for tables and baselines).
    pub fn named(&self) -> [(&'static str, u64); 11] {
        [
            ("worlds_built", self.worlds_built),
            ("world_pixels", self.world_pixels),
            ("voxels_marked", self.voxels_marked),
            ("transform_cells", self.transform_cells),
            ("points_bucketed", self.points_bucketed),
            ("safety_cells", self.safety_cells),
            ("field_cells", self.field_cells),
            ("expansions", self.expansions),
            ("refine_iterations", self.refine_iterations),
            ("energy_evaluations", self.energy_evaluations),
            ("metric_frames", self.metric_frames),
        ]
    }

    /// Adds `other`'s counts to these.
    pub fn add(&mut self, other: &WorkCounters) {
        self.worlds_built += other.worlds_built;
        self.world_pixels += other.world_pixels;
        self.voxels_marked += other.voxels_marked;
        self.transform_cells += other.transform_cells;
        self.points_bucketed += other.points_bucketed;
        self.safety_cells += other.safety_cells;
        self.field_cells += other.field_cells;
        self.expansions += other.expansions;
        self.refine_iterations += other.refine_iterations;
        self.energy_evaluations += other.energy_evaluations;
        self.metric_frames += other.metric_frames;
    }
}

/// A world build's counts as plan counters (one world built).
pub fn of_world(work: &WorldWork) -> WorkCounters {
    WorkCounters {
        worlds_built: 1,
        world_pixels: work.pixels,
        voxels_marked: work.voxels_marked,
        transform_cells: work.transform_cells,
        points_bucketed: work.points_bucketed,
        ..Default::default()
    }
}

/// A counter of `current` that grew past `baseline` by more than `tolerance` (a
/// fraction: 0.1 is 10 %).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Growth {
    pub counter: &'static str,
    pub baseline: u64,
    pub current: u64,
}

impl std::fmt::Display for Growth {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let pct = if self.baseline == 0 {
            f64::INFINITY
        } else {
            (self.current as f64 / self.baseline as f64 - 1.0) * 100.0
        };
        write!(
            f,
            "{}: {} → {} (+{pct:.0} %)",
            self.counter, self.baseline, self.current
        )
    }
}

/// The counters of `current` that grew by more than `tolerance` over `baseline`. A
/// counter that was 0 may grow to 1 (a world built where none was is a change the
/// `worlds_built` count itself shows; any more is growth).
pub fn growth(baseline: &WorkCounters, current: &WorkCounters, tolerance: f64) -> Vec<Growth> {
    baseline
        .named()
        .into_iter()
        .zip(current.named())
        .filter(|((_, b), (_, c))| *c as f64 > (*b as f64 * (1.0 + tolerance)).max(*b as f64 + 1.0))
        .map(|((counter, baseline), (_, current))| Growth {
            counter,
            baseline,
            current,
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn growth_past_the_tolerance_is_reported_and_within_it_is_not() {
        let base = WorkCounters {
            expansions: 8000,
            field_cells: 172_800,
            refine_iterations: 40,
            ..Default::default()
        };
        let mut now = base;
        now.expansions = 8799; // +9.99 %
        now.field_cells = 100_000; // shrank
        assert!(growth(&base, &now, 0.10).is_empty());
        now.expansions = 8801; // +10.01 %
        now.refine_iterations = 41;
        let g = growth(&base, &now, 0.10);
        assert_eq!(g.len(), 1, "{g:?}");
        assert_eq!(g[0].counter, "expansions");
        assert_eq!(g[0].to_string(), "expansions: 8000 → 8801 (+10 %)");
        // From nothing, one is no growth, two is.
        now = base;
        now.worlds_built = 1;
        assert!(growth(&base, &now, 0.10).is_empty());
        now.worlds_built = 2;
        assert_eq!(growth(&base, &now, 0.10).len(), 1);
    }
}
