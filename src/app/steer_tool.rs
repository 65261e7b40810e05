//! The Steer and Sketch tools. Steer: press on the drawn path (a frame position or a via-point marker),
//! drag across the surfaces under the cursor (Alt+drag: the height), release. While the
//! drag lasts the plan previews the via-point (not recorded); the release is one
//! undoable edit. Sketch: draw over the surfaces; the release sets the route (the
//! surface points under the stroke, [`SKETCH_HEIGHT_M`] above them). The maths is
//! `crate::editing::steering`'s and `crate::plan::route_sketch`'s.

use bevy::input::mouse::AccumulatedMouseMotion;
use bevy::prelude::*;

use super::edit_commands::EditCommand;
use super::state::{Edit, PlanState, Session, Tool, ViewSettings};
use super::tools::{Hover, projector};
use crate::editing::steering::{self, Grab};
use crate::math::vec3;

/// How near the cursor a path point must be to be grabbed, viewport pixels.
const GRAB_RADIUS_PX: f32 = 12.0;
/// Height change per pixel of Alt+drag, metres.
const HEIGHT_PER_PX_M: f32 = 0.002;

/// Height of the object's bottom above the surfaces along a sketched route, metres.
pub const SKETCH_HEIGHT_M: f32 = 0.05;

/// The stroke being sketched: image pixels under the cursor, in order.
#[derive(Resource, Default)]
pub struct SketchStroke {
    pub pixels: Vec<[f32; 2]>,
}

/// Mouse input of the Sketch tool → the route.
pub fn sketch_input(
    buttons: Res<ButtonInput<MouseButton>>,
    session: Res<Session>,
    view: Res<ViewSettings>,
    hover: Res<Hover>,
    mut stroke: ResMut<SketchStroke>,
    mut out: MessageWriter<EditCommand>,
) {
    let Some(scene) = &session.scene else { return };
    if view.tool != Tool::Sketch {
        stroke.pixels.clear();
        return;
    }
    if buttons.pressed(MouseButton::Left)
        && let Some(px) = hover.pixel
    {
        let p = [(px % scene.width) as f32, (px / scene.width) as f32];
        if stroke.pixels.last() != Some(&p) {
            stroke.pixels.push(p);
        }
    }
    if buttons.just_released(MouseButton::Left) {
        let pixels = std::mem::take(&mut stroke.pixels);
        if pixels.len() >= 2 {
            out.write(EditCommand::SetRoute(Some(crate::scene::RouteSketch {
                points: pixels,
                height_m: SKETCH_HEIGHT_M,
            })));
        }
    }
}

/// The drag in progress.
#[derive(Resource, Default)]
pub struct SteerDrag {
    grab: Option<Grab>,
    /// Where the dragged via-point sits in the list.
    index: usize,
    height_m: f32,
    /// The last previewed pixel and height (a preview is sent only when they change).
    shown: Option<(usize, f32)>,
}

/// Mouse input of the Steer tool → via-point previews and edits.
#[allow(clippy::too_many_arguments)]
pub fn steer_input(
    buttons: Res<ButtonInput<MouseButton>>,
    keys: Res<ButtonInput<KeyCode>>,
    motion: Res<AccumulatedMouseMotion>,
    cams: Query<(&Camera, &GlobalTransform), With<super::camera::OrbitCamera>>,
    session: Res<Session>,
    view: Res<ViewSettings>,
    hover: Res<Hover>,
    edit: Res<Edit>,
    plan: Res<PlanState>,
    mut drag: ResMut<SteerDrag>,
    mut out: MessageWriter<EditCommand>,
) {
    let (Some(scene), Some(current)) = (&session.scene, plan.plan.as_deref()) else {
        return;
    };
    if view.tool != Tool::Steer {
        drag.grab = None;
        return;
    }
    let vias = &edit.annotation.via_points;
    if buttons.just_pressed(MouseButton::Left) {
        let (Some(c), Ok((camera, t))) = (hover.cursor, cams.single()) else {
            return;
        };
        let Some(pr) = projector(camera, t) else {
            return;
        };
        let Some(grab) = steering::grab(&pr, current, (c.x, c.y), GRAB_RADIUS_PX) else {
            return;
        };
        let (index, height_m) = match grab {
            Grab::Via(i) => (i, vias.get(i).map_or(0.0, |v| v.height_m)),
            Grab::Frame(f) => {
                let height = match (&plan.world, hover.pixel) {
                    (Some(world), Some(px)) if scene.valid[px] => steering::height_above(
                        world,
                        &vec3(current.frames[f]),
                        &vec3(scene.points[px]),
                    ),
                    _ => 0.05,
                };
                (steering::insertion_index(current, f), height.max(0.01))
            }
        };
        *drag = SteerDrag {
            grab: Some(grab),
            index,
            height_m,
            shown: None,
        };
        return;
    }
    let Some(grab) = drag.grab else { return };
    let alt = keys.pressed(KeyCode::AltLeft) || keys.pressed(KeyCode::AltRight);
    if alt {
        drag.height_m = (drag.height_m - motion.delta.y * HEIGHT_PER_PX_M)
            .clamp(0.0, crate::scene::annotation::MAX_VIA_HEIGHT_M);
    }
    let released = buttons.just_released(MouseButton::Left) || !buttons.pressed(MouseButton::Left);
    let pixel = match (alt, drag.shown) {
        // Alt keeps the place and changes the height.
        (true, Some((px, _))) => Some(px),
        _ => hover.pixel,
    };
    let Some(pixel) = pixel else {
        if released {
            drag.grab = None;
        }
        return;
    };
    let Some(via) = steering::via_at_pixel(scene, pixel, drag.height_m) else {
        return;
    };
    let now = (pixel, drag.height_m);
    if released {
        drag.grab = None;
        out.write(EditCommand::SetVias {
            vias: steering::dragged(vias, grab, drag.index, via),
            preview: false,
            what: "drag path",
        });
    } else if drag.shown != Some(now) {
        drag.shown = Some(now);
        out.write(EditCommand::SetVias {
            vias: steering::dragged(vias, grab, drag.index, via),
            preview: true,
            what: "drag path",
        });
    }
}
