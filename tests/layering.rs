//! The crate's layering is one-way: scene inputs ← world state and fields ← planner ←
//! editing, tracks, synthetic scenes ← exports ← the shells (editor, command line). A
//! module may use its own layer and the ones below, never one above. This reads every
//! source file's `crate::` paths (code, not comments) and fails on an upward one.

use std::path::{Path, PathBuf};

/// Layer of a top-level module of the library (`src/<name>` or `src/<name>.rs`).
fn layer(module: &str) -> Option<usize> {
    Some(match module {
        "math" | "scratch" | "paths" | "files" | "parallel" => 0,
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

#[test]
fn no_module_uses_a_layer_above_its_own() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    rust_files(&src, &mut files);
    let mut upward = Vec::new();
    let mut checked = 0;
    for file in &files {
        let rel = file.strip_prefix(&src).expect("under src");
        let top = rel
            .components()
            .next()
            .and_then(|c| c.as_os_str().to_str())
            .map(|s| s.trim_end_matches(".rs").to_string())
            .unwrap_or_default();
        let Some(own) = layer(&top) else { continue };
        let text = std::fs::read_to_string(file).expect("read");
        for (n, line) in text.lines().enumerate() {
            let code = line.split("//").next().unwrap_or("");
            for (at, _) in code.match_indices("crate::") {
                let used: String = code[at + 7..]
                    .chars()
                    .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
                    .collect();
                checked += 1;
                if let Some(theirs) = layer(&used)
                    && theirs > own
                {
                    upward.push(format!(
                        "{}:{}: {top} uses crate::{used}",
                        rel.display(),
                        n + 1
                    ));
                }
            }
        }
    }
    assert!(checked > 100, "the scan found only {checked} crate paths");
    assert!(upward.is_empty(), "upward imports:\n{}", upward.join("\n"));
}
