//! The plan: the frame trajectory τ* with its seed, curve, metrics and timings, and its
//! file `plan.json` (written atomically, every value checked when read).

use serde::{Deserialize, Serialize};

use super::metrics::Metrics;
use super::refine::EnergyTerms;
use super::variant::Variant;
use super::weights::Weights;
use crate::invalid::InvalidValue;
use crate::math::Vec3;

/// Current `plan.json` version.
pub const PLAN_VERSION: u32 = 1;

/// Whether the plan ends in the goal set.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PlanStatus {
    /// The path ends inside G(g).
    Reached,
    /// The goal is unreachable; the path ends at the closest reachable state.
    Closest,
}

/// Timings of one plan, milliseconds.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct PlanTiming {
    /// World build (0 when the cached world was reused).
    #[serde(alias = "world")]
    pub world_ms: f64,
    #[serde(alias = "fields")]
    pub fields_ms: f64,
    #[serde(alias = "seed")]
    pub seed_ms: f64,
    #[serde(alias = "refine")]
    pub refine_ms: f64,
    /// Time law, metrics and output conversion.
    #[serde(alias = "resample")]
    pub resample_ms: f64,
    #[serde(alias = "total")]
    pub total_ms: f64,
    /// The violation-probability estimate after the plan (0 where none was made; not
    /// in `total_ms`).
    pub risk_ms: f64,
}

/// A plan: the `plan.json` document. Points are in the scene frame, metres.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Plan {
    pub version: u32,
    pub scene: String,
    pub variant: Variant,
    /// Weights as used (after the variant).
    pub weights: Weights,
    pub goal_index: usize,
    pub status: PlanStatus,
    /// T frame positions of the object's centroid.
    pub frames: Vec<[f32; 3]>,
    /// The A* seed as points (start, voxel centres, goal).
    pub seed: Vec<[f32; 3]>,
    /// The refined curve, densely sampled.
    pub curve: Vec<[f32; 3]>,
    pub control_points: Vec<[f32; 3]>,
    /// Object label id, start centroid, goal centroid, goal surface point.
    pub object: u16,
    pub start: [f32; 3],
    pub goal: [f32; 3],
    pub goal_surface: [f32; 3],
    /// Gravity up (scene frame).
    pub up: [f32; 3],
    pub metrics: Metrics,
    /// Total energy after each accepted refinement step.
    pub energy_trace: Vec<f32>,
    pub energy_terms: EnergyTerms,
    pub expansions: usize,
    pub refine_iterations: usize,
    /// The via-points in order, as planned through (absent without via-points).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub vias: Vec<ViaPassage>,
    /// How the plan followed its sketched route (absent without one).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub route: Option<RouteReport>,
    /// The object's orientation at each frame, row-major 3×3 rotations in the scene
    /// frame about its centroid: a point p of the object in the first frame is at
    /// R_t (p − start) + frames[t] in frame t. Absent when the object does not turn.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub rotations: Vec<[[f32; 3]; 3]>,
    /// How the turn was planned (absent when the object does not turn).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub turn: Option<TurnReport>,
    /// Notes for the user (goal moved off an obstacle, refinement skipped, …).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub notes: Vec<String>,
    /// The probability that the motion violates in the true world, over worlds sampled
    /// from the perception model (absent where it was not estimated).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub risk: Option<super::risk::Risk>,
    /// Informational: a plan without timings (stripped for comparison) still loads.
    #[serde(default)]
    pub timing_ms: PlanTiming,
    /// Voxel counts of the grid.
    pub grid_dims: [usize; 3],
    pub cell_m: f32,
}

/// One via-point of a plan: the object's centroid there (scene frame) and how far the
/// planned curve passes from it.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ViaPassage {
    pub state: [f32; 3],
    pub distance_m: f32,
}

/// How a plan turns the object.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct TurnReport {
    /// The rotation the object ends in (scene frame, row-major), after the upright limit.
    pub goal_rotation: [[f32; 3]; 3],
    /// When the turn is made, fractions of the motion's duration.
    pub window: super::orientation::TurnWindow,
    /// The object carries liquid and was held upright: the tilt limit, degrees.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub upright_limit_deg: Option<f32>,
}

