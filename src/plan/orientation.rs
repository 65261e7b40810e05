//! The object's orientation along the plan: the turn from its first-frame orientation to
//! the goal rotation R_g, made on SO(3) with the translation's time law.
//!
//! - **The turn**: R(σ) = exp(σ · log R_g), the geodesic from I to R_g (the shorter way
//!   round), with σ the minimum-jerk progress over the turn's time window, so the object
//!   starts and stops turning at rest as it starts and stops moving. Over the whole
//!   motion σ_t is exactly the translation's progress s(t/(T − 1)).
//! - **Where it turns**: the path is searched for the body as it stands in the first
//!   frame; the turn is then scheduled where the turned body clears the obstacles and
//!   hazards. Windows are tried in order — the whole motion, around each via-point, then
//!   late, early and in the middle, wide before narrow — and the first whose turned body
//!   (the convex hull of the object's points and their feet on its support, turned about
//!   its centroid: see [`super::metrics`]) is safe at every frame and half-frame is taken.
//!   If none is, the one with the fewest unsafe checks.
//! - **Upright**: a tilt is the angle between R·up and up. The tilt along the geodesic
//!   from I grows monotonically with σ (rotating a vector about a fixed axis moves it
//!   away from where it started for angles up to π), so limiting the goal's tilt limits
//!   every frame's. An object that carries liquid has its goal tilt limited to
//!   `max_tilt` (its turn about up kept: the swing–twist split), unless tilting is asked
//!   for.
//!
//! Rotations here are in the grid frame (z = up), about the object's centroid.

use serde::{Deserialize, Serialize};

use super::metrics::{Body, HAZARD_CLEARANCE_M};
use super::so3::{exp, limit_tilt, log, tilt};
use super::time_law::min_jerk;
use crate::math::{Mat3, Vec3};
use crate::world::WorldState;

/// When the turn is made: fractions of the motion's duration (0 = the first frame, 1 =
/// the last).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct TurnWindow {
    pub start: f32,
    pub end: f32,
}

impl TurnWindow {
    /// Turning over the whole motion.
    pub const WHOLE: TurnWindow = TurnWindow {
        start: 0.0,
        end: 1.0,
    };

    /// The turn's progress σ ∈ [0, 1] at time fraction `tau`: the minimum-jerk profile
    /// over the window (0 before it, 1 after it).
    pub fn progress(&self, tau: f32) -> f32 {
        let span = self.end - self.start;
        if span <= 1e-6 {
            return if tau >= self.end { 1.0 } else { 0.0 };
        }
        min_jerk((tau - self.start) / span)
    }
}

/// The turn to `goal` (rotation vector `goal_vector` = log `goal`) at progress `sigma`:
/// exp(σ · log R_g), and exactly R_g once the turn is done.
fn turned_by(goal: &Mat3, goal_vector: &Vec3, sigma: f32) -> Mat3 {
    if sigma >= 1.0 {
        *goal
    } else {
        exp(&(goal_vector * sigma))
    }
}

/// The rotation per frame (`frames` of them) of the turn to `goal` made in `window`.
pub fn rotations(goal: &Mat3, window: TurnWindow, frames: usize) -> Vec<Mat3> {
    let v = log(goal);
    let last = frames.saturating_sub(1).max(1) as f32;
    (0..frames)
        .map(|t| turned_by(goal, &v, window.progress(t as f32 / last)))
        .collect()
}

/// Windows tried after the whole motion (and the via-points'), in order: late, early and
/// in the middle, wide before narrow.
const WINDOWS: [(f32, f32); 9] = [
    (0.5, 1.0),
    (0.0, 0.5),
    (0.25, 0.75),
    (0.67, 1.0),
    (0.0, 0.33),
    (0.33, 0.67),
    (0.8, 1.0),
    (0.0, 0.2),
    (0.4, 0.6),
];

/// Half the width of a window around a via-point, as a fraction of the motion.
const VIA_HALF_WIDTH: f32 = 0.15;

/// How the turn was scheduled.
#[derive(Clone, Debug, PartialEq)]
pub struct TurnSchedule {
    /// The rotation at each frame, grid frame.
    pub rotations: Vec<Mat3>,
    pub window: TurnWindow,
    /// Checks (frames and half-frames) where the turned body is unsafe.
    pub unsafe_checks: usize,
    pub checks: usize,
    /// The first frame at which turning over the whole motion is unsafe (when another
    /// window was taken for it).
    pub whole_motion_clash: Option<usize>,
}

