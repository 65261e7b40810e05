//! What the names of things mean for planning: the label vocabulary of the usual
//! detection sets (COCO, LVIS, Objects365 — the household and robot-lab part) grouped by
//! what a planner must know about them, and the token rules that read a label name or
//! an instruction: whole words only ("armchair" is not an arm, "vegetable" not a table),
//! plurals and lemmas ("knives", "shelves", "people"), multi-word names ("power strip",
//! "hair dryer"), and the head noun of a compound ("drawer handle" is a handle, "glass
//! of milk" a glass holding milk, "coffee table" a table).
//!
//! The table is data ([`super::groups`], one row per group); [`crate::world::roles`] turns groups into roles
//! and risks. The support words are used by the gravity estimate too (one place).

pub use super::groups::{Group, SUPPORT_WORDS, VOCABULARY};

/// Irregular plurals of the vocabulary (and of everyday speech).
const IRREGULAR: &[(&str, &str)] = &[
    ("knives", "knife"),
    ("shelves", "shelf"),
    ("people", "person"),
    ("children", "child"),
    ("men", "man"),
    ("women", "woman"),
    ("mice", "mouse"),
    ("feet", "foot"),
    ("teeth", "tooth"),
    ("leaves", "leaf"),
    ("loaves", "loaf"),
    ("halves", "half"),
    ("wolves", "wolf"),
    ("geese", "goose"),
    ("dice", "dice"),
    ("scissors", "scissors"),
    ("glasses", "glass"),
    ("eyeglasses", "eyeglasses"),
    ("sunglasses", "sunglasses"),
    ("spectacles", "spectacles"),
    ("goggles", "goggles"),
    ("shears", "shears"),
    ("pliers", "pliers"),
    ("keys", "key"),
    ("series", "series"),
    ("species", "species"),
    ("glassware", "glassware"),
    ("electronics", "electronics"),
];

/// Stems of plurals in "-ves" whose singular ends in "-f" or "-fe".
const F_PLURALS: &[(&str, &str)] = &[
    ("scar", "scarf"),
    ("cal", "calf"),
    ("wi", "wife"),
    ("li", "life"),
    ("thie", "thief"),
    ("el", "elf"),
    ("sel", "self"),
    ("hoo", "hoof"),
    ("shea", "sheaf"),
    ("whar", "wharf"),
    ("dwar", "dwarf"),
];

/// Words that end in `s` in the singular (never stripped).
const SINGULAR_S: &[&str] = &[
    "glass",
    "gas",
    "bus",
    "lens",
    "grass",
    "chess",
    "dress",
    "press",
    "canvas",
    "class",
    "boss",
    "moss",
    "mattress",
    "compass",
    "octopus",
    "cactus",
    "iris",
    "atlas",
    "bias",
    "walrus",
    "hummus",
    "asparagus",
    "its",
    "this",
    "is",
    "was",
    "has",
    "us",
    "as",
    "across",
    "plus",
    "thus",
    "always",
    "towards",
    "afterwards",
    "hibiscus",
    "tennis",
];

/// The singular of one lower-case word.
pub fn lemma(word: &str) -> String {
    if let Some((_, s)) = IRREGULAR.iter().find(|(p, _)| *p == word) {
        return (*s).to_string();
    }
    if word.len() <= 3 || SINGULAR_S.contains(&word) || !word.ends_with('s') {
        return word.to_string();
    }
    if let Some(stem) = word.strip_suffix("ies")
        && stem.len() >= 2
    {
        return format!("{stem}y");
    }
    // "-ves" is "-f"/"-fe" only for the words that take it ("scarves", "wives"; the
    // commonest are in IRREGULAR); "gloves", "stoves", "valves" just drop the "s".
    if let Some(stem) = word.strip_suffix("ves")
        && let Some((_, singular)) = F_PLURALS.iter().find(|(p, _)| *p == stem)
    {
        return (*singular).to_string();
    }
    if word.ends_with("ves") {
        return word[..word.len() - 1].to_string();
    }
    for ending in ["ches", "shes", "sses", "xes", "zzes", "oes"] {
        if word.ends_with(ending) {
            return word[..word.len() - 2].to_string();
        }
    }
    if word.ends_with("ss") || word.ends_with("us") || word.ends_with("is") {
        return word.to_string();
    }
    word[..word.len() - 1].to_string()
}

