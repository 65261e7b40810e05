//! The Segment tool's settings and accept ([`SegmentCommand`]), and growing its region
//! from seeds and cuts.

use std::sync::Arc;

use bevy::prelude::*;

use super::edit_commands::{EditCommand, LabelCommand};
use super::state::{SegmentCache, SegmentTool, Session, Tool, ViewSettings};
use crate::editing::segment::{self, GrowOptions};
use crate::scene::Scene;

/// Settings of the Segment tool and the label brush (not edits: nothing is undone).
#[derive(Message, Clone, Debug)]
pub enum SegmentCommand {
    /// The name the segment will be accepted under.
    Name(String),
    /// How the segment grows (it regrows at once), and whether accepting it also makes
    /// it the object to move.
    Options {
        options: GrowOptions,
        as_object: bool,
    },
    /// Accept the segment as a label under its name, or the proposed one when none was
    /// typed (then clear it). Accepted as the object, the Goal tool comes next.
    Accept,
    /// Drop the segment.
    Clear,
    /// The label the label brush paints into, and whether it erases.
    Brush { label: Option<u16>, erase: bool },
}

/// Applies [`SegmentCommand`]s.
pub fn apply_segment_commands(
    mut commands: MessageReader<SegmentCommand>,
    session: Res<Session>,
    mut segment: ResMut<SegmentTool>,
    mut segments: ResMut<SegmentCache>,
    mut view: ResMut<ViewSettings>,
    mut edits: MessageWriter<EditCommand>,
) {
    for cmd in commands.read() {
        match cmd.clone() {
            SegmentCommand::Name(n) => segment.name = n,
            SegmentCommand::Options { options, as_object } => {
                segment.as_object = as_object;
                if options != segment.options {
                    segment.options = options;
                    if let Some(scene) = &session.scene {
                        regrow(scene, &session, &mut segment, &mut segments);
                    }
                }
            }
            SegmentCommand::Accept => {
                let Some(scene) = &session.scene else {
                    continue;
                };
                if segment.pixels.is_empty() {
                    continue;
                }
                let name = match segment.name.trim() {
                    "" => proposed_name(scene),
                    typed => typed.to_string(),
                };
                edits.write(EditCommand::Label(LabelCommand::Add {
                    name,
                    pixels: segment.pixels.clone(),
                    object: segment.as_object,
                }));
                // The object is set: what is left to say is where it goes.
                if segment.as_object && matches!(view.tool, Tool::SelectObject | Tool::Segment) {
                    view.tool = Tool::Goal;
                }
                *segment = SegmentTool {
                    options: segment.options,
                    brush_label: segment.brush_label,
                    brush_erase: segment.brush_erase,
                    revision: segment.revision + 1,
                    ..Default::default()
                };
            }
            SegmentCommand::Clear => {
                segment.seeds.clear();
                segment.cuts.clear();
                segment.pixels = Arc::new(Vec::new());
                segment.revision += 1;
            }
            SegmentCommand::Brush { label, erase } => {
                segment.brush_label = label;
                segment.brush_erase = erase;
            }
        }
    }
}

/// Builds a raw frame's segmentation index in the background as it opens (no object
/// set: a segment click comes next), so that click does not wait for it.
pub fn prepare_segment_index(
    session: Res<Session>,
    edit: Res<super::state::Edit>,
    mut segments: ResMut<SegmentCache>,
) {
    if session.scene.is_some() && edit.annotation.object.is_none() {
        segments.prepare(&session);
    }
    segments.poll();
}

/// The name a segment is accepted under when none was typed: "object N", the first N no
/// label of `scene` is named (rename it later in the labels list).
pub fn proposed_name(scene: &Scene) -> String {
    (1..)
        .map(|n| format!("object {n}"))
        .find(|name| {
            !scene
                .labels
                .iter()
                .any(|l| l.name.eq_ignore_ascii_case(name))
        })
        .unwrap_or_else(|| "object".into())
}

/// Grows the Segment tool's region anew from its seeds, minus its cuts.
pub fn regrow(
    scene: &crate::scene::Scene,
    session: &Session,
    segment: &mut SegmentTool,
    segments: &mut SegmentCache,
) {
    let Some(index) = segments.get(session) else {
        return;
    };
    let t = std::time::Instant::now();
    let mut pixels = segment::grow(scene, &index, &segment.seeds, &segment.options);
    for &cut in &segment.cuts {
        pixels = segment::subtract(scene, &index, &pixels, cut, &segment.options);
    }
    segment.last_ms = t.elapsed().as_secs_f64() * 1e3;
    segment.pixels = Arc::new(pixels);
    segment.revision += 1;
}
