//! Hostile inputs (issue "reliability and data safety"): each is refused with an error
//! that names the file and the cause, never a panic, a hang or an exhausted machine,
//! and nothing is read or written outside the folders the user gave.

mod common;

use std::path::Path;

use common::{copy_dir, run, run_fails_with, scenes};

fn fresh(root: &Path, name: &str) -> std::path::PathBuf {
    let p = root.join(name).join("scene");
    copy_dir(&scenes().join("teaser"), &p);
    p
}

fn s(p: &Path) -> &str {
    p.to_str().expect("utf8")
}

/// Replaces a JSON value of the teaser's annotation (a key of `weights`, or top level).
fn edit_annotation(scene: &Path, edit: impl FnOnce(&mut serde_json::Value)) {
    let path = scene.join("annotation.json");
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&path).expect("read")).expect("json");
    edit(&mut v);
    std::fs::write(&path, v.to_string()).expect("write");
}

#[test]
fn out_of_range_values_in_files_are_refused_where_read() {
    let dir = optiworld::scratch::tempdir().expect("tmp");
    let cases: [(&str, serde_json::Value, &str); 6] = [
        ("resolution", serde_json::json!(100000), "resolution"),
        ("resolution", serde_json::json!(4294967295u64), "resolution"),
        ("safe", serde_json::json!(1e39), "safe"),
        ("safe", serde_json::json!(-5), "safe"),
        ("sigma_obs", serde_json::json!(0), "sigma_obs"),
        ("goal", serde_json::json!(1e30), "goal"),
    ];
    for (i, (key, value, needle)) in cases.into_iter().enumerate() {
        let scene = fresh(dir.path(), &format!("w{i}"));
        edit_annotation(&scene, |v| {
            v["weights"][key] = value.clone();
        });
        run_fails_with(&["plan", s(&scene)], &["annotation.json", needle]);
    }
    // A goal point far outside the scene.
    let scene = fresh(dir.path(), "far_goal");
    edit_annotation(&scene, |v| {
        v["goals"] = serde_json::json!([{ "point": [1e30, 0.0, 1.0] }]);
    });
    run_fails_with(&["plan", s(&scene)], &["annotation.json", "goal 0"]);
    run_fails_with(
        &[
            "plan",
            s(&fresh(dir.path(), "cli_goal")),
            "--goal",
            "1e30,0,1",
        ],
        &["goal"],
    );
    // Label override risk outside [0, 1].
    let scene = fresh(dir.path(), "risk");
    edit_annotation(&scene, |v| {
        v["label_overrides"] = serde_json::json!({ "1": { "risk": 7.0 } });
    });
    run_fails_with(&["plan", s(&scene)], &["annotation.json", "risk"]);
    // Filters out of range.
    let scene = fresh(dir.path(), "filters");
    edit_annotation(&scene, |v| {
        v["filters"] = serde_json::json!({ "depth_tol": -1.0 });
    });
    run_fails_with(&["plan", s(&scene)], &["annotation.json", "depth_tol"]);
}

#[test]
fn up_vectors_are_validated_and_normalised_safely() {
    let dir = optiworld::scratch::tempdir().expect("tmp");
    let set_up = |scene: &Path, up: serde_json::Value| {
        let path = scene.join("scene.json");
        let mut v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&path).expect("read")).expect("json");
        v["up"] = up;
        std::fs::write(&path, v.to_string()).expect("write");
    };
    let zero = fresh(dir.path(), "zero");
    set_up(&zero, serde_json::json!([0.0, 0.0, 0.0]));
    run_fails_with(&["inspect", s(&zero)], &["scene.json", "zero"]);
    // Huge but finite components: normalised in f64, no overflow, no panic.
    let huge = fresh(dir.path(), "huge");
    set_up(&huge, serde_json::json!([0.0, -1e20, -1e20]));
    let (ok, out, err) = run(&["plan", s(&huge)]);
    assert!(!err.contains("panicked"), "{err}");
    assert!(ok, "{out}{err}");
}

#[test]
fn headers_cannot_exhaust_memory() {
    let dir = optiworld::scratch::tempdir().expect("tmp");
    // A 160-byte PLY declaring 10^18 elements.
    let scene = fresh(dir.path(), "ply");
    let ply = "ply\nformat binary_little_endian 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\nelement junk 1000000000000000000\nproperty uchar j\nend_header\n";
    let mut bytes = ply.as_bytes().to_vec();
    bytes.extend_from_slice(&[0u8; 12]);
    std::fs::write(scene.join("extra.ply"), bytes).expect("ply");
    let path = scene.join("scene.json");
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&path).expect("read")).expect("json");
    v["point_cloud"] = serde_json::json!("extra.ply");
    std::fs::write(&path, v.to_string()).expect("write");
    run_fails_with(&["inspect", s(&scene)], &["extra.ply", "junk"]);
}

#[cfg(unix)]
#[test]
fn fifos_and_links_out_of_the_folder_are_refused() {
    let dir = optiworld::scratch::tempdir().expect("tmp");
    // fov.json as a FIFO would hang a reader forever.
    let scene = dir.path().join("moge");
    std::fs::create_dir_all(&scene).expect("mkdir");
    for f in ["image.jpg", "points.exr", "mask.png"] {
        std::fs::copy(scenes().join("teaser").join(f), scene.join(f)).expect("copy");
    }
    let status = std::process::Command::new("mkfifo")
        .arg(scene.join("fov.json"))
        .status()
        .expect("mkfifo");
    assert!(status.success());
    run_fails_with(&["inspect", s(&scene)], &["fov.json", "not a regular file"]);

    // image.jpg → ../private.jpg is outside the scene folder.
    let scene = fresh(dir.path(), "link");
    let private = scene.parent().expect("parent").join("private.jpg");
    std::fs::rename(scene.join("image.jpg"), &private).expect("move");
    std::os::unix::fs::symlink(&private, scene.join("image.jpg")).expect("symlink");
    run_fails_with(
        &["inspect", s(&scene)],
        &["image.jpg", "outside the scene folder"],
    );
}