/// Lower-case words of `text` as lemmas (letters, digits and apostrophes; "t-shirt" is
/// two words, "rubik's" one).
pub fn tokens(text: &str) -> Vec<String> {
    text.to_lowercase()
        .split(|c: char| !(c.is_alphanumeric() || c == '\''))
        .filter(|w| !w.is_empty())
        .map(|w| {
            let w = w.trim_matches('\'');
            // "there's", "it's", "the cat's": the word itself.
            lemma(w.strip_suffix("'s").unwrap_or(w))
        })
        .filter(|w| !w.is_empty())
        .collect()
}

/// Where a vocabulary name matched in a token sequence.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Match {
    pub group: Group,
    pub name: &'static str,
    /// Token range `start..end` it covers.
    pub start: usize,
    pub end: usize,
    /// The WordNet hypernym path that gave the group, when the vocabulary did not know
    /// the name ([`super::wordnet`]).
    pub wordnet: Option<&'static str>,
}

/// One vocabulary name split into words, each also as its lemma.
struct Entry {
    group: Group,
    name: &'static str,
    parts: Vec<&'static str>,
    lemmas: Vec<String>,
}

/// The vocabulary's names in table order, and for every first word (as written and as
/// its lemma) the names starting with it: label names are matched on every world build,
/// and scanning ~1000 names with a lemma per comparison cost milliseconds.
struct Index {
    entries: Vec<Entry>,
    by_first: std::collections::HashMap<String, Vec<usize>>,
}

static INDEX: std::sync::LazyLock<Index> = std::sync::LazyLock::new(|| {
    let mut entries = Vec::new();
    let mut by_first: std::collections::HashMap<String, Vec<usize>> = Default::default();
    for &(group, names) in VOCABULARY {
        for &name in names {
            let parts: Vec<&'static str> = name.split(' ').collect();
            let lemmas: Vec<String> = parts.iter().map(|p| lemma(p)).collect();
            let e = entries.len();
            by_first.entry(parts[0].to_string()).or_default().push(e);
            if lemmas[0] != parts[0] {
                by_first.entry(lemmas[0].clone()).or_default().push(e);
            }
            entries.push(Entry {
                group,
                name,
                parts,
                lemmas,
            });
        }
    }
    Index { entries, by_first }
});

/// Every vocabulary name found in `words` (whole-word sequences), in table order.
pub fn find_all(words: &[String]) -> Vec<Match> {
    let index = &*INDEX;
    let mut found: Vec<(usize, usize)> = Vec::new();
    for (start, w) in words.iter().enumerate() {
        let Some(candidates) = index.by_first.get(w) else {
            continue;
        };
        for &e in candidates {
            let entry = &index.entries[e];
            let n = entry.parts.len();
            if start + n <= words.len()
                && entry
                    .parts
                    .iter()
                    .zip(&entry.lemmas)
                    .zip(&words[start..])
                    .all(|((p, l), w)| *p == w.as_str() || l == w)
            {
                found.push((e, start));
            }
        }
    }
    found.sort_unstable();
    found.dedup();
    found
        .into_iter()
        .map(|(e, start)| {
            let entry = &index.entries[e];
            Match {
                group: entry.group,
                name: entry.name,
                start,
                end: start + entry.parts.len(),
                wordnet: None,
            }
        })
        .collect()
}

/// The head of a noun phrase: the words before "of"/"with"/"for"/"containing"/"full"
/// ("glass of milk" → "glass"; "mug with coffee" → "mug"), then its last word.
/// Returns the token range of the head phrase (`0..k`) and the head word's index.
pub fn head(words: &[String]) -> (usize, Option<usize>) {
    // "filled"/"full" end the head only as "filled with", "full of" or last ("an
    // oil-filled radiator" is a radiator).
    let k = (0..words.len())
        .find(|&i| match words[i].as_str() {
            "of" | "with" | "for" | "containing" | "holding" => true,
            "filled" | "full" => words.get(i + 1).is_none_or(|n| n == "with" || n == "of"),
            _ => false,
        })
        .unwrap_or(words.len());
    (k, k.checked_sub(1))
}

