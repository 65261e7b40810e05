//! The editing method: representative object track → hybrid seed (autonomous plan and
//! source track) → refinement anchored to the source track → rigid per-frame motion of
//! every foreground track: the edited translation, and the object's own rotation in the
//! source video (Kabsch over its tracks, [`super::rotation`]) kept, smoothed or dropped.

use serde::Serialize;

use super::spatracker::Tracks;
use crate::math::{Vec3, vec3};
use crate::plan::CostField;
use crate::plan::metrics;
use crate::plan::planner::{InWorld, PlannedInWorld};
use crate::plan::refine::{self, Problem, RefineSettings, cumulative_lengths, resample_polyline};
use crate::plan::time_law::resample_in_time;
use crate::plan::{Plan, PlanRequest, Planner};
use crate::scene::annotation::Annotation;
use crate::scene::{Goal, Intrinsics, Label, Role, Scene};
use crate::world::WorldState;

/// What editing does with the object's rotation in the source video.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum RotationEdit {
    /// Keep it, smoothed on SO(3) (jitter removed, the turn kept).
    #[default]
    Smooth,
    /// Keep it as the tracks give it.
    Keep,
    /// Carry the object without turning it.
    Drop,
}

/// Editing options.
#[derive(Clone, Debug)]
pub struct EditOptions {
    /// The object's rotation in the source video.
    pub rotation: RotationEdit,
    /// λ_anchor towards the source track (the intent to keep).
    pub anchor: f32,
    /// Tracks with a visibility score below this are ignored in a frame (SpatialTrackerV2
    /// scores run 0.2..1.2).
    pub visibility_min: f32,
    /// Name given to the foreground object (drives the role rules).
    pub object_name: String,
    /// Planner weights (λ etc.).
    pub annotation: Annotation,
}

impl Default for EditOptions {
    fn default() -> Self {
        Self {
            rotation: RotationEdit::Smooth,
            anchor: 4.0,
            visibility_min: 0.5,
            object_name: "object".into(),
            annotation: Annotation::default(),
        }
    }
}

/// Metrics of one track (paper Table 3 columns).
#[derive(Clone, Copy, Debug, Default, Serialize)]
pub struct TrackMetrics {
    pub track_deviation: f32,
    pub acceleration: f32,
    pub jerk: f32,
    pub path_length: f32,
    pub energy: f32,
    /// Of the object's rotation (0 when it does not turn), radians per frame².
    pub angular_acceleration: f32,
}

fn track_metrics(p: &[Vec3], source: &[Vec3], rotations: &[crate::math::Mat3]) -> TrackMetrics {
    TrackMetrics {
        angular_acceleration: crate::plan::so3::angular_acceleration(rotations),
        track_deviation: metrics::track_deviation(p, source),
        acceleration: metrics::acceleration(p),
        jerk: metrics::jerk(p),
        path_length: metrics::path_length(p),
        energy: metrics::energy(p),
    }
}

/// What editing produced.
#[derive(Clone, Debug)]
pub struct EditResult {
    /// Representative source track (T frames, scene frame).
    pub source: Vec<Vec3>,
    /// Edited representative track (T frames).
    pub edited: Vec<Vec3>,
    /// Edited coords (T, N, 3) for all tracks.
    pub coords: Vec<f32>,
    /// The object's rotation in the source video per frame (scene frame, relative to
    /// frame 0), and as edited (empty when it does not turn or the rotation is dropped).
    pub source_rotations: Vec<crate::math::Mat3>,
    pub edited_rotations: Vec<crate::math::Mat3>,
    /// Which tracks are foreground.
    pub foreground: Vec<bool>,
    pub source_metrics: TrackMetrics,
    pub edited_metrics: TrackMetrics,
    /// The planner's view, with frames replaced by the edited track resampled to 49 (for DaS).
    pub plan: Plan,
    pub scene: Scene,
}

