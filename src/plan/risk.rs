//! How likely a plan is to be wrong: the probability that its motion violates (appendix
//! "Metric details": the unsafe set) in the world as it truly is, given what perception
//! knows only approximately.
//!
//! ## The perception model
//!
//! The first frame's world is one reading of the true one. A [`PerceptionModel`] says
//! how far off it may be, and N worlds are sampled from it (default 32, seeded: the same
//! seed gives the same worlds on every machine):
//! - **depth scale** (MoGe-2's metric scale, a sensor's calibration): the true scene is
//!   the seen one scaled by k about the camera, log k ~ N(0, σ_scale²);
//! - **per-pixel depth noise**: each obstacle and hazard point moves along its camera
//!   ray by σ(d)·n, n ~ N(0, 1) for every point and world, σ(d) the frame's own measured
//!   noise (`scene::depth_noise`) and at least `depth_noise`·d;
//! - **the mask's boundary**: the object's extent across the image grows or shrinks by
//!   m pixels at its depth, m ~ N(e, σ_mask²) (a SAM mask a pixel or two off), where e
//!   is the erosion the point-map filters took off the object's mask for its body
//!   (`object_erode_px`): the eroded rim is the object's too, so the true object is that
//!   much wider than the body the world plans with, on average;
//! - **unseen thickness**: what is behind a seen surface is occupied for the thickness
//!   prior (`world::unseen`) times f, log f ~ N(0, σ_thick²).
//!
//! ## A sampled world's verdict
//!
//! The plan's motion is what DaS renders: the object's displacement from its start, on
//! the true object in the true scene. In a world with scale k, the true object starts at
//! k·p₀ and is at k·p₀ + (p_t − p₀) in frame t, and is k times the seen body (its
//! across-image extent also scaled by the mask's error h); a scene point q is truly at
//! k·q'. So in frame t, q lies at H⁻¹ R_tᵀ (q' − p₀ − (p_t − p₀)/k) in the seen body's
//! own frame, k times smaller: a frame is unsafe in that world as the metrics judge it
//! (an obstacle point deeper than the contact tolerance, a risky hazard within 5 cm, and
//! here also an unseen voxel occupied by the scaled prior with its centre in the body).
//! The depth of a point in the convex body is the least distance to its face planes.
//!
//! P(violation) is the share of worlds where some frame is unsafe, with a 90 % Wilson
//! interval; the per-frame share says where the risk is.

use serde::{Deserialize, Serialize};

use super::metrics::{Body, HAZARD_CLEARANCE_M, HAZARD_RISK_MIN, depth_beyond};
use crate::math::{Mat3, Vec3};
use crate::scene::depth_noise::DepthNoise;
use crate::world::WorldState;

/// The most worlds one estimate samples.
pub const MAX_SAMPLES: usize = 1024;

/// How far the first frame's world may be from the true one (see the module text).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct PerceptionModel {
    /// Worlds sampled (0: no estimate).
    pub samples: usize,
    /// The seed of the sampled worlds.
    pub seed: u64,
    /// σ of log k, the depth scale's error (0.02: about 2 %).
    pub depth_scale: f32,
    /// The least per-pixel depth noise, relative to the depth (the frame's own measured
    /// noise where larger).
    pub depth_noise: f32,
    /// σ of the mask boundary's error, pixels.
    pub mask_px: f32,
    /// σ of log f, the unseen thickness prior's error.
    pub thickness: f32,
}

impl Default for PerceptionModel {
    fn default() -> Self {
        Self {
            samples: 32,
            seed: 1,
            depth_scale: 0.02,
            depth_noise: 0.002,
            mask_px: 1.5,
            thickness: 0.5,
        }
    }
}

