//! The world state W = {P, S, A} of the paper (§4.3) turned into planning data: the
//! workspace grid, the object's start and body, goals, and the λ-independent distance
//! fields d_obs (signed) and d_haz with the nearest hazard's risk r(q).
//!
//! The object is planned as its centroid in *configuration space*: obstacles (every valid
//! scene point except the object's own) are dilated by the object's bounding box in the
//! gravity-aligned grid frame (the object translates rigidly, it does not rotate), so a
//! free centroid means a body clear of obstacles. The box's bottom face is raised by the
//! contact tolerance so that resting on the support at start and goal is contact, not a
//! collision. Hazards are dilated the same way, so d_haz is the body's clearance to them.

use std::time::Instant;

use serde::Serialize;

use super::dilation::{dilate_any, dilate_max};
use super::edt::{edt, edt_to_other_side};
use super::grid::Grid;
use super::roles::{grow_hazards, resolve_pixel_roles};
use crate::math::{Vec3, vec3};
use crate::parallel::{rows_in_parallel, side_by_side};
use crate::scene::point_filter::{
    FilteredPoints, GeometryFilter, filter_object_with, filter_points, filter_scene_geometry,
};
use crate::scene::{Annotation, Goal, PointStatus, Role, Scene};

/// Parameters of the world build (not λ weights: changing these rebuilds the world).
/// The grid resolution is the annotation's (`weights.resolution`): it is saved with the
/// scene, so it has one source.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct WorldConfig {
    /// Horizontal margin around start and goals, metres (at least this, more for long moves).
    pub margin_m: f32,
    /// Head room above the higher of start and goal, metres.
    pub headroom_m: f32,
    /// Contact tolerance: how far the body may sink into its support (metres).
    pub contact_tolerance_m: f32,
    /// Treat objects as solid down to their support along −up (hidden volume is occupied);
    /// supports, targets and background are not.
    pub solidify_objects: bool,
    /// Height of the spill column above hazards when the object carries liquid, metres:
    /// a cup of water above a laptop is as unsafe as beside it (0 disables).
    pub spill_column_m: f32,
    /// Supports are solid slabs this thick below their seen top surface, metres: the
    /// inside of a table top or a board is not free space to plan through (0 disables).
    pub support_thickness_m: f32,
    /// The most pixels a world is built from: a larger point map is reduced to blocks of
    /// pixels first ([`super::working_scene`]), so that an edit costs the same at every
    /// image size (`usize::MAX`: always the full image).
    pub working_pixels: usize,
}

impl Default for WorldConfig {
    fn default() -> Self {
        Self {
            margin_m: 0.25,
            headroom_m: 0.35,
            contact_tolerance_m: 0.01,
            solidify_objects: true,
            spill_column_m: 0.3,
            support_thickness_m: 0.04,
            working_pixels: super::working_scene::WORKING_PIXELS,
        }
    }
}

/// Why no world could be built. Each says how to fix it.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum WorldError {
    /// The annotation names no object: click one of its points (or set `object`).
    #[error("no object selected: choose the object to move")]
    NoObject,
    /// The object label has no valid point in the point map.
    #[error("object label {0} has no valid point in the point map")]
    EmptyObject(u16),
    /// No goal: click a surface point (or pass --goal / --goal-pixel).
    #[error("no goal set: click a surface point for the object to go to")]
    NoGoal,
    /// A goal pixel outside the image or on an invalid point.
    #[error("goal {index}: {why}")]
    BadGoal { index: usize, why: String },
}

/// Timings of the build, milliseconds.
#[derive(Clone, Copy, Debug, Default, Serialize)]
pub struct WorldTiming {
    /// The object-independent point-map filters (0 when an earlier build's were reused).
    pub geometry_filter_ms: f64,
    /// The object's filters, role resolution and hazard growing.
    pub roles_ms: f64,
    /// The voxel of every point (each side then marks its own voxels, in its time).
    pub voxelize_ms: f64,
    /// The obstacle voxels, C-space occupancy and its signed distance (the obstacle point
    /// buckets follow on whichever side is done first).
    pub obstacle_ms: f64,
    /// The hazard voxels, C-space risk, hazard distance, nearest risk and the hazard
    /// point buckets (runs beside the obstacle side).
    pub hazard_ms: f64,
    /// Whether the C-space occupancy and distance came from the previous world.
    pub obstacle_reused: bool,
    pub total_ms: f64,
}

