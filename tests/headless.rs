//! Offscreen screenshot tests of the editor (headless mode, Mesa lavapipe in CI).
//!
//! Each screenshot comes with a sidecar giving the camera matrix and the projected path
//! and goal, so the checks look for what a person would see at the right place, robustly
//! across drivers: colours within tolerances, counts instead of exact pixels.

mod common;

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use common::scenes;
use optiworld::app::headless::ShotInfo;
use optiworld::app::overlay::{GOAL_COLOR, PATH_COLOR, TURN_COLOR, VIA_COLOR};

const SIZE: [u32; 2] = [480, 320];

struct Shot {
    img: image::RgbImage,
    info: ShotInfo,
}

fn load(dir: &Path, name: &str) -> Shot {
    let img = image::open(dir.join(format!("{name}.png")))
        .unwrap_or_else(|e| panic!("{name}.png: {e}"))
        .to_rgb8();
    let info: ShotInfo = serde_json::from_str(
        &std::fs::read_to_string(dir.join(format!("{name}.json"))).expect("sidecar"),
    )
    .expect("json");
    Shot { img, info }
}

fn run_script(dir: &Path, steps: serde_json::Value) {
    let script = serde_json::json!({ "size": SIZE, "timeout_s": 240, "steps": steps });
    let path = dir.join("script.json");
    std::fs::write(&path, script.to_string()).expect("script");
    let (ok, out, err) = common::run(&[
        "headless",
        scenes().join("teaser").to_str().expect("utf8"),
        "--script",
        path.to_str().expect("utf8"),
        "--out",
        dir.to_str().expect("utf8"),
    ]);
    assert!(ok, "headless run failed:\n{out}\n{err}");
}

/// Runs the two headless sessions once for all tests.
/// An empty folder `name` in cargo's scratch folder for tests (inside the target
/// directory, replaced on each run), where the screenshots can be looked at after it.
fn fresh_dir(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("mkdir");
    dir
}

fn shots() -> &'static PathBuf {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        // In cargo's scratch folder for tests (inside the target directory, replaced on
        // each run), where the screenshots can be looked at after the run; no process
        // can drop a static, so a temporary folder here would be left in /tmp.
        let dir = fresh_dir("headless-shots");
        run_script(
            &dir,
            serde_json::json!([
                { "panels": false }, { "path_color": "flat" }, { "camera": "top" }, "wait_plan",
                { "screenshot": "top_full" },
                { "variant": "no-safety" }, { "screenshot": "top_nosafety" },
                { "path_color": "risk" }, { "screenshot": "top_nosafety_risk" },
                { "path_color": "flat" },
                { "variant": "full" }, { "camera": "photo" }, { "screenshot": "photo_full" },
                { "frame": 48 }, { "screenshot": "photo_frame48" },
                "quit"
            ]),
        );
        // Paint a hazard across the middle of the full path, as seen from the top.
        let full = load(&dir, "top_full");
        let n = full.info.path_px.len();
        let stroke: Vec<[f32; 2]> = full.info.path_px[n * 2 / 5..n * 3 / 5].to_vec();
        run_script(
            &dir,
            serde_json::json!([
                { "panels": false }, { "path_color": "flat" }, { "camera": "top" }, "wait_plan",
                { "paint": { "points": stroke, "radius": 14.0, "role": "safety_hazard", "risk": 1.0 } },
                { "screenshot": "top_painted" },
                { "color_mode": "cost" }, { "landscape": "slice" }, { "screenshot": "landscape" },
                { "panels": true }, { "color_mode": "role" }, { "screenshot": "panels" },
                { "panels": false }, { "color_mode": "photo" }, { "landscape": "off" },
                { "sweep": { "name": "safe", "start": 0.0, "stop": 3.0, "steps": 3 } },
                { "screenshot": "sweep" },
                "quit"
            ]),
        );
        std::fs::write(dir.join("stroke.json"), serde_json::to_string(&stroke).expect("json")).expect("write");
        dir
    })
}

fn near(c: &image::Rgb<u8>, want: [f32; 3], tol: i32) -> bool {
    (0..3).all(|k| (c[k] as i32 - (want[k] * 255.0) as i32).abs() <= tol)
}

/// Fraction of `points` with a pixel of colour `want` within `r` pixels.
fn hit_fraction(img: &image::RgbImage, points: &[[f32; 2]], want: [f32; 3], r: i32) -> f32 {
    let inside: Vec<&[f32; 2]> = points
        .iter()
        .filter(|p| {
            p[0] >= 0.0
                && p[1] >= 0.0
                && (p[0] as u32) < img.width()
                && (p[1] as u32) < img.height()
        })
        .collect();
    if inside.is_empty() {
        return 0.0;
    }
    let hits = inside
        .iter()
        .filter(|p| {
            (-r..=r).any(|dy| {
                (-r..=r).any(|dx| {
                    let (x, y) = (p[0] as i32 + dx, p[1] as i32 + dy);
                    x >= 0
                        && y >= 0
                        && (x as u32) < img.width()
                        && (y as u32) < img.height()
                        && near(img.get_pixel(x as u32, y as u32), want, 40)
                })
            })
        })
        .count();
    hits as f32 / inside.len() as f32
}

fn count_color(img: &image::RgbImage, want: [f32; 3], tol: i32) -> usize {
    img.pixels().filter(|c| near(c, want, tol)).count()
}

fn distinct_colors(img: &image::RgbImage) -> usize {
    let mut set = std::collections::HashSet::new();
    for c in img.pixels() {
        set.insert((c[0] >> 3, c[1] >> 3, c[2] >> 3));
    }
    set.len()
}