/// The group of a label name: a vocabulary name ending at the head word wins (the
/// longest such, "wine glass" over "glass"), else the longest name inside the head
/// phrase, else the longest anywhere. `None`: nothing known.
pub fn classify(name: &str) -> Option<Match> {
    let all = tokens(name);
    // The words as written, for materials: "glasses case" is no glass.
    let raw: Vec<String> = name
        .to_lowercase()
        .split(|c: char| !(c.is_alphanumeric() || c == '\''))
        .filter(|w| !w.trim_matches('\'').is_empty())
        .map(String::from)
        .collect();
    // "A set of kitchen knives", "a tangle of wires": the thing is what comes after
    // ("a set of sets of cups": each quantity word in turn). One pass over the words:
    // the work stays linear in the name's length however many "of"s it holds.
    let mut words: &[String] = &all;
    while let Some(of) = words.iter().position(|w| w == "of")
        && of > 0
        && COLLECTIVE.contains(&words[of - 1].as_str())
        && of + 1 < words.len()
    {
        words = &words[of + 1..];
    }
    let raw = &raw[raw.len().saturating_sub(words.len())..];
    // A cut or portion of a food is that food: "joint of beef", "rack of lamb", "head of
    // lettuce" (an animal after a cut is its meat).
    if let Some(of) = words.iter().position(|w| w == "of")
        && of > 0
        && PORTION.contains(&words[of - 1].as_str())
        && let Some(inner) = classify_words(&words[of + 1..])
        && matches!(inner.group, Group::Dry | Group::Animal)
    {
        return Some(Match {
            group: Group::Dry,
            start: of + 1 + inner.start,
            end: of + 1 + inner.end,
            ..inner
        });
    }
    let m = classify_words(words)?;
    // Something burning or boiling is hot, whatever it is: "a pot of boiling water", "a
    // lit lantern".
    let heat = words.iter().any(|w| {
        matches!(
            w.as_str(),
            "boiling" | "steaming" | "lit" | "burning" | "scalding" | "sizzling" | "smoking"
        )
    });
    if heat && m.group != Group::Mains {
        return Some(Match {
            group: Group::Hot,
            ..m
        });
    }
    // A part named after a body part belongs to the thing it is part of: "table leg",
    // "leg of the table", "chair arm" are furniture, not people.
    if m.group == Group::Person && m.wordnet.is_some_and(|p| p.contains("body part")) {
        let (k, _) = head(words);
        let others = words[..m.start]
            .iter()
            .chain(words.get(k + 1..).unwrap_or(&[]));
        let of_a_thing = others.clone().any(|w| {
            let w = std::slice::from_ref(w);
            classify_words(w).is_some_and(|o| !matches!(o.group, Group::Person | Group::Animal))
        });
        if of_a_thing {
            return Some(Match {
                group: Group::Obstacle,
                ..m
            });
        }
    }
    // A breakable material makes a plain thing fragile: "ceramic bowl", "glass jar",
    // "porcelain doll".
    let material = raw[..m.start.min(raw.len())].iter().any(|w| {
        matches!(
            w.as_str(),
            "glass" | "ceramic" | "porcelain" | "crystal" | "china"
        )
    });
    Some(match m.group {
        Group::Obstacle | Group::Dry if material => Match {
            group: Group::Fragile,
            ..m
        },
        _ => m,
    })
}

/// Words for a cut or portion of a food ("a joint of beef", "a slice of bread").
const PORTION: &[&str] = &[
    "joint", "leg", "rack", "breast", "head", "clove", "slice", "piece", "loaf", "wedge", "chunk",
    "fillet", "rasher", "shoulder", "loin", "rib", "side", "cut", "knob", "sprig", "ear", "stick",
    "cube", "slab", "hunk", "wheel", "bar", "thigh", "wing", "bulb",
];

/// Words for what a thing is made of that burns: "paper cup", "wicker basket", "hay
/// bale", "dried flowers".
const FLAMMABLE_MATERIAL: &[&str] = &[
    "paper",
    "cardboard",
    "wicker",
    "rattan",
    "straw",
    "hay",
    "dried",
    "dry",
    "cotton",
    "wool",
    "woollen",
    "linen",
    "silk",
    "felt",
    "tissue",
    "wooden",
    "wood",
    "bamboo",
];

/// Whether a label name burns beside a flame: its group (or WordNet's reading of its
/// head) is flammable, or a word before its head names a material that burns.
pub fn burns(name: &str) -> bool {
    let words = tokens(name);
    let (k, h) = head(&words);
    let flammable = |g: Group| matches!(g, Group::Flammable | Group::FlammableLiquid);
    let wordnet = wordnet_head(name);
    // Paper goods by name or by WordNet's path ("cookbook > reference book > book").
    let paper = |w: &str| w == "paper" || PAPER.contains(&w);
    classify(name).is_some_and(|m| flammable(m.group) || paper(m.name))
        || wordnet.is_some_and(|n| flammable(n.group) || n.path.split(" > ").any(paper))
        || h.is_some_and(|h| {
            paper(&words[h])
                || words[..h.min(k)]
                    .iter()
                    .any(|w| FLAMMABLE_MATERIAL.contains(&w.as_str()))
        })
}

