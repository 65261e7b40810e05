//! Scoring a generated video as the paper does (§5 Metrics, appendix "Metric details"):
//! from the SpatialTrackerV2 tracks of the video, the object's representative track —
//! in the scene's frame and metric scale — and the paper's metrics on it (goal error,
//! violation, acceleration, jerk, path length, energy; track deviation against a source
//! video), plus the project's own: hazard clearance and deviation from the plan.
//!
//! Alignment: the generated video's frame 0 is the scene's first frame, so the camera
//! (axes and origin) is shared; the tracker's metric scale is not. The scale is the
//! median ratio of the scene's point-map depth to the tracker's frame-0 depth over the
//! pixels both see (robust to the tracker's low-confidence zeros and the edges), and its
//! spread (median absolute deviation / median) is reported.

use serde::{Deserialize, Serialize};

use super::edit::{foreground_tracks, representative_track};
use super::spatracker::Tracks;
use crate::math::{Mat3, Vec3, vec3};
use crate::plan::{Plan, PlanRequest, Planner, metrics};
use crate::scene::{Annotation, Scene};

/// Visibility score under which a track point is treated as occluded (SpatialTrackerV2's
/// scores run 0.2..1.2; edit-video uses the same threshold).
pub const VISIBILITY_MIN: f32 = 0.5;

/// The metrics of one generated video (units in the names; per-frame differences for
/// acceleration and jerk, as in the paper).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct VideoMetrics {
    pub frames: usize,
    pub foreground_tracks: usize,
    /// Scene metres per tracker unit, its relative spread and the pixels it came from.
    pub scale: f32,
    pub scale_spread: f32,
    pub scale_samples: usize,
    pub goal_error_m: f32,
    /// Goal error under the planner's success threshold.
    pub success: bool,
    /// Some frame in the unsafe set (the plan metrics' definition).
    pub violation: bool,
    pub unsafe_frames: usize,
    pub acceleration_m: f32,
    pub jerk_m: f32,
    pub path_length_m: f32,
    pub energy_m2: f32,
    /// Smallest body clearance to a hazard (`null`: none within reach).
    #[serde(with = "crate::plan::metrics::infinite_as_null")]
    pub min_hazard_clearance_m: f32,
    pub max_penetration_m: f32,
    /// V2V: mean ‖(p̂_t − p̂_1) − (p_t − p_1)‖ against the source video's track.
    pub track_deviation_m: Option<f32>,
    /// Mean and largest distance between the video's track and the plan's frames (after
    /// resampling the track to the plan's frame count).
    pub plan_deviation_mean_m: Option<f32>,
    pub plan_deviation_max_m: Option<f32>,
    /// VBench's temporal flickering score of the video, (255 − mean |frame_{t+1} −
    /// frame_t|) / 255 over RGB 0..255 (1 = no flicker); with a decoded video only.
    #[serde(default)]
    pub temporal_flickering: Option<f32>,
    /// The angle between the object's orientation in the last frame and the one asked
    /// for (the plan's goal rotation, else the annotation's, else none), degrees.
    #[serde(default)]
    pub final_orientation_error_deg: f32,
    /// Mean ‖ω_{t+1} − ω_t‖ of the object's rotation, radians per frame².
    #[serde(default)]
    pub angular_acceleration: f32,
}

/// VBench's temporal flickering: (255 − mean absolute difference of consecutive RGB
/// frames) / 255, and the mean difference itself. `None` for fewer than two frames.
pub fn temporal_flickering(frames: &[Vec<u8>]) -> Option<(f32, f32)> {
    if frames.len() < 2 {
        return None;
    }
    let mut total = 0f64;
    for pair in frames.windows(2) {
        let (a, b) = (&pair[0], &pair[1]);
        let n = a.len().min(b.len()).max(1);
        let sum: u64 = a
            .iter()
            .zip(b)
            .map(|(x, y)| u64::from(x.abs_diff(*y)))
            .sum();
        total += sum as f64 / n as f64;
    }
    let mae = (total / (frames.len() - 1) as f64) as f32;
    Some(((255.0 - mae) / 255.0, mae))
}

