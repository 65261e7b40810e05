//! Datasets at scale: a deterministic list of cases (scenes × goals × variants × sweep
//! values), shards of it run as separate processes by whatever job runner a cluster has
//! (Slurm arrays, Kubernetes Indexed Jobs), resumable, and a verified merge into one
//! dataset that is byte-identical however many shards ran and in whatever order.
//!
//! - A case's id is a hash of its content (scene folder name, a hash of the scene's
//!   input files, goal, variant, weight settings), so ids are stable across machines.
//! - Each case is written to `DIR/cases/<id>/` through a temporary folder renamed into
//!   place: a case is complete or absent, never partial; a re-run skips complete cases.
//! - A case that fails is recorded in `DIR/failures/<id>.json`; the run goes on.
//! - Shard `i` of `n` holds cases `k` with `k mod n = i` of the case list.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

use serde::{Deserialize, Serialize};

use super::ExportError;
use super::das::{self, DasOptions};
use super::dataset::DatasetWriter;
use crate::files::{Input, WriteError, check_output_folder, write_atomic};
use crate::invalid::InvalidValue;
use crate::plan::{Metrics, PlanOutcome, PlanRequest, Planner, Variant};
use crate::scene::Scene;
use crate::scene::weights::WeightSweep;

/// One case of a dataset.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Case {
    pub id: String,
    /// The scene folder as given (relative paths are relative to where `run` starts).
    pub scene: PathBuf,
    pub scene_name: String,
    /// Hash of the scene's input files (hex).
    pub scene_hash: String,
    pub goal_index: usize,
    pub variant: Variant,
    /// Weight settings applied over the annotation's, in order (`NAME=VALUE`).
    pub set: Vec<String>,
}

/// What one finished case holds (`cases/<id>/labels.json`; one line of the merged
/// `labels.jsonl` with its index).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CaseLabel {
    pub id: String,
    pub scene: String,
    pub goal_index: usize,
    pub goal: [f32; 3],
    pub variant: Variant,
    pub weights: crate::plan::Weights,
    pub set: Vec<String>,
    pub metrics: Metrics,
    /// The violation probability over worlds sampled from the default perception model
    /// (`plan::risk`), with its interval and where it concentrates.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub risk: Option<crate::plan::risk::Risk>,
    pub prompt: String,
    /// Whether the DaS inputs were written.
    pub das: bool,
}

fn hex(h: u64) -> String {
    format!("{h:016x}")
}

/// A hash of the scene folder's input files (sorted by name; hidden files such as
/// autosaves excluded).
pub fn scene_hash(dir: &Path) -> Result<String, ExportError> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(|e| ExportError::read(dir, e))?
        .flatten()
        .map(|e| e.path())
        .filter(|p| {
            p.is_file()
                && !p
                    .file_name()
                    .is_some_and(|n| n.to_string_lossy().starts_with('.'))
        })
        .collect();
    files.sort();
    let mut h = crate::editing::annotation_file::content_hash(b"optiworld-scene");
    for f in files {
        let bytes = std::fs::read(&f).map_err(|e| ExportError::read(&f, e))?;
        let name = f
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        h ^= crate::editing::annotation_file::content_hash(name.as_bytes()).rotate_left(7);
        h = h.wrapping_mul(0x100_0000_01b3) ^ crate::editing::annotation_file::content_hash(&bytes);
    }
    Ok(hex(h))
}

fn too_many_cases(scenes: &[PathBuf]) -> ExportError {
    ExportError::format(
        scenes.first().map_or(Path::new("."), PathBuf::as_path),
        format!(
            "scenes × goals × variants × sweep values is more than {MAX_CASES} cases; \
             split the list (fewer sweep steps or scenes per list)"
        ),
    )
}

