//! Function length, read from the source: every function of `src/` is at most
//! [`MAX_LINES`] lines (signature to closing brace, as rustfmt lays it out).

use std::path::{Path, PathBuf};

const MAX_LINES: usize = 120;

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

/// The name of the function a line declares (`pub(crate) const fn name(`…), if it does
/// and has a body.
fn declared(line: &str) -> Option<&str> {
    let mut rest = line.trim_start();
    for prefix in [
        "pub(crate) ",
        "pub(super) ",
        "pub ",
        "const ",
        "async ",
        "unsafe ",
    ] {
        rest = rest.strip_prefix(prefix).unwrap_or(rest);
    }
    let rest = rest.strip_prefix("fn ")?;
    let end = rest.find(|c: char| !(c.is_alphanumeric() || c == '_'))?;
    (!line.trim_end().ends_with(';')).then_some(&rest[..end])
}

/// Every function of `text` as (name, lines): from its declaration to the first line
/// that is a `}` at the declaration's indentation (rustfmt's layout).
fn functions(text: &str) -> Vec<(String, usize)> {
    let lines: Vec<&str> = text.lines().collect();
    let mut out = Vec::new();
    for (i, line) in lines.iter().enumerate() {
        let Some(name) = declared(line) else {
            continue;
        };
        if line.trim_end().ends_with('}') {
            out.push((name.to_string(), 1));
            continue;
        }
        let indent = line.len() - line.trim_start().len();
        let close = format!("{}}}", " ".repeat(indent));
        if let Some(k) = lines[i..]
            .iter()
            .position(|l| l.starts_with(&close) && l.len() - l.trim_start().len() == indent)
        {
            out.push((name.to_string(), k + 1));
        }
    }
    out
}

#[test]
fn no_function_is_longer_than_the_limit() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut files = Vec::new();
    rust_files(&root.join("src"), &mut files);
    files.sort();
    let mut problems = Vec::new();
    for file in &files {
        let rel = file
            .strip_prefix(root)
            .expect("in the crate")
            .to_string_lossy()
            .replace('\\', "/");
        let text = std::fs::read_to_string(file).expect("read");
        for (name, n) in functions(&text) {
            if n > MAX_LINES {
                problems.push(format!("{rel}: {name} is {n} lines (at most {MAX_LINES})"));
            }
        }
    }
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}

/// The reader itself: a long function is found with its length, a declaration without a
/// body is not a function, and nested functions count inside their parent.
#[test]
fn the_reader_measures_functions_as_rustfmt_lays_them_out() {
    let text = "fn a() {\n    let x = 1;\n}\n\npub(crate) fn b(x: u8) -> u8 {\n    fn inner() {}\n    x\n}\ntrait T {\n    fn c(&self);\n}\n";
    assert_eq!(
        functions(text),
        vec![("a".into(), 3), ("b".into(), 4), ("inner".into(), 1)]
    );
}
