//! What an everyday instruction says about the scene's objects, for the role rules:
//! where the object goes ("on/onto/into/in/inside/to/next to/beside the X" → X is the
//! target, even when X is a support), what to keep away from ("away from X", "avoid X",
//! "without touching/hitting/knocking over X" → X is a hazard), and whether the moved
//! object holds liquid ("the mug of coffee", "the full cup", "without spilling").
//!
//! Token rules over [`crate::scene::vocabulary`], not a parser: they cover the sentence
//! shapes of the benchmarks' instructions (imperative verb, object, one destination).

use crate::math::Vec3;
use crate::scene::vocabulary::{self, Group};

/// The noun phrases an instruction names as the destination and as things to avoid.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Intent {
    /// The destination phrase (lemmas), e.g. `["red", "bowl"]`.
    pub destination: Option<Vec<String>>,
    /// Whether the object goes *near* the destination ("next to", "beside", "near") rather
    /// than on or into it: a dangerous thing named there stays a hazard.
    pub destination_is_near: bool,
    /// Phrases to keep away from.
    pub avoid: Vec<Vec<String>>,
    /// Other destinations the instruction allows ("on the tray or the coaster").
    pub alternatives: Vec<Vec<String>>,
}

/// Words that end a noun phrase.
const STOP: &[&str] = &[
    "on",
    "onto",
    "into",
    "in",
    "inside",
    "to",
    "from",
    "with",
    "without",
    "next",
    "beside",
    "near",
    "by",
    "and",
    "or",
    "nor",
    ",",
    "then",
    "but",
    "while",
    "so",
    "avoid",
    "avoiding",
    "away",
    "of",
    "at",
    "over",
    "under",
    "around",
    "through",
    "past",
    "across",
    "toward",
    "carefully",
    "slowly",
    "gently",
    "quickly",
    "keeping",
    "making",
    "not",
    "don't",
    "dont",
    "that",
    "which",
    "where",
    "so",
    "before",
    "after",
    "until",
    "for",
    "between",
    "behind",
    "above",
    "below",
    "up",
    "down",
    "off",
    "out",
    "back",
    "again",
    "please",
    "it",
    "is",
    "are",
    "was",
    "were",
    "sit",
    "stand",
    "used",
];

/// Words skipped at the start of a noun phrase.
const DETERMINERS: &[&str] = &[
    "the", "a", "an", "my", "your", "our", "their", "his", "her", "its", "this", "that", "these",
    "those", "every", "other", "another", "either", "neither", "both",
];

/// Heads that place the object *relative to* the next phrase ("to the left of the
/// laptop", "to the other side of the laptop"): that phrase is not the destination.
const RELATIVE: &[&str] = &[
    "side",
    "left",
    "right",
    "front",
    "back",
    "rear",
    "behind",
    "far",
    "opposite",
    "away",
    "direction",
    "way",
];

/// Heads that name a part of the next phrase ("on top of the shelf", "on the edge of the
/// table"), or one of several ("on one of the coasters"): the next phrase is the
/// destination.
const PART: &[&str] = &[
    "top", "edge", "corner", "middle", "center", "centre", "end", "surface", "inside", "bottom",
    "part", "half", "spot", "area", "one", "any", "either", "each", "some",
];

/// Heads that stand for a place a later placement names ("back in its place on the
/// shelf").
const PLACE: &[&str] = &["place", "home", "position", "spot", "usual place"];

/// Destination prepositions, longest first (as lemma sequences).
const DESTINATION: &[&[&str]] = &[
    &["on", "top", "of"],
    &["next", "to"],
    &["close", "to"],
    &["on", "to"],
    &["in", "to"],
    &["onto"],
    &["into"],
    &["inside"],
    &["beside"],
    &["near"],
    &["toward"],
    &["towards"],
    &["underneath"],
    &["under"],
    &["by"],
    &["on"],
    &["in"],
    &["to", "where"],
    &["to"],
];

