//! Continuous refinement (appendix "Continuous refinement"): the seed becomes a clamped
//! uniform cubic B-spline with a small set of control points c_0..c_{K−1}, sampled at M
//! points p_0..p_{M−1} (p_0 = c_0 = q_s, p_{M−1} = c_{K−1}), and the control points
//! minimise
//!
//! E = E_G + E_V + λ_dyn E_dyn + λ_anchor E_anchor, with
//!
//! - E_G = Σ_i ½ (M−1) Δp_iᵀ G(m_i) Δp_i — the discretised ∫ ½ γ̇ᵀ G γ̇ ds (Eq. 5), m_i the
//!   segment midpoints, G trilinear;
//! - E_V = Σ_i |Δp_i| V(m_i) — the potential along the curve, weighted by arc length
//!   exactly as in the seed's edge cost, so seed and refinement share one objective;
//! - E_dyn = Σ_k ‖c_{k+1} − 2c_k + c_{k−1}‖² (the appendix's formula, on the control points);
//! - E_anchor = Σ_k ‖c_k − a_k‖², a_k the seed (or the source track) at the same arc length;
//! - E_via = μ Σ_j max(0, d_j − r_via)², d_j the distance from via-point v_j to the
//!   nearest sample after the previous via-point's: the curve passes each via-point in
//!   order within r_via, at a parameter it chooses (a stiff penalty, μ = [`VIA_STIFFNESS`]).
//!
//! The solver is projected gradient descent with an analytic gradient (trilinear field
//! gradients chained through the spline basis) and a backtracking step in metres: the
//! start stays fixed, the end is projected into the goal ball, and a step is accepted only
//! if the energy drops and the sampled curve stays in free C-space (contact zones at the
//! two ends excepted). Every accepted energy is recorded for display.

use serde::{Deserialize, Serialize};

use crate::math::Vec3;
use crate::plan::CostField;
use crate::plan::cost_field::{ISO, POTENTIAL, UP};
use crate::world::WorldState;

/// Refinement sizes and limits.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct RefineSettings {
    /// Control points K (at least 4).
    pub control_points: usize,
    /// Curve samples M used by the energy.
    pub samples: usize,
    /// Maximum gradient steps.
    pub max_iterations: usize,
}

impl Default for RefineSettings {
    fn default() -> Self {
        Self {
            control_points: 12,
            samples: 48,
            max_iterations: 80,
        }
    }
}

/// The energy terms of one curve.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct EnergyTerms {
    pub metric: f32,
    pub potential: f32,
    pub dynamics: f32,
    pub anchor: f32,
    /// E_via (0 without via-points).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub via: f32,
    pub total: f32,
}

fn is_zero(v: &f32) -> bool {
    *v == 0.0
}

/// μ of E_via: a via-point missed by 1 mm costs as much as a few centimetres of path
/// (the other terms' gradients are ~10²; μ·2·10⁻³ outweighs them).
pub const VIA_STIFFNESS: f32 = 1.0e5;

/// Result of [`refine`].
#[derive(Clone, Debug, PartialEq)]
pub struct Refined {
    /// Final control points, grid frame.
    pub control: Vec<Vec3>,
    /// Total energy after each accepted step (first entry: the initial curve).
    pub energy_trace: Vec<f32>,
    pub terms: EnergyTerms,
    pub iterations: usize,
    /// Why the seed was kept unrefined, when it was.
    pub skipped: Option<String>,
    /// How far the curve misses its farthest via-point beyond r_via, metres (0: passes
    /// them all).
    pub via_excess_m: f32,
    /// The work done, over every rung of [`refine_escalating`]'s ladder: steps, and
    /// energy and feasibility evaluations.
    pub spent_iterations: usize,
    pub evaluations: usize,
}

