//! The scene's point map drawn as one mesh: a vertex per valid pixel, two triangles per
//! pixel quad whose corners are valid and depth-continuous (relative depth jump under 4 %),
//! unlit with per-vertex colours — a single draw however many points. Colours follow the
//! colour mode (photo, role, risk, cost) and are rewritten in place when it changes;
//! painted hazard pixels are tinted in every mode.
//!
//! The manipulated object also gets a mesh of its own (its pixels, photo colours), moved
//! rigidly along the plan to the scrubbed frame: the object as the video will show it.

use std::sync::Arc;

use bevy::asset::RenderAssetUsages;
use bevy::mesh::{Indices, PrimitiveTopology};
use bevy::prelude::*;
use bevy::render::render_resource::AsBindGroup;

use super::convert::arr_to_bevy;
use super::state::{ColorMode, Edit, PlanState, SegmentTool, Session, ViewSettings};
use crate::editing::slice::heat_color;
use crate::math::vec3;
use crate::plan::cost_field::POTENTIAL;
use crate::scene::{PointStatus, Role, Scene};
use crate::world::roles::PixelRoles;

/// The material of the point cloud and the object ghost: per-vertex colour, unlit, both
/// faces (src/app/cloud.wgsl).
#[derive(Asset, TypePath, AsBindGroup, Clone, Debug, Default)]
pub struct CloudMaterial {}

impl Material for CloudMaterial {
    fn fragment_shader() -> bevy::shader::ShaderRef {
        "embedded://optiworld/app/cloud.wgsl".into()
    }

    fn specialize(
        _pipeline: &bevy::pbr::MaterialPipeline,
        descriptor: &mut bevy::render::render_resource::RenderPipelineDescriptor,
        _layout: &bevy::mesh::MeshVertexBufferLayoutRef,
        _key: bevy::pbr::MaterialPipelineKey<Self>,
    ) -> Result<(), bevy::render::render_resource::SpecializedMeshPipelineError> {
        descriptor.primitive.cull_mode = None;
        Ok(())
    }
}

/// Registers [`CloudMaterial`] and its shader.
pub fn register_material(app: &mut App) {
    bevy::asset::embedded_asset!(app, "cloud.wgsl");
    app.add_plugins(MaterialPlugin::<CloudMaterial>::default());
}

/// Marks the point-cloud entity.
#[derive(Component)]
pub struct PointCloud {
    /// Vertex index → pixel index.
    pixels: Vec<u32>,
    mesh: Handle<Mesh>,
    scene_generation: u64,
    colored: Option<ColourInputs>,
    /// (mode, edit revision, cost-mode result, segment revision) last looked at.
    seen: Option<(ColorMode, u64, Option<u64>, u64)>,
}

/// Everything the cloud's colours depend on: the mode, what decides roles and painted
/// pixels, and (cost mode) the plan result. Weights are not in it, so dragging a slider
/// does not recolour a million points.
#[derive(Clone, PartialEq)]
struct ColourInputs {
    mode: ColorMode,
    object: Option<u16>,
    instruction: String,
    overrides: std::collections::BTreeMap<u16, crate::scene::LabelOverride>,
    strokes: Vec<crate::scene::HazardStroke>,
    cost_generation: u64,
    segment_revision: u64,
}

impl ColourInputs {
    fn of(mode: ColorMode, edit: &Edit, plan: &PlanState, segment: &SegmentTool) -> Self {
        let a = &edit.annotation;
        Self {
            mode,
            object: a.object,
            instruction: a.instruction.clone(),
            overrides: a.label_overrides.clone(),
            strokes: a.hazard_strokes.clone(),
            cost_generation: if mode.needs_plan() {
                plan.result_generation
            } else {
                0
            },
            segment_revision: segment.revision,
        }
    }

    /// Whether these are the inputs now, compared without cloning.
    fn current(
        &self,
        mode: ColorMode,
        edit: &Edit,
        plan: &PlanState,
        segment: &SegmentTool,
    ) -> bool {
        let a = &edit.annotation;
        self.mode == mode
            && self.segment_revision == segment.revision
            && self.object == a.object
            && self.instruction == a.instruction
            && self.overrides == a.label_overrides
            && self.strokes == a.hazard_strokes
            && (!mode.needs_plan() || self.cost_generation == plan.result_generation)
    }
}

