//! Hostile inputs, second battery (issue "Reliability II"): no input, flag or output
//! folder choice destroys or changes a file the command did not create, writes outside
//! `--out`, panics, or runs past its documented bound; batch runs say in their exit code
//! that cases failed.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

use common::{copy_dir, run, run_fails_with, scenes};

fn s(p: &Path) -> &str {
    p.to_str().expect("utf8")
}

fn teaser_copy(root: &Path, name: &str) -> PathBuf {
    let p = root.join(name);
    copy_dir(&scenes().join("teaser"), &p);
    p
}

/// Every file under `dir` with its bytes (to show nothing was changed).
fn snapshot(dir: &Path) -> Vec<(PathBuf, Vec<u8>)> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).expect("read_dir").flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else {
                out.push((p.clone(), std::fs::read(&p).expect("read")));
            }
        }
    }
    out.sort();
    out
}

fn cases_of(root: &Path, scene: &Path) -> (PathBuf, Vec<serde_json::Value>) {
    let cases = root.join("cases.jsonl");
    let (ok, _, err) = run(&[
        "dataset",
        "cases",
        s(scene),
        "--variants",
        "full,no-safety",
        "--out",
        s(&cases),
    ]);
    assert!(ok, "{err}");
    let lines = std::fs::read_to_string(&cases)
        .expect("cases")
        .lines()
        .map(|l| serde_json::from_str(l).expect("json"))
        .collect();
    (cases, lines)
}

fn write_lines(path: &Path, lines: &[serde_json::Value]) {
    let text: Vec<String> = lines.iter().map(|l| l.to_string()).collect();
    std::fs::write(path, text.join("\n")).expect("write cases");
}

#[test]
fn dataset_run_refuses_case_ids_that_are_paths_empty_forged_or_repeated() {
    let dir = optiworld::scratch::tempdir().expect("tmp");
    let root = dir.path().join("a/b");
    std::fs::create_dir_all(&root).expect("mkdir");
    let scene = teaser_copy(dir.path(), "scene");
    let before = snapshot(&scene);
    let (cases, lines) = cases_of(&root, &scene);
    let out = root.join("run");
    for (name, id, needle) in [
        (
            "traversal",
            serde_json::json!("../../scene"),
            "16 lowercase hex",
        ),
        ("empty", serde_json::json!(""), "16 lowercase hex"),
        (
            "escaping failure",
            serde_json::json!("../../../escaped_failure"),
            "16 lowercase hex",
        ),
        (
            "forged",
            serde_json::json!("0123456789abcdef"),
            "does not match",
        ),
    ] {
        let mut l = lines.clone();
        l[0]["id"] = id;
        let bad = root.join(format!("{}.jsonl", name.replace(' ', "_")));
        write_lines(&bad, &l);
        run_fails_with(
            &["dataset", "run", s(&bad), "--out", s(&out)],
            &[s(&bad), "line 1", needle],
        );
    }
    // The same id twice: another variant's line given the first one's id, and the
    // first line repeated.
    let mut l = lines.clone();
    l[1]["id"] = l[0]["id"].clone();
    let dup = root.join("dup.jsonl");
    write_lines(&dup, &l);
    run_fails_with(
        &["dataset", "run", s(&dup), "--out", s(&out)],
        &["line 2", "does not match"],
    );
    let mut l = lines.clone();
    l[1] = l[0].clone();
    write_lines(&dup, &l);
    run_fails_with(
        &["dataset", "run", s(&dup), "--out", s(&out)],
        &["line 2", "also on line 1"],
    );
    // A good run, then an empty id against it: the completed cases stay.
    let (ok, _, err) = run(&["dataset", "run", s(&cases), "--out", s(&out)]);
    assert!(ok, "{err}");
    let done = snapshot(&out.join("cases"));
    assert_eq!(done.len(), 2 * 2, "plan.json + labels.json per case");
    let mut l = lines.clone();
    l[0]["id"] = serde_json::json!("");
    write_lines(&cases, &l);
    let (ok, _, _) = run(&["dataset", "run", s(&cases), "--out", s(&out)]);
    assert!(!ok);
    assert_eq!(
        snapshot(&out.join("cases")),
        done,
        "completed cases untouched"
    );
    assert_eq!(snapshot(&scene), before, "the scene folder is untouched");
    assert!(!dir.path().join("escaped_failure.json").exists());
    assert!(!dir.path().join("failures").exists());
}