/// The planning world for one scene + annotation.
#[derive(Clone, Debug)]
pub struct WorldState {
    pub grid: Grid,
    pub config: WorldConfig,
    /// Object label id.
    pub object: u16,
    /// Start centroid q_s, grid frame.
    pub start_in_grid: Vec3,
    /// Goal centroids (object resting on the goal surface), grid frame.
    pub goals_in_grid: Vec<Vec3>,
    /// The goal surface points as given, grid frame.
    pub goal_surfaces_in_grid: Vec<Vec3>,
    /// Body bounding box relative to the centroid, grid frame (min, max corners).
    pub body_min_in_grid: Vec3,
    pub body_max_in_grid: Vec3,
    /// Object points relative to the centroid, grid frame (for exact body checks).
    pub body_points_in_grid: Vec<Vec3>,
    /// Voxels with obstacle points (objects filled down to their support, supports as
    /// slabs) or unseen, before the C-space dilation.
    pub obstacle_voxels: Vec<bool>,
    /// The voxels the camera does not see ([`super::unseen`]; all false with
    /// `filters.unseen_occupied` off).
    pub unseen: Vec<bool>,
    /// Configuration-space occupancy (body would overlap an obstacle).
    pub occupied: Vec<bool>,
    /// Signed C-space distance to obstacles, metres (negative inside).
    pub d_obs: Vec<f32>,
    /// C-space distance to hazards, metres (`f32::INFINITY` where there are none).
    pub d_haz: Vec<f32>,
    /// Risk of the nearest hazard.
    pub risk: Vec<f32>,
    /// Height above the start along up, metres: (q − q_s)·a.
    pub lift: Vec<f32>,
    /// Obstacle points (grid frame) bucketed by voxel, for exact body checks; the value
    /// is the point's label id ([`EXTRA_POINT_LABEL`] for the extra point cloud).
    pub obstacle_points: PointBuckets,
    /// Hazard points (grid frame) with their risk, bucketed by voxel.
    pub hazard_points: PointBuckets,
    /// Spill column height in use (0 unless the object carries liquid), metres.
    pub spill_column_m: f32,
    /// What the point-map filters kept and dropped, per pixel of the image the world was
    /// built from (see `blocks`).
    pub filtered: FilteredPoints,
    /// The blocks of full-resolution pixels that image's pixels stand for.
    pub blocks: PixelBlocks,
    pub timing: WorldTiming,
}

/// How the pixels of the image a world was built from map to the scene's own pixels:
/// blocks of `block`×`block` ([`super::working_scene`]; 1 when built from the scene
/// itself).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PixelBlocks {
    pub block: usize,
    /// Width of the scene's own image.
    pub full_width: usize,
    /// Width of the image the world was built from.
    pub width: usize,
}

impl PixelBlocks {
    /// Each pixel its own block.
    pub fn identity(width: usize) -> Self {
        Self {
            block: 1,
            full_width: width,
            width,
        }
    }

    /// The world pixel holding the scene's pixel `full_px`.
    pub fn pixel(&self, full_px: usize) -> usize {
        let (x, y) = (full_px % self.full_width, full_px / self.full_width);
        (y / self.block) * self.width + x / self.block
    }
}

/// The label value of obstacle points from the scene's extra point cloud.
pub const EXTRA_POINT_LABEL: f32 = -1.0;

/// What overlaps the body at some position: obstacle points of one label, or space the
/// camera does not see.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Blocker {
    /// Label name (or "extra point cloud"); empty for unseen space.
    pub label: String,
    /// Points of the label, or unseen voxels.
    pub points: usize,
    /// Their mean, scene frame, metres.
    pub center: [f32; 3],
    /// Unseen space ([`super::unseen`]) rather than points.
    pub unseen: bool,
}

impl Blocker {
    /// "12 points of 'table' around (0.12, 0.30, 0.95) m" for a list of blockers.
    pub fn describe(blockers: &[Blocker]) -> String {
        if blockers.is_empty() {
            return "no single point overlaps the body there (the C-space grid is conservative \
                    by a voxel: try a finer resolution)"
                .into();
        }
        blockers
            .iter()
            .map(|b| {
                if b.unseen {
                    return format!(
                        "space the camera does not see around ({:.2}, {:.2}, {:.2}) m (behind \
                         the surfaces it sees)",
                        b.center[0], b.center[1], b.center[2]
                    );
                }
                format!(
                    "{} point{} of '{}' around ({:.2}, {:.2}, {:.2}) m",
                    b.points,
                    if b.points == 1 { "" } else { "s" },
                    b.label,
                    b.center[0],
                    b.center[1],
                    b.center[2]
                )
            })
            .collect::<Vec<_>>()
            .join(", ")
    }
}

/// The object's body points in the scene frame, as the world build takes them (after the
/// point-map filters of `annotation`): what the planner's start centroid averages.
pub fn object_body_points(scene: &Scene, annotation: &Annotation, object: u16) -> Vec<Vec3> {
    let filtered = filter_points(
        &scene.points,
        &scene.valid,
        &scene.label_map,
        scene.width,
        scene.height,
        Some(object),
        &annotation.filters,
    );
    let rot = Grid::frame_for_up(&scene.up);
    let from_geometry = annotation.filters.body_from_geometry;
    super::body::body_pixels(scene, &filtered, object, rot, from_geometry)
        .pixels
        .into_iter()
        .map(|i| vec3(filtered.points[i]))
        .collect()
}

/// Resolves a goal to a surface point in the scene frame.
pub fn goal_surface_point(scene: &Scene, goal: &Goal, index: usize) -> Result<Vec3, WorldError> {
    if let Some(p) = goal.point {
        let v = vec3(p);
        let limit = crate::scene::annotation::MAX_COORDINATE_M;
        if v.iter().all(|c| c.is_finite() && c.abs() <= limit) {
            return Ok(v);
        }
        return Err(WorldError::BadGoal {
            index,
            why: format!("goal point {p:?} must be finite and within {limit} m of the camera"),
        });
    }
    let Some([u, v]) = goal.pixel else {
        return Err(WorldError::BadGoal {
            index,
            why: "goal has neither pixel nor point".into(),
        });
    };
    if u as usize >= scene.width || v as usize >= scene.height {
        return Err(WorldError::BadGoal {
            index,
            why: format!(
                "pixel ({u}, {v}) is outside the {}x{} image",
                scene.width, scene.height
            ),
        });
    }
    // The clicked pixel, or the nearest valid pixel within a few pixels.
    for r in 0..=4i64 {
        for dv in -r..=r {
            for du in -r..=r {
                let (x, y) = (u as i64 + du, v as i64 + dv);
                if x < 0 || y < 0 {
                    continue;
                }
                if let Some(p) = scene.point_at(x as u32, y as u32) {
                    return Ok(p);
                }
            }
        }
    }
    Err(WorldError::BadGoal {
        index,
        why: format!("no valid 3D point at pixel ({u}, {v})"),
    })
}

