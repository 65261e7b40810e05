//! Gizmo overlays: the A* seed (thin), the refined geodesic (thick, coloured by speed or
//! cost), the T frame positions (49 for DaS), the goal marker(s), the via-points the path
//! passes, the box of the object's C-space extent at the scrubbed frame (its points are
//! moved there by `cloud::update_object_ghost`), and pinned plans in their own colours.

use bevy::prelude::*;

use super::convert::{arr_to_bevy, to_bevy};
use super::state::{Edit, PathColour, PlanState, Session, ViewSettings};
use crate::editing::slice::heat_color;
use crate::math::{Vec3 as NVec3, vec3};
use crate::plan::Plan;
use crate::world::WorldState;

/// Thick lines for the refined path.
#[derive(Default, Reflect, GizmoConfigGroup)]
pub struct PathGizmos;

/// Colour of the refined path where coloured flat (and in tests).
pub const PATH_COLOR: [f32; 3] = [1.0, 0.62, 0.0];
/// Colour of goal markers.
pub const GOAL_COLOR: [f32; 3] = [0.1, 1.0, 0.35];
/// Colour of via-point markers.
pub const VIA_COLOR: [f32; 3] = [1.0, 0.25, 0.9];

/// Configures the gizmo groups once.
pub fn configure_gizmos(mut store: ResMut<GizmoConfigStore>) {
    let (config, _) = store.config_mut::<PathGizmos>();
    config.line.width = 7.0;
    config.depth_bias = -1.0;
    let (default, _) = store.config_mut::<DefaultGizmoConfigGroup>();
    default.line.width = 2.0;
    default.depth_bias = -0.5;
}

fn speed_colors(plan: &Plan) -> Vec<Color> {
    let f = plan.frame_points();
    let speeds: Vec<f32> = f.windows(2).map(|w| (w[1] - w[0]).norm()).collect();
    let max = speeds.iter().copied().fold(1e-9, f32::max);
    let mut out: Vec<Color> = speeds
        .iter()
        .map(|s| {
            let c = heat_color(0.35 + 0.65 * s / max);
            Color::srgb(c[0], c[1], c[2])
        })
        .collect();
    out.push(*out.last().unwrap_or(&Color::WHITE));
    out
}

/// Each frame's violation probability as a colour: green (none) through yellow to red
/// (every sampled world).
fn risk_colors(risk: &crate::plan::risk::Risk) -> Vec<Color> {
    risk.per_frame
        .iter()
        .map(|&r| {
            let r = r.clamp(0.0, 1.0);
            Color::srgb((2.0 * r).min(1.0), (2.0 * (1.0 - r)).min(1.0), 0.1)
        })
        .collect()
}

/// The risk tube: a ring about the path at every frame some sampled world finds unsafe,
/// as wide as the object and coloured by that frame's violation probability.
fn risk_tube(
    gizmos: &mut Gizmos,
    world: &WorldState,
    frames: &[Vec3],
    risk: &crate::plan::risk::Risk,
) {
    let (lo, hi) = (world.body_min_in_grid, world.body_max_in_grid);
    let radius = 0.25 * ((hi.x - lo.x) + (hi.y - lo.y)).max(0.01);
    let colors = risk_colors(risk);
    for (t, (&r, color)) in risk.per_frame.iter().zip(colors).enumerate() {
        let Some(&f) = frames.get(t) else { break };
        if r <= 0.0 {
            continue;
        }
        let next = frames
            .get(t + 1)
            .or_else(|| t.checked_sub(1).and_then(|s| frames.get(s)));
        let along = next.map_or(Vec3::Y, |n| (*n - f).normalize_or(Vec3::Y));
        let facing = Quat::from_rotation_arc(Vec3::Z, along);
        gizmos.circle(Isometry3d::new(f, facing), radius * (0.6 + 0.4 * r), color);
    }
}

/// The object's box at `centroid_scene`, turned by `rotation` (scene frame) about it.
fn body_box(
    gizmos: &mut Gizmos,
    world: &WorldState,
    centroid_scene: NVec3,
    rotation: &crate::math::Mat3,
    color: Color,
) {
    let g = &world.grid;
    let (lo, hi) = (world.body_min_in_grid, world.body_max_in_grid);
    let corner = |i: usize| {
        let p = NVec3::new(
            if i & 1 == 0 { lo.x } else { hi.x },
            if i & 2 == 0 { lo.y } else { hi.y },
            if i & 4 == 0 { lo.z } else { hi.z },
        );
        to_bevy(&(centroid_scene + rotation * g.to_scene(&p)))
    };
    for (a, b) in [
        (0, 1),
        (2, 3),
        (4, 5),
        (6, 7),
        (0, 2),
        (1, 3),
        (4, 6),
        (5, 7),
        (0, 4),
        (1, 5),
        (2, 6),
        (3, 7),
    ] {
        gizmos.line(corner(a), corner(b), color);
    }
}

