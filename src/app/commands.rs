//! Editor commands: everything a panel, a shortcut, a click or a headless script wants
//! done is a message, one queue per kind, each applied by its own system beside it:
//! annotation edits ([`super::edit_commands`], undoable), the scene and its file
//! ([`super::session`]), how things are shown ([`super::view_commands`]), background
//! tasks ([`super::task_commands`]), the Segment tool ([`super::segmenting`]), the camera
//! and the exports. The UI and scripts share one code path through [`CommandWriters`].

use bevy::prelude::*;

use super::camera::CameraCommand;
use super::edit_commands::EditCommand;
use super::exports::ExportRequest;
use super::segmenting::SegmentCommand;
use super::session::SessionCommand;
use super::task_commands::TaskCommand;
use super::view_commands::ViewCommand;

/// One message to any of the editor's command queues.
#[derive(Clone, Debug)]
pub enum Emit {
    Edit(EditCommand),
    Session(SessionCommand),
    View(ViewCommand),
    Task(TaskCommand),
    Camera(CameraCommand),
    Export(ExportRequest),
}

/// The writers of every command queue: what panels and scripts send through.
#[derive(bevy::ecs::system::SystemParam)]
pub struct CommandWriters<'w> {
    pub edit: MessageWriter<'w, EditCommand>,
    pub session: MessageWriter<'w, SessionCommand>,
    pub view: MessageWriter<'w, ViewCommand>,
    pub task: MessageWriter<'w, TaskCommand>,
    pub camera: MessageWriter<'w, CameraCommand>,
    pub export: MessageWriter<'w, ExportRequest>,
    pub segment: MessageWriter<'w, SegmentCommand>,
}

impl CommandWriters<'_> {
    /// Sends `e` to its queue.
    pub fn send(&mut self, e: Emit) {
        match e {
            Emit::Edit(c) => {
                self.edit.write(c);
            }
            Emit::Session(c) => {
                self.session.write(c);
            }
            Emit::View(c) => {
                self.view.write(c);
            }
            Emit::Task(c) => {
                self.task.write(c);
            }
            Emit::Camera(c) => {
                self.camera.write(c);
            }
            Emit::Export(c) => {
                self.export.write(c);
            }
        }
    }
}