impl WorldState {
    /// Builds the world: grid, C-space occupancy, EDTs, risk and lift fields.
    pub fn build(
        scene: &Scene,
        annotation: &Annotation,
        config: &WorldConfig,
    ) -> Result<WorldState, WorldError> {
        Self::build_with(scene, annotation, config, None, None)
    }

    /// [`WorldState::build`] reusing the object-independent point-map filtering of an
    /// earlier build of the same scene (used when its settings match), and the C-space
    /// obstacle fields of `previous` when every obstacle voxel, the grid, the body and
    /// the settings are the same (a hazard stroke, a risk change).
    pub fn build_with(
        scene: &Scene,
        annotation: &Annotation,
        config: &WorldConfig,
        geometry: Option<&GeometryFilter>,
        previous: Option<&WorldState>,
    ) -> Result<WorldState, WorldError> {
        let t0 = Instant::now();
        let object = annotation.object.ok_or(WorldError::NoObject)?;
        if annotation.goals.is_empty() {
            return Err(WorldError::NoGoal);
        }
        let rot = Grid::frame_for_up(&scene.up);
        let geometry = geometry_for(scene, &annotation.filters, geometry);
        let geometry_filter_ms = t0.elapsed().as_secs_f64() * 1e3;
        let t_roles = Instant::now();
        let (filtered, mut roles, risks) = filter_and_roles(scene, annotation, &geometry, object);
        let roles_ms = t_roles.elapsed().as_secs_f64() * 1e3;

        let from_geometry = annotation.filters.body_from_geometry;
        let body = ObjectBody::of(scene, &filtered, object, rot, from_geometry)?;
        // What the mask held of the support is the support.
        for &i in &body.pixels.trimmed {
            roles[i] = Role::SupportSurface;
        }
        let (start, body_min, body_max) = (body.start, body.min, body.max);
        let (goals, goal_surfaces) = goal_states(scene, annotation, &filtered, rot, body_min.z)?;
        let grid = workspace_grid(
            start,
            &goals,
            (body_min, body_max),
            annotation.weights.resolution,
            config,
            rot,
        );
        let t_voxels = Instant::now();
        let cells = voxel_cells(scene, &filtered, &roles, &body.pixels, object, &grid);
        let voxelize_ms = t_voxels.elapsed().as_secs_f64() * 1e3;
        let spill = spill_column_m(scene, annotation, object, config);
        let windows = body_windows(&grid, body_min, body_max, config);
        let reusable = |obstacle_voxel: &[bool]| {
            previous.filter(|p| {
                p.grid == grid
                    && p.config == *config
                    && (p.body_min_in_grid, p.body_max_in_grid) == (body_min, body_max)
                    && p.obstacle_voxels == obstacle_voxel
            })
        };
        let sources = PointSources {
            grid: &grid,
            scene,
            filtered: &filtered,
            risks: &risks,
            pixel_cells: &cells.pixels,
            extra: &cells.extra,
        };
        let obstacle_points = || sources.obstacles();
        // The obstacle side and the hazard side are independent: one runs beside the
        // other, each marking its own voxels, each transform on half the cores (splitting
        // their slabs further only made the two sides wait for each other: 12.0 → 10.1
        // ms on the teaser, 2 cores).
        let threads = std::thread::available_parallelism()
            .map_or(1, |t| t.get() / 2)
            .max(1);
        // The obstacle points are bucketed by whichever side is done first: which side
        // is longer depends on the scene (hazards with several risks need the feature
        // transform). The same points whichever thread buckets them.
        let spare = std::sync::Mutex::new(Some(obstacle_points));
        let spare_work = || spare.lock().ok().and_then(|mut s| s.take()).map(|f| f());
        let ((obstacle, points_a), (hazard, points_b)) = side_by_side(
            || {
                let voxels = || {
                    let mut voxels = obstacle_voxels(&grid, &cells, &roles, config);
                    let unseen = if annotation.filters.unseen_occupied {
                        let depth =
                            super::unseen::seen_depth(scene, &filtered, &body.pixels, object);
                        let mut unseen = super::unseen::unseen_voxels(&grid, scene, &depth);
                        // The object's own surroundings at rest, as far as a start may be
                        // repaired: what it hides of them is where it stands.
                        let repair = annotation.filters.repair_radius_m.max(0.0);
                        let reach = Vec3::repeat((2.0 * grid.cell_m).max(repair));
                        let (lo, hi) = (start + body_min - reach, start + body_max + reach);
                        super::unseen::clear_box(&grid, &mut unseen, &lo, &hi);
                        unseen
                    } else {
                        vec![false; grid.len()]
                    };
                    for (v, &u) in voxels.iter_mut().zip(&unseen) {
                        *v |= u;
                    }
                    (voxels, unseen)
                };
                let side = obstacle_side(&grid, voxels, windows, reusable, threads);
                (side, spare_work())
            },
            || {
                let voxels = || hazard_voxels(&grid, &cells.pixels, &roles, &risks);
                let points = |pixels: &[u32]| sources.hazards(pixels);
                let side = hazard_side(&grid, voxels, points, spill, windows, threads);
                (side, spare_work())
            },
        );
        let obstacle_points = points_a.or(points_b).unwrap_or_else(|| sources.obstacles());
        let lift = lift_field(&grid, start.z);

        Ok(WorldState {
            grid,
            config: *config,
            object,
            start_in_grid: start,
            goals_in_grid: goals,
            goal_surfaces_in_grid: goal_surfaces,
            body_min_in_grid: body_min,
            body_max_in_grid: body_max,
            body_points_in_grid: body.points,
            obstacle_voxels: obstacle.voxels,
            unseen: obstacle.unseen,
            occupied: obstacle.occupied,
            d_obs: obstacle.d_obs,
            d_haz: hazard.d_haz,
            risk: hazard.risk,
            lift,
            obstacle_points,
            hazard_points: hazard.points,
            spill_column_m: spill,
            filtered,
            blocks: PixelBlocks::identity(scene.width),
            timing: WorldTiming {
                geometry_filter_ms,
                roles_ms,
                voxelize_ms,
                obstacle_ms: obstacle.ms,
                hazard_ms: hazard.ms,
                obstacle_reused: obstacle.reused,
                total_ms: t0.elapsed().as_secs_f64() * 1e3,
            },
        })
    }