/// The four non-zero basis functions of a clamped uniform cubic B-spline with `k`
/// control points at parameter `u` in [0, 1]: `(first control index, weights)`.
pub fn basis(k: usize, u: f32) -> (usize, [f32; 4]) {
    let spans = (k - 3) as f32;
    let knot = |i: isize| -> f32 { ((i - 3).clamp(0, k as isize - 3)) as f32 / spans };
    let u = u.clamp(0.0, 1.0);
    let span = ((u * spans).floor() as usize).min(k - 4) + 3;
    let mut n = [0f32; 4];
    let mut left = [0f32; 4];
    let mut right = [0f32; 4];
    n[0] = 1.0;
    for j in 1..=3usize {
        left[j] = u - knot(span as isize + 1 - j as isize);
        right[j] = knot(span as isize + j as isize) - u;
        let mut saved = 0.0;
        for r in 0..j {
            let denom = right[r + 1] + left[j - r];
            let temp = if denom.abs() > 1e-12 {
                n[r] / denom
            } else {
                0.0
            };
            n[r] = saved + right[r + 1] * temp;
            saved = left[j - r] * temp;
        }
        n[j] = saved;
    }
    (span - 3, n)
}

/// The sampling of a spline: for each of `m` samples, its basis.
pub fn sampling(k: usize, m: usize) -> Vec<(usize, [f32; 4])> {
    (0..m)
        .map(|i| basis(k, i as f32 / (m - 1) as f32))
        .collect()
}

/// Evaluates the curve at the samples.
pub fn evaluate(control: &[Vec3], samp: &[(usize, [f32; 4])]) -> Vec<Vec3> {
    samp.iter()
        .map(|(first, w)| (0..4).map(|j| control[first + j] * w[j]).sum())
        .collect()
}

/// Cumulative arc lengths of a polyline: `[0, |p1 − p0|, …, total]`.
pub fn cumulative_lengths(points: &[Vec3]) -> Vec<f32> {
    let mut cum = Vec::with_capacity(points.len());
    let mut total = 0.0;
    cum.push(0.0);
    for w in points.windows(2) {
        total += (w[1] - w[0]).norm();
        cum.push(total);
    }
    cum
}

/// Resamples a polyline into `n` points equally spaced by arc length.
pub fn resample_polyline(points: &[Vec3], n: usize) -> Vec<Vec3> {
    if points.len() < 2 || n < 2 {
        return vec![points.first().copied().unwrap_or_else(Vec3::zeros); n.max(1)];
    }
    let cum = cumulative_lengths(points);
    let total = cum.last().copied().unwrap_or(0.0);
    (0..n)
        .map(|i| {
            let s = total * i as f32 / (n - 1) as f32;
            point_at_length(points, &cum, s)
        })
        .collect()
}

/// The point at arc length `s` of a polyline with cumulative lengths `cum`.
pub fn point_at_length(points: &[Vec3], cum: &[f32], s: f32) -> Vec3 {
    let j = cum.partition_point(|&c| c < s).clamp(1, points.len() - 1);
    let seg = cum[j] - cum[j - 1];
    let t = if seg > 1e-9 {
        ((s - cum[j - 1]) / seg).clamp(0.0, 1.0)
    } else {
        0.0
    };
    points[j - 1] + (points[j] - points[j - 1]) * t
}

/// Everything the energy needs.
pub struct Problem<'a> {
    pub world: &'a WorldState,
    pub field: &'a CostField,
    pub lambda_dyn: f32,
    pub lambda_anchor: f32,
    /// Anchor targets a_k (one per control point).
    pub anchor: Vec<Vec3>,
    /// Project the end into the goal ball.
    pub end_in_goal: bool,
    /// Radii around start and end where contact (occupied voxels) is allowed.
    pub start_contact_m: f32,
    pub end_contact_m: f32,
    /// Via-points to pass in order (grid frame), and how close.
    pub vias: Vec<Vec3>,
    pub via_radius: f32,
}

