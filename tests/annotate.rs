//! Annotating frames that arrive without labels: up and supports from the geometry,
//! click-to-segment, proposals, label edits saved as the scene's own label map — on
//! rendered frames whose truth is known, and on a real RGB-D frame nobody here made
//! (Middlebury 2014 "Motorcycle", as scikit-image ships it).

mod common;

use std::path::{Path, PathBuf};

use optiworld::editing::label_edit;
use optiworld::editing::proposals;
use optiworld::editing::segment::{GrowOptions, SegmentIndex, grow, iou};
use optiworld::math::{Vec3, vec3};
use optiworld::scene::{Role, Scene};
use optiworld::synth::{self, catalog};
use optiworld::world::roles::resolve_label_roles;

/// A bundled scene rendered without labels and without a given up; returns the scene
/// (labels cleared in memory) and the truth: label map, labels, up.
fn raw_frame(name: &str) -> (optiworld::scratch::ScratchDir, Scene, Vec<u16>, Scene) {
    let dir = optiworld::scratch::tempdir().expect("tmp");
    let s = catalog::bundled(name, (480, 320)).expect("bundled");
    synth::write_scene(&s, dir.path()).expect("write");
    let truth = Scene::load(dir.path()).expect("load");
    let manifest = dir.path().join("scene.json");
    let mut m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&manifest).expect("m")).expect("json");
    m.as_object_mut().expect("obj").remove("up");
    m["labels"] = serde_json::json!({"entries": []});
    std::fs::write(&manifest, m.to_string()).expect("write");
    let raw = Scene::load(dir.path()).expect("raw");
    assert!(raw.labels.is_empty() && raw.label_map.iter().all(|&v| v == 0));
    let map = truth.label_map.clone();
    (dir, raw, map, truth)
}

/// The table-top things of a truth scene: labels that are neither supports nor
/// background and lie wholly in view (not cut by the image border, as a robot arm
/// reaching in from above is), with their valid pixels.
fn things(truth: &Scene) -> Vec<(String, Vec<u32>)> {
    let roles = resolve_label_roles(truth, &truth.annotation);
    truth
        .labels
        .iter()
        .zip(&roles)
        .filter(|(_, r)| !matches!(r.role, Role::SupportSurface | Role::Background))
        .map(|(l, _)| {
            let px: Vec<u32> = truth
                .valid_indices()
                .filter(|&i| truth.label_map[i] == l.id)
                .map(|i| i as u32)
                .collect();
            (l.name.clone(), px)
        })
        .filter(|(_, px)| px.len() >= 80)
        .filter(|(_, px)| {
            px.iter().all(|&i| {
                let (x, y) = (i as usize % truth.width, i as usize / truth.width);
                x > 0 && y > 0 && x + 1 < truth.width && y + 1 < truth.height
            })
        })
        .collect()
}

/// The pixel of `mask` nearest its centroid (a click a person would make).
fn click_in(scene: &Scene, mask: &[u32]) -> usize {
    let w = scene.width as f64;
    let (sx, sy) = mask.iter().fold((0.0, 0.0), |(a, b), &i| {
        (a + (i as f64 % w), b + (i as f64 / w).floor())
    });
    let (cx, cy) = (sx / mask.len() as f64, sy / mask.len() as f64);
    *mask
        .iter()
        .min_by(|&&a, &&b| {
            let d = |i: u32| {
                let (x, y) = (i as f64 % w, (i as f64 / w).floor());
                (x - cx).powi(2) + (y - cy).powi(2)
            };
            d(a).total_cmp(&d(b))
        })
        .expect("pixel") as usize
}

fn angle_deg(a: Vec3, b: Vec3) -> f32 {
    a.normalize()
        .dot(&b.normalize())
        .clamp(-1.0, 1.0)
        .acos()
        .to_degrees()
}

const RAW_SCENES: [&str; 5] = ["teaser", "clutter", "droid", "outlet", "shelf"];

#[test]
fn up_comes_from_the_geometry_of_raw_frames() {
    for name in RAW_SCENES {
        let (_dir, raw, _, truth) = raw_frame(name);
        assert_eq!(raw.up_source, optiworld::scene::UpSource::Planes, "{name}");
        let err = angle_deg(raw.up, truth.up);
        assert!(err < 2.0, "{name}: up {err:.2}° off");
    }
}