/// Colours of a sketched route where it is safe and where it is not.
pub const ROUTE_SAFE_COLOR: [f32; 3] = [0.2, 0.9, 0.3];
pub const ROUTE_UNSAFE_COLOR: [f32; 3] = [1.0, 0.1, 0.1];

/// The sketched route lifted into the world, green where it is safe and red where it is
/// not (before and after planning), and the stroke being drawn, white.
fn draw_route(
    gizmos: &mut Gizmos,
    scene: &crate::scene::Scene,
    edit: &Edit,
    plan: &PlanState,
    stroke: &super::steer_tool::SketchStroke,
) {
    let drawn: Vec<Vec3> = stroke
        .pixels
        .iter()
        .filter_map(|&[u, v]| scene.point_at(u as u32, v as u32))
        .map(|p| to_bevy(&p))
        .collect();
    gizmos.linestrip(drawn, Color::WHITE);
    let (Some(route), Some(world)) = (&edit.planned().route, &plan.world) else {
        return;
    };
    // The current plan's report holds the lifted route and its safety; only a route not
    // planned yet is lifted here (for the frames until its plan arrives).
    let current = plan.answered_annotation_revision == Some(edit.annotation_revision);
    let (lifted, safe) = match plan.plan.as_ref().and_then(|p| p.route.as_ref()) {
        Some(r) if current => (
            r.lifted
                .iter()
                .map(|p| world.grid.to_grid(&vec3(*p)))
                .collect(),
            r.safe.clone(),
        ),
        _ => {
            let lifted = crate::plan::route_sketch::lift(scene, world, route);
            let safe = crate::plan::route_sketch::safety(world, &lifted);
            (lifted, safe)
        }
    };
    let [safe_c, unsafe_c] =
        [ROUTE_SAFE_COLOR, ROUTE_UNSAFE_COLOR].map(|c| Color::srgb(c[0], c[1], c[2]));
    for (w, ok) in lifted.windows(2).zip(&safe) {
        let (a, b) = (world.grid.to_scene(&w[0]), world.grid.to_scene(&w[1]));
        gizmos.line(
            to_bevy(&a),
            to_bevy(&b),
            if *ok { safe_c } else { unsafe_c },
        );
    }
}

