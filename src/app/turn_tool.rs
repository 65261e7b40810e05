//! The Turn tool: drag anywhere in the view to turn the object at the goal — dragging
//! right turns it counter-clockwise seen from above (yaw about up), Shift+drag up tips
//! its top away from the viewer (a tilt about the view's horizontal axis). While the drag lasts the plan previews the turn (not recorded); the
//! release is one undoable edit. The ring at the goal shows the turn (`overlay`); the
//! maths is `crate::editing::turning`'s.

use bevy::input::mouse::AccumulatedMouseMotion;
use bevy::prelude::*;

use super::convert::to_scene;
use super::edit_commands::EditCommand;
use super::state::{Edit, Session, Tool, ViewSettings};
use crate::editing::turning::{self, DEG_PER_PX};
use crate::math::Mat3;

/// The drag in progress: the rotation it started from and how far it has turned.
#[derive(Resource, Default)]
pub struct TurnDrag {
    start: Option<Mat3>,
    yaw_deg: f32,
    tilt_deg: f32,
    /// The last previewed (yaw, tilt), so a preview is sent only when they change.
    shown: Option<(f32, f32)>,
}

/// Mouse input of the Turn tool → goal-rotation previews and edits.
pub fn turn_input(
    buttons: Res<ButtonInput<MouseButton>>,
    keys: Res<ButtonInput<KeyCode>>,
    motion: Res<AccumulatedMouseMotion>,
    cams: Query<&GlobalTransform, With<super::camera::OrbitCamera>>,
    session: Res<Session>,
    view: Res<ViewSettings>,
    edit: Res<Edit>,
    mut drag: ResMut<TurnDrag>,
    mut out: MessageWriter<EditCommand>,
) {
    let Some(scene) = &session.scene else { return };
    if view.tool != Tool::Turn {
        drag.start = None;
        return;
    }
    if buttons.just_pressed(MouseButton::Left) {
        *drag = TurnDrag {
            start: Some(turning::goal_matrix(
                edit.annotation.goal_rotation.as_ref(),
                &scene.up,
            )),
            ..Default::default()
        };
        return;
    }
    let Some(start) = drag.start else { return };
    let shift = super::modifiers::shift_held(&keys);
    if shift {
        // Up tips the object's top away from the viewer.
        drag.tilt_deg += motion.delta.y * DEG_PER_PX;
    } else {
        // Right turns it counter-clockwise seen from above (its near side moves right).
        drag.yaw_deg += motion.delta.x * DEG_PER_PX;
    }
    // The view's horizontal axis, in the scene frame.
    let side = cams
        .single()
        .map(|t| to_scene(t.right().as_vec3()))
        .unwrap_or_else(|_| crate::math::Vec3::x());
    let rotation = turning::dragged(&start, &scene.up, &side, drag.yaw_deg, drag.tilt_deg);
    let released = buttons.just_released(MouseButton::Left) || !buttons.pressed(MouseButton::Left);
    let now = (drag.yaw_deg, drag.tilt_deg);
    if released {
        drag.start = None;
        out.write(EditCommand::SetGoalRotation {
            rotation: Some(rotation),
            preview: false,
        });
    } else if drag.shown != Some(now) {
        drag.shown = Some(now);
        out.write(EditCommand::SetGoalRotation {
            rotation: Some(rotation),
            preview: true,
        });
    }
}