/// Builds the first frame's scene from the tracks (depth + intrinsics + video frame 0) with
/// the foreground mask as the object.
pub fn scene_from_tracks(tracks: &Tracks, mask: &[bool], object_name: &str) -> Scene {
    let (w, h) = (tracks.width, tracks.height);
    let (fx, fy, cx, cy) = tracks.k(0);
    // OpenCV's integer pixel centres → half-integer centres.
    let intrinsics = Intrinsics {
        fx,
        fy,
        cx: cx + 0.5,
        cy: cy + 0.5,
        width: w as u32,
        height: h as u32,
    };
    let mut points = Vec::with_capacity(w * h);
    for y in 0..h {
        for x in 0..w {
            let z = tracks.depths[y * w + x];
            if z.is_finite() && z > 0.0 {
                points.push([(x as f32 - cx) / fx * z, (y as f32 - cy) / fy * z, z]);
            } else {
                points.push([f32::INFINITY; 3]);
            }
        }
    }
    let plane = w * h;
    let image = image::RgbImage::from_fn(w as u32, h as u32, |x, y| {
        let i = y as usize * w + x as usize;
        let c = |k: usize| (tracks.video[k * plane + i].clamp(0.0, 1.0) * 255.0).round() as u8;
        image::Rgb([c(0), c(1), c(2)])
    });
    let valid: Vec<bool> = points.iter().map(crate::math::is_finite3).collect();
    let manifest = crate::scene::Manifest::moge_default();
    let mut scene = Scene {
        name: tracks
            .path
            .file_stem()
            .map_or("tracks".into(), |s| s.to_string_lossy().into_owned()),
        dir: tracks
            .path
            .parent()
            .map(|p| p.to_path_buf())
            .unwrap_or_default(),
        width: w,
        height: h,
        image,
        points,
        valid,
        intrinsics,
        label_map: mask.iter().map(|&m| u16::from(m)).collect(),
        labels: vec![Label {
            id: 1,
            name: object_name.into(),
            role: Some(Role::ManipulableObject),
            risk: None,
        }],
        up: crate::scene::gravity::camera_up(),
        up_source: crate::scene::UpSource::CameraFallback,
        extra_points: Vec::new(),
        // Beside the tracks file, never the working directory.
        annotation_path: tracks.path.with_file_name(format!(
            "{}.annotation.json",
            tracks
                .path
                .file_stem()
                .map_or("tracks".into(), |s| s.to_string_lossy().into_owned())
        )),
        annotation: Annotation::default(),
        manifest,
    };
    scene.annotation.object = Some(1);
    scene
}

/// Foreground tracks: those whose frame-0 projection falls inside `mask` (H×W).
pub fn foreground_tracks(tracks: &Tracks, mask: &[bool]) -> Vec<bool> {
    let (fx, fy, cx, cy) = tracks.k(0);
    (0..tracks.points)
        .map(|n| {
            let p = tracks.at(0, n);
            if p[2] <= 0.0 {
                return false;
            }
            let (u, v) = (
                (fx * p[0] / p[2] + cx).round(),
                (fy * p[1] / p[2] + cy).round(),
            );
            u >= 0.0
                && v >= 0.0
                && (u as usize) < tracks.width
                && (v as usize) < tracks.height
                && mask[v as usize * tracks.width + u as usize]
        })
        .collect()
}

/// The representative object track: per frame, the component-wise median displacement
/// of the visible foreground tracks since frame 0 (robust to outliers), added to `origin`.
/// Frames without a visible track repeat the previous displacement.
pub fn representative_track(
    tracks: &Tracks,
    fg: &[bool],
    visibility_min: f32,
    origin: Vec3,
) -> Vec<Vec3> {
    let mut out = Vec::with_capacity(tracks.frames);
    let mut last = Vec3::zeros();
    for t in 0..tracks.frames {
        let mut d: [Vec<f32>; 3] = [Vec::new(), Vec::new(), Vec::new()];
        for n in (0..tracks.points).filter(|&n| fg[n]) {
            if tracks.visibs[t * tracks.points + n] < visibility_min
                || tracks.visibs[n] < visibility_min
            {
                continue;
            }
            let (a, b) = (tracks.at(t, n), tracks.at(0, n));
            for k in 0..3 {
                d[k].push(a[k] - b[k]);
            }
        }
        if !d[0].is_empty() {
            let med = |v: &mut Vec<f32>| {
                v.sort_by(f32::total_cmp);
                let m = v.len() / 2;
                if v.len() % 2 == 1 {
                    v[m]
                } else {
                    0.5 * (v[m - 1] + v[m])
                }
            };
            last = Vec3::new(med(&mut d[0]), med(&mut d[1]), med(&mut d[2]));
        }
        out.push(origin + last);
    }
    out
}

/// Places the edited curve in time with the source's own timing: frame t goes to the
/// source's fraction of travelled arc length at t, smoothed (5-frame moving average,
/// kept monotone and pinned to 0 and 1 at the ends), so the edit keeps when the object
/// moves while removing jitter and detours.
pub fn retime_like_source(curve: &[Vec3], source: &[Vec3]) -> Vec<Vec3> {
    let n = source.len();
    let cum = cumulative_lengths(source);
    let total = cum.last().copied().unwrap_or(0.0).max(1e-9);
    let raw: Vec<f32> = cum.iter().map(|c| c / total).collect();
    let mut progress: Vec<f32> = (0..n)
        .map(|t| {
            let (a, b) = (t.saturating_sub(2), (t + 2).min(n - 1));
            raw[a..=b].iter().sum::<f32>() / (b - a + 1) as f32
        })
        .collect();
    progress[0] = 0.0;
    progress[n - 1] = 1.0;
    for t in 1..n {
        progress[t] = progress[t].max(progress[t - 1]).min(1.0);
    }
    let ccum = cumulative_lengths(curve);
    let length = ccum.last().copied().unwrap_or(0.0);
    progress
        .iter()
        .map(|s| crate::plan::refine::point_at_length(curve, &ccum, s * length))
        .collect()
}

