//! Layouts that test the world model rather than the filters: furniture whose boards,
//! side panels and back are one mask, shelves with a narrow gap, thin things on a desk,
//! a rolled camera, a far table. None of them states `up` in `scene.json` (MoGe's own
//! output does not): it has to come from the geometry.
//!
//! Same conventions as [`catalog`](super::catalog): world X right, Y away, Z up.

use super::SynthScene;
use super::catalog::{Builder, TABLE_Z, desk_camera};
use super::raycast::{Camera, Shape, Texture, rot_z};
use crate::math::{Mat3, Vec3};

/// Names of the layouts, in order.
pub const LAYOUTS: [&str; 7] = [
    "knife",
    "desk",
    "vase_gap",
    "bookcase",
    "dresser",
    "rolled",
    "far_table",
];

/// A layout by name, rendered at `size` (the rolled camera is always 1280×720, the size
/// of the DROID frames it stands for).
pub fn layout(name: &str, size: (u32, u32)) -> Option<SynthScene> {
    let mut s = match name {
        "knife" => knife(size),
        "desk" => desk(size),
        "vase_gap" => vase_gap(size),
        "bookcase" => bookcase(size),
        "dresser" => dresser(size),
        "rolled" => rolled(),
        "far_table" => far_table(size),
        _ => return None,
    };
    s.up_known = false;
    Some(s)
}

/// A knife on a cutting board goes past a hand to a plate on the table.
fn knife(size: (u32, u32)) -> SynthScene {
    let mut b = Builder::new();
    b.room(1.25);
    b.table("table", 0.0, 0.55, 0.75, 0.45);
    let board_top = TABLE_Z + 0.024;
    b.add(
        "cutting board",
        Shape::Cuboid {
            center: Vec3::new(-0.08, 0.5, TABLE_Z + 0.012),
            half: Vec3::new(0.3, 0.16, 0.012),
            world_from_local: Mat3::identity(),
        },
        [196, 160, 110],
        Texture::Stripes {
            size: 0.03,
            other: [180, 146, 98],
        },
    );
    b.cuboid(
        "knife",
        Vec3::new(-0.26, 0.46, board_top + 0.006),
        Vec3::new(0.1, 0.014, 0.006),
        rot_z(0.15),
        [190, 195, 200],
    );
    let skin = [224, 172, 140];
    b.add(
        "hand",
        Shape::Sphere {
            center: Vec3::new(0.0, 0.52, board_top + 0.03),
            radius: 0.03,
        },
        skin,
        Texture::Plain,
    );
    b.cuboid(
        "hand",
        Vec3::new(0.0, 0.45, board_top + 0.015),
        Vec3::new(0.04, 0.05, 0.015),
        Mat3::identity(),
        skin,
    );
    b.cylinder("plate", 0.36, 0.5, TABLE_Z, 0.1, 0.015, [240, 240, 235]);
    b.finish(
        "knife",
        desk_camera(size, 0.0),
        "knife",
        Vec3::new(0.36, 0.5, TABLE_Z + 0.015),
        "Put the knife on the plate, past the hand.",
    )
}

/// A mug of coffee crosses a desk with a keyboard, a laptop, a phone and a 1 cm cable.
fn desk(size: (u32, u32)) -> SynthScene {
    let mut b = Builder::new();
    b.room(1.25);
    b.table("desk", 0.0, 0.55, 0.75, 0.45);
    b.cuboid(
        "keyboard",
        Vec3::new(0.0, 0.4, TABLE_Z + 0.012),
        Vec3::new(0.22, 0.07, 0.012),
        Mat3::identity(),
        [40, 40, 44],
    );
    b.laptop(0.0, 0.74, 0.0);
    b.cuboid(
        "phone",
        Vec3::new(0.3, 0.33, TABLE_Z + 0.005),
        Vec3::new(0.035, 0.07, 0.005),
        rot_z(0.3),
        [20, 20, 24],
    );
    b.cuboid(
        "cable",
        Vec3::new(0.24, 0.62, TABLE_Z + 0.005),
        Vec3::new(0.005, 0.22, 0.005),
        Mat3::identity(),
        [30, 30, 30],
    );
    b.cylinder(
        "mug of coffee",
        -0.42,
        0.45,
        TABLE_Z,
        0.045,
        0.1,
        [140, 90, 60],
    );
    b.finish(
        "desk",
        desk_camera(size, 0.0),
        "mug of coffee",
        Vec3::new(0.45, 0.5, TABLE_Z),
        "Carry the mug of coffee to the right end of the desk without passing over the keyboard.",
    )
}

