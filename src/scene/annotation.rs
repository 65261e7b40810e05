//! The user's annotation of a scene, saved on its own (`annotation.json`) so the editor
//! can save it without touching the scene: object, goals, instruction, overrides,
//! hazard paint and λ weights. Saves are atomic (write a temporary file, then rename).

use std::collections::BTreeMap;
use std::path::Path;

use serde::{Deserialize, Serialize};

use super::SceneError;
use super::labels::Role;
use super::point_filter::PointFilters;
use super::weights::Weights;
use crate::invalid::InvalidValue;
use crate::math::{Mat3, Vec3, vec3};

/// Largest scene coordinate a goal may have, metres: farther is a corrupt value (and
/// would make a grid of absurd cells).
pub const MAX_COORDINATE_M: f32 = 1.0e4;

/// Current annotation file version.
pub const ANNOTATION_VERSION: u32 = 1;

/// A goal: where the object should be placed.
///
/// A pixel means "the surface point seen at this pixel"; a point is a 3D surface point in
/// the scene frame. With both, the point wins and the pixel is kept for display.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Goal {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pixel: Option<[u32; 2]>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub point: Option<[f32; 3]>,
}

/// A point the path passes on its way, in order (a via-point): where the object's
/// bottom passes `height_m` above a scene point, or above the surface seen at a pixel of
/// the first frame. With both, the point wins and the pixel is kept for display.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ViaPoint {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pixel: Option<[u32; 2]>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub point: Option<[f32; 3]>,
    /// Height of the object's bottom above the point, metres (0: touching it).
    #[serde(default)]
    pub height_m: f32,
}

impl ViaPoint {
    /// The via-point as the goal at the same place (what resolves it to a surface point).
    pub fn surface(&self) -> Goal {
        Goal {
            pixel: self.pixel,
            point: self.point,
        }
    }
}

/// A route drawn on the first frame: image pixels in order, lifted `height_m` above the
/// surfaces under them. The planner follows it where it is safe and leaves it where it
/// is not.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct RouteSketch {
    pub points: Vec<[f32; 2]>,
    /// Height of the object's bottom above the surfaces, metres.
    #[serde(default)]
    pub height_m: f32,
}

/// The most points a route sketch may hold.
pub const MAX_ROUTE_POINTS: usize = 100_000;

impl RouteSketch {
    /// Reads a route file (`{"points": [[u, v], …], "height_m": 0.05}`) and checks it.
    pub fn load(path: &Path) -> Result<Self, SceneError> {
        let text = crate::files::read_text(path).map_err(|e| SceneError::io(path, e))?;
        let route: RouteSketch =
            serde_json::from_str(&text).map_err(|e| SceneError::json(path, "route", e))?;
        route
            .validate()
            .map_err(|why| SceneError::invalid(path, why))?;
        Ok(route)
    }

    /// Checks the points (finite, non-negative, at most [`MAX_ROUTE_POINTS`]) and the height.
    pub fn validate(&self) -> Result<(), InvalidValue> {
        if self.points.len() < 2 || self.points.len() > MAX_ROUTE_POINTS {
            return Err(InvalidValue::new(
                "route",
                format!(
                    "{} points: a route needs 2 to {MAX_ROUTE_POINTS}",
                    self.points.len()
                ),
            ));
        }
        if let Some(p) = self
            .points
            .iter()
            .find(|p| !p.iter().all(|c| c.is_finite() && *c >= 0.0))
        {
            return Err(InvalidValue::new(
                "route",
                format!("point {p:?} must be a finite, non-negative pixel"),
            ));
        }
        if !(0.0..=MAX_VIA_HEIGHT_M).contains(&self.height_m) {
            return Err(InvalidValue::new(
                "route",
                format!(
                    "height_m {} must be within 0..={MAX_VIA_HEIGHT_M}",
                    self.height_m
                ),
            ));
        }
        Ok(())
    }
}

/// Highest a via-point may be above its surface, metres.
pub const MAX_VIA_HEIGHT_M: f32 = 10.0;

/// The most via-points one plan passes through: a person steers a path with a handful;
/// each one adds a search and a refinement term.
pub const MAX_VIA_POINTS: usize = 64;

/// The longest instruction, in characters (a few sentences; DaS's T5 encoder reads 226
/// tokens of it).
pub const MAX_INSTRUCTION_CHARS: usize = 4000;

/// How the object is turned by the time it reaches the goal, relative to how it stands in
/// the first frame. `{"yaw_deg": 90}` or `{"axis_angle_deg": [0, -90, 0]}`.
///
/// The object turns the shorter way: a turn of more than 180° is the same orientation as
/// the shorter turn the other way, and that is the turn planned.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GoalRotation {
    /// A turn about the scene's up, degrees; positive turns counter-clockwise seen from
    /// above.
    YawDeg(f32),
    /// A rotation vector in the scene frame (OpenCV camera axes), degrees: the axis
    /// times the angle, right-handed.
    AxisAngleDeg([f32; 3]),
}

