//! Sharded dataset runs: shards as separate processes, resumed after `kill -9`, merged
//! byte for byte equal to one unsharded run; failures recorded without stopping the run;
//! an incomplete run is not merged.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_optiworld"))
}

fn ok(cmd: &mut Command) -> String {
    let out = cmd.output().expect("spawn");
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(out.status.success(), "{cmd:?}: {text}");
    text
}

/// `optiworld dataset run CASES --out OUT --das`, to add options to.
fn dataset_run(cases: &Path, out: &Path) -> Command {
    let mut cmd = bin();
    cmd.args(["dataset", "run"])
        .arg(cases)
        .arg("--out")
        .arg(out)
        .arg("--das");
    cmd
}

/// A run of every case in one process (`extra` its options), merged: the reference a
/// sharded, killed or requeued run must equal.
fn single_run(cases: &Path, out: &Path, extra: &[&str]) {
    ok(dataset_run(cases, out).args(extra));
    ok(bin().args(["dataset", "merge"]).arg(out));
}

/// Every file under `dir` except the per-case folders and failures: the merged dataset.
fn merged_files(dir: &Path) -> Vec<(PathBuf, Vec<u8>)> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).expect("read_dir").flatten() {
            let p = e.path();
            let rel = p.strip_prefix(dir).expect("prefix").to_path_buf();
            if rel.starts_with("cases") || rel.starts_with("failures") {
                continue;
            }
            if p.is_dir() {
                stack.push(p);
            } else {
                out.push((rel, std::fs::read(&p).expect("read")));
            }
        }
    }
    out.sort();
    out
}

/// Fails naming every merged file that is missing, extra or different between the two
/// runs (for a text file, its first differing line of each).
fn assert_same_dataset(reference: &Path, other: &Path) {
    let (a, b) = (merged_files(reference), merged_files(other));
    let mut problems = Vec::new();
    let names = |v: &[(PathBuf, Vec<u8>)]| v.iter().map(|(p, _)| p.clone()).collect::<Vec<_>>();
    let (na, nb) = (names(&a), names(&b));
    for p in na.iter().filter(|p| !nb.contains(p)) {
        problems.push(format!("{} only in {}", p.display(), reference.display()));
    }
    for p in nb.iter().filter(|p| !na.contains(p)) {
        problems.push(format!("{} only in {}", p.display(), other.display()));
    }
    for (p, x) in &a {
        let Some((_, y)) = b.iter().find(|(q, _)| q == p) else {
            continue;
        };
        if x == y {
            continue;
        }
        let line = match (std::str::from_utf8(x), std::str::from_utf8(y)) {
            (Ok(x), Ok(y)) => x
                .lines()
                .zip(y.lines())
                .enumerate()
                .find(|(_, (l, m))| l != m)
                .map(|(i, (l, m))| format!(": line {}:\n  {l}\n  {m}", i + 1))
                .unwrap_or_else(|| {
                    format!(": {} vs {} lines", x.lines().count(), y.lines().count())
                }),
            _ => format!(": {} vs {} bytes", x.len(), y.len()),
        };
        problems.push(format!("{} differs{line}", p.display()));
    }
    assert!(
        problems.is_empty(),
        "{} and {} differ:\n{}",
        reference.display(),
        other.display(),
        problems.join("\n")
    );
}

fn make_cases(dir: &Path) -> PathBuf {
    let cases = dir.join("cases.jsonl");
    let scenes = common::scenes();
    ok(bin().args([
        "dataset",
        "cases",
        scenes.join("teaser").to_str().expect("utf8"),
        scenes.join("chair").to_str().expect("utf8"),
        "--variants",
        "full,no-safety",
        "--sweep",
        "safe=1:3:2",
        "--out",
        cases.to_str().expect("utf8"),
    ]));
    cases
}

