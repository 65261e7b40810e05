//! Hostile inputs, third battery (issue "Reliability III"): planted links, inputs named
//! as outputs, merges that trust their records, lost updates, work bounded by the
//! input's size, and the DaS command line.

mod common;

use std::path::{Path, PathBuf};

use common::{copy_dir, run, run_fails_with, scenes};

fn s(p: &Path) -> &str {
    p.to_str().expect("utf8")
}

fn teaser_copy(root: &Path, name: &str) -> PathBuf {
    let p = root.join(name);
    copy_dir(&scenes().join("teaser"), &p);
    p
}

/// Every file under `dir` with its bytes (links as their targets' names).
fn snapshot(dir: &Path) -> Vec<(PathBuf, Vec<u8>)> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).expect("read_dir").flatten() {
            let p = e.path();
            let meta = std::fs::symlink_metadata(&p).expect("meta");
            if meta.file_type().is_symlink() {
                let t = std::fs::read_link(&p).expect("link");
                out.push((p, t.to_string_lossy().as_bytes().to_vec()));
            } else if meta.is_dir() {
                stack.push(p);
            } else {
                out.push((p.clone(), std::fs::read(&p).expect("read")));
            }
        }
    }
    out.sort();
    out
}

fn edit_json(path: &Path, edit: impl FnOnce(&mut serde_json::Value)) {
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(path).expect("read")).expect("json");
    edit(&mut v);
    std::fs::write(path, serde_json::to_string_pretty(&v).expect("json")).expect("write");
}

/// No module of the library or the command line writes a file but through
/// `files::write_atomic` (exclusive temporaries, never through a link): a writer added
/// later with `std::fs::write`, `File::create`, `fs::copy` or an encoder's own `save`
/// fails here. Test modules and the scratch/fuzzing helpers (which write into their own
/// fresh folders) are left out.
#[test]
fn every_writer_goes_through_the_atomic_writer() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("src");
    let allowed = ["files.rs", "scratch.rs", "fuzzing.rs"];
    let forbidden = [
        "std::fs::write(",
        "fs::write(",
        "File::create(",
        "fs::copy(",
        "NpzWriter::create(",
        ".to_file(",
        "save_to_disk(",
        "RecordingStreamBuilder::new(\"optiworld\")\n        .save(",
    ];
    let mut found = Vec::new();
    let mut stack = vec![root.clone()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).expect("ls").flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
                continue;
            }
            if p.extension().is_none_or(|x| x != "rs")
                || allowed
                    .iter()
                    .any(|a| p.file_name().is_some_and(|n| n == *a))
            {
                continue;
            }
            let text = std::fs::read_to_string(&p).expect("read");
            // The code before the file's test module.
            let code = text.split("#[cfg(test)]").next().unwrap_or("");
            for f in forbidden {
                if code.contains(f) {
                    found.push(format!("{}: {f}", p.display()));
                }
            }
            // Image encoders' `save(path)`: a `.save(` on an image buffer.
            for (i, line) in code.lines().enumerate() {
                let l = line.trim();
                if (l.starts_with("img.save(")
                    || l.starts_with("rgba.save(")
                    || l.starts_with("mask.save(")
                    || l.contains(".to_rgb8().save("))
                    && !l.starts_with("//")
                {
                    found.push(format!("{}:{}: {l}", p.display(), i + 1));
                }
            }
        }
    }
    assert!(found.is_empty(), "writers around write_atomic: {found:#?}");
}

