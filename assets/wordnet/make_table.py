#!/usr/bin/env python3
"""Derives `nouns.tsv` from Princeton WordNet 3.0 (Debian: `apt-get install wordnet-base`,
files in /usr/share/wordnet): for every noun lemma, the planning group its sense for a
thing in a scene falls under, and the hypernym path that decided it.

The sense: among the lemma's senses for a thing in a scene (artifacts, living things and
body parts, food and substances; not places, acts or ideas), the one WordNet's sense-tagged
corpus saw most often (`cntlist.rev`: "granny" is a grandmother, "chicken" food); where
the counts tie (most lemmas are never tagged), a body part where that is the first sense
("hand"), else an artifact sense (scenes are mostly made things: "tumbler" is a glass
before it is a gymnast) that reaches a specific anchor before one that reaches only a
generic one ("monitor": the display, not the ironclad), else a food or substance sense
("remover": the solvent, not the removal man), else a living thing.

The gloss adds what the hypernyms miss: an artifact whose gloss (or its parent's) says
"electric", "electrically", "electronic", "battery" or "electricity" is electrical (an
electric sander, a hand blower); one whose gloss says "heated", "heating element",
"heatable" or "flame" is hot (a soldering iron, a blowtorch). A substance whose gloss
calls it a solution is a liquid (mouthwash). The fourth column says "electric" where the
gloss made a hot device electrical too. The group: the nearest anchor synset on
the sense's hypernym paths (breadth first; ties go to the more dangerous group). Lemmas
whose sense reaches no anchor, and named instances (Einstein, Paris), are left out.

Usage: make_table.py [WORDNET_DIR] > nouns.tsv
Output lines: lemma (lower case, words joined by spaces, hyphens as spaces) TAB group TAB path, e.g.
"teenager\tperson\tadolescent > juvenile > person".
"""
import sys

DIR = (sys.argv[1] if len(sys.argv) > 1 else "/usr/share/wordnet").rstrip("/") + "/"

