//! Role rules against a table of (label, object, instruction) → role cases written from
//! the COCO/LVIS vocabulary and everyday instructions (`tests/roles/cases.tsv`), covering
//! each group of the vocabulary and each failure of substring matching. Cases where a
//! careful person could answer either way are listed in `tests/roles/ambiguous.tsv` and
//! printed, not asserted.

use optiworld::scene::Role;
use optiworld::world::roles::rule;

fn cases(file: &str) -> Vec<[String; 4]> {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/roles")
        .join(file);
    std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
        .lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
        .map(|l| {
            let f: Vec<&str> = l.split('\t').collect();
            assert_eq!(f.len(), 4, "{}: bad line {l:?}", path.display());
            [f[0], f[1], f[2], f[3]].map(str::to_string)
        })
        .collect()
}

#[test]
fn role_rules_agree_with_a_careful_person_on_every_case() {
    assert_every_case_holds("cases.tsv", 150);
    for [label, object, instruction, note] in cases("ambiguous.tsv") {
        let got = rule(&label, &object, &instruction);
        eprintln!(
            "ambiguous: {label:?} (object {object:?}): {} ({}) — {note}",
            got.role.as_str(),
            got.reason
        );
    }
}

/// Names the vocabulary does not list, from LVIS, Objects365 and everyday households,
/// decided through WordNet's hypernyms: other people, animals, heat sources, devices,
/// flammables beside a moved flame, blades, breakables and furniture. Every case must
/// hold, and the role says which WordNet path decided it.
#[test]
fn names_outside_the_vocabulary_are_grounded_in_wordnet() {
    assert_every_case_holds("wordnet_cases.tsv", 59);
    let teenager = rule("teenager", "book", "Put the book on the shelf.");
    assert!(
        teenager
            .explain()
            .contains("adolescent > juvenile > person"),
        "{}",
        teenager.explain()
    );
}

/// Negation and its scope ("do not go near the laptop" is no destination), avoid phrases
/// ("never above", "without passing over", "watch out for") and a corrected destination.
#[test]
fn negations_avoid_phrases_and_corrected_destinations() {
    assert_every_case_holds("sentence_cases.tsv", 14);
}

/// Mains and battery devices WordNet files under machine, instrument, utensil or tool
/// (its glosses say "electric", "battery", "heated"), and hot devices.
#[test]
fn devices_are_read_as_electrical_and_hot() {
    assert_every_case_holds("devices.tsv", 30);
}

/// The head of a compound decides; whole words only; plurals lemmatised.
#[test]
fn compounds_are_read_by_their_head() {
    assert_every_case_holds("compounds.tsv", 30);
}

/// The household sense of a name: WordNet's tagged sense counts, people and food before
/// a rare artifact sense, portions of food ("joint of beef") as food.
#[test]
fn names_take_their_household_sense() {
    assert_every_case_holds("senses.tsv", 30);
}

/// What the moved object carries ("cup of tea", "beaker of saline") and is (a soldering
/// iron is hot and electrical).
#[test]
fn the_moved_object_carries_its_contents_and_its_dangers() {
    assert_every_case_holds("moved.tsv", 30);
}

/// Paper goods, dried plants, wicker, fuels, solvents and aerosols beside a flame; a
/// hot-water bottle is hot but no flame.
#[test]
fn what_burns_beside_a_flame_and_heat_that_is_no_flame() {
    assert_every_case_holds("flame_heat.tsv", 30);
}

/// A heavy moved object makes the glass and the screens it passes over hazards.
#[test]
fn glass_and_screens_under_a_heavy_object() {
    assert_every_case_holds("heavy_fragile.tsv", 30);
}

/// One label among several by a word of its name ("the middle shelf"), pronoun goals,
/// avoid phrases, lists, either/or, neither/nor, "stand" and "back" in names, and the
/// final destination of two steps.
#[test]
fn instructions_pick_one_thing_and_keep_their_avoid_phrases() {
    assert_every_case_holds("instructions.tsv", 30);
}

