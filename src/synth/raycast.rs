//! A small CPU ray caster over primitives (planes, oriented boxes, vertical cylinders,
//! spheres) with Lambert shading, one hard shadow and procedural textures. It makes the
//! bundled scenes: image, metric point map and per-pixel labels, all from one ray per
//! pixel, so the three agree exactly.
//!
//! World frame: X right, Y away from the viewer, Z up, metres. The camera turns world
//! points into the OpenCV camera frame that the rest of the project uses.

use crate::math::{Mat3, Vec3};
use crate::scene::Intrinsics;

/// A procedural surface texture.
#[derive(Clone, Copy, Debug)]
pub enum Texture {
    Plain,
    /// Checkerboard of `size` metres with a second colour.
    Checker {
        size: f32,
        other: [u8; 3],
    },
    /// Stripes along world X (wood grain) of `size` metres.
    Stripes {
        size: f32,
        other: [u8; 3],
    },
}

/// A primitive's shape.
#[derive(Clone, Copy, Debug)]
pub enum Shape {
    /// Infinite plane through `point` with unit `normal`.
    Plane {
        point: Vec3,
        normal: Vec3,
    },
    /// Box `center`, half extents in its local frame, `world_from_local` rotation.
    Cuboid {
        center: Vec3,
        half: Vec3,
        world_from_local: Mat3,
    },
    /// Vertical solid cylinder standing on `base` (centre of its bottom disc).
    Cylinder {
        base: Vec3,
        radius: f32,
        height: f32,
    },
    Sphere {
        center: Vec3,
        radius: f32,
    },
}

impl Shape {
    /// How deep `p` lies inside the solid, metres (0 outside): the distance to its
    /// nearest face, so at most half a thin solid's thickness. A plane's solid is the
    /// half-space behind it (under a floor, behind a wall).
    pub fn depth_inside(&self, p: &Vec3) -> f32 {
        match *self {
            Shape::Plane { point, normal } => (point - p).dot(&normal).max(0.0),
            Shape::Cuboid {
                center,
                half,
                world_from_local,
            } => {
                let l = world_from_local.transpose() * (p - center);
                (0..3)
                    .map(|k| half[k] - l[k].abs())
                    .fold(f32::INFINITY, f32::min)
                    .max(0.0)
            }
            Shape::Cylinder {
                base,
                radius,
                height,
            } => {
                let r = radius - (p - base).xy().norm();
                let z = (p.z - base.z).min(base.z + height - p.z);
                r.min(z).max(0.0)
            }
            Shape::Sphere { center, radius } => (radius - (p - center).norm()).max(0.0),
        }
    }

    /// Points on the surface about `step` metres apart (none for an unbounded plane).
    pub fn surface_samples(&self, step: f32) -> Vec<Vec3> {
        let n = |len: f32| ((len / step).ceil() as usize).max(1);
        let ramp = |k: usize, n: usize| -1.0 + 2.0 * k as f32 / n as f32;
        let mut out = Vec::new();
        match *self {
            Shape::Plane { .. } => {}
            Shape::Cuboid {
                center,
                half,
                world_from_local,
            } => {
                for axis in 0..3 {
                    let (a, b) = ((axis + 1) % 3, (axis + 2) % 3);
                    let (na, nb) = (n(2.0 * half[a]), n(2.0 * half[b]));
                    for side in [-1.0, 1.0] {
                        for i in 0..=na {
                            for j in 0..=nb {
                                let mut l = Vec3::zeros();
                                l[axis] = side * half[axis];
                                l[a] = ramp(i, na) * half[a];
                                l[b] = ramp(j, nb) * half[b];
                                out.push(center + world_from_local * l);
                            }
                        }
                    }
                }
            }
            Shape::Cylinder {
                base,
                radius,
                height,
            } => {
                let around = n(std::f32::consts::TAU * radius).max(8);
                let rings = n(height);
                let discs = n(radius);
                for k in 0..around {
                    let a = std::f32::consts::TAU * k as f32 / around as f32;
                    let (c, s) = (a.cos(), a.sin());
                    for i in 0..=rings {
                        let z = height * i as f32 / rings as f32;
                        out.push(base + Vec3::new(radius * c, radius * s, z));
                    }
                    for i in 0..discs {
                        let r = radius * i as f32 / discs as f32;
                        out.push(base + Vec3::new(r * c, r * s, 0.0));
                        out.push(base + Vec3::new(r * c, r * s, height));
                    }
                }
            }
            Shape::Sphere { center, radius } => {
                // A Fibonacci sphere.
                let count = n(4.0 * std::f32::consts::PI * radius * radius / step).max(32);
                let golden = std::f32::consts::PI * (3.0 - 5f32.sqrt());
                for k in 0..count {
                    let z = 1.0 - 2.0 * (k as f32 + 0.5) / count as f32;
                    let r = (1.0 - z * z).sqrt();
                    let a = golden * k as f32;
                    out.push(center + radius * Vec3::new(r * a.cos(), r * a.sin(), z));
                }
            }
        }
        out
    }
}

