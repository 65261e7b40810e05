//! The scene points the world build starts from: the moved object's body and the goal
//! surface points.

use super::error::WorldError;
use super::grid::Grid;
use crate::math::{Vec3, vec3};
use crate::scene::point_filter::filter_points;
use crate::scene::{Annotation, Goal, Scene};

/// The object's body as the world build takes it (after the point-map filters of
/// `annotation`): its points in the scene frame (what the planner's start centroid
/// averages) and its bottom's height along up (`p · up`): the support it rests on where
/// one was found under it, else its lowest point — where the world's body box ends.
pub struct ObjectBodyPoints {
    pub points: Vec<Vec3>,
    pub bottom: f32,
}

/// [`ObjectBodyPoints`] of `object` in `scene`.
pub fn object_body_points(scene: &Scene, annotation: &Annotation, object: u16) -> ObjectBodyPoints {
    let filtered = filter_points(
        &scene.points,
        &scene.valid,
        &scene.label_map,
        scene.width,
        scene.height,
        Some(object),
        &annotation.filters,
    );
    let rot = Grid::frame_for_up(&scene.up);
    let body = super::body::body_pixels(scene, &filtered, object, rot, &annotation.filters);
    let points: Vec<Vec3> = (body.pixels.iter())
        .map(|&i| vec3(filtered.points[i]))
        .collect();
    // Grid z is the height along up (the grid frame only turns the scene frame).
    let lowest = (points.iter())
        .map(|p| (rot * p).z)
        .fold(f32::INFINITY, f32::min);
    let bottom = body.support.map_or(lowest, |s| s.height);
    ObjectBodyPoints { points, bottom }
}

/// The object's centroid (grid frame) when its bottom is `height_m` above the scene-frame
/// surface point `surface`: the body's lowest point lies `-body_min_z` below its centroid.
/// A goal is this at height 0; via-points and sketched routes are raised.
pub fn state_above(
    surface: &Vec3,
    height_m: f32,
    grid_from_scene: &crate::math::Mat3,
    body_min_z: f32,
) -> Vec3 {
    let s = grid_from_scene * surface;
    Vec3::new(s.x, s.y, s.z - body_min_z + height_m.max(0.0))
}

/// Resolves goal `index` to a surface point in the scene frame.
pub fn goal_surface_point(scene: &Scene, goal: &Goal, index: usize) -> Result<Vec3, WorldError> {
    surface_point(scene, goal).map_err(|why| WorldError::BadGoal { index, why })
}

/// The surface point (scene frame) of each via-point of `annotation`, or why it has none:
/// resolved once per request, on the full-resolution scene, for the world to carry.
pub fn via_surface_points(scene: &Scene, annotation: &Annotation) -> Vec<Result<Vec3, String>> {
    annotation
        .via_points
        .iter()
        .map(|v| surface_point(scene, &v.surface()))
        .collect()
}

/// A clicked place as a surface point in the scene frame: its point, or its pixel's point
/// (the nearest valid pixel within a few pixels), or why there is none.
fn surface_point(scene: &Scene, goal: &Goal) -> Result<Vec3, String> {
    if let Some(p) = goal.point {
        let v = vec3(p);
        let limit = crate::scene::annotation::MAX_COORDINATE_M;
        if v.iter().all(|c| c.is_finite() && c.abs() <= limit) {
            return Ok(v);
        }
        return Err(format!(
            "point {p:?} must be finite and within {limit} m of the camera"
        ));
    }
    let Some([u, v]) = goal.pixel else {
        return Err("neither a pixel nor a point is given".into());
    };
    if u as usize >= scene.width || v as usize >= scene.height {
        return Err(format!(
            "pixel ({u}, {v}) is outside the {}x{} image",
            scene.width, scene.height
        ));
    }
    for r in 0..=4i64 {
        for dv in -r..=r {
            for du in -r..=r {
                let (x, y) = (u as i64 + du, v as i64 + dv);
                if x < 0 || y < 0 {
                    continue;
                }
                if let Some(p) = scene.point_at(x as u32, y as u32) {
                    return Ok(p);
                }
            }
        }
    }
    Err(format!("no valid 3D point at pixel ({u}, {v})"))
}
