//! Snapshot tests: every subcommand's `--help` text, and the teaser's `plan.json` with
//! its timings zeroed. A difference fails with the changed lines; after an intended
//! change run `OPTIWORLD_UPDATE_SNAPSHOTS=1 cargo test --release --test snapshots` and
//! review the diff of `tests/snapshots/`.

mod common;

use std::path::PathBuf;

/// Every subcommand, nested ones as their words.
/// The subcommands `--help` output lists under "Commands:" (clap's layout), but `help`.
fn listed(help: &str) -> Vec<String> {
    help.lines()
        .skip_while(|l| l.trim() != "Commands:")
        .skip(1)
        .take_while(|l| !l.trim().is_empty())
        .filter_map(|l| l.split_whitespace().next())
        .filter(|c| *c != "help")
        .map(str::to_string)
        .collect()
}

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
    // Every subcommand clap lists, and theirs, one level down: a new one needs its
    // snapshot, a removed one leaves a snapshot nothing checks.
    let mut commands: Vec<Vec<String>> = listed(&top).into_iter().map(|c| vec![c]).collect();
    assert!(commands.len() >= 10, "{top}");
    let mut checked = vec!["optiworld.txt".to_string()];
    let mut i = 0;
    while i < commands.len() {
        let words = commands[i].clone();
        let args: Vec<&str> = words.iter().map(String::as_str).chain(["--help"]).collect();
        let (ok, out, err) = common::run(&args);
        assert!(ok, "{words:?} --help: {err}");
        let name = format!("{}.txt", words.join("-"));
        check_text(&format!("help/{name}"), &out);
        checked.push(name);
        if words.len() == 1 {
            commands.extend(listed(&out).into_iter().map(|c| vec![words[0].clone(), c]));
        }
        i += 1;
    }
    let mut stored: Vec<String> = std::fs::read_dir(snapshot_dir().join("help"))
        .expect("help snapshots")
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    stored.sort();
    checked.sort();
    assert_eq!(
        stored, checked,
        "help snapshots without a subcommand, or the reverse"
    );
}

/// `v` with every number replaced by 0: its structure, keys and strings, exactly.
fn shape(v: &serde_json::Value) -> serde_json::Value {
    match v {
        serde_json::Value::Number(_) => serde_json::json!(0),
        serde_json::Value::Array(a) => a.iter().map(shape).collect(),
        serde_json::Value::Object(o) => o.iter().map(|(k, x)| (k.clone(), shape(x))).collect(),
        other => other.clone(),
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
    assert_eq!(
        shape(&want),
        shape(&plan),
        "plan.json structure or strings changed"
    );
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

/// The weights table (`optiworld weights`): every name, default, unit and range, as the
/// one table of the planner's parameters gives them.
#[test]
fn weights_table_matches_its_snapshot() {
    let (ok, out, err) = common::run(&["weights"]);
    assert!(ok, "{err}");
    check_text("weights.md", &out);
}
