//! Rotations (SO(3)) as the planner uses them: exp and log (rotation vectors, radians),
//! the angle between two orientations, the tilt from up and its limit (the swing–twist
//! split), and the angular acceleration of a sequence.

use crate::math::{Mat3, Vec3};

/// The rotation with rotation vector `v` (axis × angle, radians): exp(v).
pub fn exp(v: &Vec3) -> Mat3 {
    nalgebra::Rotation3::new(*v).into_inner()
}

/// The rotation vector of `r` (axis × angle, angle in [0, π]): log(r).
///
/// Written out rather than taken from nalgebra's `scaled_axis`, which reads the angle
/// from acos((tr R − 1)/2) and gives NaN where rounding puts the trace of a product of
/// rotations a hair above 3. Here the angle is atan2(|w|, tr R − 1) with w = 2 sin θ · axis
/// the antisymmetric part (finite for any matrix); near π, where w vanishes, the axis
/// comes from the symmetric part (R + I)/2 ≈ a aᵀ, signed by w.
pub fn log(r: &Mat3) -> Vec3 {
    let w = Vec3::new(
        r[(2, 1)] - r[(1, 2)],
        r[(0, 2)] - r[(2, 0)],
        r[(1, 0)] - r[(0, 1)],
    );
    let s = w.norm();
    let angle = s.atan2(r.trace() - 1.0);
    if angle < 1e-6 {
        // exp(v) ≈ I + [v]×: w = 2v.
        return w * 0.5;
    }
    if std::f32::consts::PI - angle > 1e-3 {
        return w * (angle / s);
    }
    let b = (r + Mat3::identity()) * 0.5;
    let column = (0..3)
        .map(|j| b.column(j).into_owned())
        .max_by(|x, y| x.norm_squared().total_cmp(&y.norm_squared()))
        .unwrap_or_else(Vec3::x);
    let mut axis = column.try_normalize(1e-12).unwrap_or_else(Vec3::x);
    if axis.dot(&w) < 0.0 {
        axis = -axis;
    }
    axis * angle
}

/// The angle of the rotation `a⁻¹ b`, radians: how far apart two orientations are.
pub fn angle_between(a: &Mat3, b: &Mat3) -> f32 {
    let c = ((a.transpose() * b).trace() - 1.0) * 0.5;
    c.clamp(-1.0, 1.0).acos()
}

/// The tilt of `r`: the angle between `r · up` and `up`, radians.
pub fn tilt(r: &Mat3, up: &Vec3) -> f32 {
    (r * up).dot(up).clamp(-1.0, 1.0).acos()
}

/// `r` with its tilt limited to `max` radians and its turn about `up` kept: r = S·T with
/// T a turn about up (the twist) and S a rotation about an axis perpendicular to up (the
/// swing, whose angle is the tilt); S's angle is clamped.
pub fn limit_tilt(r: &Mat3, up: &Vec3, max: f32) -> Mat3 {
    let tilted = tilt(r, up);
    if tilted <= max {
        return *r;
    }
    let q = nalgebra::UnitQuaternion::from_matrix(r);
    let v = q.vector();
    let along = up * v.dot(up);
    let twist = nalgebra::Quaternion::new(q.w, along.x, along.y, along.z);
    let twist = if twist.norm() < 1e-9 {
        nalgebra::UnitQuaternion::identity()
    } else {
        nalgebra::UnitQuaternion::from_quaternion(twist)
    };
    let swing = q * twist.inverse();
    let (axis, angle) = swing
        .axis_angle()
        .unwrap_or((nalgebra::Vector3::x_axis(), 0.0));
    let swing = nalgebra::UnitQuaternion::from_axis_angle(&axis, angle.min(max));
    (swing * twist).to_rotation_matrix().into_inner()
}

/// Mean ‖ω_{t+1} − ω_t‖ with ω_t = log(R_{t+1} R_tᵀ), radians per frame²: the angular
/// counterpart of the acceleration metric.
pub fn angular_acceleration(rotations: &[Mat3]) -> f32 {
    if rotations.len() < 3 {
        return 0.0;
    }
    let omega: Vec<Vec3> = rotations
        .windows(2)
        .map(|w| log(&(w[1] * w[0].transpose())))
        .collect();
    let s: f32 = omega.windows(2).map(|w| (w[1] - w[0]).norm()).sum();
    s / (rotations.len() - 2) as f32
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn log_inverts_exp_from_zero_to_a_half_turn_and_stays_finite() {
        let axis = Vec3::new(0.3, -0.8, 0.5).normalize();
        for angle in [0.0, 1e-7, 1e-3, 0.5, 1.5, 3.0, std::f32::consts::PI - 1e-4] {
            let v = axis * angle;
            let back = log(&exp(&v));
            assert!((back - v).norm() < 2e-4, "{angle}: {back} vs {v}");
        }
        // A product of rotations whose trace rounds a hair above 3.
        let a = exp(&(axis * 0.3));
        let near = a * a.transpose() * (1.0 + 1e-6);
        assert!(near.trace() > 3.0);
        assert!(log(&near).iter().all(|c| c.is_finite()));
        // Exactly half a turn: the axis up to its sign.
        let half = log(&exp(&(Vec3::z() * std::f32::consts::PI)));
        assert!(
            (half.abs() - Vec3::z() * std::f32::consts::PI).norm() < 1e-3,
            "{half}"
        );
    }
}