/// Why editing failed.
#[derive(Debug, thiserror::Error)]
pub enum EditError {
    #[error("no foreground track falls inside the mask; check the mask and the tracks' resolution")]
    NoForeground,
    #[error("the mask covers no valid depth pixel of frame 0")]
    EmptyObject,
    #[error("planning failed: {0}")]
    Plan(String),
}

/// The edited curve (scene frame) and its energy trace: refined from a hybrid seed,
/// halfway between the autonomous curve and the source track where feasible, anchored
/// to the source track; the autonomous curve when every smoothed seed touched an obstacle.
fn hybrid_curve(
    plan: &Plan,
    world: &WorldState,
    field: &CostField,
    source: &[Vec3],
    anchor: f32,
) -> (Vec<Vec3>, Vec<f32>) {
    let g = &world.grid;
    let weights = plan.weights;

    // Hybrid seed: halfway between the autonomous curve and the source track, where
    // feasible; the refinement is anchored to the source track.
    let seed: Vec<Vec3> = plan.seed.iter().map(|p| g.to_grid(&vec3(*p))).collect();
    let (start_contact, end_contact) = refine::contact_zones(&seed, true, g.cell_m);
    let auto_pts: Vec<Vec3> = plan.curve.iter().map(|p| g.to_grid(&vec3(*p))).collect();
    // The source slides in contact with its support (and jitters into it); the anchor
    // targets are lifted just out of occupied C-space so the refinement can reach them.
    let mut src_pts: Vec<Vec3> = source
        .iter()
        .map(|p| {
            let mut q = g.to_grid(p);
            let mut lifted = 0.0;
            while !world.is_free(&q) && lifted < 0.1 {
                q.z += 0.25 * g.cell_m;
                lifted += 0.25 * g.cell_m;
            }
            q
        })
        .collect();
    src_pts[0] = world.start_in_grid;
    // More control points when the smoothed seed cuts a corner, as the planner does.
    let (refined, _) = refine::refine_escalating(&[12, 24, 48], |k| {
        let a = resample_polyline(&auto_pts, k);
        let s = resample_polyline(&src_pts, k);
        let problem = Problem {
            world,
            field,
            lambda_dyn: weights.lambda_dyn,
            lambda_anchor: anchor,
            anchor: s.clone(),
            end_in_goal: true,
            start_contact_m: start_contact,
            end_contact_m: end_contact,
            vias: Vec::new(),
            via_radius: weights.via_radius,
        };
        let settings = RefineSettings {
            control_points: k,
            samples: 4 * k,
            max_iterations: 150,
        };
        let samp = refine::sampling(k, settings.samples);
        let hybrid: Vec<Vec3> = a.iter().zip(&s).map(|(x, y)| (x + y) * 0.5).collect();
        let init = if problem.feasible(&hybrid, &samp) {
            hybrid
        } else {
            a
        };
        (problem, init, settings)
    });
    let result = refined.skipped.is_none().then_some(refined);
    let curve: Vec<Vec3> = match &result {
        Some(r) => refine::evaluate(&r.control, &refine::sampling(r.control.len(), 200))
            .iter()
            .map(|p| g.to_scene(p))
            .collect(),
        // Every smoothed seed touched an obstacle: keep the autonomous plan's curve.
        None => plan.curve.iter().map(|p| vec3(*p)).collect(),
    };
    let trace = result.map(|r| r.energy_trace).unwrap_or_default();
    (curve, trace)
}

/// Every foreground track moved rigidly: turned by `rotations[t]` (none: not turned)
/// about `centre` and carried along `edited` (its offset from the first frame);
/// background tracks as in the source.
fn move_foreground(
    tracks: &Tracks,
    fg: &[bool],
    edited: &[Vec3],
    rotations: &[crate::math::Mat3],
    centre: Vec3,
) -> Vec<f32> {
    let mut coords = tracks.coords.clone();
    for t in 0..tracks.frames {
        let d = edited[t] - edited[0];
        for n in (0..tracks.points).filter(|&n| fg[n]) {
            let p0 = vec3(tracks.at(0, n));
            let p = match rotations.get(t) {
                Some(r) => r * (p0 - centre) + centre + d,
                None => p0 + d,
            };
            let o = (t * tracks.points + n) * 3;
            coords[o..o + 3].copy_from_slice(&[p.x, p.y, p.z]);
        }
    }
    coords
}

