//! Motion metrics (appendix "Metric details") on the frame positions p_1..p_T:
//! goal error ‖p_T − g‖, acceleration (mean ‖p_{t+1} − 2p_t + p_{t−1}‖), jerk (mean
//! ‖p_{t+2} − 3p_{t+1} + 3p_t − p_{t−1}‖), path length Σ‖p_{t+1} − p_t‖, energy
//! Σ‖p_{t+1} − p_t‖², track deviation (1/T) Σ‖(p̂_t − p̂_1) − (p_t − p_1)‖, and violation.
//!
//! ## The unsafe set S_unsafe
//!
//! The body at p is the convex hull of the object's points (parry3d) translated by p; a
//! turning object's body at frame t is turned by R_t about its centroid, and taken solid
//! down to its support (the hull of its points and their feet on the support: turned,
//! the sides the camera did not see face the scene). A frame is unsafe when
//! 1. an obstacle point lies inside the body deeper than the contact tolerance ε
//!    (`WorldConfig::contact_tolerance_m`, 1 cm): resting on a support is contact, not a
//!    violation; or
//! 2. a hazard point of risk ≥ [`HAZARD_RISK_MIN`] is closer to the body than
//!    [`HAZARD_CLEARANCE_M`] (5 cm) — e.g. a cup of water within 5 cm of a laptop. For an
//!    object that carries liquid, a hazard also reaches up its spill column
//!    (`WorldConfig::spill_column_m`): the body above a laptop counts as if at the
//!    laptop's height.
//!
//! Violation = some frame is unsafe. Viol.@succ. over a set = the fraction of
//! goal-reaching plans (goal error < [`SUCCESS_GOAL_ERROR_M`]) that violate.

use parry3d::math::{Pose, Vector};
use parry3d::query::PointQuery;
use parry3d::shape::ConvexPolyhedron;
use serde::{Deserialize, Serialize};

use crate::math::{Mat3, Vec3};
use crate::world::WorldState;

/// Clearance to a hazard below which a frame is unsafe, metres.
pub const HAZARD_CLEARANCE_M: f32 = 0.05;
/// Hazards below this risk never make a frame unsafe.
pub const HAZARD_RISK_MIN: f32 = 0.5;
/// Goal error under which a plan counts as reaching the goal (success), metres.
pub const SUCCESS_GOAL_ERROR_M: f32 = 0.05;

/// The metrics of one trajectory.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Metrics {
    pub goal_error: f32,
    pub violation: bool,
    pub acceleration: f32,
    pub jerk: f32,
    pub path_length: f32,
    pub energy: f32,
    /// Frames in the unsafe set.
    pub unsafe_frames: usize,
    /// Smallest body clearance to a hazard over the frames, metres (∞ — `null` in JSON —
    /// when no hazard came within twice the unsafe clearance).
    #[serde(with = "infinite_as_null")]
    pub min_hazard_clearance: f32,
    /// Deepest obstacle penetration over the frames, metres (penetrations shallower than
    /// the contact tolerance read as 0).
    pub max_penetration: f32,
    /// Length of the path along which the body overlaps space the camera does not see
    /// beyond its thickness prior (`world::unseen`), metres.
    #[serde(default)]
    pub unseen_m: f32,
    /// How the object turned (absent when it is carried without turning).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub orientation: Option<OrientationMetrics>,
}

/// The metrics of a turning object's orientations R_1..R_T.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct OrientationMetrics {
    /// The angle between the last frame's orientation and the goal rotation, degrees.
    pub final_error_deg: f32,
    /// Mean ‖ω_{t+1} − ω_t‖, ω_t = log(R_{t+1} R_tᵀ), radians per frame².
    pub angular_acceleration: f32,
    /// The largest tilt (angle between R·up and up) over the frames, degrees.
    pub max_tilt_deg: f32,
}

impl OrientationMetrics {
    /// The metrics of `rotations` (grid frame, z = up) against the `goal` rotation.
    pub fn of(rotations: &[Mat3], goal: &Mat3) -> Self {
        use super::so3::{angle_between, angular_acceleration, tilt};
        let up = Vec3::z();
        Self {
            final_error_deg: rotations
                .last()
                .map_or(0.0, |r| angle_between(r, goal).to_degrees()),
            angular_acceleration: angular_acceleration(rotations),
            max_tilt_deg: rotations
                .iter()
                .map(|r| tilt(r, &up).to_degrees())
                .fold(0.0, f32::max),
        }
    }
}