/// Expands scenes × goals × variants × sweep values into cases, in a deterministic
/// order (scenes as given, then goals, variants, sweep values; the first sweep varies
/// slowest).
pub fn expand(
    scenes: &[PathBuf],
    variants: &[Variant],
    all_goals: bool,
    sweeps: &[WeightSweep],
) -> Result<Vec<Case>, ExportError> {
    let per_goal = sweeps
        .iter()
        .try_fold(variants.len().max(1), |n, s| n.checked_mul(s.values.len()))
        .filter(|&n| n <= MAX_CASES);
    let Some(per_goal) = per_goal else {
        return Err(too_many_cases(scenes));
    };
    let mut combos: Vec<Vec<String>> = vec![Vec::new()];
    for s in sweeps {
        combos = combos
            .into_iter()
            .flat_map(|c| {
                s.values.iter().map(move |v| {
                    let mut c = c.clone();
                    c.push(format!("{}={v}", s.name));
                    c
                })
            })
            .collect();
    }
    let mut out: Vec<Case> = Vec::new();
    // Which scene folder gave each (scene name, input hash): two copies of one scene
    // would give every case twice under one id.
    let mut seen: std::collections::HashMap<(String, String), &PathBuf> = Default::default();
    for dir in scenes {
        let scene = Scene::load(dir)?;
        let hash = scene_hash(dir)?;
        if let Some(first) = seen.insert((scene.name.clone(), hash.clone()), dir) {
            return Err(ExportError::format(
                dir,
                format!(
                    "is the same scene as {} (same name and files), so its cases would \
                     have the same ids; give each scene once",
                    first.display()
                ),
            ));
        }
        let goals = if all_goals {
            scene.annotation.goals.len().max(1)
        } else {
            1
        };
        if out.len() + goals.saturating_mul(per_goal) > MAX_CASES {
            return Err(too_many_cases(scenes));
        }
        for goal_index in 0..goals {
            for &variant in variants {
                for set in &combos {
                    out.push(Case {
                        id: case_id(&scene.name, &hash, goal_index, variant, set),
                        scene: dir.clone(),
                        scene_name: scene.name.clone(),
                        scene_hash: hash.clone(),
                        goal_index,
                        variant,
                        set: set.clone(),
                    });
                }
            }
        }
    }
    Ok(out)
}

/// The most cases one list may hold (`dataset cases` refuses to expand past it): a list
/// is held in memory whole by every shard.
pub const MAX_CASES: usize = 1_000_000;

/// The most shards a run may be split into.
pub const MAX_SHARDS: usize = 100_000;

/// The id of a case's content: a hash of the scene name, the scene's input hash, the
/// goal, the variant and the weight settings (16 lowercase hex digits).
pub fn case_id(
    scene_name: &str,
    scene_hash: &str,
    goal: usize,
    variant: Variant,
    set: &[String],
) -> String {
    let key = serde_json::json!({
        "scene": scene_name, "hash": scene_hash, "goal": goal,
        "variant": variant, "set": set,
    })
    .to_string();
    hex(crate::editing::annotation_file::content_hash(
        key.as_bytes(),
    ))
}

/// Whether `id` has the form [`case_id`] writes: 16 lowercase hex digits (so it is a
/// plain file name, never a path).
pub fn is_case_id(id: &str) -> bool {
    id.len() == 16
        && id
            .bytes()
            .all(|b| b.is_ascii_digit() || (b'a'..=b'f').contains(&b))
}

/// Reads a case list (JSONL). Every id must be the one `dataset cases` gives the case's
/// content (ids become folder names: nothing else is accepted) and appear once.
pub fn read_cases(path: &Path) -> Result<Vec<Case>, ExportError> {
    let text = crate::files::read_text(path).map_err(|e| ExportError::read(path, e))?;
    let mut seen: std::collections::HashMap<String, usize> = std::collections::HashMap::new();
    let mut cases = Vec::new();
    for (i, l) in text.lines().enumerate() {
        if l.trim().is_empty() {
            continue;
        }
        let bad = |why: String| ExportError::format(path, format!("line {}: {why}", i + 1));
        let case: Case = serde_json::from_str(l).map_err(|e| bad(e.to_string()))?;
        if !is_case_id(&case.id) {
            return Err(bad(format!(
                "case id {:?} is not 16 lowercase hex digits (the ids `dataset cases` writes)",
                case.id
            )));
        }
        let expected = case_id(
            &case.scene_name,
            &case.scene_hash,
            case.goal_index,
            case.variant,
            &case.set,
        );
        if case.id != expected {
            return Err(bad(format!(
                "case id {} does not match the case's content (expected {expected}); make \
                 the list again with `dataset cases`",
                case.id
            )));
        }
        if let Some(first) = seen.insert(case.id.clone(), i + 1) {
            return Err(bad(format!("case id {} is also on line {first}", case.id)));
        }
        if cases.len() == MAX_CASES {
            return Err(bad(format!("more than {MAX_CASES} cases")));
        }
        cases.push(case);
    }
    Ok(cases)
}