/// Schedules the turn to `goal` (grid frame) along `frames` (grid frame centroids):
/// the first window of the whole motion, the via-points' (`via_fractions`, time
/// fractions of the motion) and [`WINDOWS`] whose turned body is safe at every frame and
/// half-frame, or else the one with the fewest unsafe checks.
pub fn schedule_turn(
    world: &WorldState,
    body: &Body,
    frames: &[Vec3],
    goal: &Mat3,
    via_fractions: &[f32],
) -> TurnSchedule {
    let n = frames.len();
    let tol = world.config.contact_tolerance_m;
    let mut windows = vec![TurnWindow::WHOLE];
    windows.extend(via_fractions.iter().map(|&f| TurnWindow {
        start: (f - VIA_HALF_WIDTH).max(0.0),
        end: (f + VIA_HALF_WIDTH).min(1.0),
    }));
    windows.extend(
        WINDOWS
            .iter()
            .map(|&(start, end)| TurnWindow { start, end }),
    );
    // Checks at every frame and half-frame: position interpolated, σ from the window.
    let steps = 2 * n.saturating_sub(1);
    let samples: Vec<(f32, Vec3)> = (0..=steps)
        .map(|s| {
            let (t, half) = (s / 2, s % 2 == 1);
            let p = if half {
                (frames[t] + frames[t + 1]) * 0.5
            } else {
                frames[t]
            };
            (s as f32 / steps.max(1) as f32, p)
        })
        .collect();
    let goal_vector = log(goal);
    let unsafe_at = |p: &Vec3, sigma: f32| {
        let r = turned_by(goal, &goal_vector, sigma);
        let (pen, clear) = body.check_posed(world, p, Some(&r), HAZARD_CLEARANCE_M);
        pen > tol || clear < HAZARD_CLEARANCE_M
    };
    // Unturned and fully turned checks are the same for every window: computed once.
    let mut fixed: [Vec<Option<bool>>; 2] = [vec![None; samples.len()], vec![None; samples.len()]];
    let mut best: Option<(usize, usize, Option<usize>)> = None;
    let mut whole_clash = None;
    for (w, window) in windows.iter().enumerate() {
        let limit = best.map_or(usize::MAX, |b| b.0);
        let mut count = 0;
        let mut first = None;
        for (k, (tau, p)) in samples.iter().enumerate() {
            let sigma = window.progress(*tau);
            let bad = if sigma <= 0.0 {
                *fixed[0][k].get_or_insert_with(|| unsafe_at(p, 0.0))
            } else if sigma >= 1.0 {
                *fixed[1][k].get_or_insert_with(|| unsafe_at(p, 1.0))
            } else {
                unsafe_at(p, sigma)
            };
            if bad {
                count += 1;
                first.get_or_insert(k / 2);
                if count >= limit {
                    break;
                }
            }
        }
        if w == 0 {
            whole_clash = first;
        }
        if count < limit {
            best = Some((count, w, first));
        }
        if count == 0 {
            break;
        }
    }
    let (unsafe_checks, chosen, _) = best.unwrap_or((0, 0, None));
    let window = windows[chosen];
    TurnSchedule {
        rotations: rotations(goal, window, n),
        window,
        unsafe_checks,
        checks: samples.len(),
        whole_motion_clash: if chosen == 0 { None } else { whole_clash },
    }
}

/// The turn of a plan: its schedule, the goal rotation it ends in (grid frame) and the
/// upright limit when one applied (degrees).
#[derive(Clone, Debug, PartialEq)]
pub struct PlannedTurn {
    pub schedule: TurnSchedule,
    pub goal: Mat3,
    pub upright_limit_deg: Option<f32>,
}

