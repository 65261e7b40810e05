//! What a headless script's steps send: the same messages the panels send for the same
//! change ([`step_messages`]), and the camera command of a camera step.

use super::camera::CameraCommand;
use super::commands::Emit;
use super::edit_commands::{EditCommand, LabelCommand};
use super::session::SessionCommand;
use super::state::{ColorMode, LandscapeMode, PathColour, ViewSettings};
use super::view_commands::ViewCommand;
use crate::editing::script::{CameraStep, Step};
use crate::editing::slice::SliceQuantity;
use crate::scene::{Goal, RouteSketch, ViaPoint};

/// What a script step sends when it only sends messages: the same messages the panels
/// send for the same change. `None` for the steps that wait, paint or capture; an error
/// names what the step got wrong.
pub fn step_messages(step: &Step, view: &ViewSettings) -> Option<Result<Vec<Emit>, String>> {
    let edit = |c| Some(Ok(vec![Emit::Edit(c)]));
    let view_cmd = |c| Some(Ok(vec![Emit::View(c)]));
    let session = |c| Some(Ok(vec![Emit::Session(c)]));
    match step.clone() {
        Step::LoadAnnotation(p) => session(SessionCommand::LoadAnnotation(p)),
        Step::SelectObject(id) => edit(EditCommand::SelectObject(id)),
        Step::SetGoal { pixel, point, add } => edit(EditCommand::SetGoal {
            goal: Goal { pixel, point },
            add,
        }),
        Step::Via {
            pixel,
            point,
            height_m,
        } => edit(EditCommand::AddVia(ViaPoint {
            pixel,
            point,
            height_m,
        })),
        Step::DragPath {
            frame,
            to_pixel,
            height_m,
        } => edit(EditCommand::DragFrame {
            frame,
            via: ViaPoint {
                pixel: Some(to_pixel),
                point: None,
                height_m,
            },
        }),
        Step::ClearVia {} => edit(EditCommand::ClearVias),
        Step::GoalRotation(rotation) => edit(EditCommand::SetGoalRotation {
            rotation,
            preview: false,
        }),
        Step::AllowTilt(allow) => edit(EditCommand::SetAllowTilt(allow)),
        Step::SketchRoute { points, height_m } => edit(EditCommand::SetRoute(
            (!points.is_empty()).then_some(RouteSketch { points, height_m }),
        )),
        Step::Set(map) => Some(Ok(map
            .into_iter()
            .map(|(name, value)| Emit::Edit(EditCommand::SetWeight { name, value }))
            .collect())),
        Step::Variant(v) => edit(EditCommand::SetVariant(v)),
        Step::ColorMode(m) => Some(
            ColorMode::parse(&m)
                .map(|m| vec![Emit::View(ViewCommand::ColorMode(m))])
                .ok_or_else(|| format!("unknown colour mode {m:?} (photo, role, risk, cost)")),
        ),
        Step::Landscape(m) => Some(
            match m.as_str() {
                "off" => Ok(LandscapeMode::Off),
                "slice" => Ok(LandscapeMode::Slice),
                "terrain" => Ok(LandscapeMode::Terrain),
                _ => Err(format!("unknown landscape {m:?} (off, slice, terrain)")),
            }
            .map(|mode| vec![Emit::View(ViewCommand::Landscape(mode))]),
        ),
        Step::SliceQuantity(q) => Some(
            match q.as_str() {
                "potential" => Ok(SliceQuantity::Potential),
                "stretch" => Ok(SliceQuantity::Stretch),
                _ => Err(format!("unknown slice quantity {q:?} (potential, stretch)")),
            }
            .map(|quantity| {
                vec![Emit::View(ViewCommand::Slice {
                    quantity,
                    offset_m: view.slice_offset_m,
                })]
            }),
        ),
        Step::Frame(f) => view_cmd(ViewCommand::Frame(f)),
        Step::PathColor(c) => Some(
            PathColour::ALL
                .into_iter()
                .find(|p| p.as_str() == c)
                .map(|path_colour| {
                    vec![Emit::View(ViewCommand::Overlays {
                        seed: view.show_seed,
                        frames: view.show_frames,
                        path_colour,
                    })]
                })
                .ok_or_else(|| format!("unknown path colour {c:?} (speed, risk, flat)")),
        ),
        Step::Panels(show) => view_cmd(ViewCommand::ShowPanels(show)),
        Step::Save => session(SessionCommand::Save),
        Step::Autosave => session(SessionCommand::Autosave),
        Step::ProposeLabels {} => edit(EditCommand::Label(LabelCommand::Propose)),
        Step::RenameLabel { id, name } => {
            edit(EditCommand::Label(LabelCommand::Rename { id, name }))
        }
        Step::DeleteLabel { id } => edit(EditCommand::Label(LabelCommand::Delete(id))),
        Step::Segment { .. } | Step::LabelPaint { .. } => None,
        Step::Paint { .. }
        | Step::Camera(_)
        | Step::WaitPlan
        | Step::Sweep { .. }
        | Step::ExportDas(_)
        | Step::Quit
        | Step::Screenshot(_)
        | Step::Key(_)
        | Step::Click { .. } => None,
    }
}