/// Writes a case list (JSONL), atomically.
pub fn write_cases(path: &Path, cases: &[Case]) -> Result<(), ExportError> {
    let mut text = String::new();
    for c in cases {
        text.push_str(
            &serde_json::to_string(c).map_err(|e| ExportError::format(path, e.to_string()))?,
        );
        text.push('\n');
    }
    write_atomic(path, text.as_bytes()).map_err(Into::into)
}

/// The cases of shard `index` of `count`.
pub fn shard(cases: &[Case], index: usize, count: usize) -> Vec<Case> {
    cases
        .iter()
        .enumerate()
        .filter(|(k, _)| k % count.max(1) == index)
        .map(|(_, c)| c.clone())
        .collect()
}

/// The shard from the job runner's environment: `SLURM_ARRAY_TASK_ID` /
/// `SLURM_ARRAY_TASK_COUNT` (Slurm arrays), else `JOB_COMPLETION_INDEX` with `count`
/// or `OPTIWORLD_SHARD_COUNT` (Kubernetes Indexed Jobs), else 0 of 1.
pub fn shard_from_env(count: Option<usize>) -> Result<(usize, usize), InvalidValue> {
    let var = |k: &str| std::env::var(k).ok().filter(|v| !v.trim().is_empty());
    let num = |k: &str, v: String| {
        v.trim()
            .parse::<usize>()
            .map_err(|_| InvalidValue::new(format!("{k}={v:?}"), "is not a number"))
    };
    let pair = if let Some(id) = var("SLURM_ARRAY_TASK_ID") {
        let n = var("SLURM_ARRAY_TASK_COUNT").ok_or_else(|| {
            InvalidValue::new(
                "SLURM_ARRAY_TASK_ID",
                "is set but SLURM_ARRAY_TASK_COUNT is not",
            )
        })?;
        (
            num("SLURM_ARRAY_TASK_ID", id)?,
            num("SLURM_ARRAY_TASK_COUNT", n)?,
        )
    } else if let Some(id) = var("JOB_COMPLETION_INDEX") {
        let n = match count {
            Some(n) => n,
            None => num(
                "OPTIWORLD_SHARD_COUNT",
                var("OPTIWORLD_SHARD_COUNT").ok_or_else(|| {
                    InvalidValue::new(
                        "JOB_COMPLETION_INDEX",
                        "is set: give --shard-count or OPTIWORLD_SHARD_COUNT",
                    )
                })?,
            )?,
        };
        (num("JOB_COMPLETION_INDEX", id)?, n)
    } else {
        (0, 1)
    };
    check_shard(&format!("shard {}/{}", pair.0, pair.1), pair)
}

/// Parses `I/N`.
pub fn parse_shard(s: &str) -> Result<(usize, usize), InvalidValue> {
    let what = format!("--shard {s:?}");
    let bad = || InvalidValue::new(&what, "expected I/N");
    let (i, n) = s.split_once('/').ok_or_else(bad)?;
    let pair = (
        i.trim().parse().map_err(|_| bad())?,
        n.trim().parse().map_err(|_| bad())?,
    );
    check_shard(&what, pair)
}

/// Shard `I/N` with N ≤ [`MAX_SHARDS`] and I within 0..N.
fn check_shard(what: &str, (i, n): (usize, usize)) -> Result<(usize, usize), InvalidValue> {
    if n > MAX_SHARDS {
        return Err(InvalidValue::new(
            what,
            format!("at most {MAX_SHARDS} shards"),
        ));
    }
    if n == 0 || i >= n {
        return Err(InvalidValue::new(what, "I must be within 0..N"));
    }
    Ok((i, n))
}

/// The folder of a finished case.
pub fn case_dir(out: &Path, id: &str) -> PathBuf {
    out.join("cases").join(id)
}