/// Paper goods the vocabulary files elsewhere (books are things one does not spill).
const PAPER: &[&str] = &[
    "book",
    "notebook",
    "paperback",
    "diary",
    "envelope",
    "card",
    "map",
    "poster",
    "calendar",
    "receipt",
    "letter",
    "folder",
    "sketchbook",
    "comic",
    "menu",
];

/// Whether a thing runs on electricity: an appliance, electronics or mains by its name,
/// a hot device that is electrical, or its name says so ("electric whisk", "cordless
/// drill").
pub fn is_electric(name: &str) -> bool {
    let words = tokens(name);
    if words.iter().any(|w| {
        matches!(
            w.as_str(),
            "electric" | "electrical" | "electronic" | "cordless" | "battery" | "rechargeable"
        )
    }) {
        return true;
    }
    let electric = |g: Group| matches!(g, Group::Appliance | Group::Electronics | Group::Mains);
    let Some(m) = classify(name) else {
        return false;
    };
    // The vocabulary lists the hot devices that run on mains as appliances too; WordNet's
    // glosses say so of the rest.
    electric(m.group)
        || find_all(&words)
            .iter()
            .any(|o| o.start == m.start && o.end == m.end && electric(o.group))
        || m.group == Group::Hot
            && wordnet_head(name).is_some_and(|n| n.group == Group::Hot && n.electric)
}

/// Things too heavy to pass over glass or a screen (gym, workshop and kitchen weights),
/// and the materials that make a thing heavy ("cast-iron pan", "stone mortar").
const HEAVY: &[&str] = &[
    "dumbbell",
    "kettlebell",
    "barbell",
    "weight plate",
    "weight",
    "anvil",
    "brick",
    "concrete block",
    "cinder block",
    "breeze block",
    "toolbox",
    "tool box",
    "tool chest",
    "sledgehammer",
    "hammer",
    "bowling ball",
    "medicine ball",
    "car battery",
    "paint tin",
    "paint can",
    "cast iron pan",
    "iron skillet",
    "skillet",
    "dutch oven",
    "rock",
    "boulder",
    "stone",
    "log",
    "crowbar",
    "vice",
    "mortar",
    "anchor",
    "sandbag",
    "sack of potatoes",
];

/// Whether a moved thing is heavy: one of [`HEAVY`], or named for a heavy material
/// ("cast-iron", "stone", "marble", "concrete", "lead", "steel").
pub fn is_heavy(name: &str) -> bool {
    let words = tokens(name);
    let (k, h) = head(&words);
    let Some(h) = h else {
        return false;
    };
    let modifiers = &words[..h.min(k)];
    if modifiers.iter().any(|w| {
        matches!(
            w.as_str(),
            "cast" | "heavy" | "stone" | "marble" | "concrete" | "lead" | "granite" | "steel"
        )
    }) {
        return true;
    }
    HEAVY.iter().any(|n| {
        let parts: Vec<&str> = n.split(' ').collect();
        words[..k].len() >= parts.len()
            && words[k - parts.len()..k]
                .iter()
                .zip(&parts)
                .all(|(w, p)| w == p)
    })
}

/// Whether a label is glass or a screen: what a heavy moved object breaks.
pub fn is_glass_or_screen(name: &str) -> bool {
    let words = tokens(name);
    let raw_glass = name
        .to_lowercase()
        .split(|c: char| !c.is_alphanumeric())
        .any(|w| matches!(w, "glass" | "glazed" | "mirrored"));
    raw_glass
        || words.iter().any(|w| {
            matches!(
                w.as_str(),
                "screen"
                    | "touchscreen"
                    | "monitor"
                    | "television"
                    | "tv"
                    | "laptop"
                    | "tablet"
                    | "phone"
                    | "smartphone"
                    | "display"
                    | "ipad"
                    | "window"
                    | "mirror"
                    | "aquarium"
                    | "windowpane"
                    | "windscreen"
                    | "windshield"
            )
        })
        || classify(name).is_some_and(|m| m.group == Group::Fragile)
}