impl PerceptionModel {
    /// Checks the model's values: what a file or a flag may hold.
    pub fn validate(&self) -> Result<(), String> {
        if self.samples > MAX_SAMPLES {
            return Err(format!(
                "{} sampled worlds is more than the {MAX_SAMPLES} an estimate takes",
                self.samples
            ));
        }
        let sigmas = [
            ("depth_scale", self.depth_scale),
            ("depth_noise", self.depth_noise),
            ("mask_px", self.mask_px),
            ("thickness", self.thickness),
        ];
        for (name, v) in sigmas {
            if !(v.is_finite() && (0.0..=10.0).contains(&v)) {
                return Err(format!(
                    "perception model {name} = {v}: must be within 0..=10"
                ));
            }
        }
        Ok(())
    }
}

/// The violation probability of one plan.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Risk {
    /// The model the worlds were sampled from.
    pub model: PerceptionModel,
    /// The share of sampled worlds in which some frame is unsafe.
    pub p_violation: f32,
    /// Its 90 % interval (Wilson score).
    pub interval_90: [f32; 2],
    /// Per frame: the share of worlds in which that frame is unsafe.
    pub per_frame: Vec<f32>,
    /// Where the risk concentrates: frame ranges (first, last; 0-based) whose risk is at
    /// least half the largest.
    pub concentrated: Vec<[usize; 2]>,
}

impl Risk {
    /// "P(violation) 0.09 (90 %: 0.03–0.22, 32 worlds), most in frames 31–40".
    pub fn describe(&self) -> String {
        let [lo, hi] = self.interval_90;
        let mut text = format!(
            "{:.2} (90 %: {lo:.2}–{hi:.2}, {} worlds)",
            self.p_violation, self.model.samples
        );
        if !self.concentrated.is_empty() {
            let ranges: Vec<String> = self
                .concentrated
                .iter()
                .map(|&[a, b]| {
                    if a == b {
                        format!("{}", a + 1)
                    } else {
                        format!("{}–{}", a + 1, b + 1)
                    }
                })
                .collect();
            text += &format!(
                ", most in frame{} {}",
                plural(&self.concentrated),
                ranges.join(", ")
            );
        }
        text
    }
}

fn plural(ranges: &[[usize; 2]]) -> &'static str {
    if ranges.len() == 1 && ranges[0][0] == ranges[0][1] {
        ""
    } else {
        "s"
    }
}

/// The motion judged: frame positions and, for a turning object, its rotations (grid
/// frame; `rotations` empty when it is carried without turning).
#[derive(Clone, Copy)]
pub struct Motion<'a> {
    pub frames: &'a [Vec3],
    pub rotations: &'a [Mat3],
}

/// What the frame's perception gives the model: its measured depth noise and the focal
/// length (pixels) that turns the mask's error into metres.
#[derive(Clone, Copy, Debug)]
pub struct FrameNoise {
    pub depth: DepthNoise,
    pub focal_px: f32,
}

impl FrameNoise {
    /// The noise `scene`'s point map shows ([`DepthNoise::measure`]) and its focal length.
    pub fn of(scene: &crate::scene::Scene) -> Self {
        Self {
            depth: DepthNoise::measure(&scene.points, &scene.valid, scene.width, scene.height),
            focal_px: scene.intrinsics.fx,
        }
    }
}

/// One sampled world.
#[derive(Clone, Copy, Debug)]
struct World {
    /// 1/k.
    inv_scale: f32,
    /// 1/h: the body's across-image extent is h times the seen one.
    inv_mask: f32,
    /// f: the thickness prior's factor.
    thickness: f32,
    /// The key of its per-point noise.
    key: u64,
}