/// Whether a case is complete (its folder exists: it was renamed into place whole). The
/// case folder and its `labels.json` must be real (no symbolic link: a planted link
/// would make another folder's files a case of this run).
pub fn is_done(out: &Path, id: &str) -> bool {
    let dir = case_dir(out, id);
    crate::files::is_real_folder(&out.join("cases"))
        && crate::files::is_real_folder(&dir)
        && std::fs::symlink_metadata(dir.join("labels.json")).is_ok_and(|m| m.is_file())
}

/// Checks a run before anything is written: ids become folder names (each a case id,
/// once) and the scenes are read while cases are written (`out` apart from every one).
pub fn check_run(cases: &[Case], out: &Path) -> Result<(), ExportError> {
    let mut seen = std::collections::HashSet::new();
    let mut scenes = std::collections::BTreeSet::new();
    for c in cases {
        if !is_case_id(&c.id) {
            return Err(ExportError::format(
                out,
                format!("case id {:?} is not 16 lowercase hex digits", c.id),
            ));
        }
        if !seen.insert(c.id.as_str()) {
            return Err(ExportError::format(
                out,
                format!("case id {} appears twice", c.id),
            ));
        }
        scenes.insert(c.scene.as_path());
    }
    for scene in scenes {
        check_output_folder("--out", out, &[Input::Folder(scene)])?;
    }
    Ok(())
}

/// What a run did.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RunSummary {
    pub done: usize,
    pub skipped: usize,
    pub failed: usize,
    /// The failed cases' ids with why, sorted by id.
    pub failures: Vec<(String, String)>,
}

