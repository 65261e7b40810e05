//! Rerun recordings (`.rrd`, Rerun 0.36): scene points in RGB and by role, the camera
//! (pinhole + first frame), hazards and goal, seed and refined path, the object on a
//! `frame` timeline, the optimisation energy per iteration, and the tracking frames.
//!
//! Entity layout (scene frame = the first camera's frame, RDF):
//! `world/points`, `world/roles`, `world/hazards`, `world/goal`, `world/camera`
//! (Pinhole), `world/camera/image`, `world/camera/tracking` (per frame),
//! `world/plan/seed`, `world/plan/refined`, `world/plan/frames`, `world/plan/vias`
//! (when the plan passes via-points), `world/object` (per frame), `plots/energy` (per
//! `iteration`).

use std::path::Path;

use crate::plan::Plan;
#[cfg(feature = "rerun")]
use crate::scene::Role;
use crate::scene::Scene;
#[cfg(feature = "rerun")]
use crate::world::roles::resolve_pixel_roles;

/// Why a recording could not be written.
#[derive(Debug, thiserror::Error)]
#[error("{path}: cannot write Rerun recording: {reason}")]
pub struct RerunError {
    pub path: String,
    pub reason: String,
}

/// The entity paths a recording holds (for tests and docs).
pub const ENTITIES: [&str; 11] = [
    "world/points",
    "world/roles",
    "world/hazards",
    "world/goal",
    "world/camera",
    "world/camera/image",
    "world/plan/seed",
    "world/plan/refined",
    "world/plan/frames",
    "world/object",
    "plots/energy",
];

/// What a build without the `rerun` feature answers.
#[cfg(not(feature = "rerun"))]
fn without_rerun(path: &Path) -> RerunError {
    RerunError {
        path: path.display().to_string(),
        reason: "this build has no Rerun support (rebuild with the default `rerun` feature)".into(),
    }
}

/// Writes a recording of `scene`, its `plan`, and optionally the tracking `frames`
/// (RGB, `size`) to `path`.
#[cfg(feature = "rerun")]
pub fn write_recording(
    path: &Path,
    scene: &Scene,
    plan: Option<&Plan>,
    tracking: Option<(&[Vec<u8>], [u32; 2])>,
) -> Result<(), RerunError> {
    let err = |e: &dyn std::fmt::Display| RerunError {
        path: path.display().to_string(),
        reason: e.to_string(),
    };
    // Recorded in memory and written through `write_atomic`: the SDK's file sink
    // creates the file itself and would follow a link planted at its name.
    let (rec, storage) = rerun::RecordingStreamBuilder::new("optiworld")
        .memory()
        .map_err(|e| err(&e))?;
    log_scene(&rec, scene).map_err(|e| err(&e))?;
    if let Some(plan) = plan {
        log_plan(&rec, scene, plan, tracking).map_err(|e| err(&e))?;
    }
    rec.flush_blocking().map_err(|e| err(&e))?;
    let bytes = storage.drain_as_bytes().map_err(|e| err(&e))?;
    crate::files::write_atomic(path, &bytes).map_err(|e| err(&e))
}

