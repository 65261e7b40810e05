//! The voxel grid: a box in the gravity-aligned *grid frame* (z = up), cut into cubic
//! cells, stored as flat arrays with x fastest. Also trilinear sampling of fields.

use std::ops::{Add, Mul, Sub};

use nalgebra::Vector4;

use crate::math::{Mat3, Vec3};

/// Geometry of a voxel grid.
///
/// Grid-frame coordinates are `grid_from_scene * p_scene` (a rotation; no translation),
/// so the grid frame shares the scene frame's origin. Voxel `(i, j, k)` has its centre at
/// `origin + (i + ½, j + ½, k + ½) · cell` in the grid frame.
#[derive(Clone, Debug, PartialEq)]
pub struct Grid {
    pub dims: [usize; 3],
    /// Edge length of a cubic cell, metres.
    pub cell_m: f32,
    /// Grid-frame position of the grid's minimum corner.
    pub origin: Vec3,
    /// Rotation scene → grid; its third row is the up direction in the scene frame.
    pub grid_from_scene: Mat3,
}

/// Values on the voxels of a grid, by flat index, as the samplers read them.
pub trait Lattice {
    fn at(&self, index: usize) -> f32;
}

impl Lattice for [f32] {
    #[inline]
    fn at(&self, index: usize) -> f32 {
        self[index]
    }
}

impl Lattice for Vec<f32> {
    #[inline]
    fn at(&self, index: usize) -> f32 {
        self[index]
    }
}

/// One lane of per-voxel interleaved values.
#[derive(Clone, Copy)]
pub struct Lane<'a> {
    pub cells: &'a [[f32; 4]],
    pub lane: usize,
}

impl Lattice for Lane<'_> {
    #[inline]
    fn at(&self, index: usize) -> f32 {
        self.cells[index][self.lane]
    }
}

impl Grid {
    /// The rotation whose rows are an orthonormal basis with `up` last; x follows the
    /// camera's x as closely as possible.
    pub fn frame_for_up(up: &Vec3) -> Mat3 {
        let z = up.normalize();
        let mut x = Vec3::x() - z * z.x;
        if x.norm() < 1e-3 {
            x = Vec3::z() - z * z.z;
        }
        let x = x.normalize();
        let y = z.cross(&x);
        Mat3::from_rows(&[x.transpose(), y.transpose(), z.transpose()])
    }

    /// Number of voxels.
    #[inline]
    pub fn len(&self) -> usize {
        self.dims[0] * self.dims[1] * self.dims[2]
    }

    /// Whether the grid has no voxel.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Flat index of voxel `(i, j, k)`.
    #[inline]
    pub fn index(&self, i: usize, j: usize, k: usize) -> usize {
        (k * self.dims[1] + j) * self.dims[0] + i
    }

    /// `(i, j, k)` of a flat index.
    #[inline]
    pub fn coords(&self, idx: usize) -> [usize; 3] {
        let nx = self.dims[0];
        let ny = self.dims[1];
        [idx % nx, (idx / nx) % ny, idx / (nx * ny)]
    }

    /// Grid-frame centre of a voxel.
    #[inline]
    pub fn center_in_grid(&self, c: [usize; 3]) -> Vec3 {
        self.origin
            + Vec3::new(c[0] as f32 + 0.5, c[1] as f32 + 0.5, c[2] as f32 + 0.5) * self.cell_m
    }

    /// Scene-frame point → grid frame.
    #[inline]
    pub fn to_grid(&self, p_scene: &Vec3) -> Vec3 {
        self.grid_from_scene * p_scene
    }

    /// Grid-frame point → scene frame.
    #[inline]
    pub fn to_scene(&self, p_grid: &Vec3) -> Vec3 {
        self.grid_from_scene.transpose() * p_grid
    }

    /// A grid-frame point in cells from the origin, and whether it lies in the grid. One
    /// reciprocal, three products (`cell_clamped` rounds the same way); NaN fails every
    /// comparison, so it is never inside.
    #[inline]
    fn in_cells(&self, p_grid: &Vec3) -> (Vec3, bool) {
        let f = (p_grid - self.origin) * (1.0 / self.cell_m);
        let [nx, ny, nz] = self.dims.map(|d| d as f32);
        let inside =
            (f.x >= 0.0) & (f.y >= 0.0) & (f.z >= 0.0) & (f.x < nx) & (f.y < ny) & (f.z < nz);
        (f, inside)
    }