/// P(violation) of `motion` in worlds sampled from `model` about `world`.
pub fn estimate(
    world: &WorldState,
    body: &Body,
    motion: Motion,
    noise: &FrameNoise,
    model: &PerceptionModel,
) -> Risk {
    let n = model.samples.min(MAX_SAMPLES);
    let frames = motion.frames;
    if n == 0 || frames.is_empty() {
        return Risk {
            model: *model,
            per_frame: vec![0.0; frames.len()],
            ..Default::default()
        };
    }
    let start = frames[0];
    let depth = world.grid.to_scene(&start).z.max(0.05);
    let radius = body.half_width().max(1e-3);
    // The erosion in full-resolution pixels (a world built in blocks erodes blocks).
    let eroded_px = (world.filtered.object_erode_px as usize * world.blocks.block) as f32;
    let worlds: Vec<World> = (0..n)
        .map(|s| {
            let key = mix(model.seed ^ mix(s as u64 + 1));
            let k = (model.depth_scale * normal(key, 1)).exp();
            let grow_px = eroded_px + model.mask_px * normal(key, 2);
            let grow = grow_px * depth / noise.focal_px.max(1.0);
            let h = (1.0 + grow / radius).max(0.25);
            World {
                inv_scale: 1.0 / k,
                inv_mask: 1.0 / h,
                thickness: (model.thickness * normal(key, 3)).exp(),
                key,
            }
        })
        .collect();
    let judge = Judge {
        world,
        body,
        noise,
        model,
        worlds: &worlds,
        start,
    };
    // Frames over the cores: each frame's verdicts in every world.
    let t_all: Vec<usize> = (0..frames.len()).collect();
    let (a, b) = t_all.split_at(frames.len() / 2);
    let verdicts = |ts: &[usize]| -> Vec<Vec<bool>> {
        ts.iter()
            .map(|&t| judge.frame(&frames[t], motion.rotations.get(t)))
            .collect()
    };
    let (mut unsafe_at, rest) = crate::parallel::side_by_side(|| verdicts(a), || verdicts(b));
    unsafe_at.extend(rest);
    summarise(model, &unsafe_at)
}

/// P(violation), its interval, the per-frame risk and where it concentrates, from each
/// frame's verdict in each world.
fn summarise(model: &PerceptionModel, unsafe_at: &[Vec<bool>]) -> Risk {
    let n = model.samples.min(MAX_SAMPLES);
    let violated = (0..n).filter(|&s| unsafe_at.iter().any(|f| f[s])).count();
    let per_frame: Vec<f32> = unsafe_at
        .iter()
        .map(|f| f.iter().filter(|&&u| u).count() as f32 / n as f32)
        .collect();
    let top = per_frame.iter().copied().fold(0.0, f32::max);
    let mut concentrated: Vec<[usize; 2]> = Vec::new();
    if top > 0.0 {
        for (t, &r) in per_frame.iter().enumerate() {
            if r < 0.5 * top {
                continue;
            }
            match concentrated.last_mut() {
                Some(last) if last[1] + 1 == t => last[1] = t,
                _ => concentrated.push([t, t]),
            }
        }
    }
    Risk {
        model: *model,
        p_violation: violated as f32 / n as f32,
        interval_90: wilson_90(violated, n),
        per_frame,
        concentrated,
    }
}

/// The 90 % Wilson score interval of `k` successes in `n` trials.
pub fn wilson_90(k: usize, n: usize) -> [f32; 2] {
    if n == 0 {
        return [0.0, 1.0];
    }
    let z = 1.644_854_f64;
    let (n, p) = (n as f64, k as f64 / n as f64);
    let d = 1.0 + z * z / n;
    let centre = (p + z * z / (2.0 * n)) / d;
    let half = z * (p * (1.0 - p) / n + z * z / (4.0 * n * n)).sqrt() / d;
    [
        (centre - half).max(0.0) as f32,
        (centre + half).min(1.0) as f32,
    ]
}

/// What judges one frame in every sampled world.
struct Judge<'a> {
    world: &'a WorldState,
    body: &'a Body,
    noise: &'a FrameNoise,
    model: &'a PerceptionModel,
    worlds: &'a [World],
    /// p₀, grid frame.
    start: Vec3,
}