/// Screen mask of the laptop (label 4) under a screenshot's camera.
fn laptop_mask(info: &ShotInfo) -> Vec<bool> {
    let scene = optiworld::Scene::load(&scenes().join("teaser")).expect("teaser");
    let m = optiworld::math::Mat4::from_column_slice(&info.clip_from_scene);
    let pr = optiworld::editing::ScreenProjector {
        view_proj: m,
        width: info.viewport[2],
        height: info.viewport[3],
    };
    let (w, h) = (info.size[0] as usize, info.size[1] as usize);
    let mut mask = vec![false; w * h];
    for i in scene.valid_indices().filter(|&i| scene.label_map[i] == 4) {
        if let Some((x, y, _)) = pr.project(&optiworld::math::vec3(scene.points[i])) {
            let (x, y) = ((x + info.viewport[0]) as i64, (y + info.viewport[1]) as i64);
            for dy in -1..=1 {
                for dx in -1..=1 {
                    let (a, b) = (x + dx, y + dy);
                    if a >= 0 && b >= 0 && (a as usize) < w && (b as usize) < h {
                        mask[b as usize * w + a as usize] = true;
                    }
                }
            }
        }
    }
    mask
}

#[test]
fn screenshots_are_not_blank() {
    let dir = shots();
    let scene = optiworld::Scene::load(&scenes().join("teaser")).expect("teaser");
    for name in [
        "top_full",
        "top_nosafety",
        "photo_full",
        "top_painted",
        "landscape",
        "panels",
    ] {
        let s = load(dir, name);
        assert_eq!((s.img.width(), s.img.height()), (SIZE[0], SIZE[1]));
        assert!(
            distinct_colors(&s.img) > 40,
            "{name} looks blank or uniform"
        );
        // Not the bare photo: the photo view draws the plan over it, every other view
        // is the scene seen from elsewhere (or coloured by role or cost).
        if name == "photo_full" {
            let f = hit_fraction(&s.img, &s.info.path_px, PATH_COLOR, 3);
            assert!(f > 0.8, "{name}: the plan is not drawn over the photo");
            // The measure below sees a photo as one: this view is mostly the photo.
            let like = like_the_photo(&s, &scene.image);
            assert!(
                like > 0.5,
                "{name}: only {:.0} % like the photo",
                100.0 * like
            );
        } else {
            let like = like_the_photo(&s, &scene.image);
            assert!(
                like < 0.5,
                "{name}: {:.0} % of the view is the bare photo",
                100.0 * like
            );
        }
    }
}

/// The fraction of the 3D view's pixels within 24 levels of the scene's photo stretched
/// over the view.
fn like_the_photo(s: &Shot, photo: &image::RgbImage) -> f32 {
    let [vx, vy, vw, vh] = s.info.viewport;
    let (x0, y0) = (vx.max(0.0) as u32, vy.max(0.0) as u32);
    let (w, h) = (
        (vw as u32).min(s.img.width() - x0),
        (vh as u32).min(s.img.height() - y0),
    );
    let mut like = 0usize;
    for y in 0..h {
        for x in 0..w {
            let p = photo.get_pixel(x * photo.width() / w.max(1), y * photo.height() / h.max(1));
            let c = s.img.get_pixel(x0 + x, y0 + y);
            if (0..3).all(|k| c[k].abs_diff(p[k]) <= 24) {
                like += 1;
            }
        }
    }
    like as f32 / (w * h).max(1) as f32
}

#[test]
fn path_colour_lies_along_the_projected_path() {
    let dir = shots();
    for name in ["top_full", "photo_full", "top_nosafety"] {
        let s = load(dir, name);
        assert!(s.info.path_px.len() > 20, "{name}: path not projected");
        let f = hit_fraction(&s.img, &s.info.path_px, PATH_COLOR, 3);
        assert!(
            f > 0.8,
            "{name}: only {:.0}% of the path shows the path colour",
            f * 100.0
        );
        // And the path colour is not everywhere else.
        let orange = count_color(&s.img, PATH_COLOR, 40);
        assert!(
            orange < (SIZE[0] * SIZE[1] / 8) as usize,
            "{name}: path colour floods the image"
        );
    }
}

#[test]
fn goal_marker_appears_at_the_projected_goal() {
    let s = load(shots(), "photo_full");
    assert_eq!(s.info.goal_px.len(), 1);
    let f = hit_fraction(&s.img, &s.info.goal_px, GOAL_COLOR, 7);
    assert_eq!(f, 1.0, "no goal marker near {:?}", s.info.goal_px);
}

#[test]
fn the_object_is_drawn_where_the_scrubbed_frame_puts_it() {
    let dir = shots();
    let scene = optiworld::Scene::load(&scenes().join("teaser")).expect("teaser");
    let object = scene.annotation.object.expect("object");
    // The object's median photo colour.
    let mut colours: Vec<[u8; 3]> = (0..scene.width * scene.height)
        .filter(|&i| scene.valid[i] && scene.label_map[i] == object)
        .map(|i| {
            let p = scene.image.as_raw();
            [p[3 * i], p[3 * i + 1], p[3 * i + 2]]
        })
        .collect();
    assert!(!colours.is_empty());
    let median = |k: usize, v: &mut Vec<[u8; 3]>| {
        v.sort_by_key(|c| c[k]);
        v[v.len() / 2][k] as f32 / 255.0
    };
    let colour = [
        median(0, &mut colours),
        median(1, &mut colours),
        median(2, &mut colours),
    ];
    let (first, last) = (load(dir, "photo_full"), load(dir, "photo_frame48"));
    let end = *last.info.path_px.last().expect("path");
    let around = |shot: &Shot, at: [f32; 2]| {
        let mut n = 0;
        for y in (at[1] as i32 - 30).max(0)..(at[1] as i32 + 30).min(SIZE[1] as i32) {
            for x in (at[0] as i32 - 30).max(0)..(at[0] as i32 + 30).min(SIZE[0] as i32) {
                n += usize::from(near(shot.img.get_pixel(x as u32, y as u32), colour, 30));
            }
        }
        n
    };
    let (at_end_first, at_end_last) = (around(&first, end), around(&last, end));
    println!(
        "object colour {colour:?}: {at_end_first} px at the goal at frame 0, {at_end_last} at frame 48"
    );
    assert!(
        at_end_last >= 40,
        "the object is not drawn at the goal at frame 48 ({at_end_last} px)"
    );
    assert!(
        at_end_first * 5 <= at_end_last,
        "the object's colour is at the goal already at frame 0 ({at_end_first} vs {at_end_last} px)"
    );
}

