//! The cost landscape: a slice through the world at the object's height (perpendicular to
//! up, height adjustable) coloured by V or the metric stretch, and a terrain mode that lifts
//! the slice into a height field — valleys where the cost is low, hills at hazards — with
//! the refined path drawn on it (the paper's pipeline figure).

use bevy::asset::RenderAssetUsages;
use bevy::mesh::{Indices, PrimitiveTopology};
use bevy::prelude::*;

use super::convert::to_bevy;
use super::overlay::PathGizmos;
use super::state::{LandscapeMode, PlanState, ViewSettings};
use crate::editing::slice::{self, Slice, SliceQuantity, heat_color};
use crate::math::vec3;

/// Height of the terrain's tallest hill, metres.
pub const TERRAIN_HEIGHT_M: f32 = 0.18;

/// The landscape entity and what it was built from.
#[derive(Component)]
pub struct Landscape {
    key: (u64, LandscapeMode, i32, SliceQuantity),
}

/// The legend of the landscape and cost colour modes.
#[derive(Resource, Default, Clone)]
pub struct LandscapeLegend {
    pub min: f32,
    pub max: f32,
    pub label: String,
    /// The sampled slice (for drawing the path on the terrain).
    pub slice: Option<Slice>,
}

fn normalised(s: &Slice, v: f32) -> f32 {
    ((v - s.min) / (s.max - s.min).max(1e-6)).clamp(0.0, 1.0)
}

/// Rebuilds the landscape mesh when its inputs change.
pub fn update_landscape(
    mut commands: Commands,
    plan: Res<PlanState>,
    view: Res<ViewSettings>,
    mut legend: ResMut<LandscapeLegend>,
    mut meshes: ResMut<Assets<Mesh>>,
    mut materials: ResMut<Assets<StandardMaterial>>,
    existing: Query<(Entity, &Landscape)>,
) {
    let key = (
        plan.result_generation,
        view.landscape,
        (view.slice_offset_m * 1000.0) as i32,
        view.slice_quantity,
    );
    if existing.iter().any(|(_, l)| l.key == key) {
        return;
    }
    for (e, _) in &existing {
        commands.entity(e).despawn();
    }
    let (Some(world), Some(field)) = (&plan.world, &plan.field) else {
        legend.slice = None;
        return;
    };
    if view.landscape == LandscapeMode::Off {
        legend.slice = None;
        commands.spawn((Landscape { key }, Transform::IDENTITY));
        return;
    }
    let z = world.start_in_grid.z + view.slice_offset_m;
    let cap = 50.0;
    let s = slice::sample(world, field, view.slice_quantity, z, cap);
    let up = world.grid.to_scene(&crate::math::Vec3::z());
    let terrain = view.landscape == LandscapeMode::Terrain;
    let mut positions = Vec::with_capacity(s.values.len());
    let mut colors = Vec::with_capacity(s.values.len());
    for (p, &v) in s.positions.iter().zip(&s.values) {
        let t = normalised(&s, v);
        let mut q = world.grid.to_scene(p);
        if terrain {
            q += up * (t * TERRAIN_HEIGHT_M);
        }
        positions.push(to_bevy(&q).to_array());
        let c = heat_color(t);
        colors.push([c[0] * c[0], c[1] * c[1], c[2] * c[2], 0.85]);
    }
    let mut indices = Vec::new();
    for j in 0..s.ny.saturating_sub(1) {
        for i in 0..s.nx.saturating_sub(1) {
            let a = (j * s.nx + i) as u32;
            let b = a + 1;
            let c = a + s.nx as u32;
            let d = c + 1;
            indices.extend_from_slice(&[a, b, c, b, d, c]);
        }
    }
    let mesh = Mesh::new(
        PrimitiveTopology::TriangleList,
        RenderAssetUsages::default(),
    )
    .with_inserted_attribute(Mesh::ATTRIBUTE_POSITION, positions)
    .with_inserted_attribute(Mesh::ATTRIBUTE_COLOR, colors)
    .with_inserted_indices(Indices::U32(indices));
    let material = materials.add(StandardMaterial {
        base_color: Color::WHITE,
        unlit: true,
        cull_mode: None,
        alpha_mode: AlphaMode::Blend,
        ..default()
    });
    commands.spawn((
        Mesh3d(meshes.add(mesh)),
        MeshMaterial3d(material),
        Transform::IDENTITY,
        Landscape { key },
    ));
    *legend = LandscapeLegend {
        min: s.min,
        max: s.max,
        label: match view.slice_quantity {
            SliceQuantity::Potential => "V(q)".into(),
            SliceQuantity::Stretch => "metric stretch".into(),
        },
        slice: Some(s),
    };
}

/// Draws the refined path on the terrain surface.
pub fn draw_path_on_terrain(
    mut gizmos: Gizmos<PathGizmos>,
    plan: Res<PlanState>,
    view: Res<ViewSettings>,
    legend: Res<LandscapeLegend>,
) {
    if view.landscape != LandscapeMode::Terrain {
        return;
    }
    let (Some(p), Some(world), Some(s)) = (&plan.plan, &plan.world, &legend.slice) else {
        return;
    };
    let g = &world.grid;
    let up = g.to_scene(&crate::math::Vec3::z());
    let pts = p.curve.iter().map(|q| {
        let mut qg = g.to_grid(&vec3(*q));
        let (fi, fj) = (
            ((qg.x - g.origin.x) / g.cell_m - 0.5).round(),
            ((qg.y - g.origin.y) / g.cell_m - 0.5).round(),
        );
        let (i, j) = (
            (fi.max(0.0) as usize).min(s.nx - 1),
            (fj.max(0.0) as usize).min(s.ny - 1),
        );
        let t = normalised(s, s.values[j * s.nx + i]);
        qg.z = s.z;
        to_bevy(&(g.to_scene(&qg) + up * (t * TERRAIN_HEIGHT_M + 0.004)))
    });
    gizmos.linestrip(pts, Color::srgb(1.0, 1.0, 1.0));
}