#[test]
fn three_shards_in_parallel_merge_to_the_single_run_byte_for_byte() {
    let dir = optiworld::scratch::tempdir().expect("tmp");
    let cases = make_cases(dir.path());
    let single = dir.path().join("single");
    single_run(&cases, &single, &["--jobs", "2"]);
    let n = std::fs::read_to_string(&cases)
        .expect("cases")
        .lines()
        .count();
    assert_eq!(common::das_loader(&single), Ok(n));

    let sharded = dir.path().join("sharded");
    let children: Vec<_> = (0..3)
        .map(|i| {
            let mut cmd = dataset_run(&cases, &sharded);
            cmd.args(["--jobs", "1"])
                .env_remove("SLURM_ARRAY_TASK_ID")
                .env_remove("JOB_COMPLETION_INDEX");
            // Shard 0 from --shard, 1 as a Kubernetes Indexed Job, 2 as a Slurm array task.
            match i {
                0 => cmd.args(["--shard", "0/3"]),
                1 => cmd
                    .env("JOB_COMPLETION_INDEX", "1")
                    .env("OPTIWORLD_SHARD_COUNT", "3"),
                _ => cmd
                    .env("SLURM_ARRAY_TASK_ID", "2")
                    .env("SLURM_ARRAY_TASK_COUNT", "3"),
            };
            cmd.stdout(std::process::Stdio::piped())
                .stderr(std::process::Stdio::piped())
                .spawn()
                .expect("spawn")
        })
        .collect();
    // All three run at once, writing into the same folder.
    for c in children {
        let out = c.wait_with_output().expect("wait");
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    let status = ok(bin()
        .args(["dataset", "status"])
        .arg(&sharded)
        .args(["--shards", "3"]));
    assert!(status.contains("| 2/3 |"), "{status}");
    ok(bin().args(["dataset", "merge"]).arg(&sharded));
    let a = merged_files(&single);
    assert!(a.iter().any(|(p, _)| p.ends_with("labels.jsonl")));
    assert!(a.iter().any(|(p, _)| p.starts_with("tracking")));
    assert_same_dataset(&single, &sharded);
}

#[cfg(unix)]
#[test]
fn a_killed_shard_resumes_only_the_missing_cases_and_failures_do_not_stop_the_run() {
    let dir = optiworld::scratch::tempdir().expect("tmp");
    let cases = make_cases(dir.path());
    let reference = dir.path().join("reference");
    single_run(&cases, &reference, &["--jobs", "1"]);

    let out = dir.path().join("killed");
    let mut child = dataset_run(&cases, &out)
        .args(["--jobs", "1"])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .expect("spawn");
    let done = |d: &Path| {
        std::fs::read_dir(d.join("cases"))
            .map(|r| {
                // Complete cases: not a killed process's temporary folder, which may
                // hold its labels.json just before the rename.
                r.flatten()
                    .filter(|e| !e.file_name().to_string_lossy().starts_with(".tmp-"))
                    .filter(|e| e.path().join("labels.json").is_file())
                    .count()
            })
            .unwrap_or(0)
    };
    let t = Instant::now();
    while done(&out) < 2 && t.elapsed() < Duration::from_secs(60) {
        std::thread::sleep(Duration::from_millis(5));
    }
    child.kill().expect("kill -9");
    child.wait().expect("reap");
    let before = done(&out);
    assert!(
        (2..8).contains(&before),
        "{before} cases done before the kill"
    );
    // An incomplete run is not merged.
    let refused = bin()
        .args(["dataset", "merge"])
        .arg(&out)
        .output()
        .expect("merge");
    assert!(!refused.status.success());
    assert!(String::from_utf8_lossy(&refused.stderr).contains("missing"));
    // Restarted: only the missing cases run.
    let text = ok(dataset_run(&cases, &out).args(["--jobs", "1"]));
    assert!(
        text.contains(&format!("{} done, {before} already complete", 8 - before)),
        "{text}"
    );
    ok(bin().args(["dataset", "merge"]).arg(&out));
    assert_same_dataset(&reference, &out);

    // A case that cannot run lands in failures/ and the others still complete.
    let bad = dir.path().join("bad.jsonl");
    let mut lines: Vec<String> = std::fs::read_to_string(&cases)
        .expect("cases")
        .lines()
        .map(String::from)
        .collect();
    let mut case: optiworld::export::batch::Case = serde_json::from_str(&lines[1]).expect("json");
    case.set = vec!["nonsense=1".into()];
    // The id a case list made by `dataset cases` would give this content.
    case.id = optiworld::export::batch::case_id(
        &case.scene_name,
        &case.scene_hash,
        case.goal_index,
        case.variant,
        &case.set,
    );
    let badcase = case.id.clone();
    lines[1] = serde_json::to_string(&case).expect("json");
    std::fs::write(&bad, lines.join("\n")).expect("bad");
    let out = dir.path().join("with-failure");
    let run = bin()
        .args(["dataset", "run"])
        .arg(&bad)
        .arg("--out")
        .arg(&out)
        .args(["--jobs", "2"])
        .output()
        .expect("run");
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&run.stdout),
        String::from_utf8_lossy(&run.stderr)
    );
    // Exit code 2: the run finished, some cases failed.
    assert_eq!(run.status.code(), Some(2), "{text}");
    assert!(
        text.contains("7 done") && text.contains("1 failed"),
        "{text}"
    );
    // The log names the failed case and why (what a cluster job's log shows).
    assert!(
        text.contains(&format!("case {badcase} failed: ")) && text.contains("nonsense"),
        "{text}"
    );
    let failure =
        std::fs::read_to_string(out.join(format!("failures/{badcase}.json"))).expect("failure");
    assert!(failure.contains("nonsense"), "{failure}");
    let refused = bin()
        .args(["dataset", "merge"])
        .arg(&out)
        .output()
        .expect("merge");
    assert!(!refused.status.success());
    assert!(String::from_utf8_lossy(&refused.stderr).contains(&badcase));
}