impl Judge<'_> {
    /// Whether the body at `p` (turned by `rotation`) is unsafe in each sampled world.
    ///
    /// A point is judged in each world only where some world could judge it otherwise
    /// than "safe": a world moves a point relative to the body by at most `reach` (the
    /// displacement rescaled, the mask's error at the body's edge, 4σ of depth noise),
    /// so a point outside a face plane by more than `reach` less the tolerance is safe in
    /// all of them (the resting contact below the body, everything around it).
    fn frame(&self, p: &Vec3, rotation: Option<&Mat3>) -> Vec<bool> {
        let world = self.world;
        let tol = world.config.contact_tolerance_m;
        let Some((hull, planes)) = self.body.shape(rotation.is_some()) else {
            return vec![false; self.worlds.len()];
        };
        let (min, max) = self.body.posed_bounds(rotation);
        let moved = p - self.start;
        let far = |f: fn(&World) -> f32| self.worlds.iter().map(f).fold(0.0, f32::max);
        let shift = moved.norm() * far(|w| (1.0 - w.inv_scale).abs())
            + self.body.radius() * far(|w| (w.inv_mask - 1.0).abs());
        let tol_least = tol
            * self
                .worlds
                .iter()
                .map(|w| w.inv_scale)
                .fold(f32::INFINITY, f32::min);
        let reach_of = |q: &Vec3| shift + 4.0 * self.noise_at(q.norm());
        let margin = Vec3::repeat(reach_of(&(p + max)) + 2.0 * tol);
        let (lo, hi) = (p + min - margin, p + max + margin);
        let back = rotation.map(|r| r.transpose());
        // q' (a point as one world has it) in the seen body's frame for that world.
        let local = |q: &Vec3, w: &World| {
            let x = q - self.start - moved * w.inv_scale;
            let x = back.as_ref().map_or(x, |b| b * x);
            Vec3::new(x.x * w.inv_mask, x.y * w.inv_mask, x.z)
        };
        let nominal = |q: &Vec3| {
            let x = q - p;
            back.as_ref().map_or(x, |b| b * x)
        };

        let mut unsafe_in = vec![false; self.worlds.len()];
        let tol_most = tol * self.worlds.iter().map(|w| w.inv_scale).fold(0.0, f32::max);
        // Obstacle points deeper than the contact tolerance.
        for (q, _) in world.obstacle_points.in_box(&lo, &hi) {
            let (out, reach) = (plane_excess(planes, &nominal(q)), reach_of(q));
            if out >= reach - tol_least {
                continue;
            }
            if -out - reach > tol_most {
                // Deeper than the tolerance in every world.
                unsafe_in.fill(true);
                break;
            }
            let sigma = self.noise_at(q.norm());
            for (s, w) in self.worlds.iter().enumerate() {
                if !unsafe_in[s] {
                    let q = jitter(q, sigma, w.key);
                    unsafe_in[s] = depth_beyond(planes, &local(&q, w), tol * w.inv_scale).is_some();
                }
            }
        }
        // Unseen voxels the sampled thickness occupies, centre in the body.
        for i in world.grid.voxels_in_box(&lo, &hi) {
            if world.behind.0[i] <= 0.0 {
                continue;
            }
            let v = world.grid.center_in_grid(world.grid.coords(i));
            if plane_excess(planes, &nominal(&v)) >= shift - tol_least {
                continue;
            }
            for (s, w) in self.worlds.iter().enumerate() {
                if !unsafe_in[s] && world.behind.occupied(i, w.thickness) {
                    unsafe_in[s] = depth_beyond(planes, &local(&v, w), tol * w.inv_scale).is_some();
                }
            }
        }
        let near = Near {
            p,
            lo: &lo,
            hi: &hi,
            hull,
            planes,
            shift,
            nominal: &nominal,
            local: &local,
        };
        self.hazards(&near, &mut unsafe_in);
        unsafe_in
    }

    /// Marks the worlds in which a risky hazard comes within the unsafe clearance of the
    /// body `near` describes: exactly (the hull's distance) only for the hazards some world
    /// could bring within it.
    fn hazards(&self, near: &Near, unsafe_in: &mut [bool]) {
        use parry3d::math::{Pose, Vector};
        use parry3d::query::PointQuery;
        let world = self.world;
        let reach = Vec3::repeat(HAZARD_CLEARANCE_M);
        let spill = world.spill_column_m;
        let below = Vec3::new(0.0, 0.0, spill);
        let bottom = near.p.z + self.body.posed_bounds(None).0.z;
        let k_most = self
            .worlds
            .iter()
            .map(|w| 1.0 / w.inv_scale)
            .fold(0.0, f32::max);
        let distance = |x: &Vec3| {
            near.hull
                .distance_to_point(&Pose::IDENTITY, Vector::new(x.x, x.y, x.z), true)
        };
        for (h, _) in world
            .hazard_points
            .in_box(&(near.lo - reach - below), &(near.hi + reach))
            .filter(|(_, r)| *r >= HAZARD_RISK_MIN)
        {
            let mut h = *h;
            // Within the spill column the hazard rises to the body's bottom.
            if spill > 0.0 && bottom > h.z {
                h.z = bottom.min(h.z + spill);
            }
            let sigma = self.noise_at(h.norm());
            let reach = near.shift + 4.0 * sigma;
            // The face planes bound the distance from below; the hull's distance is
            // taken only where that bound lets some world within the clearance.
            let x = (near.nominal)(&h);
            let bound = planes_bound(near.planes, &x);
            if (bound - reach) * k_most >= HAZARD_CLEARANCE_M {
                continue;
            }
            let d = distance(&x);
            if (d - reach) * k_most >= HAZARD_CLEARANCE_M {
                continue;
            }
            if (d + reach) * k_most < HAZARD_CLEARANCE_M {
                // Within the clearance in every world.
                unsafe_in.fill(true);
                return;
            }
            for (s, w) in self.worlds.iter().enumerate() {
                if !unsafe_in[s] {
                    let x = (near.local)(&jitter(&h, sigma, w.key), w);
                    let k = 1.0 / w.inv_scale;
                    unsafe_in[s] = planes_bound(near.planes, &x) * k < HAZARD_CLEARANCE_M
                        && distance(&x) * k < HAZARD_CLEARANCE_M;
                }
            }
        }
    }

    /// The per-pixel depth noise σ at distance `d` from the camera.
    fn noise_at(&self, d: f32) -> f32 {
        self.noise.depth.sigma(d).max(self.model.depth_noise * d)
    }
}