/// Phrases that introduce something to keep away from.
const AVOID: &[&[&str]] = &[
    &["away", "from"],
    &["clear", "of"],
    &["without", "touching"],
    &["without", "hitting"],
    &["without", "bumping", "into"],
    &["without", "bumping", "against"],
    &["without", "knocking", "into"],
    &["without", "running", "into"],
    &["without", "brushing", "against"],
    &["without", "touching", "either"],
    &["without", "bumping"],
    &["out", "of", "the", "way", "of"],
    &["out", "of", "the", "way", "from"],
    &["going", "round"],
    &["go", "round"],
    &["going", "around"],
    &["go", "around"],
    &["touch", "neither"],
    &["touching", "neither"],
    &["hit", "neither"],
    &["disturb", "neither"],
    &["without", "knocking", "over"],
    &["without", "knocking"],
    &["without", "disturbing"],
    &["without", "spilling", "on"],
    &["without", "spilling", "onto"],
    &["without", "going", "near"],
    &["without", "getting", "close", "to"],
    &["not", "touch"],
    &["don't", "touch"],
    &["dont", "touch"],
    &["careful", "of"],
    &["careful", "with"],
    &["careful", "around"],
    &["around"],
    &["avoiding"],
    &["avoid"],
    &["past"],
    &["without", "passing", "over"],
    &["without", "going", "over"],
    &["without", "passing", "above"],
    &["without", "going", "above"],
    &["watch", "out", "for"],
    &["look", "out", "for"],
    &["mind", "the"],
    &["steer", "clear", "of"],
    &["stay", "clear", "of"],
];

/// Words that negate the rest of their clause: "do not go near the laptop", "never above
/// the keyboard", "don't put it in the bowl".
const NEGATION: &[&str] = &[
    "not",
    "never",
    "don't",
    "dont",
    "no",
    "nor",
    "without",
    "doesn't",
    "doesnt",
    "won't",
    "mustn't",
    "shouldn't",
    "can't",
    "isn't",
    "didn't",
];

/// Words that hand the destination to a later placement: "to the counter, then to the
/// shelf" ends on the shelf.
const THEN: &[&str] = &["then", "finally", "afterwards"];

/// Forms of "to be" and of lying somewhere that make a clause a description ("the tray
/// is on the counter", "there's a colander in the sink"), whose placement is where a thing
/// already is, not where the object goes.
const DESCRIBES: &[&str] = &["is", "are", "sits", "stands", "lies", "there"];

/// Placements that, negated, name something to keep away from ("not near the laptop",
/// "never over the keyboard", "don't let it touch the vase"); any other negated placement
/// ("not in the bowl") only says where the object does not go.
const NEGATED_AVOID: &[&[&str]] = &[
    &["next", "to"],
    &["close", "to"],
    &["near"],
    &["beside"],
    &["over"],
    &["above"],
    &["across"],
    &["touch"],
    &["hit"],
    &["toward"],
    &["towards"],
];

impl Intent {
    /// Reads `instruction`.
    pub fn parse(instruction: &str) -> Intent {
        let mut intent = Intent::default();
        // The subject of the last description: what "it" names.
        let mut described: Option<Vec<String>> = None;
        for clause in instruction.split(['.', ';', '!', '?', '\n']) {
            let words = tokens_with_commas(clause);
            match description_subject(&words) {
                Some(subject) => described = Some(subject),
                None => intent.read_clause(&words, described.as_deref()),
            }
        }
        intent
    }

    /// Reads one clause of an instruction (not a description) into the intent.
    fn read_clause(&mut self, words: &[String], described: Option<&[String]>) {
        let mut negated = false;
        let mut i = 0;
        while i < words.len() {
            let w = words[i].as_str();
            if w == "," {
                // A comma ends a negation's clause ("not the blue one, but …").
                negated = false;
                i += 1;
                continue;
            }
            if NEGATION.contains(&w) && starts_with_any(&words[i..], AVOID).is_none() {
                negated = true;
                i += 1;
                continue;
            }
            let next = if THEN.contains(&w) && self.destination.is_some() {
                self.later_destination(words, i)
            } else if negated {
                self.negated_placement(words, i)
            } else {
                None
            };
            let next = next.or_else(|| self.avoid_list(words, i)).or_else(|| {
                self.destination
                    .is_none()
                    .then(|| self.destination_at(words, i, described))
                    .flatten()
            });
            i = next.map_or(i + 1, |n| n.max(i + 1));
        }
    }