/// The editor estimates each shown plan's violation probability (off its UI thread)
/// and writes it with the plan; coloured by risk, the no-safety path over the laptop is
/// red where every sampled world finds it unsafe, and the risk tube rings it there.
#[test]
fn the_violation_probability_is_shown_and_saved() {
    let dir = shots();
    let risk_of = |name: &str| {
        let plan = optiworld::Plan::load(&dir.join(format!("{name}.plan.json"))).expect("plan");
        plan.risk
            .unwrap_or_else(|| panic!("{name}: no risk in the saved plan"))
    };
    let (full, bare) = (risk_of("top_full"), risk_of("top_nosafety"));
    assert!(full.p_violation <= 0.1, "{}", full.describe());
    assert!(bare.p_violation >= 0.9, "{}", bare.describe());
    // Along the drawn path: red where the risk is, none on the flat-coloured path.
    let red = [1.0, 0.0, 0.1];
    let (flat, by_risk) = (load(dir, "top_nosafety"), load(dir, "top_nosafety_risk"));
    let on_path = |s: &Shot| hit_fraction(&s.img, &s.info.path_px, red, 2);
    let (flat, by_risk) = (on_path(&flat), on_path(&by_risk));
    assert!(
        by_risk >= 0.2 && by_risk >= 3.0 * flat,
        "path points with red about them: {by_risk:.2} coloured by risk, {flat:.2} flat"
    );
}

#[test]
fn no_safety_crosses_the_laptop_where_full_does_not() {
    let dir = shots();
    for (name, crosses) in [("top_full", false), ("top_nosafety", true)] {
        let s = load(dir, name);
        let mask = laptop_mask(&s.info);
        let w = s.info.size[0] as usize;
        let on_laptop = s.info.path_px.iter().filter(|p| {
            let (x, y) = (p[0] as usize, p[1] as usize);
            y * w + x < mask.len() && mask[y * w + x]
        });
        let n = on_laptop.count();
        let orange_on_laptop = s
            .img
            .enumerate_pixels()
            .filter(|(x, y, c)| mask[*y as usize * w + *x as usize] && near(c, PATH_COLOR, 40))
            .count();
        if crosses {
            assert!(
                n > 3 && orange_on_laptop > 20,
                "{name}: path should cross the laptop ({n} points, {orange_on_laptop} px)"
            );
        } else {
            assert!(
                n == 0 && orange_on_laptop < 10,
                "{name}: path should avoid the laptop ({n} points, {orange_on_laptop} px)"
            );
        }
    }
}

#[test]
fn painted_hazard_shows_and_the_path_avoids_it() {
    let dir = shots();
    let stroke: Vec<[f32; 2]> =
        serde_json::from_str(&std::fs::read_to_string(dir.join("stroke.json")).expect("stroke"))
            .expect("json");
    let before = load(dir, "top_full");
    let after = load(dir, "top_painted");
    let reddish = |img: &image::RgbImage| {
        stroke
            .iter()
            .filter(|p| {
                // Strong red (the hazard tint), not the orange path (green ≈ 158).
                let c = img.get_pixel(p[0] as u32, p[1] as u32);
                c[0] as i32 > c[1] as i32 + 80 && c[0] as i32 > c[2] as i32 + 80 && c[1] < 120
            })
            .count()
    };
    assert!(
        reddish(&after.img) > reddish(&before.img) + stroke.len() / 3,
        "painted hazard colour not visible ({} vs {})",
        reddish(&after.img),
        reddish(&before.img)
    );
    // The new path keeps away from the painted stroke.
    let min_d = after
        .info
        .path_px
        .iter()
        .flat_map(|p| {
            stroke
                .iter()
                .map(move |s| ((p[0] - s[0]).powi(2) + (p[1] - s[1]).powi(2)).sqrt())
        })
        .fold(f32::INFINITY, f32::min);
    assert!(
        min_d > 14.0,
        "the re-planned path passes {min_d:.1} px from the painted hazard"
    );
}

#[test]
fn cost_landscape_is_not_uniform_and_has_its_legend() {
    let s = load(shots(), "landscape");
    // The view varies (heat-map colours across the slice).
    let heat: Vec<[f32; 3]> = (0..5)
        .map(|i| optiworld::editing::slice::heat_color(i as f32 / 4.0))
        .collect();
    let kinds = heat
        .iter()
        .filter(|c| count_color(&s.img, **c, 30) > 50)
        .count();
    assert!(
        kinds >= 3,
        "landscape shows only {kinds} of the colour map's hues"
    );
    // The legend's colour bar in the top-right corner holds both ends of the map.
    let (w, _) = (s.img.width(), s.img.height());
    let corner = image::imageops::crop_imm(&s.img, w - 200, 0, 200, 80).to_image();
    assert!(
        count_color(&corner, heat[0], 25) > 10 && count_color(&corner, heat[4], 25) > 10,
        "no colour-bar legend"
    );
}

