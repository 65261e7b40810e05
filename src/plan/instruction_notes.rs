//! Notes for what the instruction names that no label is.

use crate::world::task::{Task, Unmatched};

/// Notes for the things the instruction names that no label is: nothing keeps the path
/// away from an unlabelled hazard, and an unlabelled destination is only a goal point.
pub(super) fn unseen_phrases(task: &Task) -> Vec<String> {
    task.unmatched
        .iter()
        .map(|Unmatched { kind, phrase, kin }| {
            let kin = if kin.is_empty() {
                String::new()
            } else {
                format!(
                    " (labels of that kind keep their own roles: {})",
                    kin.join(", ")
                )
            };
            match *kind {
                "avoid" => format!(
                    "the instruction says to avoid \"{phrase}\" but no label is called that, so \
                     nothing keeps the path away from it{kin}: label it (Segment tool S, or \
                     `optiworld label SCENE --segment U,V --name \"{phrase}\"`)"
                ),
                _ => format!(
                    "the instruction's destination \"{phrase}\" is not a label: the goal is the \
                     point given, not that thing{kin} (label it to plan onto it)"
                ),
            }
        })
        .collect()
}