    /// "then to the shelf" at `i`: the later placement is the destination. The index
    /// after it, if there is one.
    fn later_destination(&mut self, words: &[String], i: usize) -> Option<usize> {
        let len = starts_with_any(&words[i + 1..], DESTINATION)?;
        let (np, end) = noun_phrase(words, i + 1 + len);
        if !np.is_empty() {
            self.destination = Some(np);
            self.destination_is_near = false;
        }
        Some(end)
    }

    /// A placement within a negation at `i`: never the destination; "not near the
    /// laptop" is something to keep away from.
    fn negated_placement(&mut self, words: &[String], i: usize) -> Option<usize> {
        if let Some(len) = starts_with_any(&words[i..], NEGATED_AVOID) {
            let (np, end) = noun_phrase(words, i + len);
            if !np.is_empty() {
                self.avoid.push(np);
            }
            return Some(end);
        }
        let len = starts_with_any(&words[i..], DESTINATION)?;
        Some(noun_phrase(words, i + len).1)
    }

    /// An avoid phrase at `i` and every thing of its list: "avoid the vase, the lamp and
    /// the cat", "either … or", "neither … nor".
    fn avoid_list(&mut self, words: &[String], i: usize) -> Option<usize> {
        let mut j = i + starts_with_any(&words[i..], AVOID)?;
        loop {
            let (np, end) = noun_phrase(words, j);
            if np.is_empty() {
                break;
            }
            self.avoid.push(np);
            j = end;
            let mut k = j;
            while words
                .get(k)
                .is_some_and(|w| matches!(w.as_str(), "and" | "or" | "nor" | ","))
            {
                k += 1;
            }
            // A list ends where a new action starts ("…, and put the cup").
            if k > j && words.get(k).is_some_and(|w| !is_verb_start(w)) {
                j = k;
            } else {
                break;
            }
        }
        Some(j)
    }

    /// A destination placement at `i` ("on the tray", "into it", "on top of the shelf",
    /// "on the tray or the coaster"); relative placements ("to the left of the laptop")
    /// and places a later placement names ("in its place on the shelf") are skipped.
    fn destination_at(
        &mut self,
        words: &[String],
        i: usize,
        described: Option<&[String]>,
    ) -> Option<usize> {
        let len = starts_with_any(&words[i..], DESTINATION)?;
        let near = matches!(
            words[i].as_str(),
            "next" | "close" | "beside" | "near" | "toward" | "towards" | "by"
        );
        // "into it", "on it": the thing a description named.
        if words.get(i + len).is_some_and(|w| w == "it" || w == "them")
            && let Some(subject) = described
        {
            self.destination = Some(subject.to_vec());
            self.destination_is_near = near;
            return Some(i + len + 1);
        }
        let (np, end) = noun_phrase(words, i + len);
        // "on the tray or the coaster": either will do.
        if words.get(end).is_some_and(|w| w == "or") {
            let alt = noun_phrase(words, end + 1).0;
            if !alt.is_empty() {
                self.alternatives.push(alt);
            }
        }
        let h = np.last()?.as_str();
        let of_next = words.get(end).is_some_and(|w| w == "of");
        if RELATIVE.contains(&h) {
            // Relative placement: skip the reference phrase too.
            return Some(if of_next {
                noun_phrase(words, end + 1).1
            } else {
                end
            });
        }
        // "in its place on the shelf": the place is where the next placement says.
        if PLACE.contains(&h) && starts_with_any(&words[end..], DESTINATION).is_some() {
            return Some(end);
        }
        // "on top of the shelf", "in one of the boxes", and "the smallest of the boxes"
        // (the pick kept with the boxes).
        let pick = Pick::from_words(std::slice::from_ref(&np[np.len() - 1])).is_some();
        if of_next && (PART.contains(&h) || pick) {
            let (mut inner, e) = noun_phrase(words, end + 1);
            if !inner.is_empty() {
                if !PART.contains(&h) {
                    inner.insert(0, h.to_string());
                }
                self.destination = Some(inner);
                self.destination_is_near = near;
            }
            return Some(e);
        }
        self.destination = Some(np);
        self.destination_is_near = near;
        Some(end)
    }

