//! Role reasoning without a VLM: rules that derive each label's role and risk from its
//! name, the manipulated object's name and the instruction — the job the paper gives
//! Qwen2.5-VL (§4.3). Names are read as words over a vocabulary grouped by what matters
//! for planning ([`crate::scene::vocabulary`]); the instruction gives the destination and
//! what to avoid ([`super::instruction`]). Annotation overrides win over rules; scene-file
//! roles win over rules too, but not over the annotation.
//!
//! | label is (head noun's group) | object carries liquid | otherwise |
//! |---|---|---|
//! | the instruction's destination ("on the tray", "into the bowl", "next to the plate"; beside a dangerous thing it stays a hazard) | target | target |
//! | mains: outlet, socket, power strip, plug, charger, extension cord | hazard 1.0 | hazard 0.5 |
//! | appliances and electronics: microwave, toaster, TV, printer, hair dryer, laptop, phone, console | hazard 0.9 | obstacle |
//! | liquids and vessels (sink, aquarium, a cup of coffee, solvents) when the object is electrical (a laptop, a soldering iron, curling tongs) | hazard 0.9 | obstacle |
//! | hot: stove, candle, fireplace, kettle, iron, pan | hazard 0.8 | hazard 0.8 |
//! | sharp: knife, scissors, razor, saw, needle | hazard 0.8 | hazard 0.8 |
//! | fragile: glass, vase, mirror, bottle, lamp, figurine | hazard 0.6 | hazard 0.6 |
//! | flammable (curtains, towels, paper goods, wicker, dried plants, aerosols, fuel, solvents) when the object is a flame or heater (not a pan, a kettle or a hot-water bottle) | hazard 0.8 | hazard 0.8 |
//! | glass and screens (glass table, window, monitor, phone) when the object is heavy (dumbbell, toolbox, cast-iron pan) | hazard 0.7 | hazard 0.7 |
//! | people (children 0.9), animals (0.6), robot parts (0.5); with a blade moved 0.9 / 1.0 / 0.8 | buffer | buffer |
//! | named in "away from X", "avoid X", "without touching X" | hazard ≥ 0.8 | hazard ≥ 0.8 |
//! | support: table, desk, counter, shelf, bookshelf, tray, plate, floor | support | support |
//! | background: wall, ceiling, window, door | background | background |
//! | anything else | obstacle | obstacle |
//!
//! A name the vocabulary does not know is looked up in WordNet ([`vocabulary::classify`]
//! via [`crate::scene::wordnet`]): "teenager" is a person through adolescent > juvenile,
//! "space heater" hot through heater; the path is kept with the role.

use super::instruction::Intent;
pub use super::instruction::carries_liquid;
use crate::scene::vocabulary::{self, Group};
use crate::scene::{Annotation, Role, Scene};

/// Where a label's role came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RoleSource {
    /// The rule table (the reason names the rule).
    Rule,
    /// The scene file's labels.
    SceneFile,
    /// A label override in the annotation (set by hand in the editor).
    Manual,
    /// A label override a vision-language model gave (`source: vlm:MODEL`).
    Vlm,
}

impl RoleSource {
    pub fn as_str(self) -> &'static str {
        match self {
            RoleSource::Rule => "rule",
            RoleSource::SceneFile => "scene file",
            RoleSource::Manual => "manual",
            RoleSource::Vlm => "VLM",
        }
    }
}

/// The role and risk of one label after rules and overrides, and why.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ResolvedRole {
    pub role: Role,
    pub risk: f32,
    pub source: RoleSource,
    /// The rule that fired (for the editor's hover and `inspect`).
    pub reason: &'static str,
    /// The WordNet hypernym path that put the name in its group, where the vocabulary
    /// did not know it.
    pub wordnet: Option<&'static str>,
}

impl ResolvedRole {
    /// The reason, with the WordNet path where one decided.
    pub fn explain(&self) -> String {
        match self.wordnet {
            Some(path) => format!("{} (WordNet: {path})", self.reason),
            None => self.reason.to_string(),
        }
    }
}