/// The body in one frame as [`Judge::hazards`] reads it: its centroid, the box the
/// sampled worlds reach, its hull and face planes, how far a world moves a point
/// relative to it (but depth noise), and a point in its frame as seen and in one world.
struct Near<'a> {
    p: &'a Vec3,
    lo: &'a Vec3,
    hi: &'a Vec3,
    hull: &'a parry3d::shape::ConvexPolyhedron,
    planes: &'a [(Vec3, f32)],
    shift: f32,
    nominal: &'a dyn Fn(&Vec3) -> Vec3,
    local: &'a dyn Fn(&Vec3, &World) -> Vec3,
}

/// How far `x` lies outside the face plane it is farthest outside of (negative inside:
/// minus its depth), for the convex body of face planes `planes`: a lower bound on its
/// distance to the body.
#[inline]
fn plane_excess(planes: &[(Vec3, f32)], x: &Vec3) -> f32 {
    planes
        .iter()
        .map(|(n, o)| n.dot(x) - o)
        .fold(f32::MIN, f32::max)
}

/// A lower bound on the distance from `x` to the convex body of face planes `planes`
/// (0 inside).
#[inline]
fn planes_bound(planes: &[(Vec3, f32)], x: &Vec3) -> f32 {
    plane_excess(planes, x).max(0.0)
}

/// `q` moved along its camera ray (the grid frame's origin is the camera) by σ·n, n the
/// world's normal draw for this point.
#[inline]
fn jitter(q: &Vec3, sigma: f32, key: u64) -> Vec3 {
    let bits =
        (q.x.to_bits() as u64) ^ ((q.y.to_bits() as u64) << 21) ^ ((q.z.to_bits() as u64) << 42);
    let n = quick_normal(key ^ mix(bits));
    let d = q.norm();
    if d > 0.0 {
        q * (1.0 + sigma * n / d)
    } else {
        *q
    }
}

