//! Points bucketed by voxel (CSR layout): box queries in time proportional to the points
//! near the box, for the exact body checks and the blockers.

use super::grid::Grid;
use crate::math::Vec3;

/// Flat voxel index of a point left out of the grid (or of a pixel that is no obstacle).
pub(super) const NO_CELL: u32 = u32::MAX;

/// Points (grid frame, with a value such as risk) bucketed by voxel in CSR layout, for
/// box queries in time proportional to the points near the box.
#[derive(Clone, Debug, Default)]
pub struct PointBuckets {
    dims: [usize; 3],
    points: Vec<(Vec3, f32)>,
    /// `start[v]..start[v + 1]` are the points of voxel `v`.
    start: Vec<u32>,
    grid: Option<Grid>,
}

impl PointBuckets {
    /// Buckets `points` (clamped into the grid).
    pub fn new(grid: &Grid, points: Vec<(Vec3, f32)>) -> Self {
        let cell = |i: usize| {
            let c = grid.cell_clamped(&points[i].0);
            grid.index(c[0], c[1], c[2]) as u32
        };
        Self::from_items(grid, points.len(), cell, |i| points[i])
    }

    /// Buckets items `0..count`: item `i` is `point(i)` in voxel `cell(i)` (a flat index
    /// inside the grid, or [`NO_CELL`] to leave it out). Within a voxel the points keep
    /// their item order. Two passes over the items (count, then place), so the points
    /// are written once, where they belong.
    pub(super) fn from_items(
        grid: &Grid,
        count: usize,
        cell: impl Fn(usize) -> u32,
        point: impl Fn(usize) -> (Vec3, f32),
    ) -> Self {
        let n = grid.len();
        // Voxel c's count goes to start[c + 2]; summed up, start[c + 1] is where its
        // points begin. Placing them moves it on to where they end, which is where voxel
        // c + 1's begin: start[..=n] is then the buckets' table, with no second copy of
        // it as the cursors.
        let mut start = vec![0u32; n + 2];
        for i in 0..count {
            let c = cell(i);
            if c != NO_CELL {
                start[c as usize + 2] += 1;
            }
        }
        for i in 2..n + 2 {
            start[i] += start[i - 1];
        }
        let mut sorted = vec![(Vec3::zeros(), 0.0); start[n + 1] as usize];
        for i in 0..count {
            let c = cell(i);
            if c != NO_CELL {
                let slot = &mut start[c as usize + 1];
                sorted[*slot as usize] = point(i);
                *slot += 1;
            }
        }
        start.truncate(n + 1);
        Self {
            dims: grid.dims,
            points: sorted,
            start,
            grid: Some(grid.clone()),
        }
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// Whether there is no point.
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// All points.
    pub fn all(&self) -> &[(Vec3, f32)] {
        &self.points
    }

    /// Points in voxels overlapping the grid-frame box `[lo, hi]`.
    pub fn in_box(&self, lo: &Vec3, hi: &Vec3) -> impl Iterator<Item = &(Vec3, f32)> {
        let grid = self.grid.as_ref();
        let (a, b) = match grid {
            Some(g) => (g.cell_clamped(lo), g.cell_clamped(hi)),
            None => ([1, 1, 1], [0, 0, 0]),
        };
        let nx = self.dims[0];
        let ny = self.dims[1];
        (a[2]..=b[2]).flat_map(move |k| {
            (a[1]..=b[1]).flat_map(move |j| {
                let i0 = (k * ny + j) * nx + a[0];
                let i1 = (k * ny + j) * nx + b[0];
                let s = self.start[i0] as usize;
                let e = self.start[i1 + 1] as usize;
                self.points[s..e].iter()
            })
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn point_buckets_keep_item_order_within_each_voxel() {
        let grid = Grid {
            dims: [3, 2, 2],
            cell_m: 1.0,
            origin: Vec3::zeros(),
            grid_from_scene: crate::math::Mat3::identity(),
        };
        let cells = [4u32, NO_CELL, 0, 4, 11, 0, 4, NO_CELL, 11];
        let b = PointBuckets::from_items(
            &grid,
            cells.len(),
            |i| cells[i],
            |i| (Vec3::repeat(i as f32), i as f32),
        );
        let order: Vec<f32> = b.all().iter().map(|p| p.1).collect();
        assert_eq!(order, [2.0, 5.0, 0.0, 3.0, 6.0, 4.0, 8.0]);
        assert_eq!(b.start.len(), grid.len() + 1);
        let expected_start = [0, 2, 2, 2, 2, 5, 5, 5, 5, 5, 5, 5, 7];
        assert_eq!(b.start, expected_start);
        // Voxel 4 is (1, 1, 0): a box around its centre gives its three points.
        let near: Vec<f32> = b
            .in_box(&Vec3::new(1.2, 1.2, 0.2), &Vec3::new(1.8, 1.8, 0.8))
            .map(|p| p.1)
            .collect();
        assert_eq!(near, [0.0, 3.0, 6.0]);
    }
}