/// One primitive: shape, label id and appearance.
#[derive(Clone, Copy, Debug)]
pub struct Primitive {
    pub shape: Shape,
    pub label: u16,
    pub color: [u8; 3],
    pub texture: Texture,
}

/// A pinhole camera placed in the world.
#[derive(Clone, Copy, Debug)]
pub struct Camera {
    pub eye: Vec3,
    /// Rows are the camera axes (x right, y down, z forward) in world coordinates.
    pub camera_from_world: Mat3,
    pub intrinsics: Intrinsics,
}

impl Camera {
    /// A camera at `eye` looking at `target`, horizontal field of view `fov_x_deg`.
    pub fn look_at(eye: Vec3, target: Vec3, fov_x_deg: f32, width: u32, height: u32) -> Self {
        let forward = (target - eye).normalize();
        let right = forward.cross(&Vec3::z()).normalize();
        let down = forward.cross(&right);
        let camera_from_world =
            Mat3::from_rows(&[right.transpose(), down.transpose(), forward.transpose()]);
        let fx = width as f32 / (2.0 * (fov_x_deg.to_radians() * 0.5).tan());
        let intrinsics = Intrinsics {
            fx,
            fy: fx,
            cx: width as f32 * 0.5,
            cy: height as f32 * 0.5,
            width,
            height,
        };
        Self {
            eye,
            camera_from_world,
            intrinsics,
        }
    }

    /// World point → camera frame.
    pub fn to_camera(&self, p: &Vec3) -> Vec3 {
        self.camera_from_world * (p - self.eye)
    }

    /// World direction → camera frame.
    pub fn dir_to_camera(&self, d: &Vec3) -> Vec3 {
        self.camera_from_world * d
    }
}

struct Hit {
    t: f32,
    normal: Vec3,
    index: usize,
}

fn intersect(shape: &Shape, o: &Vec3, d: &Vec3) -> Option<(f32, Vec3)> {
    const EPS: f32 = 1e-5;
    match *shape {
        Shape::Plane { point, normal } => {
            let denom = normal.dot(d);
            if denom.abs() < 1e-9 {
                return None;
            }
            let t = (point - o).dot(&normal) / denom;
            (t > EPS).then(|| (t, if denom < 0.0 { normal } else { -normal }))
        }
        Shape::Cuboid {
            center,
            half,
            world_from_local,
        } => {
            let lo = world_from_local.transpose() * (o - center);
            let ld = world_from_local.transpose() * d;
            let (mut t0, mut t1) = (f32::NEG_INFINITY, f32::INFINITY);
            let mut axis0 = 0;
            let mut sign0 = 1.0;
            for k in 0..3 {
                if ld[k].abs() < 1e-12 {
                    if lo[k].abs() > half[k] {
                        return None;
                    }
                    continue;
                }
                let a = (-half[k] - lo[k]) / ld[k];
                let b = (half[k] - lo[k]) / ld[k];
                let (near, far, s) = if a < b { (a, b, -1.0) } else { (b, a, 1.0) };
                if near > t0 {
                    t0 = near;
                    axis0 = k;
                    sign0 = s;
                }
                t1 = t1.min(far);
            }
            if t0 > t1 || t0 <= EPS {
                return None;
            }
            let mut n = Vec3::zeros();
            n[axis0] = sign0;
            Some((t0, world_from_local * n))
        }
        Shape::Cylinder {
            base,
            radius,
            height,
        } => {
            let mut best: Option<(f32, Vec3)> = None;
            let (ox, oy, dx, dy) = (o.x - base.x, o.y - base.y, d.x, d.y);
            let a = dx * dx + dy * dy;
            if a > 1e-12 {
                let b = 2.0 * (ox * dx + oy * dy);
                let c = ox * ox + oy * oy - radius * radius;
                let disc = b * b - 4.0 * a * c;
                if disc >= 0.0 {
                    let t = (-b - disc.sqrt()) / (2.0 * a);
                    let z = o.z + t * d.z;
                    if t > EPS && z >= base.z && z <= base.z + height {
                        best = Some((t, Vec3::new(ox + t * dx, oy + t * dy, 0.0) / radius));
                    }
                }
            }
            if d.z.abs() > 1e-12 {
                for (zc, n) in [(base.z + height, Vec3::z()), (base.z, -Vec3::z())] {
                    let t = (zc - o.z) / d.z;
                    let (x, y) = (ox + t * dx, oy + t * dy);
                    if t > EPS && x * x + y * y <= radius * radius && best.is_none_or(|b| t < b.0) {
                        best = Some((t, n));
                    }
                }
            }
            best
        }
        Shape::Sphere { center, radius } => {
            let oc = o - center;
            let b = oc.dot(d);
            let c = oc.norm_squared() - radius * radius;
            let disc = b * b - c;
            if disc < 0.0 {
                return None;
            }
            let t = -b - disc.sqrt();
            (t > EPS).then(|| (t, (oc + d * t) / radius))
        }
    }
}