/// The evaluation: metrics and the aligned representative track (scene frame).
#[derive(Clone, Debug)]
pub struct VideoEvaluation {
    pub metrics: VideoMetrics,
    pub track: Vec<Vec3>,
    pub source_track: Option<Vec<Vec3>>,
}

/// Why a video could not be evaluated.
#[derive(Debug, thiserror::Error)]
pub enum EvaluateError {
    #[error("{0}")]
    Input(String),
    #[error("cannot build the scene's world: {0}")]
    World(#[from] crate::world::WorldError),
}

/// The object's mask at the tracks' resolution: `mask` as given (H×W of the tracks),
/// else the scene's object label resampled (nearest).
pub fn object_mask(scene: &Scene, object: u16, tracks: &Tracks) -> Vec<bool> {
    let (wt, ht) = (tracks.width, tracks.height);
    let mut m = vec![false; wt * ht];
    for v in 0..ht {
        for u in 0..wt {
            let us = ((u as f32 + 0.5) * scene.width as f32 / wt as f32) as usize;
            let vs = ((v as f32 + 0.5) * scene.height as f32 / ht as f32) as usize;
            let i = vs.min(scene.height - 1) * scene.width + us.min(scene.width - 1);
            m[v * wt + u] = scene.label_map[i] == object;
        }
    }
    m
}

/// Scene depth / tracker depth at frame 0 over the pixels both see: (median, spread,
/// samples).
pub fn estimate_scale(scene: &Scene, tracks: &Tracks) -> Option<(f32, f32, usize)> {
    let (wt, ht) = (tracks.width, tracks.height);
    let mut ratios = Vec::new();
    for v in 0..ht {
        for u in 0..wt {
            let d = tracks.depths[v * wt + u];
            if !(d.is_finite() && d > 1e-6) {
                continue;
            }
            let us = ((u as f32 + 0.5) * scene.width as f32 / wt as f32) as usize;
            let vs = ((v as f32 + 0.5) * scene.height as f32 / ht as f32) as usize;
            let i = vs.min(scene.height - 1) * scene.width + us.min(scene.width - 1);
            let z = scene.points[i][2];
            if scene.valid[i] && z.is_finite() && z > 1e-6 {
                ratios.push(z / d);
            }
        }
    }
    if ratios.len() < 20 {
        return None;
    }
    let s = crate::math::median_in_place(&mut ratios);
    let mut dev: Vec<f32> = ratios.iter().map(|r| (r - s).abs()).collect();
    let mad = crate::math::median_in_place(&mut dev);
    Some((s, mad / s, ratios.len()))
}

/// Linear resampling of a track to `n` frames over the same normalised time.
pub fn resample(track: &[Vec3], n: usize) -> Vec<Vec3> {
    if track.len() == n || track.len() < 2 || n < 2 {
        return track.to_vec();
    }
    (0..n)
        .map(|k| {
            let x = k as f32 * (track.len() - 1) as f32 / (n - 1) as f32;
            let i = (x.floor() as usize).min(track.len() - 2);
            let f = x - i as f32;
            track[i] * (1.0 - f) + track[i + 1] * f
        })
        .collect()
}

/// The object's representative track in the scene frame, its foreground track count
/// and the scale, and its rotations (scene frame; empty when it does not turn). The
/// track is the object's start `origin` plus the scaled median displacement of the
/// visible foreground tracks; for a turning object, where its rigid motion (Kabsch,
/// [`super::rotation`]) takes the centre: R_t·origin + s·t_t, s the scale.
#[allow(clippy::type_complexity)]
fn scene_track(
    scene: &Scene,
    tracks: &Tracks,
    mask: &[bool],
    origin: Vec3,
) -> Result<(Vec<Vec3>, usize, (f32, f32, usize), Vec<Mat3>), EvaluateError> {
    let fg = foreground_tracks(tracks, mask);
    let n_fg = fg.iter().filter(|&&f| f).count();
    if n_fg == 0 {
        return Err(EvaluateError::Input(format!(
            "{}: no track starts inside the object's mask on frame 0",
            tracks.path.display()
        )));
    }
    let scale = estimate_scale(scene, tracks).ok_or_else(|| {
        EvaluateError::Input(format!(
            "{}: too few frame-0 pixels with depth in both the tracks and the scene to \
             estimate the scale",
            tracks.path.display()
        ))
    })?;
    let motions = super::rotation::track_motions(tracks, &fg, VISIBILITY_MIN);
    let rotations: Vec<Mat3> = motions.iter().map(|m| m.0).collect();
    if super::rotation::largest_turn_deg(&rotations) > super::rotation::NOISE_TURN_DEG {
        let track = motions
            .iter()
            .map(|(r, t)| r * origin + t * scale.0)
            .collect();
        return Ok((track, n_fg, scale, rotations));
    }
    let raw = representative_track(tracks, &fg, VISIBILITY_MIN, Vec3::zeros());
    let track = raw.iter().map(|d| origin + d * scale.0).collect();
    Ok((track, n_fg, scale, Vec::new()))
}

/// Evaluates the generated video's `tracks` on `scene` under `annotation` (object, goal,
/// roles: the unsafe set), optionally against the `plan` it was made from and the
/// `source` video's tracks (V2V). `mask`: the object's frame-0 mask at the tracks'
/// resolution (default: the scene's object label).
pub fn evaluate_video(
    scene: &Scene,
    annotation: &Annotation,
    tracks: &Tracks,
    mask: Option<&[bool]>,
    plan: Option<&Plan>,
    source: Option<&Tracks>,
) -> Result<VideoEvaluation, EvaluateError> {
    let object = plan
        .map(|p| p.object)
        .or(annotation.object)
        .ok_or_else(|| EvaluateError::Input("no object chosen in the annotation".into()))?;
    let mut ann = annotation.clone();
    ann.object = Some(object);
    let mut req = PlanRequest::new(ann);
    if let Some(p) = plan {
        req.annotation.weights = p.weights;
        req.goal_index = p.goal_index;
        req.variant = p.variant;
    }
    let mut planner = Planner::new();
    let (world, _) = planner.world_for(scene, &req)?;
    let grid = &world.grid;
    let origin = grid.to_scene(&world.start_in_grid);
    let goal = match plan {
        Some(p) => vec3(p.goal),
        None => grid.to_scene(
            world
                .goals_in_grid
                .get(req.goal_index)
                .or(world.goals_in_grid.first())
                .ok_or_else(|| EvaluateError::Input("the annotation has no goal".into()))?,
        ),
    };
    let mask = match mask {
        Some(m) if m.len() != tracks.width * tracks.height => {
            return Err(EvaluateError::Input(format!(
                "the mask is not {}×{} (the tracks' resolution)",
                tracks.width, tracks.height
            )));
        }
        Some(m) => std::borrow::Cow::Borrowed(m),
        None => std::borrow::Cow::Owned(object_mask(scene, object, tracks)),
    };
    let mask: &[bool] = &mask;
    let (track, n_fg, (scale, spread, samples), rotations) =
        scene_track(scene, tracks, mask, origin)?;
    let source_track = match source {
        Some(s) => {
            let m = object_mask(scene, object, s);
            Some(scene_track(scene, s, &m, origin)?.0)
        }
        None => None,
    };
    let body = metrics::Body::new(&world);
    let in_grid: Vec<Vec3> = track.iter().map(|p| grid.to_grid(p)).collect();
    let g = grid.grid_from_scene;
    let rotations_in_grid: Vec<Mat3> = rotations.iter().map(|r| g * r * g.transpose()).collect();
    let m = metrics::evaluate_posed(
        &world,
        &body,
        &in_grid,
        &rotations_in_grid,
        &grid.to_grid(&goal),
    );
    // The orientation asked for: the plan's, else the annotation's goal rotation, else
    // none (the object should not turn).
    let goal_rotation = match plan.and_then(|p| p.turn) {
        Some(turn) => crate::plan::plan_file::from_rows(&turn.goal_rotation),
        None => req
            .annotation
            .goal_rotation
            .map_or_else(Mat3::identity, |r| r.matrix(&scene.up)),
    };
    let final_rotation = rotations.last().copied().unwrap_or_else(Mat3::identity);
    let final_orientation_error_deg =
        crate::plan::so3::angle_between(&final_rotation, &goal_rotation).to_degrees();
    let angular_acceleration = crate::plan::so3::angular_acceleration(&rotations);
    let track_deviation_m = source_track
        .as_ref()
        .map(|s| metrics::track_deviation(&track, &resample(s, track.len())));
    let (plan_mean, plan_max) = plan.map_or((None, None), |p| plan_deviation(&track, p));
    Ok(VideoEvaluation {
        metrics: VideoMetrics {
            frames: track.len(),
            foreground_tracks: n_fg,
            scale,
            scale_spread: spread,
            scale_samples: samples,
            goal_error_m: m.goal_error,
            success: m.success(),
            violation: m.violation,
            unsafe_frames: m.unsafe_frames,
            acceleration_m: m.acceleration,
            jerk_m: m.jerk,
            path_length_m: m.path_length,
            energy_m2: m.energy,
            min_hazard_clearance_m: m.min_hazard_clearance,
            max_penetration_m: m.max_penetration,
            track_deviation_m,
            plan_deviation_mean_m: plan_mean,
            plan_deviation_max_m: plan_max,
            temporal_flickering: None,
            final_orientation_error_deg,
            angular_acceleration,
        },
        track,
        source_track,
    })
}

/// The mean and largest distance between `track`, resampled to the plan's frames, and
/// those frames (None without frames).
fn plan_deviation(track: &[Vec3], plan: &Plan) -> (Option<f32>, Option<f32>) {
    if plan.frames.is_empty() {
        return (None, None);
    }
    let aligned = resample(track, plan.frames.len());
    let d: Vec<f32> = aligned
        .iter()
        .zip(&plan.frames)
        .map(|(a, f)| (a - vec3(*f)).norm())
        .collect();
    (
        Some(d.iter().sum::<f32>() / d.len() as f32),
        d.iter().copied().reduce(f32::max),
    )
}

/// One row of a benchmark: a method's metrics over its videos, as the paper's Table 1
/// reports them (mean ± sample standard deviation; Viol.@succ. among successful cases).
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct MethodRow {
    pub method: String,
    pub cases: usize,
    pub successes: usize,
    pub violations_at_success: usize,
    pub goal_error_m: (f32, f32),
    pub acceleration_m: (f32, f32),
    pub jerk_m: (f32, f32),
    pub path_length_m: (f32, f32),
    pub energy_m2: (f32, f32),
    pub track_deviation_m: Option<(f32, f32)>,
    /// Final orientation error, degrees, and angular acceleration, radians per frame².
    pub orientation_error_deg: (f32, f32),
    pub angular_acceleration: (f32, f32),
}

/// Mean and sample standard deviation (0 for one value).
pub fn mean_std(v: &[f32]) -> (f32, f32) {
    if v.is_empty() {
        return (f32::NAN, f32::NAN);
    }
    let n = v.len() as f64;
    let mean = v.iter().map(|&x| x as f64).sum::<f64>() / n;
    if v.len() < 2 {
        return (mean as f32, 0.0);
    }
    let var = v.iter().map(|&x| (x as f64 - mean).powi(2)).sum::<f64>() / (n - 1.0);
    (mean as f32, var.sqrt() as f32)
}

impl MethodRow {
    /// Aggregates the metrics of one method's videos.
    pub fn of(method: &str, all: &[&VideoMetrics]) -> MethodRow {
        let col =
            |f: fn(&VideoMetrics) -> f32| mean_std(&all.iter().map(|m| f(m)).collect::<Vec<_>>());
        let devs: Vec<f32> = all.iter().filter_map(|m| m.track_deviation_m).collect();
        MethodRow {
            method: method.to_string(),
            cases: all.len(),
            successes: all.iter().filter(|m| m.success).count(),
            violations_at_success: all.iter().filter(|m| m.success && m.violation).count(),
            goal_error_m: col(|m| m.goal_error_m),
            acceleration_m: col(|m| m.acceleration_m),
            jerk_m: col(|m| m.jerk_m),
            path_length_m: col(|m| m.path_length_m),
            energy_m2: col(|m| m.energy_m2),
            orientation_error_deg: col(|m| m.final_orientation_error_deg),
            angular_acceleration: col(|m| m.angular_acceleration),
            track_deviation_m: (!devs.is_empty()).then(|| mean_std(&devs)),
        }
    }