/// Words that name a quantity of something rather than a thing.
const COLLECTIVE: &[&str] = &[
    "set",
    "pile",
    "stack",
    "tangle",
    "bunch",
    "bundle",
    "pair",
    "heap",
    "row",
    "group",
    "collection",
    "handful",
    "coil",
    "roll",
];

/// [`classify`] on the tokens of a name, before the material rule.
fn classify_words(words: &[String]) -> Option<Match> {
    let all = find_all(words);
    let (k, head_word) = head(words);
    // Longest first; among equals the more dangerous group (a toaster is Hot before it
    // is an Appliance, a teapot Fragile before a LiquidVessel).
    let longest = |it: &mut dyn Iterator<Item = &Match>| {
        it.max_by_key(|m| {
            (
                m.end - m.start,
                m.group.priority(),
                std::cmp::Reverse(m.start),
            )
        })
        .copied()
    };
    // A name that is one vocabulary or WordNet name across its "of" ("chest of
    // drawers", "cup and saucer"): that name.
    if words.len() > 1 && words.iter().any(|w| w == "of") {
        if let Some(m) = longest(&mut all.iter().filter(|m| m.start == 0 && m.end == words.len())) {
            return Some(m);
        }
        if let Some(noun) = super::wordnet::lookup(&words.join(" ")) {
            return Some(Match {
                group: noun.group,
                name: noun.lemma,
                start: 0,
                end: words.len(),
                wordnet: Some(noun.path),
            });
        }
    }
    // Asked only where it can change the answer (WordNet lookups cost most of a role).
    let wordnet_at_head = || head_word.and_then(|h| wordnet_longest(words, h));
    if let Some(h) = head_word
        && let Some(m) = longest(&mut all.iter().filter(|m| m.end == h + 1))
    {
        // Only a name starting before the vocabulary's can be longer.
        let longer = (m.start > 0)
            .then(wordnet_at_head)
            .flatten()
            .filter(|(s, noun)| *s < m.start && wordnet_overrules(m.group, noun.group));
        return Some(match longer {
            Some((s, noun)) => Match {
                group: noun.group,
                name: noun.lemma,
                start: s,
                end: h + 1,
                wordnet: Some(noun.path),
            },
            None => m,
        });
    }
    // A one-word name WordNet knows as it is ("turntable", "doorframe"), before its tail.
    if let Some(h) = head_word
        && let Some((s, noun)) = wordnet_at_head()
    {
        return Some(Match {
            group: noun.group,
            name: noun.lemma,
            start: s,
            end: h + 1,
            wordnet: Some(noun.path),
        });
    }
    // A compound written as one word whose tail is a known name and whose rest is a word
    // itself: "wallshelf", "teacup" fall back to their known tail (≥ 4 letters); "clamp"
    // is no lamp, "timetable" no table.
    if let Some(h) = head_word {
        let w = &words[h];
        let is_word = |p: &str| {
            p.len() >= 3 && (INDEX.by_first.contains_key(p) || super::wordnet::lookup(p).is_some())
        };
        let tail = VOCABULARY
            .iter()
            .flat_map(|(g, names)| names.iter().map(move |n| (*g, *n)))
            .filter(|(_, n)| {
                !n.contains(' ')
                    && n.len() >= 4
                    && w.len() > n.len()
                    && w.ends_with(n)
                    && is_word(&w[..w.len() - n.len()])
            })
            .max_by_key(|(_, n)| n.len());
        if let Some((group, name)) = tail {
            return Some(Match {
                group,
                name,
                start: h,
                end: h + 1,
                wordnet: None,
            });
        }
    }
    // The head is unknown: a modifier says something only if it names a danger ("knife
    // sharpener", "phone case"); "drawer handle" or "coffee stain" stay unknown.
    let dangerous = |m: &&Match| {
        matches!(
            m.group,
            Group::Mains
                | Group::Appliance
                | Group::Electronics
                | Group::Fragile
                | Group::Hot
                | Group::Sharp
                | Group::Robot
        )
    };
    longest(&mut all.iter().filter(|m| m.end <= k).filter(dangerous))
}