#[test]
fn one_click_segments_each_table_top_object() {
    let mut checked = 0;
    for name in RAW_SCENES {
        let (_dir, raw, _, truth) = raw_frame(name);
        let index = SegmentIndex::new(&raw);
        for (thing, mask) in things(&truth) {
            let seed = click_in(&raw, &mask);
            let got = grow(&raw, &index, &[seed], &GrowOptions::default());
            let score = iou(&got, &mask);
            assert!(
                score >= 0.85,
                "{name}: one click on '{thing}' gives IoU {score:.3} ({} px vs {} px)",
                got.len(),
                mask.len()
            );
            checked += 1;
        }
    }
    assert!(checked >= 8, "only {checked} objects checked");
}

/// A frame large enough to be indexed on a subset of its pixels (the clutter frame at
/// 5× per side, 2400×1600) gives each object the segment the frame gives at its own
/// size: the same pixels, five times finer.
#[test]
fn a_larger_frame_gives_the_same_segments() {
    let (_dir, raw, _, truth) = raw_frame("clutter");
    let big = optiworld::scene::resample::upsampled(&raw, 5.0);
    let big_truth = optiworld::scene::resample::upsampled(&truth, 5.0);
    assert_eq!((big.width, big.height), (2400, 1600));
    let (index, big_index) = (SegmentIndex::new(&raw), SegmentIndex::new(&big));
    let mut checked = 0;
    let big_things: std::collections::HashMap<String, Vec<u32>> =
        things(&big_truth).into_iter().collect();
    for (thing, mask) in things(&truth) {
        let big_mask = &big_things[&thing];
        let small = grow(
            &raw,
            &index,
            &[click_in(&raw, &mask)],
            &GrowOptions::default(),
        );
        let large = grow(
            &big,
            &big_index,
            &[click_in(&big, big_mask)],
            &GrowOptions::default(),
        );
        // The large segment seen at the frame's own size: a pixel is in it when the
        // middle of its 5×5 block is.
        let seen: Vec<u32> = (0..raw.width * raw.height)
            .filter(|&i| {
                let (x, y) = (i % raw.width, i / raw.width);
                large
                    .binary_search(&(((5 * y + 2) * big.width + 5 * x + 2) as u32))
                    .is_ok()
            })
            .map(|i| i as u32)
            .collect();
        let (alike, own) = (iou(&seen, &small), iou(&large, big_mask));
        assert!(
            alike >= 0.9 && own >= 0.85,
            "{thing}: the 2400×1600 segment has IoU {alike:.3} with the 480×320 one and \
             {own:.3} with the object"
        );
        checked += 1;
    }
    assert!(checked >= 2, "only {checked} objects checked");
}

#[test]
fn proposals_find_every_object_standing_on_the_support() {
    for name in ["teaser", "clutter", "droid"] {
        let (_dir, raw, _, truth) = raw_frame(name);
        let index = SegmentIndex::new(&raw);
        let supports = proposals::supports(&raw, &index);
        assert!(!supports.is_empty(), "{name}: no support proposed");
        let objects = proposals::objects(&raw, &index);
        for (thing, mask) in things(&truth) {
            let best = objects
                .iter()
                .map(|p| iou(&p.pixels, &mask))
                .fold(0.0, f64::max);
            assert!(
                best >= 0.7,
                "{name}: no proposal for '{thing}' (best IoU {best:.2}; {} proposals)",
                objects.len()
            );
        }
        // The table top is one of the supports.
        let table: Vec<u32> = truth
            .valid_indices()
            .filter(|&i| {
                truth
                    .label(truth.label_map[i])
                    .is_some_and(|l| l.name == "table")
            })
            .map(|i| i as u32)
            .collect();
        if !table.is_empty() {
            let best = supports
                .iter()
                .map(|p| iou(&p.pixels, &table))
                .fold(0.0, f64::max);
            assert!(best >= 0.6, "{name}: table top proposed with IoU {best:.2}");
        }
    }
}

