//! The questions only a window asks ([`WindowDialogsPlugin`]).

use bevy::prelude::*;
use bevy::window::WindowCloseRequested;
use bevy_egui::EguiPrimaryContextPass;

use super::exports::{ExportRequest, PathPrompt};
use super::session::{ConflictChoice, SessionCommand};
use super::state::{Edit, Prompt, UiLayout};

/// The questions only a window asks: quitting with unsaved edits, an autosave found on
/// open, a file changed on disk under a save (headless scripts fail instead), and a path
/// no native file dialog gave.
pub struct WindowDialogsPlugin;

impl Plugin for WindowDialogsPlugin {
    fn build(&self, app: &mut App) {
        app.add_systems(EguiPrimaryContextPass, file_dialogs);
    }
}

/// The questions the editor asks in its window: quitting with unsaved edits, an
/// autosave found on open, a file changed on disk under a save. Each answer is an
/// [`SessionCommand`]; nothing here writes files or exits by itself.
fn file_dialogs(
    mut contexts: bevy_egui::EguiContexts,
    mut close: MessageReader<WindowCloseRequested>,
    mut layout: ResMut<UiLayout>,
    edit: Res<Edit>,
    mut out: MessageWriter<SessionCommand>,
    mut exit: MessageWriter<AppExit>,
    mut prompt: ResMut<PathPrompt>,
    mut export: MessageWriter<ExportRequest>,
) -> Result {
    for _ in close.read() {
        if edit.dirty {
            layout.confirm_quit = true;
        } else {
            exit.write(AppExit::Success);
        }
    }
    let ctx = contexts.ctx_mut()?;
    use bevy_egui::egui;
    if file_prompt(ctx, &edit, &mut out) {
        return Ok(());
    }
    if let Some(ask) = &mut prompt.ask {
        let (mut done, mut cancel) = (false, false);
        modal(ask.title()).show(ctx, |ui| {
            let field = ui.add(
                egui::TextEdit::singleline(&mut ask.text)
                    .desired_width(420.0)
                    .hint_text("a path"),
            );
            let entered = field.lost_focus() && ui.input(|i| i.key_pressed(egui::Key::Enter));
            ui.horizontal(|ui| {
                done = ui.button("OK").clicked() || entered;
                cancel = ui.button("Cancel").clicked();
            });
        });
        if done && let Some(request) = ask.request() {
            export.write(request);
            prompt.ask = None;
        } else if cancel {
            prompt.ask = None;
        }
        return Ok(());
    }
    if !layout.confirm_quit {
        return Ok(());
    }
    modal("Unsaved changes").show(ctx, |ui| {
        ui.label("The annotation has unsaved edits.");
        ui.horizontal(|ui| {
            // The exit is written by the command once the file is saved (a failed or
            // refused save does not quit).
            if ui.button("Save and quit").clicked() {
                out.write(SessionCommand::SaveAndQuit);
                layout.confirm_quit = false;
            }
            if ui.button("Quit without saving").clicked() {
                out.write(SessionCommand::QuitWithoutSaving);
            }
            if ui.button("Cancel").clicked() {
                layout.confirm_quit = false;
            }
        });
    });
    Ok(())
}

/// The file prompts (unsaved edits found, file changed on disk) while one is open; true
/// when one is shown.
fn file_prompt(
    ctx: &bevy_egui::egui::Context,
    edit: &Edit,
    out: &mut MessageWriter<SessionCommand>,
) -> bool {
    match &edit.prompt {
        Some(Prompt::Recover(r)) => {
            modal("Unsaved edits found").show(ctx, |ui| {
                ui.label(format!(
                    "{} holds edits that were not saved{}, newer than {}.",
                    r.autosave.display(),
                    r.modified.map(age_text).unwrap_or_default(),
                    edit.file
                        .as_ref()
                        .map_or(String::new(), |f| f.path.display().to_string())
                ));
                ui.horizontal(|ui| {
                    use crate::editing::annotation_file::RecoveryChoice as C;
                    for (label, hint, choice) in [
                        ("Recover", "continue with the autosave's edits", C::Recover),
                        ("Discard", "delete the autosave, keep the file", C::Discard),
                        (
                            "Keep both",
                            "keep the file; write the edits to a copy beside it",
                            C::KeepBoth,
                        ),
                    ] {
                        if ui.button(label).on_hover_text(hint).clicked() {
                            out.write(SessionCommand::ResolveRecovery(choice));
                        }
                    }
                });
            });
            true
        }
        Some(Prompt::Conflict { .. }) => {
            modal("File changed on disk").show(ctx, |ui| {
                ui.label(format!(
                    "{} was changed since it was opened (another editor or a script). \
                     Saving now would replace those changes.",
                    edit.file
                        .as_ref()
                        .map_or(String::new(), |f| f.path.display().to_string())
                ));
                ui.horizontal(|ui| {
                    use ConflictChoice as C;
                    for (label, choice) in [
                        ("Overwrite", C::Overwrite),
                        ("Save mine as a copy", C::SaveCopy),
                        ("Cancel", C::Cancel),
                    ] {
                        if ui.button(label).clicked() {
                            out.write(SessionCommand::ResolveConflict(choice));
                        }
                    }
                });
            });
            true
        }
        None => false,
    }
}

/// A centred modal window.
fn modal(title: &str) -> bevy_egui::egui::Window<'static> {
    use bevy_egui::egui;
    egui::Window::new(title.to_string())
        .collapsible(false)
        .resizable(false)
        .anchor(egui::Align2::CENTER_CENTER, egui::Vec2::ZERO)
}

/// ", N minutes ago" for a file time.
fn age_text(t: std::time::SystemTime) -> String {
    match std::time::SystemTime::now().duration_since(t) {
        Ok(d) if d.as_secs() < 120 => format!(", {} s ago", d.as_secs()),
        Ok(d) if d.as_secs() < 7200 => format!(", {} min ago", d.as_secs() / 60),
        Ok(d) => format!(", {} h ago", d.as_secs() / 3600),
        Err(_) => String::new(),
    }
}
