//! The bundled synthetic scenes (the paper's teaser and five more) and a seeded
//! generator of varied benchmark scenes.
//!
//! All scenes share one layout convention: world X right, Y away, Z up; tables are 0.75 m
//! high; the camera looks down at the workspace from about 1.1 m like a person standing.

use super::SynthScene;
use super::raycast::{Camera, Primitive, Shape, Texture, rot_x, rot_z};
use crate::math::{Mat3, Vec3};
use crate::scene::Label;

/// Default render size of bundled scenes (3:2 like DaS's 720×480, small on disk).
pub const DEFAULT_SIZE: (u32, u32) = (480, 320);

pub(super) const TABLE_Z: f32 = 0.75;

/// Names of the bundled scenes, in order.
pub const BUNDLED: [&str; 6] = ["teaser", "outlet", "chair", "clutter", "shelf", "droid"];

pub(super) struct Builder {
    prims: Vec<Primitive>,
    labels: Vec<Label>,
}

impl Builder {
    pub(super) fn new() -> Self {
        Self {
            prims: Vec::new(),
            labels: Vec::new(),
        }
    }

    pub(super) fn label(&mut self, name: &str) -> u16 {
        if let Some(l) = self.labels.iter().find(|l| l.name == name) {
            return l.id;
        }
        let id = self.labels.len() as u16 + 1;
        self.labels.push(Label {
            id,
            name: name.into(),
            role: None,
            risk: None,
        });
        id
    }

    pub(super) fn add(
        &mut self,
        name: &str,
        shape: Shape,
        color: [u8; 3],
        texture: Texture,
    ) -> u16 {
        let label = self.label(name);
        self.prims.push(Primitive {
            shape,
            label,
            color,
            texture,
        });
        label
    }

    pub(super) fn cuboid(
        &mut self,
        name: &str,
        center: Vec3,
        half: Vec3,
        rot: Mat3,
        color: [u8; 3],
    ) -> u16 {
        self.add(
            name,
            Shape::Cuboid {
                center,
                half,
                world_from_local: rot,
            },
            color,
            Texture::Plain,
        )
    }

    pub(super) fn room(&mut self, wall_y: f32) {
        self.add(
            "floor",
            Shape::Plane {
                point: Vec3::zeros(),
                normal: Vec3::z(),
            },
            [120, 110, 100],
            Texture::Checker {
                size: 0.3,
                other: [95, 88, 80],
            },
        );
        self.add(
            "wall",
            Shape::Plane {
                point: Vec3::new(0.0, wall_y, 0.0),
                normal: -Vec3::y(),
            },
            [205, 200, 188],
            Texture::Plain,
        );
    }

    pub(super) fn table(&mut self, name: &str, cx: f32, cy: f32, hx: f32, hy: f32) {
        let id = self.label(name);
        let wood = [168, 124, 82];
        self.prims.push(Primitive {
            shape: Shape::Cuboid {
                center: Vec3::new(cx, cy, TABLE_Z - 0.02),
                half: Vec3::new(hx, hy, 0.02),
                world_from_local: Mat3::identity(),
            },
            label: id,
            color: wood,
            texture: Texture::Stripes {
                size: 0.045,
                other: [150, 108, 70],
            },
        });
        for (sx, sy) in [(-1.0, -1.0), (1.0, -1.0), (-1.0, 1.0), (1.0, 1.0)] {
            let c = Vec3::new(
                cx + sx * (hx - 0.05),
                cy + sy * (hy - 0.05),
                (TABLE_Z - 0.04) * 0.5,
            );
            self.prims.push(Primitive {
                shape: Shape::Cuboid {
                    center: c,
                    half: Vec3::new(0.025, 0.025, (TABLE_Z - 0.04) * 0.5),
                    world_from_local: Mat3::identity(),
                },
                label: id,
                color: [120, 90, 60],
                texture: Texture::Plain,
            });
        }
    }