fn cast(prims: &[Primitive], o: &Vec3, d: &Vec3) -> Option<Hit> {
    let mut best: Option<Hit> = None;
    for (index, p) in prims.iter().enumerate() {
        if let Some((t, normal)) = intersect(&p.shape, o, d)
            && best.as_ref().is_none_or(|b| t < b.t)
        {
            best = Some(Hit { t, normal, index });
        }
    }
    best
}

fn albedo(p: &Primitive, at: &Vec3) -> [f32; 3] {
    let mix = |a: [u8; 3], b: [u8; 3], on: bool| if on { b } else { a };
    let c = match p.texture {
        Texture::Plain => p.color,
        Texture::Checker { size, other } => {
            let k = (at.x / size).floor() as i64
                + (at.y / size).floor() as i64
                + (at.z / size).floor() as i64;
            mix(p.color, other, k.rem_euclid(2) == 1)
        }
        Texture::Stripes { size, other } => {
            let s = ((at.y / size) + 0.3 * (at.x * 7.0).sin()).floor() as i64;
            mix(p.color, other, s.rem_euclid(2) == 1)
        }
    };
    [
        c[0] as f32 / 255.0,
        c[1] as f32 / 255.0,
        c[2] as f32 / 255.0,
    ]
}

/// What one render produces: colours, camera-frame points (+inf where nothing was hit)
/// and label ids, all row-major.
#[derive(Clone)]
pub struct Rendered {
    pub image: image::RgbImage,
    pub points: Vec<[f32; 3]>,
    pub labels: Vec<u16>,
}

/// Renders `prims` from `camera`.
pub fn render(prims: &[Primitive], camera: &Camera) -> Rendered {
    let k = camera.intrinsics;
    let (w, h) = (k.width, k.height);
    let light = Vec3::new(-0.35, -0.45, 1.0).normalize();
    let world_from_camera = camera.camera_from_world.transpose();
    let mut image = image::RgbImage::new(w, h);
    let mut points = Vec::with_capacity((w * h) as usize);
    let mut labels = Vec::with_capacity((w * h) as usize);
    for y in 0..h {
        for x in 0..w {
            let ray_cam = k.ray(x as f32 + 0.5, y as f32 + 0.5);
            let d = (world_from_camera * ray_cam).normalize();
            match cast(prims, &camera.eye, &d) {
                Some(hit) => {
                    let at = camera.eye + d * hit.t;
                    let prim = &prims[hit.index];
                    let a = albedo(prim, &at);
                    let lambert = hit.normal.dot(&light).max(0.0);
                    let shadowed =
                        lambert > 0.0 && cast(prims, &(at + hit.normal * 1e-3), &light).is_some();
                    let shade = 0.38 + 0.62 * lambert * if shadowed { 0.35 } else { 1.0 };
                    let px = a.map(|c| {
                        ((c * shade).powf(1.0 / 1.1) * 255.0)
                            .round()
                            .clamp(0.0, 255.0) as u8
                    });
                    image.put_pixel(x, y, image::Rgb(px));
                    let pc = camera.to_camera(&at);
                    points.push([pc.x, pc.y, pc.z]);
                    labels.push(prim.label);
                }
                None => {
                    image.put_pixel(x, y, image::Rgb([12, 12, 16]));
                    points.push([f32::INFINITY; 3]);
                    labels.push(0);
                }
            }
        }
    }
    Rendered {
        image,
        points,
        labels,
    }
}

/// A rotation about world X by `angle` radians.
pub fn rot_x(angle: f32) -> Mat3 {
    *nalgebra::Rotation3::from_axis_angle(&Vec3::x_axis(), angle).matrix()
}

/// A rotation about world Z by `angle` radians.
pub fn rot_z(angle: f32) -> Mat3 {
    *nalgebra::Rotation3::from_axis_angle(&Vec3::z_axis(), angle).matrix()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sphere_points_lie_on_the_sphere() {
        let prims = [Primitive {
            shape: Shape::Sphere {
                center: Vec3::new(0.0, 1.0, 0.0),
                radius: 0.3,
            },
            label: 1,
            color: [200, 0, 0],
            texture: Texture::Plain,
        }];
        let cam = Camera::look_at(Vec3::zeros(), Vec3::new(0.0, 1.0, 0.0), 60.0, 32, 24);
        let r = render(&prims, &cam);
        let hits: Vec<_> = r.points.iter().filter(|p| p[2].is_finite()).collect();
        assert!(!hits.is_empty());
        for p in hits {
            // Camera frame: the sphere centre is 1 m straight ahead.
            let d = (Vec3::new(p[0], p[1], p[2]) - Vec3::new(0.0, 0.0, 1.0)).norm();
            assert!((d - 0.3).abs() < 1e-4);
        }
        assert_eq!(r.labels[(12 * 32 + 16) as usize], 1);
        assert_eq!(r.labels[0], 0);
    }
}