#[test]
fn a_sweep_pins_one_coloured_path_per_step() {
    let s = load(shots(), "sweep");
    let shown = (0..3)
        .map(optiworld::export::overview::palette_color)
        .filter(|c| count_color(&s.img, *c, 30) > 30)
        .count();
    assert_eq!(
        shown, 3,
        "each of the 3 swept plans should show in its own colour"
    );
}

/// A table pixel in front of the laptop near the table's edge (below the laptop in the
/// image, where the camera sees the table; behind it the screen hides the table).
fn table_edge_pixel(scene: &optiworld::Scene) -> [u32; 2] {
    let laptop: Vec<usize> = (0..scene.label_map.len())
        .filter(|&i| scene.valid[i] && scene.label_map[i] == 4)
        .collect();
    let u = laptop.iter().map(|i| i % scene.width).sum::<usize>() / laptop.len();
    let bottom = laptop
        .iter()
        .map(|i| i / scene.width)
        .max()
        .expect("laptop");
    let table: Vec<usize> = (bottom..scene.height)
        .filter(|&v| scene.valid[v * scene.width + u] && scene.label_map[v * scene.width + u] == 3)
        .collect();
    let v = table[table.len().saturating_sub(12)];
    [u as u32, v as u32]
}

#[test]
fn a_dragged_path_passes_its_via_point_and_shows_it() {
    let dir = fresh_dir("headless-drag");
    let scene = optiworld::Scene::load(&scenes().join("teaser")).expect("teaser");
    let to = table_edge_pixel(&scene);
    run_script(
        &dir,
        serde_json::json!([
            { "panels": false }, { "path_color": "flat" }, { "camera": "top" }, "wait_plan",
            { "screenshot": "before" },
            { "drag_path": { "frame": 24, "to_pixel": to, "height_m": 0.04 } }, "wait_plan",
            { "screenshot": "dragged" },
            { "clear_via": {} }, "wait_plan", { "screenshot": "cleared" },
            "quit"
        ]),
    );
    let (before, dragged, cleared) = (
        load(&dir, "before"),
        load(&dir, "dragged"),
        load(&dir, "cleared"),
    );
    assert!(before.info.via_px.is_empty() && cleared.info.via_px.is_empty());
    assert_eq!(dragged.info.via_px.len(), 1, "{:?}", dragged.info);
    let marker = hit_fraction(&dragged.img, &dragged.info.via_px, VIA_COLOR, 7);
    assert_eq!(marker, 1.0, "no via marker near {:?}", dragged.info.via_px);
    assert!(count_color(&before.img, VIA_COLOR, 30) < 5);
    // The drawn path passes the marker, and it moved.
    let v = dragged.info.via_px[0];
    let gap = |px: &[[f32; 2]]| {
        px.iter()
            .map(|p| ((p[0] - v[0]).powi(2) + (p[1] - v[1]).powi(2)).sqrt())
            .fold(f32::INFINITY, f32::min)
    };
    assert!(
        gap(&dragged.info.path_px) < 6.0,
        "path {} px from the via-point",
        gap(&dragged.info.path_px)
    );
    assert!(
        gap(&before.info.path_px) > 15.0,
        "the path was already there"
    );
    let plan = optiworld::Plan::load(Path::new(dragged.info.plan.as_deref().expect("plan")))
        .expect("plan");
    assert!(
        plan.vias[0].distance_m <= plan.weights.via_radius + 1e-3,
        "{:?}",
        plan.vias
    );
    assert!(!plan.metrics.violation, "{:?}", plan.metrics);
    // Cleared, the plan is the first one again.
    assert_eq!(cleared.info.path_px, before.info.path_px);
}

/// A turn set by a script step is planned (the last frame turned 90° about up), the ring
/// at the goal shows it, and removing it plans the object unturned again.
#[test]
fn a_turn_at_the_goal_is_planned_and_shown_by_its_ring() {
    let dir = fresh_dir("headless-turn");
    run_script(
        &dir,
        serde_json::json!([
            { "panels": false }, { "path_color": "flat" }, { "camera": "top" }, "wait_plan",
            { "frame": 48 }, { "screenshot": "straight" },
            { "goal_rotation": { "yaw_deg": 90 } }, "wait_plan", { "frame": 48 },
            { "screenshot": "turned" },
            { "goal_rotation": null }, "wait_plan", { "screenshot": "unturned" },
            "quit"
        ]),
    );
    let (straight, turned, unturned) = (
        load(&dir, "straight"),
        load(&dir, "turned"),
        load(&dir, "unturned"),
    );
    let plan_of = |s: &Shot| {
        optiworld::Plan::load(Path::new(s.info.plan.as_deref().expect("plan"))).expect("plan")
    };
    let plan = plan_of(&turned);
    let last = plan.frame_rotations()[plan.frames.len() - 1];
    let up = optiworld::math::vec3(plan.up);
    let angle = (((last.trace() - 1.0) * 0.5).clamp(-1.0, 1.0))
        .acos()
        .to_degrees();
    assert!((angle - 90.0).abs() < 2.0, "turned {angle:.1}°");
    assert!(
        (last * up - up).norm() < 1e-3,
        "the turn is about up: {last}"
    );
    assert!(plan_of(&unturned).rotations.is_empty());
    assert!(plan_of(&straight).rotations.is_empty());
    // The ring is drawn where the object ends, only while there is a turn.
    let ring = count_color(&turned.img, TURN_COLOR, 40);
    assert!(ring > 40, "{ring} ring pixels");
    assert!(count_color(&straight.img, TURN_COLOR, 40) < 5);
    assert!(count_color(&unturned.img, TURN_COLOR, 40) < 5);
}

