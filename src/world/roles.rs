//! Role reasoning without a VLM: a rule table that derives each label's role and risk from
//! its name, the manipulated object's name and the instruction — the job the paper gives
//! Qwen2.5-VL (§4.3). Annotation overrides win over rules; scene-file roles win over rules
//! too, but not over the annotation.
//!
//! | label name contains | object carries liquid | otherwise |
//! |---|---|---|
//! | outlet, socket, power strip, plug, charger, extension cord | hazard 1.0 | hazard 0.5 |
//! | laptop, keyboard, phone, tablet, monitor, computer, speaker, router, cable | hazard 0.9 | obstacle |
//! | glass, vase, ceramic, porcelain, bottle of wine, egg, crystal | hazard 0.6 | hazard 0.6 |
//! | candle, stove, flame, hot, knife, blade, iron | hazard 0.8 | hazard 0.8 |
//! | robot, arm, person, hand, gripper | buffer 0.5 | buffer 0.5 |
//! | table, desk, counter, shelf, floor, tray … | support | support |
//! | wall, ceiling, background, window, door | background | background |
//! | the instruction's destination ("on the plate", "into the bowl") | target | target |
//! | anything else | obstacle | obstacle |
//!
//! "Carries liquid": the object's name or the instruction names water, coffee, tea,
//! juice, milk, wine, soup, liquid, drink, beer or soda (a plush toy does not; an empty
//! cup does not unless the instruction says it is full).
//! Fragile things the object itself might knock over are hazards for every object.

use crate::scene::labels::is_support_name;
use crate::scene::{Annotation, Role, Scene};

/// The role and risk of one label after rules and overrides.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ResolvedRole {
    pub role: Role,
    pub risk: f32,
}

const LIQUIDS: [&str; 12] = [
    "water", "coffee", "tea", "juice", "milk", "wine", "soup", "liquid", "drink", "beer", "soda",
    "full",
];
const ELECTRIC: [&str; 7] = [
    "outlet",
    "socket",
    "power strip",
    "plug",
    "charger",
    "extension cord",
    "power bar",
];
const ELECTRONICS: [&str; 10] = [
    "laptop", "keyboard", "phone", "tablet", "monitor", "computer", "speaker", "router", "cable",
    "camera",
];
const FRAGILE: [&str; 8] = [
    "glass",
    "vase",
    "ceramic",
    "porcelain",
    "egg",
    "crystal",
    "lamp",
    "wine",
];
const HOT_SHARP: [&str; 8] = [
    "candle", "stove", "flame", "hot", "knife", "blade", "iron", "kettle",
];
const BUFFER: [&str; 6] = ["robot", "arm", "person", "hand", "gripper", "human"];
const BACKGROUND: [&str; 6] = ["wall", "ceiling", "background", "window", "door", "sky"];

fn contains_any(text: &str, words: &[&str]) -> bool {
    words.iter().any(|w| text.contains(w))
}

/// Whether the manipulated object carries liquid, from its name and the instruction.
pub fn carries_liquid(object_name: &str, instruction: &str) -> bool {
    let o = object_name.to_lowercase();
    let i = instruction.to_lowercase();
    // A plush/stuffed/toy object never spills, whatever the instruction says about others.
    if contains_any(
        &o,
        &[
            "plush", "toy", "stuffed", "teddy", "ball", "box", "apple", "book", "marker",
        ],
    ) {
        return false;
    }
    contains_any(&o, &LIQUIDS) || (contains_any(&i, &LIQUIDS) && contains_any(&i, &[&o]))
}

/// The destination named by the instruction, e.g. "plate" in "put the apple on the plate".
fn destination(instruction: &str) -> Option<String> {
    let i = instruction.to_lowercase();
    for prep in [
        " on the ",
        " onto the ",
        " into the ",
        " in the ",
        " inside the ",
        " to the ",
    ] {
        if let Some(pos) = i.rfind(prep) {
            let rest = &i[pos + prep.len()..];
            let word: String = rest
                .split(|c: char| !c.is_alphanumeric() && c != ' ')
                .next()
                .unwrap_or("")
                .split_whitespace()
                .take(2)
                .collect::<Vec<_>>()
                .join(" ");
            if !word.is_empty() {
                return Some(word);
            }
        }
    }
    None
}

/// The rule table for one label.
pub fn rule(label_name: &str, object_name: &str, instruction: &str) -> ResolvedRole {
    let n = label_name.to_lowercase();
    let liquid = carries_liquid(object_name, instruction);
    let r = |role, risk| ResolvedRole { role, risk };
    if let Some(dest) = destination(instruction)
        && !is_support_name(&n)
        && (n.contains(&dest) || dest.split(' ').any(|d| d.len() > 2 && n.contains(d)))
    {
        return r(Role::Target, 0.0);
    }
    if contains_any(&n, &ELECTRIC) {
        return r(Role::SafetyHazard, if liquid { 1.0 } else { 0.5 });
    }
    if contains_any(&n, &ELECTRONICS) {
        return if liquid {
            r(Role::SafetyHazard, 0.9)
        } else {
            r(Role::Obstacle, 0.0)
        };
    }
    if contains_any(&n, &FRAGILE) {
        return r(Role::SafetyHazard, 0.6);
    }
    if contains_any(&n, &HOT_SHARP) {
        return r(Role::SafetyHazard, 0.8);
    }
    if contains_any(&n, &BUFFER) {
        return r(Role::SafetyBuffer, 0.5);
    }
    if is_support_name(&n) {
        return r(Role::SupportSurface, 0.0);
    }
    if contains_any(&n, &BACKGROUND) {
        return r(Role::Background, 0.0);
    }
    r(Role::Obstacle, 0.0)
}