/// The point cloud (photo and role colours), hazards and the camera with its image.
#[cfg(feature = "rerun")]
fn log_scene(rec: &rerun::RecordingStream, scene: &Scene) -> rerun::RecordingStreamResult<()> {
    rec.log_static("world", &rerun::ViewCoordinates::RDF())?;
    let idx: Vec<usize> = scene.valid_indices().collect();
    let positions: Vec<[f32; 3]> = idx.iter().map(|&i| scene.points[i]).collect();
    let rgb: Vec<rerun::Color> = idx
        .iter()
        .map(|&i| {
            let p = scene.image.as_raw();
            rerun::Color::from_rgb(p[i * 3], p[i * 3 + 1], p[i * 3 + 2])
        })
        .collect();
    rec.log_static(
        "world/points",
        &rerun::Points3D::new(positions.clone())
            .with_colors(rgb)
            .with_radii([0.002]),
    )?;
    let (roles, risks) = resolve_pixel_roles(scene, &scene.annotation);
    let role_colors: Vec<rerun::Color> = idx
        .iter()
        .map(|&i| {
            let c = roles[i].color();
            rerun::Color::from_rgb(c[0], c[1], c[2])
        })
        .collect();
    rec.log_static(
        "world/roles",
        &rerun::Points3D::new(positions)
            .with_colors(role_colors)
            .with_radii([0.002]),
    )?;
    let hazards: Vec<[f32; 3]> = idx
        .iter()
        .filter(|&&i| roles[i].is_hazard() && risks[i] > 0.0 && roles[i] != Role::ManipulableObject)
        .map(|&i| scene.points[i])
        .collect();
    rec.log_static(
        "world/hazards",
        &rerun::Points3D::new(hazards)
            .with_colors([rerun::Color::from_rgb(240, 50, 50)])
            .with_radii([0.004]),
    )?;

    let k = scene.intrinsics;
    rec.log_static(
        "world/camera",
        &rerun::Pinhole::from_focal_length_and_resolution(
            [k.fx, k.fy],
            [k.width as f32, k.height as f32],
        )
        .with_principal_point([k.cx, k.cy]),
    )?;
    rec.log_static(
        "world/camera/image",
        &rerun::Image::from_rgb24(
            scene.image.as_raw().clone(),
            [scene.width as u32, scene.height as u32],
        ),
    )?;
    Ok(())
}

/// The goal, seed, refined curve and frames, the moving object per frame (with the
/// tracking video beside it) and the refinement's energy per iteration.
#[cfg(feature = "rerun")]
fn log_plan(
    rec: &rerun::RecordingStream,
    scene: &Scene,
    plan: &Plan,
    tracking: Option<(&[Vec<u8>], [u32; 2])>,
) -> rerun::RecordingStreamResult<()> {
    rec.log_static(
        "world/goal",
        &rerun::Points3D::new([plan.goal])
            .with_colors([rerun::Color::from_rgb(80, 220, 90)])
            .with_radii([0.015]),
    )?;
    if !plan.vias.is_empty() {
        rec.log_static(
            "world/plan/vias",
            &rerun::Points3D::new(plan.vias.iter().map(|v| v.state))
                .with_colors([rerun::Color::from_rgb(255, 64, 230)])
                .with_radii([0.012])
                .with_labels((1..=plan.vias.len()).map(|i| format!("via-point {i}"))),
        )?;
    }
    rec.log_static(
        "world/plan/seed",
        &rerun::LineStrips3D::new([plan.seed.clone()])
            .with_colors([rerun::Color::from_rgb(200, 200, 200)])
            .with_radii([0.002]),
    )?;
    rec.log_static(
        "world/plan/refined",
        &rerun::LineStrips3D::new([plan.curve.clone()])
            .with_colors([rerun::Color::from_rgb(255, 170, 0)])
            .with_radii([0.005]),
    )?;
    rec.log_static(
        "world/plan/frames",
        &rerun::Points3D::new(plan.frames.clone()).with_radii([0.004]),
    )?;
    let body: Vec<[f32; 3]> = scene
        .valid_indices()
        .filter(|&i| scene.label_map[i] == plan.object)
        .map(|i| scene.points[i])
        .collect();
    // The object as the tracking video moves it: turned and carried (object_motions.json).
    let motions = super::das::plan_motions(plan);
    for (t, m) in motions.iter().enumerate() {
        rec.set_time_sequence("frame", t as i64);
        let moved: Vec<[f32; 3]> = body.iter().map(|b| super::das::moved(m, *b)).collect();
        rec.log(
            "world/object",
            &rerun::Points3D::new(moved)
                .with_colors([rerun::Color::from_rgb(60, 200, 255)])
                .with_radii([0.003]),
        )?;
        if let Some((frames, size)) = tracking
            && let Some(f) = frames.get(t)
        {
            rec.log(
                "world/camera/tracking",
                &rerun::Image::from_rgb24(f.clone(), size),
            )?;
        }
    }
    rec.disable_timeline("frame");
    for (i, e) in plan.energy_trace.iter().enumerate() {
        rec.set_time_sequence("iteration", i as i64);
        rec.log("plots/energy", &rerun::Scalars::single(*e as f64))?;
    }
    rec.disable_timeline("iteration");
    Ok(())
}

