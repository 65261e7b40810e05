//! The surface segmentation's rules on a rendered tabletop with Kinect-like depth (noise
//! growing with the square of the depth, millimetre steps): a box standing on a box and
//! a cylinder against a box are separated at their concave creases, each thing kept whole
//! across its convex edges, the noise measured from the frame.

use optiworld::editing::surfaces::{self, NONE};
use optiworld::math::{Mat3, Vec3};
use optiworld::scene::depth_noise::DepthNoise;
use optiworld::synth::raycast::{Camera, Primitive, Shape, Texture, render};

const TABLE: u16 = 1;
const LOWER: u16 = 2;
const UPPER: u16 = 3;
const CAN: u16 = 4;

fn scene() -> (Vec<[f32; 3]>, Vec<bool>, Vec<u16>, Camera) {
    let prim = |shape, label, color| Primitive {
        shape,
        label,
        color,
        texture: Texture::Plain,
    };
    let prims = vec![
        prim(
            Shape::Plane {
                point: Vec3::zeros(),
                normal: Vec3::z(),
            },
            TABLE,
            [200, 180, 150],
        ),
        prim(
            Shape::Cuboid {
                center: Vec3::new(0.0, 0.0, 0.05),
                half: Vec3::new(0.1, 0.08, 0.05),
                world_from_local: Mat3::identity(),
            },
            LOWER,
            [220, 200, 40],
        ),
        prim(
            Shape::Cuboid {
                center: Vec3::new(0.01, 0.0, 0.13),
                half: Vec3::new(0.06, 0.05, 0.03),
                world_from_local: Mat3::identity(),
            },
            UPPER,
            [240, 240, 240],
        ),
        prim(
            Shape::Cylinder {
                base: Vec3::new(0.14, -0.02, 0.0),
                radius: 0.04,
                height: 0.12,
            },
            CAN,
            [180, 60, 40],
        ),
    ];
    let camera = Camera::look_at(
        Vec3::new(0.35, -0.75, 0.6),
        Vec3::new(0.03, 0.0, 0.06),
        55.0,
        640,
        480,
    );
    let r = render(&prims, &camera);
    // Kinect-like depth: σ = 1.4·10⁻³ z², rounded to millimetres (a fixed hash as the
    // noise, so the test is the same every run).
    let mut points = r.points.clone();
    for (i, p) in points.iter_mut().enumerate() {
        if !p[2].is_finite() {
            continue;
        }
        let mut v = i as u64 ^ 0x9E37_79B9_7F4A_7C15;
        v = (v ^ (v >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        v = (v ^ (v >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        let u = ((v ^ (v >> 31)) >> 40) as f32 / (1u64 << 24) as f32;
        let z = p[2];
        let noisy =
            ((z + (u - 0.5) * 2.0 * 3f32.sqrt() * 1.4e-3 * z * z) * 1000.0).round() / 1000.0;
        let s = noisy / z;
        *p = [p[0] * s, p[1] * s, noisy];
    }
    let valid: Vec<bool> = points.iter().map(|p| p[2].is_finite()).collect();
    (points, valid, r.labels, camera)
}

fn iou(a: &[usize], b: &[usize]) -> f64 {
    let inter = a.iter().filter(|i| b.binary_search(i).is_ok()).count();
    inter as f64 / (a.len() + b.len() - inter).max(1) as f64
}

#[test]
fn stacked_and_touching_things_are_separated_on_noisy_depth() {
    let (points, valid, labels, camera) = scene();
    let (w, h) = (640usize, 480usize);
    let noise = DepthNoise::measure(&points, &valid, w, h);
    // The noise the frame was made with, measured back (at 1 m: 1.4 mm).
    let s = noise.sigma(1.0);
    assert!((0.8e-3..2.2e-3).contains(&s), "σ(1 m) = {s} ({noise:?})");
    let normals = surfaces::normals(&points, &valid, w, h, 3);
    let frame = surfaces::Frame {
        points: &points,
        valid: &valid,
        width: w,
        height: h,
        focal: camera.intrinsics.fx,
        noise,
        normals: &normals,
    };
    // The table is found by the plane stage; here its true pixels stand in for it.
    let candidate: Vec<bool> = (0..w * h).map(|i| valid[i] && labels[i] != TABLE).collect();
    let segment = surfaces::segment(&frame, &candidate);
    for thing in [LOWER, UPPER, CAN] {
        let truth: Vec<usize> = (0..w * h)
            .filter(|&i| valid[i] && labels[i] == thing)
            .collect();
        assert!(truth.len() > 500, "thing {thing}: {} pixels", truth.len());
        // The segment most of the thing's pixels are in.
        let mut counts = std::collections::HashMap::new();
        for &i in &truth {
            if segment[i] != NONE {
                *counts.entry(segment[i]).or_insert(0usize) += 1;
            }
        }
        let (&best, _) = counts.iter().max_by_key(|(_, c)| **c).expect("segmented");
        let got: Vec<usize> = (0..w * h).filter(|&i| segment[i] == best).collect();
        let score = iou(&got, &truth);
        assert!(score >= 0.85, "thing {thing}: IoU {score:.3}");
    }
}
