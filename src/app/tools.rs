//! Mouse tools over the 3D view: hover read-out, click to select the object or set a goal
//! (shift adds a goal), click to grow a segment (shift adds a seed, ctrl cuts), and the
//! screen-space brush for hazards and labels (drag to paint, scroll with Ctrl to resize). All maths lives in `crate::editing`; this file only gathers input.

use std::sync::{Arc, Weak};

use bevy::input::mouse::AccumulatedMouseScroll;
use bevy::prelude::*;
use bevy::window::PrimaryWindow;

use super::convert::clip_from_scene;
use super::edit_commands::{EditCommand, LabelCommand};
use super::segmenting::{SegmentCommand, regrow};
use super::state::{SegmentCache, SegmentTool, Session, Tool, ViewSettings};
use crate::editing::brush::{self, Brush};
use crate::editing::pick::pick_point_in;
use crate::editing::pixel_bounds::PixelBounds;
use crate::editing::projector::ScreenProjector;
use crate::scene::{Goal, Scene};

/// What is under the cursor.
#[derive(Resource, Default, Clone, Debug)]
pub struct Hover {
    pub cursor: Option<Vec2>,
    /// Pixel index of the point under the cursor.
    pub pixel: Option<usize>,
    /// The stroke being painted (screen points).
    pub stroke: Vec<(f32, f32)>,
    /// The open scene's pixel-block bounds, for picking and painting (the `Weak` keeps
    /// the scene's allocation, so another scene is never taken for it).
    bounds: Option<(Weak<Scene>, Arc<PixelBounds>)>,
}

impl Hover {
    /// The pixel-block bounds of `scene`, computed once per scene.
    pub fn bounds_for(&mut self, scene: &Arc<Scene>) -> Arc<PixelBounds> {
        if let Some((s, b)) = &self.bounds
            && Weak::ptr_eq(s, &Arc::downgrade(scene))
        {
            return b.clone();
        }
        let b = Arc::new(PixelBounds::new(
            &scene.points,
            &scene.valid,
            scene.width,
            scene.height,
        ));
        self.bounds = Some((Arc::downgrade(scene), b.clone()));
        b
    }
}

/// The scene-frame projector of a camera (viewport in logical pixels).
pub fn projector(camera: &Camera, transform: &GlobalTransform) -> Option<ScreenProjector> {
    let size = camera.logical_viewport_size()?;
    let clip_from_world = camera.clip_from_view() * transform.affine().inverse();
    Some(ScreenProjector {
        view_proj: clip_from_scene(clip_from_world),
        width: size.x,
        height: size.y,
    })
}

/// The point-map pixels a brush stroke (viewport pixels) covers under `camera`: the one
/// brush path for mouse strokes and scripted ones.
pub fn brush_pixels(
    scene: &crate::scene::Scene,
    bounds: Option<&PixelBounds>,
    camera: &Camera,
    transform: &GlobalTransform,
    stroke: &[(f32, f32)],
    radius_px: f32,
) -> Option<Vec<u32>> {
    let pr = projector(camera, transform)?;
    let brush = Brush {
        radius_px,
        ..Default::default()
    };
    Some(match bounds {
        Some(b) if b.fits(scene.width, scene.height) => {
            brush::select_in(&pr, &scene.points, &scene.valid, b, stroke, &brush)
        }
        _ => brush::select(&pr, &scene.points, &scene.valid, stroke, &brush),
    })
}

/// Updates the hover read-out from the cursor (skipped when the cursor did not move).
pub fn update_hover(
    window: Query<&Window, With<PrimaryWindow>>,
    cams: Query<(&Camera, &GlobalTransform), With<super::camera::OrbitCamera>>,
    session: Res<Session>,
    layout: Res<super::state::UiLayout>,
    scripted: Option<Res<super::scripted_input::ScriptedInput>>,
    mut hover: ResMut<Hover>,
) {
    let Some(scene) = &session.scene else { return };
    // The window's cursor, or where a headless script put its pointer.
    let pointer = match window.single() {
        Ok(window) => window.cursor_position(),
        Err(_) => scripted.and_then(|s| s.pointer),
    };
    // Cursor in 3D-viewport coordinates (the viewport starts right of the left panel).
    let left = if layout.hidden { 0.0 } else { layout.left };
    let cursor = pointer
        .map(|c| c - Vec2::new(left, 0.0))
        .filter(|c| c.x >= 0.0);
    if cursor == hover.cursor {
        return;
    }
    hover.cursor = cursor;
    let (Some(c), Ok((camera, t))) = (cursor, cams.single()) else {
        hover.pixel = None;
        return;
    };
    let Some(pr) = projector(camera, t) else {
        return;
    };
    let bounds = hover.bounds_for(scene);
    hover.pixel = pick_point_in(&pr, &scene.points, &scene.valid, &bounds, (c.x, c.y), 6.0);
}

