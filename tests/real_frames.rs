//! Real sensor frames: `import pcd` on PCL clouds, and click-to-segment, supports and
//! proposals on the real Kinect frames of the mOSD learn set.
//!
//! The learn set is not in the repository (see the README, "Annotating a raw frame"): point
//! `OPTIWORLD_MOSD_DIR` at it. Without it the learn-set tests say so and count as
//! skipped; with `OPTIWORLD_REQUIRE_MOSD=1` a missing set fails.

mod common;

use std::path::Path;

use common::{run, run_fails_with};

fn s(p: &Path) -> &str {
    p.to_str().expect("utf8")
}

#[test]
fn every_pcd_encoding_imports_and_bad_files_are_refused() {
    let dir = optiworld::scratch::tempdir().expect("tmp");
    for (name, bytes) in optiworld::scene::pcd::sample_files() {
        let file = dir.path().join(format!("{name}.pcd"));
        std::fs::write(&file, &bytes).expect("write");
        let out = dir.path().join(format!("scene-{name}"));
        // 4×3 points are too few to recover the camera: it is given.
        let (ok, stdout, err) = run(&[
            "import",
            "pcd",
            s(&file),
            "--fx",
            "10",
            "--fy",
            "10",
            "--cx",
            "1.5",
            "--cy",
            "1",
            "--labels-from-field",
            "label",
            "--out",
            s(&out),
        ]);
        assert!(ok, "{name}: {err}");
        assert!(stdout.contains("4x3 point cloud"), "{stdout}");
        let scene = optiworld::Scene::load(&out).expect("scene");
        assert_eq!((scene.width, scene.height, scene.valid_count()), (4, 3, 11));
        assert_eq!(scene.label_map[4], 1, "{name}: labels from the field");
        // Without intrinsics, too few points say so.
        run_fails_with(
            &[
                "import",
                "pcd",
                s(&file),
                "--out",
                s(&dir.path().join(format!("k-{name}"))),
            ],
            &["pinhole", "--fx"],
        );
    }
    // A truncated file and a field that is no label name the file and the cause.
    let (_, bytes) = optiworld::scene::pcd::sample_files().remove(1);
    let cut = dir.path().join("cut.pcd");
    std::fs::write(&cut, &bytes[..bytes.len() - 5]).expect("write");
    run_fails_with(
        &[
            "import",
            "pcd",
            s(&cut),
            "--out",
            s(&dir.path().join("cut")),
        ],
        &["cut.pcd", "truncated"],
    );
    let file = dir.path().join("binary.pcd");
    run_fails_with(
        &[
            "import",
            "pcd",
            s(&file),
            "--fx",
            "10",
            "--fy",
            "10",
            "--cx",
            "1.5",
            "--cy",
            "1",
            "--labels-from-field",
            "intensity",
            "--out",
            s(&dir.path().join("nofield")),
        ],
        &["binary.pcd", "no scalar field \"intensity\""],
    );
}

#[test]
fn the_learn_set_imports_with_its_camera() {
    let Some(set) = common::learn_set() else {
        return;
    };
    let dir = optiworld::scratch::tempdir().expect("tmp");
    let files = common::learn_files(&set);
    assert!(files.len() >= 45, "{} clouds", files.len());
    for f in &files {
        let out = dir.path().join(f.file_stem().expect("stem"));
        let (ok, stdout, err) = run(&[
            "import",
            "pcd",
            s(f),
            "--labels-from-field",
            "label",
            "--out",
            s(&out),
        ]);
        assert!(ok, "{}: {err}", f.display());
        // The Kinect's camera (fx = fy = 525, cx = 319.5, cy = 239.5), recovered.
        assert!(
            stdout.contains("fx 525.0 fy 525.0 cx 319.5 cy 239.5"),
            "{}: {stdout}",
            f.display()
        );
    }
}

#[test]
fn one_click_gives_the_object_on_real_kinect_frames() {
    let Some(set) = common::learn_set() else {
        return;
    };
    let dir = optiworld::scratch::tempdir().expect("tmp");
    let out = dir.path().join("bench");
    let (ok, table, err) = run(&[
        "bench",
        "--segment-real",
        s(&set),
        "--repeats",
        "1",
        "--out",
        s(&out),
    ]);
    assert!(ok, "{err}");
    eprintln!("{table}");
    let frames: Vec<serde_json::Value> = serde_json::from_str(
        &std::fs::read_to_string(out.join("segment-real.json")).expect("json"),
    )
    .expect("json");
    let ious: Vec<f64> = frames
        .iter()
        .flat_map(|f| f["clicks"].as_array().expect("clicks").clone())
        .map(|v| v.as_f64().expect("iou"))
        .collect();
    let mean = ious.iter().sum::<f64>() / ious.len() as f64;
    let good = ious.iter().filter(|&&v| v >= 0.85).count() as f64 / ious.len() as f64;
    let sum = |k: &str| frames.iter().map(|f| f[k].as_u64().expect(k)).sum::<u64>() as f64;
    let (p, r) = (
        sum("matched") / sum("proposals"),
        sum("matched") / sum("objects"),
    );
    let f1 = 2.0 * p * r / (p + r);
    let table_iou = frames
        .iter()
        .map(|f| f["table_iou"].as_f64().expect("table"))
        .fold(f64::INFINITY, f64::min);
    let up = frames
        .iter()
        .map(|f| f["up_error_deg"].as_f64().expect("up"))
        .fold(0.0, f64::max);
    assert!(mean >= 0.85, "mean IoU {mean:.3}");
    assert!(good >= 0.8, "share ≥ 0.85: {good:.3}");
    assert!(f1 >= 0.8, "proposals F1 {f1:.3} (P {p:.2}, R {r:.2})");
    assert!(table_iou >= 0.9, "table IoU {table_iou:.3} (every frame)");
    assert!(up <= 1.0, "up error {up:.2}°");
}
