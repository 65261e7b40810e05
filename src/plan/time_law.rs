//! The time law that turns the refined curve into T frame positions (default 49, DaS's
//! length): the arc length travelled by frame t is L · s(t/(T−1)) with the minimum-jerk
//! profile s(τ) = 10τ³ − 15τ⁴ + 6τ⁵. Velocity and acceleration are zero at both ends, so
//! the object starts and ends at rest instead of teleporting into motion.

use crate::math::Vec3;

use super::refine::{cumulative_lengths, point_at_length};

/// DaS's frame count.
pub const DAS_FRAMES: usize = 49;

/// The minimum-jerk progress s(τ) for τ in [0, 1].
#[inline]
pub fn min_jerk(tau: f32) -> f32 {
    let t = tau.clamp(0.0, 1.0);
    t * t * t * (10.0 + t * (-15.0 + 6.0 * t))
}

/// Places `frames` positions along the polyline `curve` with the minimum-jerk law.
pub fn resample_in_time(curve: &[Vec3], frames: usize) -> Vec<Vec3> {
    let frames = frames.max(2);
    if curve.len() < 2 {
        return vec![curve.first().copied().unwrap_or_else(Vec3::zeros); frames];
    }
    let cum = cumulative_lengths(curve);
    let total = cum.last().copied().unwrap_or(0.0);
    (0..frames)
        .map(|t| {
            point_at_length(
                curve,
                &cum,
                total * min_jerk(t as f32 / (frames - 1) as f32),
            )
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn starts_and_ends_at_rest() {
        let line = [Vec3::zeros(), Vec3::new(1.0, 0.0, 0.0)];
        let f = resample_in_time(&line, DAS_FRAMES);
        assert_eq!(f.len(), 49);
        let v0 = (f[1] - f[0]).norm();
        let vmid = (f[25] - f[24]).norm();
        let v_end = (f[48] - f[47]).norm();
        assert!(v0 < 0.05 * vmid && v_end < 0.05 * vmid);
        assert!((f[48] - line[1]).norm() < 1e-6);
        assert!((min_jerk(0.5) - 0.5).abs() < 1e-6);
    }
}
