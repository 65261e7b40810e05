//! The crate's module structure, read from its source: a module's dependencies are the
//! modules its `use` trees and `crate::`/`super::`/`self::` paths name (grouped imports,
//! `super::super::`, and re-exports followed to the module that defines the item).
//!
//! - Layering is one-way: scene inputs ← world state and fields ← planner ← editing,
//!   tracks, synthetic scenes ← exports ← the shells (editor, command line). A module
//!   may use its own layer and the ones below, never one above.
//! - No import circles: no module depends on itself through others (a folder's
//!   `mod.rs` re-exporting its children gathers them; that is not a dependency).
//!   Unit-test modules are left out of the circle check: a test may use its siblings.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// Layer of a top-level module of the library (`src/<name>` or `src/<name>.rs`).
fn layer(module: &str) -> Option<usize> {
    Some(match module {
        "math" | "scratch" | "paths" | "files" | "parallel" | "contain" | "invalid" | "http"
        | "wide" => 0,
        "scene" => 1,
        "world" => 2,
        "plan" => 3,
        "editing" | "tracks" | "synth" => 4,
        "export" => 5,
        "fuzzing" => 6,
        "app" | "cli" => 7,
        _ => return None,
    })
}

type Module = Vec<String>;

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).expect("read src").flatten() {
        let p = e.path();
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// The module a file under `src/` defines: `plan/astar/mod.rs` → [plan, astar].
fn module_of(rel: &Path) -> Module {
    let mut parts: Vec<String> = rel
        .iter()
        .map(|c| c.to_string_lossy().trim_end_matches(".rs").to_string())
        .collect();
    if matches!(
        parts.last().map(String::as_str),
        Some("mod" | "lib" | "main")
    ) {
        parts.pop();
    }
    parts
}

/// The code of a file with comments removed and every string and character literal
/// emptied (what a path inside a string or a comment says is not an import); with
/// `tests: false`, `#[cfg(test)]` items are removed too.
fn code_of(text: &str, tests: bool) -> String {
    let b = text.as_bytes();
    let mut out = String::with_capacity(text.len());
    let mut i = 0;
    while i < b.len() {
        let rest = &text[i..];
        if rest.starts_with("//") {
            i += rest.find('\n').unwrap_or(rest.len());
        } else if rest.starts_with("/*") {
            i += rest.find("*/").map_or(rest.len(), |e| e + 2);
        } else if rest.starts_with('"')
            || (rest.starts_with("r#") || rest.starts_with("r\""))
                && !text[..i].ends_with(|c: char| c.is_alphanumeric() || c == '_')
        {
            let hashes = rest[1..].chars().take_while(|&c| c == '#').count();
            let raw = rest.starts_with('r');
            let open = if raw { 2 + hashes } else { 1 };
            let close = format!("\"{}", "#".repeat(hashes));
            let mut j = i + open;
            while j < b.len() {
                if !raw && b[j] == b'\\' {
                    j += 2;
                } else if b[j..].starts_with(close.as_bytes()) {
                    j += close.len();
                    break;
                } else {
                    j += 1;
                }
            }
            out.push_str("\"\"");
            i = j;
        } else if let Some(after) = rest.strip_prefix('\'') {
            // A character literal ('a', '\n', '\u{..}'), else a lifetime.
            let first = after.chars().next().map_or(1, char::len_utf8);
            let lit = after
                .find('\'')
                .filter(|&e| e <= 10 && (e == first || after.starts_with('\\')));
            match lit {
                Some(e) => {
                    out.push_str("' '");
                    i += e + 2;
                }
                None => {
                    out.push('\'');
                    i += 1;
                }
            }
        } else {
            let c = rest.chars().next().expect("a char");
            out.push(c);
            i += c.len_utf8();
        }
    }
    if tests { out } else { without_test_items(&out) }
}

/// `code` without the items under `#[cfg(test)]` (to the end of their braces or `;`).
fn without_test_items(code: &str) -> String {
    let mut out = String::new();
    let mut rest = code;
    while let Some(at) = rest.find("#[cfg(test)]") {
        out.push_str(&rest[..at]);
        let item = &rest[at..];
        let mut depth = 0usize;
        let mut end = item.len();
        for (k, c) in item.char_indices() {
            match c {
                '{' => depth += 1,
                '}' => {
                    depth = depth.saturating_sub(1);
                    if depth == 0 {
                        end = k + 1;
                        break;
                    }
                }
                ';' if depth == 0 => {
                    end = k + 1;
                    break;
                }
                _ => {}
            }
        }
        rest = &item[end..];
    }
    out.push_str(rest);
    out
}

/// One `use` statement: whether it is `pub`, and the paths its tree names (a group
/// expanded, `self` in a group naming the group's base, `as` renames dropped).
struct Use {
    public: bool,
    paths: Vec<Vec<String>>,
}

fn expand_tree(prefix: &[String], tree: &str, out: &mut Vec<Vec<String>>) {
    let tree = tree.trim();
    if let Some(open) = tree.find('{') {
        let base: Vec<String> = tree[..open]
            .split("::")
            .map(str::trim)
            .filter(|s| !s.is_empty())
            .map(String::from)
            .collect();
        let mut pre = prefix.to_vec();
        pre.extend(base);
        let inner = &tree[open + 1..tree.rfind('}').unwrap_or(tree.len())];
        let mut depth = 0;
        let mut start = 0;
        for (k, c) in inner.char_indices() {
            match c {
                '{' => depth += 1,
                '}' => depth -= 1,
                ',' if depth == 0 => {
                    expand_tree(&pre, &inner[start..k], out);
                    start = k + 1;
                }
                _ => {}
            }
        }
        expand_tree(&pre, &inner[start..], out);
        return;
    }
    let tree = tree.split(" as ").next().unwrap_or("").trim();
    if tree.is_empty() {
        return;
    }
    let mut path = prefix.to_vec();
    for seg in tree.split("::").map(str::trim) {
        if seg == "self" && !path.is_empty() {
            continue;
        }
        path.push(seg.to_string());
    }
    out.push(path);
}

fn uses_in(code: &str) -> Vec<Use> {
    let mut uses = Vec::new();
    let bytes = code.as_bytes();
    for (at, _) in code.match_indices("use ") {
        if at > 0 && (bytes[at - 1].is_ascii_alphanumeric() || bytes[at - 1] == b'_') {
            continue;
        }
        let before = code[..at].trim_end();
        let public = before.ends_with("pub") || before.ends_with(')') && before.contains("pub(");
        let Some(end) = code[at..].find(';') else {
            continue;
        };
        let mut paths = Vec::new();
        expand_tree(&[], &code[at + 4..at + end], &mut paths);
        uses.push(Use { public, paths });
    }
    uses
}

/// `crate::a::b`, `super::x`, `self::y` paths outside `use` statements.
fn inline_paths(code: &str) -> Vec<Vec<String>> {
    let mut paths = Vec::new();
    let bytes = code.as_bytes();
    for start in ["crate::", "super::", "self::"] {
        for (at, _) in code.match_indices(start) {
            if at > 0
                && (bytes[at - 1].is_ascii_alphanumeric()
                    || bytes[at - 1] == b'_'
                    || bytes[at - 1] == b':')
            {
                continue;
            }
            let path: String = code[at..]
                .chars()
                .take_while(|c| c.is_ascii_alphanumeric() || *c == '_' || *c == ':')
                .collect();
            // `super::{a, b}` and `super::*` are a `use` tree's prefix: `uses_in` reads it.
            if path.ends_with("::") {
                continue;
            }
            paths.push(
                path.split("::")
                    .filter(|s| !s.is_empty())
                    .map(String::from)
                    .collect(),
            );
        }
    }
    paths
}

struct Crate {
    modules: BTreeSet<Module>,
    /// (module, name) → the path a `pub use` in the module gives it.
    reexports: BTreeMap<(Module, String), Vec<String>>,
}

impl Crate {
    /// The absolute path `path` names from inside `module` (None: another crate).
    fn absolute(&self, module: &Module, path: &[String]) -> Option<Vec<String>> {
        let first = path.first()?;
        let mut abs;
        let mut rest = path;
        match first.as_str() {
            "crate" => {
                abs = Vec::new();
                rest = &path[1..];
            }
            "super" | "self" => {
                abs = module.clone();
                while let Some(s) = rest.first() {
                    match s.as_str() {
                        "super" => {
                            abs.pop()?;
                        }
                        "self" => {}
                        _ => break,
                    }
                    rest = &rest[1..];
                }
            }
            // A child module named without `self::` (edition 2018 paths).
            name => {
                let mut child = module.clone();
                child.push(name.to_string());
                if !self.modules.contains(&child) {
                    return None;
                }
                abs = module.clone();
            }
        }
        abs.extend(rest.iter().cloned());
        Some(abs)
    }

    /// The module that defines what the absolute `path` names, following re-exports.
    fn defining_module(&self, path: &[String], hops: usize) -> Option<Module> {
        let module = (0..=path.len())
            .rev()
            .map(|k| path[..k].to_vec())
            .find(|m| self.modules.contains(m))?;
        if hops < 16
            && let Some(name) = path.get(module.len())
            && let Some(target) = self.reexports.get(&(module.clone(), name.clone()))
            && let Some(abs) = self.absolute(&module, target)
        {
            let mut abs = abs;
            abs.extend(path[module.len() + 1..].iter().cloned());
            if let Some(m) = self.defining_module(&abs, hops + 1) {
                return Some(m);
            }
        }
        Some(module)
    }
}

/// Every library module with its source, and the crate's re-exports.
fn read_crate() -> (Crate, Vec<(Module, PathBuf, String)>) {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    rust_files(&src, &mut files);
    files.sort();
    let mut sources = Vec::new();
    for file in files {
        let rel = file.strip_prefix(&src).expect("under src").to_path_buf();
        // The binary's root and its command line modules are a crate of their own.
        if rel == Path::new("main.rs") || rel.starts_with("cli") {
            continue;
        }
        let text = std::fs::read_to_string(&file).expect("read");
        sources.push((module_of(&rel), rel, text));
    }
    let modules = sources.iter().map(|(m, _, _)| m.clone()).collect();
    let mut krate = Crate {
        modules,
        reexports: BTreeMap::new(),
    };
    let mut reexports = BTreeMap::new();
    for (module, _, text) in &sources {
        for u in uses_in(&code_of(text, true)) {
            if !u.public {
                continue;
            }
            for p in u.paths {
                if let Some(name) = p.last().filter(|n| *n != "*") {
                    reexports.insert((module.clone(), name.clone()), p);
                }
            }
        }
    }
    krate.reexports = reexports;
    (krate, sources)
}

/// The modules `module` depends on, each with the first line of code that names it.
fn dependencies(
    krate: &Crate,
    module: &Module,
    text: &str,
    tests: bool,
) -> BTreeMap<Module, String> {
    let code = code_of(text, tests);
    let gathering = module.len() <= 1 || text.contains("\npub mod ") || text.contains("\nmod ");
    let mut paths = Vec::new();
    for u in uses_in(&code) {
        // A folder's root re-exporting its items gathers them.
        if u.public && gathering {
            continue;
        }
        paths.extend(u.paths);
    }
    paths.extend(inline_paths(&code));
    let mut deps = BTreeMap::new();
    for p in paths {
        let Some(abs) = krate.absolute(module, &p) else {
            continue;
        };
        let Some(target) = krate.defining_module(&abs, 0) else {
            continue;
        };
        if target != *module && !target.is_empty() {
            deps.entry(target).or_insert_with(|| p.join("::"));
        }
    }
    deps
}

#[test]
fn no_module_uses_a_layer_above_its_own() {
    let (krate, sources) = read_crate();
    let mut upward = Vec::new();
    let mut checked = 0;
    for (module, rel, text) in &sources {
        let Some(own) = module.first().and_then(|m| layer(m)) else {
            continue;
        };
        for (target, named) in dependencies(&krate, module, text, true) {
            checked += 1;
            if let Some(theirs) = target.first().and_then(|m| layer(m))
                && theirs > own
            {
                upward.push(format!("{}: uses {named}", rel.display()));
            }
        }
    }
    assert!(checked > 300, "the scan found only {checked} dependencies");
    assert!(upward.is_empty(), "upward imports:\n{}", upward.join("\n"));
}

#[test]
fn no_module_depends_on_itself_through_others() {
    let (krate, sources) = read_crate();
    let graph: BTreeMap<Module, BTreeMap<Module, String>> = sources
        .iter()
        .map(|(m, _, text)| (m.clone(), dependencies(&krate, m, text, false)))
        .collect();
    let circles = strongly_connected(&graph);
    let described: Vec<String> = circles
        .iter()
        .map(|c| {
            let mut lines = Vec::new();
            for m in c {
                for (t, named) in &graph[m] {
                    if c.contains(t) {
                        lines.push(format!("  {} → {} ({named})", m.join("/"), t.join("/")));
                    }
                }
            }
            lines.join("\n")
        })
        .collect();
    assert!(
        circles.is_empty(),
        "import circles:\n{}",
        described.join("\n\n")
    );
    assert!(graph.values().map(BTreeMap::len).sum::<usize>() > 300);
}

/// The graph's strongly connected components of more than one module (Tarjan).
fn strongly_connected(graph: &BTreeMap<Module, BTreeMap<Module, String>>) -> Vec<Vec<Module>> {
    struct State<'g> {
        graph: &'g BTreeMap<Module, BTreeMap<Module, String>>,
        index: BTreeMap<&'g Module, (usize, usize)>,
        stack: Vec<&'g Module>,
        on_stack: BTreeSet<&'g Module>,
        next: usize,
        out: Vec<Vec<Module>>,
    }
    fn visit<'g>(s: &mut State<'g>, v: &'g Module) {
        s.index.insert(v, (s.next, s.next));
        s.next += 1;
        s.stack.push(v);
        s.on_stack.insert(v);
        let graph = s.graph;
        for w in graph[v].keys().filter(|w| graph.contains_key(*w)) {
            let (w, _) = graph.get_key_value(w).expect("a module");
            if !s.index.contains_key(w) {
                visit(s, w);
                let low = s.index[w].1.min(s.index[v].1);
                s.index.get_mut(v).expect("visited").1 = low;
            } else if s.on_stack.contains(w) {
                let low = s.index[w].0.min(s.index[v].1);
                s.index.get_mut(v).expect("visited").1 = low;
            }
        }
        if s.index[v].0 == s.index[v].1 {
            let mut component = Vec::new();
            while let Some(w) = s.stack.pop() {
                s.on_stack.remove(w);
                component.push(w.clone());
                if w == v {
                    break;
                }
            }
            if component.len() > 1 {
                component.sort();
                s.out.push(component);
            }
        }
    }
    let mut s = State {
        graph,
        index: BTreeMap::new(),
        stack: Vec::new(),
        on_stack: BTreeSet::new(),
        next: 0,
        out: Vec::new(),
    };
    for v in graph.keys() {
        if !s.index.contains_key(v) {
            visit(&mut s, v);
        }
    }
    s.out
}