/// The turn `annotation` asks for (its goal rotation; none when absent or zero), along
/// `frames` (grid frame) in `world`: the goal rotation in the grid frame, held within
/// `max_tilt_deg` of upright when the object carries liquid and no tilting is asked for
/// (the annotation's `allow_tilt`, or "pour"/"tilt"/"tip" in the world's [`crate::world::Task`]), and
/// scheduled by [`schedule_turn`] (via-points at `vias`, grid frame). What was limited or
/// moved is told in `notes`.
pub fn plan_turn(
    world: &WorldState,
    body: &Body,
    frames: &[Vec3],
    annotation: &crate::scene::Annotation,
    max_tilt_deg: f32,
    vias: &[Vec3],
    notes: &mut Vec<String>,
) -> Option<PlannedTurn> {
    let asked = annotation.goal_rotation.filter(|r| !r.is_identity())?;
    let asked_in_grid = goal_in_grid(world, &asked);
    let up = Vec3::z();
    let liquid = world.task.carries_liquid;
    let tilting_asked = annotation.allow_tilt || world.task.asks_to_tilt;
    let limit = max_tilt_deg.to_radians();
    let (goal, upright_limit_deg) = if liquid && !tilting_asked {
        let asked_tilt = tilt(&asked_in_grid, &up);
        if asked_tilt > limit + 1e-4 {
            notes.push(format!(
                "the object carries liquid: it is kept within {max_tilt_deg:.0}° of upright \
                 (the goal rotation tilts it {:.0}°); to pour, say so in the instruction or \
                 allow tilting (--allow-tilt)",
                asked_tilt.to_degrees()
            ));
        }
        (limit_tilt(&asked_in_grid, &up, limit), Some(max_tilt_deg))
    } else {
        (asked_in_grid, None)
    };
    let fractions = passing_fractions(frames, vias);
    let schedule = schedule_turn(world, body, frames, &goal, &fractions);
    let last = frames.len().saturating_sub(1);
    if let Some(frame) = schedule.whole_motion_clash {
        let w = schedule.window;
        notes.push(format!(
            "turning over the whole motion would bring the turned object into an obstacle or \
             near a hazard at frame {frame}: it turns from frame {} to {} instead",
            (w.start * last as f32).round(),
            (w.end * last as f32).round()
        ));
    }
    if schedule.unsafe_checks > 0 {
        notes.push(format!(
            "wherever the turn is made, the turned object overlaps an obstacle or nears a \
             hazard ({} of {} checks along the motion)",
            schedule.unsafe_checks, schedule.checks
        ));
    }
    Some(PlannedTurn {
        schedule,
        goal,
        upright_limit_deg,
    })
}

/// The goal rotation `rotation` asks for, in `world`'s grid frame (its up is the grid's z).
pub fn goal_in_grid(world: &WorldState, rotation: &crate::scene::GoalRotation) -> Mat3 {
    let g = &world.grid.grid_from_scene;
    g * rotation.matrix(&g.row(2).transpose()) * g.transpose()
}

/// The time fraction at which the frames pass nearest each of `points` (grid frame).
pub fn passing_fractions(frames: &[Vec3], points: &[Vec3]) -> Vec<f32> {
    let last = frames.len().saturating_sub(1).max(1) as f32;
    points
        .iter()
        .map(|v| {
            let nearest = frames
                .iter()
                .enumerate()
                .min_by(|a, b| (a.1 - v).norm().total_cmp(&(b.1 - v).norm()))
                .map_or(0, |(t, _)| t);
            nearest as f32 / last
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plan::so3::{angle_between, angular_acceleration};

    #[test]
    fn a_quarter_turn_ends_there_through_rotations() {
        let goal = exp(&Vec3::new(0.0, 0.0, std::f32::consts::FRAC_PI_2));
        let r = rotations(&goal, TurnWindow::WHOLE, 49);
        assert_eq!(r.len(), 49);
        assert!(angle_between(&r[0], &Mat3::identity()) < 1e-6);
        assert!(angle_between(&r[48], &goal) < 1e-6);
        for m in &r {
            assert!((m.determinant() - 1.0).abs() < 1e-4);
            assert!((m.transpose() * m - Mat3::identity()).norm() < 1e-4);
        }
        // Halfway in time is halfway round (the minimum-jerk law is symmetric).
        assert!(
            (angle_between(&r[24], &Mat3::identity()) - std::f32::consts::FRAC_PI_4).abs() < 1e-4
        );
        assert!(angular_acceleration(&r) > 0.0);
    }

    #[test]
    fn limiting_the_tilt_keeps_the_turn_about_up() {
        let up = Vec3::z();
        let yaw = exp(&Vec3::new(0.0, 0.0, 1.0));
        let tip = exp(&Vec3::new(0.8, 0.0, 0.0));
        let r = tip * yaw;
        let limited = limit_tilt(&r, &up, 0.1);
        assert!((tilt(&limited, &up) - 0.1).abs() < 1e-4);
        // The heading (where x points, seen from above) is the asked one's.
        let heading = |m: &Mat3| {
            let x = m * Vec3::x();
            x.y.atan2(x.x)
        };
        assert!((heading(&limited) - heading(&yaw)).abs() < 0.05);
        // Along the turn the tilt never exceeds the goal's.
        let end = tilt(&limited, &up);
        for m in rotations(&limited, TurnWindow::WHOLE, 49) {
            assert!(tilt(&m, &up) <= end + 1e-4);
        }
        assert_eq!(limit_tilt(&yaw, &up, 0.1), yaw);
    }

    #[test]
    fn a_window_turns_only_inside_it() {
        let w = TurnWindow {
            start: 0.5,
            end: 1.0,
        };
        assert_eq!(w.progress(0.2), 0.0);
        assert_eq!(w.progress(1.0), 1.0);
        assert!((w.progress(0.75) - 0.5).abs() < 1e-6);
        assert_eq!(TurnWindow::WHOLE.progress(0.3), min_jerk(0.3));
    }
}
