//! Keyboard shortcuts → commands (only when egui does not want the keyboard).

use bevy::prelude::*;

use super::ExportRequest;
use super::camera::CameraCommand;
use super::commands::EditorCommand;
use super::state::{ColorMode, LandscapeMode, Tool, ViewSettings};

/// Every shortcut, for the help overlay (F1).
pub const SHORTCUTS: &[(&str, &str)] = &[
    (
        "Left click",
        "use the tool: select object (O) / set goal (G) / paint (B) / erase (E)",
    ),
    ("Shift+click", "add another goal (counterfactual goal set)"),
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
    ("Ctrl+S / Ctrl+O", "save / open annotation"),
    ("Ctrl+E", "export DaS inputs"),
    ("PageDown / PageUp", "next / previous scene"),
    ("F12", "screenshot"),
    ("F1 or ?", "this help"),
];

/// Maps key presses to commands.
pub fn keyboard_shortcuts(
    keys: Res<ButtonInput<KeyCode>>,
    mut view: ResMut<ViewSettings>,
    mut out: MessageWriter<EditorCommand>,
    mut cam: MessageWriter<CameraCommand>,
    mut export: MessageWriter<ExportRequest>,
) {
    let ctrl = keys.pressed(KeyCode::ControlLeft) || keys.pressed(KeyCode::ControlRight);
    let shift = keys.pressed(KeyCode::ShiftLeft) || keys.pressed(KeyCode::ShiftRight);
    let pressed = |k| keys.just_pressed(k);
    if ctrl {
        if pressed(KeyCode::KeyZ) {
            out.write(if shift {
                EditorCommand::Redo
            } else {
                EditorCommand::Undo
            });
        }
        if pressed(KeyCode::KeyY) {
            out.write(EditorCommand::Redo);
        }
        if pressed(KeyCode::KeyS) {
            out.write(EditorCommand::Save);
        }
        if pressed(KeyCode::KeyO) {
            export.write(ExportRequest::OpenAnnotationDialog);
        }
        if pressed(KeyCode::KeyE) {
            export.write(ExportRequest::Das(None));
        }
        return;
    }
    let tools = [
        (KeyCode::KeyO, Tool::SelectObject),
        (KeyCode::KeyG, Tool::Goal),
        (KeyCode::KeyB, Tool::Paint),
        (KeyCode::KeyE, Tool::Erase),
    ];
    for (k, t) in tools {
        if pressed(k) {
            out.write(EditorCommand::SetTool(t));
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
            out.write(EditorCommand::SetColorMode(m));
        }
    }
    if pressed(KeyCode::KeyP) {
        cam.write(CameraCommand::Photo);
    }
    if pressed(KeyCode::KeyR) {
        cam.write(CameraCommand::Reset);
    }
    if pressed(KeyCode::KeyF) {
        cam.write(CameraCommand::FocusObject);
    }
    if pressed(KeyCode::KeyT) {
        if shift {
            let next = if view.landscape == LandscapeMode::Terrain {
                LandscapeMode::Off
            } else {
                LandscapeMode::Terrain
            };
            out.write(EditorCommand::SetLandscape(next));
        } else {
            cam.write(CameraCommand::TopDown);
        }
    }
    if pressed(KeyCode::KeyL) {
        let next = if view.landscape == LandscapeMode::Slice {
            LandscapeMode::Off
        } else {
            LandscapeMode::Slice
        };
        out.write(EditorCommand::SetLandscape(next));
    }
    if pressed(KeyCode::Space) {
        out.write(EditorCommand::TogglePlay);
    }
    if pressed(KeyCode::ArrowRight) {
        out.write(EditorCommand::SetFrame(view.frame + 1));
    }
    if pressed(KeyCode::ArrowLeft) {
        out.write(EditorCommand::SetFrame(view.frame.saturating_sub(1)));
    }
    if pressed(KeyCode::PageDown) {
        out.write(EditorCommand::NextScene);
    }
    if pressed(KeyCode::PageUp) {
        out.write(EditorCommand::PreviousScene);
    }
    if pressed(KeyCode::F12) {
        export.write(ExportRequest::Screenshot(None));
    }
    if pressed(KeyCode::F1) || (shift && pressed(KeyCode::Slash)) {
        view.show_help = !view.show_help;
    }
}