#[test]
fn the_reader_sees_grouped_imports_strings_and_re_exports() {
    let code = code_of(
        "use crate::{world::{Grid, grid::Lane}, scene as s};\n\
         let u = \"http://example.com/crate::app\"; // crate::app in a comment\n\
         let v = super::super::plan::Planner::new();\n\
         let w = \"… naïve \\\" crate::app\"; let c = 'é';\n\
         use super::{cloud, tools};\n",
        true,
    );
    let uses = uses_in(&code);
    assert_eq!(
        uses[0].paths,
        [
            vec!["crate", "world", "Grid"],
            vec!["crate", "world", "grid", "Lane"],
            vec!["crate", "scene"],
        ]
    );
    let inline = inline_paths(&code);
    assert!(
        inline.contains(
            &["super", "super", "plan", "Planner", "new"]
                .map(String::from)
                .to_vec()
        )
    );
    assert!(
        inline.iter().all(|p| !p.contains(&"app".to_string())),
        "a path inside a string or a comment is no import: {inline:?}"
    );
    // A grouped import's prefix is not a path of its own (`super` alone: the parent).
    assert!(
        inline.iter().all(|p| p != &["super".to_string()]),
        "{inline:?}"
    );
    assert!(uses_in(&code).iter().any(|u| {
        u.paths
            .contains(&["super", "tools"].map(String::from).to_vec())
    }));
    let (krate, _) = read_crate();
    // `crate::Plan` is the root's re-export of the plan file's type.
    let abs = krate
        .absolute(&vec!["app".to_string()], &["crate".into(), "Plan".into()])
        .expect("a crate path");
    assert_eq!(
        krate.defining_module(&abs, 0),
        Some(vec!["plan".to_string(), "plan_file".to_string()])
    );
    // `super::super::` from a module two folders down.
    let deep = vec!["app".to_string(), "ui".to_string(), "overlays".to_string()];
    let abs = krate
        .absolute(&deep, &["super".into(), "super".into(), "state".into()])
        .expect("a crate path");
    assert_eq!(abs, ["app", "state"]);
}
