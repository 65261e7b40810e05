//! `optiworld synth`: a deterministic synthetic scene generator. It ray-casts primitive
//! scenes ([`raycast`]) and writes each as a scene folder in MoGe's layout plus labels,
//! manifest and annotation. [`catalog`] holds the bundled scenes and the seeded
//! benchmark generator.

pub mod calibration;
pub mod catalog;
pub mod hard;
pub mod raycast;
pub mod realism;
pub mod robustness;

use std::path::Path;

use crate::math::Vec3;
use crate::scene::manifest::{LabelSource, MANIFEST_FORMAT, MANIFEST_VERSION, Manifest};
use crate::scene::{Annotation, Goal, Label, SceneError, masks, moge};
use raycast::{Camera, Primitive};

/// A synthetic scene: primitives, labels, camera and the task.
#[derive(Clone, Debug)]
pub struct SynthScene {
    pub name: String,
    pub primitives: Vec<Primitive>,
    pub labels: Vec<Label>,
    pub camera: Camera,
    /// Label id of the object to move.
    pub object: u16,
    /// Goal surface point in the world frame.
    pub goal_world: Vec3,
    pub instruction: String,
    /// Whether `scene.json` states `up` (MoGe's own output does not: `up` is then found
    /// from the geometry).
    pub up_known: bool,
}

/// Renders `scene` and writes it to `dir` (created if needed).
pub fn write_scene(scene: &SynthScene, dir: &Path) -> Result<(), SceneError> {
    write_scene_with(scene, dir, None)
}

/// Renders `scene`, applies `realism`'s defects (if any) to the point map and labels,
/// and writes it to `dir`. With defects, the clean scene is written to `dir/clean/` as
/// well: the ground truth that robustness is judged against.
pub fn write_scene_with(
    scene: &SynthScene,
    dir: &Path,
    realism: Option<&realism::Realism>,
) -> Result<(), SceneError> {
    let mut r = raycast::render(&scene.primitives, &scene.camera);
    if let Some(realism) = realism {
        write_rendered(scene, &r, &dir.join(CLEAN_DIR))?;
        realism.apply_to(&mut r, scene);
    }
    write_rendered(scene, &r, dir)
}

/// The sub-folder of a realistic scene that holds its clean version.
pub const CLEAN_DIR: &str = "clean";

/// Writes an already rendered scene to `dir`.
pub fn write_rendered(
    scene: &SynthScene,
    r: &raycast::Rendered,
    dir: &Path,
) -> Result<(), SceneError> {
    let k = scene.camera.intrinsics;
    moge::write_moge_folder(dir, &r.image, &r.points, &k)?;
    masks::write_palettised_png(
        &dir.join("labels.png"),
        k.width as usize,
        k.height as usize,
        &r.labels,
    )?;
    let up = scene.camera.dir_to_camera(&Vec3::z());
    let manifest = Manifest {
        format: MANIFEST_FORMAT.into(),
        version: MANIFEST_VERSION,
        name: Some(scene.name.clone()),
        image: "image.jpg".into(),
        points: Some("points.exr".into()),
        rgbd: None,
        mask: Some("mask.png".into()),
        fov: Some("fov.json".into()),
        intrinsics: Some(k),
        labels: LabelSource {
            map: Some("labels.png".into()),
            masks: Vec::new(),
            npy: None,
            entries: scene.labels.clone(),
        },
        up: scene.up_known.then_some([up.x, up.y, up.z]),
        annotation: "annotation.json".into(),
        point_cloud: None,
    };
    manifest.save(&dir.join("scene.json"))?;
    let goal = scene.camera.to_camera(&scene.goal_world);
    let pixel = k
        .project(&goal)
        .map(|(u, v)| [u.floor().max(0.0) as u32, v.floor().max(0.0) as u32]);
    let annotation = Annotation {
        object: Some(scene.object),
        goals: vec![Goal {
            pixel,
            point: Some([goal.x, goal.y, goal.z]),
        }],
        instruction: scene.instruction.clone(),
        ..Default::default()
    };
    annotation.save(&dir.join("annotation.json"))
}
