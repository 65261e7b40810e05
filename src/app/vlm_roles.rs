//! "Ask VLM" in the editor: the request runs on Bevy's async task pool (the editor never
//! waits on the network); the answer arrives as an undoable annotation edit whose label
//! overrides are marked `vlm:MODEL`, or as a status message saying why the rules stay.

use bevy::prelude::*;
use bevy::tasks::futures::check_ready;
use bevy::tasks::{AsyncComputeTaskPool, Task};

use super::edit_commands::EditCommand;
use super::state::{Edit, Session};
use crate::world::vlm::{self, VlmConfig};

/// The endpoint settings shown in the labels panel, and the request in flight.
#[derive(Resource)]
pub struct VlmRoles {
    pub url: String,
    pub model: String,
    /// The scene generation and annotation revision the request was made for.
    task: Option<(u64, Task<Result<(vlm::VlmAnswer, String), String>>)>,
}

impl Default for VlmRoles {
    fn default() -> Self {
        let env = |k: &str| std::env::var(k).ok().filter(|v| !v.is_empty());
        Self {
            url: env("OPTIWORLD_VLM_URL").unwrap_or_else(|| "http://localhost:8000/v1".into()),
            model: env("OPTIWORLD_VLM_MODEL").unwrap_or_else(|| vlm::DEFAULT_MODEL.into()),
            task: None,
        }
    }
}

impl VlmRoles {
    /// Whether a request is in flight.
    pub fn busy(&self) -> bool {
        self.task.is_some()
    }

    /// Starts a request for the open scene and annotation.
    pub fn ask(&mut self, session: &Session, edit: &Edit) {
        let Some(scene) = session.scene.clone() else {
            return;
        };
        let annotation = edit.annotation.clone();
        let cfg = VlmConfig {
            url: self.url.clone(),
            model: self.model.clone(),
            timeout: std::time::Duration::from_secs(120),
        };
        let task = AsyncComputeTaskPool::get().spawn(async move {
            vlm::ask(&scene, &annotation, &cfg)
                .map(|a| (a, vlm::source_mark(&cfg.model)))
                .map_err(|e| e.to_string())
        });
        self.task = Some((session.scene_generation, task));
    }
}

/// Delivers a finished request as an edit (or a message).
pub fn finish_vlm_request(
    mut roles: ResMut<VlmRoles>,
    session: Res<Session>,
    mut edit: ResMut<Edit>,
    mut out: MessageWriter<EditCommand>,
) {
    let Some((generation, task)) = &mut roles.task else {
        return;
    };
    let Some(result) = check_ready(task) else {
        return;
    };
    let generation = *generation;
    roles.task = None;
    if generation != session.scene_generation {
        return; // another scene was opened meanwhile
    }
    match result {
        Ok((answer, source)) => {
            let mut next = edit.annotation.clone();
            vlm::apply(&mut next, &answer, &source);
            let dropped = if answer.dropped.is_empty() {
                String::new()
            } else {
                format!("; left to the rules: {}", answer.dropped.join(", "))
            };
            out.write(EditCommand::ReplaceAnnotation(
                Box::new(next),
                format!(
                    "{source}: roles for {} labels{dropped}",
                    answer.labels.len()
                ),
            ));
        }
        Err(e) => edit.message = format!("VLM roles unavailable, the rules stay: {e}"),
    }
}