/// Draws the overlays for the current and pinned plans.
pub fn draw_overlays(
    mut gizmos: Gizmos,
    mut path_gizmos: Gizmos<PathGizmos>,
    session: Res<Session>,
    edit: Res<Edit>,
    plan: Res<PlanState>,
    view: Res<ViewSettings>,
    stroke: Res<super::steer_tool::SketchStroke>,
) {
    let Some(scene) = &session.scene else { return };
    draw_route(&mut gizmos, scene, &edit, &plan, &stroke);
    let up = to_bevy(&scene.up);
    // Goal markers for every annotated goal (the planned one brighter).
    for (i, g) in edit.annotation.goals.iter().enumerate() {
        let Ok(p) = crate::world::goal_surface_point(scene, g, i) else {
            continue;
        };
        let p = to_bevy(&p);
        let c = if i == edit.goal_index {
            Color::srgb(GOAL_COLOR[0], GOAL_COLOR[1], GOAL_COLOR[2])
        } else {
            Color::srgb(0.3, 0.6, 0.35)
        };
        gizmos.sphere(Isometry3d::from_translation(p), 0.02, c);
        gizmos.line(p, p + up * 0.12, c);
        path_gizmos.line(p + up * 0.005, p + up * 0.04, c);
    }
    for pinned in view.pinned.iter().filter(|p| p.visible) {
        let c = pinned.color;
        path_gizmos.linestrip(
            pinned.plan.curve.iter().map(|p| arr_to_bevy(*p)),
            Color::srgb(c[0], c[1], c[2]),
        );
    }
    let Some(p) = &plan.plan else { return };
    if view.show_seed {
        gizmos.linestrip(
            p.seed.iter().map(|q| arr_to_bevy(*q)),
            Color::srgba(0.85, 0.85, 0.85, 0.8),
        );
    }
    let frames: Vec<Vec3> = p.frames.iter().map(|q| arr_to_bevy(*q)).collect();
    match (view.path_colour, &p.risk) {
        (PathColour::Risk, Some(risk)) => {
            path_gizmos.linestrip_gradient(frames.iter().copied().zip(risk_colors(risk)));
        }
        (PathColour::Speed | PathColour::Risk, _) => {
            path_gizmos.linestrip_gradient(frames.iter().copied().zip(speed_colors(p)));
        }
        (PathColour::Flat, _) => path_gizmos.linestrip(
            p.curve.iter().map(|q| arr_to_bevy(*q)),
            Color::srgb(PATH_COLOR[0], PATH_COLOR[1], PATH_COLOR[2]),
        ),
    }
    if let (Some(risk), Some(world)) = (&p.risk, &plan.world) {
        risk_tube(&mut gizmos, world, &frames, risk);
    }
    // Via-points: a ring where the path passes each, numbered by order on the panel.
    let via_color = Color::srgb(VIA_COLOR[0], VIA_COLOR[1], VIA_COLOR[2]);
    for v in &p.vias {
        let c = arr_to_bevy(v.state);
        gizmos.sphere(Isometry3d::from_translation(c), 0.018, via_color);
        path_gizmos.line(c - up * 0.02, c + up * 0.02, via_color);
    }
    if view.show_frames {
        for f in &frames {
            gizmos.sphere(
                Isometry3d::from_translation(*f),
                0.004,
                Color::srgb(1.0, 1.0, 1.0),
            );
        }
    }
    if let Some(world) = &plan.world {
        let t = view.frame.min(p.frames.len().saturating_sub(1));
        let rotation = p.rotations.get(t).map_or_else(
            crate::math::Mat3::identity,
            crate::plan::plan_file::from_rows,
        );
        body_box(
            &mut gizmos,
            world,
            vec3(p.frames[t]),
            &rotation,
            Color::srgb(0.3, 0.85, 1.0),
        );
        if edit.planned().goal_rotation.is_some() || view.tool == super::state::Tool::Turn {
            turn_ring(
                &mut gizmos,
                &mut path_gizmos,
                scene,
                world,
                edit.planned(),
                p,
            );
        }
    }
}

/// Colour of the turn ring at the goal.
pub const TURN_COLOR: [f32; 3] = [1.0, 0.85, 0.1];

/// The turn ring: a circle about up at the goal state, a dim spoke where the object's
/// first axis points now and a bright one where the goal rotation turns it (its tilt
/// shown by the spoke leaving the ring's plane).
fn turn_ring(
    gizmos: &mut Gizmos,
    path_gizmos: &mut Gizmos<PathGizmos>,
    scene: &crate::scene::Scene,
    world: &WorldState,
    annotation: &crate::scene::Annotation,
    p: &Plan,
) {
    let up = scene.up;
    let extent = world.body_max_in_grid - world.body_min_in_grid;
    let radius = 0.6 * extent.x.max(extent.y).max(0.04);
    let centre = vec3(p.goal);
    let c = Color::srgb(TURN_COLOR[0], TURN_COLOR[1], TURN_COLOR[2]);
    let normal = to_bevy(&up).normalize();
    let ring = Isometry3d::new(to_bevy(&centre), Quat::from_rotation_arc(Vec3::Z, normal));
    path_gizmos.circle(ring, radius, c);
    // The grid's x axis is horizontal: the object's "first axis" as the ring shows it.
    let axis = world.grid.grid_from_scene.row(0).transpose();
    let r = crate::editing::turning::goal_matrix(annotation.goal_rotation.as_ref(), &up);
    gizmos.line(
        to_bevy(&centre),
        to_bevy(&(centre + axis * radius)),
        Color::srgba(TURN_COLOR[0], TURN_COLOR[1], TURN_COLOR[2], 0.4),
    );
    path_gizmos.line(to_bevy(&centre), to_bevy(&(centre + r * axis * radius)), c);
}

/// Advances the scrubbed frame while playing (49 frames in ~3 s).
pub fn animate_playback(time: Res<Time>, plan: Res<PlanState>, mut view: ResMut<ViewSettings>) {
    if !view.playing {
        return;
    }
    let Some(p) = &plan.plan else { return };
    view.play_time += time.delta_secs();
    let n = p.frames.len().max(1);
    let t = ((view.play_time * 16.0) as usize) % n;
    view.frame = t;
}