    /// What the point-map filters did with the scene's pixel `full_px` (the block holding
    /// it, where the world was built from blocks).
    pub fn status_at(&self, full_px: usize) -> PointStatus {
        self.filtered
            .status
            .get(self.blocks.pixel(full_px))
            .copied()
            .unwrap_or(PointStatus::Invalid)
    }

    /// The obstacle points that overlap the body (its box, bottom raised by the contact
    /// tolerance) with its centroid at `p_grid`, grouped by label, most points first,
    /// then the unseen space it overlaps, if any.
    pub fn blockers_at(&self, scene: &Scene, p_grid: &Vec3) -> Vec<Blocker> {
        let tol = self.config.contact_tolerance_m.max(0.0);
        let lo = p_grid
            + Vec3::new(
                self.body_min_in_grid.x,
                self.body_min_in_grid.y,
                (self.body_min_in_grid.z + tol).min(0.0),
            );
        let hi = p_grid + self.body_max_in_grid;
        let mut groups: Vec<(i64, usize, Vec3)> = Vec::new();
        for (q, label) in self.obstacle_points.in_box(&lo, &hi) {
            if (0..3).any(|a| q[a] < lo[a] || q[a] > hi[a]) {
                continue;
            }
            let key = *label as i64;
            match groups.iter_mut().find(|g| g.0 == key) {
                Some(g) => {
                    g.1 += 1;
                    g.2 += q;
                }
                None => groups.push((key, 1, *q)),
            }
        }
        groups.sort_by(|a, b| b.1.cmp(&a.1).then(a.0.cmp(&b.0)));
        groups
            .into_iter()
            .map(|(key, count, sum)| {
                let label = if key < 0 {
                    "extra point cloud".to_string()
                } else if key == 0 {
                    "unlabelled".to_string()
                } else {
                    scene
                        .label(key as u16)
                        .map_or_else(|| format!("label {key}"), |l| l.name.clone())
                };
                let c = self.grid.to_scene(&(sum / count as f32));
                Blocker {
                    label,
                    points: count,
                    center: [c.x, c.y, c.z],
                    unseen: false,
                }
            })
            .chain(self.unseen_in_box(&lo, &hi))
            .collect()
    }

    /// The unseen voxels whose centres lie in the grid-frame box `lo`..`hi`.
    fn unseen_in_box(&self, lo: &Vec3, hi: &Vec3) -> Option<Blocker> {
        let (mut count, mut sum) = (0usize, Vec3::zeros());
        for i in self.grid.voxels_in_box(lo, hi).filter(|&i| self.unseen[i]) {
            count += 1;
            sum += self.grid.center_in_grid(self.grid.coords(i));
        }
        (count > 0).then(|| {
            let c = self.grid.to_scene(&(sum / count as f32));
            Blocker {
                label: String::new(),
                points: count,
                center: [c.x, c.y, c.z],
                unseen: true,
            }
        })
    }

    /// Whether the centroid at a grid-frame point is in free C-space (nearest voxel).
    pub fn is_free(&self, p_grid: &Vec3) -> bool {
        match self.grid.cell_of(p_grid) {
            Some(c) => !self.occupied[self.grid.index(c[0], c[1], c[2])],
            None => false,
        }
    }
}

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
    fn from_items(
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

/// Where the world's points come from: each side buckets its points (grid frame) by voxel,
/// computed again from the filtered map rather than copied through a list.
struct PointSources<'a> {
    grid: &'a Grid,
    scene: &'a Scene,
    filtered: &'a FilteredPoints,
    risks: &'a [f32],
    pixel_cells: &'a [u32],
    extra: &'a [(Vec3, u32)],
}

impl PointSources<'_> {
    fn point_at(&self, pixel: usize) -> Vec3 {
        self.grid.grid_from_scene * vec3(self.filtered.points[pixel])
    }

    /// The obstacle points with their label ids: the pixels', then the extra points.
    fn obstacles(&self) -> PointBuckets {
        let pixels = self.pixel_cells.len();
        PointBuckets::from_items(
            self.grid,
            pixels + self.extra.len(),
            |i| match self.pixel_cells.get(i) {
                Some(&c) => c,
                None => self.extra[i - pixels].1,
            },
            |i| match i < pixels {
                true => (self.point_at(i), self.scene.label_map[i] as f32),
                false => (self.extra[i - pixels].0, EXTRA_POINT_LABEL),
            },
        )
    }

    /// The points of the hazard pixels `hazard_pixels` with their risks.
    fn hazards(&self, hazard_pixels: &[u32]) -> PointBuckets {
        PointBuckets::from_items(
            self.grid,
            hazard_pixels.len(),
            |h| self.pixel_cells[hazard_pixels[h] as usize],
            |h| {
                let i = hazard_pixels[h] as usize;
                (self.point_at(i), self.risks[i])
            },
        )
    }
}