fn srgb_to_linear(c: u8) -> f32 {
    /// The sRGB transfer function for every byte, computed once (a `powf` per channel
    /// was most of a million-point recolour).
    static LINEAR: std::sync::LazyLock<[f32; 256]> = std::sync::LazyLock::new(|| {
        std::array::from_fn(|c| {
            let v = c as f32 / 255.0;
            if v <= 0.04045 {
                v / 12.92
            } else {
                ((v + 0.055) / 1.055).powf(2.4)
            }
        })
    });
    LINEAR[c as usize]
}

/// Triangles a point-cloud mesh may have on a software rasteriser (Mesa's lavapipe,
/// SwiftShader), where triangle setup is single-threaded: the full 480×320 teaser mesh
/// (300 k triangles) draws in ~0.2 s a frame with [`CloudMaterial`] (it took 3.5 s with
/// StandardMaterial and 4× MSAA); a 1 M-point map is drawn at stride 3 instead of 2 M
/// triangles.
pub const SOFTWARE_TRIANGLE_BUDGET: usize = 320_000;

/// Triangles a point-cloud mesh may have on a GPU (beyond this a frame costs more than
/// the detail is worth: a 4K point map at full density is 16 M triangles).
pub const GPU_TRIANGLE_BUDGET: usize = 4_000_000;

/// Whether the adapter rasterises on the CPU (wgpu's `DeviceType::Cpu`; bevy does not
/// re-export the enum, so its name is compared).
pub fn is_software_adapter(info: Option<&bevy::render::renderer::RenderAdapterInfo>) -> bool {
    info.is_some_and(|i| format!("{:?}", i.device_type) == "Cpu")
}

/// The pixel stride of the displayed mesh: the smallest `s` whose `valid / s²` pixels
/// give at most `budget` triangles. `OPTIWORLD_CLOUD_STRIDE` forces one (1 = every pixel).
pub fn mesh_stride(valid_pixels: usize, budget: usize) -> usize {
    if let Some(s) = std::env::var("OPTIWORLD_CLOUD_STRIDE")
        .ok()
        .and_then(|v| v.trim().parse::<usize>().ok())
        .filter(|s| (1..=64).contains(s))
    {
        return s;
    }
    let mut s = 1;
    while s < 64 && 2 * valid_pixels / (s * s) > budget {
        s += 1;
    }
    s
}

/// Builds the mesh of `scene` at pixel `stride`: positions (Bevy world) and the vertex
/// → pixel map.
pub fn build_mesh(scene: &Scene, stride: usize) -> (Mesh, Vec<u32>) {
    build_mesh_of(scene, |_| true, stride)
}

/// Builds the mesh of the valid pixels of `scene` that `keep` accepts, one vertex every
/// `stride` pixels in x and y, two triangles per quad of neighbouring vertices whose
/// corners are valid and depth-continuous (relative jump under 4 % per pixel of stride).
pub fn build_mesh_of(
    scene: &Scene,
    keep: impl Fn(usize) -> bool,
    stride: usize,
) -> (Mesh, Vec<u32>) {
    let (w, h) = (scene.width, scene.height);
    let s = stride.max(1);
    let valid = |i: usize| crate::math::is_finite3(&scene.points[i]) && keep(i);
    let mut vertex_of = vec![u32::MAX; w * h];
    let mut positions = Vec::new();
    let mut pixels = Vec::new();
    for y in (0..h).step_by(s) {
        for x in (0..w).step_by(s) {
            let i = y * w + x;
            if valid(i) {
                vertex_of[i] = positions.len() as u32;
                positions.push(arr_to_bevy(scene.points[i]).to_array());
                pixels.push(i as u32);
            }
        }
    }
    let z = |i: usize| scene.points[i][2];
    let tolerance = 0.04 * s as f32;
    let continuous = |a: usize, b: usize| {
        let (za, zb) = (z(a), z(b));
        (za - zb).abs() < tolerance * za.min(zb)
    };
    let mut indices = Vec::new();
    for y in (0..h.saturating_sub(s)).step_by(s) {
        for x in (0..w.saturating_sub(s)).step_by(s) {
            let (a, b, c, d) = (
                y * w + x,
                y * w + x + s,
                (y + s) * w + x,
                (y + s) * w + x + s,
            );
            let ok = |i: usize| vertex_of[i] != u32::MAX;
            // Triangle a-c-b and b-c-d (counter-clockwise as seen from the camera in Bevy's frame).
            if ok(a) && ok(b) && ok(c) && continuous(a, b) && continuous(a, c) && continuous(b, c) {
                indices.extend_from_slice(&[vertex_of[a], vertex_of[c], vertex_of[b]]);
            }
            if ok(b) && ok(c) && ok(d) && continuous(b, d) && continuous(c, d) && continuous(b, c) {
                indices.extend_from_slice(&[vertex_of[b], vertex_of[c], vertex_of[d]]);
            }
        }
    }
    let n = positions.len();
    let mesh = Mesh::new(
        PrimitiveTopology::TriangleList,
        RenderAssetUsages::default(),
    )
    .with_inserted_attribute(Mesh::ATTRIBUTE_POSITION, positions)
    .with_inserted_attribute(Mesh::ATTRIBUTE_COLOR, vec![[1.0f32, 1.0, 1.0, 1.0]; n])
    .with_inserted_indices(Indices::U32(indices));
    (mesh, pixels)
}