    /// The voxel containing a grid-frame point, if inside.
    #[inline]
    pub fn cell_of(&self, p_grid: &Vec3) -> Option<[usize; 3]> {
        let (f, inside) = self.in_cells(p_grid);
        inside.then(|| [f.x as usize, f.y as usize, f.z as usize])
    }

    /// Flat index of the voxel containing a grid-frame point, `outside` when it is not in
    /// the grid: [`Grid::cell_of`]'s voxel without a branch (the voxelisation's hot loop:
    /// 1.7 → 1.1 ms for 154 k points on one core).
    #[inline]
    pub fn flat_index_or(&self, p_grid: &Vec3, outside: u32) -> u32 {
        let (f, inside) = self.in_cells(p_grid);
        let [nx, ny, _] = self.dims;
        // Saturating casts: garbage, but in range, where the point is outside.
        let index = ((f.z as usize * ny + f.y as usize) * nx + f.x as usize) as u32;
        if inside { index } else { outside }
    }

    /// The voxel containing a grid-frame point, clamped into the grid.
    #[inline]
    pub fn cell_clamped(&self, p_grid: &Vec3) -> [usize; 3] {
        let f = (p_grid - self.origin) * (1.0 / self.cell_m);
        let mut c = [0usize; 3];
        for k in 0..3 {
            c[k] = (f[k].max(0.0) as usize).min(self.dims[k] - 1);
        }
        c
    }

    /// Clamps a grid-frame point into the box spanned by voxel centres.
    pub fn clamp_inside(&self, p_grid: &Vec3) -> Vec3 {
        let mut q = *p_grid;
        for k in 0..3 {
            let lo = self.origin[k] + 0.5 * self.cell_m;
            let hi = self.origin[k] + (self.dims[k] as f32 - 0.5) * self.cell_m;
            q[k] = q[k].clamp(lo, hi);
        }
        q
    }

    /// Trilinear interpolation of `field` at a grid-frame point (clamped at the borders).
    pub fn sample<F: Lattice + ?Sized>(&self, field: &F, p_grid: &Vec3) -> f32 {
        let (base, w) = self.trilinear_setup(p_grid);
        let [i, j, k] = base;
        let (sx, sy, sz) = self.strides(base);
        let i0 = self.index(i, j, k);
        let c = |o: usize| field.at(i0 + o);
        let x00 = c(0) + (c(sx) - c(0)) * w[0];
        let x10 = c(sy) + (c(sy + sx) - c(sy)) * w[0];
        let x01 = c(sz) + (c(sz + sx) - c(sz)) * w[0];
        let x11 = c(sz + sy) + (c(sz + sy + sx) - c(sz + sy)) * w[0];
        let y0 = x00 + (x10 - x00) * w[1];
        let y1 = x01 + (x11 - x01) * w[1];
        y0 + (y1 - y0) * w[2]
    }

    /// Trilinear value and gradient (per metre, grid frame) of `field`.
    pub fn sample_grad<F: Lattice + ?Sized>(&self, field: &F, p_grid: &Vec3) -> (f32, Vec3) {
        let (value, [dx, dy, dz]) = self.trilinear_grad(p_grid, |i| field.at(i));
        (value, Vec3::new(dx, dy, dz))
    }

    /// [`Grid::sample_grad`] of the four lanes of `cells` at once, from one lookup of the
    /// eight corners (the refinement samples three lanes of the cost field at every
    /// segment): each lane's value and its gradient per axis, the same numbers as
    /// [`Grid::sample_grad`] of that lane.
    pub fn sample_grad_cells(
        &self,
        cells: &[[f32; 4]],
        p_grid: &Vec3,
    ) -> (Vector4<f32>, [Vector4<f32>; 3]) {
        self.trilinear_grad(p_grid, |i| Vector4::from(cells[i]))
    }