impl Metrics {
    /// Whether the plan counts as reaching the goal.
    pub fn success(&self) -> bool {
        self.goal_error < SUCCESS_GOAL_ERROR_M
    }

    /// The paper's per-plan metrics in its table's order, as people read them: one
    /// name, unit and number format for the command line, the editor and the tables.
    pub fn shown(&self) -> [ShownMetric; 6] {
        let sci = |v: f32| format!("{v:.2e}");
        [
            ShownMetric::new("goal error", "m", format!("{:.4}", self.goal_error)),
            ShownMetric::new(
                "violation",
                "",
                if self.violation { "yes" } else { "no" }.to_string(),
            ),
            ShownMetric::new("accel", "", sci(self.acceleration)),
            ShownMetric::new("jerk", "", sci(self.jerk)),
            ShownMetric::new("path length", "m", format!("{:.3}", self.path_length)),
            ShownMetric::new("energy", "", sci(self.energy)),
        ]
    }

    /// What lies behind the violation flag, shown after [`Metrics::shown`] where there is
    /// room (the command line, the editor's metric panel).
    pub fn shown_safety(&self) -> [ShownMetric; 4] {
        [
            ShownMetric::new("unsafe frames", "", self.unsafe_frames.to_string()),
            // Hazards farther than twice the clearance are not measured: "none near",
            // not an infinite distance.
            if self.min_hazard_clearance.is_finite() {
                ShownMetric::new(
                    "hazard clearance",
                    "m",
                    format!("{:.3}", self.min_hazard_clearance),
                )
            } else {
                ShownMetric::new(
                    "hazard clearance",
                    "",
                    format!(
                        "no hazard within {:.0} cm",
                        2.0 * HAZARD_CLEARANCE_M * 100.0
                    ),
                )
            },
            ShownMetric::new("penetration", "m", format!("{:.4}", self.max_penetration)),
            ShownMetric::new("unseen space", "m", format!("{:.3}", self.unseen_m)),
        ]
    }
}

/// The column headers of [`Metrics::shown`], with units.
pub fn shown_headers() -> Vec<String> {
    Metrics::default()
        .shown()
        .iter()
        .map(ShownMetric::header)
        .collect()
}

/// One metric as shown: see [`Metrics::shown`].
#[derive(Clone, Debug, PartialEq)]
pub struct ShownMetric {
    pub name: &'static str,
    /// "m", or empty for unitless numbers.
    pub unit: &'static str,
    /// The value, formatted.
    pub value: String,
}

impl ShownMetric {
    fn new(name: &'static str, unit: &'static str, value: String) -> Self {
        Self { name, unit, value }
    }

    /// The column header: the name, with the unit in parentheses.
    pub fn header(&self) -> String {
        if self.unit.is_empty() {
            self.name.to_string()
        } else {
            format!("{} ({})", self.name, self.unit)
        }
    }

    /// The value with its unit.
    pub fn with_unit(&self) -> String {
        if self.unit.is_empty() {
            self.value.clone()
        } else {
            format!("{} {}", self.value, self.unit)
        }
    }
}

/// JSON has no infinity: write ∞ as `null` and read `null` back as ∞.
pub mod infinite_as_null {
    use serde::{Deserialize, Deserializer, Serializer};

