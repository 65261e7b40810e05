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

    let spawn = |hold: Option<&str>| {
        let mut command = std::process::Command::new(env!("CARGO_BIN_EXE_optiworld"));
        command
            .args(["headless", scene.to_str().expect("utf8"), "--script"])
            .arg(&script)
            .arg("--out")
            .arg(dir.path().join("out"))
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null());
        if let Some(name) = hold {
            command.env("OPTIWORLD_FAULT_HOLD_WRITE", name);
        }
        command.spawn().expect("spawn headless editor")
    };
    let check = |trial: &str| {
        let loaded = Annotation::load(&ann)
            .unwrap_or_else(|e| panic!("{trial}: annotation unloadable after kill: {e}"));
        assert_eq!(loaded.hazard_strokes.len(), 1500, "{trial}");
        if auto.exists() {
            let text = std::fs::read_to_string(&auto).expect("autosave");
            let a: Annotation = serde_json::from_str(&text)
                .unwrap_or_else(|e| panic!("{trial}: autosave torn after kill: {e}"));
            a.validate().expect("autosave valid");
        }
        // What the killed write left: its complete temporary file, never the file.
        let mut left = 0;
        for e in std::fs::read_dir(&scene).expect("read_dir").flatten() {
            let name = e.file_name().to_string_lossy().into_owned();
            if name.contains(".tmp") || name.ends_with(".held") {
                left += name.contains(".tmp") as usize;
                std::fs::remove_file(e.path()).expect("rm tmp");
            }
        }
        left
    };

    // The kill inside a write, by construction: the editor holds its save (then its
    // autosave) between the complete temporary file and the rename, and is killed there.
    let auto_name = auto
        .file_name()
        .expect("name")
        .to_string_lossy()
        .into_owned();
    for held in ["annotation.json", auto_name.as_str()] {
        let before = std::fs::read(&ann).expect("annotation");
        let mut child = spawn(Some(held));
        let marker = scene.join(format!(".{held}.held"));
        let start = Instant::now();
        while !marker.exists() {
            if let Ok(Some(status)) = child.try_wait() {
                panic!("{held}: the editor exited before its write: {status}");
            }
            assert!(
                start.elapsed() < Duration::from_secs(120),
                "{held}: no write in 120 s"
            );
            std::thread::sleep(Duration::from_millis(2));
        }
        child.kill().expect("kill -9");
        child.wait().expect("reap");
        let left = check(&format!("killed inside the write of {held}"));
        assert_eq!(left, 1, "{held}: the held write left its temporary file");
        if held == "annotation.json" {
            assert_eq!(std::fs::read(&ann).expect("annotation"), before, "replaced");
        }
    }

    // And kills at moments spread over the saves' length, as a person's would land.
    for trial in 0..4u64 {
        let before = modified(&ann);
        let mut child = spawn(None);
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
        std::thread::sleep(Duration::from_millis(20 + (trial * 37) % 150));
        child.kill().expect("kill -9");
        child.wait().expect("reap");
        check(&format!("timed trial {trial}"));
    }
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