# Anchors: (lemma, sense number from 0 in WordNet's order, group). Each is checked
# against its gloss's first words so a different WordNet version fails loudly.
ANCHORS = [
    ("person", 0, "person", "a human being"),
    ("body_part", 0, "person", "any part of an organism"),
    ("animal", 0, "animal", "a living organism"),
    ("heater", 0, "hot", "device that heats"),
    ("stove", 0, "hot", "a kitchen appliance used for cooking"),
    ("stove", 1, "hot", "any heating apparatus"),
    ("oven", 0, "hot", "kitchen appliance used for baking"),
    ("hot_plate", 0, "hot", "a portable electric appliance"),
    ("toaster", 1, "hot", "a kitchen appliance"),
    ("candle", 0, "hot", "stick of wax"),
    ("fireplace", 0, "hot", "an open recess"),
    ("lighter", 1, "hot", "a device for lighting"),
    ("burner", 0, "hot", "an apparatus for burning"),
    ("burner", 1, "hot", "the heating elements"),
    ("flatiron", 0, "hot", "an iron that was heated"),
    ("home_appliance", 0, "appliance", "an appliance that does"),
    ("electronic_equipment", 0, "electronics", "equipment that involves"),
    ("electronic_device", 0, "electronics", "a device that accomplishes"),
    ("computer", 0, "electronics", "a machine for performing"),
    ("radio_link", 0, "electronics", "a two-way radio"),
    ("battery", 1, "electronics", "a device that produces electricity"),
    ("wall_socket", 0, "mains", "receptacle providing"),
    ("cord", 2, "mains", "a light insulated conductor"),
    ("charger", 1, "mains", "a device for charging"),
    ("cutting_implement", 0, "sharp", "a tool used for cutting"),
    ("needle", 2, "sharp", "a sharp pointed implement"),
    ("knife", 1, "sharp", "a weapon with a handle and blade"),
    ("glassware", 0, "fragile", "an article of tableware made of glass"),
    ("glass", 1, "fragile", "a container for holding liquids while drinking"),
    ("crockery", 0, "fragile", "tableware"),
    ("ceramic_ware", 0, "fragile", ""),
    ("vase", 0, "fragile", "an open jar"),
    ("mirror", 0, "fragile", "polished surface"),
    ("light_bulb", 0, "fragile", "electric lamp"),
    ("figurine", 0, "fragile", "a small carved"),
    ("table", 1, "support", "a piece of furniture having a smooth flat top"),
    ("shelf", 0, "support", "a support that consists"),
    ("tray", 0, "support", "an open receptacle"),
    ("chopping_board", 0, "support", "a wooden board"),
    ("horizontal_surface", 0, "support", "a flat surface"),
    ("work_surface", 0, "support", ""),
    ("wall", 0, "background", "an architectural partition"),
    ("ceiling", 0, "background", "the overhead upper surface"),
    ("window", 0, "background", "a framework of wood"),
    ("door", 0, "background", "a swinging or sliding barrier"),
    ("building", 0, "background", "a structure that has a roof"),
    ("room", 0, "background", "an area within a building"),
    ("vessel", 2, "liquid vessel", "an object used as a container"),
    ("liquid", 0, "liquid", "a substance that is liquid"),
    ("beverage", 0, "liquid", "any liquid suitable"),
    ("plaything", 0, "dry", "an artifact designed to be played with"),
    ("fruit", 0, "dry", "the ripened reproductive body"),
    ("book", 1, "dry", "physical objects consisting of a number of pages"),
    ("fabric", 0, "flammable", "artifact made by weaving"),
    ("paper", 0, "flammable", "a material made of cellulose"),
    ("print_media", 0, "flammable", ""),
    ("table_linen", 0, "flammable", ""),
    ("bedclothes", 0, "flammable", "coverings that are used on a bed"),
    ("floor_cover", 0, "flammable", "a covering for a floor"),
    ("garment", 0, "flammable", "an article of clothing"),
    ("curtain", 0, "flammable", "hanging cloth"),
    ("blind", 2, "flammable", "a protective covering"),
    ("pillow", 0, "flammable", "a cushion"),
    ("cushion", 2, "flammable", "a soft bag"),
    ("fuel", 0, "flammable", "a substance that can be consumed"),
    ("solvent", 0, "flammable liquid", "a liquid substance capable of dissolving"),
    ("ethyl_alcohol", 0, "flammable liquid", "the intoxicating agent"),
    ("solution", 0, "liquid", "a homogeneous mixture"),
    ("food", 1, "dry", "any solid substance"),
    ("meat", 0, "dry", "the flesh of animals"),
    ("baked_goods", 0, "dry", "foods (like breads and cakes and pastries)"),
    ("produce", 0, "dry", "fresh fruits and vegetable grown for the market"),
    ("oil", 0, "flammable liquid", "a slippery or viscous liquid"),
    ("electrical_device", 0, "appliance", "a device that produces or is powered by electricity"),
    ("power_tool", 0, "appliance", "a tool driven by a motor"),
    ("wickerwork", 0, "flammable", "work made of interlaced"),
    ("straw", 0, "flammable", "plant fiber used e.g. for making baskets"),
    ("hay", 0, "flammable", "grass mowed and cured"),
    ("charcoal", 0, "flammable", "a carbonaceous material"),
    ("sawdust", 0, "flammable", "fine particles of wood"),
    ("potpourri", 2, "flammable", "a jar of mixed flower petals"),
    ("dispenser", 0, "flammable", "a container so designed"),
]

# Generic anchors: only where no anchor above is reached at any distance (a curtain is a
# furnishing one step before it is a covering of cloth).
GENERIC = [
    ("furniture", 0, "obstacle", "furnishings that make a room"),
    ("container", 0, "obstacle", "any object that can be used to hold"),
    ("artifact", 0, "obstacle", "a man-made object"),
]

