//! What the instruction asks of a plan, read once per world: where to go and what to
//! avoid, whether the moved object carries liquid, whether tilting is asked for, and what
//! it names that no label is. The roles, the spill column, the turn and the plan's notes
//! all read this one reading.

use super::instruction::{Intent, asks_to_tilt, carries_liquid};
use crate::scene::{Annotation, Scene, vocabulary};

/// The instruction of an annotation as the world and the planner read it.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Task {
    /// The destination and the things to avoid.
    pub intent: Intent,
    /// Whether the moved object carries liquid (by its name or the instruction).
    pub carries_liquid: bool,
    /// Whether the instruction asks to tilt the object ("pour", "tip it", not "don't tilt").
    pub asks_to_tilt: bool,
    /// What it names to avoid or as the destination that no label of the scene is: what
    /// the planner cannot see.
    pub unmatched: Vec<Unmatched>,
}

/// A phrase of the instruction that names no label.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Unmatched {
    /// `"avoid"` or `"destination"`.
    pub kind: &'static str,
    /// The phrase, in lemmas.
    pub phrase: String,
    /// The labels of the same kind (a "wine glass" for "glassware"): their own roles
    /// still apply.
    pub kin: Vec<String>,
}

impl Task {
    /// The instruction of `annotation`, with the scene's labels and moved object.
    pub fn read(scene: &Scene, annotation: &Annotation) -> Task {
        let instruction = &annotation.instruction;
        let intent = Intent::parse(instruction);
        let object_name = annotation
            .object
            .and_then(|id| scene.label(id))
            .map_or("", |l| l.name.as_str());
        let unmatched = (intent.unmatched(scene.labels.iter().map(|l| l.name.as_str())))
            .into_iter()
            .map(|(kind, phrase)| Unmatched {
                kin: kin(scene, &phrase),
                kind,
                phrase,
            })
            .collect();
        Task {
            carries_liquid: carries_liquid(object_name, instruction),
            asks_to_tilt: asks_to_tilt(instruction),
            unmatched,
            intent,
        }
    }
}

/// The names of `scene`'s labels of the same kind as `phrase` (by the vocabulary's group).
fn kin(scene: &Scene, phrase: &str) -> Vec<String> {
    let Some(group) = vocabulary::classify(phrase).map(|m| m.group) else {
        return Vec::new();
    };
    (scene.labels.iter())
        .filter(|l| vocabulary::classify(&l.name).is_some_and(|m| m.group == group))
        .map(|l| l.name.clone())
        .collect()
}