/// How a plan followed its sketch.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RouteReport {
    /// The sketch lifted into the world (object centroid, scene frame).
    pub lifted: Vec<[f32; 3]>,
    /// Whether each lifted point is safe.
    pub safe: Vec<bool>,
    /// Mean distance from the safe lifted points to the plan's curve, metres.
    pub mean_distance_safe_m: f32,
    /// Mean distance from every lifted point to the curve, metres.
    pub mean_distance_m: f32,
}

/// The most points one list of a plan file may hold (frames, seed, curve, control
/// points); the planner writes a few thousand at most.
pub const MAX_PLAN_POINTS: usize = 1_000_000;

/// Whether `r` is a rotation: finite, orthonormal and of determinant 1 (within 10⁻³).
pub fn is_rotation(r: &[[f32; 3]; 3]) -> bool {
    let m = crate::math::Mat3::from_fn(|i, j| r[i][j]);
    m.iter().all(|c| c.is_finite())
        && (m.transpose() * m - crate::math::Mat3::identity())
            .abs()
            .max()
            < 1e-3
        && (m.determinant() - 1.0).abs() < 1e-3
}

/// A 3×3 matrix as rows.
pub fn rows(m: &crate::math::Mat3) -> [[f32; 3]; 3] {
    [0, 1, 2].map(|i| [m[(i, 0)], m[(i, 1)], m[(i, 2)]])
}

/// Rows as a 3×3 matrix.
pub fn from_rows(r: &[[f32; 3]; 3]) -> crate::math::Mat3 {
    crate::math::Mat3::from_fn(|i, j| r[i][j])
}

impl Plan {
    /// The object's rotation at each frame (scene frame): the identity throughout when
    /// it does not turn.
    pub fn frame_rotations(&self) -> Vec<crate::math::Mat3> {
        if self.rotations.is_empty() {
            vec![crate::math::Mat3::identity(); self.frames.len()]
        } else {
            self.rotations.iter().map(from_rows).collect()
        }
    }

    /// Why the plan is not what was asked, when it does not reach the goal (status
    /// closest): where it ends. Batch runs record it as the case's failure; `plan` exits
    /// with it unless partial plans are allowed.
    pub fn unreached(&self) -> Option<String> {
        (self.status != PlanStatus::Reached).then(|| {
            format!(
                "the plan does not reach the goal: it ends {:.1} cm from it (status closest)",
                self.metrics.goal_error * 100.0
            )
        })
    }

    /// Frame positions as vectors.
    pub fn frame_points(&self) -> Vec<Vec3> {
        self.frames.iter().map(|p| crate::math::vec3(*p)).collect()
    }

    /// Writes `plan.json` atomically.
    pub fn save(&self, path: &std::path::Path) -> Result<(), crate::scene::SceneError> {
        let text = serde_json::to_string_pretty(self).map_err(|e| {
            crate::scene::SceneError::format(path, format!("cannot serialise: {e}"))
        })?;
        crate::files::write_atomic(path, text.as_bytes()).map_err(Into::into)
    }

    /// Reads a `plan.json` and checks every value it holds ([`Plan::validate`]), as an
    /// annotation is checked: a plan file comes from outside like any other.
    pub fn load(path: &std::path::Path) -> Result<Plan, crate::scene::SceneError> {
        use crate::scene::SceneError;
        let text = crate::files::read_text(path).map_err(|e| SceneError::io(path, e))?;
        let plan: Plan =
            serde_json::from_str(&text).map_err(|e| SceneError::json(path, "plan", e))?;
        plan.validate()
            .map_err(|why| SceneError::invalid(path, why))?;
        Ok(plan)
    }

    /// Checks what a plan file may hold: weights in range (the annotation's rules), at
    /// most [`MAX_PLAN_POINTS`] points per list, every point finite and within
    /// [`crate::scene::annotation::MAX_COORDINATE_M`] of the camera, a unit-length `up`.
    pub fn validate(&self) -> Result<(), InvalidValue> {
        self.weights
            .validate()
            .map_err(|e| InvalidValue::new("weights", e.to_string()))?;
        if self.frames.len() < 2 {
            return Err(InvalidValue::new(
                "frames",
                format!("{} frame positions, at least 2 needed", self.frames.len()),
            ));
        }
        self.validate_points()?;
        self.validate_vias_and_route()?;
        self.validate_rotations()?;
        let n = (self.up[0].powi(2) + self.up[1].powi(2) + self.up[2].powi(2)).sqrt();
        if !(n.is_finite() && (n - 1.0).abs() < 1e-2) {
            return Err(InvalidValue::new(
                "up",
                format!("{:?} is not a unit vector", self.up),
            ));
        }
        if !(self.cell_m.is_finite() && self.cell_m >= 0.0) {
            return Err(InvalidValue::new(
                "cell_m",
                format!("{} must be finite and ≥ 0", self.cell_m),
            ));
        }
        Ok(())
    }

