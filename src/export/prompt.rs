//! The text prompt DaS is given. DaS (CogVideoX) was trained on descriptive captions of
//! what the video shows ("a hand carries a white cup of water around an open laptop on a
//! wooden table"), not on commands, so the default prompt is a caption built from the
//! scene and the plan: the moved object, where it starts, what it goes around, where it
//! ends. The annotation's instruction stays available as the prompt on request.

use serde::{Deserialize, Serialize};

use crate::math::{Vec3, vec3};
use crate::plan::Plan;
use crate::scene::{Role, Scene};
use crate::world::roles::{carries_liquid, resolve_label_roles};

/// Where a DaS prompt comes from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PromptFrom {
    /// A caption of the planned motion ([`caption`]): how DaS was trained.
    #[default]
    Caption,
    /// The annotation's instruction as written (the caption where it is empty).
    Instruction,
}

impl PromptFrom {
    /// Parses `caption` / `instruction`.
    pub fn parse(s: &str) -> Option<PromptFrom> {
        match s {
            "caption" => Some(PromptFrom::Caption),
            "instruction" => Some(PromptFrom::Instruction),
            _ => None,
        }
    }
}

/// The prompt for `plan` on `scene`, on one line and never empty (DaS drops empty lines
/// of a dataset's `prompt.txt` and then fails its count check).
pub fn das_prompt(scene: &Scene, plan: &Plan, from: PromptFrom) -> String {
    let instruction = one_line(&scene.annotation.instruction);
    match from {
        PromptFrom::Instruction if !instruction.is_empty() => instruction,
        _ => caption(scene, plan),
    }
}

/// A prompt as one line: control characters (a `\r` would shift every later line of a
/// dataset's `prompt.txt`) become spaces, runs of white space one space.
pub fn one_line(text: &str) -> String {
    text.chars()
        .map(|c| if c.is_control() { ' ' } else { c })
        .collect::<String>()
        .split_whitespace()
        .collect::<Vec<_>>()
        .join(" ")
}

/// A label's name as caption words: `cup_of_water` → `cup of water`.
fn words(name: &str) -> String {
    one_line(&name.replace(['_', '-'], " ")).to_lowercase()
}

/// `the a`, `the a and the b`, `the a, the b and the c`.
fn list(names: &[String]) -> String {
    let the: Vec<String> = names.iter().map(|n| format!("the {n}")).collect();
    match the.as_slice() {
        [] => String::new(),
        [one] => one.clone(),
        [init @ .., last] => format!("{} and {last}", init.join(", ")),
    }
}