/// For each via-point in order, the sample nearest to it after the previous one's, and
/// the distance: `(sample, distance)`.
pub fn via_samples(p: &[Vec3], vias: &[Vec3]) -> Vec<(usize, f32)> {
    let mut from = 0;
    vias.iter()
        .map(|v| {
            let (i, d) = (from..p.len())
                .map(|i| (i, (p[i] - v).norm()))
                .fold((from, f32::INFINITY), |b, c| if c.1 < b.1 { c } else { b });
            from = i;
            (i, d)
        })
        .collect()
}

impl Problem<'_> {
    fn energy(
        &self,
        control: &[Vec3],
        samp: &[(usize, [f32; 4])],
        grad: Option<&mut Vec<Vec3>>,
    ) -> EnergyTerms {
        let grid = &self.world.grid;
        let f = self.field;
        let p = evaluate(control, samp);
        let m = p.len();
        let scale = 0.5 * (m - 1) as f32;
        let mut gp = vec![Vec3::zeros(); m];
        let want_grad = grad.is_some();
        let mut e = EnergyTerms::default();
        for i in 0..m - 1 {
            let d = p[i + 1] - p[i];
            let mid = grid.clamp_inside(&((p[i] + p[i + 1]) * 0.5));
            let len2 = d.norm_squared();
            let len = len2.sqrt();
            // The three lanes from one lookup of the eight corners.
            let (at, g) = grid.sample_grad_cells(&f.cells, &mid);
            let lane = |l: usize| (at[l], Vec3::new(g[0][l], g[1][l], g[2][l]));
            let ((iso, giso), (up, gup), (pot, gpot)) = (lane(ISO), lane(UP), lane(POTENTIAL));
            let gd = f.goal_distance(&mid);
            let v = pot + f.goal_weight * gd * gd;
            e.metric += scale * (iso * len2 + up * d.z * d.z);
            e.potential += len * v;
            if want_grad {
                let mut gv = gpot;
                let to_goal = mid - f.goal;
                if gd > 0.0 && to_goal.norm() > 1e-9 {
                    gv += to_goal.normalize() * (2.0 * f.goal_weight * gd);
                }
                // Direct terms (d/dΔ) and field terms (d/dm, m = average of ends).
                let mut dir = (d * iso + Vec3::new(0.0, 0.0, up * d.z)) * (2.0 * scale);
                if len > 1e-9 {
                    dir += d * (v / len);
                }
                let field = (giso * len2 + gup * (d.z * d.z)) * scale + gv * len;
                gp[i + 1] += dir + field * 0.5;
                gp[i] += -dir + field * 0.5;
            }
        }
        let k = control.len();
        let mut gc = vec![Vec3::zeros(); k];
        for j in 1..k - 1 {
            let s = control[j + 1] - control[j] * 2.0 + control[j - 1];
            e.dynamics += s.norm_squared();
            if want_grad {
                let g = s * (2.0 * self.lambda_dyn);
                gc[j + 1] += g;
                gc[j] -= g * 2.0;
                gc[j - 1] += g;
            }
        }
        for j in 0..k {
            let a = control[j] - self.anchor[j];
            e.anchor += a.norm_squared();
            if want_grad {
                gc[j] += a * (2.0 * self.lambda_anchor);
            }
        }
        for ((i, d), v) in via_samples(&p, &self.vias).into_iter().zip(&self.vias) {
            let excess = d - self.via_radius;
            if excess > 0.0 {
                e.via += VIA_STIFFNESS * excess * excess;
                if want_grad && d > 1e-9 {
                    gp[i] += (p[i] - v) * (2.0 * VIA_STIFFNESS * excess / d);
                }
            }
        }
        e.total = e.metric
            + e.potential
            + self.lambda_dyn * e.dynamics
            + self.lambda_anchor * e.anchor
            + e.via;
        if let Some(out) = grad {
            for (i, (first, w)) in samp.iter().enumerate() {
                for j in 0..4 {
                    gc[first + j] += gp[i] * w[j];
                }
            }
            *out = gc;
        }
        e
    }

    /// How far the sampled curve `p` misses its farthest via-point beyond r_via.
    pub fn via_excess(&self, p: &[Vec3]) -> f32 {
        via_samples(p, &self.vias)
            .iter()
            .map(|&(_, d)| d - self.via_radius)
            .fold(0.0, f32::max)
    }

    /// Whether the sampled curve stays in free C-space (ends' contact zones excepted).
    pub fn feasible(&self, control: &[Vec3], samp: &[(usize, [f32; 4])]) -> bool {
        let p = evaluate(control, samp);
        self.polyline_feasible(&p)
    }

    /// The same check on a polyline.
    pub fn polyline_feasible(&self, p: &[Vec3]) -> bool {
        let w = self.world;
        let start = p[0];
        let end = p[p.len() - 1];
        let step = 0.5 * w.grid.cell_m;
        for seg in p.windows(2) {
            let d = seg[1] - seg[0];
            let n = ((d.norm() / step).ceil() as usize).max(1);
            for s in 0..=n {
                let q = seg[0] + d * (s as f32 / n as f32);
                // Near the ends the body may touch its support, but never sink below
                // its resting height there.
                let near_start = (q - start).norm() <= self.start_contact_m;
                let near_end = (q - end).norm() <= self.end_contact_m;
                if near_start || near_end {
                    let floor = if near_start { start.z } else { end.z };
                    if q.z < floor - 1e-4 && !w.is_free(&q) {
                        return false;
                    }
                    continue;
                }
                if !w.is_free(&q) {
                    return false;
                }
            }
        }
        true
    }

    fn project(&self, control: &mut [Vec3], start: Vec3) {
        control[0] = start;
        let n = control.len();
        if self.end_in_goal {
            let g = self.field.goal;
            let r = self.field.goal_radius;
            let d = control[n - 1] - g;
            if d.norm() > r {
                control[n - 1] = g + d.normalize() * r;
            }
            // Resting is the lowest the object may end: never below the goal state.
            if control[n - 1].z < g.z {
                control[n - 1].z = g.z;
            }
        }
    }
}