#[test]
fn panels_render_in_headless_mode() {
    let s = load(shots(), "panels");
    // The side panels are egui's dark grey; they fill the left and right edges.
    let grey = |x: u32| {
        (0..s.img.height())
            .filter(|&y| {
                let c = s.img.get_pixel(x, y);
                (c[0] as i32 - c[1] as i32).abs() < 6 && c[0] < 60 && c[0] > 15
            })
            .count()
    };
    assert!(
        grey(5) > (SIZE[1] / 2) as usize && grey(SIZE[0] - 5) > (SIZE[1] / 2) as usize,
        "side panels missing"
    );
    assert!(
        s.info.viewport[0] > 50.0,
        "the 3D viewport should start right of the left panel"
    );
    // And they hold their widgets: light text on the grey down a good part of each panel
    // (an empty panel has none).
    let [vx, _, vw, _] = s.info.viewport;
    let text_rows = |xs: std::ops::Range<u32>| {
        (0..s.img.height())
            .filter(|&y| {
                xs.clone().any(|x| {
                    let c = s.img.get_pixel(x, y);
                    c[0] > 120 && c[1] > 120 && c[2] > 120
                })
            })
            .count()
    };
    let (left, right) = (
        text_rows(0..vx as u32),
        text_rows((vx + vw) as u32..SIZE[0]),
    );
    let h = SIZE[1] as usize;
    assert!(
        left > h / 4 && right > h / 4,
        "panels without text: {left} and {right} of {h} rows hold text"
    );
}

/// The photo view lines the point map up with the image pixel for pixel, also when the
/// principal point is off the image centre (a teaser rendered with cx, cy shifted).
#[test]
fn photo_view_lines_up_with_an_off_centre_image() {
    let scratch = optiworld::scratch::tempdir().expect("tmp");
    let dir = scratch.path().to_path_buf();
    let scene_dir = dir.join("scene");
    let mut synth = optiworld::synth::catalog::teaser((SIZE[0], SIZE[1]));
    synth.camera.intrinsics.cx -= 55.0;
    synth.camera.intrinsics.cy += 30.0;
    optiworld::synth::write_scene(&synth, &scene_dir).expect("write scene");
    let script = serde_json::json!({ "size": SIZE, "timeout_s": 240, "steps": [
        { "panels": false }, { "camera": "photo" }, "wait_plan", { "screenshot": "photo" }, "quit"
    ]});
    std::fs::write(dir.join("script.json"), script.to_string()).expect("script");
    let (ok, out, err) = common::run(&[
        "headless",
        scene_dir.to_str().expect("utf8"),
        "--script",
        dir.join("script.json").to_str().expect("utf8"),
        "--out",
        dir.join("out").to_str().expect("utf8"),
    ]);
    assert!(ok, "headless run failed:\n{out}\n{err}");
    let shot = image::open(dir.join("out").join("photo.png"))
        .expect("screenshot")
        .to_rgb8();
    let photo = image::open(scene_dir.join("image.jpg"))
        .expect("image")
        .to_rgb8();
    // Mean absolute difference with the image shifted by (dx, dy), over the overlap.
    let mad = |dx: i32, dy: i32| {
        let (mut sum, mut n) = (0u64, 0u64);
        for y in 4..SIZE[1] as i32 - 4 {
            for x in 4..SIZE[0] as i32 - 4 {
                let (a, b) = (
                    shot.get_pixel(x as u32, y as u32),
                    photo.get_pixel((x + dx) as u32, (y + dy) as u32),
                );
                sum += (0..3).map(|k| a[k].abs_diff(b[k]) as u64).sum::<u64>();
                n += 3;
            }
        }
        sum as f64 / n as f64
    };
    let aligned = mad(0, 0);
    let mut best = (aligned, 0, 0);
    for dy in -4..=4 {
        for dx in -4..=4 {
            let m = mad(dx, dy);
            if m < best.0 {
                best = (m, dx, dy);
            }
        }
    }
    println!("photo view vs image: {aligned:.2} grey levels at (0, 0), best {best:?}");
    assert_eq!(
        (best.1, best.2),
        (0, 0),
        "the photo view is offset from the image"
    );
    assert!(
        aligned < 8.0,
        "the photo view differs from the image by {aligned:.1} grey levels"
    );
}

/// Without a display the editor says so and points to headless mode, without a panic.
#[cfg(target_os = "linux")]
#[test]
fn the_editor_without_a_display_is_a_clear_error() {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_optiworld"))
        .arg("view")
        .env_remove("DISPLAY")
        .env_remove("WAYLAND_DISPLAY")
        .output()
        .expect("spawn optiworld");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(!err.contains("panicked"), "{err}");
    assert!(
        err.contains("no display") && err.contains("headless"),
        "{err}"
    );
}