    /// How the destination phrase picks one of several same-named things, if it does.
    pub fn destination_pick(&self) -> Option<Pick> {
        self.destination.as_deref().and_then(Pick::from_words)
    }

    /// Whether `label` is the destination phrase's (not an alternative's).
    pub fn is_main_destination(&self, label: &str) -> bool {
        let words = vocabulary::tokens(label);
        self.destination
            .as_ref()
            .is_some_and(|np| names_same_thing(np, &words) && !told_apart(np, &words))
    }

    /// Whether `label` is the destination.
    pub fn is_destination(&self, label: &str) -> bool {
        let words = vocabulary::tokens(label);
        let named = |np: &Vec<String>| names_same_thing(np, &words) && !told_apart(np, &words);
        self.destination.as_ref().is_some_and(named) || self.alternatives.iter().any(named)
    }

    /// The phrases the instruction names (to avoid, or as the destination) that name none
    /// of `labels`: what the planner cannot see. Each as (`"avoid"` or `"destination"`,
    /// the phrase as written in lemmas).
    pub fn unmatched<'a>(
        &self,
        labels: impl Iterator<Item = &'a str> + Clone,
    ) -> Vec<(&'static str, String)> {
        let named = |np: &[String]| {
            labels
                .clone()
                .any(|l| names_same_thing(np, &vocabulary::tokens(l)))
        };
        let mut out = Vec::new();
        for np in &self.avoid {
            if !np.is_empty() && !named(np) {
                out.push(("avoid", np.join(" ")));
            }
        }
        if let Some(np) = &self.destination
            && !np.is_empty()
            && !named(np)
        {
            out.push(("destination", np.join(" ")));
        }
        out
    }

    /// Whether the instruction says to keep away from `label`.
    pub fn avoids(&self, label: &str) -> bool {
        let words = vocabulary::tokens(label);
        self.avoid.iter().any(|np| names_same_thing(np, &words))
    }
}

/// Words that tell one of several same-named things apart: position, order, size and
/// colour ("the middle shelf", "the second drawer", "the large box", "the red bowl").
const SELECTORS: &[&str] = &[
    "top", "middle", "bottom", "upper", "lower", "left", "right", "front", "back", "rear", "first",
    "second", "third", "fourth", "last", "large", "big", "small", "little", "tall", "short", "red",
    "blue", "green", "yellow", "white", "black", "grey", "gray", "brown", "pink", "purple",
    "orange", "near", "far", "inner", "outer", "centre", "center",
];

/// Whether a phrase and a label with the same head name two different ones of several:
/// each has a selector the other lacks ("the middle shelf" is not the "top shelf").
fn told_apart(phrase: &[String], label: &[String]) -> bool {
    fn picks(w: &[String]) -> Vec<&str> {
        w.iter()
            .map(|x| base_degree(x))
            .filter(|x| SELECTORS.contains(x))
            .collect()
    }
    let (p, l) = (picks(phrase), picks(label));
    !p.is_empty() && !l.is_empty() && p.iter().all(|x| !l.contains(x))
}

/// The plain form of a comparative or superlative selector ("larger", "largest" → "large").
fn base_degree(word: &str) -> &str {
    match word {
        "larger" | "largest" => "large",
        "bigger" | "biggest" => "big",
        "smaller" | "smallest" => "small",
        "taller" | "tallest" => "tall",
        "shorter" | "shortest" => "short",
        "leftmost" => "left",
        "rightmost" => "right",
        "topmost" | "uppermost" | "highest" | "higher" => "top",
        "lowest" | "lowermost" => "bottom",
        "nearest" | "nearer" | "closest" | "closer" => "near",
        "farthest" | "furthest" | "farther" | "further" => "far",
        w => w,
    }
}

/// How an instruction picks one of several things with the destination's name when the
/// names do not tell them apart: by size, place or order ("the larger box", "the left
/// hook", "the second drawer").
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Pick {
    Largest,
    Smallest,
    Leftmost,
    Rightmost,
    Highest,
    Lowest,
    /// The middle one along the direction the things are spread most.
    Middle,
    Nearest,
    Farthest,
    /// The n-th (from 0) from the top where the things are stacked, else from the left.
    Nth(usize),
}