/// A vase goes from the table into a gap 1.5 times its width between books on a shelf
/// board, under the board above.
fn vase_gap(size: (u32, u32)) -> SynthScene {
    let mut b = Builder::new();
    b.room(1.5);
    b.table("table", 0.0, 0.45, 0.75, 0.35);
    let wood = [200, 180, 150];
    let (sy, board) = (1.22, 0.9);
    for x in [-0.45, 0.45] {
        b.cuboid(
            "shelf",
            Vec3::new(x, sy, 0.7),
            Vec3::new(0.015, 0.16, 0.7),
            Mat3::identity(),
            wood,
        );
    }
    for z in [board, board + 0.36] {
        b.cuboid(
            "shelf",
            Vec3::new(0.0, sy, z - 0.015),
            Vec3::new(0.45, 0.16, 0.015),
            Mat3::identity(),
            wood,
        );
    }
    let radius = 0.04;
    let gap = 1.5 * 2.0 * radius;
    let colours = [[150, 40, 40], [40, 70, 140], [60, 110, 60], [170, 140, 60]];
    let mut k = 0;
    for (from, to) in [(-0.42, -gap * 0.5), (gap * 0.5, 0.42)] {
        let mut x: f32 = from;
        while x + 0.035 <= to + 1e-4 {
            b.cuboid(
                "book",
                Vec3::new(x + 0.0175, sy, board + 0.11),
                Vec3::new(0.0165, 0.11, 0.11),
                Mat3::identity(),
                colours[k % colours.len()],
            );
            x += 0.035;
            k += 1;
        }
    }
    b.cylinder("vase", -0.3, 0.42, TABLE_Z, radius, 0.16, [90, 130, 170]);
    let camera = Camera::look_at(
        Vec3::new(0.0, -0.45, 1.5),
        Vec3::new(0.0, 0.8, 0.85),
        64.0,
        size.0,
        size.1,
    );
    b.finish(
        "vase_gap",
        camera,
        "vase",
        Vec3::new(0.0, sy - 0.04, board),
        "Put the vase on the shelf in the gap between the books.",
    )
}

/// A bookcase whose boards, side panels and back are one mask, with no floor in view; a
/// small box goes from one board to the one above.
fn bookcase(size: (u32, u32)) -> SynthScene {
    let mut b = Builder::new();
    let wood = [150, 110, 75];
    let (front, depth) = (0.55, 0.3);
    let cy = front + depth * 0.5;
    for x in [-0.45, 0.45] {
        b.cuboid(
            "bookcase",
            Vec3::new(x, cy, 1.0),
            Vec3::new(0.018, depth * 0.5, 0.55),
            Mat3::identity(),
            wood,
        );
    }
    b.cuboid(
        "bookcase",
        Vec3::new(0.0, front + depth + 0.006, 1.0),
        Vec3::new(0.47, 0.006, 0.55),
        Mat3::identity(),
        [135, 100, 70],
    );
    for z in [0.65, 1.0, 1.35] {
        b.cuboid(
            "bookcase",
            Vec3::new(0.0, cy, z - 0.018),
            Vec3::new(0.432, depth * 0.5, 0.018),
            Mat3::identity(),
            wood,
        );
    }
    b.cuboid(
        "small box",
        Vec3::new(-0.2, 0.68, 1.04),
        Vec3::new(0.04, 0.04, 0.04),
        rot_z(0.2),
        [220, 160, 60],
    );
    let camera = Camera::look_at(
        Vec3::new(0.0, -0.25, 1.8),
        Vec3::new(0.0, 0.7, 1.1),
        60.0,
        size.0,
        size.1,
    );
    b.finish(
        "bookcase",
        camera,
        "small box",
        Vec3::new(0.2, 0.68, 1.35),
        "Put the small box on the shelf above, on the right.",
    )
}

/// A dresser (top, front and sides one mask), no floor in view: a jewellery box slides
/// past a lamp to the other end of the top.
fn dresser(size: (u32, u32)) -> SynthScene {
    let mut b = Builder::new();
    let wood = [120, 80, 55];
    let top = 0.85;
    b.cuboid(
        "dresser",
        Vec3::new(0.0, 0.6, top - 0.015),
        Vec3::new(0.5, 0.24, 0.015),
        Mat3::identity(),
        wood,
    );
    b.cuboid(
        "dresser",
        Vec3::new(0.0, 0.6, (top - 0.03) * 0.5),
        Vec3::new(0.48, 0.22, (top - 0.03) * 0.5),
        Mat3::identity(),
        [105, 70, 48],
    );
    b.add(
        "wall",
        Shape::Plane {
            point: Vec3::new(0.0, 0.9, 0.0),
            normal: -Vec3::y(),
        },
        [205, 200, 188],
        Texture::Plain,
    );
    b.cylinder("lamp", 0.0, 0.66, top, 0.07, 0.03, [200, 190, 160]);
    b.cylinder("lamp", 0.0, 0.66, top + 0.03, 0.012, 0.25, [180, 170, 140]);
    b.cylinder("lamp", 0.0, 0.66, top + 0.22, 0.1, 0.14, [240, 230, 200]);
    b.cuboid(
        "jewellery box",
        Vec3::new(-0.32, 0.6, top + 0.035),
        Vec3::new(0.06, 0.045, 0.035),
        Mat3::identity(),
        [90, 30, 60],
    );
    let camera = Camera::look_at(
        Vec3::new(0.0, -0.1, 1.5),
        Vec3::new(0.0, 0.62, top),
        62.0,
        size.0,
        size.1,
    );
    b.finish(
        "dresser",
        camera,
        "jewellery box",
        Vec3::new(0.32, 0.6, top),
        "Slide the jewellery box to the other end of the dresser.",
    )
}

/// The teaser seen by a 1280×720 camera rolled 30° about its axis.
fn rolled() -> SynthScene {
    let mut s = super::catalog::teaser((1280, 720));
    let roll = nalgebra::Rotation3::from_axis_angle(&Vec3::z_axis(), 30f32.to_radians());
    s.camera.camera_from_world = roll.matrix() * s.camera.camera_from_world;
    s.name = "rolled".into();
    s
}

/// The teaser's table 3 m away.
fn far_table(size: (u32, u32)) -> SynthScene {
    let mut s = super::catalog::teaser(size);
    s.camera = Camera::look_at(
        Vec3::new(0.0, -2.35, 1.7),
        Vec3::new(0.0, 0.55, TABLE_Z),
        50.0,
        size.0,
        size.1,
    );
    s.name = "far_table".into();
    s
}
