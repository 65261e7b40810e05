//! Nothing annotated is lost: `kill -9` of the (headless) editor in the middle of saves
//! and autosaves leaves an annotation and an autosave that load; a save never replaces
//! what another editor wrote since the file was opened.

mod common;

use std::path::Path;
use std::time::{Duration, Instant, SystemTime};

use common::{copy_dir, scenes};
use optiworld::scene::{Annotation, HazardStroke, Role};

/// A teaser copy whose annotation is large (~thousands of strokes, several MB of JSON),
/// so a save takes long enough for a kill to land inside it.
fn big_scene(root: &Path) -> std::path::PathBuf {
    let scene = root.join("teaser");
    copy_dir(&scenes().join("teaser"), &scene);
    let path = scene.join("annotation.json");
    let mut a = Annotation::load(&path).expect("annotation");
    // Strokes over one small patch near the image corner (little effect on the plan).
    for s in 0..1500u32 {
        a.hazard_strokes.push(HazardStroke {
            role: Role::SafetyHazard,
            risk: 0.5,
            erase: s % 2 == 1,
            pixels: (0..300).map(|i| (i % 20) + 480 * (i / 20)).collect(),
        });
    }
    a.save(&path).expect("save big annotation");
    scene
}

fn modified(p: &Path) -> Option<SystemTime> {
    std::fs::metadata(p).and_then(|m| m.modified()).ok()
}

#[cfg(unix)]
#[test]
fn kill_9_during_saves_and_autosaves_never_leaves_an_unloadable_annotation() {
    let dir = optiworld::scratch::tempdir().expect("tmp");
    let scene = big_scene(dir.path());
    let ann = scene.join("annotation.json");
    let auto = optiworld::editing::annotation_file::autosave_path(&ann);
    let size = std::fs::metadata(&ann).expect("meta").len();
    assert!(size > 2_000_000, "annotation only {size} bytes");

    // Alternating edits, saves and autosaves, far more than a trial lasts.
    let mut steps = Vec::new();
    for i in 0..400 {
        steps.push(serde_json::json!({ "set": { "safe": 1.0 + 0.001 * i as f32 } }));
        steps.push(serde_json::json!("save"));
        steps.push(serde_json::json!({ "set": { "dyn": 0.5 + 0.001 * i as f32 } }));
        steps.push(serde_json::json!("autosave"));
    }
    steps.push(serde_json::json!("quit"));
    let script = dir.path().join("script.json");
    let body = serde_json::json!({ "size": [320, 240], "timeout_s": 120, "steps": steps });
    std::fs::write(&script, body.to_string()).expect("script");

    // Trials until three kills have landed inside a write (a temporary file left
    // behind), at most 24: a test whose kills all missed the writes would test nothing.
    let mut torn_writes_interrupted = 0;
    let mut trials = 0;
    for trial in 0..24u64 {
        if torn_writes_interrupted >= 3 {
            break;
        }
        trials += 1;
        let before = modified(&ann);
        let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_optiworld"))
            .args(["headless", scene.to_str().expect("utf8"), "--script"])
            .arg(&script)
            .arg("--out")
            .arg(dir.path().join("out"))
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null())
            .spawn()
            .expect("spawn headless editor");
        // Wait until saves are happening, then kill at a different moment each trial.
        let start = Instant::now();
        while modified(&ann) == before && start.elapsed() < Duration::from_secs(120) {
            if let Ok(Some(status)) = child.try_wait() {
                panic!("editor exited before saving: {status}");
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        assert_ne!(
            modified(&ann),
            before,
            "trial {trial}: no save within 120 s"
        );
        // Odd trials kill at moments spread over a save's length (~tens of ms), not in
        // step with it; even ones the moment a temporary file shows a write under way
        // (on a busy machine timed kills alone can all miss the writes).
        if trial % 2 == 1 {
            std::thread::sleep(Duration::from_millis(20 + (trial * 37) % 150));
        } else {
            let watch = Instant::now();
            while watch.elapsed() < Duration::from_secs(5) && !writing(&scene) {
                std::thread::sleep(Duration::from_micros(200));
            }
        }
        child.kill().expect("kill -9");
        child.wait().expect("reap");

        let loaded = Annotation::load(&ann)
            .unwrap_or_else(|e| panic!("trial {trial}: annotation unloadable after kill: {e}"));
        assert_eq!(loaded.hazard_strokes.len(), 1500, "trial {trial}");
        if auto.exists() {
            let text = std::fs::read_to_string(&auto).expect("autosave");
            let a: Annotation = serde_json::from_str(&text)
                .unwrap_or_else(|e| panic!("trial {trial}: autosave torn after kill: {e}"));
            a.validate().expect("autosave valid");
        }
        // A leftover temporary file means the kill landed inside a write.
        for e in std::fs::read_dir(&scene).expect("read_dir").flatten() {
            let name = e.file_name().to_string_lossy().into_owned();
            if name.contains(".tmp") {
                torn_writes_interrupted += 1;
                std::fs::remove_file(e.path()).expect("rm tmp");
            }
        }
    }
    eprintln!("kills that landed inside a write: {torn_writes_interrupted} of {trials}");
    assert!(
        torn_writes_interrupted >= 1,
        "no kill of {trials} landed inside a write: the test did not test the writes"
    );
}

/// A headless save refuses to overwrite an annotation changed on disk after the editor
/// opened it, fails the script with a message naming the file, and leaves the other
/// writer's content in place.
#[test]
fn a_save_over_a_file_changed_by_someone_else_is_refused() {
    let dir = optiworld::scratch::tempdir().expect("tmp");
    let scene = dir.path().join("teaser");
    copy_dir(&scenes().join("teaser"), &scene);
    let ann = scene.join("annotation.json");
    // The script edits and autosaves (the sign that it has read the file), takes a
    // screenshot (seconds: the file is changed meanwhile), then saves.
    let script = dir.path().join("script.json");
    let auto = optiworld::editing::annotation_file::autosave_path(&ann);
    let steps = serde_json::json!([
        { "set": { "safe": 2.5 } }, "autosave", "wait_plan", { "screenshot": "a" },
        { "set": { "safe": 2.0 } }, "save", "wait_plan", "quit"
    ]);
    std::fs::write(
        &script,
        serde_json::json!({ "size": [320, 240], "timeout_s": 120, "steps": steps }).to_string(),
    )
    .expect("script");
    let child = std::process::Command::new(env!("CARGO_BIN_EXE_optiworld"))
        .args(["headless", scene.to_str().expect("utf8"), "--script"])
        .arg(&script)
        .arg("--out")
        .arg(dir.path().join("out"))
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("spawn");
    // Another writer changes the file right after the editor has read it.
    let mut theirs = Annotation::load(&ann).expect("annotation");
    theirs.instruction = "written by another editor".into();
    let start = Instant::now();
    while !auto.exists() && start.elapsed() < Duration::from_secs(120) {
        std::thread::sleep(Duration::from_millis(2));
    }
    theirs.save(&ann).expect("their save");
    let out = child.wait_with_output().expect("wait");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success(),
        "the save should have been refused: {err}"
    );
    assert!(
        err.contains("annotation.json") && err.contains("changed on disk"),
        "{err}"
    );
    assert_eq!(
        Annotation::load(&ann).expect("load").instruction,
        "written by another editor"
    );
}

/// Whether a temporary file in `dir` shows a write under way.
fn writing(dir: &std::path::Path) -> bool {
    std::fs::read_dir(dir)
        .map(|entries| {
            entries
                .flatten()
                .any(|e| e.file_name().to_string_lossy().contains(".tmp"))
        })
        .unwrap_or(false)
}