/// A step that fails (an annotation that is not one, a weight out of range, an export
/// onto a file) ends the script with a non-zero exit code naming the step; export
/// folders stay inside --out; the scene folder is not an output folder.
#[test]
fn failed_steps_fail_the_script_and_outputs_stay_inside_out() {
    let dir = optiworld::scratch::tempdir().expect("tmp");
    let not_annotation = dir.path().join("not-annotation.json");
    std::fs::write(&not_annotation, b"[1, 2, 3]").expect("write");
    let out = dir.path().join("out");
    std::fs::create_dir_all(&out).expect("mkdir");
    std::fs::write(out.join("taken"), b"a file").expect("write");
    let teaser = scenes().join("teaser");
    let cases = [
        (
            serde_json::json!([{ "load_annotation": not_annotation }, "quit"]),
            "step 0",
        ),
        (
            serde_json::json!(["wait_plan", { "set": { "safe": -1.0 } }, "quit"]),
            "step 1",
        ),
        (
            serde_json::json!(["wait_plan", { "export_das": "taken" }, "quit"]),
            "step 1",
        ),
        (
            serde_json::json!(["wait_plan", { "export_das": "../../x" }, "quit"]),
            "export_das",
        ),
    ];
    let fails = |script: &Path, out: &Path, needles: &[&str]| {
        let s = |p: &Path| p.to_str().expect("utf8").to_string();
        let (teaser, script, out) = (s(&teaser), s(script), s(out));
        common::run_fails_with(
            &["headless", &teaser, "--script", &script, "--out", &out],
            needles,
        );
    };
    for (i, (steps, needle)) in cases.into_iter().enumerate() {
        let script = dir.path().join(format!("script{i}.json"));
        let body = serde_json::json!({ "size": [160, 120], "timeout_s": 120, "steps": steps });
        std::fs::write(&script, body.to_string()).expect("script");
        fails(&script, &out, &[needle]);
    }
    assert_eq!(std::fs::read(out.join("taken")).expect("read"), b"a file");
    assert!(!dir.path().join("x").exists());
    // --out onto the scene: refused before anything runs.
    fails(
        &dir.path().join("script0.json"),
        &teaser,
        &["--out", "input folder"],
    );
}

/// Without a usable XDG_RUNTIME_DIR (CI, containers) a headless run says nothing that
/// reads as an error.
#[cfg(unix)]
#[test]
fn a_headless_run_without_a_runtime_dir_prints_no_error() {
    let dir = optiworld::scratch::tempdir().expect("tmp");
    let script = dir.path().join("script.json");
    let body =
        serde_json::json!({ "size": [160, 120], "timeout_s": 120, "steps": ["wait_plan", "quit"] });
    std::fs::write(&script, body.to_string()).expect("script");
    for runtime in [None, Some("/nonexistent-runtime-dir")] {
        let mut cmd = std::process::Command::new(env!("CARGO_BIN_EXE_optiworld"));
        cmd.args(["headless", scenes().join("teaser").to_str().expect("utf8")])
            .arg("--script")
            .arg(&script)
            .arg("--out")
            .arg(dir.path().join("out"));
        match runtime {
            None => cmd.env_remove("XDG_RUNTIME_DIR"),
            Some(r) => cmd.env("XDG_RUNTIME_DIR", r),
        };
        let out = cmd.output().expect("spawn");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(out.status.success(), "{err}");
        assert!(!err.contains("XDG_RUNTIME_DIR"), "{err}");
    }
}

/// A raw frame (the clutter scene rendered without labels) annotated end to end by a
/// script: propose the supports, segment the mug with one click and make it the object,
/// rename it, set a goal, plan, screenshot, save — and the saved scene reopens with the
/// same labels, the annotation naming the new label.
#[test]
fn a_script_annotates_a_raw_frame_end_to_end() {
    let dir = optiworld::scratch::tempdir().expect("tmp");
    let scene_dir = dir.path().join("raw");
    let s = optiworld::synth::catalog::clutter((480, 320));
    optiworld::synth::write_scene(&s, &scene_dir).expect("synth");
    let truth = optiworld::Scene::load(&scene_dir).expect("truth");
    let mug_id = truth
        .labels
        .iter()
        .find(|l| l.name == "mug")
        .expect("mug")
        .id;
    let mug: Vec<usize> = truth
        .valid_indices()
        .filter(|&i| truth.label_map[i] == mug_id)
        .collect();
    let click = mug[mug.len() / 2];
    let (u, v) = (click % truth.width, click / truth.width);
    // Raw: no labels, no object, no up.
    let manifest = scene_dir.join("scene.json");
    let mut m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&manifest).expect("m")).expect("json");
    m.as_object_mut().expect("obj").remove("up");
    m["labels"] = serde_json::json!({"entries": []});
    std::fs::write(&manifest, m.to_string()).expect("write");
    let mut a: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(scene_dir.join("annotation.json")).expect("a"),
    )
    .expect("json");
    let goal = a["goals"][0]["pixel"].clone();
    a.as_object_mut().expect("obj").remove("object");
    a["goals"] = serde_json::json!([]);
    std::fs::write(scene_dir.join("annotation.json"), a.to_string()).expect("write");

    let out = dir.path().join("shots");
    let script = serde_json::json!({ "size": SIZE, "timeout_s": 240, "steps": [
        { "propose_labels": {} },
        { "segment": { "pixels": [[u, v]], "name": "cup", "object": true } },
        { "set_goal": { "pixel": goal } },
        "wait_plan",
        { "screenshot": "raw_annotated" },
        "save",
        "quit",
    ]});
    let path = dir.path().join("script.json");
    std::fs::write(&path, script.to_string()).expect("script");
    let (ok, stdout, err) = common::run(&[
        "headless",
        scene_dir.to_str().expect("utf8"),
        "--script",
        path.to_str().expect("utf8"),
        "--out",
        out.to_str().expect("utf8"),
    ]);
    assert!(ok, "headless run failed:\n{stdout}\n{err}");
    let shot = load(&out, "raw_annotated");
    assert!(distinct_colors(&shot.img) > 50, "blank screenshot");
    let plan = optiworld::Plan::load(&out.join("raw_annotated.plan.json")).expect("plan");

    let saved = optiworld::Scene::load(&scene_dir).expect("reopen");
    let object = saved.annotation.object.expect("the object is saved");
    let cup = saved.label(object).expect("label");
    assert_eq!(cup.name, "cup");
    assert_eq!(plan.object, object);
    let got: Vec<u32> = saved
        .valid_indices()
        .filter(|&i| saved.label_map[i] == object)
        .map(|i| i as u32)
        .collect();
    let want: Vec<u32> = mug.iter().map(|&i| i as u32).collect();
    let score = optiworld::editing::segment::iou(&got, &want);
    assert!(
        score >= 0.85,
        "the saved cup label has IoU {score:.2} with the mug"
    );
    assert!(
        saved
            .labels
            .iter()
            .any(|l| l.name.starts_with("support") || l.name == "floor")
    );
    let again = optiworld::Scene::load(&scene_dir).expect("reopen twice");
    assert_eq!(again.labels, saved.labels);
    assert_eq!(again.label_map, saved.label_map);
}

