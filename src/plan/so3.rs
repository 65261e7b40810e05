//! Rotations (SO(3)) as the planner uses them: exp and log (rotation vectors, radians),
//! the angle between two orientations, the tilt from up and its limit (the swing–twist
//! split), and the angular acceleration of a sequence.

use crate::math::{Mat3, Vec3};

/// The rotation with rotation vector `v` (axis × angle, radians): exp(v).
pub fn exp(v: &Vec3) -> Mat3 {
    nalgebra::Rotation3::new(*v).into_inner()
}

/// The rotation vector of `r` (axis × angle, angle in [0, π]): log(r).
pub fn log(r: &Mat3) -> Vec3 {
    nalgebra::Rotation3::from_matrix_unchecked(*r).scaled_axis()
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