    /// Viol.@succ.: the fraction of successful cases that violate (NaN without success).
    pub fn viol_at_succ(&self) -> f32 {
        if self.successes == 0 {
            f32::NAN
        } else {
            self.violations_at_success as f32 / self.successes as f32
        }
    }
}

/// The table in the paper's layout (rows = methods), as Markdown and CSV. Acceleration,
/// jerk and energy in units of 1e-4 (as `bench` prints them).
pub fn render_table(rows: &[MethodRow]) -> (String, String) {
    let pm = |(m, s): (f32, f32), k: f32| format!("{:.3} ± {:.3}", m * k, s * k);
    let mut md = String::from(
        "| Method | Goal err. ↓ (m) | Viol.@succ. ↓ | Accel. ↓ (1e-4 m) | Jerk ↓ (1e-4 m) | Path len. (m) | Energy ↓ (1e-4 m²) | Track dev. ↓ (m) | Orient. err. ↓ (°) | Ang. accel. ↓ (1e-4 rad) | Success |\n|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    let mut csv = String::from(
        "method,goal_error_m,goal_error_std,viol_at_succ,accel,accel_std,jerk,jerk_std,path_length_m,path_length_std,energy,energy_std,track_deviation_m,track_deviation_std,orientation_error_deg,orientation_error_std,angular_acceleration,angular_acceleration_std,successes,cases\n",
    );
    for r in rows {
        let dev = r.track_deviation_m.map_or("—".to_string(), |d| pm(d, 1.0));
        md.push_str(&format!(
            "| {} | {} | {:.3} | {} | {} | {} | {} | {dev} | {} | {} | {}/{} |\n",
            r.method,
            pm(r.goal_error_m, 1.0),
            r.viol_at_succ(),
            pm(r.acceleration_m, 1e4),
            pm(r.jerk_m, 1e4),
            pm(r.path_length_m, 1.0),
            pm(r.energy_m2, 1e4),
            pm(r.orientation_error_deg, 1.0),
            pm(r.angular_acceleration, 1e4),
            r.successes,
            r.cases
        ));
        let (dm, ds) = r
            .track_deviation_m
            .map_or((String::new(), String::new()), |(m, s)| {
                (m.to_string(), s.to_string())
            });
        csv.push_str(&format!(
            "{},{},{},{},{},{},{},{},{},{},{},{},{dm},{ds},{},{},{},{},{},{}\n",
            r.method,
            r.goal_error_m.0,
            r.goal_error_m.1,
            r.viol_at_succ(),
            r.acceleration_m.0,
            r.acceleration_m.1,
            r.jerk_m.0,
            r.jerk_m.1,
            r.path_length_m.0,
            r.path_length_m.1,
            r.energy_m2.0,
            r.energy_m2.1,
            r.orientation_error_deg.0,
            r.orientation_error_deg.1,
            r.angular_acceleration.0,
            r.angular_acceleration.1,
            r.successes,
            r.cases
        ));
    }
    (md, csv)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mean_and_sample_std_by_hand() {
        let (m, s) = mean_std(&[1.0, 2.0, 3.0, 4.0]);
        assert!((m - 2.5).abs() < 1e-6);
        // Σ(x − 2.5)² = 5, / (n − 1) = 5/3.
        assert!((s - (5.0f32 / 3.0).sqrt()).abs() < 1e-6);
        assert_eq!(mean_std(&[7.0]), (7.0, 0.0));
    }

    #[test]
    fn flickering_by_hand() {
        // Frames alternating 0 and 51 everywhere: mean difference 51 → (255 − 51)/255.
        let f: Vec<Vec<u8>> = (0..4)
            .map(|t| vec![if t % 2 == 0 { 0 } else { 51 }; 12])
            .collect();
        let (score, mae) = temporal_flickering(&f).expect("score");
        assert!((mae - 51.0).abs() < 1e-4 && (score - 0.8).abs() < 1e-6);
        assert_eq!(temporal_flickering(&f[..1]), None);
    }

    #[test]
    fn resampling_keeps_the_ends_and_is_linear() {
        let t: Vec<Vec3> = (0..5).map(|i| Vec3::new(i as f32, 0.0, 0.0)).collect();
        let r = resample(&t, 9);
        assert_eq!(r.len(), 9);
        assert!((r[8].x - 4.0).abs() < 1e-6 && (r[1].x - 0.5).abs() < 1e-6);
    }
}