/// The object-independent point-map filtering: `given` when its settings match, else
/// computed now.
fn geometry_for<'a>(
    scene: &Scene,
    filters: &crate::scene::PointFilters,
    given: Option<&'a GeometryFilter>,
) -> std::borrow::Cow<'a, GeometryFilter> {
    match given {
        Some(g) if g.settings == filters.geometry_part() => std::borrow::Cow::Borrowed(g),
        _ => std::borrow::Cow::Owned(filter_scene_geometry(
            &scene.points,
            &scene.valid,
            scene.width,
            scene.height,
            filters,
        )),
    }
}

/// Height of the spill column above hazards: the setting when the object carries liquid
/// (by its name or the instruction), else 0.
fn spill_column_m(
    scene: &Scene,
    annotation: &Annotation,
    object: u16,
    config: &WorldConfig,
) -> f32 {
    let name = scene.label(object).map_or("", |l| l.name.as_str());
    if super::roles::carries_liquid(name, &annotation.instruction) {
        config.spill_column_m.max(0.0)
    } else {
        0.0
    }
}

/// The obstacle side of the world: the obstacle voxels, C-space occupancy and its
/// signed distance.
struct ObstacleSide {
    voxels: Vec<bool>,
    unseen: Vec<bool>,
    occupied: Vec<bool>,
    d_obs: Vec<f32>,
    ms: f64,
    reused: bool,
}

/// The obstacle `voxels` and the unseen ones among them (marked here) → C-space dilation
/// by the body → signed distance.
/// C-space occupancy and distance are functions of the obstacle voxels, the grid, the
/// body box and the settings: the world `reusable` finds for the voxels (all of them the
/// same: a hazard stroke off the obstacles, a risk change) gives its own.
fn obstacle_side<'p>(
    grid: &Grid,
    voxels: impl FnOnce() -> (Vec<bool>, Vec<bool>),
    windows: [(i64, i64); 3],
    reusable: impl FnOnce(&[bool]) -> Option<&'p WorldState>,
    threads: usize,
) -> ObstacleSide {
    let t = Instant::now();
    let (obstacle_voxel, unseen) = voxels();
    let reusable = reusable(&obstacle_voxel);
    let (occupied, d_obs) = match reusable {
        Some(p) => (p.occupied.clone(), p.d_obs.clone()),
        None => {
            let occupied = dilate_any(grid.dims, &obstacle_voxel, windows);
            let d_obs = signed_obstacle_distance(grid, &occupied, threads);
            (occupied, d_obs)
        }
    };
    ObstacleSide {
        voxels: obstacle_voxel,
        unseen,
        occupied,
        d_obs,
        ms: t.elapsed().as_secs_f64() * 1e3,
        reused: reusable.is_some(),
    }
}

/// The hazard side of the world: distance to the C-hazards, the nearest one's risk, the
/// hazard points.
struct HazardSide {
    d_haz: Vec<f32>,
    risk: Vec<f32>,
    points: PointBuckets,
    ms: f64,
}

/// Hazard risk per voxel and the hazard pixels (`voxels`, marked here) → spill column
/// (when the object carries liquid) → C-space dilation by the body → distance and
/// nearest risk; the hazard pixels' `points`.
fn hazard_side(
    grid: &Grid,
    voxels: impl FnOnce() -> (Vec<f32>, Vec<u32>),
    points: impl FnOnce(&[u32]) -> PointBuckets,
    spill_m: f32,
    windows: [(i64, i64); 3],
    threads: usize,
) -> HazardSide {
    let t = Instant::now();
    let (mut hazard_risk, hazard_pixels) = voxels();
    if spill_m > 0.0 {
        extrude_up(
            grid,
            &mut hazard_risk,
            (spill_m / grid.cell_m).round() as usize,
        );
    }
    let hazard_c = dilate_max(grid.dims, &hazard_risk, windows);
    let (d_haz, risk) = hazard_distance(grid, &hazard_c, threads);
    HazardSide {
        d_haz,
        risk,
        points: points(&hazard_pixels),
        ms: t.elapsed().as_secs_f64() * 1e3,
    }
}

/// The object's filters, then every pixel's role and risk (hazard masks grown by
/// `hazard_grow_px` onto kept neighbours at the same depth).
fn filter_and_roles(
    scene: &Scene,
    annotation: &Annotation,
    geometry: &GeometryFilter,
    object: u16,
) -> (FilteredPoints, Vec<Role>, Vec<f32>) {
    let filters = &annotation.filters;
    // The object's filters and the pixels' roles do not depend on each other.
    let (filtered, (mut roles, mut risks)) = side_by_side(
        || {
            filter_object_with(
                geometry,
                &scene.points,
                &scene.label_map,
                scene.width,
                scene.height,
                Some(object),
                filters,
            )
        },
        || resolve_pixel_roles(scene, annotation),
    );
    if filters.hazard_grow_px > 0 {
        let kept: Vec<bool> = filtered.status.iter().map(|s| s.is_kept()).collect();
        grow_hazards(
            &mut roles,
            &mut risks,
            &scene.points,
            &kept,
            scene.width,
            scene.height,
            filters.hazard_grow_px,
            filters.depth_tol,
        );
    }
    (filtered, roles, risks)
}