/// A caption of the planned motion, e.g. "A hand carefully carries the cup of water from
/// the table around the laptop to the plate. The keyboard and the phone stay in place."
/// Built from the labels' roles (the same rules the planner uses), the support under the
/// object at the start and under the goal, and the hazards of risk ≥ 0.5.
pub fn caption(scene: &Scene, plan: &Plan) -> String {
    let roles = resolve_label_roles(scene, &scene.annotation);
    let name_of = |id: u16| scene.label(id).map(|l| words(&l.name));
    let object = name_of(plan.object)
        .filter(|n| !n.is_empty())
        .unwrap_or_else(|| "object".to_string());
    let role_of = |id: u16| {
        scene
            .labels
            .iter()
            .position(|l| l.id == id)
            .map(|k| roles[k].role)
    };
    let resting_ids: Vec<u16> = scene
        .labels
        .iter()
        .zip(&roles)
        .filter(|(_, r)| matches!(r.role, Role::SupportSurface | Role::Target))
        .map(|(l, _)| l.id)
        .collect();
    let resting = |id: u16| resting_ids.contains(&id);
    let up = vec3(plan.up);
    // The lowest object point along up: what it rests on at the start.
    let bottom = scene
        .valid_indices()
        .filter(|&i| scene.label_map[i] == plan.object)
        .map(|i| vec3(scene.points[i]))
        .min_by(|a, b| a.dot(&up).total_cmp(&b.dot(&up)));
    let from = bottom.and_then(|p| nearest_label(scene, p, &resting));
    let to = nearest_label(scene, vec3(plan.goal_surface), &resting);

    let mut hazards: Vec<(f32, u16)> = scene
        .labels
        .iter()
        .zip(&roles)
        .filter(|(l, r)| l.id != plan.object && r.role.is_hazard() && r.risk >= 0.5)
        .map(|(l, r)| (r.risk, l.id))
        .collect();
    hazards.sort_by(|a, b| b.0.total_cmp(&a.0));
    let hazard_names: Vec<String> = hazards
        .iter()
        .filter_map(|&(_, id)| name_of(id))
        .filter(|n| !n.is_empty())
        .take(3)
        .collect();

    let liquid = carries_liquid(
        scene.label(plan.object).map_or("", |l| l.name.as_str()),
        &scene.annotation.instruction,
    );
    let mut text = format!(
        "A hand {} the {object}",
        if liquid {
            "carefully carries"
        } else {
            "carries"
        }
    );
    let from_name = from.and_then(name_of);
    let to_name = to.and_then(name_of);
    if let Some(f) = &from_name
        && to_name.as_ref() != Some(f)
    {
        text.push_str(&format!(" from the {f}"));
    }
    if !hazard_names.is_empty() {
        text.push_str(&format!(" around {}", list(&hazard_names)));
    }
    match (&to_name, to.and_then(role_of)) {
        (Some(t), Some(Role::Target)) => text.push_str(&format!(" to the {t}")),
        (Some(t), _) if from_name.as_ref() == Some(t) => {
            text.push_str(&format!(" to another place on the {t}"))
        }
        (Some(t), _) => text.push_str(&format!(" onto the {t}")),
        (None, _) => text.push_str(" to its new place"),
    }
    if let Some(turn) = turn_words(plan) {
        text.push_str(&format!(", {turn}"));
    }
    text.push('.');
    // A few other things in view, so the caption describes the scene DaS sees.
    let mentioned = |id: u16| {
        id == plan.object || Some(id) == from || Some(id) == to || hazards.iter().any(|h| h.1 == id)
    };
    let others: Vec<String> = scene
        .labels
        .iter()
        .zip(&roles)
        .filter(|(l, r)| !mentioned(l.id) && matches!(r.role, Role::Obstacle | Role::SafetyBuffer))
        .filter_map(|(l, _)| name_of(l.id))
        .filter(|n| !n.is_empty() && n != "unknown")
        .take(3)
        .collect();
    if !others.is_empty() {
        let mut l = list(&others);
        if let Some(first) = l.get_mut(0..1) {
            first.make_ascii_uppercase();
        }
        let verb = if others.len() == 1 { "stays" } else { "stay" };
        text.push_str(&format!(" {l} {verb} in place."));
    }
    text
}

/// How the plan turns the object, in words ("turning it a quarter turn", "tilting it"),
/// when it turns by more than 15°.
fn turn_words(plan: &Plan) -> Option<String> {
    let turn = plan.turn?;
    let r = crate::plan::plan_file::from_rows(&turn.goal_rotation);
    let angle = crate::plan::so3::log(&r).norm().to_degrees();
    if angle < 15.0 {
        return None;
    }
    let up = vec3(plan.up);
    let tilt = crate::plan::so3::tilt(&r, &up).to_degrees();
    if tilt > 20.0 {
        return Some("tilting it".into());
    }
    Some(match angle {
        a if a >= 150.0 => "turning it around".into(),
        a if (70.0..=110.0).contains(&a) => "turning it a quarter turn".into(),
        _ => "turning it".into(),
    })
}

/// The label, among those `keep` accepts, of the valid point nearest to `p`.
fn nearest_label(scene: &Scene, p: Vec3, keep: &impl Fn(u16) -> bool) -> Option<u16> {
    scene
        .valid_indices()
        .filter(|&i| scene.label_map[i] != 0 && keep(scene.label_map[i]))
        .map(|i| {
            (
                (vec3(scene.points[i]) - p).norm_squared(),
                scene.label_map[i],
            )
        })
        .min_by(|a, b| a.0.total_cmp(&b.0))
        .map(|(_, id)| id)
}