    /// Trilinear value and gradient per axis (per metre) of the values `corner` gives at
    /// the voxels (f32, or four lanes at once: every operation is per lane).
    #[inline(always)]
    fn trilinear_grad<T>(&self, p_grid: &Vec3, corner: impl Fn(usize) -> T) -> (T, [T; 3])
    where
        T: Copy + Add<Output = T> + Sub<Output = T> + Mul<f32, Output = T> + Default,
    {
        let (base, w) = self.trilinear_setup(p_grid);
        let [i, j, k] = base;
        let (sx, sy, sz) = self.strides(base);
        let i0 = self.index(i, j, k);
        let c = |o: usize| corner(i0 + o);
        let (c000, c100, c010, c110) = (c(0), c(sx), c(sy), c(sy + sx));
        let (c001, c101, c011, c111) = (c(sz), c(sz + sx), c(sz + sy), c(sz + sy + sx));
        let (wx, wy, wz) = (w[0], w[1], w[2]);
        let x00 = c000 + (c100 - c000) * wx;
        let x10 = c010 + (c110 - c010) * wx;
        let x01 = c001 + (c101 - c001) * wx;
        let x11 = c011 + (c111 - c011) * wx;
        let y0 = x00 + (x10 - x00) * wy;
        let y1 = x01 + (x11 - x01) * wy;
        let value = y0 + (y1 - y0) * wz;
        let dx = ((c100 - c000) * (1.0 - wy) + (c110 - c010) * wy) * (1.0 - wz)
            + ((c101 - c001) * (1.0 - wy) + (c111 - c011) * wy) * wz;
        let dy = (x10 - x00) * (1.0 - wz) + (x11 - x01) * wz;
        let dz = y1 - y0;
        let inv = 1.0 / self.cell_m;
        let mut g = [dx * inv, dy * inv, dz * inv];
        // Outside the centre box the clamped field is flat.
        for a in 0..3 {
            if w[a] <= 0.0 && self.outside_low(p_grid, a)
                || w[a] >= 1.0 && self.outside_high(p_grid, a)
            {
                g[a] = T::default();
            }
        }
        (value, g)
    }

    fn outside_low(&self, p: &Vec3, a: usize) -> bool {
        p[a] < self.origin[a] + 0.5 * self.cell_m
    }

    fn outside_high(&self, p: &Vec3, a: usize) -> bool {
        p[a] > self.origin[a] + (self.dims[a] as f32 - 0.5) * self.cell_m
    }

    fn strides(&self, base: [usize; 3]) -> (usize, usize, usize) {
        let sx = usize::from(base[0] + 1 < self.dims[0]);
        let sy = if base[1] + 1 < self.dims[1] {
            self.dims[0]
        } else {
            0
        };
        let sz = if base[2] + 1 < self.dims[2] {
            self.dims[0] * self.dims[1]
        } else {
            0
        };
        (sx, sy, sz)
    }

    fn trilinear_setup(&self, p_grid: &Vec3) -> ([usize; 3], [f32; 3]) {
        let f = (p_grid - self.origin) / self.cell_m - Vec3::repeat(0.5);
        let mut base = [0usize; 3];
        let mut w = [0f32; 3];
        for a in 0..3 {
            let max = (self.dims[a] - 1) as f32;
            let x = if f[a].is_finite() {
                f[a].clamp(0.0, max)
            } else {
                0.0
            };
            let b = (x.floor() as usize).min(self.dims[a].saturating_sub(2));
            base[a] = b;
            w[a] = if self.dims[a] > 1 {
                (x - b as f32).clamp(0.0, 1.0)
            } else {
                0.0
            };
        }
        (base, w)
    }