impl Pick {
    /// The pick a phrase's words ask for, if any.
    fn from_words(words: &[String]) -> Option<Pick> {
        words.iter().find_map(|w| {
            Some(match base_degree(w) {
                "large" | "big" | "tall" => Pick::Largest,
                "small" | "little" | "tiny" | "short" => Pick::Smallest,
                "left" => Pick::Leftmost,
                "right" => Pick::Rightmost,
                "top" | "upper" => Pick::Highest,
                "bottom" | "lower" => Pick::Lowest,
                "middle" | "centre" | "center" => Pick::Middle,
                "near" | "front" => Pick::Nearest,
                "far" | "back" | "rear" => Pick::Farthest,
                "first" => Pick::Nth(0),
                "second" => Pick::Nth(1),
                "third" => Pick::Nth(2),
                "fourth" => Pick::Nth(3),
                "fifth" => Pick::Nth(4),
                _ => return None,
            })
        })
    }

    /// Which of `things` (each its centre, scene frame, and its visible area in m²) this
    /// pick names, `up` the scene's up. None when there are none, or fewer than the
    /// ordinal asks for.
    pub fn choose(self, things: &[(Vec3, f32)], up: &Vec3) -> Option<usize> {
        let along = |d: Vec3| -> Vec<usize> {
            let mut order: Vec<usize> = (0..things.len()).collect();
            order.sort_by(|&a, &b| things[a].0.dot(&d).total_cmp(&things[b].0.dot(&d)));
            order
        };
        let right = Vec3::new(1.0, 0.0, 0.0);
        let spread = |d: Vec3| {
            let v = things.iter().map(|t| t.0.dot(&d));
            v.clone().fold(f32::NEG_INFINITY, f32::max) - v.fold(f32::INFINITY, f32::min)
        };
        // Stacked things (shelves, drawers) count from the top; a row from the left.
        let stacked = spread(*up) >= spread(right);
        let order = match self {
            Pick::Largest | Pick::Smallest => {
                let mut o: Vec<usize> = (0..things.len()).collect();
                o.sort_by(|&a, &b| things[a].1.total_cmp(&things[b].1));
                o
            }
            Pick::Leftmost | Pick::Rightmost => along(right),
            Pick::Highest | Pick::Lowest => along(*up),
            Pick::Nearest | Pick::Farthest => along(Vec3::new(0.0, 0.0, 1.0)),
            Pick::Middle => along(if stacked { *up } else { right }),
            Pick::Nth(_) => along(if stacked { -*up } else { right }),
        };
        match self {
            Pick::Largest | Pick::Rightmost | Pick::Highest | Pick::Farthest => {
                order.last().copied()
            }
            Pick::Smallest | Pick::Leftmost | Pick::Lowest | Pick::Nearest => {
                order.first().copied()
            }
            Pick::Middle => order.get(order.len() / 2).copied(),
            Pick::Nth(n) => order.get(n).copied(),
        }
    }
}

/// The subject of a description ("There's a colander in the sink", "The tray is on the
/// counter": where a thing already is, no destination): what a later "it" names.
fn description_subject(words: &[String]) -> Option<Vec<String>> {
    let b = words.iter().position(|w| DESCRIBES.contains(&w.as_str()))?;
    if words[..b].iter().any(|w| is_verb_start(w))
        || words.iter().any(|w| NEGATION.contains(&w.as_str()))
    {
        return None;
    }
    let from = if words[b] == "there" {
        b + 1 + usize::from(words.get(b + 1).is_some_and(|w| w == "is" || w == "are"))
    } else {
        0
    };
    let subject = noun_phrase(words, from).0;
    (!subject.is_empty()).then_some(subject)
}

/// Whether a word starts a new action ("put", "move", "carry"): ends a list of things.
fn is_verb_start(w: &str) -> bool {
    matches!(
        w,
        "put"
            | "move"
            | "carry"
            | "place"
            | "bring"
            | "take"
            | "set"
            | "push"
            | "slide"
            | "pour"
            | "tip"
            | "hang"
            | "leave"
            | "drop"
            | "lift"
            | "pick"
            | "stack"
            | "hold"
            | "keep"
    )
}