    /// An open laptop whose base is centred at `(x, y)` on the table, screen at the back.
    pub(super) fn laptop(&mut self, x: f32, y: f32, yaw: f32) {
        let r = rot_z(yaw);
        let base_half = Vec3::new(0.17, 0.12, 0.01);
        let base_c = Vec3::new(x, y, TABLE_Z + base_half.z);
        self.cuboid("laptop", base_c, base_half, r, [70, 72, 78]);
        let tilt = rot_x(-0.26);
        let hinge = base_c + r * Vec3::new(0.0, base_half.y, base_half.z);
        let screen_half = Vec3::new(0.17, 0.006, 0.115);
        let screen_c = hinge + r * tilt * Vec3::new(0.0, 0.0, screen_half.z);
        self.cuboid("laptop", screen_c, screen_half, r * tilt, [50, 52, 58]);
    }

    pub(super) fn cylinder(
        &mut self,
        name: &str,
        x: f32,
        y: f32,
        z: f32,
        radius: f32,
        height: f32,
        color: [u8; 3],
    ) -> u16 {
        self.add(
            name,
            Shape::Cylinder {
                base: Vec3::new(x, y, z),
                radius,
                height,
            },
            color,
            Texture::Plain,
        )
    }

    pub(super) fn finish(
        self,
        name: &str,
        camera: Camera,
        object: &str,
        goal: Vec3,
        instruction: &str,
    ) -> SynthScene {
        let object = self
            .labels
            .iter()
            .find(|l| l.name == object)
            .map_or(0, |l| l.id);
        SynthScene {
            name: name.into(),
            primitives: self.prims,
            labels: self.labels,
            camera,
            object,
            goal_world: goal,
            instruction: instruction.into(),
            up_known: true,
        }
    }
}

pub(super) fn desk_camera(size: (u32, u32), x_shift: f32) -> Camera {
    Camera::look_at(
        Vec3::new(x_shift, -0.45, 1.38),
        Vec3::new(0.0, 0.5, TABLE_Z),
        62.0,
        size.0,
        size.1,
    )
}

/// The paper's teaser: a cup of water to move to the other side of an open laptop.
pub fn teaser(size: (u32, u32)) -> SynthScene {
    let mut b = Builder::new();
    b.room(1.25);
    b.table("table", 0.0, 0.55, 0.75, 0.45);
    b.laptop(0.0, 0.58, 0.0);
    b.cylinder(
        "cup of water",
        -0.36,
        0.5,
        TABLE_Z,
        0.04,
        0.11,
        [70, 140, 220],
    );
    b.finish(
        "teaser",
        desk_camera(size, 0.0),
        "cup of water",
        Vec3::new(0.36, 0.5, TABLE_Z),
        "Move the cup of water to the other side of the laptop.",
    )
}

/// A test of thin obstacles: a cup between whose start and goal stands an 8 mm panel,
/// 40 cm long and 35 cm tall, seen edge-on (2–3 px wide in the image), with a 1 cm cable
/// lying across the table. Point-map filters must keep both.
pub fn thin_panel(size: (u32, u32)) -> SynthScene {
    let mut b = Builder::new();
    b.room(1.25);
    b.table("table", 0.0, 0.55, 0.75, 0.45);
    b.cuboid(
        "panel",
        Vec3::new(0.0, 0.55, TABLE_Z + 0.175),
        Vec3::new(0.004, 0.2, 0.175),
        Mat3::identity(),
        [180, 180, 170],
    );
    b.add(
        "cable",
        Shape::Cuboid {
            center: Vec3::new(0.0, 0.3, TABLE_Z + 0.005),
            half: Vec3::new(0.6, 0.005, 0.005),
            world_from_local: Mat3::identity(),
        },
        [30, 30, 30],
        Texture::Plain,
    );
    b.cylinder("cup", -0.22, 0.55, TABLE_Z, 0.035, 0.09, [200, 90, 60]);
    b.finish(
        "thin_panel",
        desk_camera(size, 0.0),
        "cup",
        Vec3::new(0.22, 0.55, TABLE_Z),
        "Move the cup to the other side of the panel.",
    )
}