#[test]
fn output_names_from_data_stay_inside_out() {
    let dir = optiworld::scratch::tempdir().expect("tmp");
    let scene = fresh(dir.path(), "named");
    let path = scene.join("scene.json");
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&path).expect("read")).expect("json");
    v["name"] = serde_json::json!("../../escaped");
    std::fs::write(&path, v.to_string()).expect("write");
    let out = dir.path().join("out");
    let (ok, _, err) = run(&["bench", s(&scene), "--rerun", "--out", s(&out)]);
    assert!(ok, "{err}");
    assert!(!dir.path().join("escaped.rrd").exists());
    assert!(!out.join("../escaped.rrd").exists());
    let rrds: Vec<_> = std::fs::read_dir(out.join("rerun"))
        .expect("rerun dir")
        .filter_map(|e| e.ok())
        .collect();
    assert_eq!(rrds.len(), 1);
}

#[test]
fn prompts_are_one_shell_word_and_one_line() {
    use optiworld::export::das::{one_line, shell_quote};
    let p = one_line("Move the cup\r\nto 'the' $(rm -rf ~) `x`");
    assert_eq!(p, "Move the cup to 'the' $(rm -rf ~) `x`");
    let q = shell_quote(&p);
    assert_eq!(q, "'Move the cup to '\\''the'\\'' $(rm -rf ~) `x`'");
    // What a POSIX shell makes of it: the same text, one word.
    let out = std::process::Command::new("sh")
        .arg("-c")
        .arg(format!("printf '%s' {q}"))
        .output()
        .expect("a POSIX shell runs");
    assert_eq!(String::from_utf8_lossy(&out.stdout), p);
}

#[test]
fn moge_pointcloud_in_opengl_axes_lines_up() {
    let front = vec![[0.1f32, 0.2, 1.5], [0.0, -0.1, 2.0], [0.3, 0.1, 1.1]];
    let gl: Vec<[f32; 3]> = front.iter().map(|&[x, y, z]| [x, -y, -z]).collect();
    assert_eq!(optiworld::scene::to_camera_axes(gl), front);
    assert_eq!(optiworld::scene::to_camera_axes(front.clone()), front);
}

#[test]
fn a_manifest_that_only_adds_labels_defaults_to_the_moge_files() {
    let dir = optiworld::scratch::tempdir().expect("tmp");
    let scene = dir.path().join("moge");
    std::fs::create_dir_all(&scene).expect("mkdir");
    for f in [
        "image.jpg",
        "points.exr",
        "mask.png",
        "fov.json",
        "labels.png",
    ] {
        std::fs::copy(scenes().join("teaser").join(f), scene.join(f)).expect("copy");
    }
    let manifest = serde_json::json!({
        "format": "optiworld-scene", "version": 1,
        "labels": { "map": "labels.png", "entries": [ { "id": 1, "name": "table" } ] },
    });
    std::fs::write(scene.join("scene.json"), manifest.to_string()).expect("manifest");
    let loaded = optiworld::Scene::load(&scene).expect("a labels-only manifest loads");
    assert!(loaded.valid_count() > 1000);
    assert_eq!(loaded.label(1).map(|l| l.name.as_str()), Some("table"));
}

/// The decode budget is checked against what the EXR header declares, before decoding.
#[test]
fn the_decode_budget_refuses_large_declared_sizes() {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_optiworld"))
        .args(["inspect", s(&scenes().join("teaser"))])
        .env("OPTIWORLD_MAX_DECODE_BYTES", "100000")
        .output()
        .expect("spawn");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(
        err.contains("points.exr") && err.contains("decode budget"),
        "{err}"
    );
    assert!(!err.contains("panicked"), "{err}");
}

/// The crafted 14 KB EXR (256 half channels of 16384², 128 GiB declared) as a scene's
/// point map: refused by the decode budget, naming the file, no allocation attempted.
#[test]
fn a_crafted_exr_header_is_refused_before_decoding() {
    let dir = optiworld::scratch::tempdir().expect("tmp");
    let scene = fresh(dir.path(), "exr");
    let fixture = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fuzz/exr/crafted-256-half-channels-16384x16384.exr");
    std::fs::copy(&fixture, scene.join("points.exr")).expect("copy fixture");
    run_fails_with(&["inspect", s(&scene)], &["points.exr", "decode budget"]);
}

#[test]
fn a_reader_that_closes_the_pipe_ends_the_command_quietly() {
    // `optiworld inspect … | head -1`: the reader goes away before the output is written.
    for args in [
        &["inspect", "teaser"][..],
        &["inspect", "teaser", "--json"][..],
    ] {
        let scene = scenes().join(args[1]);
        let mut cmd = std::process::Command::new(env!("CARGO_BIN_EXE_optiworld"));
        cmd.arg(args[0]).arg(&scene).args(&args[2..]);
        let mut child = cmd
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .expect("spawn");
        drop(child.stdout.take());
        let out = child.wait_with_output().expect("wait");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(out.status.success(), "{args:?}: {:?}\n{stderr}", out.status);
        assert!(!stderr.contains("panicked"), "{args:?}: {stderr}");
    }
}