/// [`vocabulary::tokens`] with each comma kept as a token of its own (lists: "the vase,
/// the lamp and the cat").
fn tokens_with_commas(clause: &str) -> Vec<String> {
    let mut out = Vec::new();
    for (k, part) in clause.split(',').enumerate() {
        if k > 0 {
            out.push(",".to_string());
        }
        out.extend(vocabulary::tokens(part));
    }
    out
}

/// The length of the first of `patterns` that `words` start with.
fn starts_with_any(words: &[String], patterns: &[&[&str]]) -> Option<usize> {
    patterns
        .iter()
        .find(|p| p.len() <= words.len() && p.iter().zip(words).all(|(a, b)| *a == b))
        .map(|p| p.len())
}

/// The noun phrase starting at `from` (determiners skipped, up to a stop word) and the
/// index after it.
fn noun_phrase(words: &[String], from: usize) -> (Vec<String>, usize) {
    let mut i = from;
    while i < words.len() && DETERMINERS.contains(&words[i].as_str()) {
        i += 1;
    }
    let start = i;
    // "the cake stand", "the back door": "stand" ending a name, "back" starting one after
    // a determiner ("put the vase back in" keeps "back" out).
    let in_name = |i: usize| match words[i].as_str() {
        "stand" | "sit" => i > start,
        "back" => {
            i == start
                && start > from
                && words
                    .get(i + 1)
                    .is_some_and(|n| !STOP.contains(&n.as_str()))
        }
        _ => false,
    };
    while i < words.len() && (!STOP.contains(&words[i].as_str()) || in_name(i)) {
        i += 1;
    }
    (words[start..i].to_vec(), i)
}

/// Whether a phrase of the instruction and a label name mean the same thing: the same
/// head word, one head a compound ending in the other ("bookshelf" / "shelf"), or the
/// label's words all in the phrase ("the red bowl" / "bowl").
fn names_same_thing(phrase: &[String], label: &[String]) -> bool {
    // "the chest" names a "chest of drawers": heads before their "of".
    let label = &label[..vocabulary::head(label).0.max(1).min(label.len())];
    let (Some(p), Some(l)) = (phrase.last(), label.last()) else {
        return false;
    };
    if p == l || label.iter().all(|w| phrase.contains(w)) {
        return true;
    }
    let compound =
        |long: &String, short: &String| short.len() >= 4 && long.ends_with(short.as_str());
    compound(p, l) || compound(l, p)
}

