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
//!
//! The build, step by step ([`WorldState::build_with`]):
//! 1. the point-map filters and every pixel's role ([`super::roles`]); a large point map
//!    is first reduced to blocks of pixels ([`super::working_scene`], by the planner);
//! 2. the moved object's body and its support ([`super::body`]);
//! 3. the goals and the workspace grid around start and goals;
//! 4. where the points fall in the grid: obstacle and hazard voxels ([`super::voxels`]),
//!    with the space the camera does not see ([`super::unseen`]);
//! 5. the obstacle and hazard fields, side by side ([`super::fields`]).
//!
//! What overlaps the body at a position is named by [`super::blockers`].

use std::time::Instant;

use serde::Serialize;

use super::config::WorldConfig;
use super::error::WorldError;
use super::fields::{body_windows, hazard_side, obstacle_side};
use super::grid::Grid;
use super::point_buckets::PointBuckets;
use super::roles::{grow_hazards, resolve_pixel_roles_with};
use super::scene_points::{goal_surface_point, state_above};
use super::task::Task;
use super::voxels::{hazard_voxels, lift_field, obstacle_voxels, voxel_cells};
use super::working_scene::PixelBlocks;
use crate::math::{Vec3, vec3};
use crate::parallel::side_by_side;
use crate::scene::point_filter::{
    FilteredPoints, GeometryFilter, filter_object_with, filter_scene_geometry,
};
use crate::scene::{Annotation, PointStatus, Role, Scene};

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

/// What a world build did, counted (see `plan::work`): the same inputs give the same
/// counts on any machine.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct WorldWork {
    /// Pixels of the image the world was built from.
    pub pixels: u64,
    /// Obstacle (unseen included) and hazard voxels marked, before the C-space dilation.
    pub voxels_marked: u64,
    /// Grid cells the distance transforms computed (none for a transform kept from the
    /// previous world).
    pub transform_cells: u64,
    /// Obstacle and hazard points bucketed by voxel.
    pub points_bucketed: u64,
}

/// What a request resolved beyond its annotation, once, on the full-resolution scene:
/// its via-points' surface points (scene frame, [`super::via_surface_points`]; or why each
/// has none) and where a source video saw the object (its centroids along the track,
/// scene frame: the space its body took there was seen free, so none of it is unseen
/// space, whatever the first frame hides of it).
#[derive(Clone, Copy, Debug, Default)]
pub struct Resolved<'a> {
    pub via_points: &'a [Result<Vec3, String>],
    pub seen_at: &'a [Vec3],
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
    /// The object's centroid at each via-point (grid frame), or why that via-point has
    /// no surface point ([`WorldState::via_states`]).
    pub via_states_in_grid: Vec<Result<Vec3, String>>,
    /// The annotation's instruction as read for this world.
    pub task: Task,
    /// Body bounding box relative to the centroid, grid frame (min, max corners).
    pub body_min_in_grid: Vec3,
    pub body_max_in_grid: Vec3,
    /// Object points relative to the centroid, grid frame (for exact body checks).
    pub body_points_in_grid: Vec<Vec3>,
    /// Voxels with obstacle points (objects filled down to their support, supports as
    /// slabs) or unseen, before the C-space dilation.
    pub obstacle_voxels: Vec<bool>,
    /// How far each voxel lies behind the surface seen at its pixel, in thicknesses of
    /// its prior ([`super::unseen::Behind`]: up to 1 occupied, beyond it unknown; 0
    /// everywhere with `filters.unseen_occupied` off).
    pub behind: super::unseen::Behind,
    /// Configuration-space unknown: the body with its centroid here overlaps space
    /// beyond the thickness prior (what λ_unseen charges; never forbidden).
    pub unknown: Vec<bool>,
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
    pub work: WorldWork,
}