# Ties (two anchors at the same distance): the more dangerous group wins, as in the
# project's vocabulary.
PRIORITY = ["mains", "hot", "sharp", "appliance", "electronics", "fragile", "person",
            "animal", "liquid vessel", "flammable liquid", "liquid", "flammable", "support",
            "obstacle", "background", "dry"]

ELECTRIC_WORDS = ("electric", "electrically", "electronic", "battery", "electricity",
                  "electrical")
HOT_WORDS = ("heated", "heating element", "heatable", "flame", "heats")
# Cooking words make an appliance hot ("a kitchen appliance for baking waffles"), not a
# utensil ("a turner ... for frying").
COOKING_WORDS = ("baking", "frying", "toasting", "grilling")


def says(gloss, words):
    """Whether the gloss's definition (before its examples) has one of `words`."""
    text = " " + gloss.split('"')[0].lower().replace(";", " ").replace(",", " ") + " "
    return any(f" {w} " in text or f" {w}s " in text for w in words)


def read_synsets():
    syn = {}
    for line in open(DIR + "data.noun", encoding="latin-1"):
        if line.startswith("  "):
            continue
        head, _, gloss = line.partition("|")
        t = head.split()
        off, wcnt = int(t[0]), int(t[3], 16)
        words = [t[4 + 2 * i].lower() for i in range(wcnt)]
        i = 4 + 2 * wcnt
        pcnt = int(t[i])
        i += 1
        hyper, instance = [], False
        for _ in range(pcnt):
            sym, o, pos = t[i], int(t[i + 1]), t[i + 2]
            i += 4
            if sym in ("@", "@i") and pos == "n":
                hyper.append(o)
                instance |= sym == "@i"
        syn[off] = (words, hyper, gloss.strip(), instance)
    return syn


def read_index():
    index = {}
    for line in open(DIR + "index.noun", encoding="latin-1"):
        if line.startswith("  "):
            continue
        t = line.split()
        pcnt = int(t[3])
        index[t[0]] = [int(x) for x in t[4 + pcnt + 2:]]
    return index


def read_counts():
    """Tagged counts per (lemma, synset offset), from `cntlist.rev`'s sense keys
    (`lemma%1:LEXFILE:LEXID::`, made from `data.noun`'s lexicographer file and lex ids)."""
    by_key = {}
    for line in open(DIR + "data.noun", encoding="latin-1"):
        if line.startswith("  "):
            continue
        t = line.split("|")[0].split()
        off, lexfile, wcnt = int(t[0]), int(t[1]), int(t[3], 16)
        for i in range(wcnt):
            word, lexid = t[4 + 2 * i].lower(), int(t[5 + 2 * i], 16)
            word = word.split("(")[0]
            by_key[f"{word}%1:{lexfile:02d}:{lexid:02d}::"] = off
    counts = {}
    for line in open(DIR + "cntlist.rev", encoding="latin-1"):
        key, _, n = line.split()
        if key in by_key:
            counts[(key.split("%")[0], by_key[key])] = int(n)
    return counts


