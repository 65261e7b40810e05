//! The planner's work on the bundled scenes, counted and held to a committed baseline
//! (`tests/work_baseline.json`): a counter that grows by more than 10 % fails, whatever
//! the machine's speed or load. Opening a scene, a re-plan after a λ change, a goal click
//! and a hazard stroke, each with its counters ([`optiworld::plan::WorkCounters`]) and
//! the allocations the planning thread made.
//!
//! A change that costs more work on purpose updates the baseline in the same commit
//! (`OPTIWORLD_UPDATE_BASELINE=1 cargo test --release --test work_counters`) and says why
//! in the commit message.

// The one unsafe code of the project: a global allocator that counts, then hands every
// call to the system allocator.
#![allow(unsafe_code)]

mod common;

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::collections::BTreeMap;

use optiworld::plan::work::growth;
use optiworld::plan::{PlanRequest, Planner, WorkCounters};
use optiworld::scene::{Goal, HazardStroke, Role};
use optiworld::{Annotation, Scene};

/// Counts the allocations of each thread (its own count: the planner's helper threads
/// start and stop on timing, the planning thread's work does not).
struct Counting;

thread_local! {
    static ALLOCATIONS: Cell<u64> = const { Cell::new(0) };
}

fn count_one() {
    let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
}

// SAFETY: every call is passed on to the system allocator unchanged.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count_one();
        unsafe { System.alloc(layout) }
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        count_one();
        unsafe { System.alloc_zeroed(layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count_one();
        unsafe { System.realloc(ptr, layout, new_size) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations() -> u64 {
    ALLOCATIONS.with(Cell::get)
}

const BASELINE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/work_baseline.json");
const TOLERANCE: f64 = 0.10;
/// Allocations may differ by a few between machines with other core counts (one more
/// band thread started per parallel pass): growth within this many is not a regression.
const ALLOCATION_SLACK: u64 = 24;

/// One step's counts: the planner's counters and the planning thread's allocations.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Step {
    work: WorkCounters,
    allocations: u64,
}

fn plan_step(planner: &mut Planner, scene: &Scene, annotation: &Annotation) -> Step {
    let before = allocations();
    planner
        .plan(scene, &PlanRequest::new(annotation.clone()))
        .unwrap_or_else(|e| panic!("{}: {e}", scene.name));
    Step {
        work: planner.work(),
        allocations: allocations() - before,
    }
}

/// The pixel of the annotation's first goal.
fn goal_pixel(scene: &Scene, a: &Annotation) -> (i64, i64) {
    let g = &a.goals[0];
    g.pixel
        .map(|p| (p[0] as i64, p[1] as i64))
        .or_else(|| {
            let p = g.point?;
            let (u, v) = scene.intrinsics.project(&optiworld::math::vec3(p))?;
            Some((u as i64, v as i64))
        })
        .expect("goal pixel")
}

/// The mean pixel of the object's mask.
fn object_pixel(scene: &Scene, a: &Annotation) -> (i64, i64) {
    let id = a.object.expect("object");
    let w = scene.width as i64;
    let (mut su, mut sv, mut n) = (0i64, 0i64, 0i64);
    for (k, &l) in scene.label_map.iter().enumerate() {
        if l == id && scene.valid[k] {
            su += k as i64 % w;
            sv += k as i64 / w;
            n += 1;
        }
    }
    (su / n, sv / n)
}

/// Whether pixel (u, v) is a valid point off the object.
fn off_object(scene: &Scene, a: &Annotation, u: i64, v: i64) -> Option<usize> {
    let (w, h) = (scene.width as i64, scene.height as i64);
    if u < 0 || v < 0 || u >= w || v >= h {
        return None;
    }
    let k = (v * w + u) as usize;
    (scene.valid[k] && Some(scene.label_map[k]) != a.object).then_some(k)
}

/// The four steps on one bundled scene at 96³.
fn steps(scene: &Scene) -> BTreeMap<&'static str, Step> {
    let mut base = scene.annotation.clone();
    base.weights.resolution = 96;
    let mut planner = Planner::new();
    let mut out = BTreeMap::new();
    out.insert("open", plan_step(&mut planner, scene, &base));

    let mut replan = base.clone();
    replan.weights.lambda_safe *= 0.7;
    out.insert("replan", plan_step(&mut planner, scene, &replan));

    // A goal click 24 pixels to the side of the annotated goal (the nearest surface
    // pixel off the object along that row).
    let (gu, gv) = goal_pixel(scene, &base);
    let clicked = (0..40)
        .flat_map(|d| [gu + 24 + d, gu - 24 - d])
        .find_map(|u| off_object(scene, &base, u, gv))
        .expect("a pixel to click");
    let mut click = base.clone();
    click.goals = vec![Goal {
        pixel: Some([
            (clicked % scene.width) as u32,
            (clicked / scene.width) as u32,
        ]),
        point: None,
    }];
    out.insert("goal_click", plan_step(&mut planner, scene, &click));

    // A 10-pixel hazard disc on the way from the object to the goal.
    let (ou, ov) = object_pixel(scene, &base);
    let (cu, cv) = ((ou + gu) / 2, (ov + gv) / 2 - 10);
    let pixels = (-10i64..=10)
        .flat_map(|dv| (-10i64..=10).map(move |du| (du, dv)))
        .filter(|(du, dv)| du * du + dv * dv <= 100)
        .filter_map(|(du, dv)| off_object(scene, &base, cu + du, cv + dv))
        .map(|k| k as u32)
        .collect();
    // Painted after the click, as a person does: the same grid, so the obstacle side
    // (occupancy and its distance) is kept and only the hazard side is built.
    let mut stroke = click.clone();
    stroke.hazard_strokes.push(HazardStroke {
        role: Role::SafetyHazard,
        risk: 0.9,
        erase: false,
        pixels,
    });
    out.insert("hazard_stroke", plan_step(&mut planner, scene, &stroke));
    out
}

fn to_json(step: &Step) -> serde_json::Value {
    let mut v = serde_json::to_value(step.work).expect("counters");
    v["allocations"] = step.allocations.into();
    v
}

fn from_json(v: &serde_json::Value) -> Option<Step> {
    Some(Step {
        work: serde_json::from_value(v.clone()).ok()?,
        allocations: v.get("allocations")?.as_u64()?,
    })
}

#[test]
fn work_stays_within_its_baseline() {
    let names = ["chair", "clutter", "droid", "outlet", "shelf", "teaser"];
    let mut measured = BTreeMap::new();
    for name in names {
        let scene = Scene::load(&common::scenes().join(name)).expect("scene");
        measured.insert(name, steps(&scene));
    }
    // Deterministic: the same counts a second time (a counter that depends on timing
    // would make the guard noisy).
    let again = steps(&Scene::load(&common::scenes().join("teaser")).expect("scene"));
    assert_eq!(
        again
            .values()
            .map(|s| s.work)
            .collect::<Vec<WorkCounters>>(),
        measured["teaser"]
            .values()
            .map(|s| s.work)
            .collect::<Vec<WorkCounters>>(),
        "the work counters differ between two runs of the same steps"
    );

    let json = serde_json::json!({
        "about": "Work counters of the bundled scenes at 96³ (tests/work_counters.rs). \
                  Update with OPTIWORLD_UPDATE_BASELINE=1 and say why in the commit.",
        "tolerance": TOLERANCE,
        "scenes": measured
            .iter()
            .map(|(scene, steps)| {
                let steps: serde_json::Map<String, serde_json::Value> = steps
                    .iter()
                    .map(|(step, s)| (step.to_string(), to_json(s)))
                    .collect();
                (scene.to_string(), serde_json::Value::Object(steps))
            })
            .collect::<serde_json::Map<_, _>>(),
    });
    if std::env::var_os("OPTIWORLD_UPDATE_BASELINE").is_some() {
        let text = serde_json::to_string_pretty(&json).expect("json") + "\n";
        std::fs::write(BASELINE, text).expect("write the baseline");
        eprintln!("wrote {BASELINE}");
        return;
    }
    let text = std::fs::read_to_string(BASELINE).expect("tests/work_baseline.json");
    let baseline: serde_json::Value = serde_json::from_str(&text).expect("baseline json");
    let mut regressions = Vec::new();
    let mut shrunk = Vec::new();
    for (scene, steps) in &measured {
        for (step, now) in steps {
            let Some(base) = baseline["scenes"][*scene].get(*step).and_then(from_json) else {
                regressions.push(format!("{scene} {step}: not in the baseline"));
                continue;
            };
            for g in growth(&base.work, &now.work, TOLERANCE) {
                regressions.push(format!("{scene} {step}: {g}"));
            }
            let limit = (base.allocations as f64 * (1.0 + TOLERANCE)) as u64;
            if now.allocations > limit.max(base.allocations + ALLOCATION_SLACK) {
                regressions.push(format!(
                    "{scene} {step}: allocations {} → {}",
                    base.allocations, now.allocations
                ));
            }
            if !growth(&now.work, &base.work, TOLERANCE).is_empty() {
                shrunk.push(format!("{scene} {step}"));
            }
        }
    }
    if !shrunk.is_empty() {
        eprintln!(
            "less work than the baseline in {}: update it (OPTIWORLD_UPDATE_BASELINE=1) to \
             hold the gain",
            shrunk.join(", ")
        );
    }
    assert!(
        regressions.is_empty(),
        "work grew by more than {:.0} % over tests/work_baseline.json:\n  {}\nIf the new \
         work is intended, update the baseline in the same commit \
         (OPTIWORLD_UPDATE_BASELINE=1 cargo test --release --test work_counters) and say \
         why in the commit message.",
        TOLERANCE * 100.0,
        regressions.join("\n  ")
    );
}