    /// The voxels whose centres lie in the grid-frame box `lo`..`hi` (faces included).
    pub fn voxels_in_box(&self, lo: &Vec3, hi: &Vec3) -> impl Iterator<Item = usize> + '_ {
        let grid = self;
        // A voxel wider on each side, then the exact test on the centres (a centre on a
        // face is inside, whatever the rounding of the division).
        let range = |a: usize| {
            let first = ((lo[a] - grid.origin[a]) / grid.cell_m - 1.5)
                .ceil()
                .max(0.0) as usize;
            let last = ((hi[a] - grid.origin[a]) / grid.cell_m + 0.5).floor();
            let end = if last < 0.0 {
                0
            } else {
                (last as usize + 1).min(grid.dims[a])
            };
            first..end
        };
        let (rx, ry, rz) = (range(0), range(1), range(2));
        let (lo, hi) = (*lo, *hi);
        rz.flat_map(move |k| {
            let rx = rx.clone();
            ry.clone()
                .flat_map(move |j| rx.clone().map(move |i| grid.index(i, j, k)))
        })
        .filter(move |&i| {
            let c = grid.center_in_grid(grid.coords(i));
            (0..3).all(|a| c[a] >= lo[a] && c[a] <= hi[a])
        })
    }

    /// The voxels whose centres lie within `radius` of `p` (grid frame).
    pub fn voxels_within(&self, p: &Vec3, radius: f32) -> impl Iterator<Item = usize> + '_ {
        let grid = self;
        let range = |a: usize| {
            let lo = ((p[a] - radius - grid.origin[a]) / grid.cell_m - 0.5)
                .ceil()
                .max(0.0) as usize;
            let hi = ((p[a] + radius - grid.origin[a]) / grid.cell_m - 0.5).floor();
            let hi = if hi < 0.0 {
                0
            } else {
                (hi as usize + 1).min(grid.dims[a])
            };
            lo..hi
        };
        let (rx, ry, rz) = (range(0), range(1), range(2));
        let p = *p;
        rz.flat_map(move |k| {
            let rx = rx.clone();
            ry.clone()
                .flat_map(move |j| rx.clone().map(move |i| grid.index(i, j, k)))
        })
        .filter(move |&i| (grid.center_in_grid(grid.coords(i)) - p).norm() <= radius)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid() -> Grid {
        Grid {
            dims: [4, 3, 5],
            cell_m: 0.1,
            origin: Vec3::new(-0.2, 0.0, 0.3),
            grid_from_scene: Mat3::identity(),
        }
    }

    #[test]
    fn voxels_in_box_are_the_centres_inside_it() {
        let g = grid();
        let boxes = [
            (Vec3::new(-0.13, 0.02, 0.41), Vec3::new(0.06, 0.2, 0.65)),
            (Vec3::new(-1.0, -1.0, -1.0), Vec3::new(1.0, 1.0, 1.0)),
            (Vec3::new(0.5, 0.5, 0.5), Vec3::new(0.9, 0.9, 0.9)),
            (Vec3::new(-0.15, 0.05, 0.35), Vec3::new(-0.15, 0.05, 0.35)),
        ];
        for (lo, hi) in boxes {
            let mut got: Vec<usize> = g.voxels_in_box(&lo, &hi).collect();
            got.sort_unstable();
            let want: Vec<usize> = (0..g.len())
                .filter(|&i| {
                    let c = g.center_in_grid(g.coords(i));
                    (0..3).all(|a| c[a] >= lo[a] && c[a] <= hi[a])
                })
                .collect();
            assert_eq!(got, want, "{lo:?}..{hi:?}");
        }
    }

    #[test]
    fn index_coords_round_trip() {
        let g = grid();
        for idx in 0..g.len() {
            let c = g.coords(idx);
            assert_eq!(g.index(c[0], c[1], c[2]), idx);
            assert_eq!(g.cell_of(&g.center_in_grid(c)), Some(c));
        }
    }

    #[test]
    fn flat_index_or_is_the_voxel_of_cell_of() {
        let g = grid();
        // Every cell's corners and centre, points just outside each face, far away, NaN.
        let mut points = vec![Vec3::repeat(f32::NAN), Vec3::new(f32::NAN, 0.1, 0.4)];
        for idx in 0..g.len() {
            let c = g.center_in_grid(g.coords(idx));
            for d in [-0.05f32, -0.049_999, 0.0, 0.049_999, 0.05] {
                points.push(c + Vec3::repeat(d));
                points.push(c + Vec3::new(d, -d, d * 0.5));
            }
        }
        for k in 0..3 {
            for v in [
                -1e9f32,
                -1e-7,
                0.0,
                1e-7,
                0.4,
                0.5,
                0.500_01,
                1e9,
                f32::INFINITY,
            ] {
                let mut p = g.center_in_grid([1, 1, 2]);
                p[k] = g.origin[k] + v;
                points.push(p);
            }
        }
        for p in &points {
            let want = g.cell_of(p).map_or(7, |c| g.index(c[0], c[1], c[2]) as u32);
            assert_eq!(g.flat_index_or(p, 7), want, "{p:?}");
        }
    }

    #[test]
    fn trilinear_is_exact_on_linear_fields() {
        let g = grid();
        let f: Vec<f32> = (0..g.len())
            .map(|i| {
                let p = g.center_in_grid(g.coords(i));
                2.0 * p.x - 3.0 * p.y + 0.5 * p.z
            })
            .collect();
        let p = Vec3::new(-0.03, 0.11, 0.52);
        let (v, grad) = g.sample_grad(&f, &p);
        assert!((v - (2.0 * p.x - 3.0 * p.y + 0.5 * p.z)).abs() < 1e-5);
        assert!((grad - Vec3::new(2.0, -3.0, 0.5)).norm() < 1e-4);
        assert!((g.sample(&f, &p) - v).abs() < 1e-6);
    }

    /// The lanes sampled at once are each lane sampled alone, bit for bit (the
    /// refinement's energy reads them so), inside the grid, on its centre box's faces and
    /// beyond them, where the gradient is flat.
    #[test]
    fn four_lanes_sample_as_each_lane_alone() {
        let g = grid();
        // Deterministic values in [0, 1): a hash of a counter.
        let mut n = 0f32;
        let mut unit = move || {
            n += 1.0;
            ((n * 12.9898).sin() * 43_758.547).fract().abs()
        };
        let cells: Vec<[f32; 4]> = (0..g.len())
            .map(|_| [unit() * 3.0, unit() - 0.5, unit() * 1e-3, f32::NAN])
            .collect();
        let lo = g.origin;
        let hi = g.origin + Vec3::new(0.4, 0.3, 0.5);
        let mut points: Vec<Vec3> = (0..500)
            .map(|_| {
                let t = Vec3::new(unit(), unit(), unit()) * 1.4 - Vec3::repeat(0.2);
                lo + (hi - lo).component_mul(&t)
            })
            .collect();
        points.push(g.center_in_grid([0, 0, 0]));
        points.push(g.center_in_grid([3, 2, 4]));
        for p in &points {
            let (at, grad) = g.sample_grad_cells(&cells, p);
            // The blocked lane's NaN stays in its lane.
            assert!(at[3].is_nan(), "{p:?}");
            for l in 0..3 {
                let lane = Lane {
                    cells: &cells,
                    lane: l,
                };
                let (v, gl) = g.sample_grad(&lane, p);
                assert_eq!(at[l].to_bits(), v.to_bits(), "lane {l} at {p:?}");
                for a in 0..3 {
                    assert_eq!(
                        grad[a][l].to_bits(),
                        gl[a].to_bits(),
                        "lane {l} axis {a} at {p:?}"
                    );
                }
            }
        }
    }

    #[test]
    fn frame_for_up_is_a_rotation() {
        let up = Vec3::new(0.1, -0.9, -0.4).normalize();
        let r = Grid::frame_for_up(&up);
        assert!((r * r.transpose() - Mat3::identity()).norm() < 1e-5);
        assert!((r * up - Vec3::z()).norm() < 1e-5);
        assert!(r.determinant() > 0.0);
    }

    #[test]
    fn voxels_within_matches_a_scan_of_the_grid() {
        let grid = Grid {
            dims: [7, 5, 6],
            cell_m: 0.1,
            origin: Vec3::new(-0.2, 0.1, 0.05),
            grid_from_scene: Mat3::identity(),
        };
        for (p, r) in [
            (Vec3::new(0.1, 0.3, 0.3), 0.12),
            (Vec3::new(-0.3, 0.0, 0.0), 0.2),
            (Vec3::new(0.45, 0.55, 0.6), 0.07),
            (Vec3::new(5.0, 5.0, 5.0), 0.3),
            (Vec3::new(0.15, 0.35, 0.4), 0.0),
        ] {
            let mut fast: Vec<usize> = grid.voxels_within(&p, r).collect();
            fast.sort_unstable();
            let scan: Vec<usize> = (0..grid.len())
                .filter(|&i| (grid.center_in_grid(grid.coords(i)) - p).norm() <= r)
                .collect();
            assert_eq!(fast, scan, "p {p:?} r {r}");
        }
    }
}