#[test]
fn dataset_run_into_a_scene_folder_is_refused() {
    let dir = optiworld::scratch::tempdir().expect("tmp");
    let scene = teaser_copy(dir.path(), "scene");
    let (cases, _) = cases_of(dir.path(), &scene);
    let before = snapshot(&scene);
    for out in [scene.clone(), scene.join("run"), dir.path().to_path_buf()] {
        run_fails_with(
            &["dataset", "run", s(&cases), "--out", s(&out)],
            &["--out", "input folder"],
        );
    }
    assert_eq!(snapshot(&scene), before);
}

#[test]
fn a_dataset_run_with_failed_cases_exits_2_and_documents_its_codes() {
    let dir = optiworld::scratch::tempdir().expect("tmp");
    let scene = teaser_copy(dir.path(), "scene");
    let (cases, _) = cases_of(dir.path(), &scene);
    // The scene goes away after the list was made: every case fails, cleanly recorded.
    std::fs::remove_dir_all(&scene).expect("rm scene");
    let out = dir.path().join("run");
    let o = Command::new(env!("CARGO_BIN_EXE_optiworld"))
        .args(["dataset", "run", s(&cases), "--out", s(&out)])
        .output()
        .expect("spawn");
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("2 of 2 cases failed"), "{err}");
    assert_eq!(
        std::fs::read_dir(out.join("failures")).expect("ls").count(),
        2
    );
    let (_, help, _) = run(&["dataset", "run", "--help"]);
    assert!(help.contains("2: some cases failed"), "{help}");
}

#[test]
fn outputs_onto_or_around_their_inputs_are_refused_and_the_inputs_survive() {
    let dir = optiworld::scratch::tempdir().expect("tmp");
    let scene = teaser_copy(dir.path(), "scene");
    // The scene's image named as an export writes it.
    let mut manifest: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(scene.join("scene.json")).expect("read"))
            .expect("json");
    let image = manifest["image"].as_str().expect("image").to_string();
    image::open(scene.join(&image))
        .expect("image")
        .save(scene.join("first_frame.png"))
        .expect("png");
    std::fs::remove_file(scene.join(&image)).expect("rm");
    manifest["image"] = serde_json::json!("first_frame.png");
    std::fs::write(scene.join("scene.json"), manifest.to_string()).expect("write");
    let before = snapshot(&scene);
    for out in [scene.clone(), scene.join("das")] {
        run_fails_with(
            &["export", "das", s(&scene), "--out", s(&out)],
            &["--out", "input folder"],
        );
        run_fails_with(
            &[
                "counterfactual",
                s(&scene),
                "--variants",
                "full",
                "--out",
                s(&out),
            ],
            &["--out", "input folder"],
        );
        run_fails_with(
            &["bench", s(&scene), "--out", s(&out)],
            &["--out", "input folder"],
        );
    }
    run_fails_with(
        &["plan", s(&scene), "--out", s(&scene.join("scene.json"))],
        &["--out", "input folder"],
    );
    run_fails_with(
        &[
            "dataset",
            "cases",
            s(&scene),
            "--out",
            s(&scene.join("annotation.json")),
        ],
        &["--out", "input folder"],
    );
    assert_eq!(snapshot(&scene), before, "no input changed");
    // Beside the scene is fine.
    let (ok, _, err) = run(&[
        "export",
        "das",
        s(&scene),
        "--out",
        s(&dir.path().join("das")),
    ]);
    assert!(ok, "{err}");
}