/// SplitMix64's finaliser: a well-mixed 64-bit hash.
#[inline]
fn mix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// A nearly standard normal draw from one hash (Irwin–Hall: the sum of four 16-bit
/// uniforms, centred and scaled to unit variance; within ±3.46): the per-point noise,
/// drawn millions of times, where Box–Muller's logarithm and cosine would dominate.
#[inline]
fn quick_normal(key: u64) -> f32 {
    let h = mix(key);
    let u = |s: u32| ((h >> s) & 0xFFFF) as f32;
    let root3 = 3.0f32.sqrt();
    (u(0) + u(16) + u(32) + u(48)) * (root3 / 65_536.0) - 2.0 * root3
}

/// A standard normal draw, the `stream`-th of `key` (Box–Muller on two hashed uniforms).
#[inline]
fn normal(key: u64, stream: u64) -> f32 {
    let a = mix(key ^ stream.wrapping_mul(0xD6E8_FEB8_6659_FD93));
    let b = mix(a);
    let u1 = ((a >> 11) as f64 + 0.5) / (1u64 << 53) as f64;
    let u2 = (b >> 11) as f64 / (1u64 << 53) as f64;
    ((-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()) as f32
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normal_draws_are_standard() {
        let xs: Vec<f64> = (0..20_000).map(|i| normal(mix(i), 1) as f64).collect();
        let mean = xs.iter().sum::<f64>() / xs.len() as f64;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / xs.len() as f64;
        assert!(mean.abs() < 0.03, "{mean}");
        assert!((var - 1.0).abs() < 0.05, "{var}");
        let beyond = xs.iter().filter(|x| x.abs() > 1.96).count() as f64 / xs.len() as f64;
        assert!((beyond - 0.05).abs() < 0.01, "{beyond}");
        let quick: Vec<f64> = (0..20_000).map(|i| quick_normal(i) as f64).collect();
        let mean = quick.iter().sum::<f64>() / quick.len() as f64;
        let var = quick.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / quick.len() as f64;
        assert!(
            mean.abs() < 0.03 && (var - 1.0).abs() < 0.05,
            "{mean} {var}"
        );
    }

    #[test]
    fn wilson_interval_holds_the_share() {
        let [lo, hi] = wilson_90(0, 32);
        assert_eq!(lo, 0.0);
        assert!(hi > 0.05 && hi < 0.1, "{hi}");
        let [lo, hi] = wilson_90(16, 32);
        assert!(lo < 0.5 && hi > 0.5 && (0.5 - lo - (hi - 0.5)).abs() < 1e-6);
        assert!(lo > 0.3 && hi < 0.7);
    }

    #[test]
    fn risk_concentrates_where_most_worlds_fail() {
        let model = PerceptionModel {
            samples: 4,
            ..Default::default()
        };
        let frame = |v: [bool; 4]| v.to_vec();
        let at = [
            frame([false; 4]),
            frame([true, false, false, false]),
            frame([true, true, true, false]),
            frame([true, true, false, false]),
            frame([false; 4]),
        ];
        let r = summarise(&model, &at);
        assert_eq!(r.p_violation, 0.75);
        assert_eq!(r.per_frame, vec![0.0, 0.25, 0.75, 0.5, 0.0]);
        assert_eq!(r.concentrated, vec![[2, 3]]);
        assert_eq!(
            r.describe().split(',').next(),
            Some("0.75 (90 %: 0.36–0.94")
        );
    }

    #[test]
    fn a_model_out_of_range_is_refused() {
        let bad = PerceptionModel {
            depth_scale: f32::NAN,
            ..Default::default()
        };
        assert!(bad.validate().expect_err("NaN").contains("depth_scale"));
        let many = PerceptionModel {
            samples: MAX_SAMPLES + 1,
            ..Default::default()
        };
        assert!(many.validate().is_err());
    }
}
