//! Steering a plan by hand: grabbing a point of the drawn path (a frame position or a
//! via-point marker) under the cursor, where a new via-point goes in the ordered list,
//! and the via-point a drag makes (the surface under the cursor, at a height).

use super::projector::ScreenProjector;
use crate::math::{Vec3, vec3};
use crate::plan::Plan;
use crate::scene::{Scene, ViaPoint};
use crate::world::WorldState;

/// What a press on the path grabbed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Grab {
    /// Frame position `T` of the plan: dragging it inserts a via-point.
    Frame(usize),
    /// Via-point `i`: dragging it moves it.
    Via(usize),
}

/// The path point nearest the cursor on screen within `radius_px`: a via-point marker
/// before a frame position (the markers sit on the path).
pub fn grab(pr: &ScreenProjector, plan: &Plan, cursor: (f32, f32), radius_px: f32) -> Option<Grab> {
    let near = |p: &[f32; 3]| {
        let (x, y, _) = pr.project(&vec3(*p))?;
        let d = ((x - cursor.0).powi(2) + (y - cursor.1).powi(2)).sqrt();
        (d <= radius_px).then_some(d)
    };
    let nearest = |points: &mut dyn Iterator<Item = (usize, f32)>| {
        points.min_by(|a, b| a.1.total_cmp(&b.1)).map(|(i, _)| i)
    };
    let via = nearest(
        &mut plan
            .vias
            .iter()
            .enumerate()
            .filter_map(|(i, v)| Some((i, near(&v.state)?))),
    );
    if let Some(i) = via {
        return Some(Grab::Via(i));
    }
    nearest(
        &mut plan
            .frames
            .iter()
            .enumerate()
            .filter_map(|(i, f)| Some((i, near(f)?))),
    )
    .map(Grab::Frame)
}

/// Where a via-point dragged out of frame `frame` goes in the plan's ordered list: after
/// every via-point the path passes before that frame.
pub fn insertion_index(plan: &Plan, frame: usize) -> usize {
    let nearest_frame = |p: &[f32; 3]| {
        let p = vec3(*p);
        (0..plan.frames.len())
            .min_by(|&a, &b| {
                let da = (vec3(plan.frames[a]) - p).norm();
                let db = (vec3(plan.frames[b]) - p).norm();
                da.total_cmp(&db)
            })
            .unwrap_or(0)
    };
    plan.vias
        .iter()
        .filter(|v| nearest_frame(&v.state) <= frame)
        .count()
}

/// The height of the object's bottom at frame position `centroid` (scene frame) above
/// `surface` (scene frame), along the world's up: what a drag keeps while it moves.
pub fn height_above(world: &WorldState, centroid: &Vec3, surface: &Vec3) -> f32 {
    let g = &world.grid;
    let (c, s) = (g.to_grid(centroid), g.to_grid(surface));
    (c.z + world.body_min_in_grid.z - s.z).max(0.0)
}

/// The via-point over the surface seen at point-map pixel `pixel`, `height_m` above it.
pub fn via_at_pixel(scene: &Scene, pixel: usize, height_m: f32) -> Option<ViaPoint> {
    if pixel >= scene.points.len() || !scene.valid[pixel] {
        return None;
    }
    let (x, y) = ((pixel % scene.width) as u32, (pixel / scene.width) as u32);
    Some(ViaPoint {
        pixel: Some([x, y]),
        point: Some(scene.points[pixel]),
        height_m: height_m.clamp(0.0, crate::scene::annotation::MAX_VIA_HEIGHT_M),
    })
}

/// The via-points after a drag: `via` inserted at `index` (a frame was grabbed) or put
/// in place of via-point `index` (a via-point was grabbed).
pub fn dragged(vias: &[ViaPoint], grab: Grab, index: usize, via: ViaPoint) -> Vec<ViaPoint> {
    let mut out = vias.to_vec();
    match grab {
        Grab::Frame(_) => out.insert(index.min(out.len()), via),
        Grab::Via(i) if i < out.len() => out[i] = via,
        Grab::Via(_) => out.push(via),
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::editing::projector::test_projector;
    use crate::plan::ViaPassage;

    fn plan_along_z() -> Plan {
        let text = include_str!("../../tests/snapshots/teaser.plan.json");
        let mut plan: Plan = serde_json::from_str(text).expect("plan");
        plan.frames = (0..49)
            .map(|i| [-0.5 + i as f32 * 0.02, 0.0, 2.0])
            .collect();
        plan.vias = vec![ViaPassage {
            state: [0.0, 0.0, 2.0],
            distance_m: 0.0,
        }];
        plan
    }

    #[test]
    fn a_via_marker_is_grabbed_before_the_frames_under_it() {
        let plan = plan_along_z();
        let pr = test_projector();
        let (x, y, _) = pr.project(&Vec3::new(0.0, 0.0, 2.0)).expect("on screen");
        assert_eq!(grab(&pr, &plan, (x, y), 8.0), Some(Grab::Via(0)));
        // Beside it, the frame under the cursor; off the path, nothing.
        let (fx, fy, _) = pr.project(&Vec3::new(0.2, 0.0, 2.0)).expect("on screen");
        assert_eq!(grab(&pr, &plan, (fx, fy), 2.0), Some(Grab::Frame(35)));
        assert_eq!(grab(&pr, &plan, (x, y + 50.0), 8.0), None);
    }

    #[test]
    fn a_dragged_frame_goes_between_the_via_points_around_it() {
        let plan = plan_along_z();
        // Via-point 0 is nearest frame 25.
        assert_eq!(insertion_index(&plan, 10), 0);
        assert_eq!(insertion_index(&plan, 40), 1);
        let a = ViaPoint {
            pixel: Some([1, 2]),
            point: None,
            height_m: 0.1,
        };
        let b = ViaPoint {
            height_m: 0.2,
            ..a.clone()
        };
        let both = dragged(std::slice::from_ref(&a), Grab::Frame(10), 0, b.clone());
        assert_eq!(both, vec![b.clone(), a.clone()]);
        assert_eq!(dragged(&[a], Grab::Via(0), 0, b.clone()), vec![b]);
    }
}