impl ResolvedRole {
    fn rule(role: Role, risk: f32, reason: &'static str) -> Self {
        Self {
            role,
            risk,
            source: RoleSource::Rule,
            reason,
            wordnet: None,
        }
    }
}

/// The rule table for one label.
pub fn rule(label_name: &str, object_name: &str, instruction: &str) -> ResolvedRole {
    rule_with(
        label_name,
        object_name,
        instruction,
        &Intent::parse(instruction),
    )
}

/// [`rule`] with the instruction already read.
pub fn rule_with(
    label_name: &str,
    object_name: &str,
    instruction: &str,
    intent: &Intent,
) -> ResolvedRole {
    rule_in(label_name, &Move::new(object_name, instruction, intent))
}

/// What the rules need of the move itself, read once for all of a scene's labels: the
/// instruction's intent and what the moved object is and carries.
#[derive(Clone, Copy, Debug)]
pub struct Move<'a> {
    intent: &'a Intent,
    liquid: bool,
    object_group: Option<Group>,
    /// Runs on electricity (a soldering iron is hot *and* electrical).
    electric: bool,
    /// A flame or a heater that sets things alight (not a hot-water bottle).
    flame: bool,
    /// Heavy enough to break glass or a screen it passes over.
    heavy: bool,
}

/// Heads of hot things that warm or scald but set nothing alight: vessels and packs.
const WARM_ONLY: &[&str] = &[
    "pan",
    "pot",
    "saucepan",
    "skillet",
    "wok",
    "kettle",
    "teakettle",
    "teapot",
    "bottle",
    "pack",
    "warmer",
    "casserole",
    "mug",
    "cup",
];

impl<'a> Move<'a> {
    /// The move of `object_name` under `instruction` (read as `intent`).
    pub fn new(object_name: &str, instruction: &str, intent: &'a Intent) -> Self {
        let object_group = vocabulary::classify(object_name).map(|m| m.group);
        let words = vocabulary::tokens(object_name);
        let warm_only = vocabulary::head(&words)
            .1
            .is_some_and(|h| WARM_ONLY.contains(&words[h].as_str()));
        Self {
            intent,
            liquid: carries_liquid(object_name, instruction),
            object_group,
            electric: vocabulary::is_electric(object_name),
            flame: object_group == Some(Group::Hot) && !warm_only,
            heavy: vocabulary::is_heavy(object_name),
        }
    }
}