#[test]
fn import_rgbd_never_truncates_its_inputs_nor_replaces_a_scene() {
    let dir = optiworld::scratch::tempdir().expect("tmp");
    let frame = dir.path().join("frame");
    std::fs::create_dir_all(&frame).expect("mkdir");
    let (w, h) = (64u32, 48u32);
    image::RgbImage::from_fn(w, h, |x, y| image::Rgb([x as u8 * 4, y as u8 * 5, 90]))
        .save(frame.join("color.png"))
        .expect("color");
    image::ImageBuffer::<image::Luma<u16>, Vec<u16>>::from_fn(w, h, |x, _| {
        image::Luma([1000 + x as u16])
    })
    .save(frame.join("depth.png"))
    .expect("depth");
    let before = snapshot(&frame);
    let args = |out: &Path| {
        vec![
            "import".to_string(),
            "rgbd".into(),
            "--color".into(),
            s(&frame.join("color.png")).into(),
            "--depth".into(),
            s(&frame.join("depth.png")).into(),
            "--fx".into(),
            "60".into(),
            "--fy".into(),
            "60".into(),
            "--cx".into(),
            "32".into(),
            "--cy".into(),
            "24".into(),
            "--out".into(),
            s(out).into(),
        ]
    };
    let a = args(&frame);
    run_fails_with(
        &a.iter().map(String::as_str).collect::<Vec<_>>(),
        &["--out", "input file"],
    );
    assert_eq!(snapshot(&frame), before, "inputs keep their bytes");
    // Into a new folder: fine; again into the same one: refused, scene.json kept.
    let out = dir.path().join("scene");
    let a = args(&out);
    let a: Vec<&str> = a.iter().map(String::as_str).collect();
    let (ok, _, err) = run(&a);
    assert!(ok, "{err}");
    let made = snapshot(&out);
    run_fails_with(&a, &["--out", "not empty"]);
    assert_eq!(snapshot(&out), made);
}

/// Serves one connection with whatever `respond` writes, after reading the request.
fn serve(respond: impl FnOnce(&mut std::net::TcpStream) + Send + 'static) -> String {
    common::serve_http(respond).0
}

fn ask(url: &str, timeout_s: u64) -> Result<optiworld::world::vlm::VlmAnswer, String> {
    let scene = optiworld::Scene::load(&scenes().join("teaser")).expect("teaser");
    let cfg = optiworld::world::vlm::VlmConfig {
        url: url.into(),
        model: "test".into(),
        timeout: Duration::from_secs(timeout_s),
    };
    optiworld::world::vlm::ask(&scene, &scene.annotation, &cfg).map_err(|e| e.to_string())
}

#[test]
fn hostile_vlm_servers_give_errors_within_the_deadline_and_the_caps() {
    use std::io::Write as _;
    // A chunk size of 2^64 - 1.
    let url = serve(|s| {
        let _ = s.write_all(
            b"HTTP/1.1 200 OK\r\nTransfer-Encoding: chunked\r\n\r\nffffffffffffffff\r\nab",
        );
    });
    let e = ask(&url, 10).expect_err("refused");
    assert!(e.contains("cut at the cap"), "{e}");
    // One byte a second: one deadline for the whole exchange.
    let url = serve(|s| {
        for b in b"HTTP/1.1 200 OK\r\nContent-Length: 100\r\n\r\n"
            .iter()
            .cycle()
            .take(60)
        {
            if s.write_all(&[*b]).is_err() {
                return;
            }
            std::thread::sleep(Duration::from_millis(500));
        }
    });
    let t = Instant::now();
    let e = ask(&url, 2).expect_err("times out");
    assert!(t.elapsed() < Duration::from_secs(6), "{:?}", t.elapsed());
    assert!(e.contains("no answer within"), "{e}");
    // An endless header line.
    let url = serve(|s| {
        let _ = s.write_all(b"HTTP/1.1 200 OK\r\nX-Junk: ");
        let junk = vec![b'a'; 1 << 16];
        for _ in 0..64 {
            if s.write_all(&junk).is_err() {
                return;
            }
        }
    });
    let e = ask(&url, 10).expect_err("refused");
    assert!(e.contains("header line is longer than"), "{e}");
    // Thousands of headers.
    let url = serve(|s| {
        let _ = s.write_all(b"HTTP/1.1 200 OK\r\n");
        for i in 0..5000 {
            if s.write_all(format!("X-{i}: y\r\n").as_bytes()).is_err() {
                return;
            }
        }
    });
    let e = ask(&url, 10).expect_err("refused");
    assert!(e.contains("header lines"), "{e}");
    // A 500 MB body, declared and streamed without a length: said to be cut at the cap.
    let url = serve(|s| {
        let _ = s.write_all(b"HTTP/1.1 200 OK\r\nContent-Length: 500000000\r\n\r\n{");
    });
    let e = ask(&url, 10).expect_err("refused");
    assert!(e.contains("cut at the cap"), "{e}");
    let url = serve(|s| {
        let _ = s.write_all(b"HTTP/1.1 200 OK\r\n\r\n");
        let junk = vec![b' '; 1 << 20];
        for _ in 0..20 {
            if s.write_all(&junk).is_err() {
                return;
            }
        }
    });
    let e = ask(&url, 20).expect_err("refused");
    assert!(e.contains("cut at the cap"), "{e}");
}