    /// Every position (the lists, the ends): finite, within reach of the camera, lists
    /// not over [`MAX_PLAN_POINTS`].
    fn validate_points(&self) -> Result<(), InvalidValue> {
        use crate::scene::annotation::MAX_COORDINATE_M;
        let lists: [(&str, &[[f32; 3]]); 4] = [
            ("frames", &self.frames),
            ("seed", &self.seed),
            ("curve", &self.curve),
            ("control_points", &self.control_points),
        ];
        let singles = [
            ("start", self.start),
            ("goal", self.goal),
            ("goal_surface", self.goal_surface),
        ];
        for (name, list) in lists {
            if list.len() > MAX_PLAN_POINTS {
                return Err(InvalidValue::new(
                    name,
                    format!("{} points, at most {MAX_PLAN_POINTS}", list.len()),
                ));
            }
            let points = list
                .iter()
                .enumerate()
                .map(|(i, p)| (format!("{name}[{i}]"), *p));
            for (what, p) in points.chain(singles.iter().map(|(n, p)| (n.to_string(), *p))) {
                if p.iter()
                    .any(|c| !c.is_finite() || c.abs() > MAX_COORDINATE_M)
                {
                    return Err(InvalidValue::new(
                        what,
                        format!(
                            "{p:?} must be finite and within {MAX_COORDINATE_M} m of the camera"
                        ),
                    ));
                }
            }
        }
        Ok(())
    }

    /// The via-points and the route sketch: finite, bounded, consistent.
    fn validate_vias_and_route(&self) -> Result<(), InvalidValue> {
        use crate::scene::annotation::MAX_COORDINATE_M;
        if self.vias.len() > MAX_PLAN_POINTS {
            return Err(InvalidValue::new(
                "vias",
                format!("{} via-points, at most {MAX_PLAN_POINTS}", self.vias.len()),
            ));
        }
        for (i, v) in self.vias.iter().enumerate() {
            let finite = v
                .state
                .iter()
                .all(|c| c.is_finite() && c.abs() <= MAX_COORDINATE_M);
            if !(finite && v.distance_m.is_finite() && v.distance_m >= 0.0) {
                return Err(InvalidValue::new(
                    format!("vias[{i}]"),
                    "state must be finite and within reach of the camera, distance_m finite and ≥ 0",
                ));
            }
        }
        if let Some(r) = &self.route {
            let finite = r.lifted.len() <= MAX_PLAN_POINTS
                && r.lifted.len() == r.safe.len()
                && r.lifted.iter().all(|p| {
                    p.iter()
                        .all(|c| c.is_finite() && c.abs() <= MAX_COORDINATE_M)
                })
                && r.mean_distance_m.is_finite()
                && r.mean_distance_safe_m.is_finite();
            if !finite {
                return Err(InvalidValue::new(
                    "route",
                    "lifted points and safe flags must match, every value finite",
                ));
            }
        }
        Ok(())
    }

    /// The per-frame rotations (one per frame, or none) and the turn's goal: rotations.
    fn validate_rotations(&self) -> Result<(), InvalidValue> {
        if !self.rotations.is_empty() && self.rotations.len() != self.frames.len() {
            return Err(InvalidValue::new(
                "rotations",
                format!(
                    "{} rotations for {} frames: one per frame, or none",
                    self.rotations.len(),
                    self.frames.len()
                ),
            ));
        }
        let turns = self
            .turn
            .iter()
            .map(|t| ("turn.goal_rotation".to_string(), &t.goal_rotation));
        let listed = self
            .rotations
            .iter()
            .enumerate()
            .map(|(i, r)| (format!("rotations[{i}]"), r));
        for (what, r) in listed.chain(turns) {
            if !is_rotation(r) {
                return Err(InvalidValue::new(
                    what,
                    format!("{r:?} is not a rotation (orthonormal, determinant 1)"),
                ));
            }
        }
        Ok(())
    }
}