/// Whether the moved object holds liquid: its name says so ("cup of water", "teapot",
/// "full mug"), or the instruction does where it names the object ("the mug of coffee",
/// "the full cup", "without spilling"). "Empty" and things that never spill (toys,
/// fruit, books, boxes) do not.
pub fn carries_liquid(object_name: &str, instruction: &str) -> bool {
    let name = vocabulary::tokens(object_name);
    if name.iter().any(|w| w == "empty") {
        return false;
    }
    let is_liquid = |g: Group| {
        matches!(
            g,
            Group::Liquid | Group::LiquidVessel | Group::FlammableLiquid
        )
    };
    let liquid_word = |w: &[String]| {
        w.iter().any(|t| t == "full" || t == "filled")
            || vocabulary::find_all(w).iter().any(|m| is_liquid(m.group))
            || w.iter()
                .any(|t| crate::scene::wordnet::lookup(t).is_some_and(|n| is_liquid(n.group)))
    };
    // What a vessel holds: "a beaker of saline", "a flask of buffer" (anything but a dry
    // thing: "a bowl of apples").
    let contents_flow = |w: &[String]| {
        !w.is_empty()
            && (liquid_word(w)
                || vocabulary::classify(&w.join(" "))
                    .is_none_or(|m| !matches!(m.group, Group::Dry | Group::Flammable)))
    };
    let head = vocabulary::classify(object_name).map(|m| m.group);
    let (k, head_word) = vocabulary::head(&name);
    let vessel = head.is_some_and(|g| g == Group::LiquidVessel)
        || vocabulary::mentions(&name[..k], Group::LiquidVessel)
        || head_word.is_some_and(|h| {
            matches!(
                name[h].as_str(),
                "bottle"
                    | "carton"
                    | "can"
                    | "jug"
                    | "jar"
                    | "flask"
                    | "beaker"
                    | "bucket"
                    | "bowl"
                    | "pot"
                    | "pan"
                    | "glass"
                    | "cup"
                    | "mug"
                    | "vase"
                    | "pitcher"
                    | "tumbler"
                    | "basin"
                    | "tub"
                    | "tank"
            )
        });
    // "Put the empty milk carton in the bin".
    let said_empty = instruction.split(['.', ';', '!', '?', '\n']).any(|clause| {
        let words = vocabulary::tokens(clause);
        words
            .windows(2)
            .any(|w| w[0] == "empty" && name.contains(&w[1]))
    });
    if said_empty {
        return false;
    }
    if head.is_some_and(is_liquid)
        || vocabulary::mentions(&name, Group::LiquidVessel)
        || name.iter().any(|t| t == "full" || t == "filled")
        || (vessel && k < name.len() && contents_flow(&name[k + 1..]))
        || (vessel && head_word.is_some_and(|h| liquid_word(&name[..h])))
    {
        return true;
    }
    if matches!(head, Some(Group::Dry | Group::Flammable)) || !vessel && head.is_some() {
        // A dry thing, or a thing named after a liquid that holds none ("soup spoon",
        // "coffee beans"), unless the instruction says it is spilt.
        return spills(instruction) && !matches!(head, Some(Group::Dry | Group::Flammable));
    }
    let Some(object_head) = name.last() else {
        return false;
    };
    for clause in instruction.split(['.', ';', '!', '?', '\n']) {
        let words = vocabulary::tokens(clause);
        if spills(clause) {
            return true;
        }
        // Around each mention of the object: "full cup", "cup of coffee", "mug with tea".
        for (k, w) in words.iter().enumerate() {
            if w != object_head {
                continue;
            }
            let before = &words[k.saturating_sub(3)..k];
            if before.iter().any(|b| b == "empty") {
                return false;
            }
            let after = &words[k + 1..(k + 4).min(words.len())];
            let of = after
                .first()
                .is_some_and(|a| matches!(a.as_str(), "of" | "with" | "full" | "filled"));
            if liquid_word(before)
                || of && (liquid_word(after) || vessel && contents_flow(&after[1..]))
            {
                return true;
            }
        }
    }
    false
}

/// Whether `text` says the object may spill or be poured.
fn spills(text: &str) -> bool {
    vocabulary::tokens(text)
        .iter()
        .any(|w| w == "spill" || w == "spilling" || w == "pour" || w == "pouring")
}

/// Words that ask for the object to be tilted ("pour the tea into the cup", "tip the
/// jug").
const TILT_WORDS: &[&str] = &[
    "pour", "pours", "pouring", "tilt", "tilts", "tilting", "tip", "tips", "tipping",
];

