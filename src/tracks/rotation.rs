//! The object's rotation in a video, from its foreground tracks: per frame, the rigid
//! motion that best maps the tracks' frame-0 positions to their positions in that frame
//! (Kabsch / Umeyama without scale: the least-squares rotation from the SVD of the
//! cross-covariance, its determinant forced to +1), and that rotation smoothed on SO(3).

use crate::math::{Mat3, Vec3};
use crate::plan::so3::{exp, log};

use super::spatracker::Tracks;

/// Rotations smaller than this over the whole video are the tracker's noise, not a turn,
/// degrees.
pub const NOISE_TURN_DEG: f32 = 0.5;

/// The rotation R and translation t minimising Σ‖R·a_i + t − b_i‖² (Kabsch; Umeyama's
/// method with the scale fixed at 1). `None` for fewer than three pairs or a degenerate
/// set (all points on a line).
pub fn kabsch(a: &[Vec3], b: &[Vec3]) -> Option<(Mat3, Vec3)> {
    let n = a.len().min(b.len());
    if n < 3 {
        return None;
    }
    // In double precision: the cross-covariance of many nearby points loses digits in f32.
    let mean = |v: &[Vec3]| {
        v[..n]
            .iter()
            .fold(nalgebra::Vector3::<f64>::zeros(), |s, p| {
                s + p.cast::<f64>()
            })
            / n as f64
    };
    let (ca, cb) = (mean(a), mean(b));
    let mut h = nalgebra::Matrix3::<f64>::zeros();
    for i in 0..n {
        h += (a[i].cast::<f64>() - ca) * (b[i].cast::<f64>() - cb).transpose();
    }
    let svd = h.svd(true, true);
    let (u, v_t) = (svd.u?, svd.v_t?);
    let mut s = svd.singular_values;
    s.as_mut_slice().sort_by(|x, y| y.total_cmp(x));
    if s[1] <= 1e-12 * s[0].max(1e-30) {
        return None;
    }
    let v = v_t.transpose();
    let d = (v * u.transpose()).determinant().signum();
    let fix = nalgebra::Matrix3::from_diagonal(&nalgebra::Vector3::new(1.0, 1.0, d));
    let r = v * fix * u.transpose();
    let t = cb - r * ca;
    Some((r.cast::<f32>(), t.cast::<f32>()))
}

/// [`kabsch`] robust to tracks that do not move with the object (a mask that bleeds onto
/// the background, a track that slips): fitted, then refitted twice on the pairs whose
/// residual is within three times the median residual (at least [`INLIER_M`]).
pub fn kabsch_trimmed(a: &[Vec3], b: &[Vec3]) -> Option<(Mat3, Vec3)> {
    let mut fit = kabsch(a, b)?;
    for _ in 0..2 {
        let residual: Vec<f32> = a
            .iter()
            .zip(b)
            .map(|(p, q)| (fit.0 * p + fit.1 - q).norm())
            .collect();
        let mut sorted = residual.clone();
        let limit = (3.0 * crate::math::median_in_place(&mut sorted)).max(INLIER_M);
        let (ia, ib): (Vec<Vec3>, Vec<Vec3>) = a
            .iter()
            .zip(b)
            .zip(&residual)
            .filter(|(_, r)| **r <= limit)
            .map(|((p, q), _)| (*p, *q))
            .unzip();
        if ia.len() == a.len() {
            break;
        }
        match kabsch(&ia, &ib) {
            Some(f) => fit = f,
            None => break,
        }
    }
    Some(fit)
}

/// Residual under which a track always counts as moving with the object, metres.
pub const INLIER_M: f32 = 0.005;

/// The object's rigid motion at each frame of `tracks` relative to frame 0, (R_t, t_t)
/// with p_t ≈ R_t p_0 + t_t: [`kabsch_trimmed`] over the foreground tracks (`fg`) visible
/// in both frames (score ≥ `visibility_min`); a frame with fewer than three such tracks
/// keeps the previous frame's motion.
pub fn track_motions(tracks: &Tracks, fg: &[bool], visibility_min: f32) -> Vec<(Mat3, Vec3)> {
    let n = tracks.points;
    let seen = |t: usize, k: usize| tracks.visibs[t * n + k] >= visibility_min;
    let mut out = Vec::with_capacity(tracks.frames);
    let mut last = (Mat3::identity(), Vec3::zeros());
    for t in 0..tracks.frames {
        let (mut a, mut b) = (Vec::new(), Vec::new());
        for k in (0..n).filter(|&k| fg[k] && seen(0, k) && seen(t, k)) {
            a.push(crate::math::vec3(tracks.at(0, k)));
            b.push(crate::math::vec3(tracks.at(t, k)));
        }
        if t > 0
            && let Some(motion) = kabsch_trimmed(&a, &b)
        {
            last = motion;
        }
        out.push(if t == 0 {
            (Mat3::identity(), Vec3::zeros())
        } else {
            last
        });
    }
    out
}