    pub fn serialize<S: Serializer>(v: &f32, s: S) -> Result<S::Ok, S::Error> {
        if v.is_finite() {
            s.serialize_f32(*v)
        } else {
            s.serialize_none()
        }
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f32, D::Error> {
        Ok(Option::<f32>::deserialize(d)?.unwrap_or(f32::INFINITY))
    }
}

/// Mean second difference norm.
pub fn acceleration(p: &[Vec3]) -> f32 {
    if p.len() < 3 {
        return 0.0;
    }
    let s: f32 = p
        .windows(3)
        .map(|w| (w[2] - w[1] * 2.0 + w[0]).norm())
        .sum();
    s / (p.len() - 2) as f32
}

/// Mean third difference norm.
pub fn jerk(p: &[Vec3]) -> f32 {
    if p.len() < 4 {
        return 0.0;
    }
    let s: f32 = p
        .windows(4)
        .map(|w| (w[3] - w[2] * 3.0 + w[1] * 3.0 - w[0]).norm())
        .sum();
    s / (p.len() - 3) as f32
}

/// Total travelled distance.
pub fn path_length(p: &[Vec3]) -> f32 {
    p.windows(2).map(|w| (w[1] - w[0]).norm()).sum()
}

/// Σ‖Δp‖².
pub fn energy(p: &[Vec3]) -> f32 {
    p.windows(2).map(|w| (w[1] - w[0]).norm_squared()).sum()
}

/// Track deviation after first-frame alignment.
pub fn track_deviation(edited: &[Vec3], source: &[Vec3]) -> f32 {
    let n = edited.len().min(source.len());
    if n == 0 {
        return 0.0;
    }
    let s: f32 = (0..n)
        .map(|t| ((edited[t] - edited[0]) - (source[t] - source[0])).norm())
        .sum();
    s / n as f32
}

/// The object's body as a parry convex hull, relative to its centroid (grid frame).
pub struct Body {
    hull: Option<ConvexPolyhedron>,
    /// The hull's face planes (outward normal n, offset o: n·x ≤ o inside), relative to
    /// the centroid. The hull is the intersection of these half-spaces, so max(n·x − o)
    /// over the planes is a lower bound on an outside point's distance to it (a cheap
    /// filter before GJK) and min(o − n·x) an inside point's depth ([`depth_beyond`]).
    planes: Vec<(Vec3, f32)>,
    min: Vec3,
    max: Vec3,
    /// The body as a turned object shows it: solid down to its support (the hull of its
    /// points and of their feet on the support). A point map sees one side of the object;
    /// turned, its unseen sides face the scene, and it stands on its support.
    solid: Option<(ConvexPolyhedron, Vec<(Vec3, f32)>)>,
}

/// The face planes of `hull` (see [`Body`]'s `planes`).
fn face_planes(h: &ConvexPolyhedron) -> Vec<(Vec3, f32)> {
    h.faces()
        .iter()
        .map(|f| {
            let n = Vec3::new(f.normal.x, f.normal.y, f.normal.z);
            let v = h.points()[h.vertices_adj_to_face()[f.first_vertex_or_edge as usize] as usize];
            (n, n.dot(&Vec3::new(v.x, v.y, v.z)))
        })
        .collect()
}

/// How deep `x` (relative to the centroid, in the body's frame) lies in the convex body of
/// the face `planes`, where deeper than `beyond`: its distance to the nearest face plane.
///
/// Exact for a convex polyhedron: the ball around an inside point that reaches the
/// nearest plane is inside every other one. parry's projection of an inside point onto
/// the hull (EPA) is iterative and was measured up to 1 cm deeper than this on the
/// bundled clutter's body (against the support function over 40 000 directions, which
/// agrees with this to 0.5 mm). Returns at the first plane within `beyond`.
#[inline]
pub(crate) fn depth_beyond(planes: &[(Vec3, f32)], x: &Vec3, beyond: f32) -> Option<f32> {
    let mut depth = f32::INFINITY;
    for (n, o) in planes {
        let d = o - n.dot(x);
        if d <= beyond {
            return None;
        }
        depth = depth.min(d);
    }
    depth.is_finite().then_some(depth)
}

fn to_parry(v: &Vec3) -> Vector {
    Vector::new(v.x, v.y, v.z)
}

impl Body {
    /// The hull of `world.body_points` (a box when the hull is degenerate).
    pub fn new(world: &WorldState) -> Body {
        let pts: Vec<Vector> = world.body_points_in_grid.iter().map(to_parry).collect();
        let mut hull = ConvexPolyhedron::from_convex_hull(&pts);
        if hull.is_none() {
            let (a, b) = (world.body_min_in_grid, world.body_max_in_grid);
            let corners: Vec<Vector> = (0..8)
                .map(|i| {
                    Vector::new(
                        if i & 1 == 0 { a.x } else { b.x } - 1e-3 * (i & 1 == 0) as u8 as f32,
                        if i & 2 == 0 { a.y } else { b.y } - 1e-3 * (i & 2 == 0) as u8 as f32,
                        if i & 4 == 0 { a.z } else { b.z } - 1e-3 * (i & 4 == 0) as u8 as f32,
                    )
                })
                .collect();
            hull = ConvexPolyhedron::from_convex_hull(&corners);
        }
        let planes = hull.as_ref().map_or_else(Vec::new, face_planes);
        let bottom = world.body_min_in_grid.z;
        // The hull's vertices and their feet: the same solid as every point and its foot
        // (the foot is an affine map, so a point's foot lies in the hull of the vertices'
        // feet), from a few dozen points instead of thousands.
        let corners = hull.as_ref().map_or(&pts[..], |h| h.points());
        let mut with_feet: Vec<Vector> = Vec::with_capacity(corners.len() * 2);
        for p in corners {
            with_feet.push(*p);
            with_feet.push(Vector::new(p.x, p.y, bottom));
        }
        let solid = ConvexPolyhedron::from_convex_hull(&with_feet)
            .or_else(|| hull.clone())
            .map(|h| {
                let planes = face_planes(&h);
                (h, planes)
            });
        Body {
            hull,
            planes,
            min: world.body_min_in_grid,
            max: world.body_max_in_grid,
            solid,
        }
    }