/// Largest turn a goal rotation may state, degrees.
pub const MAX_TURN_DEG: f32 = 360.0;

impl GoalRotation {
    /// The rotation vector in the scene frame, radians, for a scene whose up is `up`.
    pub fn rotation_vector(&self, up: &Vec3) -> Vec3 {
        match *self {
            GoalRotation::YawDeg(deg) => up.normalize() * deg.to_radians(),
            GoalRotation::AxisAngleDeg(v) => vec3(v).map(f32::to_radians),
        }
    }

    /// The rotation in the scene frame, for a scene whose up is `up`.
    pub fn matrix(&self, up: &Vec3) -> Mat3 {
        nalgebra::Rotation3::new(self.rotation_vector(up)).into_inner()
    }

    /// Whether the rotation turns at all.
    pub fn is_identity(&self) -> bool {
        match *self {
            GoalRotation::YawDeg(deg) => deg == 0.0,
            GoalRotation::AxisAngleDeg(v) => v == [0.0; 3],
        }
    }

    /// Checks the angles: finite, at most [`MAX_TURN_DEG`].
    pub fn validate(&self) -> Result<(), InvalidValue> {
        let angle = match *self {
            GoalRotation::YawDeg(deg) => deg.abs(),
            GoalRotation::AxisAngleDeg(v) => (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt(),
        };
        if !angle.is_finite() || angle > MAX_TURN_DEG {
            let given = match *self {
                GoalRotation::YawDeg(deg) => format!("yaw_deg {deg}"),
                GoalRotation::AxisAngleDeg(v) => format!("axis_angle_deg {v:?}"),
            };
            return Err(InvalidValue::new(
                "goal_rotation",
                format!("{given}: the angle must be finite and at most {MAX_TURN_DEG}°"),
            ));
        }
        Ok(())
    }
}

/// Per-label role and risk set by hand or by a VLM.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct LabelOverride {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub role: Option<Role>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub risk: Option<f32>,
    /// Who set it: absent = by hand, `vlm:MODEL` = a model's answer.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub source: Option<String>,
    /// Why (a model's short reason).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reason: Option<String>,
}

/// One brush stroke of hazard paint, applied in order over the point-map pixels.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct HazardStroke {
    /// Role painted (usually `safety_hazard` or `safety_buffer`).
    pub role: Role,
    /// Risk painted, in [0, 1].
    pub risk: f32,
    /// Erase paint instead of adding it.
    #[serde(default)]
    pub erase: bool,
    /// Point-map pixel indices (`row * width + col`) the stroke covered.
    pub pixels: Vec<u32>,
}

/// Everything a person annotates on a scene.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Annotation {
    #[serde(default = "annotation_version")]
    pub version: u32,
    /// Label id of the manipulated object.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub object: Option<u16>,
    /// Goals; the first is the main one, more make a counterfactual goal set.
    #[serde(default)]
    pub goals: Vec<Goal>,
    /// Points the path passes in order between the start and the goal.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub via_points: Vec<ViaPoint>,
    /// A route sketched on the image, followed where safe.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub route: Option<RouteSketch>,
    /// How the object is turned at the goal (absent: carried without turning).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub goal_rotation: Option<GoalRotation>,
    /// Let an object that carries liquid tilt past `max_tilt` (pouring).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub allow_tilt: bool,
    /// Language instruction (also the DaS prompt).
    #[serde(default)]
    pub instruction: String,
    /// Per-label overrides keyed by label id.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub label_overrides: BTreeMap<u16, LabelOverride>,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub hazard_strokes: Vec<HazardStroke>,
    /// Planner weights; defaults when absent.
    #[serde(default)]
    pub weights: Weights,
    /// Point-map filters (defaults: on).
    #[serde(default)]
    pub filters: PointFilters,
}

fn annotation_version() -> u32 {
    ANNOTATION_VERSION
}

impl Default for Annotation {
    fn default() -> Self {
        Self {
            version: ANNOTATION_VERSION,
            object: None,
            goals: Vec::new(),
            via_points: Vec::new(),
            route: None,
            goal_rotation: None,
            allow_tilt: false,
            instruction: String::new(),
            label_overrides: BTreeMap::new(),
            hazard_strokes: Vec::new(),
            weights: Weights::default(),
            filters: PointFilters::default(),
        }
    }
}

impl Annotation {
    /// Reads an annotation file.
    pub fn load(path: &Path) -> Result<Self, SceneError> {
        let text = crate::files::read_text(path).map_err(|e| SceneError::io(path, e))?;
        let ann: Annotation =
            serde_json::from_str(&text).map_err(|e| SceneError::json(path, "annotation", e))?;
        ann.validate()
            .map_err(|why| SceneError::invalid(path, why))?;
        if ann.version > ANNOTATION_VERSION {
            return Err(SceneError::Newer {
                path: path.to_path_buf(),
                what: "annotation",
                version: ann.version,
                supported: ANNOTATION_VERSION,
            });
        }
        Ok(ann)
    }