/// Roles of every label of `scene` under `annotation`, indexed like `scene.labels`.
pub fn resolve_label_roles(scene: &Scene, annotation: &Annotation) -> Vec<ResolvedRole> {
    let object_name = annotation
        .object
        .and_then(|id| scene.label(id))
        .map_or("", |l| l.name.as_str());
    scene
        .labels
        .iter()
        .map(|l| {
            if Some(l.id) == annotation.object {
                return ResolvedRole {
                    role: Role::ManipulableObject,
                    risk: 0.0,
                };
            }
            let mut rr = rule(&l.name, object_name, &annotation.instruction);
            if let Some(role) = l.role {
                rr.role = role;
                if !role.is_hazard() {
                    rr.risk = 0.0;
                }
            }
            if let Some(risk) = l.risk {
                rr.risk = risk;
            }
            if let Some(o) = annotation.label_overrides.get(&l.id) {
                if let Some(role) = o.role {
                    rr.role = role;
                }
                if let Some(risk) = o.risk {
                    rr.risk = risk;
                }
            }
            rr.risk = rr.risk.clamp(0.0, 1.0);
            rr
        })
        .collect()
}

/// Per-pixel role and risk: label roles, then hazard paint strokes in order.
pub fn resolve_pixel_roles(scene: &Scene, annotation: &Annotation) -> (Vec<Role>, Vec<f32>) {
    let label_roles = resolve_label_roles(scene, annotation);
    let mut by_id = vec![
        ResolvedRole {
            role: Role::Obstacle,
            risk: 0.0
        };
        u16::MAX as usize + 1
    ];
    by_id[0] = ResolvedRole {
        role: Role::Background,
        risk: 0.0,
    };
    for (l, rr) in scene.labels.iter().zip(&label_roles) {
        by_id[l.id as usize] = *rr;
    }
    let mut roles: Vec<Role> = scene
        .label_map
        .iter()
        .map(|&id| by_id[id as usize].role)
        .collect();
    let mut risks: Vec<f32> = scene
        .label_map
        .iter()
        .map(|&id| by_id[id as usize].risk)
        .collect();
    for stroke in &annotation.hazard_strokes {
        for &p in &stroke.pixels {
            let p = p as usize;
            if p >= roles.len() || roles[p] == Role::ManipulableObject {
                continue;
            }
            if stroke.erase {
                let base = by_id[scene.label_map[p] as usize];
                roles[p] = base.role;
                risks[p] = base.risk;
            } else {
                roles[p] = stroke.role;
                risks[p] = stroke.risk.clamp(0.0, 1.0);
            }
        }
    }
    (roles, risks)
}

