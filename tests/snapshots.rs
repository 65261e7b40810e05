//! Snapshot tests: every subcommand's `--help` text, and the teaser's `plan.json` with
//! its timings zeroed. A difference fails with the changed lines; after an intended
//! change run `OPTIWORLD_UPDATE_SNAPSHOTS=1 cargo test --release --test snapshots` and
//! review the diff of `tests/snapshots/`.

mod common;

use std::path::PathBuf;

/// Every subcommand, nested ones as their words.
const SUBCOMMANDS: [&[&str]; 19] = [
    &["inspect"],
    &["synth"],
    &["import"],
    &["plan"],
    &["bench"],
    &["counterfactual"],
    &["edit-video"],
    &["evaluate"],
    &["evaluate-bench"],
    &["dataset"],
    &["dataset", "cases"],
    &["dataset", "run"],
    &["dataset", "merge"],
    &["dataset", "status"],
    &["export"],
    &["export", "das"],
    &["export", "das-dataset"],
    &["view"],
    &["headless"],
];

fn snapshot_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/snapshots")
}

fn updating() -> bool {
    std::env::var_os("OPTIWORLD_UPDATE_SNAPSHOTS").is_some()
}

/// Compares `got` with the snapshot `name`, line by line (or writes it when updating).
fn check_text(name: &str, got: &str) {
    let path = snapshot_dir().join(name);
    if updating() {
        std::fs::create_dir_all(path.parent().expect("parent")).expect("mkdir");
        std::fs::write(&path, got).expect("write snapshot");
        return;
    }
    let want = std::fs::read_to_string(&path).unwrap_or_else(|e| {
        panic!(
            "{}: {e} (run with OPTIWORLD_UPDATE_SNAPSHOTS=1)",
            path.display()
        )
    });
    if want != got {
        let changed: Vec<String> = want
            .lines()
            .zip(got.lines())
            .enumerate()
            .filter(|(_, (a, b))| a != b)
            .take(8)
            .map(|(i, (a, b))| format!("line {}:\n  was: {a}\n  now: {b}", i + 1))
            .collect();
        panic!(
            "{name} changed ({} → {} lines):\n{}",
            want.lines().count(),
            got.lines().count(),
            changed.join("\n")
        );
    }
}

#[test]
fn every_subcommand_help_matches_its_snapshot() {
    let (ok, top, err) = common::run(&["--help"]);
    assert!(ok, "{err}");
    check_text("help/optiworld.txt", &top);
    for words in SUBCOMMANDS {
        let args: Vec<&str> = words.iter().copied().chain(["--help"]).collect();
        let (ok, out, err) = common::run(&args);
        assert!(ok, "{words:?} --help: {err}");
        check_text(&format!("help/{}.txt", words.join("-")), &out);
        // Every top-level subcommand is listed in the top-level help.
        assert!(
            top.contains(words[0]),
            "{} missing from optiworld --help",
            words[0]
        );
    }
}

/// The numbers of a plan.json, with paths to them, timings zeroed.
fn numbers(v: &serde_json::Value, at: String, out: &mut Vec<(String, f64)>) {
    match v {
        serde_json::Value::Number(n) => out.push((at, n.as_f64().unwrap_or(f64::NAN))),
        serde_json::Value::Array(a) => {
            for (i, x) in a.iter().enumerate() {
                numbers(x, format!("{at}[{i}]"), out);
            }
        }
        serde_json::Value::Object(o) => {
            for (k, x) in o {
                if k != "timing_ms" {
                    numbers(x, format!("{at}.{k}"), out);
                }
            }
        }
        _ => {}
    }
}

#[test]
fn teaser_plan_matches_its_snapshot() {
    let dir = optiworld::scratch::tempdir().expect("tmp");
    let out = dir.path().join("plan.json");
    let scene = common::scenes().join("teaser");
    let (ok, _, err) = common::run(&[
        "plan",
        scene.to_str().expect("utf-8"),
        "--out",
        out.to_str().expect("utf-8"),
    ]);
    assert!(ok, "{err}");
    let mut plan: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&out).expect("read")).expect("json");
    plan["timing_ms"] = serde_json::json!({});
    let got = serde_json::to_string_pretty(&plan).expect("json");
    let path = snapshot_dir().join("teaser.plan.json");
    if updating() {
        std::fs::create_dir_all(snapshot_dir()).expect("mkdir");
        std::fs::write(&path, &got).expect("write");
        return;
    }
    let want: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&path).expect("snapshot")).expect("json");
    // Structure and strings exactly; numbers to 1e-4 relative (libm's expf differs in
    // the last bits between CPUs with and without FMA).
    let strip = |v: &serde_json::Value| {
        let mut t = v.to_string();
        t.retain(|c| !c.is_ascii_digit() && c != '.' && c != '-' && c != 'e' && c != '+');
        t
    };
    assert_eq!(strip(&want), strip(&plan), "plan.json structure changed");
    let (mut a, mut b) = (Vec::new(), Vec::new());
    numbers(&want, String::new(), &mut a);
    numbers(&plan, String::new(), &mut b);
    assert_eq!(a.len(), b.len());
    for ((path, x), (_, y)) in a.iter().zip(&b) {
        assert!(
            (x - y).abs() <= 1e-4 * x.abs().max(y.abs()).max(1e-3),
            "{path}: snapshot {x}, now {y}"
        );
    }
}