/// Edits the motion of the foreground object.
pub fn edit_tracks(
    tracks: &Tracks,
    mask: &[bool],
    scene: Option<Scene>,
    options: &EditOptions,
) -> Result<EditResult, EditError> {
    let fg = foreground_tracks(tracks, mask);
    if !fg.iter().any(|&f| f) {
        return Err(EditError::NoForeground);
    }
    let mut scene = scene.unwrap_or_else(|| scene_from_tracks(tracks, mask, &options.object_name));
    let object = scene.annotation.object.unwrap_or(1);
    // The body as the planner takes it (filtered), so the track's origin is the start.
    let body = crate::world::object_body_points(&scene, &options.annotation, object);
    let obj = &body.points;
    if obj.is_empty() {
        return Err(EditError::EmptyObject);
    }
    let origin = obj.iter().sum::<Vec3>() / obj.len() as f32;
    // A turning object's centre is where its rigid motion takes it (the tracks' median
    // displacement is not the centre's when the object turns).
    let motions = super::rotation::track_motions(tracks, &fg, options.visibility_min);
    let source_rotations: Vec<crate::math::Mat3> = motions.iter().map(|m| m.0).collect();
    let turns =
        super::rotation::largest_turn_deg(&source_rotations) > super::rotation::NOISE_TURN_DEG;
    let source = if turns {
        motions.iter().map(|(r, t)| r * origin + t).collect()
    } else {
        representative_track(tracks, &fg, options.visibility_min, origin)
    };

    // The goal: the object resting where the source track ends.
    let up = scene.up;
    // The centroid's height above the body's bottom as the world takes it (on its
    // support where one is found under it, not its lowest visible point).
    let rest = origin.dot(&up) - body.bottom;
    let end = *source.last().unwrap_or(&origin);
    let surface = end - up * rest;
    let mut ann = options.annotation.clone();
    ann.object = Some(object);
    ann.goals = vec![Goal {
        pixel: None,
        point: Some([surface.x, surface.y, surface.z]),
    }];
    scene.annotation = ann.clone();

    // The autonomous plan.
    let mut planner = Planner::new();
    // The source video saw the object along its track: the space it moved into is no
    // unseen wall, whatever the first frame hides of it.
    let req = PlanRequest {
        seen_at: source.clone(),
        ..PlanRequest::new(ann.clone())
    };
    let PlannedInWorld { plan, world, field } = match planner
        .plan_in_world(&scene, &req)
        .map_err(|e| EditError::Plan(e.to_string()))?
    {
        InWorld::Planned(planned) => planned,
        InWorld::NoPlan(why) => return Err(EditError::Plan(why.to_string())),
    };
    let plan = *plan;
    let (curve, energy_trace) = hybrid_curve(&plan, &world, &field, &source, options.anchor);
    let edited = retime_like_source(&curve, &source);

    let source_rotations = if turns { source_rotations } else { Vec::new() };
    let edited_rotations = match options.rotation {
        RotationEdit::Drop => Vec::new(),
        RotationEdit::Keep => source_rotations.clone(),
        RotationEdit::Smooth => super::rotation::smooth_rotations(&source_rotations, 2),
    };
    let coords = move_foreground(tracks, &fg, &edited, &edited_rotations, source[0]);
    let source_metrics = track_metrics(&source, &source, &source_rotations);
    let edited_metrics = track_metrics(&edited, &source, &edited_rotations);
    let mut das_plan = plan;
    das_plan.frames = resample_in_time(&curve, crate::plan::time_law::DAS_FRAMES)
        .iter()
        .map(|p| [p.x, p.y, p.z])
        .collect();
    das_plan.curve = curve.iter().map(|p| [p.x, p.y, p.z]).collect();
    // The rotation at each DaS frame: the edited rotation at the same time fraction.
    let das_frames = das_plan.frames.len();
    das_plan.rotations = if edited_rotations.is_empty() {
        Vec::new()
    } else {
        (0..das_frames)
            .map(|j| {
                let tau = j as f32 / das_frames.saturating_sub(1).max(1) as f32;
                let r = super::rotation::rotation_at(&edited_rotations, tau);
                crate::plan::plan_file::rows(&r)
            })
            .collect()
    };
    das_plan.turn = None;
    das_plan.energy_trace = energy_trace;
    Ok(EditResult {
        source,
        edited,
        coords,
        source_rotations,
        edited_rotations,
        foreground: fg,
        source_metrics,
        edited_metrics,
        plan: das_plan,
        scene,
    })
}