/// Finds `tag` in an MP4 file (the first box of that type): the offset of its type.
fn find_box(bytes: &[u8], tag: &[u8; 4]) -> usize {
    bytes
        .windows(4)
        .position(|w| w == tag)
        .unwrap_or_else(|| panic!("no {tag:?} box"))
}

fn small_video(path: &Path) -> Vec<u8> {
    let (w, h) = (64usize, 48usize);
    let frames: Vec<Vec<u8>> = (0..6)
        .map(|t| (0..w * h * 3).map(|i| ((i + 30 * t) % 251) as u8).collect())
        .collect();
    optiworld::export::video::write_mp4(path, w, h, 8, &frames).expect("write mp4");
    std::fs::read(path).expect("read")
}

#[test]
fn crafted_mp4_files_are_clean_errors_not_panics() {
    let dir = optiworld::scratch::tempdir().expect("tmp");
    let good = dir.path().join("good.mp4");
    let bytes = small_video(&good);
    let decoded = optiworld::export::video::read_mp4(&good).expect("decodes");
    assert_eq!(decoded.frames.len(), 6);
    // stts: one entry covering one sample of six.
    let mut stts = bytes.clone();
    let at = find_box(&stts, b"stts") + 4 + 4 + 4; // type, version/flags, entry count
    stts[at..at + 4].copy_from_slice(&1u32.to_be_bytes());
    let p = dir.path().join("stts.mp4");
    std::fs::write(&p, &stts).expect("write");
    let Err(e) = optiworld::export::video::read_mp4(&p) else {
        panic!("{} accepted", p.display())
    };
    assert!(e.to_string().contains("stts.mp4"), "{e}");
    // avc1 says 16×16, the frames are 64×48.
    let mut avc1 = bytes.clone();
    let at = find_box(&avc1, b"avc1") + 4 + 24;
    avc1[at..at + 4].copy_from_slice(&[0, 16, 0, 16]);
    let p = dir.path().join("avc1.mp4");
    std::fs::write(&p, &avc1).expect("write");
    let Err(e) = optiworld::export::video::read_mp4(&p) else {
        panic!("{} accepted", p.display())
    };
    assert!(e.to_string().contains("avc1.mp4"), "{e}");
    // Truncations and byte flips anywhere: never a panic.
    for k in (0..bytes.len()).step_by(97) {
        let mut b = bytes.clone();
        b[k] ^= 0xff;
        std::fs::write(&p, &b).expect("write");
        let _ = optiworld::export::video::read_mp4(&p);
        std::fs::write(&p, &bytes[..k]).expect("write");
        let _ = optiworld::export::video::read_mp4(&p);
    }
}

#[test]
fn an_npz_of_arrays_each_under_the_budget_but_over_it_together_is_refused() {
    let dir = optiworld::scratch::tempdir().expect("tmp");
    let (t, n, h, w) = (4usize, 3usize, 320usize, 480usize);
    let k = [400.0f32, 0.0, 240.0, 0.0, 400.0, 160.0, 0.0, 0.0, 1.0];
    let eye = [
        1.0f32, 0., 0., 0., 0., 1., 0., 0., 0., 0., 1., 0., 0., 0., 0., 1.,
    ];
    let coords = vec![1.0f32; t * n * 3];
    let extrinsics: Vec<f32> = (0..t).flat_map(|_| eye).collect();
    let intrinsics: Vec<f32> = (0..t).flat_map(|_| k).collect();
    let depths = vec![1.0f32; t * h * w];
    let video = vec![0.5f32; t * 3 * h * w];
    let visibs = vec![1.0f32; t * n];
    let npz = dir.path().join("tracks.npz");
    optiworld::tracks::spatracker::write_result(
        &npz,
        (t, n, h, w),
        &optiworld::tracks::spatracker::ResultArrays {
            coords: &coords,
            extrinsics: &extrinsics,
            intrinsics: &intrinsics,
            depths: &depths,
            video: &video,
            visibs: &visibs,
        },
    )
    .expect("npz");
    // `video` alone is 14.7 MB as float64-declared bytes; depths 4.9 MB: a 16 MB budget
    // takes each but not both.
    let out = dir.path().join("eval");
    let o = Command::new(env!("CARGO_BIN_EXE_optiworld"))
        .args([
            "evaluate",
            s(&scenes().join("teaser")),
            "--tracks",
            s(&npz),
            "--out",
            s(&out),
        ])
        .env("OPTIWORLD_MAX_DECODE_BYTES", (16u64 << 20).to_string())
        .output()
        .expect("spawn");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert!(!err.contains("panicked"), "{err}");
    assert!(
        err.contains("decode budget") && err.contains("decoded before it"),
        "{err}"
    );
    // The path once, not twice.
    assert_eq!(err.matches(s(&npz)).count(), 1, "{err}");
}