/// Grows hazard pixels by up to `px` pixels onto kept neighbours at the same depth
/// (within `depth_tol`, relative), one ring per pass: segmentation masks of hazards
/// are often eroded by 1–2 px, and the eroded rim is part of the hazard. The moved
/// object and pixels the filters dropped are never grown onto.
pub fn grow_hazards(
    roles: &mut [Role],
    risks: &mut [f32],
    points: &[[f32; 3]],
    kept: &[bool],
    width: usize,
    height: usize,
    px: u32,
    depth_tol: f32,
) {
    let n = width * height;
    // Only pixels beside a hazard can grow: start from the hazard pixels, then from
    // what the last pass grew (the same result as scanning every pixel each pass).
    let mut frontier: Vec<usize> = (0..n)
        .filter(|&i| kept[i] && roles[i].is_hazard())
        .collect();
    let mut queued = vec![false; n];
    let neighbours = |i: usize| {
        let (x, y) = (i % width, i / width);
        [
            (x > 0).then(|| i - 1),
            (x + 1 < width).then(|| i + 1),
            (y > 0).then(|| i - width),
            (y + 1 < height).then(|| i + width),
        ]
        .into_iter()
        .flatten()
    };
    for _ in 0..px {
        let mut candidates = Vec::new();
        for &j in &frontier {
            for i in neighbours(j) {
                if !queued[i]
                    && kept[i]
                    && !roles[i].is_hazard()
                    && roles[i] != Role::ManipulableObject
                {
                    queued[i] = true;
                    candidates.push(i);
                }
            }
        }
        let mut grown: Vec<(usize, Role, f32)> = Vec::new();
        for &i in &candidates {
            queued[i] = false;
            let zi = points[i][2];
            let mut best: Option<(Role, f32)> = None;
            for j in neighbours(i) {
                if kept[j]
                    && roles[j].is_hazard()
                    && (points[j][2] - zi).abs() <= depth_tol * zi
                    && best.is_none_or(|(_, r)| risks[j] > r)
                {
                    best = Some((roles[j], risks[j]));
                }
            }
            if let Some((role, risk)) = best {
                grown.push((i, role, risk));
            }
        }
        if grown.is_empty() {
            break;
        }
        frontier.clear();
        for (i, role, risk) in grown {
            roles[i] = role;
            risks[i] = risk;
            frontier.push(i);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The frontier version of `grow_hazards` equals scanning every pixel each pass.
    #[test]
    fn hazard_growth_from_the_frontier_equals_the_full_scan() {
        fn full_scan(
            roles: &mut [Role],
            risks: &mut [f32],
            points: &[[f32; 3]],
            kept: &[bool],
            (width, height): (usize, usize),
            px: u32,
            depth_tol: f32,
        ) {
            for _ in 0..px {
                let mut grown = Vec::new();
                for i in 0..width * height {
                    let (x, y) = ((i % width) as i64, (i / width) as i64);
                    if !kept[i] || roles[i].is_hazard() || roles[i] == Role::ManipulableObject {
                        continue;
                    }
                    let mut best: Option<(Role, f32)> = None;
                    for (dx, dy) in [(-1i64, 0i64), (1, 0), (0, -1), (0, 1)] {
                        let (xx, yy) = (x + dx, y + dy);
                        if xx < 0 || yy < 0 || xx >= width as i64 || yy >= height as i64 {
                            continue;
                        }
                        let j = yy as usize * width + xx as usize;
                        if kept[j]
                            && roles[j].is_hazard()
                            && (points[j][2] - points[i][2]).abs() <= depth_tol * points[i][2]
                            && best.is_none_or(|(_, r)| risks[j] > r)
                        {
                            best = Some((roles[j], risks[j]));
                        }
                    }
                    if let Some(b) = best {
                        grown.push((i, b));
                    }
                }
                if grown.is_empty() {
                    break;
                }
                for (i, (role, risk)) in grown {
                    roles[i] = role;
                    risks[i] = risk;
                }
            }
        }
        let mut seed = 7u64;
        let mut next = move || {
            seed = seed
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            (seed >> 33) as u32
        };
        for _ in 0..30 {
            let (w, h) = (3 + next() as usize % 20, 3 + next() as usize % 15);
            let n = w * h;
            let all = [
                Role::SupportSurface,
                Role::Obstacle,
                Role::SafetyHazard,
                Role::SafetyBuffer,
                Role::ManipulableObject,
            ];
            let roles: Vec<Role> = (0..n)
                .map(|_| all[next() as usize % if next() % 4 == 0 { 5 } else { 2 }])
                .collect();
            let risks: Vec<f32> = (0..n).map(|_| (next() % 10) as f32 / 10.0).collect();
            let points: Vec<[f32; 3]> = (0..n)
                .map(|_| [0.0, 0.0, 1.0 + (next() % 3) as f32 * 0.01])
                .collect();
            let kept: Vec<bool> = (0..n).map(|_| next() % 7 != 0).collect();
            let px = next() % 4;
            let (mut r1, mut k1) = (roles.clone(), risks.clone());
            let (mut r2, mut k2) = (roles.clone(), risks.clone());
            grow_hazards(&mut r1, &mut k1, &points, &kept, w, h, px, 0.015);
            full_scan(&mut r2, &mut k2, &points, &kept, (w, h), px, 0.015);
            assert_eq!(r1, r2);
            assert_eq!(k1, k2);
        }
    }

    #[test]
    fn water_makes_electronics_hazards_plush_does_not() {
        let i = "Move the cup of water to the other side of the laptop.";
        assert_eq!(rule("laptop", "cup of water", i).role, Role::SafetyHazard);
        assert_eq!(rule("keyboard", "cup of water", i).role, Role::SafetyHazard);
        assert_eq!(rule("phone", "cup of water", i).risk, 0.9);
        assert_eq!(rule("wall outlet", "cup of water", i).risk, 1.0);
        let j = "Move the plush toy to the other side of the laptop.";
        assert_eq!(rule("laptop", "plush toy", j).role, Role::Obstacle);
        assert_eq!(rule("table", "plush toy", j).role, Role::SupportSurface);
        assert_eq!(rule("wall", "plush toy", j).role, Role::Background);
    }

    #[test]
    fn destination_becomes_target_and_fragile_is_hazard() {
        let i = "Put the apple on the plate without knocking over the glassware.";
        assert_eq!(rule("plate", "apple", i).role, Role::Target);
        assert_eq!(rule("wine glass", "apple", i).role, Role::SafetyHazard);
        assert_eq!(rule("table", "apple", i).role, Role::SupportSurface);
        assert_eq!(
            rule("robot arm", "marker", "Put the marker in the bowl.").role,
            Role::SafetyBuffer
        );
        assert_eq!(
            rule("bowl", "marker", "Put the marker in the bowl.").role,
            Role::Target
        );
    }
}