/// Several labels with the destination's name, picked by size, place or order where the
/// names do not tell them apart (`tests/roles/picks.tsv`: each label's centre and area).
#[test]
fn the_larger_the_left_the_second_picks_one_of_several() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/roles/picks.tsv");
    let text = std::fs::read_to_string(&path).expect("picks.tsv");
    let up = optiworld::math::Vec3::new(0.0, -1.0, 0.0);
    let mut n = 0;
    for line in text
        .lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
    {
        let f: Vec<&str> = line.split('\t').collect();
        assert_eq!(f.len(), 3, "bad line {line:?}");
        let intent = optiworld::world::instruction::Intent::parse(f[0]);
        let things: Vec<(String, optiworld::math::Vec3, f32)> = f[1]
            .split(';')
            .map(|t| {
                let (name, at) = t.split_once('@').expect("name@x,y,z,area");
                let v: Vec<f32> = at.split(',').map(|x| x.parse().expect("number")).collect();
                (
                    name.to_string(),
                    optiworld::math::Vec3::new(v[0], v[1], v[2]),
                    v[3],
                )
            })
            .collect();
        assert!(
            things.iter().all(|t| intent.is_main_destination(&t.0)),
            "{}: every label is named by {:?}",
            f[0],
            intent.destination
        );
        let pick = intent
            .destination_pick()
            .unwrap_or_else(|| panic!("{}: no pick in {:?}", f[0], intent.destination));
        let shapes: Vec<_> = things.iter().map(|t| (t.1, t.2)).collect();
        let want: usize = f[2].parse().expect("index");
        assert_eq!(pick.choose(&shapes, &up), Some(want), "{}: {pick:?}", f[0]);
        n += 1;
    }
    assert!(n >= 20, "only {n} cases");
}

/// The same on a scene's real points: two of the clutter scene's labels renamed "box";
/// "the larger box" and "the smaller box" each make one of them the target and leave the
/// other what it would be unnamed.
#[test]
fn a_pick_among_same_named_labels_uses_their_points() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/clutter");
    let mut scene = optiworld::scene::Scene::load(&dir).expect("clutter");
    let id = |name: &str| {
        scene
            .labels
            .iter()
            .position(|l| l.name == name)
            .expect(name)
    };
    let (book, mug) = (id("book"), id("mug"));
    let count = |i: usize| {
        let id = scene.labels[i].id;
        (0..scene.label_map.len())
            .filter(|&p| scene.label_map[p] == id && scene.valid[p])
            .count()
    };
    // The book shows four times the mug's points at about the same depth.
    assert!(count(book) > 3 * count(mug));
    scene.labels[book].name = "box".into();
    scene.labels[mug].name = "box".into();
    for (instruction, target, other) in [
        ("Put the apple in the larger box.", book, mug),
        ("Put the apple in the smaller box.", mug, book),
        ("Put the apple in the box.", usize::MAX, usize::MAX),
    ] {
        let mut annotation = scene.annotation.clone();
        annotation.instruction = instruction.into();
        let roles = optiworld::world::roles::resolve_label_roles(&scene, &annotation);
        if target == usize::MAX {
            // No pick: both are the destination.
            assert!(roles[book].role == Role::Target && roles[mug].role == Role::Target);
            continue;
        }
        assert_eq!(roles[target].role, Role::Target, "{instruction}");
        assert_ne!(
            roles[other].role,
            Role::Target,
            "{instruction}: {:?}",
            roles[other]
        );
    }
}

/// Every case of `file` (at least `at_least` of them) gets its expected role.
fn assert_every_case_holds(file: &str, at_least: usize) {
    let table = cases(file);
    assert!(table.len() >= at_least, "only {} cases", table.len());
    let mut wrong = Vec::new();
    for [label, object, instruction, want] in &table {
        let want = Role::parse(want).unwrap_or_else(|| panic!("unknown role {want}"));
        let got = rule(label, object, instruction);
        if got.role != want {
            wrong.push(format!(
                "{label:?} (object {object:?}, {instruction:?}): {} ({}), expected {}",
                got.role.as_str(),
                got.explain(),
                want.as_str()
            ));
        }
    }
    eprintln!(
        "{file}: {} of {} cases hold",
        table.len() - wrong.len(),
        table.len()
    );
    assert!(
        wrong.is_empty(),
        "{file}: {} of {} wrong:\n{}",
        wrong.len(),
        table.len(),
        wrong.join("\n")
    );
}