/// The label value of obstacle points from the scene's extra point cloud.
pub const EXTRA_POINT_LABEL: f32 = -1.0;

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
        let via_points = super::scene_points::via_surface_points(scene, annotation);
        let resolved = Resolved {
            via_points: &via_points,
            seen_at: &[],
        };
        Self::build_observed(scene, annotation, config, geometry, previous, resolved)
    }

    /// [`WorldState::build_with`] with what the request resolved beyond its annotation:
    /// its via-points' surface points and where a source video saw the object.
    pub fn build_observed(
        scene: &Scene,
        annotation: &Annotation,
        config: &WorldConfig,
        geometry: Option<&GeometryFilter>,
        previous: Option<&WorldState>,
        resolved: Resolved,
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
        let (filtered, roles, risks, body, task) =
            filtered_body(scene, annotation, &geometry, rot)?;
        let roles_ms = t_roles.elapsed().as_secs_f64() * 1e3;
        let (start, body_min, body_max) = (body.start, body.min, body.max);
        let (goals, goal_surfaces) = goal_states(scene, annotation, &filtered, rot, body_min.z)?;
        let via_states = via_states(resolved.via_points, annotation, &rot, body_min.z);
        let grid = workspace(&body, &goals, &via_states, annotation, config, rot);
        let t_voxels = Instant::now();
        let cells = voxel_cells(scene, &filtered, &roles, &body.pixels, object, &grid);
        let voxelize_ms = t_voxels.elapsed().as_secs_f64() * 1e3;
        let spill = spill_column_m(&task, config);
        let (core_min, core_max) = cspace_box(&body.points, body_min, body_max, config);
        let windows = body_windows(&grid, core_min, core_max, config);
        let reusable = |voxels: &[bool]| {
            previous.and_then(|p| p.obstacle_side_for(&grid, config, (body_min, body_max), voxels))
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
        let seen = Seen {
            scene,
            filtered: &filtered,
            roles: &roles,
            body: &body,
            object,
            seen_at: resolved.seen_at,
        };
        let ((obstacle, points_a), (hazard, points_b)) = world_sides(
            &sources,
            &cells,
            &seen,
            (annotation, config),
            (spill, windows),
            reusable,
            obstacle_points,
        );
        let obstacle_points = points_a.or(points_b).unwrap_or_else(|| sources.obstacles());
        let lift = lift_field(&grid, start.z);
        let work = WorldWork {
            pixels: (scene.width * scene.height) as u64,
            voxels_marked: obstacle.voxels.iter().filter(|&&v| v).count() as u64 + hazard.marked,
            // The obstacle side's transform unless kept, and the hazard side's.
            transform_cells: (!obstacle.reused as u64) * grid.len() as u64 + hazard.transform_cells,
            points_bucketed: (obstacle_points.len() + hazard.points.len()) as u64,
        };

        Ok(WorldState {
            grid,
            config: *config,
            object,
            start_in_grid: start,
            goals_in_grid: goals,
            via_states_in_grid: via_states,
            task,
            goal_surfaces_in_grid: goal_surfaces,
            body_min_in_grid: body_min,
            body_max_in_grid: body_max,
            body_points_in_grid: body.points,
            obstacle_voxels: obstacle.voxels,
            behind: obstacle.behind,
            unknown: obstacle.unknown,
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
            work,
        })
    }

    /// This world's obstacle side (occupancy and its distance transform) where it holds
    /// for a new build with the same grid, settings, body box and obstacle voxels.
    fn obstacle_side_for(
        &self,
        grid: &Grid,
        config: &WorldConfig,
        body: (Vec3, Vec3),
        obstacle_voxels: &[bool],
    ) -> Option<(&[bool], &[f32])> {
        let same = self.grid == *grid
            && self.config == *config
            && (self.body_min_in_grid, self.body_max_in_grid) == body
            && self.obstacle_voxels == obstacle_voxels;
        same.then_some((self.occupied.as_slice(), self.d_obs.as_slice()))
    }

    /// The object's centroid at each via-point (grid frame), or the first via-point
    /// without a surface point, by its index.
    pub fn via_states(&self) -> Result<Vec<Vec3>, WorldError> {
        (self.via_states_in_grid.iter().enumerate())
            .map(|(index, s)| s.clone().map_err(|why| WorldError::BadVia { index, why }))
            .collect()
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

    /// Whether the centroid at a grid-frame point is in free C-space (nearest voxel).
    pub fn is_free(&self, p_grid: &Vec3) -> bool {
        match self.grid.cell_of(p_grid) {
            Some(c) => !self.occupied[self.grid.index(c[0], c[1], c[2])],
            None => false,
        }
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
        Some(g) if g.serves(filters) => std::borrow::Cow::Borrowed(g),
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
fn spill_column_m(task: &Task, config: &WorldConfig) -> f32 {
    if task.carries_liquid {
        config.spill_column_m.max(0.0)
    } else {
        0.0
    }
}

/// The object's filters beside the instruction read and every pixel's role and risk (hazard masks grown by
/// `hazard_grow_px` onto kept neighbours at the same depth).
fn filter_and_roles(
    scene: &Scene,
    annotation: &Annotation,
    geometry: &GeometryFilter,
    object: u16,
) -> (FilteredPoints, Vec<Role>, Vec<f32>, Task) {
    let filters = &annotation.filters;
    // The object's filters and the pixels' roles do not depend on each other.
    let (filtered, ((mut roles, mut risks), task)) = side_by_side(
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
        || {
            let task = Task::read(scene, annotation);
            (
                resolve_pixel_roles_with(scene, annotation, &task.intent),
                task,
            )
        },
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
    (filtered, roles, risks, task)
}

/// The point-map filters, the roles, and the moved object's body (grid frame): what
/// its mask held of the support is the support.
fn filtered_body(
    scene: &Scene,
    annotation: &Annotation,
    geometry: &GeometryFilter,
    rot: crate::math::Mat3,
) -> Result<(FilteredPoints, Vec<Role>, Vec<f32>, ObjectBody, Task), WorldError> {
    let object = annotation.object.ok_or(WorldError::NoObject)?;
    let (filtered, mut roles, risks, task) = filter_and_roles(scene, annotation, geometry, object);
    let body = ObjectBody::of(scene, &filtered, object, rot, &annotation.filters)?;
    for &i in &body.pixels.trimmed {
        roles[i] = Role::SupportSurface;
    }
    Ok((filtered, roles, risks, body, task))
}

/// The object's centroid (grid frame) at each via-point whose surface point resolved,
/// or why one did not.
fn via_states(
    via_points: &[Result<Vec3, String>],
    annotation: &Annotation,
    rot: &crate::math::Mat3,
    body_min_z: f32,
) -> Vec<Result<Vec3, String>> {
    (via_points.iter().zip(&annotation.via_points))
        .map(|(p, via)| (p.clone()).map(|p| state_above(&p, via.height_m, rot, body_min_z)))
        .collect()
}

/// The workspace's grid: around the start, the goals and the via-points that resolve
/// (one that does not is the planner's error to report, not the world's).
fn workspace(
    body: &ObjectBody,
    goals: &[Vec3],
    via_states: &[Result<Vec3, String>],
    annotation: &Annotation,
    config: &WorldConfig,
    rot: crate::math::Mat3,
) -> Grid {
    let mut extent = goals.to_vec();
    extent.extend(via_states.iter().flatten());
    workspace_grid(
        body.start,
        &extent,
        (body.min, body.max),
        annotation.weights.resolution,
        config,
        rot,
    )
}

/// The obstacle side and the hazard side of the world, side by side, with the obstacle
/// points bucketed by whichever is done first.
///
/// The two sides are independent: one runs beside the other, each marking its own
/// voxels, each transform on every core, its threads claiming slabs as they go (a fixed
/// half of the slabs per thread made the two sides wait for each other: half the cores
/// per side was 12.0 → 10.1 ms on the teaser, 2 cores; claimed slabs on every core
/// 12.6 → 12.0 ms rebuild over 9 scenes at 640×480). The unseen
/// space needs only the seen surfaces, not the obstacle voxels: the hazard side computes
/// it first and hands it over while the obstacle side marks its voxels and buckets the
/// obstacle points (the obstacle side, with its signed distance, is the longer: 7.4 →
/// 6.2 ms on the teaser at 640×480). Where the obstacle side found the unseen space
/// ready, the obstacle points are bucketed by whichever side is done first (hazards with
/// several risks need the feature transform): the same points whichever thread buckets
/// them.
fn world_sides<'p>(
    sources: &PointSources,
    cells: &super::voxels::VoxelCells,
    seen: &Seen,
    (annotation, config): (&Annotation, &WorldConfig),
    (spill, windows): (f32, [(i64, i64); 3]),
    reusable: impl FnOnce(&[bool]) -> Option<(&'p [bool], &'p [f32])>,
    obstacle_points: impl FnOnce() -> PointBuckets + Send,
) -> (
    (super::fields::ObstacleSide, Option<PointBuckets>),
    (super::fields::HazardSide, Option<PointBuckets>),
) {
    let grid = sources.grid;
    let threads = crate::parallel::cores();
    let hazards = hazard_voxels(grid, &cells.pixels, seen.roles, sources.risks);
    let spare = std::sync::Mutex::new(Some(obstacle_points));
    let spare_work = || spare.lock().ok().and_then(|mut s| s.take()).map(|f| f());
    let (unseen_done, unseen) = std::sync::mpsc::sync_channel(1);
    let unseen_here = || unseen_space(seen, &annotation.filters, config, grid);
    side_by_side(
        || {
            let mut points = None;
            let voxels = || {
                let voxels = obstacle_voxels(grid, cells, seen.roles, config);
                // The other side sends it (or, had it failed, this one computes it); the
                // obstacle points are bucketed while it is on its way.
                let behind = unseen.try_recv().or_else(|_| {
                    points = spare_work();
                    unseen.recv()
                });
                with_unseen(voxels, behind.unwrap_or_else(|_| unseen_here()))
            };
            let side = obstacle_side(grid, voxels, windows, reusable, threads);
            (side, points.or_else(spare_work))
        },
        || {
            let _ = unseen_done.send(unseen_here());
            let voxels = || hazards;
            let points = |pixels: &[u32]| sources.hazards(pixels);
            let side = hazard_side(grid, voxels, points, spill, windows, threads);
            (side, spare_work())
        },
    )
}

/// The obstacle voxels ([`obstacle_voxels`]) with the unseen ones the thickness prior
/// occupies (`behind`, [`unseen_space`]), and how far behind what is seen every voxel
/// lies.
fn with_unseen(
    mut voxels: Vec<bool>,
    behind: super::unseen::Behind,
) -> (Vec<bool>, super::unseen::Behind) {
    for (i, v) in voxels.iter_mut().enumerate() {
        *v |= behind.occupied(i, 1.0);
    }
    (voxels, behind)
}

/// What the first frame saw around the moved object: its point map as filtered, the
/// roles, the object's body and where a source video saw it.
struct Seen<'a> {
    scene: &'a Scene,
    filtered: &'a FilteredPoints,
    roles: &'a [crate::scene::Role],
    body: &'a ObjectBody,
    object: u16,
    seen_at: &'a [Vec3],
}

/// How far each voxel lies behind what the first frame sees ([`super::unseen`]; nothing
/// where the `filters` leave unseen space free): but around the moved object at rest, as
/// far as a start may be repaired (what it hides of its surroundings is where it stands),
/// and along where it was seen, as far (the track's noise, its bottom as the world sees
/// it) as around its start.
fn unseen_space(
    seen: &Seen,
    filters: &crate::scene::PointFilters,
    config: &WorldConfig,
    grid: &Grid,
) -> super::unseen::Behind {
    if !filters.unseen_occupied {
        return super::unseen::Behind(vec![0.0; grid.len()]);
    }
    let Seen {
        scene,
        body,
        object,
        ..
    } = *seen;
    let surfaces = super::unseen::seen_surfaces(
        scene,
        seen.filtered,
        seen.roles,
        &body.pixels,
        object,
        config.support_thickness_m,
    );
    let mut behind = super::unseen::behind_surfaces(grid, scene, &surfaces);
    let repair = filters.repair_radius_m.max(0.0);
    let reach = Vec3::repeat((2.0 * grid.cell_m).max(repair));
    let (lo, hi) = (body.start + body.min - reach, body.start + body.max + reach);
    behind.clear_box(grid, &lo, &hi);
    let rot = grid.grid_from_scene;
    for w in seen
        .seen_at
        .windows(2)
        .chain((seen.seen_at.len() == 1).then_some(seen.seen_at))
    {
        let (a, b) = (rot * w[0], rot * w[w.len() - 1]);
        let lo = a.inf(&b) + body.min - reach;
        let hi = a.sup(&b) + body.max + reach;
        behind.clear_box(grid, &lo, &hi);
    }
    behind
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
        filters: &crate::scene::PointFilters,
    ) -> Result<Self, WorldError> {
        let pixels = super::body::body_pixels(scene, filtered, object, grid_from_scene, filters);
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

/// The box the C-space is dilated by: the body's, or with [`WorldConfig::turned_body`] the
/// part of it along the ground that the turned body's box also covers (the outline the
/// object keeps through a turn about up; its full height either way).
fn cspace_box(points: &[Vec3], min: Vec3, max: Vec3, config: &WorldConfig) -> (Vec3, Vec3) {
    let Some(rows) = config.turned_body else {
        return (min, max);
    };
    let r = crate::math::Mat3::from_fn(|i, j| rows[i][j]);
    let (mut tmin, mut tmax) = (Vec3::repeat(f32::INFINITY), Vec3::repeat(f32::NEG_INFINITY));
    for p in points {
        let q = r * p;
        tmin = tmin.inf(&q);
        tmax = tmax.sup(&q);
    }
    let (mut cmin, mut cmax) = (min, max);
    for k in 0..2 {
        cmin[k] = min[k].max(tmin[k]);
        cmax[k] = max[k].min(tmax[k]).max(cmin[k] + 1e-3);
    }
    (cmin, cmax)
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
        let p = smoothed.map_or_else(|| goal_surface_point(scene, g, i), Ok)?;
        surfaces.push(grid_from_scene * p);
        goals.push(state_above(&p, 0.0, &grid_from_scene, body_min_z));
    }
    Ok((goals, surfaces))
}

/// The grid around start and goals (grid frame): a horizontal margin (more for long
/// moves) plus the body's reach, the body's depth below and head room above, on the
/// lattice of [`on_cell_ladder`].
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
    let pad = ((margin + reach) / PAD_STEP_M).ceil() * PAD_STEP_M;
    lo.x -= pad;
    lo.y -= pad;
    hi.x += pad;
    hi.y += pad;
    lo.z = lo.z + body_min.z - 0.06;
    hi.z += config.headroom_m + body_max.z;
    let cell = on_cell_ladder((hi - lo).max() / resolution.max(8) as f32);
    let origin = lo.map(|v| (v / cell).floor() * cell);
    let dims = [0, 1, 2].map(|a| (((hi[a] - origin[a]) / cell).ceil() as usize).max(2));
    Grid {
        dims,
        cell_m: cell,
        origin,
        grid_from_scene,
    }
}

/// The ratio between neighbouring cell sizes of [`on_cell_ladder`].
const CELL_LADDER: f32 = 1.05;

/// The step the horizontal margin around start and goals is rounded up to, metres.
const PAD_STEP_M: f32 = 0.05;

/// The smallest cell size of the ladder 1 mm · 1.05ᵏ that is at least `cell`.
///
/// With [`PAD_STEP_M`] and the corner on a multiple of the cell, a grid is a piece of one
/// lattice of the grid frame, the same for two estimates of one scene a little apart —
/// the same frame at another image size (its body a few millimetres wider, its start a
/// millimetre off), a point map with a fraction of a millimetre of other noise: they
/// voxelise alike wherever their surfaces agree. A grid fitted to each estimate's own
/// bounds moved every voxel boundary by a fraction of a cell and a horizontal board's
/// voxels from one layer to the next: the 12 MP copies of the bundled scenes planned up
/// to 5 cm from the frame's own plan (`tests/image_sizes.rs`).
fn on_cell_ladder(cell: f32) -> f32 {
    const RUNG_M: f32 = 1e-3;
    // A rung's own size rounds to itself despite the logarithm's last bits.
    let rungs = ((cell / RUNG_M).ln() / CELL_LADDER.ln() - 1e-4).ceil();
    RUNG_M * CELL_LADDER.powf(rungs)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_cell_ladder_rounds_up_to_its_rungs() {
        for cell in [0.004f32, 0.0146, 0.0147, 0.0169, 0.025, 0.2] {
            let c = on_cell_ladder(cell);
            assert!(c >= cell * 0.9999 && c < cell * CELL_LADDER, "{cell} → {c}");
            assert_eq!(on_cell_ladder(c), c, "a rung is its own rung");
        }
        assert_eq!(on_cell_ladder(0.0150), on_cell_ladder(0.0152));
    }

    /// Two estimates of one scene a little apart — the start 1.5 mm off, the body 3 mm
    /// wider — give grids of one lattice: the same cell, voxel boundaries that coincide.
    #[test]
    fn near_estimates_of_a_scene_share_a_lattice() {
        let config = WorldConfig::default();
        let up = crate::math::Mat3::identity();
        let body = (Vec3::new(-0.04, -0.03, -0.05), Vec3::new(0.04, 0.03, 0.05));
        let wider = (
            body.0 - Vec3::new(0.003, 0.003, 0.0),
            body.1 + Vec3::new(0.003, 0.0, 0.0),
        );
        let goal = [Vec3::new(0.61, 0.23, 0.02)];
        let a = workspace_grid(Vec3::new(-0.3, 0.1, 0.0), &goal, body, 96, &config, up);
        let b = workspace_grid(
            Vec3::new(-0.3015, 0.1009, 0.0004),
            &goal,
            wider,
            96,
            &config,
            up,
        );
        assert_eq!(a.cell_m, b.cell_m);
        for k in 0..3 {
            let shift = (a.origin[k] - b.origin[k]) / a.cell_m;
            assert!(
                (shift - shift.round()).abs() < 1e-3,
                "axis {k}: {shift} cells"
            );
        }
        assert!(a.dims.iter().all(|&d| d <= 97), "{:?}", a.dims);
    }
}