/// The moved object as the world sees it (grid frame): its body pixels
/// ([`super::body`]), their centroid and box, the box's bottom on the support it rests on.
struct ObjectBody {
    /// Centroid: the start state.
    start: Vec3,
    /// Box of the points around the centroid.
    min: Vec3,
    max: Vec3,
    /// The points relative to the centroid.
    points: Vec<Vec3>,
    pixels: super::body::BodyPixels,
}

impl ObjectBody {
    fn of(
        scene: &Scene,
        filtered: &FilteredPoints,
        object: u16,
        grid_from_scene: crate::math::Mat3,
        from_geometry: bool,
    ) -> Result<Self, WorldError> {
        let pixels =
            super::body::body_pixels(scene, filtered, object, grid_from_scene, from_geometry);
        let pts: Vec<Vec3> = pixels
            .pixels
            .iter()
            .map(|&i| grid_from_scene * vec3(filtered.points[i]))
            .collect();
        if pts.is_empty() {
            return Err(WorldError::EmptyObject(object));
        }
        let start = pts.iter().sum::<Vec3>() / pts.len() as f32;
        let points: Vec<Vec3> = pts.iter().map(|p| p - start).collect();
        let mut min = Vec3::repeat(f32::INFINITY);
        let mut max = Vec3::repeat(f32::NEG_INFINITY);
        for p in &points {
            min = min.inf(p);
            max = max.sup(p);
        }
        // The object stands on its support: the bottom is there, whatever was seen of it
        // (no lower than the points: a support under their lowest is a gap, not contact).
        if let Some(support) = pixels.support {
            min.z = (support.height - start.z).min(max.z - 1e-3);
        }
        Ok(Self {
            start,
            min,
            max,
            points,
            pixels,
        })
    }
}

/// Goal states (the object resting on each goal surface point: the centroid `-body_min_z`
/// above it) and the surface points, grid frame.
fn goal_states(
    scene: &Scene,
    annotation: &Annotation,
    filtered: &FilteredPoints,
    grid_from_scene: crate::math::Mat3,
    body_min_z: f32,
) -> Result<(Vec<Vec3>, Vec<Vec3>), WorldError> {
    let mut goals = Vec::new();
    let mut surfaces = Vec::new();
    for (i, g) in annotation.goals.iter().enumerate() {
        // A clicked pixel reads the smoothed map where the filters kept it.
        let smoothed = match (g.point, g.pixel) {
            (None, Some([u, v])) if (u as usize) < scene.width && (v as usize) < scene.height => {
                let p = v as usize * scene.width + u as usize;
                filtered.kept(p).then(|| vec3(filtered.points[p]))
            }
            _ => None,
        };
        let s = grid_from_scene * smoothed.map_or_else(|| goal_surface_point(scene, g, i), Ok)?;
        surfaces.push(s);
        goals.push(Vec3::new(s.x, s.y, s.z - body_min_z));
    }
    Ok((goals, surfaces))
}

/// Height of every voxel centre above the start, metres (grid z is up).
fn lift_field(grid: &Grid, start_z: f32) -> Vec<f32> {
    let slab = grid.dims[0] * grid.dims[1];
    let mut lift = vec![0f32; grid.len()];
    for (k, layer) in lift.chunks_mut(slab.max(1)).enumerate() {
        layer.fill(grid.center_in_grid([0, 0, k]).z - start_z);
    }
    lift
}

/// The grid around start and goals (grid frame): a horizontal margin (more for long
/// moves) plus the body's reach, the body's depth below and head room above.
fn workspace_grid(
    start: Vec3,
    goals: &[Vec3],
    (body_min, body_max): (Vec3, Vec3),
    resolution: u32,
    config: &WorldConfig,
    grid_from_scene: crate::math::Mat3,
) -> Grid {
    let mut lo = start;
    let mut hi = start;
    for g in goals {
        lo = lo.inf(g);
        hi = hi.sup(g);
    }
    let span = (hi - lo).xy().norm();
    let margin = config.margin_m.max(0.4 * span);
    let reach = body_max.sup(&(-body_min)).xy().norm();
    lo.x -= margin + reach;
    lo.y -= margin + reach;
    hi.x += margin + reach;
    hi.y += margin + reach;
    lo.z = lo.z + body_min.z - 0.06;
    hi.z += config.headroom_m + body_max.z;
    let extent = hi - lo;
    let cell = extent.max() / resolution.max(8) as f32;
    let dims = [
        ((extent.x / cell).ceil() as usize).max(2),
        ((extent.y / cell).ceil() as usize).max(2),
        ((extent.z / cell).ceil() as usize).max(2),
    ];
    Grid {
        dims,
        cell_m: cell,
        origin: lo,
        grid_from_scene,
    }
}

/// Flat voxel index of a point left out of the grid (or of a pixel that is no obstacle).
const NO_CELL: u32 = u32::MAX;

/// Where the point map's points go in the grid.
struct VoxelCells {
    /// Per pixel: the voxel of its obstacle point, [`NO_CELL`] for none.
    pixels: Vec<u32>,
    /// The extra points (grid frame) in the grid and their voxels.
    extra: Vec<(Vec3, u32)>,
}