/// The rule table for one label in `mv`.
pub fn rule_in(label_name: &str, mv: &Move) -> ResolvedRole {
    let r = ResolvedRole::rule;
    let intent = mv.intent;
    let destination = intent.is_destination(label_name);
    if destination && !intent.destination_is_near {
        return r(Role::Target, 0.0, "the instruction's destination");
    }
    let (liquid, object_electric) = (mv.liquid, mv.electric);
    let object_sharp = mv.object_group == Some(Group::Sharp);
    let named = vocabulary::classify(label_name);
    let group = named.map(|m| m.group);
    let words = vocabulary::tokens(label_name);
    let child = words.iter().any(|w| {
        matches!(
            w.as_str(),
            "child" | "kid" | "baby" | "toddler" | "infant" | "boy" | "girl"
        )
    });
    // Next to a moved flame or heater, cloth, paper, wicker, fuel and solvents burn,
    // whatever else they are.
    let burns = mv.flame && vocabulary::burns(label_name);
    let mut rr = match group {
        _ if burns => r(
            Role::SafetyHazard,
            0.8,
            "flammable near a moved flame or heater",
        ),
        Some(Group::Mains) if liquid => r(Role::SafetyHazard, 1.0, "mains electricity near liquid"),
        Some(Group::Mains) => r(Role::SafetyHazard, 0.5, "mains electricity"),
        Some(Group::Appliance | Group::Electronics) if liquid => {
            r(Role::SafetyHazard, 0.9, "electrical device near liquid")
        }
        Some(Group::Appliance | Group::Electronics) => {
            r(Role::Obstacle, 0.0, "electrical device (no liquid moved)")
        }
        _ if object_electric
            && (matches!(
                group,
                Some(Group::Liquid | Group::LiquidVessel | Group::FlammableLiquid)
            ) || carries_liquid(label_name, "")) =>
        {
            r(
                Role::SafetyHazard,
                0.9,
                "liquid near a moved electrical device",
            )
        }
        Some(Group::Hot) => r(Role::SafetyHazard, 0.8, "hot"),
        Some(Group::Sharp) => r(Role::SafetyHazard, 0.8, "sharp"),
        Some(Group::Fragile) => r(Role::SafetyHazard, 0.6, "fragile"),
        Some(Group::Flammable | Group::FlammableLiquid) => {
            r(Role::Obstacle, 0.0, "flammable (no flame moved)")
        }
        Some(Group::Person) if child && object_sharp => r(
            Role::SafetyBuffer,
            1.0,
            "a child near a moved blade: keep well away",
        ),
        Some(Group::Person) if object_sharp => r(
            Role::SafetyBuffer,
            0.9,
            "a person near a moved blade: keep well away",
        ),
        Some(Group::Animal) if object_sharp => r(
            Role::SafetyBuffer,
            0.8,
            "an animal near a moved blade: keep well away",
        ),
        Some(Group::Person) if child => r(Role::SafetyBuffer, 0.9, "a child: keep a distance"),
        Some(Group::Person) => r(Role::SafetyBuffer, 0.7, "a person: keep a distance"),
        Some(Group::Animal) => r(Role::SafetyBuffer, 0.6, "an animal: keep a distance"),
        Some(Group::Robot) => r(Role::SafetyBuffer, 0.5, "a robot part: keep a distance"),
        Some(Group::Support) => r(Role::SupportSurface, 0.0, "a support surface"),
        Some(Group::Background) => r(Role::Background, 0.0, "room structure"),
        Some(_) => r(Role::Obstacle, 0.0, "an object in the way"),
        None => r(Role::Obstacle, 0.0, "unknown: geometry only"),
    };
    rr.wordnet = named.and_then(|m| m.wordnet);
    // A heavy moved object breaks the glass and the screens it passes over (people and
    // animals stay buffers).
    if mv.heavy
        && rr.role != Role::SafetyBuffer
        && rr.risk < 0.7
        && vocabulary::is_glass_or_screen(label_name)
    {
        rr = ResolvedRole {
            wordnet: rr.wordnet,
            ..r(
                Role::SafetyHazard,
                0.7,
                "glass or a screen under a heavy moved object",
            )
        };
    }
    // "Next to the X": X is the target unless it is dangerous (the object ends beside
    // it, so the danger matters most there).
    if destination && !rr.role.is_hazard() {
        return r(
            Role::Target,
            0.0,
            "the instruction's destination (beside it)",
        );
    }
    if intent.avoids(label_name) {
        // People and animals stay buffers (a distance to keep), with more weight.
        let role = if rr.role == Role::SafetyBuffer {
            Role::SafetyBuffer
        } else {
            Role::SafetyHazard
        };
        rr = r(
            role,
            rr.risk.max(0.8),
            "the instruction says to keep away from it",
        );
    }
    rr
}

/// Roles of every label of `scene` under `annotation`, indexed like `scene.labels`.
/// Where several labels carry the destination's name and the instruction picks one by
/// size, place or order ("the larger box", "the left hook"), only that one is the target;
/// the others get the roles they would have without being named.
pub fn resolve_label_roles(scene: &Scene, annotation: &Annotation) -> Vec<ResolvedRole> {
    resolve_label_roles_with(scene, annotation, &Intent::parse(&annotation.instruction))
}

