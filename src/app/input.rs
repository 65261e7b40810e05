//! Keyboard shortcuts → commands (only when egui does not want the keyboard).

use bevy::prelude::*;

use super::camera::CameraCommand;
use super::commands::CommandWriters;
use super::edit_commands::EditCommand;
use super::exports::ExportRequest;
use super::modifiers::{ctrl_held, shift_held};
use super::segmenting::SegmentCommand;
use super::session::SessionCommand;
use super::state::{ColorMode, LandscapeMode, Tool, ViewSettings};
use super::view_commands::ViewCommand;

/// Every shortcut, for the help overlay (F1).
pub const SHORTCUTS: &[(&str, &str)] = &[
    (
        "Left click",
        "use the tool: select object (O) / set goal (G) / paint (B) / erase (E) / segment (S) / label brush (K)",
    ),
    (
        "Drag",
        "steer the path (V) / sketch the route (D) / turn at the goal (Y; Shift: tilt)",
    ),
    ("Shift+click", "add another goal; segment: add a seed"),
    ("Ctrl+click", "segment: cut the region under the cursor"),
    (
        "O, click, Enter",
        "an unlabelled thing becomes the object (a second click accepts too); then G's click sets the goal",
    ),
    ("Right drag", "orbit"),
    ("Middle drag / Shift+right drag", "pan"),
    ("Scroll", "zoom; Ctrl+scroll: brush radius"),
    (
        "P / R / F / T",
        "photo view / reset / focus object / top view",
    ),
    ("1 2 3 4", "colour: photo, role, risk, cost"),
    ("L / Shift+T", "cost slice / terrain on-off"),
    ("Space", "play the motion"),
    ("← →", "scrub frames"),
    ("Ctrl+Z, Ctrl+Shift+Z / Ctrl+Y", "undo, redo"),
    (
        "Ctrl+S / Ctrl+Shift+S / Ctrl+O",
        "save / save a copy as / open annotation",
    ),
    (
        "Enter / Esc",
        "accept the grown segment (as the object with O) / drop it",
    ),
    ("Ctrl+E", "export DaS inputs"),
    ("PageDown / PageUp", "next / previous scene"),
    ("F12", "screenshot"),
    ("F1 or ?", "this help"),
];

/// Maps key presses to commands.
pub fn keyboard_shortcuts(
    keys: Res<ButtonInput<KeyCode>>,
    mut view: ResMut<ViewSettings>,
    mut out: CommandWriters,
) {
    let (ctrl, shift) = (ctrl_held(&keys), shift_held(&keys));
    let pressed = |k| keys.just_pressed(k);
    if ctrl {
        if pressed(KeyCode::KeyZ) {
            out.edit.write(if shift {
                EditCommand::Redo
            } else {
                EditCommand::Undo
            });
        }
        if pressed(KeyCode::KeyY) {
            out.edit.write(EditCommand::Redo);
        }
        if pressed(KeyCode::KeyS) {
            if shift {
                out.export.write(ExportRequest::SaveAnnotationAsDialog);
            } else {
                out.session.write(SessionCommand::Save);
            }
        }
        if pressed(KeyCode::KeyO) {
            out.export.write(ExportRequest::OpenAnnotationDialog);
        }
        if pressed(KeyCode::KeyE) {
            out.export.write(ExportRequest::Das(None));
        }
        return;
    }
    let tools = [
        (KeyCode::KeyO, Tool::SelectObject),
        (KeyCode::KeyG, Tool::Goal),
        (KeyCode::KeyB, Tool::Paint),
        (KeyCode::KeyE, Tool::Erase),
        (KeyCode::KeyS, Tool::Segment),
        (KeyCode::KeyK, Tool::LabelBrush),
        (KeyCode::KeyV, Tool::Steer),
        (KeyCode::KeyD, Tool::Sketch),
        (KeyCode::KeyY, Tool::Turn),
    ];
    for (k, t) in tools {
        if pressed(k) {
            out.view.write(ViewCommand::Tool(t));
        }
    }
    let modes = [
        (KeyCode::Digit1, ColorMode::Photo),
        (KeyCode::Digit2, ColorMode::Role),
        (KeyCode::Digit3, ColorMode::Risk),
        (KeyCode::Digit4, ColorMode::Cost),
        (KeyCode::Digit5, ColorMode::Filters),
    ];
    for (k, m) in modes {
        if pressed(k) {
            out.view.write(ViewCommand::ColorMode(m));
        }
    }
    if pressed(KeyCode::KeyP) {
        out.camera.write(CameraCommand::Photo);
    }
    if pressed(KeyCode::KeyR) {
        out.camera.write(CameraCommand::Reset);
    }
    if pressed(KeyCode::KeyF) {
        out.camera.write(CameraCommand::FocusObject);
    }
    if pressed(KeyCode::KeyT) {
        if shift {
            let next = if view.landscape == LandscapeMode::Terrain {
                LandscapeMode::Off
            } else {
                LandscapeMode::Terrain
            };
            out.view.write(ViewCommand::Landscape(next));
        } else {
            out.camera.write(CameraCommand::TopDown);
        }
    }
    if pressed(KeyCode::KeyL) {
        let next = if view.landscape == LandscapeMode::Slice {
            LandscapeMode::Off
        } else {
            LandscapeMode::Slice
        };
        out.view.write(ViewCommand::Landscape(next));
    }
    if pressed(KeyCode::Enter) || pressed(KeyCode::NumpadEnter) {
        out.segment.write(SegmentCommand::Accept);
    }
    if pressed(KeyCode::Escape) {
        out.segment.write(SegmentCommand::Clear);
    }
    if pressed(KeyCode::Space) {
        out.view.write(ViewCommand::TogglePlay);
    }
    if pressed(KeyCode::ArrowRight) {
        out.view.write(ViewCommand::Frame(view.frame + 1));
    }
    if pressed(KeyCode::ArrowLeft) {
        out.view
            .write(ViewCommand::Frame(view.frame.saturating_sub(1)));
    }
    if pressed(KeyCode::PageDown) {
        out.session.write(SessionCommand::NextScene);
    }
    if pressed(KeyCode::PageUp) {
        out.session.write(SessionCommand::PreviousScene);
    }
    if pressed(KeyCode::F12) {
        out.export.write(ExportRequest::Screenshot(None));
    }
    if pressed(KeyCode::F1) || (shift && pressed(KeyCode::Slash)) {
        view.show_help = !view.show_help;
    }
}
