//! The cost landscape: a horizontal slice (perpendicular to up) through the world at a
//! chosen height, sampled from the cost field — V (without the goal term, or with it) or
//! the metric stretch — for the heat map and the terrain view.

use crate::math::Vec3;
use crate::plan::CostField;
use crate::plan::cost_field::{ISO, POTENTIAL};
use crate::world::WorldState;

/// Which quantity the slice shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum SliceQuantity {
    /// The potential V(q), goal term included.
    #[default]
    Potential,
    /// The isotropic metric stretch 1 + λ_safe φ_safe + λ_eff φ_eff.
    Stretch,
}

/// A sampled slice: `nx × ny` values on the grid's x/y centres at height `z` (grid frame).
#[derive(Clone, Debug, PartialEq)]
pub struct Slice {
    pub nx: usize,
    pub ny: usize,
    pub z: f32,
    /// Row-major values (x fastest).
    pub values: Vec<f32>,
    /// Grid-frame positions of the samples.
    pub positions: Vec<Vec3>,
    pub min: f32,
    pub max: f32,
}

/// Samples `quantity` at height `z_grid` (grid frame, metres); values clamped at `cap`
/// so one deep obstacle does not flatten the colour scale.
pub fn sample(
    world: &WorldState,
    field: &CostField,
    quantity: SliceQuantity,
    z_grid: f32,
    cap: f32,
) -> Slice {
    let g = &world.grid;
    let (nx, ny) = (g.dims[0], g.dims[1]);
    let mut values = Vec::with_capacity(nx * ny);
    let mut positions = Vec::with_capacity(nx * ny);
    for j in 0..ny {
        for i in 0..nx {
            let mut p = g.center_in_grid([i, j, 0]);
            p.z = z_grid;
            let v = match quantity {
                SliceQuantity::Potential => {
                    g.sample(&field.lane(POTENTIAL), &p) + field.goal_term(&p)
                }
                SliceQuantity::Stretch => g.sample(&field.lane(ISO), &p),
            };
            values.push(v.min(cap));
            positions.push(p);
        }
    }
    let min = values.iter().copied().fold(f32::INFINITY, f32::min);
    let max = values.iter().copied().fold(f32::NEG_INFINITY, f32::max);
    Slice {
        nx,
        ny,
        z: z_grid,
        values,
        positions,
        min,
        max,
    }
}

/// A perceptual-ish colour map (dark blue → teal → yellow → red) for t in [0, 1].
pub fn heat_color(t: f32) -> [f32; 3] {
    let stops = [
        [0.05, 0.05, 0.25],
        [0.05, 0.45, 0.55],
        [0.35, 0.75, 0.35],
        [0.95, 0.85, 0.20],
        [0.90, 0.20, 0.15],
    ];
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    } * (stops.len() - 1) as f32;
    let i = (t.floor() as usize).min(stops.len() - 2);
    let f = t - i as f32;
    let (a, b) = (stops[i], stops[i + 1]);
    [
        a[0] + (b[0] - a[0]) * f,
        a[1] + (b[1] - a[1]) * f,
        a[2] + (b[2] - a[2]) * f,
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn heat_map_ends() {
        assert_eq!(heat_color(0.0), [0.05, 0.05, 0.25]);
        let top = heat_color(1.0);
        assert!(
            (top[0] - 0.90).abs() < 1e-6
                && (top[1] - 0.20).abs() < 1e-6
                && (top[2] - 0.15).abs() < 1e-6
        );
        assert!(heat_color(0.5)[1] > heat_color(0.0)[1]);
        assert_eq!(heat_color(f32::NAN), heat_color(0.0));
    }
}