/// Reads a recording back with the SDK's decoder: its data chunks, each with its entity
/// path (without the leading `/`).
#[cfg(feature = "rerun")]
fn read_chunks(path: &Path) -> Result<Vec<(String, rerun::log::Chunk)>, RerunError> {
    use rerun::external::re_log_encoding::Decoder;
    let err = |e: &dyn std::fmt::Display| RerunError {
        path: path.display().to_string(),
        reason: e.to_string(),
    };
    let file = std::fs::File::open(path).map_err(|e| err(&e))?;
    let decoder = Decoder::<rerun::log::LogMsg>::decode_eager(std::io::BufReader::new(file))
        .map_err(|e| err(&e))?;
    let mut chunks = Vec::new();
    for msg in decoder {
        if let rerun::log::LogMsg::ArrowMsg(_, arrow) = msg.map_err(|e| err(&e))? {
            let chunk = rerun::log::Chunk::from_arrow_msg(&arrow).map_err(|e| err(&e))?;
            let entity = chunk.entity_path().to_string();
            chunks.push((entity.trim_start_matches('/').to_string(), chunk));
        }
    }
    Ok(chunks)
}

/// Reads a recording back and lists its entity paths (sorted), with the number of
/// chunks per path.
#[cfg(feature = "rerun")]
pub fn read_entity_paths(
    path: &Path,
) -> Result<std::collections::BTreeMap<String, usize>, RerunError> {
    let mut out = std::collections::BTreeMap::new();
    for (entity, _) in read_chunks(path)? {
        *out.entry(entity).or_insert(0) += 1;
    }
    Ok(out)
}

/// Reads a recording back: the 3D points logged at `entity` (`Points3D` positions) at
/// each time of the `frame` timeline.
#[cfg(feature = "rerun")]
pub fn read_points_per_frame(
    path: &Path,
    entity: &str,
) -> Result<std::collections::BTreeMap<i64, Vec<[f32; 3]>>, RerunError> {
    let positions = rerun::Points3D::descriptor_positions().component;
    let frame = rerun::TimelineName::from_static_str("frame");
    let mut out = std::collections::BTreeMap::new();
    for (_, chunk) in read_chunks(path)?.into_iter().filter(|(e, _)| e == entity) {
        let times = chunk.iter_component_indices(frame, positions);
        let values = chunk.iter_component::<rerun::components::Position3D>(positions);
        for ((time, _), points) in times.zip(values) {
            let points = points.iter().map(|p| [p.x(), p.y(), p.z()]).collect();
            out.insert(time.as_i64(), points);
        }
    }
    Ok(out)
}

/// Writes a recording (this build has no Rerun support: always an error).
#[cfg(not(feature = "rerun"))]
pub fn write_recording(
    path: &Path,
    _scene: &Scene,
    _plan: Option<&Plan>,
    _tracking: Option<(&[Vec<u8>], [u32; 2])>,
) -> Result<(), RerunError> {
    Err(without_rerun(path))
}

/// Reads a recording back (this build has no Rerun support: always an error).
#[cfg(not(feature = "rerun"))]
pub fn read_entity_paths(
    path: &Path,
) -> Result<std::collections::BTreeMap<String, usize>, RerunError> {
    Err(without_rerun(path))
}