/// A raw frame's folder made the way a user makes it: the Motorcycle frame through
/// `import rgbd`, or a Kinect frame of the mOSD learn set through `import pcd` (its
/// labels set aside as the truth). Returns the raw scene, the truth scene (labels) when
/// there is one, the thing to click and the goal pixel.
struct RawFrame {
    name: String,
    raw: PathBuf,
    truth: Option<(optiworld::Scene, u16)>,
    object_px: [u32; 2],
    goal_px: [u32; 2],
}

fn raw_frames(dir: &Path) -> Vec<RawFrame> {
    let s = |p: &Path| p.to_str().expect("utf8").to_string();
    let mut frames = Vec::new();
    if let Some(raw) = common::motorcycle_scene(dir) {
        // The yellow bottle of oil on the top shelf, to the floor in front of the bench.
        frames.push(RawFrame {
            name: "motorcycle".into(),
            raw,
            truth: None,
            object_px: [408, 72],
            goal_px: [120, 470],
        });
    }
    if let Some(set) = common::learn_set() {
        // Every fourth frame: boxes, stacks, occluded objects, cylinders.
        for f in common::learn_files(&set).iter().step_by(4) {
            let stem = f.file_stem().expect("stem").to_string_lossy().into_owned();
            let (raw, truth_dir) = (dir.join(&stem), dir.join(format!("{stem}-truth")));
            let (ok, _, err) = common::run(&["import", "pcd", &s(f), "--out", &s(&raw)]);
            assert!(ok, "import pcd {stem}: {err}");
            let (ok, _, err) = common::run(&[
                "import",
                "pcd",
                &s(f),
                "--labels-from-field",
                "label",
                "--out",
                &s(&truth_dir),
            ]);
            assert!(ok, "import pcd {stem}: {err}");
            let truth = optiworld::Scene::load(&truth_dir).expect("truth");
            let object = common::largest_object(&truth).expect("objects");
            let object_px =
                optiworld::editing::pick::innermost_pixel(&truth, |l| l == object).expect("object");
            // The most open part of the table (mOSD labels 1–9), as a person picks it.
            let goal_px =
                optiworld::editing::pick::innermost_pixel(&truth, |l| (1..10).contains(&l))
                    .expect("table");
            frames.push(RawFrame {
                name: stem,
                raw,
                truth: Some((truth, object)),
                object_px,
                goal_px,
            });
        }
    }
    frames
}

/// What a user does from opening a raw frame to DaS inputs written: the Object tool,
/// a click on the thing, Enter (or a second click on it), a click on the goal, Ctrl+E —
/// five actions, each a real
/// key press or click through the editor's own input handling (waiting for the plan
/// is no action). The object is the clicked thing (its truth mask on Kinect frames),
/// the export lands in the run's output folder and loads as DaS loads it.
#[test]
fn a_raw_frame_takes_five_actions_to_das_inputs() {
    let dir = optiworld::scratch::tempdir().expect("tmp");
    let frames = raw_frames(dir.path());
    if frames.is_empty() {
        common::skipped("no real frame (scikit-image, OPTIWORLD_MOSD_DIR)");
        return;
    }
    let mut failures = Vec::new();
    let mut kinect = 0;
    for f in &frames {
        kinect += f.truth.is_some() as usize;
        // Half the frames accept the segment with a second click on it instead of Enter.
        let second_click = f.truth.is_some() && kinect % 2 == 0;
        if let Err(why) = five_actions(dir.path(), f, second_click) {
            eprintln!("{}: {why}", f.name);
            assert!(f.truth.is_some(), "{}: {why}", f.name);
            failures.push(format!("{}: {why}", f.name));
        }
    }
    // On Kinect frames the test's object is the largest (a box under another box is
    // then correctly unreachable) and an occluded one may need a second seed.
    assert!(
        4 * failures.len() <= kinect,
        "{} of {kinect} Kinect frames fail the five actions:\n  {}",
        failures.len(),
        failures.join("\n  ")
    );
}