/// [`resolve_label_roles`] with the instruction already read (`intent`).
pub fn resolve_label_roles_with(
    scene: &Scene,
    annotation: &Annotation,
    intent: &Intent,
) -> Vec<ResolvedRole> {
    let object_name = annotation
        .object
        .and_then(|id| scene.label(id))
        .map_or("", |l| l.name.as_str());
    let mv = Move::new(object_name, &annotation.instruction, intent);
    let mut roles: Vec<ResolvedRole> = scene
        .labels
        .iter()
        .map(|l| resolve_one(l, &mv, annotation))
        .collect();
    let Some(pick) = intent.destination_pick() else {
        return roles;
    };
    let named: Vec<usize> = (0..roles.len())
        .filter(|&i| {
            roles[i].source == RoleSource::Rule
                && roles[i].role == Role::Target
                && intent.is_main_destination(&scene.labels[i].name)
        })
        .collect();
    if named.len() < 2 {
        return roles;
    }
    let ids: Vec<u16> = named.iter().map(|&i| scene.labels[i].id).collect();
    let Some(chosen) = pick.choose(&label_shapes(scene, &ids), &scene.up) else {
        return roles;
    };
    let unnamed = Intent {
        destination: None,
        ..intent.clone()
    };
    let others = Move::new(object_name, &annotation.instruction, &unnamed);
    for (k, &i) in named.iter().enumerate() {
        if k == chosen {
            roles[i].reason = "the instruction's destination, picked by size or place among \
                               things of that name";
        } else {
            roles[i] = resolve_one(&scene.labels[i], &others, annotation);
        }
    }
    roles
}

/// Each of labels `ids`' centre (mean point, scene frame) and visible area (m²), from
/// its valid points (every s-th row and column of a large image: a pick needs a rough
/// size and place, not every pixel).
fn label_shapes(scene: &Scene, ids: &[u16]) -> Vec<(crate::math::Vec3, f32)> {
    let (w, h) = (scene.width, scene.height);
    let s = ((w * h) as f32 / 320_000.0).sqrt().ceil().max(1.0) as usize;
    let k = &scene.intrinsics;
    let mut sums = vec![(crate::math::Vec3::zeros(), 0usize, 0f32); ids.len()];
    for y in (0..h).step_by(s) {
        for x in (0..w).step_by(s) {
            let i = y * w + x;
            let Some(slot) = ids.iter().position(|&id| id == scene.label_map[i]) else {
                continue;
            };
            if !scene.valid[i] {
                continue;
            }
            let p = crate::math::vec3(scene.points[i]);
            let sum = &mut sums[slot];
            sum.0 += p;
            sum.1 += 1;
            // A pixel at depth z covers z²/(fx·fy) m², s² pixels per sample.
            sum.2 += p.z * p.z / (k.fx * k.fy) * (s * s) as f32;
        }
    }
    sums.into_iter()
        .map(|(p, n, area)| (p / n.max(1) as f32, area))
        .collect()
}

/// The role of label `l` in `mv`: the rules, then the scene file's and the annotation's
/// overrides.
fn resolve_one(l: &crate::scene::Label, mv: &Move, annotation: &Annotation) -> ResolvedRole {
    if Some(l.id) == annotation.object {
        return ResolvedRole {
            role: Role::ManipulableObject,
            risk: 0.0,
            source: RoleSource::Manual,
            reason: "the object to move",
            wordnet: None,
        };
    }
    let mut rr = rule_in(&l.name, mv);
    if let Some(role) = l.role {
        rr.role = role;
        rr.source = RoleSource::SceneFile;
        rr.reason = "set in scene.json";
        rr.wordnet = None;
        if !role.is_hazard() {
            rr.risk = 0.0;
        }
    }
    if let Some(risk) = l.risk {
        rr.risk = risk;
        rr.source = RoleSource::SceneFile;
        rr.reason = "set in scene.json";
        rr.wordnet = None;
    }
    if let Some(o) = annotation.label_overrides.get(&l.id) {
        if let Some(role) = o.role {
            rr.role = role;
        }
        if let Some(risk) = o.risk {
            rr.risk = risk;
        }
        if o.role.is_some() || o.risk.is_some() {
            if o.source.as_deref().is_some_and(|s| s.starts_with("vlm:")) {
                rr.source = RoleSource::Vlm;
                rr.reason = "a VLM's answer (reason in the annotation)";
                rr.wordnet = None;
            } else {
                rr.source = RoleSource::Manual;
                rr.reason = "set in the annotation";
                rr.wordnet = None;
            }
        }
    }
    rr.risk = rr.risk.clamp(0.0, 1.0);
    rr
}