/// Photo colour of pixel `p` (linear RGB).
#[inline]
fn photo_color(scene: &Scene, p: usize) -> [f32; 3] {
    let px = &scene.image.as_raw()[3 * p..3 * p + 3];
    [
        srgb_to_linear(px[0]),
        srgb_to_linear(px[1]),
        srgb_to_linear(px[2]),
    ]
}

/// Photo colours of `pixels` (linear RGBA).
fn photo_colors(scene: &Scene, pixels: &[u32]) -> Vec<[f32; 4]> {
    pixels
        .iter()
        .map(|&p| {
            let [r, g, b] = photo_color(scene, p as usize);
            [r, g, b, 1.0]
        })
        .collect()
}

/// Colours per vertex for a colour mode (linear RGBA).
pub fn vertex_colors(
    scene: &Scene,
    edit: &Edit,
    plan: &PlanState,
    mode: ColorMode,
    pixels: &[u32],
    segment: &[u32],
) -> Vec<[f32; 4]> {
    // Per drawn vertex, not per pixel: a 12-megapixel map draws a few hundred thousand.
    let pixel_roles = PixelRoles::new(scene, &edit.annotation);
    let cost = (mode == ColorMode::Cost)
        .then(|| cost_values(scene, plan, pixels))
        .flatten();
    pixels
        .iter()
        .enumerate()
        .map(|(v, &p)| {
            let p = p as usize;
            let (role, risk) = pixel_roles.at(scene, p);
            let mut c = match mode {
                ColorMode::Photo => photo_color(scene, p),
                ColorMode::Role => role.color().map(srgb_to_linear),
                ColorMode::Risk => {
                    let r = if role.is_hazard() { risk } else { 0.0 };
                    heat_color(r).map(|x| x * x)
                }
                ColorMode::Cost => match &cost {
                    Some(values) => heat_color(values[v]).map(|x| x * x),
                    None => [0.2, 0.2, 0.2],
                },
                ColorMode::Filters => match plan.world.as_ref().map(|w| w.status_at(p)) {
                    Some(PointStatus::Kept) | None => photo_color(scene, p).map(|x| 0.25 * x),
                    Some(status) => filter_color(status).map(srgb_to_linear),
                },
            };
            if pixel_roles.is_painted(p) && role.is_hazard() && mode == ColorMode::Photo {
                c = [0.5 * c[0] + 0.5 * 0.85, 0.5 * c[1] * 0.3, 0.5 * c[2] * 0.3];
            }
            if role == Role::ManipulableObject && mode == ColorMode::Photo {
                c = [c[0] * 0.7, c[1] * 0.7 + 0.15, c[2] * 0.7 + 0.3];
            }
            // The segment being grown: bright green over every mode.
            if segment.binary_search(&(p as u32)).is_ok() {
                c = [0.4 * c[0] + 0.1, 0.4 * c[1] + 0.6, 0.4 * c[2] + 0.1];
            }
            [c[0], c[1], c[2], 1.0]
        })
        .collect()
}