    /// Checks every value a file may hold: weights and filters in range, risks in
    /// [0, 1], goal points finite and within 10 km. Says which value is wrong.
    pub fn validate(&self) -> Result<(), InvalidValue> {
        self.weights
            .validate()
            .map_err(|e| InvalidValue::new("weights", e.to_string()))?;
        self.filters.validate()?;
        for (i, g) in self.goals.iter().enumerate() {
            if let Some(p) = g.point
                && p.iter()
                    .any(|c| !c.is_finite() || c.abs() > MAX_COORDINATE_M)
            {
                return Err(InvalidValue::new(
                    format!("goal {i}"),
                    format!(
                        "point {p:?} must be finite and within {MAX_COORDINATE_M} m of the camera"
                    ),
                ));
            }
        }
        if self.via_points.len() > MAX_VIA_POINTS {
            return Err(InvalidValue::new(
                "via_points",
                format!(
                    "{} via-points; at most {MAX_VIA_POINTS} (each is searched through in turn)",
                    self.via_points.len()
                ),
            ));
        }
        let chars = self.instruction.chars().count();
        if chars > MAX_INSTRUCTION_CHARS {
            return Err(InvalidValue::new(
                "instruction",
                format!("is {chars} characters long; at most {MAX_INSTRUCTION_CHARS}"),
            ));
        }
        for (i, via) in self.via_points.iter().enumerate() {
            let what = || format!("via_points[{i}]");
            if via.point.is_none() && via.pixel.is_none() {
                return Err(InvalidValue::new(what(), "needs a point or a pixel"));
            }
            if let Some(p) = via.point
                && p.iter()
                    .any(|c| !c.is_finite() || c.abs() > MAX_COORDINATE_M)
            {
                return Err(InvalidValue::new(
                    what(),
                    format!(
                        "point {p:?} must be finite and within {MAX_COORDINATE_M} m of the camera"
                    ),
                ));
            }
            if !(0.0..=MAX_VIA_HEIGHT_M).contains(&via.height_m) {
                return Err(InvalidValue::new(
                    what(),
                    format!(
                        "height_m {} must be within 0..={MAX_VIA_HEIGHT_M}",
                        via.height_m
                    ),
                ));
            }
        }
        if let Some(route) = &self.route {
            route.validate()?;
        }
        if let Some(rotation) = &self.goal_rotation {
            rotation.validate()?;
        }
        for (id, o) in &self.label_overrides {
            if let Some(r) = o.risk
                && !(0.0..=1.0).contains(&r)
            {
                return Err(InvalidValue::new(
                    format!("label_overrides.{id}"),
                    format!("risk {r} must be within [0, 1]"),
                ));
            }
        }
        for (i, s) in self.hazard_strokes.iter().enumerate() {
            if !(0.0..=1.0).contains(&s.risk) {
                return Err(InvalidValue::new(
                    format!("hazard_strokes[{i}]"),
                    format!("risk {} must be within [0, 1]", s.risk),
                ));
            }
        }
        Ok(())
    }

    /// Writes the annotation atomically (temporary file in the same folder, then rename).
    /// Refuses to write what this build could not read back.
    pub fn save(&self, path: &Path) -> Result<(), SceneError> {
        self.validate()
            .map_err(|why| SceneError::invalid(path, why.inside("not saved")))?;
        let text = serde_json::to_string_pretty(self)
            .map_err(|e| SceneError::format(path, format!("cannot serialise: {e}")))?;
        crate::files::write_atomic(path, text.as_bytes())?;
        Ok(())
    }

    /// Whether an example is complete: object, goal and instruction set.
    pub fn is_complete(&self) -> bool {
        self.object.is_some() && !self.goals.is_empty() && !self.instruction.trim().is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_and_atomic_save() {
        let dir = crate::scratch::tempdir().expect("tempdir");
        let path = dir.path().join("annotation.json");
        let mut ann = Annotation {
            object: Some(3),
            instruction: "move the cup".into(),
            ..Default::default()
        };
        ann.goals.push(Goal {
            pixel: Some([10, 20]),
            point: None,
        });
        ann.hazard_strokes.push(HazardStroke {
            role: Role::SafetyHazard,
            risk: 0.8,
            erase: false,
            pixels: vec![1, 2, 3],
        });
        ann.save(&path).expect("save");
        let back = Annotation::load(&path).expect("load");
        assert_eq!(back, ann);
        assert!(back.is_complete());
        // No temporary file is left behind.
        let names: Vec<_> = std::fs::read_dir(dir.path())
            .expect("dir")
            .map(|e| e.expect("entry").file_name())
            .collect();
        assert_eq!(names.len(), 1);
    }

    #[test]
    fn bad_json_names_file() {
        let dir = crate::scratch::tempdir().expect("tempdir");
        let path = dir.path().join("a.json");
        std::fs::write(&path, "{ not json").expect("write");
        let err = Annotation::load(&path).expect_err("must fail").to_string();
        assert!(
            err.contains("a.json") && err.contains("invalid annotation JSON"),
            "{err}"
        );
    }
}
