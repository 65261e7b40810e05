//! Names outside the vocabulary, grounded in Princeton WordNet 3.0: a table derived by
//! `assets/wordnet/make_table.py` (one noun lemma per line with its planning group and
//! the hypernym path that decided it: "teenager → adolescent > juvenile > person"),
//! compiled in, so it works offline on a fresh machine. The vocabulary stays first (its
//! names override WordNet's senses where they mislead); WordNet answers for the rest.
//! Licence: `assets/wordnet/LICENSE`.

use std::collections::HashMap;
use std::sync::OnceLock;

use super::groups::Group;

/// `lemma TAB group TAB path [TAB electric]` lines, `#` comments.
const TABLE: &str = include_str!("../../assets/wordnet/nouns.tsv");

/// What WordNet says of a noun.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Noun {
    /// The lemma as WordNet writes it (words separated by spaces).
    pub lemma: &'static str,
    pub group: Group,
    /// The hypernyms from the lemma's sense to the synset that gave the group.
    pub path: &'static str,
    /// Whether its gloss makes a hot device electrical too (a hot plate, an electric
    /// blanket).
    pub electric: bool,
}

fn group_named(name: &str) -> Option<Group> {
    Some(match name {
        "mains" => Group::Mains,
        "appliance" => Group::Appliance,
        "electronics" => Group::Electronics,
        "fragile" => Group::Fragile,
        "hot" => Group::Hot,
        "sharp" => Group::Sharp,
        "person" => Group::Person,
        "animal" => Group::Animal,
        "support" => Group::Support,
        "background" => Group::Background,
        "obstacle" => Group::Obstacle,
        "liquid" => Group::Liquid,
        "liquid vessel" => Group::LiquidVessel,
        "dry" => Group::Dry,
        "flammable" => Group::Flammable,
        "flammable liquid" => Group::FlammableLiquid,
        _ => return None,
    })
}

fn table() -> &'static HashMap<&'static str, Noun> {
    static NOUNS: OnceLock<HashMap<&'static str, Noun>> = OnceLock::new();
    NOUNS.get_or_init(|| {
        TABLE
            .lines()
            .filter(|l| !l.starts_with('#'))
            .filter_map(|l| {
                let mut f = l.split('\t');
                let (lemma, group, path) = (f.next()?, f.next()?, f.next()?);
                let noun = Noun {
                    lemma,
                    group: group_named(group)?,
                    path,
                    electric: f.next() == Some("electric"),
                };
                Some((lemma, noun))
            })
            .collect()
    })
}

/// Every lemma of the table, in its order (for benchmarks and tests).
pub fn lemmas() -> impl Iterator<Item = &'static str> {
    TABLE
        .lines()
        .filter(|l| !l.starts_with('#'))
        .filter_map(|l| l.split('\t').next())
}

/// The most words any lemma of the table has ("chest of drawers" has 3).
pub fn max_lemma_words() -> usize {
    static MAX: OnceLock<usize> = OnceLock::new();
    *MAX.get_or_init(|| {
        table()
            .keys()
            .map(|k| k.split(' ').count())
            .max()
            .unwrap_or(1)
    })
}

/// The noun `words` name (lower case, singular, separated by spaces), if WordNet knows it
/// as a thing in a scene.
pub fn lookup(words: &str) -> Option<Noun> {
    table().get(words).copied()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_line_of_the_table_reads() {
        let lines = TABLE.lines().filter(|l| !l.starts_with('#')).count();
        assert_eq!(table().len(), lines);
        assert!(lines > 30_000, "{lines}");
    }

    #[test]
    fn nouns_get_their_groups_through_their_hypernyms() {
        for (name, group, via) in [
            ("teenager", Group::Person, "juvenile"),
            ("nurse", Group::Person, "health professional"),
            ("pigeon", Group::Animal, "bird"),
            ("space heater", Group::Hot, "heater"),
            ("couch", Group::Obstacle, "sofa"),
            ("tumbler", Group::Fragile, "glass"),
            ("drape", Group::Flammable, "curtain"),
            ("hand", Group::Person, "body part"),
        ] {
            let n = lookup(name).unwrap_or_else(|| panic!("{name}"));
            assert_eq!(n.group, group, "{name}: {}", n.path);
            assert!(n.path.contains(via), "{name}: {}", n.path);
        }
        // Named instances are not things in a scene.
        assert_eq!(lookup("aristotle"), None);
        assert_eq!(lookup("london"), None);
    }
}