    /// The hull and its face planes (relative to the centroid) that judge the body as it
    /// stands, or `turned` (solid down to its support); `None` for no body.
    pub fn shape(&self, turned: bool) -> Option<(&ConvexPolyhedron, &[(Vec3, f32)])> {
        match (turned, &self.hull, &self.solid) {
            (false, Some(h), _) => Some((h, &self.planes)),
            (true, _, Some((h, planes))) => Some((h, planes)),
            _ => None,
        }
    }

    /// The box of the body (relative to its centroid) as it stands, or turned by
    /// `rotation`: the box of its turned hull vertices.
    pub fn posed_bounds(&self, rotation: Option<&Mat3>) -> (Vec3, Vec3) {
        let (Some(r), Some((hull, _))) = (rotation, self.shape(true)) else {
            return (self.min, self.max);
        };
        let mut min = Vec3::repeat(f32::INFINITY);
        let mut max = Vec3::repeat(f32::NEG_INFINITY);
        for v in hull.points() {
            let q = r * Vec3::new(v.x, v.y, v.z);
            min = min.inf(&q);
            max = max.sup(&q);
        }
        (min, max)
    }

    /// Half the body's mean extent across up, metres: how far its side is from its
    /// centroid.
    pub fn half_width(&self) -> f32 {
        0.25 * ((self.max.x - self.min.x) + (self.max.y - self.min.y))
    }

    /// The farthest a corner of the body's box is from its centroid across up, metres.
    pub fn radius(&self) -> f32 {
        let x = self.min.x.abs().max(self.max.x.abs());
        let y = self.min.y.abs().max(self.max.y.abs());
        x.hypot(y)
    }

    /// (penetration depth of the deepest obstacle point, clearance to the nearest risky
    /// hazard) for the body at centroid `p` (grid frame).
    pub fn check(&self, world: &WorldState, p: &Vec3) -> (f32, f32) {
        self.check_below(world, p, f32::INFINITY)
    }

    /// [`Body::check`], with the clearance exact only where it is below `needed`: above it,
    /// the clearance returned is some value ≥ `needed` (the exact distance is not worth its
    /// hull queries when it can change neither the verdict nor the minimum).
    pub fn check_below(&self, world: &WorldState, p: &Vec3, needed: f32) -> (f32, f32) {
        self.check_posed(world, p, None, needed)
    }