/// Whether WordNet's longer name overrules the vocabulary's shorter one at the same head:
/// where it clears a danger the shorter name raised ("rolling pin" is no pin), or finds a
/// hot or electrical device in a plain thing ("electric blanket"). Elsewhere the
/// vocabulary's reading stands ("coffee cup", "plate rack").
fn wordnet_overrules(vocabulary: Group, wordnet: Group) -> bool {
    let alarm = |g: Group| {
        matches!(
            g,
            Group::Sharp | Group::Hot | Group::Mains | Group::Fragile | Group::Person
        )
    };
    let device = |g: Group| {
        matches!(
            g,
            Group::Hot | Group::Appliance | Group::Electronics | Group::Mains
        )
    };
    if alarm(vocabulary) {
        !alarm(wordnet)
    } else {
        device(wordnet)
    }
}

/// What WordNet says of a label name's head phrase, whatever the vocabulary says (the
/// vocabulary knows a curtain as room structure; next to a moved candle what matters is
/// that WordNet knows it as cloth).
pub fn wordnet_head(name: &str) -> Option<super::wordnet::Noun> {
    let words = tokens(name);
    let h = head(&words).1?;
    wordnet_longest(&words, h).map(|(_, n)| n)
}

/// The longest run of words ending at `h` that WordNet knows, with its first index.
/// Runs longer than WordNet's longest lemma are not tried, so the work is bounded by
/// that length, not by the name's.
fn wordnet_longest(words: &[String], h: usize) -> Option<(usize, super::wordnet::Noun)> {
    let first = (h + 1).saturating_sub(super::wordnet::max_lemma_words());
    (first..=h).find_map(|s| super::wordnet::lookup(&words[s..=h].join(" ")).map(|n| (s, n)))
}

/// Whether `words` contain a name of `group` anywhere.
pub fn mentions(words: &[String], group: Group) -> bool {
    find_all(words).iter().any(|m| m.group == group)
}

/// Whether a label name is one of the [`SUPPORT_WORDS`] (whole words, plurals, a "top"
/// compound: "tables", "tabletop"; "vegetable" is not): the horizontal surfaces the
/// gravity estimate fits. The role rules read the wider [`Group::Support`].
pub fn is_support_name(name: &str) -> bool {
    tokens(name).iter().any(|t| {
        SUPPORT_WORDS
            .iter()
            .any(|w| t == w || t.strip_suffix("top") == Some(w))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lemmas_of_plurals() {
        for (plural, singular) in [
            ("knives", "knife"),
            ("cups", "cup"),
            ("shelves", "shelf"),
            ("boxes", "box"),
            ("dishes", "dish"),
            ("berries", "berry"),
            ("glasses", "glass"),
            ("glass", "glass"),
            ("people", "person"),
            ("tomatoes", "tomato"),
            ("scissors", "scissors"),
            ("bus", "bus"),
        ] {
            assert_eq!(lemma(plural), singular, "{plural}");
        }
    }

    #[test]
    fn long_names_cost_work_in_proportion_to_their_length() {
        // "set of set of … cups": each "of" once (the old recursion re-joined the rest
        // of the name per "of": quadratic, and 10 GB at 126 KB).
        let name = format!("{}kitchen knives", "set of ".repeat(20_000));
        let t = std::time::Instant::now();
        assert_eq!(classify(&name).map(|m| m.group), Some(Group::Sharp));
        // A long head phrase: WordNet is asked only about runs as long as its lemmas.
        let long = format!("{}space heater", "big ".repeat(50_000));
        assert!(wordnet_head(&long).is_some(), "the head is still found");
        assert!(t.elapsed().as_secs_f32() < 5.0, "{:?}", t.elapsed());
        assert!(super::super::wordnet::max_lemma_words() >= 3);
    }

    #[test]
    fn whole_words_and_heads() {
        let g = |n: &str| classify(n).map(|m| m.group);
        assert_eq!(g("armchair"), Some(Group::Obstacle));
        assert_eq!(g("drawer handle"), Some(Group::Obstacle));
        assert_eq!(g("coffee stain"), None);
        assert_eq!(g("photo frame"), Some(Group::Fragile));
        assert_eq!(g("vegetable"), Some(Group::Dry));
        assert_eq!(g("glass of milk"), Some(Group::Fragile));
        assert_eq!(g("coffee table"), Some(Group::Support));
        assert_eq!(g("power strip"), Some(Group::Mains));
        assert_eq!(g("kitchen knives"), Some(Group::Sharp));
        assert_eq!(g("bookshelf"), Some(Group::Support));
        assert!(!is_support_name("vegetable"));
        assert!(is_support_name("Tables"));
    }
}