#[test]
fn label_edits_are_saved_as_the_scenes_own_label_map_and_reopen_identically() {
    let (dir, mut raw, _, truth) = raw_frame("teaser");
    let inputs: Vec<(PathBuf, Vec<u8>)> = ["image.jpg", "points.exr", "labels.png", "mask.png"]
        .iter()
        .map(|f| {
            let p = dir.path().join(f);
            let bytes = std::fs::read(&p).expect("input");
            (p, bytes)
        })
        .collect();
    let index = SegmentIndex::new(&raw);
    let cup = things(&truth)
        .into_iter()
        .find(|(n, _)| n == "cup of water")
        .expect("cup")
        .1;
    let seg = grow(
        &raw,
        &index,
        &[click_in(&raw, &cup)],
        &GrowOptions::default(),
    );
    let id = label_edit::add_label(&mut raw, "mug", &seg).expect("add");
    label_edit::rename_label(&mut raw, id, "cup of water").expect("rename");
    let other = label_edit::add_label(&mut raw, "blob", &seg[..10]).expect("add");
    label_edit::merge_labels(&mut raw, id, other).expect("merge");
    assert!(label_edit::rename_label(&mut raw, 99, "x").is_err());
    assert!(label_edit::add_label(&mut raw, "  ", &seg).is_err());
    label_edit::save_labels(&mut raw).expect("save");
    let again = Scene::load(dir.path()).expect("reopen");
    assert_eq!(again.labels, raw.labels);
    assert_eq!(again.label_map, raw.label_map);
    // The role rules read the name at once: a cup of water is the object kind of thing.
    assert_eq!(again.labels.len(), 1);
    for (p, bytes) in inputs {
        assert_eq!(
            std::fs::read(&p).expect("input"),
            bytes,
            "{} changed",
            p.display()
        );
    }
    // scene.json changed on disk since the scene was loaded: refused, nothing written.
    let manifest = dir.path().join("scene.json");
    let mut m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&manifest).expect("m")).expect("json");
    m["name"] = serde_json::json!("renamed elsewhere");
    std::fs::write(&manifest, m.to_string()).expect("write");
    let before = std::fs::read(dir.path().join(label_edit::EDITED_LABEL_MAP)).expect("map");
    let mut stale = again;
    label_edit::delete_label(&mut stale, id).expect("delete");
    let e = label_edit::save_labels(&mut stale).expect_err("changed on disk");
    assert!(e.to_string().contains("changed on disk"), "{e}");
    assert_eq!(
        std::fs::read(dir.path().join(label_edit::EDITED_LABEL_MAP)).expect("map"),
        before
    );
}

#[test]
fn a_real_frame_is_annotated_from_scratch_and_planned_clear_of_its_points() {
    let dir = optiworld::scratch::tempdir().expect("tmp");
    let Some(scene_dir) = common::motorcycle_scene(dir.path()) else {
        return;
    };
    let s = |p: &Path| p.to_str().expect("utf8").to_string();
    // One click on the yellow bottle of oil on the top shelf.
    let (ok, out, err) = common::run(&[
        "label",
        &s(&scene_dir),
        "--segment",
        "408,72",
        "--name",
        "bottle of oil",
        "--object",
        "--json",
    ]);
    assert!(ok, "label: {err}");
    let report: serde_json::Value = serde_json::from_str(&out).expect("json");
    let pixels = report["edits"][0]["pixels"].as_u64().expect("pixels");
    assert!(
        (300..6000).contains(&pixels),
        "the bottle's segment has {pixels} pixels"
    );
    let scene = Scene::load(&scene_dir).expect("scene");
    let object = scene.annotation.object.expect("object set");

    // Up within 3° of the floor's normal, the floor fitted here on its own pixels (the
    // concrete in the bottom-left corner, in front of the bench).
    let floor: Vec<Vec3> = (430..495)
        .flat_map(|y| (5..110).map(move |x| (x, y)))
        .map(|(x, y)| y * scene.width + x)
        .filter(|&i| scene.valid[i])
        .map(|i| vec3(scene.points[i]))
        .collect();
    let normal = optiworld::scene::gravity::fit_up(&floor).expect("floor fit");
    let err = angle_deg(scene.up, normal);
    assert!(err < 3.0, "up is {err:.2}° off the floor's normal");

    // Plan to the floor in front of the motorcycle, and to a spot further along the shelf.
    for (goal, what) in [("120,470", "the floor"), ("440,80", "the shelf")] {
        let plan_path = dir.path().join("plan.json");
        let (ok, _, err) = common::run(&[
            "plan",
            &s(&scene_dir),
            "--goal-pixel",
            goal,
            "--out",
            &s(&plan_path),
        ]);
        assert!(ok, "plan to {what}: {err}");
        let plan = optiworld::Plan::load(&plan_path).expect("plan");
        assert!(
            plan.metrics.goal_error < 0.05,
            "to {what}: ends {:.3} m from the goal",
            plan.metrics.goal_error
        );
        assert_clear_of_the_frame(&scene, object, &plan, what);
    }
}