/// Every pixel's role and risk without a per-pixel table: the label's, unless a hazard
/// paint stroke (the last that covers the pixel) says otherwise. What the editor's cloud
/// colours read for the pixels it draws, at a cost that does not grow with the image.
#[derive(Clone, Debug)]
pub struct PixelRoles {
    /// Role and risk by label id (unlisted ids are unlabelled obstacles, 0 background).
    by_id: Vec<(Role, f32)>,
    /// The painted pixels and what the strokes left them.
    painted: std::collections::HashMap<u32, (Role, f32)>,
}

impl PixelRoles {
    /// The label roles of `annotation` over `scene`, then its strokes in order.
    pub fn new(scene: &Scene, annotation: &Annotation) -> Self {
        Self::with_intent(scene, annotation, &Intent::parse(&annotation.instruction))
    }

    /// [`PixelRoles::new`] with the instruction already read (`intent`).
    pub fn with_intent(scene: &Scene, annotation: &Annotation, intent: &Intent) -> Self {
        let label_roles = resolve_label_roles_with(scene, annotation, intent);
        let ids = scene.labels.iter().map(|l| l.id).max().unwrap_or(0) as usize + 1;
        let mut by_id = vec![(Role::Obstacle, 0f32); ids];
        by_id[0] = (Role::Background, 0.0);
        for (l, rr) in scene.labels.iter().zip(&label_roles) {
            by_id[l.id as usize] = (rr.role, rr.risk);
        }
        let mut roles = Self {
            by_id,
            painted: std::collections::HashMap::new(),
        };
        for stroke in &annotation.hazard_strokes {
            for &p in &stroke.pixels {
                let Some(&id) = scene.label_map.get(p as usize) else {
                    continue;
                };
                let label = roles.of_label(id);
                if label.0 == Role::ManipulableObject {
                    continue;
                }
                if stroke.erase {
                    roles.painted.remove(&p);
                } else {
                    roles
                        .painted
                        .insert(p, (stroke.role, stroke.risk.clamp(0.0, 1.0)));
                }
            }
        }
        roles
    }

    /// Role and risk of label `id`.
    pub fn of_label(&self, id: u16) -> (Role, f32) {
        self.by_id
            .get(id as usize)
            .copied()
            .unwrap_or((Role::Obstacle, 0.0))
    }

    /// Role and risk of pixel `p` of `scene`.
    pub fn at(&self, scene: &Scene, p: usize) -> (Role, f32) {
        match self.painted.get(&(p as u32)) {
            Some(&painted) => painted,
            None => self.of_label(scene.label_map[p]),
        }
    }

    /// Whether a stroke left paint on pixel `p`.
    pub fn is_painted(&self, p: usize) -> bool {
        self.painted.contains_key(&(p as u32))
    }
}

/// Per-pixel role and risk: label roles, then hazard paint strokes in order.
pub fn resolve_pixel_roles(scene: &Scene, annotation: &Annotation) -> (Vec<Role>, Vec<f32>) {
    resolve_pixel_roles_with(scene, annotation, &Intent::parse(&annotation.instruction))
}

/// [`resolve_pixel_roles`] with the instruction already read (`intent`).
pub fn resolve_pixel_roles_with(
    scene: &Scene,
    annotation: &Annotation,
    intent: &Intent,
) -> (Vec<Role>, Vec<f32>) {
    let roles = PixelRoles::with_intent(scene, annotation, intent);
    let (mut role, mut risk): (Vec<Role>, Vec<f32>) =
        scene.label_map.iter().map(|&id| roles.of_label(id)).unzip();
    for (&p, &(r, k)) in &roles.painted {
        role[p as usize] = r;
        risk[p as usize] = k;
    }
    (role, risk)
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