/// The colour (sRGB) of a point the filters dropped, by reason.
pub fn filter_color(status: PointStatus) -> [u8; 3] {
    match status {
        PointStatus::Kept => [128, 128, 128],
        PointStatus::Invalid => [90, 90, 90],
        PointStatus::Outlier => [255, 60, 200],
        PointStatus::OcclusionEdge => [255, 200, 0],
        PointStatus::ObjectRim => [0, 220, 255],
        PointStatus::ObjectOutlier => [160, 90, 255],
    }
}

/// The normalised cost of placing the object on each point (V without the goal term,
/// sampled where the object's centroid would be when resting there).
fn cost_values(scene: &Scene, plan: &PlanState, pixels: &[u32]) -> Option<Vec<f32>> {
    let (world, field) = (plan.world.as_ref()?, plan.field.as_ref()?);
    let lift = -world.body_min_in_grid.z + world.grid.cell_m;
    let raw: Vec<f32> = pixels
        .iter()
        .map(|&p| {
            let mut q = world.grid.to_grid(&vec3(scene.points[p as usize]));
            q.z += lift;
            world.grid.sample(&field.lane(POTENTIAL), &q)
        })
        .collect();
    let max = plan.cost_scale;
    Some(raw.into_iter().map(|v| (v / max).clamp(0.0, 1.0)).collect())
}

/// A robust top of the colour scale (the 98th percentile of positive values).
pub fn legend_max(values: impl Iterator<Item = f32>) -> f32 {
    let mut v: Vec<f32> = values.filter(|x| x.is_finite() && *x > 0.0).collect();
    if v.is_empty() {
        return 1.0;
    }
    crate::math::quantile_in_place(&mut v, 0.98).max(1e-6)
}

/// Rebuilds the mesh when another scene opens and recolours it when needed.
pub fn update_point_cloud(
    mut commands: Commands,
    session: Res<Session>,
    edit: Res<Edit>,
    plan: Res<PlanState>,
    view: Res<ViewSettings>,
    segment: Res<SegmentTool>,
    mut meshes: ResMut<Assets<Mesh>>,
    mut materials: ResMut<Assets<CloudMaterial>>,
    mut clouds: Query<(Entity, &mut PointCloud)>,
    adapter: Option<Res<bevy::render::renderer::RenderAdapterInfo>>,
) {
    let Some(scene): Option<&Arc<Scene>> = session.scene.as_ref() else {
        for (e, _) in &clouds {
            commands.entity(e).despawn();
        }
        return;
    };
    let mut found = false;
    for (e, mut cloud) in &mut clouds {
        if cloud.scene_generation != session.scene_generation {
            commands.entity(e).despawn();
            continue;
        }
        found = true;
        // Compare the colour inputs only when something was edited (a stroke list can be
        // long), and recolour only when they changed.
        let mode = view.color_mode;
        let cost_generation = mode.needs_plan().then_some(plan.result_generation);
        let seen = (
            mode,
            edit.annotation_revision,
            cost_generation,
            segment.revision,
        );
        if cloud.seen == Some(seen) {
            continue;
        }
        cloud.seen = Some(seen);
        if !cloud
            .colored
            .as_ref()
            .is_some_and(|c| c.current(mode, &edit, &plan, &segment))
        {
            let colors = vertex_colors(scene, &edit, &plan, mode, &cloud.pixels, &segment.pixels);
            if let Some(mut mesh) = meshes.get_mut(&cloud.mesh) {
                mesh.insert_attribute(Mesh::ATTRIBUTE_COLOR, colors);
            }
            cloud.colored = Some(ColourInputs::of(mode, &edit, &plan, &segment));
        }
    }
    if !found {
        let budget = if is_software_adapter(adapter.as_deref()) {
            SOFTWARE_TRIANGLE_BUDGET
        } else {
            GPU_TRIANGLE_BUDGET
        };
        let (mesh, pixels) = build_mesh(scene, mesh_stride(scene.valid_count(), budget));
        let handle = meshes.add(mesh);
        let material = materials.add(CloudMaterial {});
        commands.spawn((
            Mesh3d(handle.clone()),
            MeshMaterial3d(material),
            Transform::IDENTITY,
            PointCloud {
                pixels,
                mesh: handle,
                scene_generation: session.scene_generation,
                colored: None,
                seen: None,
            },
        ));
    }
}

/// Marks the moving copy of the manipulated object.
#[derive(Component)]
pub struct ObjectGhost {
    scene_generation: u64,
    object: u16,
}

