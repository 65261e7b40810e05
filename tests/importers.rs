//! Importers on files written the way the real tools write them, and bad input.

mod common;

use std::path::Path;

use common::{copy_dir, run, run_fails_with, scenes};
use optiworld::scene::{Scene, SceneError, exr_io, masks, moge, ply, rgbd};
use optiworld::synth::{catalog, raycast};

fn moge_folder(dir: &std::path::Path) -> raycast::Rendered {
    let s = catalog::teaser((96, 64));
    let r = raycast::render(&s.primitives, &s.camera);
    moge::write_moge_folder(dir, &r.image, &r.points, &s.camera.intrinsics).expect("write moge");
    r
}

#[test]
fn bundled_scenes_inspect_as_json() {
    for name in catalog::BUNDLED {
        let path = scenes().join(name);
        let (ok, out, err) = run(&["inspect", path.to_str().expect("utf8"), "--json"]);
        assert!(ok, "{name}: {err}");
        let v: serde_json::Value = serde_json::from_str(&out).expect("json");
        for key in [
            "width",
            "height",
            "valid_points",
            "intrinsics",
            "labels",
            "up",
        ] {
            assert!(v.get(key).is_some(), "{name}: missing {key}");
        }
        assert!(v["valid_points"].as_u64().expect("n") > 1000);
        let labels = v["labels"].as_array().expect("labels");
        assert!(
            labels.iter().any(|l| l["role"] == "manipulable_object"),
            "{name}: no object"
        );
        for k in ["fx", "fy", "cx", "cy"] {
            assert!(v["intrinsics"][k].as_f64().expect("k") > 0.0);
        }
    }
}

#[test]
fn moge_infer_folder_is_a_scene() {
    let dir = optiworld::scratch::tempdir().expect("tmp");
    let r = moge_folder(dir.path());
    let scene = Scene::load(dir.path()).expect("moge folder loads");
    assert_eq!((scene.width, scene.height), (96, 64));
    // Intrinsics come from fov.json (two decimals): fx = W / (2 tan(fov_x/2)).
    let fov: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("fov.json")).expect("fov"))
            .expect("json");
    let fx = 96.0 / (2.0 * (fov["fov_x"].as_f64().expect("fov_x").to_radians() / 2.0).tan());
    assert!((scene.intrinsics.fx as f64 - fx).abs() < 1e-3);
    assert_eq!(scene.intrinsics.cx, 48.0);
    assert_eq!(
        scene.valid_count(),
        r.points.iter().filter(|p| p[2].is_finite()).count()
    );
    assert!(scene.labels.is_empty());
    let (ok, out, err) = run(&["inspect", dir.path().to_str().expect("utf8")]);
    assert!(ok, "{err}");
    assert!(out.contains("96x64"), "{out}");
}

#[test]
fn masks_in_all_three_formats() {
    let dir = optiworld::scratch::tempdir().expect("tmp");
    let r = moge_folder(dir.path());
    let (w, h) = (96, 64);
    // SAM 2 palettised ids, SAM 3 NPY (N,H,W) bool, and a binary PNG per object.
    masks::write_palettised_png(&dir.path().join("ids.png"), w, h, &r.labels).expect("png");
    let cup: Vec<bool> = r.labels.iter().map(|&l| l == 5).collect();
    let laptop: Vec<bool> = r.labels.iter().map(|&l| l == 4).collect();
    masks::write_npy_masks(
        &dir.path().join("masks.npy"),
        w,
        h,
        &[cup.clone(), laptop.clone()],
    )
    .expect("npy");
    let bin = image::GrayImage::from_fn(w as u32, h as u32, |x, y| {
        image::Luma([if cup[(y as usize) * w + x as usize] {
            255
        } else {
            0
        }])
    });
    bin.save(dir.path().join("cup.png")).expect("png");
    let manifest = |labels: serde_json::Value| serde_json::json!({"format": "optiworld-scene", "version": 1, "image": "image.jpg", "points": "points.exr", "mask": "mask.png", "fov": "fov.json", "labels": labels});
    for (labels, expect_cup_id) in [
        (serde_json::json!({"map": "ids.png"}), 5u16),
        (
            serde_json::json!({"npy": "masks.npy", "entries": [{"id": 1, "name": "cup of water"}, {"id": 2, "name": "laptop"}]}),
            1,
        ),
        (
            serde_json::json!({"masks": [{"file": "cup.png", "id": 9}], "entries": [{"id": 9, "name": "cup"}]}),
            9,
        ),
    ] {
        std::fs::write(dir.path().join("scene.json"), manifest(labels).to_string()).expect("write");
        let scene = Scene::load(dir.path()).expect("load");
        let n = scene.label_point_count(expect_cup_id);
        assert_eq!(
            n,
            cup.iter()
                .zip(&scene.valid)
                .filter(|(c, v)| **c && **v)
                .count()
        );
        assert!(n > 0);
    }
}