#[test]
fn outputs_replace_planted_links_and_never_write_through_them() {
    let dir = optiworld::scratch::tempdir().expect("tmp");
    let scene = teaser_copy(dir.path(), "scene");
    let victim = dir.path().join("victim.txt");
    std::fs::write(&victim, b"do not touch").expect("write");
    let out = dir.path().join("out");
    std::fs::create_dir_all(&out).expect("mkdir");
    let plan = out.join("plan.json");
    std::os::unix::fs::symlink(&victim, &plan).expect("link");
    let (ok, _, err) = run(&["plan", s(&scene), "--out", s(&plan)]);
    assert!(ok, "{err}");
    assert_eq!(std::fs::read(&victim).expect("victim"), b"do not touch");
    assert!(
        !std::fs::symlink_metadata(&plan)
            .expect("meta")
            .file_type()
            .is_symlink(),
        "the output is a file of its own"
    );

    // A sub-folder of --out that links into the scene: the dataset's `cases/` and the
    // DaS layout's `images/`.
    let before = snapshot(&scene);
    let cases = dir.path().join("cases.jsonl");
    let (ok, _, err) = run(&["dataset", "cases", s(&scene), "--out", s(&cases)]);
    assert!(ok, "{err}");
    let run_dir = dir.path().join("run");
    std::fs::create_dir_all(&run_dir).expect("mkdir");
    std::os::unix::fs::symlink(&scene, run_dir.join("cases")).expect("link");
    run_fails_with(
        &["dataset", "run", s(&cases), "--out", s(&run_dir)],
        &["cases", "symbolic link"],
    );
    let das = dir.path().join("das");
    std::fs::create_dir_all(&das).expect("mkdir");
    std::os::unix::fs::symlink(&scene, das.join("images")).expect("link");
    run_fails_with(
        &["export", "das-dataset", s(&scene), "--out", s(&das)],
        &["images", "symbolic link"],
    );
    assert_eq!(snapshot(&scene), before, "nothing in the scene changed");
}