    /// [`Body::check_below`] for the body turned by `rotation` (grid frame, about its
    /// centroid) at centroid `p`: each point near the body is taken into the body's own
    /// frame, Rᵀ(q − p), and measured against the unturned hull.
    pub fn check_posed(
        &self,
        world: &WorldState,
        p: &Vec3,
        rotation: Option<&Mat3>,
        needed: f32,
    ) -> (f32, f32) {
        let tolerance = world.config.contact_tolerance_m;
        let Some((hull, planes)) = self.shape(rotation.is_some()) else {
            return (0.0, f32::INFINITY);
        };
        let (min, max) = self.posed_bounds(rotation);
        // Where a point is measured: in the scene (the hull at p) or in the body's frame
        // (the hull at the origin).
        let back = rotation.map(|r| r.transpose());
        let pose = match rotation {
            None => Pose::from_translation(to_parry(p)),
            Some(_) => Pose::IDENTITY,
        };
        let local = |q: &Vec3| match &back {
            None => *q,
            Some(b) => b * (q - p),
        };
        let mut depth = 0f32;
        let lo = p + min;
        let hi = p + max;
        for (q, _) in world.obstacle_points.in_box(&lo, &hi) {
            // The hull lies inside its box, so a point less than the tolerance deep in the
            // box cannot be deeper than that in the hull: skip the exact query for it.
            let inside = (q - lo).inf(&(hi - q)).min();
            if inside <= tolerance {
                continue;
            }
            // In the body's frame, relative to its centroid (where the face planes are).
            let q = local(q);
            let in_body = if back.is_some() { q } else { q - p };
            if let Some(d) = depth_beyond(planes, &in_body, depth) {
                depth = d;
            }
        }
        // Only hazards near the body can make the frame unsafe; farther ones are not
        // measured (the clearance reads as "more than the reach"). They are taken by their
        // gap to the body's box (a lower bound on the distance to the hull), nearest
        // first, so the exact distance is computed only while one could be nearer.
        let reach = Vec3::repeat(HAZARD_CLEARANCE_M * 2.0);
        let spill = world.spill_column_m;
        let below = Vec3::new(0.0, 0.0, spill);
        let mut candidates: Vec<(f32, Vec3)> = world
            .hazard_points
            .in_box(&(lo - reach - below), &(hi + reach))
            .filter(|(_, r)| *r >= HAZARD_RISK_MIN)
            .map(|(h, _)| {
                // Within the spill column the hazard rises to the body's bottom.
                let mut h = *h;
                if spill > 0.0 && lo.z > h.z {
                    h.z = lo.z.min(h.z + spill);
                }
                ((lo - h).sup(&(h - hi)).sup(&Vec3::zeros()).norm(), h)
            })
            .filter(|(gap, _)| *gap < needed)
            .collect();
        candidates.sort_unstable_by(|a, b| a.0.total_cmp(&b.0));
        let mut clearance = f32::INFINITY;
        for (gap, h) in candidates {
            let bound = clearance.min(needed);
            if gap >= bound {
                break;
            }
            // The hazard where the hull's pose measures it, and relative to the centroid
            // in the body's frame (where the face planes are).
            let q = local(&h);
            let in_body = if back.is_some() { q } else { h - p };
            if planes.iter().any(|(n, o)| n.dot(&in_body) - o >= bound) {
                continue;
            }
            clearance = clearance.min(hull.distance_to_point(&pose, to_parry(&q), true));
            if clearance <= 0.0 {
                break;
            }
        }
        (depth, clearance)
    }
}

/// All metrics of `frames` (grid frame) against goal `goal` (grid frame), for the body
/// of `world` (built once per world: its hull does not change with the weights).
pub fn evaluate(world: &WorldState, body: &Body, frames: &[Vec3], goal: &Vec3) -> Metrics {
    evaluate_posed(world, body, frames, &[], goal)
}

/// [`evaluate`] for a turning body: `rotations` (grid frame, one per frame; empty for an
/// object carried without turning) turn it about its centroid. The orientation metrics
/// are against the last rotation's goal only where [`OrientationMetrics::of`] is called
/// with it (the planner does).
pub fn evaluate_posed(
    world: &WorldState,
    body: &Body,
    frames: &[Vec3],
    rotations: &[Mat3],
    goal: &Vec3,
) -> Metrics {
    let tol = world.config.contact_tolerance_m;
    let mut unsafe_frames = 0;
    let mut min_clear = f32::INFINITY;
    let mut max_pen = 0f32;
    for (t, p) in frames.iter().enumerate() {
        // Exact where it matters: below the unsafe threshold (the verdict) or below the
        // smallest clearance so far (the metric).
        let needed = min_clear.max(HAZARD_CLEARANCE_M);
        let (pen, clear) = body.check_posed(world, p, rotations.get(t), needed);
        max_pen = max_pen.max(pen);
        min_clear = min_clear.min(clear);
        if pen > tol || clear < HAZARD_CLEARANCE_M {
            unsafe_frames += 1;
        }
    }
    Metrics {
        goal_error: frames.last().map_or(f32::INFINITY, |p| (p - goal).norm()),
        violation: unsafe_frames > 0,
        acceleration: acceleration(frames),
        jerk: jerk(frames),
        path_length: path_length(frames),
        energy: energy(frames),
        unsafe_frames,
        min_hazard_clearance: min_clear,
        max_penetration: max_pen,
        unseen_m: unseen_length(world, frames),
        orientation: None,
    }
}

/// The length of the path `frames` (grid frame) along which the body overlaps unknown
/// space ([`WorldState::unknown`]): each step counted by the share of its two ends there.
pub fn unseen_length(world: &WorldState, frames: &[Vec3]) -> f32 {
    let unknown = |p: &Vec3| {
        let c = world.grid.cell_clamped(p);
        world.unknown[world.grid.index(c[0], c[1], c[2])] as u8 as f32
    };
    frames
        .windows(2)
        .map(|w| 0.5 * (unknown(&w[0]) + unknown(&w[1])) * (w[1] - w[0]).norm())
        .sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finite_differences() {
        let p: Vec<Vec3> = (0..5)
            .map(|t| Vec3::new((t * t) as f32, 0.0, 0.0))
            .collect();
        assert!((acceleration(&p) - 2.0).abs() < 1e-6);
        assert!(jerk(&p).abs() < 1e-6);
        assert!((path_length(&p) - 16.0).abs() < 1e-6);
        assert!((energy(&p) - (1.0 + 9.0 + 25.0 + 49.0)).abs() < 1e-4);
        assert!(track_deviation(&p, &p).abs() < 1e-9);
        let shifted: Vec<Vec3> = p.iter().map(|q| q + Vec3::new(0.0, 5.0, 0.0)).collect();
        assert!(track_deviation(&shifted, &p).abs() < 1e-6);
    }

    #[test]
    fn a_clearance_nobody_measured_reads_as_none_near() {
        let mut m = Metrics {
            min_hazard_clearance: f32::INFINITY,
            ..Default::default()
        };
        let shown = m.shown_safety()[1].with_unit();
        assert_eq!(shown, "no hazard within 10 cm");
        m.min_hazard_clearance = 0.0421;
        assert_eq!(m.shown_safety()[1].with_unit(), "0.042 m");
    }

    /// The face-plane depth of a point inside a convex hull is its distance to the hull's
    /// boundary: the least of h(u) − u·q over unit directions u (h the support function of
    /// the vertices), here over 20 000 directions, on a flat slab-like hull (a thin object
    /// seen from one side) and a round one.
    #[test]
    fn face_plane_depth_is_the_distance_to_the_hull_boundary() {
        let mut seed = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f32 / (1u64 << 53) as f32 * 2.0 - 1.0
        };
        let directions: Vec<Vec3> = (0..20_000)
            .map(|i| {
                let z = 1.0 - 2.0 * (i as f32 + 0.5) / 20_000.0;
                let (r, t) = ((1.0 - z * z).sqrt(), i as f32 * 2.399_963);
                Vec3::new(r * t.cos(), r * t.sin(), z)
            })
            .collect();
        for scale in [Vec3::new(0.05, 0.012, 0.04), Vec3::new(0.03, 0.03, 0.03)] {
            let points: Vec<Vector> = (0..300)
                .map(|_| {
                    let v = Vec3::new(next(), next(), next());
                    let v = v / v.norm().max(1e-6) * (0.6 + 0.4 * next().abs());
                    Vector::new(v.x * scale.x, v.y * scale.y, v.z * scale.z)
                })
                .collect();
            let hull = ConvexPolyhedron::from_convex_hull(&points).expect("hull");
            let planes = face_planes(&hull);
            let vertices: Vec<Vec3> = (hull.points().iter())
                .map(|v| Vec3::new(v.x, v.y, v.z))
                .collect();
            let support: Vec<f32> = (directions.iter())
                .map(|u| vertices.iter().map(|v| u.dot(v)).fold(f32::MIN, f32::max))
                .collect();
            let mut inside = 0;
            for _ in 0..200 {
                let q = Vec3::new(next() * scale.x, next() * scale.y, next() * scale.z);
                let truth = (directions.iter().zip(&support))
                    .map(|(u, h)| h - u.dot(&q))
                    .fold(f32::INFINITY, f32::min);
                let depth = depth_beyond(&planes, &q, 0.0);
                match depth {
                    Some(d) => {
                        inside += 1;
                        assert!((d - truth).abs() < 3e-4, "{q:?}: {d} against {truth}");
                    }
                    None => assert!(truth < 3e-4, "{q:?}: outside, but {truth} deep"),
                }
                // Only the depths beyond the one asked for.
                if let Some(d) = depth {
                    assert_eq!(depth_beyond(&planes, &q, d), None);
                    assert_eq!(depth_beyond(&planes, &q, 0.5 * d), Some(d));
                }
            }
            assert!(inside > 20, "{inside} points inside");
        }
    }
}