#[test]
fn rgbd_frame_with_open3d_intrinsics() {
    let dir = optiworld::scratch::tempdir().expect("tmp");
    let (w, h) = (64u32, 48u32);
    let color = image::RgbImage::from_pixel(w, h, image::Rgb([120, 100, 80]));
    color.save(dir.path().join("c.png")).expect("png");
    // 16-bit depth, 1000 units per metre: a plane at 1.5 m with a hole.
    let depth = image::ImageBuffer::<image::Luma<u16>, Vec<u16>>::from_fn(w, h, |x, y| {
        image::Luma([if x < 4 && y < 4 { 0 } else { 1500 }])
    });
    depth.save(dir.path().join("d.png")).expect("png");
    let k = optiworld::scene::Intrinsics {
        fx: 60.0,
        fy: 60.0,
        cx: 32.0,
        cy: 24.0,
        width: w,
        height: h,
    };
    rgbd::write_open3d_intrinsics(&dir.path().join("k.json"), &k).expect("k");
    let p = |n: &str| dir.path().join(n).display().to_string();
    // `import rgbd` of c.png + d.png with the given further arguments into `out`.
    let import = |options: &[&str], out: &Path| {
        let (color, depth, out) = (p("c.png"), p("d.png"), out.display().to_string());
        let mut args = vec!["import", "rgbd", "--color", &color, "--depth", &depth];
        args.extend_from_slice(options);
        args.extend_from_slice(&["--out", &out]);
        let (ok, stdout, err) = run(&args);
        assert!(ok, "{err}");
        stdout
    };
    let out = dir.path().join("scene");
    let k_json = p("k.json");
    let stdout = import(&["--depth-scale", "1000", "--intrinsics", &k_json], &out);
    assert!(stdout.contains("valid points"), "{stdout}");
    let scene = Scene::load(&out).expect("load");
    assert_eq!(scene.valid_count(), (w * h - 16) as usize);
    let c = scene.point_at(31, 23).expect("valid");
    assert!((c.z - 1.5).abs() < 1e-6);
    // Pixel (31, 23) centre is at u = 31.5 = cx − 0.5, i.e. x = −0.5/60 · z.
    assert!((c.x - (-0.5 / 60.0 * 1.5)).abs() < 1e-5, "{c:?}");
    // Same with fx/fy/cx/cy on the command line (OpenCV convention).
    let out2 = dir.path().join("scene2");
    let opencv = ["--fx", "60", "--fy", "60", "--cx", "31.5", "--cy", "23.5"];
    import(&opencv, &out2);
    let s2 = Scene::load(&out2).expect("load");
    assert_eq!(s2.intrinsics, scene.intrinsics);
}

#[test]
fn ply_ascii_and_binary_inspect() {
    let dir = optiworld::scratch::tempdir().expect("tmp");
    let cloud = ply::PointCloud {
        points: vec![[0.0, 0.0, 1.0], [1.0, 2.0, 3.0], [-1.0, 0.5, 2.0]],
        colors: Some(vec![[1, 2, 3]; 3]),
    };
    for binary in [false, true] {
        let path = dir.path().join(format!("c{binary}.ply"));
        ply::write_ply(&path, &cloud, binary).expect("write");
        let (ok, out, err) = run(&["inspect", path.to_str().expect("utf8"), "--json"]);
        assert!(ok, "{err}");
        let v: serde_json::Value = serde_json::from_str(&out).expect("json");
        assert_eq!(v["points"], 3);
        assert_eq!(v["colors"], true);
    }
}

#[test]
fn up_is_estimated_from_the_planes_whatever_the_labels_are_called() {
    let dir = optiworld::scratch::tempdir().expect("tmp");
    copy_dir(&scenes().join("teaser"), dir.path());
    let given = Scene::load(dir.path()).expect("load").up;
    let mut m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("scene.json")).expect("m"))
            .expect("json");
    m.as_object_mut().expect("obj").remove("up");
    // No label is named like a support: the geometry alone gives up.
    for e in m["labels"]["entries"].as_array_mut().expect("entries") {
        let id = e["id"].as_u64().expect("id");
        e["name"] = serde_json::json!(format!("thing {id}"));
    }
    std::fs::write(dir.path().join("scene.json"), m.to_string()).expect("write");
    let scene = Scene::load(dir.path()).expect("load");
    assert_eq!(scene.up_source, optiworld::scene::UpSource::Planes);
    assert!(
        scene.up.dot(&given) > 0.999,
        "{:?} vs {:?}",
        scene.up,
        given
    );
}