/// The contact zones of a seed polyline (grid frame), metres from each end: the first
/// (and, when it reaches the goal, the last) step of the seed plus half a cell, where
/// the body may touch its support; one cell when the seed has no intermediate point.
pub fn contact_zones(seed: &[Vec3], reached: bool, cell: f32) -> (f32, f32) {
    let n = seed.len();
    let start = if n > 2 {
        (seed[1] - seed[0]).norm() + 0.5 * cell
    } else {
        cell
    };
    let end = if reached && n > 2 {
        (seed[n - 1] - seed[n - 2]).norm() + 0.5 * cell
    } else {
        cell
    };
    (start, end)
}

/// How far beyond r_via a refined curve may miss a via-point and still count as passing
/// it (the penalty leaves a fraction of a millimetre).
pub const VIA_TOLERANCE_M: f32 = 1.0e-3;

/// Refines with each control-point count of `ladder` in turn until the smoothed seed
/// stays clear of obstacles (`skipped` is `None`) and passes its via-points, and returns
/// that try, or the last one.
/// `setup(k)` gives the problem, the initial control points and the settings for `k`
/// control points. The planner and the video editor escalate the same way.
pub fn refine_escalating<'a>(
    ladder: &[usize],
    mut setup: impl FnMut(usize) -> (Problem<'a>, Vec<Vec3>, RefineSettings),
) -> (Refined, RefineSettings) {
    let mut last: Option<(Refined, RefineSettings)> = None;
    let (mut iterations, mut evaluations) = (0, 0);
    for &k in ladder {
        let (problem, initial, settings) = setup(k);
        let r = refine(&problem, initial, &settings);
        iterations += r.spent_iterations;
        evaluations += r.evaluations;
        let done = r.skipped.is_none() && r.via_excess_m <= VIA_TOLERANCE_M;
        last = Some((r, settings));
        if done {
            break;
        }
    }
    let (mut r, settings) = last.unwrap_or_else(|| {
        let (problem, initial, settings) = setup(4);
        (refine(&problem, initial, &settings), settings)
    });
    r.spent_iterations = r.spent_iterations.max(iterations);
    r.evaluations = r.evaluations.max(evaluations);
    (r, settings)
}