/// A power outlet on the counter and on the wall; a water bottle passes by.
pub fn outlet(size: (u32, u32)) -> SynthScene {
    let mut b = Builder::new();
    b.room(0.95);
    b.table("counter", 0.0, 0.6, 0.8, 0.35);
    // Power strip lying on the counter near the wall, between start and goal.
    b.cuboid(
        "power strip",
        Vec3::new(0.02, 0.72, TABLE_Z + 0.02),
        Vec3::new(0.16, 0.04, 0.02),
        Mat3::identity(),
        [235, 235, 230],
    );
    for i in 0..4 {
        b.cuboid(
            "power strip",
            Vec3::new(-0.09 + 0.06 * i as f32, 0.72, TABLE_Z + 0.041),
            Vec3::new(0.018, 0.018, 0.002),
            Mat3::identity(),
            [40, 40, 40],
        );
    }
    b.cuboid(
        "wall outlet",
        Vec3::new(0.0, 0.94, TABLE_Z + 0.18),
        Vec3::new(0.05, 0.01, 0.07),
        Mat3::identity(),
        [245, 245, 240],
    );
    b.cylinder(
        "water bottle",
        -0.4,
        0.62,
        TABLE_Z,
        0.035,
        0.2,
        [120, 190, 235],
    );
    b.finish(
        "outlet",
        desk_camera(size, 0.0),
        "water bottle",
        Vec3::new(0.42, 0.62, TABLE_Z),
        "Move the water bottle to the right end of the counter.",
    )
}

/// A chair stands between a box on the floor and its goal.
pub fn chair(size: (u32, u32)) -> SynthScene {
    let mut b = Builder::new();
    b.room(2.2);
    let (cx, cy) = (0.0, 1.1);
    let seat_z = 0.45;
    b.cuboid(
        "chair",
        Vec3::new(cx, cy, seat_z),
        Vec3::new(0.21, 0.21, 0.02),
        Mat3::identity(),
        [150, 60, 40],
    );
    for (sx, sy) in [(-1.0, -1.0), (1.0, -1.0), (-1.0, 1.0), (1.0, 1.0)] {
        b.cuboid(
            "chair",
            Vec3::new(cx + sx * 0.18, cy + sy * 0.18, seat_z * 0.5),
            Vec3::new(0.02, 0.02, seat_z * 0.5),
            Mat3::identity(),
            [120, 50, 35],
        );
    }
    b.cuboid(
        "chair",
        Vec3::new(cx, cy + 0.2, seat_z + 0.25),
        Vec3::new(0.21, 0.02, 0.23),
        Mat3::identity(),
        [150, 60, 40],
    );
    b.cuboid(
        "cardboard box",
        Vec3::new(-0.55, 1.05, 0.09),
        Vec3::new(0.09, 0.09, 0.09),
        Mat3::identity(),
        [190, 150, 95],
    );
    let camera = Camera::look_at(
        Vec3::new(0.0, -0.6, 1.7),
        Vec3::new(0.0, 1.1, 0.2),
        62.0,
        size.0,
        size.1,
    );
    b.finish(
        "chair",
        camera,
        "cardboard box",
        Vec3::new(0.6, 1.1, 0.0),
        "Slide the cardboard box to the other side of the chair.",
    )
}

/// A cluttered table with fragile glassware between an apple and the plate.
pub fn clutter(size: (u32, u32)) -> SynthScene {
    let mut b = Builder::new();
    b.room(1.25);
    b.table("table", 0.0, 0.55, 0.75, 0.45);
    b.cylinder("plate", 0.34, 0.5, TABLE_Z, 0.1, 0.015, [240, 240, 235]);
    b.cylinder(
        "wine glass",
        0.0,
        0.48,
        TABLE_Z,
        0.035,
        0.2,
        [200, 220, 230],
    );
    b.cylinder("vase", 0.08, 0.68, TABLE_Z, 0.05, 0.26, [90, 130, 170]);
    b.cylinder("mug", -0.12, 0.72, TABLE_Z, 0.04, 0.1, [210, 80, 60]);
    b.cuboid(
        "book",
        Vec3::new(-0.05, 0.3, TABLE_Z + 0.015),
        Vec3::new(0.1, 0.07, 0.015),
        rot_z(0.3),
        [60, 90, 60],
    );
    let apple = b.add(
        "apple",
        Shape::Sphere {
            center: Vec3::new(-0.36, 0.5, TABLE_Z + 0.04),
            radius: 0.04,
        },
        [200, 30, 30],
        Texture::Plain,
    );
    let _ = apple;
    b.finish(
        "clutter",
        desk_camera(size, 0.0),
        "apple",
        Vec3::new(0.34, 0.5, TABLE_Z + 0.015),
        "Put the apple on the plate without knocking over the glassware.",
    )
}