/// The object's own points, carried along the plan, never pass through the frame's
/// other points: away from where it starts and ends (where it rests on a surface), no
/// other point of the frame lies more than 5 mm inside the convex hull of the object's
/// points moved to that frame (an independent check: the frame's raw points, not the
/// planner's world).
fn assert_clear_of_the_frame(scene: &Scene, object: u16, plan: &optiworld::Plan, what: &str) {
    use parry3d::math::Vector;
    let obj: Vec<Vec3> = scene
        .valid_indices()
        .filter(|&i| scene.label_map[i] == object)
        .map(|i| vec3(scene.points[i]))
        .collect();
    let pts: Vec<Vector> = obj.iter().map(|p| Vector::new(p.x, p.y, p.z)).collect();
    let hull = parry3d::shape::ConvexPolyhedron::from_convex_hull(&pts).expect("hull");
    let faces: Vec<(Vec3, f32)> = hull
        .faces()
        .iter()
        .map(|f| {
            let n = Vec3::new(f.normal.x, f.normal.y, f.normal.z);
            let v = hull.points()
                [hull.vertices_adj_to_face()[f.first_vertex_or_edge as usize] as usize];
            (n, n.dot(&Vec3::new(v.x, v.y, v.z)))
        })
        .collect();
    let (lo, hi) = obj.iter().fold(
        (Vec3::repeat(f32::INFINITY), Vec3::repeat(f32::NEG_INFINITY)),
        |(a, b), p| (a.inf(p), b.sup(p)),
    );
    // The frame's other points: not the object's, nor mixed pixels on a depth edge (a
    // depth between a nearer neighbour and a farther or missing one on the opposite side:
    // the stereo matcher's blend of a silhouette and what lies behind it).
    let (w, h) = (scene.width, scene.height);
    let depth = |x: i64, y: i64| {
        (x >= 0 && y >= 0 && (x as usize) < w && (y as usize) < h)
            .then(|| y as usize * w + x as usize)
            .filter(|&j| scene.valid[j])
            .map(|j| scene.points[j][2])
    };
    let mixed = |i: usize| {
        let (x, y, z) = ((i % w) as i64, (i / w) as i64, scene.points[i][2]);
        [((-1, 0), (1, 0)), ((0, -1), (0, 1))]
            .iter()
            .any(|&((ax, ay), (bx, by))| {
                let (a, b) = (depth(x + ax, y + ay), depth(x + bx, y + by));
                let nearer = |d: Option<f32>| d.is_some_and(|d| d < z - 0.01 * z);
                let farther = |d: Option<f32>| d.is_none_or(|d| d > z + 0.01 * z);
                (nearer(a) && farther(b)) || (nearer(b) && farther(a))
            })
    };
    // Nor the object's own silhouette pixels the segment left out (within 1.5 cm of its
    // points where it stands: a cylinder's side seen edge-on).
    let own = |q: &Vec3| obj.iter().any(|p| (p - q).norm() < 0.015);
    let others: Vec<Vec3> = scene
        .valid_indices()
        .filter(|&i| scene.label_map[i] != object && !mixed(i))
        .map(|i| vec3(scene.points[i]))
        .filter(|q| !own(q))
        .collect();
    let start = vec3(plan.frames[0]);
    let end = vec3(*plan.frames.last().expect("frames"));
    let mut worst = (0usize, 0usize);
    for (t, f) in plan.frames.iter().enumerate() {
        let f = vec3(*f);
        if (f - start).norm() < 0.04 || (f - end).norm() < 0.04 {
            continue;
        }
        let d = f - start;
        let hits: Vec<&Vec3> = others
            .iter()
            .filter(|q| {
                let q = *q - d;
                (0..3).all(|k| q[k] > lo[k] && q[k] < hi[k])
                    && faces.iter().all(|(n, o)| n.dot(&q) < o - 0.005)
            })
            .collect();
        let inside = hits.len();
        if inside > worst.0 {
            worst = (inside, t);
        }
    }
    assert!(
        worst.0 == 0,
        "to {what}: frame {} puts {} of the frame's points inside the object",
        worst.1,
        worst.0
    );
}

