//! The turn ring's maths (the editor's Turn tool, without Bevy): the goal rotation as a
//! matrix, and the rotation a drag makes of it. A horizontal drag turns the object about
//! up (yaw); a vertical drag with Shift tilts it about the view's horizontal axis.

use crate::math::{Mat3, Vec3};
use crate::plan::so3::{exp, log};
use crate::scene::GoalRotation;

/// Degrees of turn per pixel of drag.
pub const DEG_PER_PX: f32 = 0.5;

/// The goal rotation `rotation` asks for, scene frame (the identity without one).
pub fn goal_matrix(rotation: Option<&GoalRotation>, up: &Vec3) -> Mat3 {
    rotation.map_or_else(Mat3::identity, |r| r.matrix(up))
}

/// The goal rotation after a drag from `start` (scene frame): `yaw_deg` about `up`,
/// then `tilt_deg` about `side` (a horizontal axis), on top of `start`. A pure turn about
/// up is written as a yaw; anything else as a rotation vector.
pub fn dragged(start: &Mat3, up: &Vec3, side: &Vec3, yaw_deg: f32, tilt_deg: f32) -> GoalRotation {
    let up = up.normalize();
    let side = (side - up * side.dot(&up))
        .try_normalize(1e-6)
        .unwrap_or_else(|| {
            // Looking straight down: any horizontal axis will do.
            let x = Vec3::x() - up * up.x;
            x.try_normalize(1e-6).unwrap_or_else(Vec3::z)
        });
    let turned = exp(&(side * tilt_deg.to_radians())) * exp(&(up * yaw_deg.to_radians())) * start;
    let v = log(&turned);
    let along = v.dot(&up);
    if (v - up * along).norm() < 1e-5 {
        GoalRotation::YawDeg(round_deg(along.to_degrees()))
    } else {
        let d = v.map(f32::to_degrees);
        GoalRotation::AxisAngleDeg([round_deg(d.x), round_deg(d.y), round_deg(d.z)])
    }
}

/// Degrees to a hundredth (what a person reads back in the file).
fn round_deg(d: f32) -> f32 {
    (d * 100.0).round() / 100.0
}

/// The yaw of `rotation` about `up` (the twist), and its tilt, degrees: what the panel
/// shows.
pub fn yaw_and_tilt(rotation: &Mat3, up: &Vec3) -> (f32, f32) {
    let up = up.normalize();
    let q = nalgebra::UnitQuaternion::from_matrix(rotation);
    let along = q.vector().dot(&up);
    let yaw = 2.0 * along.atan2(q.w);
    let tilt = (rotation * up).dot(&up).clamp(-1.0, 1.0).acos();
    let wrap = |a: f32| {
        (a + std::f32::consts::PI).rem_euclid(std::f32::consts::TAU) - std::f32::consts::PI
    };
    (wrap(yaw).to_degrees(), tilt.to_degrees())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_horizontal_drag_is_a_yaw_and_shift_adds_a_tilt() {
        let up = Vec3::new(0.0, -1.0, 0.0);
        let side = Vec3::x();
        let r = dragged(&Mat3::identity(), &up, &side, 90.0, 0.0);
        assert_eq!(r, GoalRotation::YawDeg(90.0));
        let m = goal_matrix(Some(&r), &up);
        let (yaw, tilt) = yaw_and_tilt(&m, &up);
        assert!((yaw - 90.0).abs() < 1e-3 && tilt < 1e-3, "{yaw} {tilt}");
        // Tilting on top of the yaw keeps the yaw.
        let t = dragged(&m, &up, &side, 0.0, 20.0);
        assert!(matches!(t, GoalRotation::AxisAngleDeg(_)));
        let (yaw, tilt) = yaw_and_tilt(&goal_matrix(Some(&t), &up), &up);
        assert!(
            (yaw - 90.0).abs() < 0.5 && (tilt - 20.0).abs() < 0.05,
            "{yaw} {tilt}"
        );
    }
}