/// Runs `cases` into `out` with `jobs` worker threads (each plans its cases on its own
/// planner), writing DaS inputs when `das`. `progress` is called after every case with
/// (finished, total).
pub fn run(
    cases: &[Case],
    out: &Path,
    das: bool,
    style: &DasOptions,
    jobs: usize,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<RunSummary, ExportError> {
    check_run(cases, out)?;
    crate::files::create_output_folders(out, &["cases", "failures"])
        .map_err(ExportError::folder)?;
    let next = AtomicUsize::new(0);
    let finished = AtomicUsize::new(0);
    let (done, skipped, failed) = (
        AtomicUsize::new(0),
        AtomicUsize::new(0),
        AtomicUsize::new(0),
    );
    let failures = std::sync::Mutex::new(Vec::new());
    std::thread::scope(|s| {
        for _ in 0..jobs.max(1) {
            s.spawn(|| {
                let mut planner = Planner::new();
                let mut scenes: BTreeMap<PathBuf, (Scene, String)> = BTreeMap::new();
                loop {
                    let k = next.fetch_add(1, Ordering::Relaxed);
                    let Some(case) = cases.get(k) else { break };
                    if is_done(out, &case.id) {
                        skipped.fetch_add(1, Ordering::Relaxed);
                    } else {
                        match run_case(case, out, das, style, &mut planner, &mut scenes) {
                            Ok(()) => {
                                done.fetch_add(1, Ordering::Relaxed);
                                let _ = std::fs::remove_file(
                                    out.join("failures").join(format!("{}.json", case.id)),
                                );
                            }
                            Err(e) => {
                                failed.fetch_add(1, Ordering::Relaxed);
                                let f = out.join("failures").join(format!("{}.json", case.id));
                                let body = serde_json::json!({"id": case.id, "case": case,
                                                              "error": e});
                                let _ = write_atomic(&f, body.to_string().as_bytes());
                                if let Ok(mut list) = failures.lock() {
                                    list.push((case.id.clone(), e));
                                }
                            }
                        }
                    }
                    progress(finished.fetch_add(1, Ordering::Relaxed) + 1, cases.len());
                }
            });
        }
    });
    let mut failures = failures.into_inner().unwrap_or_default();
    failures.sort();
    Ok(RunSummary {
        done: done.into_inner(),
        skipped: skipped.into_inner(),
        failed: failed.into_inner(),
        failures,
    })
}

/// Plans one case and writes it whole: into a temporary folder, renamed into place.
fn run_case(
    case: &Case,
    out: &Path,
    das: bool,
    style: &DasOptions,
    planner: &mut Planner,
    scenes: &mut BTreeMap<PathBuf, (Scene, String)>,
) -> Result<(), String> {
    if !scenes.contains_key(&case.scene) {
        let scene = Scene::load(&case.scene).map_err(|e| e.to_string())?;
        let hash = scene_hash(&case.scene).map_err(|e| e.to_string())?;
        scenes.insert(case.scene.clone(), (scene, hash));
    }
    let (scene, hash) = &scenes[&case.scene];
    // The id names the scene's files as `dataset cases` read them: a scene edited since
    // is another case, not this one.
    if *hash != case.scene_hash {
        return Err(format!(
            "scene {} changed since `dataset cases` listed it (its files hash to {hash}, the \
             case list says {}); make the case list again",
            case.scene.display(),
            case.scene_hash
        ));
    }
    // Not `for_goal`: a case naming a goal the scene lacks is an error, not another goal.
    let mut req = PlanRequest {
        variant: case.variant,
        goal_index: case.goal_index,
        risk: Some(crate::plan::risk::PerceptionModel::default()),
        ..PlanRequest::new(scene.annotation.clone())
    };
    for s in &case.set {
        req.annotation
            .weights
            .set_from_str(s)
            .map_err(|e| format!("set {s}: {e}"))?;
    }
    let plan = match planner.plan(scene, &req).map_err(|e| e.to_string())? {
        PlanOutcome::Planned(p) => p,
        PlanOutcome::NoPlan(why) => return Err(format!("no plan: {why}")),
    };
    if let Some(why) = plan.unreached() {
        return Err(why);
    }
    let dst = case_dir(out, &case.id);
    if std::fs::symlink_metadata(&dst).is_ok() {
        // Not complete (a complete case is skipped before planning), and every case this
        // tool writes is renamed into place whole: the folder is someone else's.
        return Err(format!(
            "{} exists but is not a complete case; move it away and run again",
            dst.display()
        ));
    }
    // This process's own temporary folder (`.tmp-<id>-<pid>`): the only folder a run
    // ever removes.
    let tmp = out
        .join("cases")
        .join(format!(".tmp-{}-{}", case.id, std::process::id()));
    std::fs::create_dir(&tmp).map_err(|e| format!("{}: {e}", tmp.display()))?;
    let result = (|| -> Result<(), String> {
        let e = |e: &dyn std::fmt::Display| e.to_string();
        plan.save(&tmp.join("plan.json")).map_err(|x| e(&x))?;
        let prompt = match &style.prompt {
            Some(text) => das::one_line(text),
            None => das::das_prompt(scene, &plan, style.prompt_from),
        };
        if das {
            das::write_das_sample(
                scene,
                &plan,
                style.fit,
                &tmp.join("first_frame.png"),
                &tmp.join("tracking.mp4"),
            )
            .map_err(|x| e(&x))?;
            write_atomic(&tmp.join("prompt.txt"), format!("{prompt}\n").as_bytes())
                .map_err(|x| e(&x))?;
        }
        let label = CaseLabel {
            id: case.id.clone(),
            scene: case.scene_name.clone(),
            goal_index: plan.goal_index,
            goal: plan.goal,
            variant: plan.variant,
            weights: plan.weights,
            set: case.set.clone(),
            metrics: plan.metrics,
            risk: plan.risk.clone(),
            prompt,
            das,
        };
        // labels.json last: the mark of a complete case.
        write_atomic(
            &tmp.join("labels.json"),
            serde_json::to_string(&label).map_err(|x| e(&x))?.as_bytes(),
        )
        .map_err(|x| e(&x))?;
        // Onto a missing name only: a folder that appeared meanwhile (another process
        // finished the same case) is not replaced.
        if std::fs::symlink_metadata(&dst).is_ok() {
            return Err(format!("{} appeared while the case ran", dst.display()));
        }
        std::fs::rename(&tmp, &dst).map_err(|x| e(&x))
    })();
    if result.is_err() {
        let _ = std::fs::remove_dir_all(&tmp);
    }
    result
}

/// Done / failed / missing ids of `cases` under `out`.
pub fn status(cases: &[Case], out: &Path) -> (Vec<String>, Vec<String>, Vec<String>) {
    let (mut done, mut failed, mut missing) = (Vec::new(), Vec::new(), Vec::new());
    for c in cases {
        if is_done(out, &c.id) {
            done.push(c.id.clone());
        } else if out
            .join("failures")
            .join(format!("{}.json", c.id))
            .is_file()
        {
            failed.push(c.id.clone());
        } else {
            missing.push(c.id.clone());
        }
    }
    (done, failed, missing)
}

/// Merges a complete run: `labels.jsonl` in case order and, when the cases hold DaS
/// inputs, DaS's dataset layout (`prompt.txt`, `images.txt`, `trackings.txt`,
/// `videos.txt`, `images/`, `tracking/`). Refuses with the missing and failed ids when
/// the run is incomplete. The output depends only on the case list and the cases.
pub fn merge(cases: &[Case], out: &Path) -> Result<usize, MergeError> {
    let (_, failed, missing) = status(cases, out);
    if !failed.is_empty() || !missing.is_empty() {
        return Err(MergeError::Incomplete { missing, failed });
    }
    let mut labels = Vec::with_capacity(cases.len());
    for c in cases {
        labels.push(read_case(c, out)?);
    }
    // Every case is complete, so no shard writes here any more: what a killed shard left
    // half-written is debris, not part of the dataset.
    remove_leftovers(out)?;
    // One setting for the whole run: a dataset with some cases' DaS files and not
    // others' would list labels and prompts for samples it does not hold.
    let with_das = labels.iter().filter(|l| l.das).count();
    if with_das > 0 && with_das < labels.len() {
        let first_without = labels.iter().find(|l| !l.das).map_or("", |l| l.id.as_str());
        return Err(ExportError::format(
            out.join("cases"),
            format!(
                "{with_das} of {} cases were run with --das and the others without (first: \
                 {first_without}); run every shard with the same options (move cases/ aside \
                 and run again)",
                labels.len()
            ),
        )
        .into());
    }
    let mut writer = if labels.iter().any(|l| l.das) {
        DatasetWriter::create(out)?
    } else {
        DatasetWriter::labels_only(out)
    };
    for (i, label) in labels.iter().enumerate() {
        let mut v = serde_json::to_value(label)
            .map_err(|e| ExportError::format(out, format!("cannot serialise labels: {e}")))?;
        v["index"] = serde_json::json!(i);
        if label.das {
            let dir = case_dir(out, &label.id);
            writer.add_rendered(
                &dir.join("first_frame.png"),
                &dir.join("tracking.mp4"),
                &label.prompt,
                v,
            )?;
        } else {
            writer.add_label(v);
        }
    }
    writer.finish()?;
    Ok(cases.len())
}

/// What killed shards left in run folder `out`: the temporary files of writes they did
/// not finish (`.NAME.tmpPID-…` beside the run's own files, the case list's copy among
/// them) and their temporary case folders (`cases/.tmp-ID-PID`). Only names of those
/// two forms, only regular files and real folders (never through a link).
pub fn leftovers(out: &Path) -> Vec<PathBuf> {
    let mut found = Vec::new();
    let mut scan = |dir: &Path, is_leftover: &dyn Fn(&str, &std::fs::FileType) -> bool| {
        let Ok(entries) = std::fs::read_dir(dir) else {
            return;
        };
        for e in entries.flatten() {
            let (Ok(kind), Some(name)) = (e.file_type(), e.file_name().to_str().map(String::from))
            else {
                continue;
            };
            if is_leftover(&name, &kind) {
                found.push(e.path());
            }
        }
    };
    let temporary_file = |name: &str, kind: &std::fs::FileType| {
        kind.is_file() && name.starts_with('.') && name.contains(".tmp")
    };
    scan(out, &temporary_file);
    if crate::files::is_real_folder(&out.join("cases")) {
        scan(&out.join("cases"), &|name, kind| {
            (kind.is_dir() && name.starts_with(".tmp-")) || temporary_file(name, kind)
        });
    }
    found.sort();
    found
}

/// Removes [`leftovers`] of `out`.
fn remove_leftovers(out: &Path) -> Result<(), ExportError> {
    for p in leftovers(out) {
        let removed = if p.is_dir() {
            std::fs::remove_dir_all(&p)
        } else {
            std::fs::remove_file(&p)
        };
        match removed {
            Ok(()) => {}
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
            Err(source) => return Err(WriteError { path: p, source }.into()),
        }
    }
    Ok(())
}

/// Reads and checks one finished case: every file a regular file at its own name (a
/// planted link is refused, not followed), `labels.json` about this very case (its id,
/// scene, goal, variant and settings are the case list's), `plan.json` a valid plan,
/// and with DaS inputs a PNG first frame and an MP4 tracking video.
fn read_case(case: &Case, out: &Path) -> Result<CaseLabel, ExportError> {
    use crate::files::{MAX_TEXT_FILE, read_plain};
    let dir = case_dir(out, &case.id);
    let read = |name: &str, max: u64| {
        let p = dir.join(name);
        read_plain(&p, max).map_err(|e| ExportError::read(&p, e))
    };
    let lp = dir.join("labels.json");
    let text = String::from_utf8(read("labels.json", MAX_TEXT_FILE)?)
        .map_err(|_| ExportError::format(&lp, "not UTF-8 text"))?;
    let label: CaseLabel = serde_json::from_str(&text)
        .map_err(|e| ExportError::format(&lp, format!("invalid case labels JSON: {e}")))?;
    let disagree = |what: &str, got: String, want: String| {
        ExportError::format(
            &lp,
            format!(
                "{what} is {got} but the case list's case {} has {want}: the record is not \
                 this case's; remove the folder and run the case again",
                case.id
            ),
        )
    };
    if label.id != case.id {
        return Err(disagree("id", label.id.clone(), case.id.clone()));
    }
    if label.scene != case.scene_name {
        return Err(disagree(
            "scene",
            label.scene.clone(),
            case.scene_name.clone(),
        ));
    }
    if label.goal_index != case.goal_index {
        return Err(disagree(
            "goal_index",
            label.goal_index.to_string(),
            case.goal_index.to_string(),
        ));
    }
    if label.variant != case.variant {
        return Err(disagree(
            "variant",
            label.variant.to_string(),
            case.variant.to_string(),
        ));
    }
    if label.set != case.set {
        return Err(disagree(
            "set",
            format!("{:?}", label.set),
            format!("{:?}", case.set),
        ));
    }
    let pp = dir.join("plan.json");
    let plan_text = String::from_utf8(read("plan.json", MAX_TEXT_FILE)?)
        .map_err(|_| ExportError::format(&pp, "not UTF-8 text"))?;
    let plan: crate::plan::Plan = serde_json::from_str(&plan_text)
        .map_err(|e| ExportError::format(&pp, format!("not a plan: {e}")))?;
    plan.validate()
        .map_err(|e| ExportError::format(&pp, e.to_string()))?;
    if label.das {
        let png = read("first_frame.png", 64 << 20)?;
        if !png.starts_with(b"\x89PNG\r\n\x1a\n") {
            return Err(ExportError::format(
                dir.join("first_frame.png"),
                "is not a PNG image",
            ));
        }
        let mp4 = read("tracking.mp4", 1 << 30)?;
        if mp4.len() < 12 || &mp4[4..8] != b"ftyp" {
            return Err(ExportError::format(
                dir.join("tracking.mp4"),
                "is not an MP4 video (no `ftyp` box at its start)",
            ));
        }
    }
    Ok(label)
}

/// Why a run could not be merged.
#[derive(Debug, thiserror::Error)]
pub enum MergeError {
    /// Cases are missing or failed: run the missing shards again (complete cases are
    /// skipped).
    #[error(
        "the run is incomplete: {} missing ({}), {} failed ({}); run the missing shards \
         again (complete cases are skipped)",
        missing.len(), first_ids(missing), failed.len(), first_ids(failed)
    )]
    Incomplete {
        missing: Vec<String>,
        failed: Vec<String>,
    },
    /// A case's files could not be read, or the dataset could not be written.
    #[error(transparent)]
    Export(#[from] ExportError),
}

/// The first ten ids, comma-separated.
fn first_ids(ids: &[String]) -> String {
    ids.iter().take(10).cloned().collect::<Vec<_>>().join(", ")
}