/// Refines `initial` control points (grid frame; `initial[0]` is the fixed start).
pub fn refine(problem: &Problem<'_>, initial: Vec<Vec3>, settings: &RefineSettings) -> Refined {
    let k = initial.len();
    let samp = sampling(k, settings.samples.max(8));
    let start = initial[0];
    let mut c = initial;
    problem.project(&mut c, start);
    let mut grad = Vec::new();
    let mut terms = problem.energy(&c, &samp, Some(&mut grad));
    let mut trace = vec![terms.total];
    let mut evaluations = 2;
    if !problem.feasible(&c, &samp) {
        return Refined {
            control: c,
            energy_trace: trace,
            terms,
            iterations: 0,
            skipped: Some("the smoothed seed touches an obstacle; kept the seed".into()),
            via_excess_m: 0.0,
            spent_iterations: 0,
            evaluations,
        };
    }
    let cell = problem.world.grid.cell_m;
    let mut alpha = 0.5 * cell;
    let mut iterations = 0;
    let mut trial = c.clone();
    while iterations < settings.max_iterations && alpha > 1e-3 * cell {
        grad[0] = Vec3::zeros();
        let gmax = grad.iter().map(|g| g.amax()).fold(0.0, f32::max);
        if gmax <= 1e-9 {
            break;
        }
        let gsq: f32 = grad.iter().map(|g| g.norm_squared()).sum();
        let mut accepted = false;
        while alpha > 1e-3 * cell {
            for j in 0..k {
                trial[j] = c[j] - grad[j] * (alpha / gmax);
            }
            problem.project(&mut trial, start);
            let t = problem.energy(&trial, &samp, None);
            let decreases = t.total <= terms.total - 1e-4 * alpha / gmax * gsq;
            // The energy, and the feasibility where the energy decreases.
            evaluations += 1 + usize::from(decreases);
            if decreases && problem.feasible(&trial, &samp) {
                std::mem::swap(&mut c, &mut trial);
                accepted = true;
                break;
            }
            alpha *= 0.5;
        }
        iterations += 1;
        if !accepted {
            break;
        }
        let prev = terms.total;
        terms = problem.energy(&c, &samp, Some(&mut grad));
        evaluations += 1;
        trace.push(terms.total);
        alpha = (alpha * 1.6).min(4.0 * cell);
        if (prev - terms.total).abs() <= 1e-6 * prev.abs().max(1e-6) {
            break;
        }
    }
    let via_excess_m = problem.via_excess(&evaluate(&c, &samp));
    Refined {
        control: c,
        energy_trace: trace,
        terms,
        iterations,
        skipped: None,
        via_excess_m,
        spent_iterations: iterations,
        evaluations,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn basis_partition_of_unity_and_clamped_ends() {
        for k in 4..10 {
            for i in 0..=20 {
                let (_, w) = basis(k, i as f32 / 20.0);
                assert!((w.iter().sum::<f32>() - 1.0).abs() < 1e-5);
            }
            let c: Vec<Vec3> = (0..k)
                .map(|i| Vec3::new(i as f32, (i * i) as f32, 0.0))
                .collect();
            let p = evaluate(&c, &sampling(k, 11));
            assert!((p[0] - c[0]).norm() < 1e-5);
            assert!((p[10] - c[k - 1]).norm() < 1e-4);
        }
    }

    #[test]
    fn resample_is_uniform() {
        let pts = [
            Vec3::zeros(),
            Vec3::new(1.0, 0.0, 0.0),
            Vec3::new(1.0, 1.0, 0.0),
        ];
        let r = resample_polyline(&pts, 5);
        assert!((r[2] - Vec3::new(1.0, 0.0, 0.0)).norm() < 1e-5);
        assert!((r[4] - pts[2]).norm() < 1e-5);
    }
}