/// The camera command of a camera step.
pub fn camera_command(c: CameraStep) -> Result<CameraCommand, String> {
    match c {
        CameraStep::Named(n) if n == "photo" => Ok(CameraCommand::Photo),
        CameraStep::Named(n) if n == "top" => Ok(CameraCommand::TopDown),
        CameraStep::Named(n) if n == "focus" => Ok(CameraCommand::FocusObject),
        CameraStep::Named(n) => Err(format!(
            "unknown camera {n:?} (photo, top, focus or {{yaw, pitch}})"
        )),
        CameraStep::Orbit {
            yaw,
            pitch,
            distance,
        } => Ok(CameraCommand::Orbit {
            yaw_deg: yaw,
            pitch_deg: pitch,
            distance,
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::editing::script::Script;
    use crate::plan::Variant;

    fn script(json: &str) -> Result<(), String> {
        let s: Script = serde_json::from_str(json).map_err(|e| e.to_string())?;
        s.validate().map_err(|e| e.to_string())
    }

    #[test]
    fn steps_send_the_messages_the_panels_send() {
        let view = ViewSettings {
            show_seed: false,
            slice_offset_m: 0.12,
            ..Default::default()
        };
        let sent = |step: Step| format!("{:?}", step_messages(&step, &view));
        // The panels send these for the same changes (ui.rs view_ui, the panel toggle).
        let ui = |e: Emit| format!("{:?}", Some(Ok::<_, String>(vec![e])));
        assert_eq!(
            sent(Step::PathColor("flat".into())),
            ui(Emit::View(ViewCommand::Overlays {
                seed: false,
                frames: view.show_frames,
                path_colour: PathColour::Flat,
            }))
        );
        assert_eq!(
            sent(Step::SliceQuantity("stretch".into())),
            ui(Emit::View(ViewCommand::Slice {
                quantity: SliceQuantity::Stretch,
                offset_m: 0.12,
            }))
        );
        assert_eq!(
            sent(Step::Panels(false)),
            ui(Emit::View(ViewCommand::ShowPanels(false)))
        );
        assert_eq!(
            sent(Step::Variant(Variant::NoSafety)),
            ui(Emit::Edit(EditCommand::SetVariant(Variant::NoSafety)))
        );
        let bad = step_messages(&Step::Landscape("cubist".into()), &view);
        assert!(matches!(bad, Some(Err(e)) if e.contains("cubist")));
        // Steps that wait or capture are not plain messages.
        assert!(step_messages(&Step::WaitPlan, &view).is_none());
        assert!(step_messages(&Step::Screenshot("a".into()), &view).is_none());
    }

    #[test]
    fn hostile_scripts_are_refused() {
        assert!(script(r#"{"steps": []}"#).is_ok());
        assert!(script(r#"{"timeout_s": 1e20, "steps": []}"#).is_err());
        assert!(script(r#"{"timeout_s": -1, "steps": []}"#).is_err());
        assert!(script(r#"{"size": [100000, 100000], "steps": []}"#).is_err());
        let sweep = r#"{"steps": [{"sweep": {"name": "safe", "start": 0, "stop": 3, "steps": 100000000}}]}"#;
        assert!(script(sweep).is_err());
        assert!(script(r#"{"steps": [{"screenshot": "../../x"}]}"#).is_err());
        assert!(script(r#"{"steps": [{"screenshot": "/tmp/x"}]}"#).is_err());
        assert!(script(r#"{"steps": [{"screenshot": "shot"}]}"#).is_ok());
    }
}