/// On opening a scene, the tool its annotation needs first: the Object tool where no
/// object is set (a raw frame), else the Goal tool — only in place of those two, never of
/// a brush or a drag tool the person chose.
pub fn first_tool_for_scene(
    session: Res<Session>,
    edit: Res<super::state::Edit>,
    mut view: ResMut<ViewSettings>,
    mut opened: Local<Option<u64>>,
) {
    if session.scene.is_none() || *opened == Some(session.opened) {
        return;
    }
    *opened = Some(session.opened);
    if matches!(view.tool, Tool::SelectObject | Tool::Goal) {
        view.tool = if edit.annotation.object.is_none() {
            Tool::SelectObject
        } else {
            Tool::Goal
        };
    }
}

/// Clicks and brush strokes → editor commands.
pub fn tool_input(
    buttons: Res<ButtonInput<MouseButton>>,
    keys: Res<ButtonInput<KeyCode>>,
    scroll: Res<AccumulatedMouseScroll>,
    cams: Query<(&Camera, &GlobalTransform), With<super::camera::OrbitCamera>>,
    session: Res<Session>,
    mut view: ResMut<ViewSettings>,
    mut hover: ResMut<Hover>,
    mut segment: ResMut<SegmentTool>,
    mut segments: ResMut<SegmentCache>,
    mut out: MessageWriter<EditCommand>,
    mut segment_out: MessageWriter<SegmentCommand>,
) {
    let Some(scene) = &session.scene else { return };
    let (shift, ctrl) = (
        super::modifiers::shift_held(&keys),
        super::modifiers::ctrl_held(&keys),
    );
    if ctrl && scroll.delta.y != 0.0 {
        view.brush_radius_px =
            (view.brush_radius_px * (1.0 + 0.1 * scroll.delta.y)).clamp(2.0, 200.0);
    }
    match view.tool {
        Tool::SelectObject | Tool::Goal => {
            if !buttons.just_pressed(MouseButton::Left) {
                return;
            }
            let Some(pixel) = hover.pixel else { return };
            if view.tool == Tool::SelectObject {
                let label = scene.label_map[pixel];
                if segment.as_object && segment.pixels.binary_search(&(pixel as u32)).is_ok() {
                    // A second click on the grown segment accepts it as the object.
                    segment_out.write(SegmentCommand::Accept);
                } else if label != 0 {
                    segment_out.write(SegmentCommand::Clear);
                    out.write(EditCommand::SelectObject(label));
                    view.tool = Tool::Goal;
                } else {
                    // An unlabelled point: grow its segment, to be accepted as the object
                    // (Enter or a second click) under the proposed name or a typed one.
                    segment.seeds = vec![pixel];
                    segment.cuts.clear();
                    segment.as_object = true;
                    regrow(scene, &session, &mut segment, &mut segments);
                }
            } else {
                let (x, y) = ((pixel % scene.width) as u32, (pixel / scene.width) as u32);
                let p = scene.points[pixel];
                out.write(EditCommand::SetGoal {
                    goal: Goal {
                        pixel: Some([x, y]),
                        point: Some(p),
                    },
                    add: shift,
                });
            }
        }
        Tool::Segment => {
            if !buttons.just_pressed(MouseButton::Left) {
                return;
            }
            let Some(pixel) = hover.pixel else { return };
            if ctrl {
                segment.cuts.push(pixel);
            } else if shift {
                segment.seeds.push(pixel);
            } else {
                segment.seeds = vec![pixel];
                segment.cuts.clear();
            }
            regrow(scene, &session, &mut segment, &mut segments);
        }
        // `super::steer_tool` drags the path and draws the route; `super::turn_tool` turns.
        Tool::Steer | Tool::Sketch | Tool::Turn => {}
        Tool::Paint | Tool::Erase | Tool::LabelBrush => {
            if buttons.pressed(MouseButton::Left)
                && let Some(c) = hover.cursor
            {
                hover.stroke.push((c.x, c.y));
            }
            if buttons.just_released(MouseButton::Left) && !hover.stroke.is_empty() {
                let Ok((camera, t)) = cams.single() else {
                    return;
                };
                let stroke = std::mem::take(&mut hover.stroke);
                let bounds = hover.bounds_for(scene);
                let Some(pixels) = brush_pixels(
                    scene,
                    Some(&bounds),
                    camera,
                    t,
                    &stroke,
                    view.brush_radius_px,
                ) else {
                    return;
                };
                if view.tool == Tool::LabelBrush {
                    let Some(id) = segment.brush_label else {
                        return;
                    };
                    out.write(EditCommand::Label(LabelCommand::Paint {
                        id,
                        pixels,
                        erase: segment.brush_erase,
                    }));
                    return;
                }
                out.write(EditCommand::Paint {
                    pixels,
                    role: view.paint_role,
                    risk: view.paint_risk,
                    erase: view.tool == Tool::Erase,
                });
            }
        }
    }
}