/// The voxel of every kept point of the scene but the object's (and the other movable
/// things'), found in image bands over the cores (`rows_in_parallel`), and of the extra
/// points in the grid. Each side of the world marks its voxels from these in pixel order
/// (so nothing depends on the split).
fn voxel_cells(
    scene: &Scene,
    filtered: &FilteredPoints,
    roles: &[Role],
    body: &super::body::BodyPixels,
    object: u16,
    grid: &Grid,
) -> VoxelCells {
    let rot = grid.grid_from_scene;
    let mut pixels = vec![NO_CELL; scene.valid.len()];
    rows_in_parallel(&mut pixels, scene.width, |y, row| {
        let pixels = y * scene.width..(y + 1) * scene.width;
        let inputs = scene.valid[pixels.clone()]
            .iter()
            .zip(&scene.label_map[pixels.clone()])
            .zip(&roles[pixels.clone()])
            .zip(&filtered.status[pixels.clone()])
            .zip(&filtered.points[pixels]);
        for (out, ((((&valid, &label), &role), &status), point)) in row.iter_mut().zip(inputs) {
            // Without a branch: which pixels are kept has no pattern to predict.
            let kept = valid
                & (label != object)
                & (role != Role::ManipulableObject)
                & (status == PointStatus::Kept);
            let c = grid.flat_index_or(&(rot * vec3(*point)), NO_CELL);
            *out = if kept { c } else { NO_CELL };
        }
    });
    // The body's corrections: the trimmed pixels are the support's, the completed ones
    // the object's.
    for &i in &body.trimmed {
        pixels[i] = grid.flat_index_or(&(rot * vec3(filtered.points[i])), NO_CELL);
    }
    for &i in &body.completed {
        pixels[i] = NO_CELL;
    }
    let extra = scene
        .extra_points
        .iter()
        .map(|p| rot * vec3(*p))
        .map(|p| (p, grid.flat_index_or(&p, NO_CELL)))
        .filter(|&(_, c)| c != NO_CELL)
        .collect();
    VoxelCells { pixels, extra }
}

/// The voxels with obstacle points, objects solid down to their support below.
fn obstacle_voxels(
    grid: &Grid,
    cells: &VoxelCells,
    roles: &[Role],
    config: &WorldConfig,
) -> Vec<bool> {
    let n = grid.len();
    let mut occupied = vec![false; n];
    // Supports and targets (what the object is put on or in: a shelf board, a bowl) are
    // surfaces with space under them; background is far.
    let solid = |role: Role| {
        config.solidify_objects
            && !matches!(role, Role::SupportSurface | Role::Target | Role::Background)
    };
    let mut solid_column = vec![false; n];
    let mut slab = vec![false; n];
    for (&c, &role) in cells.pixels.iter().zip(roles) {
        if c != NO_CELL {
            occupied[c as usize] = true;
            solid_column[c as usize] |= solid(role);
            slab[c as usize] |= role == Role::SupportSurface;
        }
    }
    for &(_, c) in &cells.extra {
        occupied[c as usize] = true;
        solid_column[c as usize] |= solid(Role::Obstacle);
    }
    if config.solidify_objects {
        extrude_down(grid, &mut occupied, &solid_column);
    }
    let slab_cells = (config.support_thickness_m.max(0.0) / grid.cell_m).round() as usize;
    if slab_cells > 0 {
        extrude_down_by(grid, &mut occupied, &slab, slab_cells);
    }
    occupied
}

/// Fills `cells` voxels below each `seed` voxel (a support's seen top: its slab).
fn extrude_down_by(grid: &Grid, occ: &mut [bool], seed: &[bool], cells: usize) {
    let slab = grid.dims[0] * grid.dims[1];
    let nz = grid.dims[2];
    for k in (0..nz).rev() {
        for c in 0..slab {
            if !seed[k * slab + c] {
                continue;
            }
            for below in (k.saturating_sub(cells)..k).rev() {
                occ[below * slab + c] = true;
            }
        }
    }
}

/// Hazard risk per voxel (the largest of its points') and the hazard pixels (risk above
/// 0) in pixel order.
fn hazard_voxels(
    grid: &Grid,
    cells: &[u32],
    roles: &[Role],
    risks: &[f32],
) -> (Vec<f32>, Vec<u32>) {
    let mut risk = vec![0f32; grid.len()];
    let mut pixels = Vec::new();
    for (i, ((&c, &role), &r)) in cells.iter().zip(roles).zip(risks).enumerate() {
        if c != NO_CELL && role.is_hazard() && r > 0.0 {
            risk[c as usize] = risk[c as usize].max(r);
            pixels.push(i as u32);
        }
    }
    (risk, pixels)
}

/// The C-space windows of the body box, in cells per axis: centroid q is blocked by
/// obstacle voxel o when o − q ∈ [body_min (bottom raised by the contact tolerance),
/// body_max]. Conservative by a cell: obstacle points lie anywhere in their voxel and
/// the centroid anywhere in its own, so the body never overlaps more than the contact
/// tolerance.
fn body_windows(
    grid: &Grid,
    body_min: Vec3,
    body_max: Vec3,
    config: &WorldConfig,
) -> [(i64, i64); 3] {
    let tol = config.contact_tolerance_m.max(0.0);
    let dil_min = Vec3::new(body_min.x, body_min.y, (body_min.z + tol).min(0.0));
    let window = |a: usize| -> (i64, i64) {
        let lo = (dil_min[a] / grid.cell_m - 0.5).floor() as i64;
        let hi = (body_max[a] / grid.cell_m + 0.5).ceil() as i64;
        (lo, hi)
    };
    [window(0), window(1), window(2)]
}