#[test]
fn plan_files_are_validated_where_they_are_read() {
    let dir = optiworld::scratch::tempdir().expect("tmp");
    let plan = dir.path().join("plan.json");
    let (ok, _, err) = run(&["plan", s(&scenes().join("teaser")), "--out", s(&plan)]);
    assert!(ok, "{err}");
    let text = std::fs::read_to_string(&plan).expect("plan");
    for (i, (edit, needle)) in [
        (
            Box::new(|v: &mut serde_json::Value| v["weights"]["resolution"] = 100000.into())
                as Box<dyn Fn(&mut serde_json::Value)>,
            "resolution",
        ),
        (Box::new(|v| v["frames"][3][0] = 1e30.into()), "frames[3]"),
        (Box::new(|v| v["up"] = serde_json::json!([0, 0, 0])), "up"),
    ]
    .into_iter()
    .enumerate()
    {
        let mut v: serde_json::Value = serde_json::from_str(&text).expect("json");
        edit(&mut v);
        let bad = dir.path().join(format!("bad{i}.json"));
        std::fs::write(&bad, v.to_string()).expect("write");
        run_fails_with(
            &[
                "export",
                "das",
                s(&scenes().join("teaser")),
                "--plan",
                s(&bad),
                "--out",
                s(&dir.path().join(format!("das{i}"))),
            ],
            &[s(&bad), needle],
        );
    }
}

#[test]
fn counts_from_flags_are_bounded_before_anything_is_allocated() {
    let dir = optiworld::scratch::tempdir().expect("tmp");
    let teaser = scenes().join("teaser");
    let t = Instant::now();
    for (args, needle) in [
        (
            vec!["plan", s(&teaser), "--frames", "18446744073709551615"],
            "--frames",
        ),
        (
            vec!["plan", s(&teaser), "--frames", "1000000000"],
            "--frames",
        ),
        (
            vec![
                "export",
                "das",
                s(&teaser),
                "--frames",
                "1000000",
                "--out",
                "x",
            ],
            "--frames 1000000",
        ),
        (
            vec!["bench", "--timing", "--resolutions", "100000"],
            "--resolutions",
        ),
        (
            vec!["synth", "--bench", "4000000000", "--out", "x"],
            "--bench",
        ),
    ] {
        run_fails_with(&args, &[needle]);
    }
    let cases = dir.path().join("cases.jsonl");
    run_fails_with(
        &[
            "dataset",
            "cases",
            s(&teaser),
            "--sweep",
            "safe=0:1:10000",
            "--sweep",
            "eff=0:1:10000",
            "--out",
            s(&cases),
        ],
        &["1000000 cases"],
    );
    assert!(!cases.exists());
    // A real list, then a status over a trillion shards: refused at once.
    let (ok, _, err) = run(&["dataset", "cases", s(&teaser), "--out", s(&cases)]);
    assert!(ok, "{err}");
    let run_dir = dir.path().join("run");
    std::fs::create_dir_all(&run_dir).expect("mkdir");
    std::fs::copy(&cases, run_dir.join("cases.jsonl")).expect("copy");
    run_fails_with(
        &[
            "dataset",
            "status",
            s(&run_dir),
            "--shards",
            "1000000000000",
        ],
        &["--shards"],
    );
    // Within the bound, shards past the list are one line, not a line each.
    let (ok, out, err) = run(&["dataset", "status", s(&run_dir), "--shards", "100000"]);
    assert!(ok, "{err}");
    assert!(out.lines().count() < 10, "{out}");
    assert!(t.elapsed() < Duration::from_secs(60), "{:?}", t.elapsed());
    // The bounds are in --help.
    let (_, help, _) = run(&["plan", "--help"]);
    assert!(help.contains("4 to 10000"), "{help}");
}