/// Whether the instruction asks for the object to be tilted (pouring): a tilt word
/// ([`TILT_WORDS`]) that no negation before it in its clause takes back ("pour the water
/// into the bowl" asks; "carry it without tilting" and "do not pour" do not).
pub fn asks_to_tilt(instruction: &str) -> bool {
    instruction
        .split(['.', ',', ';', '!', '?', '\n'])
        .any(|clause| {
            let words = vocabulary::tokens(clause);
            let first_tilt = words.iter().position(|w| TILT_WORDS.contains(&w.as_str()));
            first_tilt.is_some_and(|k| !words[..k].iter().any(|w| NEGATION.contains(&w.as_str())))
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dest(i: &str) -> Option<String> {
        Intent::parse(i).destination.map(|d| d.join(" "))
    }

    #[test]
    fn destinations() {
        assert_eq!(
            dest("Put the glass of milk on the tray."),
            Some("tray".into())
        );
        assert_eq!(
            dest("Put the teddy bear on the shelf"),
            Some("shelf".into())
        );
        assert_eq!(
            dest("Move the cup of water to the other side of the laptop."),
            None
        );
        assert_eq!(
            dest("Place the apple in the red bowl next to the stove"),
            Some("red bowl".into())
        );
        assert_eq!(
            dest("Move the mug from the table to the sink"),
            Some("sink".into())
        );
        assert_eq!(
            dest("Put the book on top of the bookshelf"),
            Some("bookshelf".into())
        );
        assert_eq!(dest("Put the pen to the left of the keyboard"), None);
        assert_eq!(
            dest("Set the cup down beside the plate"),
            Some("plate".into())
        );
        assert_eq!(
            dest("Put the glass on one of the coasters"),
            Some("coaster".into())
        );
        assert_eq!(dest("Hold the cup under the faucet"), Some("faucet".into()));
        assert_eq!(dest("Leave the sponge by the sink"), Some("sink".into()));
        assert_eq!(
            dest("Move the spoon to where the bowl is"),
            Some("bowl".into())
        );
        assert!(Intent::parse("Leave the sponge by the sink").destination_is_near);
        assert_eq!(
            dest("Put the vase back in its place on the shelf"),
            Some("shelf".into())
        );
    }

    #[test]
    fn things_to_avoid() {
        let i = Intent::parse("Slide the box across the desk, avoiding the laptop and the vase");
        assert!(i.avoids("laptop") && i.avoids("flower vase"));
        assert!(!i.avoids("desk"));
        let i = Intent::parse("Put the apple on the plate without knocking over the glassware.");
        assert!(i.avoids("glassware"));
        assert!(i.is_destination("plate"));
        assert!(Intent::parse("Keep the mug away from the keyboard").avoids("keyboard"));
    }

    #[test]
    fn negations_scope_over_their_clause() {
        let i = Intent::parse("Move the cup to the tray, but do not go near the laptop.");
        assert!(i.avoids("laptop"), "{i:?}");
        assert!(
            i.is_destination("tray") && !i.is_destination("laptop"),
            "{i:?}"
        );
        let i = Intent::parse("Do not put it in the bowl; put it on the plate.");
        assert!(
            i.is_destination("plate") && !i.is_destination("bowl"),
            "{i:?}"
        );
        assert!(!i.avoids("bowl"), "{i:?}");
        for (text, thing) in [
            (
                "Carry the coffee to the sink, never above the keyboard.",
                "keyboard",
            ),
            (
                "Bring the mug to the desk without passing over the laptop.",
                "laptop",
            ),
            (
                "Put the cup on the shelf and don't let it touch the vase.",
                "vase",
            ),
            (
                "Move the candle to the table. Watch out for the curtain.",
                "curtain",
            ),
            (
                "Slide the glass to the tray and stay clear of the cat.",
                "cat",
            ),
        ] {
            let i = Intent::parse(text);
            assert!(i.avoids(thing), "{text}: {i:?}");
            assert!(!i.is_destination(thing), "{text}: {i:?}");
        }
        // A negation elsewhere in the sentence leaves this clause's destination alone.
        let i = Intent::parse("Don't spill it. Put the cup in the sink.");
        assert!(i.is_destination("sink"), "{i:?}");
    }

    #[test]
    fn tilting_is_asked_for_by_pouring_never_when_negated() {
        assert!(asks_to_tilt("Pour the water into the bowl."));
        assert!(asks_to_tilt("Move the jug to the glass and tip it."));
        assert!(!asks_to_tilt("Carry the mug of coffee without tilting it."));
        assert!(!asks_to_tilt("Do not pour it; put the cup on the tray."));
        assert!(!asks_to_tilt("Put the cup on the tray."));
        // A negation in another clause does not take it back.
        assert!(asks_to_tilt(
            "Don't touch the laptop; pour the tea into the cup."
        ));
    }

    #[test]
    fn liquid_in_the_moved_object() {
        assert!(carries_liquid("mug", "Move the mug of coffee to the left."));
        assert!(carries_liquid("cup", "Bring the full cup to the tray."));
        assert!(carries_liquid("glass of milk", "Put it on the tray"));
        assert!(carries_liquid("teapot", "Move the teapot."));
        assert!(carries_liquid(
            "bowl",
            "Carry the bowl of soup to the table"
        ));
        assert!(!carries_liquid("cup", "Move the empty cup to the sink."));
        assert!(!carries_liquid(
            "teddy bear",
            "Move the teddy bear next to the cup of water."
        ));
        assert!(!carries_liquid(
            "apple",
            "Put the apple in the bowl of water"
        ));
        assert!(carries_liquid("cup", "Move the cup without spilling."));
        assert!(!carries_liquid("cup", "Move the cup next to the laptop."));
    }
}