/// The Slurm job array on a real Slurm (one node): `sbatch --array=0-2` of
/// `assets/cluster/slurm_array.sh`, one task cancelled while it runs and requeued, the
/// array waited for; every task's log reads its progress, `dataset status` shows every
/// shard done, and the merge equals one unsharded run byte for byte. Needs a running
/// Slurm (`.ci/slurm start DIR`, which CI runs, gives its `SLURM_CONF`): without
/// `OPTIWORLD_SLURM_CONF` the test says it is skipped.
/// A shard killed inside its first write (the case list's copy: where a Slurm
/// `scancel` lands when it cancels a task that has just started) leaves a temporary file
/// in the run folder; `dataset status` says so, and `dataset merge` removes it with the
/// killed shard's temporary case folders, so the dataset is the single run's, byte for
/// byte.
#[cfg(unix)]
#[test]
fn a_shard_killed_inside_a_write_leaves_nothing_in_the_merged_dataset() {
    let dir = optiworld::scratch::tempdir().expect("tmp");
    let cases = make_cases(dir.path());
    let single = dir.path().join("single");
    single_run(&cases, &single, &["--shard", "0/1"]);

    let out = dir.path().join("killed");
    let mut child = dataset_run(&cases, &out)
        .args(["--shard", "1/3"])
        .env("OPTIWORLD_FAULT_HOLD_WRITE", "cases.jsonl")
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .expect("spawn");
    let held = out.join(".cases.jsonl.held");
    let t = Instant::now();
    while !held.exists() {
        assert!(
            t.elapsed() < Duration::from_secs(60),
            "the write was not held"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
    child.kill().expect("kill -9");
    child.wait().expect("reap");
    std::fs::remove_file(&held).expect("the test's own marker");
    // A killed case too: its temporary folder, as a kill inside a case leaves it.
    std::fs::create_dir_all(out.join("cases/.tmp-0123456789abcdef-4242")).expect("mkdir");
    std::fs::write(out.join("cases/.tmp-0123456789abcdef-4242/plan.json"), b"{").expect("w");
    for shard in ["0/3", "1/3", "2/3"] {
        ok(dataset_run(&cases, &out).args(["--shard", shard]));
    }
    let status = ok(bin().args(["dataset", "status"]).arg(&out));
    assert!(
        status.contains("2 temporary file(s) left by killed shards"),
        "{status}"
    );
    ok(bin().args(["dataset", "merge"]).arg(&out));
    assert!(optiworld::export::batch::leftovers(&out).is_empty());
    assert_same_dataset(&single, &out);
}

#[test]
fn the_slurm_array_requeued_merges_to_the_single_run() {
    let Some(conf) = std::env::var_os("OPTIWORLD_SLURM_CONF") else {
        common::skipped("no Slurm (OPTIWORLD_SLURM_CONF unset; `.ci/slurm start DIR` starts one)");
        return;
    };
    let slurm = |program: &str, args: &[&str]| -> String {
        let out = Command::new(program)
            .args(args)
            .env("SLURM_CONF", &conf)
            .env("OPTIWORLD", env!("CARGO_BIN_EXE_optiworld"))
            .output()
            .unwrap_or_else(|e| panic!("{program}: {e}"));
        let text = String::from_utf8_lossy(&out.stdout).into_owned();
        assert!(
            out.status.success(),
            "{program} {args:?}: {text}{}",
            String::from_utf8_lossy(&out.stderr)
        );
        text
    };
    let dir = optiworld::scratch::tempdir().expect("tmp");
    let cases = make_cases(dir.path());
    let single = dir.path().join("single");
    single_run(&cases, &single, &["--shard", "0/1"]);

    let out = dir.path().join("slurm-run");
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/cluster/slurm_array.sh");
    let logs = dir.path().join("task-%A_%a.log");
    let s = |p: &Path| p.to_str().expect("utf8").to_string();
    let submitted = slurm(
        "sbatch",
        &[
            "--parsable",
            "--array=0-2",
            // The script asks for 4 cores and 8 GB; a CI node has fewer.
            "--cpus-per-task=1",
            "--mem=1G",
            &format!("--output={}", s(&logs)),
            &s(&script),
            &s(&cases),
            &s(&out),
        ],
    );
    let job = submitted
        .trim()
        .split(';')
        .next()
        .expect("job id")
        .to_string();
    let task = format!("{job}_1");
    let state = |id: &str| slurm("squeue", &["-h", "-j", id, "-t", "all", "-o", "%T"]);
    let wait = |what: &str, done: &dyn Fn() -> bool| {
        let start = Instant::now();
        while !done() {
            assert!(
                start.elapsed() < Duration::from_secs(300),
                "{what} within 300 s"
            );
            std::thread::sleep(Duration::from_millis(50));
        }
    };
    // Cancel task 1 while it runs (or, on a fast machine, once it has run), then
    // requeue it: it runs again and skips its complete cases.
    wait("task 1 running", &|| {
        let st = state(&task);
        st.contains("RUNNING") || st.contains("COMPLETED")
    });
    slurm("scancel", &[&task]);
    wait("task 1 ended", &|| {
        let st = state(&task);
        !st.contains("RUNNING") && !st.contains("COMPLETING")
    });
    slurm("scontrol", &["requeue", &task]);
    // A requeued job waits two minutes before it is eligible again; not here.
    slurm(
        "scontrol",
        &["update", &format!("jobid={task}"), "StartTime=now"],
    );
    wait("the array", &|| {
        slurm(
            "squeue",
            &["-h", "-j", &job, "-t", "PD,R,CG,CF", "-o", "%i"],
        )
        .trim()
        .is_empty()
    });
    let shown = slurm("scontrol", &["show", "job", &task]);
    assert!(shown.contains("Restarts=1"), "{shown}");
    let states = slurm("squeue", &["-h", "-j", &job, "-t", "all", "-o", "%i %T"]);
    assert!(
        states.lines().all(|l| l.ends_with("COMPLETED")) && states.lines().count() == 3,
        "{states}"
    );
    for t in 0..3 {
        let log = std::fs::read_to_string(dir.path().join(format!("task-{job}_{t}.log")))
            .expect("task log");
        assert!(
            log.contains(&format!("shard {t}/3:")),
            "task {t}'s log: {log}"
        );
    }
    let status = ok(bin()
        .args(["dataset", "status"])
        .arg(&out)
        .args(["--shards", "3"]));
    for t in 0..3 {
        let row = status
            .lines()
            .find(|l| l.starts_with(&format!("| {t}/3 |")))
            .unwrap_or_else(|| panic!("{status}"));
        assert!(row.ends_with("| 0 | 0 |"), "shard {t} not all done: {row}");
    }
    ok(bin().args(["dataset", "merge"]).arg(&out));
    assert_same_dataset(&single, &out);
}

/// The Kubernetes Job file as Kubernetes reads it (YAML, parsed) agrees with the CLI:
/// its command runs as `dataset run` with the shard the Job's variables give, its image
/// is the one the Containerfile builds, and the Containerfile builds with the flags CI
/// tests the core with.
#[test]
fn the_kubernetes_job_and_the_containerfile_agree_with_the_cli() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let job_file = root.join("assets/cluster/k8s_indexed_job.yaml");
    let parsed = Command::new("python3")
        .args([
            "-c",
            "import json, sys, yaml; print(json.dumps(yaml.safe_load(open(sys.argv[1]))))",
        ])
        .arg(&job_file)
        .output();
    let job: serde_json::Value = match parsed {
        Ok(o) if o.status.success() => serde_json::from_slice(&o.stdout).expect("json"),
        _ => {
            assert!(
                std::env::var_os("OPTIWORLD_REQUIRE_PYTHON_DECODERS").is_none(),
                "python3 with PyYAML is required here"
            );
            common::skipped("python3 with PyYAML is not installed");
            return;
        }
    };
    assert_eq!(job["kind"], "Job");
    let spec = &job["spec"];
    assert_eq!(spec["completionMode"], "Indexed");
    let completions = spec["completions"].as_u64().expect("completions");
    let pod = &spec["template"]["spec"];
    let container = &pod["containers"][0];
    let strings = |v: &serde_json::Value| -> Vec<String> {
        v.as_array()
            .expect("list")
            .iter()
            .map(|s| s.as_str().expect("string").to_string())
            .collect()
    };
    let command = strings(&container["command"]);
    let env: Vec<(String, String)> = container["env"]
        .as_array()
        .expect("env")
        .iter()
        .map(|e| {
            let s = |k: &str| e[k].as_str().expect("env entry").to_string();
            (s("name"), s("value"))
        })
        .collect();
    assert!(
        env.contains(&("OPTIWORLD_SHARD_COUNT".into(), completions.to_string())),
        "the shard count must equal completions ({completions}): {env:?}"
    );
    assert_eq!(command[0], "optiworld");
    let mount = container["volumeMounts"][0]["mountPath"]
        .as_str()
        .expect("mount");

    // The command, run as a pod runs it (the volume here, the first and last index).
    let dir = optiworld::scratch::tempdir().expect("tmp");
    let data = dir.path().join("data");
    std::fs::create_dir_all(&data).expect("mkdir");
    ok(bin().args([
        "dataset",
        "cases",
        common::scenes().join("teaser").to_str().expect("utf8"),
        "--variants",
        "full,no-safety",
        "--out",
        data.join("cases.jsonl").to_str().expect("utf8"),
    ]));
    for index in [0, completions - 1] {
        let args: Vec<String> = command[1..]
            .iter()
            .map(|a| a.replace(mount, data.to_str().expect("utf8")))
            .collect();
        let text = ok(bin()
            .args(&args)
            .envs(env.iter().cloned())
            .env("JOB_COMPLETION_INDEX", index.to_string()));
        assert!(
            text.contains(&format!("shard {index}/{completions}:")),
            "index {index}: {text}"
        );
    }

    // The image the Job names is the one the Containerfile's build makes, with the
    // binary on PATH, built as CI tests the core (release, no default features).
    let containerfile = std::fs::read_to_string(root.join("Containerfile")).expect("Containerfile");
    let image = container["image"].as_str().expect("image");
    assert!(
        containerfile.contains(&format!("-t {image} ")),
        "the Containerfile does not build {image}"
    );
    let build = containerfile
        .lines()
        .find(|l| l.starts_with("RUN cargo build"))
        .expect("a cargo build step");
    let ci = std::fs::read_to_string(root.join(".ci/run")).expect(".ci/run");
    let tested = ci
        .lines()
        .find(|l| l.starts_with("cargo test") && l.contains("--no-default-features"))
        .expect("CI tests the core without default features");
    for flag in ["--release", "--no-default-features"] {
        assert!(
            build.split_whitespace().any(|f| f == flag),
            "{build}: no {flag}"
        );
        assert!(
            tested.split_whitespace().any(|f| f == flag),
            "{tested}: no {flag}"
        );
    }
    assert!(
        containerfile.contains("/src/target/release/optiworld /usr/local/bin/optiworld"),
        "the runtime stage puts optiworld on PATH"
    );
}
