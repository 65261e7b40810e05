//! Counterfactual sets: a λ_safe sweep, two goals, and labels that match the plans.

mod common;

use common::{run, scenes};
use optiworld::Plan;
use optiworld::math::vec3;

fn labels(dir: &std::path::Path) -> Vec<serde_json::Value> {
    std::fs::read_to_string(dir.join("labels.jsonl"))
        .expect("labels")
        .lines()
        .map(|l| serde_json::from_str(l).expect("json"))
        .collect()
}

#[test]
fn safety_sweep_enters_the_hazard_only_without_safety() {
    let dir = optiworld::scratch::tempdir().expect("tmp");
    let (ok, _, err) = run(&[
        "counterfactual",
        scenes().join("teaser").to_str().expect("utf8"),
        "--sweep",
        "safe=0:3:2",
        "--out",
        dir.path().to_str().expect("utf8"),
    ]);
    assert!(ok, "{err}");
    let l = labels(dir.path());
    assert_eq!(l.len(), 2);
    assert_eq!(l[0]["weights"]["safe"], 0.0);
    assert_eq!(
        l[0]["metrics"]["violation"], true,
        "λ_safe = 0 should enter the hazard region"
    );
    assert_eq!(
        l[1]["metrics"]["violation"], false,
        "the default λ_safe should not"
    );
    // Labels match the saved plans exactly.
    for line in &l {
        let p = Plan::load(&dir.path().join(line["plan"].as_str().expect("plan"))).expect("plan");
        let saved = serde_json::to_value(p.metrics).expect("m");
        for (k, v) in saved.as_object().expect("object") {
            match (v.as_f64(), line["metrics"][k].as_f64()) {
                (Some(a), Some(b)) => {
                    assert!((a - b).abs() <= 1e-6 * a.abs().max(1.0), "{k}: {a} vs {b}")
                }
                _ => assert_eq!(v, &line["metrics"][k], "{k}"),
            }
        }
    }
    let img = image::open(dir.path().join("overview.png"))
        .expect("overview")
        .to_rgb8();
    assert!(img.width() >= 480);
    let first = optiworld::export::overview::PALETTE[0];
    let drawn = img
        .pixels()
        .filter(|c| (0..3).all(|k| c[k].abs_diff(first[k]) <= 20))
        .count();
    assert!(
        drawn > 200,
        "case 0's colour should draw a path ({drawn} px)"
    );
}

#[test]
fn two_goals_give_two_paths_ending_at_their_goals() {
    let dir = optiworld::scratch::tempdir().expect("tmp");
    let goals = dir.path().join("goals.json");
    std::fs::write(&goals, r#"[{"pixel": [366, 160]}, {"pixel": [300, 250]}]"#).expect("goals");
    let (ok, _, err) = run(&[
        "counterfactual",
        scenes().join("teaser").to_str().expect("utf8"),
        "--goals",
        goals.to_str().expect("utf8"),
        "--das",
        "--out",
        dir.path().join("cf").to_str().expect("utf8"),
    ]);
    assert!(ok, "{err}");
    let out = dir.path().join("cf");
    let l = labels(&out);
    assert_eq!(l.len(), 2);
    let ends: Vec<_> = l
        .iter()
        .map(|line| Plan::load(&out.join(line["plan"].as_str().expect("p"))).expect("plan"))
        .collect();
    for p in &ends {
        let end = vec3(*p.frames.last().expect("frames"));
        assert!(
            (end - vec3(p.goal)).norm() < 0.05,
            "path ends {:.3} m from its goal",
            (end - vec3(p.goal)).norm()
        );
    }
    let d = (vec3(ends[0].goal) - vec3(ends[1].goal)).norm();
    assert!(d > 0.1, "the two goals should differ ({d})");
    assert!(out.join("das/tracking/00001_tracking.mp4").is_file());
    assert_eq!(common::das_loader(&out.join("das")), Ok(2));
}

/// Turns as counterfactuals: one case per yaw, each ending turned by its own angle (the
/// first not turned at all), side by side in one DaS dataset.
#[test]
fn yaws_give_one_turned_plan_each() {
    let dir = optiworld::scratch::tempdir().expect("tmp");
    let out = dir.path().join("cf");
    let (ok, _, err) = run(&[
        "counterfactual",
        scenes().join("teaser").to_str().expect("utf8"),
        "--yaws",
        "0,45,-90",
        "--das",
        "--out",
        out.to_str().expect("utf8"),
    ]);
    assert!(ok, "{err}");
    let l = labels(&out);
    assert_eq!(l.len(), 3);
    for (line, want) in l.iter().zip([0.0f32, 45.0, -90.0]) {
        let p = Plan::load(&out.join(line["plan"].as_str().expect("p"))).expect("plan");
        let last = p.frame_rotations()[p.frames.len() - 1];
        // The signed turn about up (counter-clockwise seen from above is positive): the
        // rotation's axis·sin(angle) along up, against its cos(angle).
        let up = optiworld::math::vec3(p.up);
        let axis_sin = optiworld::math::Vec3::new(
            last[(2, 1)] - last[(1, 2)],
            last[(0, 2)] - last[(2, 0)],
            last[(1, 0)] - last[(0, 1)],
        ) * 0.5;
        let angle = axis_sin
            .dot(&up)
            .atan2((last.trace() - 1.0) * 0.5)
            .to_degrees();
        assert!(
            (angle - want).abs() < 1.0,
            "{}: turned {angle:.2}°",
            line["case"]
        );
        assert_eq!(line["turn"].is_null(), want == 0.0, "{line}");
    }
    assert_eq!(common::das_loader(&out.join("das")), Ok(3));
}