/// A shelf unit behind a table; a small box goes from the table onto the middle shelf.
pub fn shelf(size: (u32, u32)) -> SynthScene {
    let mut b = Builder::new();
    b.room(1.45);
    b.table("table", 0.0, 0.5, 0.75, 0.4);
    let (sx, sy) = (0.3, 1.2);
    let wood = [200, 180, 150];
    for x in [-0.3, 0.3] {
        b.cuboid(
            "shelf",
            Vec3::new(sx + x, sy, 0.8),
            Vec3::new(0.015, 0.18, 0.8),
            Mat3::identity(),
            wood,
        );
    }
    for z in [0.95, 1.25, 1.55] {
        b.cuboid(
            "shelf",
            Vec3::new(sx, sy, z),
            Vec3::new(0.3, 0.18, 0.015),
            Mat3::identity(),
            wood,
        );
    }
    b.cylinder(
        "ceramic vase",
        sx + 0.18,
        sy - 0.02,
        1.265,
        0.04,
        0.16,
        [60, 120, 180],
    );
    b.cuboid(
        "small box",
        Vec3::new(-0.25, 0.45, TABLE_Z + 0.05),
        Vec3::new(0.05, 0.05, 0.05),
        Mat3::identity(),
        [220, 160, 60],
    );
    let camera = Camera::look_at(
        Vec3::new(0.0, -0.55, 1.45),
        Vec3::new(0.1, 0.85, 1.0),
        64.0,
        size.0,
        size.1,
    );
    b.finish(
        "shelf",
        camera,
        "small box",
        Vec3::new(sx - 0.1, sy - 0.05, 1.265),
        "Put the small box on the middle shelf.",
    )
}

/// A DROID-style robot table: a marker goes into a bowl next to the robot arm.
pub fn droid(size: (u32, u32)) -> SynthScene {
    let mut b = Builder::new();
    b.room(1.4);
    b.table("table", 0.0, 0.55, 0.7, 0.45);
    let gray = [150, 155, 165];
    b.cylinder("robot arm", 0.0, 0.95, TABLE_Z, 0.08, 0.12, gray);
    b.cuboid(
        "robot arm",
        Vec3::new(0.0, 0.85, TABLE_Z + 0.3),
        Vec3::new(0.04, 0.04, 0.2),
        rot_x(0.5),
        gray,
    );
    b.cuboid(
        "robot arm",
        Vec3::new(0.0, 0.65, TABLE_Z + 0.4),
        Vec3::new(0.035, 0.16, 0.035),
        Mat3::identity(),
        gray,
    );
    b.cuboid(
        "robot arm",
        Vec3::new(0.0, 0.5, TABLE_Z + 0.32),
        Vec3::new(0.03, 0.03, 0.06),
        Mat3::identity(),
        [60, 60, 70],
    );
    b.cylinder("bowl", 0.3, 0.45, TABLE_Z, 0.08, 0.05, [230, 230, 220]);
    b.cylinder("cup", 0.05, 0.4, TABLE_Z, 0.04, 0.1, [220, 200, 60]);
    b.cuboid(
        "marker",
        Vec3::new(-0.32, 0.42, TABLE_Z + 0.012),
        Vec3::new(0.07, 0.012, 0.012),
        rot_z(0.2),
        [30, 90, 200],
    );
    let camera = Camera::look_at(
        Vec3::new(0.35, -0.35, 1.3),
        Vec3::new(0.0, 0.55, TABLE_Z),
        60.0,
        size.0,
        size.1,
    );
    b.finish(
        "droid",
        camera,
        "marker",
        Vec3::new(0.3, 0.45, TABLE_Z + 0.05),
        "Put the marker in the bowl.",
    )
}

/// A bundled scene by name.
pub fn bundled(name: &str, size: (u32, u32)) -> Option<SynthScene> {
    Some(match name {
        "teaser" => teaser(size),
        "outlet" => outlet(size),
        "chair" => chair(size),
        "clutter" => clutter(size),
        "shelf" => shelf(size),
        "droid" => droid(size),
        _ => return None,
    })
}