#[test]
fn many_labels_are_linear_and_duplicate_ids_are_refused() {
    let dir = optiworld::scratch::tempdir().expect("tmp");
    // 10^6 entries (ids repeat: u16) in scene.json, and a quarter of them: refused as
    // fast as they are read, four times the entries in about four times the time (a
    // quadratic duplicate check would take sixteen).
    let entries_scene = |name: &str, n: u32| {
        let scene = teaser_copy(dir.path(), name);
        let path = scene.join("scene.json");
        let mut m: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&path).expect("read")).expect("json");
        let entries: Vec<serde_json::Value> = (0..n)
            .map(|i| serde_json::json!({ "id": 1 + (i % 65535), "name": format!("thing {i}") }))
            .collect();
        m["labels"]["entries"] = serde_json::Value::Array(entries);
        std::fs::write(&path, m.to_string()).expect("write");
        scene
    };
    let timed = |scene: &Path| {
        let t = Instant::now();
        run_fails_with(&["inspect", s(scene)], &["scene.json", "named twice"]);
        t.elapsed()
    };
    let (quarter, whole) = (
        entries_scene("quarter", 250_000),
        entries_scene("entries", 1_000_000),
    );
    let (tq, tw) = (timed(&quarter), timed(&whole));
    assert!(
        tw < tq * 9 + Duration::from_millis(200),
        "4× the entries took {:.1}× as long ({tq:?} → {tw:?})",
        tw.as_secs_f64() / tq.as_secs_f64()
    );
    // A label map holding 65 535 distinct ids, and one holding a quarter of them: every
    // label listed, in about the time of the smaller map per id.
    let ids_scene = |name: &str, ids: u32| {
        let scene = teaser_copy(dir.path(), name);
        let path = scene.join("scene.json");
        let mut m: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&path).expect("read")).expect("json");
        let map = m["labels"]["map"].as_str().expect("map").to_string();
        let (w, h) = image::image_dimensions(scene.join(&map)).expect("dims");
        image::ImageBuffer::<image::Luma<u16>, Vec<u16>>::from_fn(w, h, |x, y| {
            image::Luma([1 + ((y * w + x) % ids) as u16])
        })
        .save(scene.join("ids.png"))
        .expect("ids");
        m["labels"]["map"] = serde_json::json!("ids.png");
        std::fs::write(&path, m.to_string()).expect("write");
        scene
    };
    let listed = |scene: &Path, last: &str| {
        let t = Instant::now();
        let (ok, out, err) = run(&["inspect", s(scene)]);
        assert!(ok, "{err}");
        assert!(out.contains(last), "all labels listed");
        t.elapsed()
    };
    let (few, many) = (ids_scene("ids-quarter", 16_384), ids_scene("ids", 65_535));
    let (tf, tm) = (listed(&few, "16384"), listed(&many, "65535"));
    assert!(
        tm < tf * 9 + Duration::from_millis(200),
        "4× the ids took {:.1}× as long ({tf:?} → {tm:?})",
        tm.as_secs_f64() / tf.as_secs_f64()
    );
}