/// `rotations` smoothed on SO(3): each frame's rotation moved to the mean of its
/// neighbours within `half_window` frames on both sides (fewer near the ends, so a
/// steady turn is kept to its last frame), taken in the tangent space at it
/// (R̄_t = R_t · exp(mean_k log(R_tᵀ R_k))); the first frame stays the identity.
pub fn smooth_rotations(rotations: &[Mat3], half_window: usize) -> Vec<Mat3> {
    let n = rotations.len();
    (0..n)
        .map(|t| {
            if t == 0 {
                return Mat3::identity();
            }
            let h = half_window.min(t).min(n - 1 - t);
            let (a, b) = (t - h, t + h);
            let r = rotations[t];
            let mean = (a..=b)
                .map(|k| log(&(r.transpose() * rotations[k])))
                .sum::<Vec3>()
                / (b - a + 1) as f32;
            r * exp(&mean)
        })
        .collect()
}

/// The largest angle of `rotations` from the identity, degrees.
pub fn largest_turn_deg(rotations: &[Mat3]) -> f32 {
    rotations
        .iter()
        .map(|r| crate::plan::so3::angle_between(&Mat3::identity(), r).to_degrees())
        .fold(0.0, f32::max)
}

/// The rotation at time fraction `tau` ∈ [0, 1] of `rotations` (equally spaced frames),
/// interpolated on the geodesic between the two frames around it.
pub fn rotation_at(rotations: &[Mat3], tau: f32) -> Mat3 {
    let Some(last) = rotations.len().checked_sub(1) else {
        return Mat3::identity();
    };
    let x = tau.clamp(0.0, 1.0) * last as f32;
    let i = (x.floor() as usize).min(last);
    let j = (i + 1).min(last);
    let f = x - i as f32;
    let (a, b) = (rotations[i], rotations[j]);
    a * exp(&(log(&(a.transpose() * b)) * f))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kabsch_recovers_a_rotation_and_refuses_a_line() {
        let r = exp(&Vec3::new(0.3, -0.5, 0.9));
        let t = Vec3::new(0.1, -0.2, 0.05);
        let a: Vec<Vec3> = (0..20)
            .map(|i| {
                let f = i as f32;
                Vec3::new((f * 0.37).sin(), (f * 0.71).cos(), (f * 1.3).sin() * 0.5) * 0.1
            })
            .collect();
        let b: Vec<Vec3> = a.iter().map(|p| r * p + t).collect();
        let (r2, t2) = kabsch(&a, &b).expect("rotation");
        assert!((r2 - r).norm() < 1e-4 && (t2 - t).norm() < 1e-5);
        let line: Vec<Vec3> = (0..5).map(|i| Vec3::x() * i as f32).collect();
        assert!(kabsch(&line, &line).is_none());
    }

    #[test]
    fn trimmed_kabsch_ignores_tracks_that_stay_behind() {
        let r = exp(&Vec3::new(0.0, 0.6, 0.0));
        let t = Vec3::new(0.2, 0.0, 0.0);
        let a: Vec<Vec3> = (0..40)
            .map(|i| {
                let f = i as f32;
                Vec3::new((f * 0.37).sin(), (f * 0.71).cos(), (f * 1.3).sin()) * 0.05
            })
            .collect();
        // A quarter of the tracks are background the mask bled onto: they do not move.
        let b: Vec<Vec3> = a
            .iter()
            .enumerate()
            .map(|(i, p)| if i % 4 == 0 { *p } else { r * p + t })
            .collect();
        let plain = kabsch(&a, &b).expect("fit");
        let (trimmed, _) = kabsch_trimmed(&a, &b).expect("fit");
        assert!((trimmed - r).norm() < 1e-4, "{trimmed} vs {r}");
        assert!(
            (plain.0 - r).norm() > 1e-2,
            "the outliers should bias the plain fit"
        );
    }

    #[test]
    fn smoothing_keeps_a_steady_turn_and_the_start() {
        let r: Vec<Mat3> = (0..20)
            .map(|t| exp(&(Vec3::z() * (t as f32 * 0.05))))
            .collect();
        let s = smooth_rotations(&r, 2);
        assert_eq!(s[0], Mat3::identity());
        // Inside, a steady turn is its own mean.
        assert!((s[10] - r[10]).norm() < 1e-5);
        let mid = rotation_at(&r, 0.5);
        let expected = exp(&(Vec3::z() * (9.5 * 0.05)));
        assert!((mid - expected).norm() < 1e-5);
    }
}