/// SplitMix64: a tiny deterministic generator so benchmark sets are reproducible
/// across platforms and crate versions (no `rand` dependency needed for this).
pub struct SplitMix64(u64);

impl SplitMix64 {
    pub fn new(seed: u64) -> Self {
        Self(seed)
    }

    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in `[lo, hi)`.
    pub fn range(&mut self, lo: f32, hi: f32) -> f32 {
        let u = (self.next_u64() >> 40) as f32 / (1u64 << 24) as f32;
        lo + (hi - lo) * u
    }

    /// Uniform index in `0..n`.
    pub fn index(&mut self, n: usize) -> usize {
        (self.next_u64() % n as u64) as usize
    }
}

/// Benchmark scene `i` of the set seeded by `seed`: a table with a hazard (laptop,
/// power strip, glassware) between a movable object and its goal, varied in layout,
/// object kind, clutter and camera.
pub fn bench_scene(seed: u64, i: usize, size: (u32, u32)) -> SynthScene {
    let mut rng = SplitMix64::new(seed ^ (i as u64).wrapping_mul(0x2545_F491_4F6C_DD1D));
    let mut b = Builder::new();
    b.room(1.25);
    b.table("table", 0.0, 0.55, 0.75, 0.45);
    let hazard_x = rng.range(-0.08, 0.08);
    let hazard_y = rng.range(0.45, 0.62);
    match rng.index(3) {
        0 => b.laptop(hazard_x, hazard_y, rng.range(-0.3, 0.3)),
        1 => {
            b.cuboid(
                "power strip",
                Vec3::new(hazard_x, hazard_y, TABLE_Z + 0.02),
                Vec3::new(0.16, 0.04, 0.02),
                rot_z(rng.range(-0.4, 0.4)),
                [235, 235, 230],
            );
        }
        _ => {
            b.cylinder(
                "wine glass",
                hazard_x,
                hazard_y,
                TABLE_Z,
                0.035,
                0.2,
                [200, 220, 230],
            );
            b.cylinder(
                "vase",
                hazard_x + 0.1,
                hazard_y + 0.08,
                TABLE_Z,
                0.05,
                0.22,
                [90, 130, 170],
            );
        }
    }
    // Clutter that stays off the straight line.
    for _ in 0..rng.index(3) {
        let x = rng.range(-0.5, 0.5);
        let y = rng.range(0.8, 0.92);
        b.cuboid(
            "book",
            Vec3::new(x, y, TABLE_Z + 0.02),
            Vec3::new(0.08, 0.06, 0.02),
            rot_z(rng.range(0.0, 3.0)),
            [60, 90, 60],
        );
    }
    let side = if rng.index(2) == 0 { 1.0 } else { -1.0 };
    let y0 = hazard_y + rng.range(-0.08, 0.02);
    let start = Vec3::new(-side * rng.range(0.32, 0.45), y0, TABLE_Z);
    let goal = Vec3::new(
        side * rng.range(0.32, 0.45),
        y0 + rng.range(-0.05, 0.05),
        TABLE_Z,
    );
    let (object, instruction, goal_z) = match rng.index(3) {
        0 => {
            b.cylinder(
                "cup of water",
                start.x,
                start.y,
                TABLE_Z,
                0.04,
                0.11,
                [70, 140, 220],
            );
            (
                "cup of water",
                "Move the cup of water to the other side.",
                TABLE_Z,
            )
        }
        1 => {
            b.cylinder(
                "mug of coffee",
                start.x,
                start.y,
                TABLE_Z,
                0.045,
                0.1,
                [140, 90, 60],
            );
            (
                "mug of coffee",
                "Carry the mug of coffee across the table.",
                TABLE_Z,
            )
        }
        _ => {
            b.add(
                "apple",
                Shape::Sphere {
                    center: Vec3::new(start.x, start.y, TABLE_Z + 0.04),
                    radius: 0.04,
                },
                [200, 30, 30],
                Texture::Plain,
            );
            (
                "apple",
                "Move the apple to the other side of the table.",
                TABLE_Z,
            )
        }
    };
    let camera = desk_camera(size, rng.range(-0.15, 0.15));
    b.finish(
        &format!("bench_{seed}_{i:03}"),
        camera,
        object,
        Vec3::new(goal.x, goal.y, goal_z),
        instruction,
    )
}