def main():
    syn, index = read_synsets(), read_index()
    counts = read_counts()
    anchors, generic = {}, {}
    for table, rows in ((anchors, ANCHORS), (generic, GENERIC)):
        for lemma, k, group, gloss in rows:
            off = index[lemma][k]
            if not syn[off][2].startswith(gloss):
                sys.exit(f"anchor {lemma}#{k} is now {syn[off][2][:60]!r}")
            table[off] = group
    top = {name: index[name][0] for name in ("artifact", "organism", "body_part")}
    living = {top["organism"], top["body_part"]}

    def closure(off):
        """Hypernyms breadth first: (synset, distance, parent)."""
        seen, order, queue = {off: None}, [], [(off, 0)]
        while queue:
            o, d = queue.pop(0)
            order.append((o, d))
            for h in syn[o][1]:
                if h not in seen:
                    seen[h] = o
                    queue.append((h, d + 1))
        return order, seen

    top["physical"] = index["physical_entity"][0]
    matter = {index["food"][0], index["food"][1], index["substance"][0], index["matter"][0]}
    places = {index["location"][0], index["geological_formation"][0]}

    def kind(off, first):
        """0 artifact, 1 food or substance, 2 living thing or body part, None for what is
        not a thing in a scene."""
        ids = {o for o, _ in closure(off)[0]}
        if top["physical"] not in ids or ids & places:
            return None
        # An organ is never a label of a thing in a scene; a hand or a leg is a person's.
        if top["body_part"] in ids and index["external_body_part"][0] not in ids:
            return None
        if top["artifact"] in ids:
            return 0
        if ids & living:
            return 2
        if ids & matter:
            return 1
        return None

    def anchored(off):
        """The nearest anchor of a sense (breadth first, ties to the more dangerous),
        whether it is a specific one, and the parent map."""
        order, parent = closure(off)
        hits = [(d, PRIORITY.index(anchors[o]), o) for o, d in order if o in anchors]
        specific = bool(hits)
        hits = hits or [(d, 0, o) for o, d in order if o in generic]
        if not hits:
            return None, False, parent
        return min(hits)[2], specific, parent

    print("# Derived from Princeton WordNet 3.0 by assets/wordnet/make_table.py; see LICENSE.")
    # Words as the planner reads them: "walkie-talkie" is "walkie talkie"; the senses of
    # every spelling of a key together ("glass-cutter", "glass_cutter").
    spellings = {}
    for lemma in sorted(index):
        spellings.setdefault(lemma.replace("_", " ").replace("-", " "), []).append(lemma)
    for key in sorted(spellings):
        # Named instances (a person, a city) are never a label of a thing in a scene.
        senses, owner = [], {}
        for lemma in spellings[key]:
            for o in index[lemma]:
                if not syn[o][3] and o not in owner:
                    senses.append(o)
                    owner[o] = lemma
        if not senses:
            continue
        kinds = [(o, kind(o, o == senses[0])) for o in senses]
        things = [(o, k) for o, k in kinds if k is not None] or [(o, 2) for o in senses]
        ranked = []
        for rank, (o, k) in enumerate(things):
            anchor, specific, parent = anchored(o)
            if anchor is None and k == 1 and says(syn[o][2], ("solution", "liquid")):
                # A substance no anchor reaches that its gloss calls a liquid.
                anchor, specific, parent = o, True, {o: None}
                anchors.setdefault(o, "liquid")
            if anchor is None:
                continue
            count = counts.get((owner[o], o), 0)
            ranked.append(((-count, k, not specific, rank), o, anchor, parent))
        if not ranked:
            continue
        _, sense, anchor, parent = min(ranked)
        group = anchors.get(anchor) or generic[anchor]
        gloss = syn[sense][2]
        parent_gloss = " ".join(syn[h][2] for h in syn[sense][1])
        electric = says(gloss, ELECTRIC_WORDS) or says(parent_gloss, ELECTRIC_WORDS[:2])
        is_artifact = kind(sense, False) == 0
        flags = ""
        hot = says(gloss, HOT_WORDS) or (says(gloss, COOKING_WORDS) and "appliance" in gloss)
        if is_artifact and hot and group not in ("mains", "hot"):
            group, flags = "hot", "electric" if electric else ""
        elif is_artifact and electric and group in ("obstacle", "dry", "support",
                                                     "flammable", "background"):
            group = "appliance"
        elif group == "hot" and electric:
            flags = "electric"
        elif not is_artifact and group in ("obstacle", "dry") and says(gloss, ("solution",)):
            group = "liquid"
        chain, o = [], anchor
        while o is not None:
            chain.append(syn[o][0][0].replace("_", " "))
            o = parent[o]
        path = " > ".join(reversed(chain))
        print(f"{key}\t{group}\t{path}" + (f"\t{flags}" if flags else ""))


if __name__ == "__main__":
    main()