#[test]
fn inputs_named_as_outputs_are_refused() {
    let dir = optiworld::scratch::tempdir().expect("tmp");
    // The annotation named as the manifest or the MoGe fov file.
    for target in ["scene.json", "fov.json", "./image.jpg"] {
        let scene = teaser_copy(
            dir.path(),
            &format!("ann-{}", target.replace(['/', '.'], "")),
        );
        edit_json(&scene.join("scene.json"), |v| {
            v["annotation"] = serde_json::json!(target);
        });
        let before = snapshot(&scene);
        run_fails_with(
            &["label", s(&scene), "--rename", "3=desk"],
            &["annotation", target.trim_start_matches("./")],
        );
        assert_eq!(snapshot(&scene), before, "{target}");
    }
    // The colour image or a SAM mask named labels.edited.png: a label save would
    // replace it.
    let scene = teaser_copy(dir.path(), "edited-image");
    image::open(scene.join("image.jpg"))
        .expect("jpeg")
        .save(scene.join("labels.edited.png"))
        .expect("png");
    std::fs::remove_file(scene.join("image.jpg")).expect("rm");
    edit_json(&scene.join("scene.json"), |v| {
        v["image"] = serde_json::json!("labels.edited.png");
    });
    let (ok, _, err) = run(&["inspect", s(&scene)]);
    assert!(ok, "the scene itself loads: {err}");
    let before = snapshot(&scene);
    run_fails_with(
        &["label", s(&scene), "--rename", "3=desk"],
        &["labels.edited.png", "`image`"],
    );
    assert_eq!(snapshot(&scene), before);

    // Flag files are inputs: `--route-stroke` and `--rerun` are not `--out`.
    let scene = teaser_copy(dir.path(), "flags");
    let stroke = dir.path().join("stroke.json");
    std::fs::write(
        &stroke,
        r#"{"points": [[200, 200], [300, 150]], "height_m": 0.05}"#,
    )
    .expect("write");
    let stroke_before = std::fs::read(&stroke).expect("read");
    run_fails_with(
        &[
            "plan",
            s(&scene),
            "--route-stroke",
            s(&stroke),
            "--out",
            s(&stroke),
        ],
        &["--out", "input file"],
    );
    assert_eq!(std::fs::read(&stroke).expect("read"), stroke_before);
    let x = dir.path().join("x.json");
    run_fails_with(
        &["plan", s(&scene), "--out", s(&x), "--rerun", s(&x)],
        &["--rerun", "--out"],
    );
    assert!(!x.exists());
    let das = dir.path().join("das-x");
    run_fails_with(
        &[
            "export",
            "das",
            s(&scene),
            "--out",
            s(&das),
            "--rerun",
            s(&das.join("plan.json")),
        ],
        &["--rerun", "--out"],
    );
    // Counterfactual list files.
    let goals = dir.path().join("cf/goals.json");
    std::fs::create_dir_all(goals.parent().expect("parent")).expect("mkdir");
    std::fs::write(&goals, r#"[{"pixel": [366, 160]}]"#).expect("write");
    run_fails_with(
        &[
            "counterfactual",
            s(&scene),
            "--goals",
            s(&goals),
            "--out",
            s(goals.parent().expect("parent")),
        ],
        &["--out", "goals.json"],
    );
    assert!(goals.is_file());
}

/// A finished run to tamper with: two cases of the teaser, with DaS inputs.
fn finished_run(root: &Path, das: bool) -> (PathBuf, Vec<serde_json::Value>) {
    let scene = teaser_copy(root, "scene");
    let cases = root.join("cases.jsonl");
    let (ok, _, err) = run(&[
        "dataset",
        "cases",
        s(&scene),
        "--variants",
        "full,no-safety",
        "--out",
        s(&cases),
    ]);
    assert!(ok, "{err}");
    let out = root.join("run");
    let mut args = vec!["dataset", "run", s(&cases), "--out", s(&out)];
    if das {
        args.push("--das");
    }
    let (ok, _, err) = run(&args);
    assert!(ok, "{err}");
    let lines = std::fs::read_to_string(&cases)
        .expect("cases")
        .lines()
        .map(|l| serde_json::from_str(l).expect("json"))
        .collect();
    (out, lines)
}

#[test]
fn merges_check_every_record_against_the_case_list() {
    let dir = optiworld::scratch::tempdir().expect("tmp");
    let (out, cases) = finished_run(dir.path(), true);
    let id = |i: usize| cases[i]["id"].as_str().expect("id").to_string();
    let case = |i: usize| out.join("cases").join(id(i));
    let (ok, _, err) = run(&["dataset", "merge", s(&out)]);
    assert!(ok, "a good run merges: {err}");
    let keep = |p: &Path| std::fs::read(p).expect("read");
    let restore = |p: &Path, bytes: &[u8]| {
        let _ = std::fs::remove_file(p);
        std::fs::write(p, bytes).expect("write");
    };

    // labels.json's id as a path, and another case's id.
    let labels = case(0).join("labels.json");
    let saved = keep(&labels);
    for (forged, needle) in [
        ("../../outside".to_string(), "id is"),
        (id(1), "not this case's"),
    ] {
        edit_json(&labels, |v| v["id"] = serde_json::json!(forged));
        run_fails_with(&["dataset", "merge", s(&out)], &["labels.json", needle]);
        restore(&labels, &saved);
    }
    // A label of another variant than its case's.
    edit_json(&labels, |v| v["variant"] = serde_json::json!("euclidean"));
    run_fails_with(&["dataset", "merge", s(&out)], &["variant"]);
    restore(&labels, &saved);

    // tracking.mp4 linked to a secret, and one that is text.
    let secret = dir.path().join("secret.mp4");
    std::fs::write(&secret, b"\0\0\0\x18ftypisom secret").expect("write");
    let video = case(1).join("tracking.mp4");
    let saved_video = keep(&video);
    std::fs::remove_file(&video).expect("rm");
    std::os::unix::fs::symlink(&secret, &video).expect("link");
    run_fails_with(
        &["dataset", "merge", s(&out)],
        &["tracking.mp4", "symbolic link"],
    );
    std::fs::remove_file(&video).expect("rm");
    std::fs::write(&video, b"just some text, not a video").expect("write");
    run_fails_with(
        &["dataset", "merge", s(&out)],
        &["tracking.mp4", "not an MP4"],
    );
    restore(&video, &saved_video);

    // A case folder without plan.json.
    let plan = case(0).join("plan.json");
    let saved_plan = keep(&plan);
    std::fs::remove_file(&plan).expect("rm");
    run_fails_with(&["dataset", "merge", s(&out)], &["plan.json"]);
    restore(&plan, &saved_plan);

    // A case folder that is a link to another folder.
    let elsewhere = dir.path().join("elsewhere");
    std::fs::rename(case(1), &elsewhere).expect("mv");
    std::os::unix::fs::symlink(&elsewhere, case(1)).expect("link");
    run_fails_with(&["dataset", "merge", s(&out)], &["incomplete", &id(1)]);
    std::fs::remove_file(case(1)).expect("rm");
    std::fs::rename(&elsewhere, case(1)).expect("mv");

    // One shard with --das, one without.
    edit_json(&labels, |v| v["das"] = serde_json::json!(false));
    run_fails_with(&["dataset", "merge", s(&out)], &["with --das", "without"]);
    restore(&labels, &saved);
    let (ok, _, err) = run(&["dataset", "merge", s(&out)]);
    assert!(ok, "restored, it merges again: {err}");
    assert!(!dir.path().join("outside").exists());
}

#[test]
fn runs_refuse_scenes_edited_since_the_list_and_lists_refuse_copies() {
    let dir = optiworld::scratch::tempdir().expect("tmp");
    let scene = teaser_copy(dir.path(), "scene");
    let cases = dir.path().join("cases.jsonl");
    let (ok, _, err) = run(&["dataset", "cases", s(&scene), "--out", s(&cases)]);
    assert!(ok, "{err}");
    edit_json(&scene.join("annotation.json"), |v| {
        v["weights"]["safe"] = serde_json::json!(0.5)
    });
    let out = dir.path().join("run");
    let (ok, _, err) = run(&["dataset", "run", s(&cases), "--out", s(&out)]);
    assert!(!ok, "the edited scene's case fails");
    let failures: Vec<_> = std::fs::read_dir(out.join("failures"))
        .expect("failures")
        .flatten()
        .collect();
    assert_eq!(failures.len(), 1, "{err}");
    let why = std::fs::read_to_string(failures[0].path()).expect("read");
    assert!(why.contains("changed since"), "{why}");

    let copy = dir.path().join("copy");
    copy_dir(&scene, &copy);
    run_fails_with(
        &["dataset", "cases", s(&scene), s(&copy), "--out", s(&cases)],
        &["same scene", "once"],
    );
}

#[test]
fn two_label_processes_on_one_scene_keep_both_edits() {
    let dir = optiworld::scratch::tempdir().expect("tmp");
    for round in 0..6 {
        let scene = teaser_copy(dir.path(), &format!("scene{round}"));
        let spawn = |arg: &str| {
            std::process::Command::new(env!("CARGO_BIN_EXE_optiworld"))
                .args(["label", s(&scene), "--rename", arg])
                .output()
        };
        let (a, b) = std::thread::scope(|t| {
            let a = t.spawn(|| spawn("3=desk"));
            let b = t.spawn(|| spawn("4=notebook"));
            (a.join().expect("a"), b.join().expect("b"))
        });
        let (a, b) = (a.expect("spawn"), b.expect("spawn"));
        assert!(a.status.success() && b.status.success(), "round {round}");
        let (ok, out, err) = run(&["label", s(&scene), "--list"]);
        assert!(ok, "{err}");
        assert!(
            out.contains("desk") && out.contains("notebook"),
            "round {round}: an edit was lost: {out}"
        );
    }
}

#[test]
fn long_inputs_are_refused_with_their_limits() {
    let dir = optiworld::scratch::tempdir().expect("tmp");
    let scene = teaser_copy(dir.path(), "scene");
    // A 126 KB label name.
    let name = format!("{}cups", "set of ".repeat(18_000));
    let t = std::time::Instant::now();
    run_fails_with(
        &["label", s(&scene), "--rename", &format!("3={name}")],
        &["label name", "at most 200"],
    );
    assert!(t.elapsed().as_secs() < 30);
    // Too many via-points.
    let mut args = vec!["plan".to_string(), s(&scene).to_string()];
    for i in 0..65 {
        args.push("--via-pixel".into());
        args.push(format!("{},{}", 150 + i, 200));
    }
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    run_fails_with(&args, &["via", "at most 64"]);
    // Too many counterfactual cases.
    let yaws = vec!["10"; 300].join(",");
    run_fails_with(
        &[
            "counterfactual",
            s(&scene),
            "--yaws",
            &yaws,
            "--out",
            s(&dir.path().join("cf")),
        ],
        &["--yaws", "at most 256"],
    );
    // A count given as a fraction.
    run_fails_with(
        &["plan", s(&scene), "--set", "resolution=96.5"],
        &["resolution", "whole number"],
    );
}

#[test]
fn das_commands_survive_dashes_cdpath_and_odd_folders() {
    let dir = optiworld::scratch::tempdir().expect("tmp");
    let scene = teaser_copy(dir.path(), "scene");
    let out = dir.path().join("das");
    let prompt = "-- a prompt that begins like an option";
    let flag = format!("--prompt={prompt}");
    let (ok, _, err) = run(&["export", "das", s(&scene), &flag, "--out", s(&out)]);
    assert!(ok, "{err}");
    // A stub DaS that parses as DaS's argparse does.
    let stub = dir.path().join("DiffusionAsShader");
    std::fs::create_dir_all(&stub).expect("mkdir");
    std::fs::write(
        stub.join("demo.py"),
        r#"import argparse, os
p = argparse.ArgumentParser()
for a in ["--input_path", "--prompt", "--tracking_path", "--checkpoint_path", "--output_dir"]:
    p.add_argument(a, required=True)
a = p.parse_args()
assert os.path.isfile(a.input_path) and os.path.isfile(a.tracking_path)
os.makedirs(a.output_dir, exist_ok=True)
open(os.path.join(a.output_dir, "ran.txt"), "w").write(a.prompt)
"#,
    )
    .expect("stub");
    // CDPATH names a folder holding another `das`: `cd das` would go there.
    let decoy = dir.path().join("decoy");
    std::fs::create_dir_all(decoy.join("das")).expect("mkdir");
    let python = ["python3", "python"].into_iter().find(|p| {
        std::process::Command::new(p)
            .arg("--version")
            .output()
            .is_ok()
    });
    let Some(python) = python else {
        eprintln!("no python: das_command.txt not run");
        return;
    };
    let status = std::process::Command::new("sh")
        .arg("das/das_command.txt")
        .current_dir(dir.path())
        .env("DAS_ROOT", &stub)
        .env("PYTHON", python)
        .env("CDPATH", &decoy)
        .output()
        .expect("sh");
    assert!(
        status.status.success(),
        "{}",
        String::from_utf8_lossy(&status.stderr)
    );
    let ran = std::fs::read_to_string(out.join("outputs/ran.txt")).expect("ran");
    assert_eq!(ran, prompt);
    assert!(!decoy.join("das/outputs").exists());

    // A folder ending in a newline, and a prompt longer than one argument holds.
    let odd = dir.path().join("das\n");
    run_fails_with(
        &["export", "das", s(&scene), "--out", s(&odd)],
        &["control character"],
    );
    assert!(!odd.exists() || std::fs::read_dir(&odd).expect("ls").next().is_none());
    // Just over the limit, yet one argument the kernel passes (128 KiB with its NUL).
    let long = "a".repeat(optiworld::export::das::MAX_PROMPT_BYTES + 3);
    run_fails_with(
        &[
            "export",
            "das",
            s(&scene),
            "--prompt",
            &long,
            "--out",
            s(&dir.path().join("das2")),
        ],
        &["prompt", "bytes"],
    );
}

#[test]
fn plans_of_other_scenes_and_via_points_in_hazards_are_caught() {
    let dir = optiworld::scratch::tempdir().expect("tmp");
    let scene = teaser_copy(dir.path(), "scene");
    let plan = dir.path().join("plan.json");
    let (ok, _, err) = run(&["plan", s(&scene), "--out", s(&plan)]);
    assert!(ok, "{err}");
    edit_json(&plan, |v| v["object"] = serde_json::json!(99));
    run_fails_with(
        &[
            "export",
            "das",
            s(&scene),
            "--plan",
            s(&plan),
            "--out",
            s(&dir.path().join("das")),
        ],
        &["label 99", "does not have"],
    );
    assert!(!dir.path().join("das/tracking.mp4").exists());

    // A via-point just above the laptop (a hazard for a cup of water): moved off it
    // with a note, or refused; never planned through in silence.
    let loaded = optiworld::Scene::load(&scene).expect("scene");
    let laptop = loaded
        .labels
        .iter()
        .find(|l| l.name == "laptop")
        .expect("laptop")
        .id;
    let mut px: Vec<(usize, usize)> = (0..loaded.label_map.len())
        .filter(|&i| loaded.label_map[i] == laptop)
        .map(|i| (i % loaded.width, i / loaded.width))
        .collect();
    px.sort();
    let (u, v) = px[px.len() / 2];
    let (ok, out, err) = run(&[
        "plan",
        s(&scene),
        "--via-pixel",
        &format!("{u},{v},0.02"),
        "--json",
    ]);
    if ok {
        let j: serde_json::Value = serde_json::from_str(&out).expect("json");
        let notes = j["notes"].to_string();
        assert!(notes.contains("hazard's reach"), "{notes}");
    } else {
        assert!(err.contains("from a hazard"), "{err}");
    }
}