#[test]
fn bad_inputs_give_clear_errors() {
    let dir = optiworld::scratch::tempdir().expect("tmp");
    let d = dir.path();
    // Missing folder and a folder that is not a scene.
    run_fails_with(
        &["inspect", d.join("nope").to_str().expect("utf8")],
        &["nope", "no such scene folder"],
    );
    std::fs::create_dir_all(d.join("empty")).expect("mkdir");
    run_fails_with(
        &["inspect", d.join("empty").to_str().expect("utf8")],
        &["not a scene"],
    );

    let fresh = |name: &str| {
        let p = d.join(name);
        copy_dir(&scenes().join("teaser"), &p);
        p
    };
    // Truncated EXR.
    let s = fresh("trunc_exr");
    let bytes = std::fs::read(s.join("points.exr")).expect("read");
    std::fs::write(s.join("points.exr"), &bytes[..bytes.len() / 3]).expect("write");
    run_fails_with(&["inspect", s.to_str().expect("utf8")], &["points.exr"]);
    // Corrupt image.
    let s = fresh("bad_jpg");
    std::fs::write(s.join("image.jpg"), b"\xff\xd8\xff garbage").expect("write");
    run_fails_with(&["inspect", s.to_str().expect("utf8")], &["image.jpg"]);
    // Truncated label PNG.
    let s = fresh("trunc_png");
    let bytes = std::fs::read(s.join("labels.png")).expect("read");
    std::fs::write(s.join("labels.png"), &bytes[..bytes.len() / 2]).expect("write");
    run_fails_with(&["inspect", s.to_str().expect("utf8")], &["labels.png"]);
    // Mask size differs from the image.
    let s = fresh("mask_size");
    image::GrayImage::new(10, 10)
        .save(s.join("mask.png"))
        .expect("png");
    run_fails_with(
        &["inspect", s.to_str().expect("utf8")],
        &["mask.png", "does not match"],
    );
    // All-invalid point map (inf everywhere, as MoGe marks invalid pixels) and NaN.
    for (name, value) in [("all_inf", f32::INFINITY), ("all_nan", f32::NAN)] {
        let s = fresh(name);
        let (w, h, _) = exr_io::read_points_exr(&s.join("points.exr")).expect("read");
        exr_io::write_points_exr(&s.join("points.exr"), w, h, &vec![[value; 3]; w * h])
            .expect("write");
        run_fails_with(
            &["inspect", s.to_str().expect("utf8")],
            &["no valid (finite) point"],
        );
    }
    // Manifest path escaping the scene folder.
    let s = fresh("escape");
    let m = std::fs::read_to_string(s.join("scene.json"))
        .expect("m")
        .replace("\"points.exr\"", "\"../teaser/points.exr\"");
    std::fs::write(s.join("scene.json"), m).expect("write");
    run_fails_with(
        &["inspect", s.to_str().expect("utf8")],
        &["escapes the scene folder"],
    );
    // Corrupt PLY and NPY.
    std::fs::write(
        d.join("bad.ply"),
        "ply\nformat ascii 1.0\nelement vertex 5\nproperty float x\nend_header\n1\n",
    )
    .expect("write");
    run_fails_with(
        &["inspect", d.join("bad.ply").to_str().expect("utf8")],
        &["bad.ply"],
    );
    std::fs::write(d.join("bad.npy"), b"\x93NUMPY\x01\x00garbage").expect("write");
    assert!(matches!(
        masks::read_npy_masks(&d.join("bad.npy"), 4, 4),
        Err(SceneError::Format { .. })
    ));
    // Absurd size in a PNG header.
    let mut png = Vec::new();
    png.extend_from_slice(b"\x89PNG\r\n\x1a\n\x00\x00\x00\x0dIHDR");
    png.extend_from_slice(&100_000u32.to_be_bytes());
    png.extend_from_slice(&100_000u32.to_be_bytes());
    png.extend_from_slice(&[8, 0, 0, 0, 0, 0, 0, 0, 0]);
    std::fs::write(d.join("huge.png"), &png).expect("write");
    let err = masks::read_id_png(&d.join("huge.png")).expect_err("absurd");
    assert!(err.to_string().contains("huge.png"), "{err}");
    // A bad annotation file names itself.
    let s = fresh("bad_annotation");
    std::fs::write(s.join("annotation.json"), "{ \"object\": \"cup\" }").expect("write");
    run_fails_with(
        &["inspect", s.to_str().expect("utf8")],
        &["annotation.json", "invalid annotation JSON"],
    );
}