/// The five actions on frame `f`: why they did not end in DaS inputs of the clicked
/// object at its goal.
fn five_actions(dir: &Path, f: &RawFrame, second_click: bool) -> Result<(), String> {
    let accept = if second_click {
        serde_json::json!({ "click": { "pixel": f.object_px } })
    } else {
        serde_json::json!({ "key": "Enter" })
    };
    let steps = serde_json::json!([
        { "key": "O" },
        { "click": { "pixel": f.object_px } },
        accept,
        { "click": { "pixel": f.goal_px } },
        "wait_plan",
        { "key": "Ctrl+E" },
        "quit",
    ]);
    let actions = steps
        .as_array()
        .expect("steps")
        .iter()
        .filter(|s| s.get("key").is_some() || s.get("click").is_some())
        .count();
    assert_eq!(actions, 5);
    let out = dir.join(format!("{}-out", f.name));
    let script = serde_json::json!({ "size": [1280, 720], "timeout_s": 240, "steps": steps });
    let path = dir.join(format!("{}-flow.json", f.name));
    std::fs::write(&path, script.to_string()).expect("script");
    let (ok, stdout, err) = common::run(&[
        "headless",
        f.raw.to_str().expect("utf8"),
        "--script",
        path.to_str().expect("utf8"),
        "--out",
        out.to_str().expect("utf8"),
    ]);
    if !ok {
        let last = err.lines().rfind(|l| l.contains("error"));
        return Err(format!(
            "headless run failed: {}\n{stdout}",
            last.unwrap_or(&err)
        ));
    }
    let exports: Vec<PathBuf> = std::fs::read_dir(&out)
        .expect("out")
        .flatten()
        .map(|e| e.path())
        .filter(|p| {
            p.file_name()
                .is_some_and(|n| n.to_string_lossy().starts_with("das-"))
        })
        .collect();
    assert_eq!(exports.len(), 1, "{}: exports {exports:?}", f.name);
    common::das_inputs_load(&exports[0]).unwrap_or_else(|e| panic!("{}: {e}", f.name));
    let plan = optiworld::Plan::load(&exports[0].join("plan.json")).expect("plan");
    let scene = optiworld::Scene::load(&f.raw).expect("scene");
    let label = scene.label(plan.object).expect("the object is a label");
    assert_eq!(label.name, "object 1", "{}: the proposed name", f.name);
    let got: Vec<u32> = scene
        .valid_indices()
        .filter(|&i| scene.label_map[i] == plan.object)
        .map(|i| i as u32)
        .collect();
    match &f.truth {
        Some((truth, object)) => {
            let want: Vec<u32> = truth
                .valid_indices()
                .filter(|&i| truth.label_map[i] == *object)
                .map(|i| i as u32)
                .collect();
            let score = optiworld::editing::segment::iou(&got, &want);
            if score < 0.7 {
                return Err(format!(
                    "the clicked object has IoU {score:.2} with its truth"
                ));
            }
        }
        None if !(300..6000).contains(&got.len()) => {
            return Err(format!("the bottle's segment has {} pixels", got.len()));
        }
        None => {}
    }
    if plan.metrics.goal_error >= 0.05 {
        return Err(format!(
            "object pixel {:?}, goal pixel {:?}: ends {:.3} m from the goal ({:?})",
            f.object_px, f.goal_px, plan.metrics.goal_error, plan.notes
        ));
    }
    Ok(())
}

/// The side panels at 1280×720 and 1600×960, through a raw frame's annotation (a grown
/// segment waiting, a plan, the Segment tool's options, a dozen proposed labels): all
/// of each panel is in view without scrolling, none wider than the panel, and the 3D
/// view stays where it is whatever the tool.
#[test]
fn panels_fit_the_window_and_tools_never_move_the_view() {
    let dir = optiworld::scratch::tempdir().expect("tmp");
    let Some(f) = raw_frames(dir.path()).into_iter().next() else {
        common::skipped("no real frame (scikit-image, OPTIWORLD_MOSD_DIR)");
        return;
    };
    for size in [[1280u32, 720], [1600, 960]] {
        let scene = dir.path().join(format!("panels-{}", size[0]));
        common::copy_dir(&f.raw, &scene);
        let out = dir.path().join(format!("panels-{}-out", size[0]));
        let script = serde_json::json!({ "size": size, "timeout_s": 240, "steps": [
            { "key": "O" },
            { "click": { "pixel": f.object_px } },
            { "screenshot": "pending" },
            { "key": "Enter" },
            { "click": { "pixel": f.goal_px } },
            "wait_plan",
            { "screenshot": "planned" },
            { "key": "S" },
            { "click": { "pixel": f.goal_px } },
            { "screenshot": "segment_tool" },
            { "propose_labels": {} },
            "wait_plan",
            { "screenshot": "proposed" },
            "quit",
        ]});
        let path = dir.path().join(format!("panels-{}.json", size[0]));
        std::fs::write(&path, script.to_string()).expect("script");
        let (ok, stdout, err) = common::run(&[
            "headless",
            scene.to_str().expect("utf8"),
            "--script",
            path.to_str().expect("utf8"),
            "--out",
            out.to_str().expect("utf8"),
        ]);
        assert!(ok, "headless run failed:\n{stdout}\n{err}");
        let mut viewports = Vec::new();
        for shot in ["pending", "planned", "segment_tool", "proposed"] {
            let s = load(&out, shot);
            let [left, right] = s.info.panel_overflow.expect("panels shown");
            for (panel, [across, down]) in [("left", left), ("right", right)] {
                assert!(
                    across <= 0.5 && down <= 0.5,
                    "{}×{} {shot}: the {panel} panel's content reaches {across:.0} px past \
                     its width and {down:.0} px below its view",
                    size[0],
                    size[1]
                );
            }
            viewports.push(s.info.viewport);
        }
        assert!(
            viewports.windows(2).all(|v| v[0] == v[1]),
            "{}×{}: the 3D view moved: {viewports:?}",
            size[0],
            size[1]
        );
    }
}