/// `label --propose` on a raw frame: every proposed label keeps the pixels it was
/// proposed with (no region takes another's through its filled holes), and the supports
/// are supports to the planner whatever they are called.
#[test]
fn proposed_labels_are_whole_and_supports_are_supports() {
    for name in ["teaser", "clutter"] {
        let (dir, _, _, _) = raw_frame(name);
        let s = dir.path().to_str().expect("utf8");
        let (ok, out, err) = common::run(&["label", s, "--propose", "--json"]);
        assert!(ok, "{err}");
        let report: serde_json::Value = serde_json::from_str(&out).expect("json");
        let labels = report["labels"].as_array().expect("labels");
        assert!(labels.len() >= 3, "{name}: {labels:?}");
        for (edit, label) in report["edits"]
            .as_array()
            .expect("edits")
            .iter()
            .zip(labels)
        {
            assert_eq!(edit["pixels"], label["points"], "{name}: {label}");
            let support = label["name"] == "floor"
                || label["name"]
                    .as_str()
                    .is_some_and(|n| n.starts_with("support"));
            if support {
                assert_eq!(label["role"], "support_surface", "{name}: {label}");
            }
        }
    }
}

/// The Segment tool's Ctrl+click cuts the thing under it out of the segment (two things
/// grown from two seeds, one cut: the other is left, whole), and a colour step stops the
/// grow at a colour edge the geometry does not have (one thing painted half red, half
/// blue: the click's half only; without the step, the whole thing).
#[test]
fn a_cut_removes_the_clicked_thing_and_a_colour_step_stops_at_a_colour_edge() {
    use optiworld::editing::segment::subtract;
    let (_dir, raw, _, truth) = raw_frame("clutter");
    let index = SegmentIndex::new(&raw);
    let mut found = things(&truth);
    found.sort_by_key(|(_, px)| std::cmp::Reverse(px.len()));
    let [(a_name, a), (b_name, b)] = [found[0].clone(), found[1].clone()];
    let options = GrowOptions::default();
    let both = grow(
        &raw,
        &index,
        &[click_in(&raw, &a), click_in(&raw, &b)],
        &options,
    );
    assert!(
        iou(&both, &a) < 0.8 && iou(&both, &b) < 0.8,
        "two seeds grow both '{a_name}' and '{b_name}'"
    );
    let cut = subtract(&raw, &index, &both, click_in(&raw, &b), &options);
    let left_of_b = cut.iter().filter(|i| b.binary_search(i).is_ok()).count();
    assert!(
        iou(&cut, &a) >= 0.85 && left_of_b * 20 <= b.len(),
        "the cut on '{b_name}' leaves IoU {:.3} with '{a_name}' and {left_of_b} of its {} pixels",
        iou(&cut, &a),
        b.len()
    );
    assert!(cut.len() < both.len() && cut.iter().all(|i| both.binary_search(i).is_ok()));

    // Half of `a` red, half blue (by image column through its centroid).
    let mut painted = raw.clone();
    let centre_x = click_in(&raw, &a) % raw.width;
    for &i in &a {
        let x = i as usize % raw.width;
        let colour = if x < centre_x {
            [220, 30, 30]
        } else {
            [30, 30, 220]
        };
        painted.image.put_pixel(
            x as u32,
            (i as usize / raw.width) as u32,
            image::Rgb(colour),
        );
    }
    let left: Vec<u32> = a
        .iter()
        .copied()
        .filter(|&i| (i as usize % raw.width) < centre_x)
        .collect();
    let seed = click_in(&painted, &left);
    let whole = grow(&painted, &index, &[seed], &options);
    assert!(
        iou(&whole, &a) >= 0.85,
        "without a colour step: the whole '{a_name}'"
    );
    let by_colour = GrowOptions {
        colour_step: Some(40),
        ..GrowOptions::default()
    };
    let half = grow(&painted, &index, &[seed], &by_colour);
    let right = half
        .iter()
        .filter(|&&i| a.binary_search(&i).is_ok() && (i as usize % raw.width) >= centre_x)
        .count();
    assert!(
        right * 50 <= a.len() && iou(&half, &left) >= 0.7,
        "with a colour step: {right} pixels across the colour edge, IoU {:.3} with the red half",
        iou(&half, &left)
    );
}