#[test]
fn a_million_point_brush_stroke_is_linear() {
    use optiworld::editing::brush::{Brush, select};
    use optiworld::editing::projector::ScreenProjector;
    let scene = optiworld::Scene::load(&scenes().join("teaser")).expect("teaser");
    let k = scene.intrinsics;
    let (w, h) = (k.width as f32, k.height as f32);
    // The first frame's camera as a clip matrix (pixels = the image's).
    let projector = ScreenProjector {
        view_proj: optiworld::math::Mat4::new(
            2.0 * k.fx / w,
            0.0,
            2.0 * k.cx / w - 1.0,
            0.0, //
            0.0,
            -2.0 * k.fy / h,
            1.0 - 2.0 * k.cy / h,
            0.0, //
            0.0,
            0.0,
            0.0,
            0.1, //
            0.0,
            0.0,
            1.0,
            0.0,
        ),
        width: w,
        height: h,
    };
    let stroke: Vec<(f32, f32)> = (0..1_000_000)
        .map(|i| {
            let t = i as f32 / 1e6;
            (20.0 + 400.0 * t, 150.0 + 20.0 * (30.0 * t).sin())
        })
        .collect();
    let brush = Brush {
        radius_px: 12.0,
        ..Default::default()
    };
    // Linear: four times the stroke takes about four times as long (a quadratic select
    // would take sixteen); the fastest of three runs of each, to see past a busy machine.
    let fastest = |points: &[(f32, f32)]| {
        (0..3)
            .map(|_| {
                let t = Instant::now();
                select(&projector, &scene.points, &scene.valid, points, &brush);
                t.elapsed()
            })
            .min()
            .expect("runs")
    };
    let (quarter, whole) = (fastest(&stroke[..250_000]), fastest(&stroke));
    assert!(
        whole < quarter * 9 + Duration::from_millis(30),
        "4× the stroke took {:.1}× as long ({quarter:?} → {whole:?})",
        whole.as_secs_f64() / quarter.as_secs_f64()
    );
    let picked = select(&projector, &scene.points, &scene.valid, &stroke, &brush);
    // The same pixels as the stroke's every 1000th point with a slightly larger brush
    // contains (a superset check that needs no quadratic reference).
    assert!(!picked.is_empty());
    let coarse: Vec<(f32, f32)> = stroke.iter().step_by(1000).copied().collect();
    let wide = select(
        &projector,
        &scene.points,
        &scene.valid,
        &coarse,
        &Brush {
            radius_px: 13.0,
            ..brush
        },
    );
    let wide: std::collections::HashSet<u32> = wide.into_iter().collect();
    assert!(picked.iter().all(|p| wide.contains(p)));
}

#[test]
fn error_messages_name_the_cause_once() {
    let dir = optiworld::scratch::tempdir().expect("tmp");
    let file = dir.path().join("a-file");
    std::fs::write(&file, b"x").expect("write");
    let (ok, _, err) = run(&[
        "export",
        "das",
        s(&scenes().join("teaser")),
        "--out",
        s(&file),
    ]);
    assert!(!ok);
    let os = "File exists";
    assert!(err.contains("cannot create folder"), "{err}");
    assert!(err.matches(os).count() <= 1, "{err}");
}

/// The editor's export (a folder picked in a dialog) goes through the library: into the
/// scene's own folder it may not replace a file the scene reads.
#[test]
fn a_das_export_into_the_scene_folder_never_replaces_a_scene_file() {
    let dir = optiworld::scratch::tempdir().expect("tmp");
    let scene_dir = teaser_copy(dir.path(), "scene");
    let path = scene_dir.join("scene.json");
    let mut m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&path).expect("read")).expect("json");
    let image = m["image"].as_str().expect("image").to_string();
    image::open(scene_dir.join(&image))
        .expect("image")
        .save(scene_dir.join("first_frame.png"))
        .expect("png");
    m["image"] = serde_json::json!("first_frame.png");
    std::fs::write(&path, m.to_string()).expect("write");
    let scene = optiworld::Scene::load(&scene_dir).expect("scene");
    let before = snapshot(&scene_dir);
    let req = optiworld::PlanRequest::new(scene.annotation.clone());
    let optiworld::PlanOutcome::Planned(plan) =
        optiworld::Planner::new().plan(&scene, &req).expect("plan")
    else {
        panic!("no plan");
    };
    let Err(e) = optiworld::export::das::export_das(
        &scene,
        &plan,
        &optiworld::export::das::DasOptions::default(),
        &scene_dir,
    ) else {
        panic!("exported into the scene folder");
    };
    assert!(e.to_string().contains("first_frame.png"), "{e}");
    assert_eq!(snapshot(&scene_dir), before);
}