/// Signed distance to the C-obstacles, metres: positive outside (to the nearest
/// occupied voxel's face), negative inside (to the nearest free one), 1000 when the grid
/// has no obstacle.
fn signed_obstacle_distance(grid: &Grid, occupied: &[bool], threads: usize) -> Vec<f32> {
    let to_other_side = edt_to_other_side(grid.dims, occupied, threads);
    let (cell, half) = (grid.cell_m, 0.5 * grid.cell_m);
    occupied
        .iter()
        .zip(&to_other_side)
        .map(|(&occ, &sq)| {
            // Selects rather than branches, so the loop is vectorised.
            let d = sq.sqrt() * cell - half;
            let outside = if sq.is_finite() { d } else { 1.0e3 };
            if occ { -d.max(0.0) } else { outside }
        })
        .collect()
}

/// Distance to the C-hazards (metres, ∞ without hazards) and the risk of the nearest one.
fn hazard_distance(grid: &Grid, hazard_c: &[f32], threads: usize) -> (Vec<f32>, Vec<f32>) {
    let n = grid.len();
    let site: Vec<bool> = hazard_c.iter().map(|&r| r > 0.0).collect();
    let Some(first) = hazard_c.iter().copied().find(|&r| r > 0.0) else {
        return (vec![f32::INFINITY; n], vec![0.0; n]);
    };
    // One risk everywhere (a single hazard, or several alike): the nearest hazard's risk
    // is that one wherever a hazard is reachable, and the feature transform is not needed.
    let uniform = hazard_c.iter().all(|&r| r <= 0.0 || r == first);
    let dt = edt(grid.dims, &site, !uniform, threads);
    let half = 0.5 * grid.cell_m;
    let d = dt
        .sq_dist
        .iter()
        .map(|&s| (s.sqrt() * grid.cell_m - half).max(0.0))
        .collect();
    let r = match dt.nearest {
        Some(nearest) => nearest
            .iter()
            .map(|&j| {
                if j == super::edt::NO_SITE {
                    0.0
                } else {
                    hazard_c[j as usize]
                }
            })
            .collect(),
        None => dt
            .sq_dist
            .iter()
            .map(|s| if s.is_finite() { first } else { 0.0 })
            .collect(),
    };
    (d, r)
}

/// Spreads each hazard voxel's risk up to `cells` voxels above it (the spill column).
fn extrude_up(grid: &Grid, risk: &mut [f32], cells: usize) {
    let [nx, ny, nz] = grid.dims;
    for j in 0..ny {
        for i in 0..nx {
            let mut carry = 0f32;
            let mut left = 0usize;
            for k in 0..nz {
                let idx = grid.index(i, j, k);
                if risk[idx] > 0.0 {
                    carry = carry.max(risk[idx]);
                    left = cells;
                } else if left > 0 {
                    risk[idx] = carry;
                    left -= 1;
                } else {
                    carry = 0.0;
                }
            }
        }
    }
}

/// Fills each column below a solid (object) voxel down to the next occupied voxel: the
/// columns side by side, a layer at a time from the top (contiguous, vectorised; column
/// by column, each step was a slab away).
fn extrude_down(grid: &Grid, occ: &mut [bool], solid: &[bool]) {
    let slab = grid.dims[0] * grid.dims[1];
    let mut filling = vec![false; slab];
    for (layer, solid) in occ.chunks_mut(slab).zip(solid.chunks(slab)).rev() {
        for ((f, o), &s) in filling.iter_mut().zip(layer).zip(solid) {
            // A solid voxel starts filling, an occupied one below it stops it.
            let fill = *f & !s & !*o;
            *f = s | (*f & !*o);
            *o |= fill;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn extrude_down_fills_each_column_from_a_solid_voxel_to_the_next_occupied_one() {
        let grid = Grid {
            dims: [5, 4, 9],
            cell_m: 0.1,
            origin: Vec3::zeros(),
            grid_from_scene: crate::math::Mat3::identity(),
        };
        // Column by column from the top, as the rule reads.
        let reference = |occ: &mut [bool], solid: &[bool]| {
            let [nx, ny, nz] = grid.dims;
            for j in 0..ny {
                for i in 0..nx {
                    let mut filling = false;
                    for k in (0..nz).rev() {
                        let idx = grid.index(i, j, k);
                        if solid[idx] {
                            filling = true;
                        } else if occ[idx] {
                            filling = false;
                        } else if filling {
                            occ[idx] = true;
                        }
                    }
                }
            }
        };
        let mut state = 0x0bad_5eed_u64;
        let mut coin = |percent: u64| {
            state = state
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1);
            (state >> 33) % 100 < percent
        };
        for (p_occ, p_solid) in [(5, 5), (20, 10), (40, 30), (70, 60), (0, 15)] {
            let mut occ: Vec<bool> = (0..grid.len()).map(|_| coin(p_occ)).collect();
            let solid: Vec<bool> = (0..grid.len()).map(|_| coin(p_solid)).collect();
            // Solid voxels are occupied ones (as the voxelisation marks them).
            for (o, &s) in occ.iter_mut().zip(&solid) {
                *o |= s;
            }
            let mut want = occ.clone();
            reference(&mut want, &solid);
            extrude_down(&grid, &mut occ, &solid);
            assert_eq!(occ, want, "occupied {p_occ} %, solid {p_solid} %");
        }
    }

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