/// Keeps the object's ghost mesh in step with the plan: rebuilt when the scene or the
/// object changes, turned by the plan's rotation R_t about the object's centroid and
/// translated by frame[t] − frame[0] for the scrubbed frame t, hidden
/// while there is no plan or at frame 0 (where it is the object itself).
pub fn update_object_ghost(
    mut commands: Commands,
    session: Res<Session>,
    plan: Res<PlanState>,
    view: Res<ViewSettings>,
    mut meshes: ResMut<Assets<Mesh>>,
    mut materials: ResMut<Assets<CloudMaterial>>,
    mut ghosts: Query<(Entity, &ObjectGhost, &mut Transform, &mut Visibility)>,
) {
    let target = session
        .scene
        .as_ref()
        .zip(plan.plan.as_ref())
        .map(|(scene, p)| (scene, p, p.object));
    let mut found = false;
    for (e, ghost, mut transform, mut visibility) in &mut ghosts {
        let Some((_, p, object)) =
            target.filter(|_| ghost.scene_generation == session.scene_generation)
        else {
            commands.entity(e).despawn();
            continue;
        };
        if ghost.object != object {
            commands.entity(e).despawn();
            continue;
        }
        found = true;
        let t = view.frame.min(p.frames.len().saturating_sub(1));
        let offset = match (p.frames.get(t), p.frames.first()) {
            (Some(&f), Some(&f0)) => arr_to_bevy(f) - arr_to_bevy(f0),
            _ => Vec3::ZERO,
        };
        // Turned about the object's centroid c: p' = R (p − c) + c + offset.
        let rotation = p
            .rotations
            .get(t)
            .map_or(Quat::IDENTITY, super::convert::rotation_to_bevy);
        let c = arr_to_bevy(p.start);
        transform.rotation = rotation;
        transform.translation = c + offset - rotation * c;
        let turned = rotation.angle_between(Quat::IDENTITY) > 0.5f32.to_radians();
        *visibility = if offset.length() > 1e-3 || turned {
            Visibility::Visible
        } else {
            Visibility::Hidden
        };
    }
    if let Some((scene, _, object)) = target
        && !found
    {
        let (mut mesh, pixels) = build_mesh_of(scene, |i| scene.label_map[i] == object, 1);
        if pixels.is_empty() {
            return;
        }
        mesh.insert_attribute(Mesh::ATTRIBUTE_COLOR, photo_colors(scene, &pixels));
        commands.spawn((
            Mesh3d(meshes.add(mesh)),
            MeshMaterial3d(materials.add(CloudMaterial {})),
            Transform::IDENTITY,
            Visibility::Hidden,
            ObjectGhost {
                scene_generation: session.scene_generation,
                object,
            },
        ));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A weight change keeps the colours; a painted stroke, another object or (in cost
    /// mode) a new plan result recolours.
    #[test]
    fn colours_follow_their_inputs_only() {
        let mut edit = Edit::default();
        let mut plan = PlanState::default();
        let mut seg = SegmentTool::default();
        let photo = ColourInputs::of(ColorMode::Photo, &edit, &plan, &seg);
        edit.annotation.weights.lambda_safe = 0.5;
        edit.annotation_revision += 1;
        plan.result_generation += 1;
        assert!(photo.current(ColorMode::Photo, &edit, &plan, &seg));
        assert!(!photo.current(ColorMode::Role, &edit, &plan, &seg));
        let cost = ColourInputs::of(ColorMode::Cost, &edit, &plan, &seg);
        plan.result_generation += 1;
        assert!(!cost.current(ColorMode::Cost, &edit, &plan, &seg));
        edit.annotation
            .hazard_strokes
            .push(crate::scene::HazardStroke {
                pixels: vec![1, 2, 3],
                role: Role::SafetyHazard,
                risk: 0.9,
                erase: false,
            });
        assert!(!photo.current(ColorMode::Photo, &edit, &plan, &seg));
        edit.annotation.hazard_strokes.clear();
        edit.annotation.object = Some(3);
        assert!(!photo.current(ColorMode::Photo, &edit, &plan, &seg));
        // A new segment preview recolours too.
        edit.annotation.object = None;
        let before = ColourInputs::of(ColorMode::Photo, &edit, &plan, &seg);
        seg.revision += 1;
        assert!(!before.current(ColorMode::Photo, &edit, &plan, &seg));
    }
}