/// JSON inputs named on the command line are read as regular files only, and within a
/// size: a device never ends and a FIFO blocks its reader.
#[cfg(unix)]
#[test]
fn devices_and_fifos_given_as_json_inputs_are_refused_at_once() {
    let dir = optiworld::scratch::tempdir().expect("tmp");
    let fifo = dir.path().join("fifo.json");
    let made = Command::new("mkfifo").arg(&fifo).status();
    let teaser = scenes().join("teaser");
    let out = dir.path().join("out");
    let mut inputs = vec![PathBuf::from("/dev/zero")];
    if made.is_ok_and(|s| s.success()) {
        inputs.push(fifo);
    }
    let t = Instant::now();
    for input in &inputs {
        let i = s(input);
        for args in [
            vec!["export", "das", s(&teaser), "--plan", i, "--out", s(&out)],
            vec!["dataset", "run", i, "--out", s(&out)],
            vec!["headless", s(&teaser), "--script", i, "--out", s(&out)],
            vec!["evaluate-bench", i, "--out", s(&out)],
        ] {
            run_fails_with(&args, &[i, "not a regular file"]);
        }
    }
    assert!(t.elapsed() < Duration::from_secs(30), "{:?}", t.elapsed());
}

/// The teaser seen from above, from the cup's side, with a partition between the cup and
/// its goal, wider than the workspace and higher than its head room: its face toward the
/// cup is seen from the table up, the goal is free, and no plan reaches it. (Seen edge on
/// from straight above, only its top edge shows, and what is under that edge deeper than
/// the thickness prior is unknown space a plan may cross.)
fn partitioned_teaser(root: &Path) -> PathBuf {
    let eye = optiworld::math::Vec3::new(-0.4, 0.2, 2.6);
    let (s, _) = common::partitioned_teaser(eye);
    let dir = root.join("partitioned");
    optiworld::synth::write_scene(&s, &dir).expect("write");
    dir
}

#[test]
fn a_plan_that_does_not_reach_the_goal_exits_3_unless_partial_plans_are_allowed() {
    let dir = optiworld::scratch::tempdir().expect("tmp");
    let scene = partitioned_teaser(dir.path());
    let plan = dir.path().join("plan.json");
    let o = Command::new(env!("CARGO_BIN_EXE_optiworld"))
        .args(["plan", s(&scene), "--out", s(&plan)])
        .output()
        .expect("spawn");
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(
        o.status.code(),
        Some(3),
        "{err}\n{}",
        String::from_utf8_lossy(&o.stdout)
    );
    assert!(err.contains("does not reach the goal"), "{err}");
    assert!(err.contains("--allow-partial"), "{err}");
    assert!(err.contains("for inspection"), "{err}");
    let saved: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&plan).expect("plan.json")).expect("json");
    assert_eq!(saved["status"], "closest", "{saved}");
    let (ok, out, err) = run(&["plan", s(&scene), "--allow-partial"]);
    assert!(ok, "{err}");
    assert!(out.contains("Closest"), "{out}");
    // Nor is it exported for DaS: nothing is written unless partial plans are allowed.
    let das = dir.path().join("das");
    let o = Command::new(env!("CARGO_BIN_EXE_optiworld"))
        .args(["export", "das", s(&scene), "--out", s(&das)])
        .output()
        .expect("spawn");
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(3), "{err}");
    assert!(!das.exists(), "{err}");
    let (ok, _, err) = run(&[
        "export",
        "das",
        s(&scene),
        "--out",
        s(&das),
        "--allow-partial",
    ]);
    assert!(ok, "{err}");
    assert!(das.join("tracking.mp4").is_file(), "{err}");
    // A plan that reaches its goal (the bundled teaser) exits with 0.
    let (ok, _, err) = run(&["plan", s(&scenes().join("teaser"))]);
    assert!(ok, "{err}");
    // A batch run records it as a failed case.
    let (cases, _) = cases_of(dir.path(), &scene);
    let o = Command::new(env!("CARGO_BIN_EXE_optiworld"))
        .args([
            "dataset",
            "run",
            s(&cases),
            "--out",
            s(&dir.path().join("run")),
        ])
        .output()
        .expect("spawn");
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    let failure = std::fs::read_dir(dir.path().join("run/failures"))
        .expect("ls")
        .next()
        .expect("a failure")
        .expect("entry")
        .path();
    let text = std::fs::read_to_string(failure).expect("read");
    assert!(text.contains("does not reach the goal"), "{text}");
}
