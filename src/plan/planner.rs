//! The planning stage end to end (§4.4, Eq. 8): world → cost fields → A* seed → refined
//! curve γ* → frame trajectory τ*, with metrics. [`Planner`] caches the world (grid and
//! distance transforms) between requests, so a λ change re-plans without rebuilding it.

use std::sync::Arc;
use std::time::Instant;

use super::astar::AStar;
use super::cube_minima::CubeMinima;
use super::heuristic::GoalRegion;
use super::instruction_notes::unseen_phrases;
use super::metrics::{self};
use super::orientation;
use super::outcome::{NoPlan, PlanOutcome};
use super::plan_file::{self, PLAN_VERSION, Plan, PlanStatus, PlanTiming, TurnReport};
use super::refine::{self, RefineSettings};
use super::resting;
use super::risk::{self, PerceptionModel, Risk};
use super::route_sketch;
use super::seed_search::{refine_seed, search_ends, seed_polyline};
use super::time_law::{DAS_FRAMES, resample_in_time};
use super::variant::Variant;
use super::via_points::{ViaPassage, seed_through, via_distances, via_targets};
use super::weights::Weights;
use super::work::{self, WorkCounters};
use crate::math::Vec3;
use crate::plan::CostField;
use crate::scene::point_filter::{GeometryFilter, filter_scene_geometry};
use crate::scene::{Annotation, Goal, HazardStroke, LabelOverride, Scene};
use crate::world::working_scene::{WorkingScene, block_for_size, block_for_voxels};
use crate::world::{WorldConfig, WorldError, WorldState};

/// The finest grid [`Planner::plan_in_world`] retries on when the grid's conservatism
/// alone blocks a plan (a 192³ world builds in about 0.1 s).
pub const FINEST_RETRY_RESOLUTION: u32 = 192;

/// What to plan.
#[derive(Clone, Debug, PartialEq)]
pub struct PlanRequest {
    /// Object, goals, roles, paint and weights.
    pub annotation: Annotation,
    pub variant: Variant,
    /// Which goal of the annotation.
    pub goal_index: usize,
    /// Number of frame positions (49 for DaS).
    pub frames: usize,
    pub world: WorldConfig,
    pub refine: RefineSettings,
    /// Where the object was seen (centroids, scene frame: a source video's object along
    /// its track): the space its body took there is not unseen
    /// ([`WorldState::build_observed`]).
    pub seen_at: Vec<Vec3>,
    /// The perception model whose sampled worlds estimate the plan's violation
    /// probability after it is made (`plan::risk`); `None`: not estimated (what the
    /// editor's live re-plan asks: it estimates off its UI thread afterwards). The
    /// `robust` variant estimates with this model, or the default one.
    pub risk: Option<PerceptionModel>,
}

impl PlanRequest {
    /// A request for the annotation's first goal with default settings.
    pub fn new(annotation: Annotation) -> Self {
        Self {
            annotation,
            variant: Variant::Full,
            goal_index: 0,
            frames: DAS_FRAMES,
            world: WorldConfig::default(),
            refine: RefineSettings::default(),
            seen_at: Vec::new(),
            risk: None,
        }
    }

    /// A request for `variant` and goal `goal_index` (clamped to the annotation's goals)
    /// with default settings: what the editor, sweeps, batches and the CLI plan.
    pub fn for_goal(annotation: Annotation, variant: Variant, goal_index: usize) -> Self {
        let goal_index = goal_index.min(annotation.goals.len().saturating_sub(1));
        Self {
            variant,
            goal_index,
            ..Self::new(annotation)
        }
    }
}

/// What decides the world: everything but the λ weights.
#[derive(Clone, Debug, PartialEq)]
struct WorldKey {
    object: Option<u16>,
    goals: Vec<Goal>,
    /// The via-points as surface points and heights, or why each has none (they widen
    /// the workspace).
    vias: Vec<Result<[f32; 4], String>>,
    instruction: String,
    overrides: std::collections::BTreeMap<u16, LabelOverride>,
    strokes: Vec<HazardStroke>,
    filters: crate::scene::PointFilters,
    /// Voxels along the longest side (`weights.resolution`, the one weight that is not a λ).
    resolution: u32,
    config: WorldConfig,
    seen_at: Vec<[f32; 3]>,
}

impl WorldKey {
    fn of(req: &PlanRequest) -> Self {
        let a = &req.annotation;
        Self {
            object: a.object,
            goals: a.goals.clone(),
            vias: Vec::new(),
            instruction: a.instruction.clone(),
            overrides: a.label_overrides.clone(),
            strokes: a.hazard_strokes.clone(),
            filters: a.filters,
            resolution: a.weights.resolution,
            config: req.world,
            seen_at: req.seen_at.iter().map(|p| [p.x, p.y, p.z]).collect(),
        }
    }
}

/// Which point map a cache belongs to: its folder, size and a sample of its points
/// (cheap, and a reloaded or edited map of the same folder differs in the sample).
#[derive(Clone, Debug, PartialEq)]
struct SceneFingerprint {
    dir: std::path::PathBuf,
    size: (usize, usize),
    sample: Vec<u32>,
}

impl SceneFingerprint {
    fn of(scene: &Scene) -> Self {
        let n = scene.points.len();
        let step = (n / 257).max(1);
        let sample = (0..n)
            .step_by(step)
            .flat_map(|i| {
                let p = scene.points[i];
                [
                    p[0].to_bits()
                        ^ p[1].to_bits().rotate_left(11)
                        ^ p[2].to_bits().rotate_left(22),
                    scene.valid[i] as u32,
                ]
            })
            .collect();
        Self {
            dir: scene.dir.clone(),
            size: (scene.width, scene.height),
            sample,
        }
    }
}

/// The planner with its caches (world and search buffers).
#[derive(Default)]
pub struct Planner {
    world: Option<(WorldKey, Arc<WorldState>)>,
    safety: Option<crate::world::safety_fields::SafetyFields>,
    /// Their penalty minima per coarse cube (for the seed's coarse bound).
    cube_minima: Option<Arc<CubeMinima>>,
    /// The last plan's cost field, re-evaluated in place on the next plan.
    field: Option<Arc<CostField>>,
    /// The object's hull for the metrics, with the body points it was made from: kept
    /// across world rebuilds that leave the body as it was (a goal click, a hazard
    /// stroke).
    body: Option<(BodyKey, metrics::Body)>,
    /// The object-independent point-map filtering of the last scene (of its blocks where
    /// the world is built from blocks), with what it was made from: reused by every world
    /// rebuild of that scene (goal click, paint).
    geometry: Option<(WorkingKey, Arc<GeometryFilter>)>,
    /// The last large scene in blocks ([`WorkingScene`]), with what it was made from.
    working: Option<(WorkingKey, Arc<WorkingScene>)>,
    /// Search buffers: the seed's, and its helper's (the coarse-bound try beside it).
    astar: Option<[AStar; 2]>,
    /// The cached world's goals, each with its resting pose where one is free
    /// ([`Planner::resting_poses`]).
    resting_goals: Option<Vec<(Vec3, Option<Vec3>)>>,
    /// What the last [`Planner::plan_in_world`] call did, counted.
    work: WorkCounters,
    /// The last scene's measured depth noise (for the risk estimate).
    noise: Option<(SceneFingerprint, risk::FrameNoise)>,
}

/// The hull kept in `slot` where it is `world`'s body's, else made for it and kept.
fn body_for<'a>(
    slot: &'a mut Option<(BodyKey, metrics::Body)>,
    world: &WorldState,
) -> &'a metrics::Body {
    if slot.as_ref().is_some_and(|(key, _)| !key.fits(world)) {
        *slot = None;
    }
    &slot
        .get_or_insert_with(|| (BodyKey::of(world), metrics::Body::new(world)))
        .1
}

/// What a [`metrics::Body`] is made from: the object's points and box relative to its
/// centroid (grid frame).
#[derive(Clone, Debug, PartialEq)]
struct BodyKey {
    points: Vec<Vec3>,
    min: Vec3,
    max: Vec3,
}

impl BodyKey {
    fn of(world: &WorldState) -> Self {
        Self {
            points: world.body_points_in_grid.clone(),
            min: world.body_min_in_grid,
            max: world.body_max_in_grid,
        }
    }

    fn fits(&self, world: &WorldState) -> bool {
        self.min == world.body_min_in_grid
            && self.max == world.body_max_in_grid
            && self.points == world.body_points_in_grid
    }
}

/// What a [`WorkingScene`] is made from, and so the filtering of its pixels.
#[derive(Clone, Debug, PartialEq)]
struct WorkingKey {
    print: SceneFingerprint,
    /// [`labels_hash`] of the label map, which picks each block's pixel (0 for the scene
    /// itself: its filtering does not read the labels).
    labels: u64,
    block: usize,
}

/// A hash of a label map that changes with any edit of it: multiply-rotate over 64-bit
/// words in four independent lanes (about a millisecond at 12 megapixels, where one
/// dependent chain, or hashing byte by byte, takes several).
fn labels_hash(labels: &[u16]) -> u64 {
    const K: u64 = 0x9E37_79B9_7F4A_7C15;
    let mix = |h: u64, w: u64| (h ^ w).wrapping_mul(K).rotate_left(29);
    let word =
        |c: &[u16]| c[0] as u64 | (c[1] as u64) << 16 | (c[2] as u64) << 32 | (c[3] as u64) << 48;
    let mut lanes = [labels.len() as u64, 1, 2, 3];
    let mut chunks = labels.chunks_exact(16);
    for c in &mut chunks {
        for (k, lane) in lanes.iter_mut().enumerate() {
            *lane = mix(*lane, word(&c[4 * k..4 * k + 4]));
        }
    }
    let mut h = lanes.iter().fold(0, |h, &l| mix(h, l));
    for &l in chunks.remainder() {
        h = mix(h, l as u64);
    }
    h
}

fn arr(v: &Vec3) -> [f32; 3] {
    [v.x, v.y, v.z]
}

impl Planner {
    /// A planner with empty caches.
    pub fn new() -> Self {
        Self::default()
    }

    /// The cached world, if one was built.
    pub fn world(&self) -> Option<&Arc<WorldState>> {
        self.world.as_ref().map(|(_, w)| w)
    }

    /// The cost field of the last plan.
    pub fn field(&self) -> Option<&Arc<CostField>> {
        self.field.as_ref()
    }

    /// What the last plan did, counted ([`WorkCounters`]): its world builds, fields,
    /// seed search and refinement, over every grid and turn it tried.
    pub fn work(&self) -> WorkCounters {
        self.work
    }

    /// Builds (or reuses) the world for `req`. Returns it and the build time (0 if cached).
    pub fn world_for(
        &mut self,
        scene: &Scene,
        req: &PlanRequest,
    ) -> Result<(Arc<WorldState>, f64), WorldError> {
        // Via-points are resolved once, on the full-resolution scene (the world of a large
        // scene is built from blocks of pixels), for the world to carry.
        let via_points = crate::world::via_surface_points(scene, &req.annotation);
        let resolved = crate::world::Resolved {
            via_points: &via_points,
            seen_at: &req.seen_at,
        };
        let mut key = WorldKey::of(req);
        key.vias = (via_points.iter().zip(&req.annotation.via_points))
            .map(|(p, v)| p.clone().map(|p| [p.x, p.y, p.z, v.height_m]))
            .collect();
        if let Some((k, w)) = &self.world
            && *k == key
        {
            return Ok((w.clone(), 0.0));
        }
        let t = Instant::now();
        let print = SceneFingerprint::of(scene);
        let filters = &req.annotation.filters;
        let previous = self.world.as_ref().map(|(_, w)| w.clone());
        let previous = previous.as_deref();
        let mut block = block_for_size(scene.width, scene.height, key.config.working_pixels);
        let w = loop {
            if block == 1 {
                let itself = WorkingKey {
                    print: print.clone(),
                    labels: 0,
                    block,
                };
                let geometry = self.geometry_for(scene, itself, filters);
                let w = WorldState::build_observed(
                    scene,
                    &req.annotation,
                    &key.config,
                    Some(&geometry),
                    previous,
                    resolved,
                )?;
                self.work.add(&work::of_world(&w.work));
                break w;
            }
            let (working, working_key) = self.working_for(scene, &print, block);
            let geometry = self.geometry_for(&working.scene, working_key, filters);
            let annotation = working.annotation(scene, &geometry, &req.annotation)?;
            let mut w = WorldState::build_observed(
                &working.scene,
                &annotation,
                &key.config,
                Some(&geometry),
                previous,
                resolved,
            )?;
            self.work.add(&work::of_world(&w.work));
            // Blocks must stay within half a voxel; a fine grid wants smaller ones.
            let fits = block_for_voxels(scene, block, w.grid.cell_m);
            if fits < block {
                block = fits;
                continue;
            }
            w.blocks = working.blocks;
            break w;
        };
        let w = Arc::new(w);
        let ms = t.elapsed().as_secs_f64() * 1e3;
        self.world = Some((key, w.clone()));
        self.safety = None;
        self.cube_minima = None;
        self.resting_goals = None;
        Ok((w, ms))
    }

    /// The world for `req` built again (the cached one forgotten), reusing the point-map
    /// filtering and the blocks of a large scene: what a goal click or a hazard stroke
    /// costs. Returns it and the build time.
    pub fn rebuild_world(
        &mut self,
        scene: &Scene,
        req: &PlanRequest,
    ) -> Result<(Arc<WorldState>, f64), WorldError> {
        self.world = None;
        self.world_for(scene, req)
    }

    /// The blocks of `scene` at `block` (cached per scene, labels and block), with their
    /// key.
    fn working_for(
        &mut self,
        scene: &Scene,
        print: &SceneFingerprint,
        block: usize,
    ) -> (Arc<WorkingScene>, WorkingKey) {
        let key = WorkingKey {
            print: print.clone(),
            labels: labels_hash(&scene.label_map),
            block,
        };
        if let Some((k, w)) = &self.working
            && *k == key
        {
            return (w.clone(), key);
        }
        let w = Arc::new(WorkingScene::of(scene, block));
        self.working = Some((key.clone(), w.clone()));
        (w, key)
    }

    /// The object-independent point-map filtering of `scene` (the scene itself, or its
    /// blocks, as `key` says), cached per key and setting: every world rebuild of that
    /// scene reuses it.
    fn geometry_for(
        &mut self,
        scene: &Scene,
        key: WorkingKey,
        filters: &crate::scene::PointFilters,
    ) -> Arc<GeometryFilter> {
        match &self.geometry {
            Some((k, g)) if *k == key && g.serves(filters) => g.clone(),
            _ => {
                let g = Arc::new(filter_scene_geometry(
                    &scene.points,
                    &scene.valid,
                    scene.width,
                    scene.height,
                    filters,
                ));
                self.geometry = Some((key, g.clone()));
                g
            }
        }
    }

    /// Plans `req` on `scene`.
    pub fn plan(&mut self, scene: &Scene, req: &PlanRequest) -> Result<PlanOutcome, WorldError> {
        Ok(match self.plan_in_world(scene, req)? {
            InWorld::Planned(planned) => PlanOutcome::Planned(planned.plan),
            InWorld::NoPlan(why) => PlanOutcome::NoPlan(why),
        })
    }

    /// [`Planner::plan`] with the world and cost field the plan was made in (what the
    /// editor shows and what the video editor refines in).
    ///
    /// Where only the grid's one-voxel conservatism blocks the start or the goal (no
    /// point overlaps the body: a vase into a gap 1.5 times its width), or the goal is out
    /// of reach (the margin closes a narrow way to it), it plans again on grids 1.5 and 2
    /// times finer (at most [`FINEST_RETRY_RESOLUTION`]) and says so. A finer grid's plan
    /// is taken only when it does better: it plans where the first could not, or reaches
    /// the goal where the first ended short.
    pub fn plan_in_world(
        &mut self,
        scene: &Scene,
        req: &PlanRequest,
    ) -> Result<InWorld, WorldError> {
        // The bounds that keep a plan's work in proportion (via-points, text lengths)
        // hold for every caller, not only for files read.
        req.annotation.validate()?;
        self.work = WorkCounters::default();
        if req.variant == Variant::Robust {
            return self.plan_robust(scene, req);
        }
        let mut result = self.plan_as_asked(scene, req)?;
        if let (Some(model), InWorld::Planned(planned)) = (&req.risk, &mut result) {
            let t = Instant::now();
            planned.plan.risk = Some(self.risk_of(scene, planned, model));
            planned.plan.timing_ms.risk_ms = t.elapsed().as_secs_f64() * 1e3;
        }
        Ok(result)
    }

    /// P(violation) of `planned`'s motion under `model` ([`super::risk`]), with this
    /// planner's hull of the body and the scene's measured depth noise.
    pub fn risk_of(
        &mut self,
        scene: &Scene,
        planned: &PlannedInWorld,
        model: &PerceptionModel,
    ) -> Risk {
        let print = SceneFingerprint::of(scene);
        let noise = match &self.noise {
            Some((p, n)) if *p == print => *n,
            _ => {
                let n = risk::FrameNoise::of(scene);
                self.noise = Some((print, n));
                n
            }
        };
        let world = &planned.world;
        let body = body_for(&mut self.body, world);
        super::risk_of_plan::of_plan_with(world, body, &planned.plan, &noise, model)
    }

    /// [`Planner::plan_in_world`] for the variant as asked, without the risk estimate.
    pub(super) fn plan_as_asked(
        &mut self,
        scene: &Scene,
        req: &PlanRequest,
    ) -> Result<InWorld, WorldError> {
        let first = self.plan_on_finer_grids(scene, req)?;
        let result = match self.fits_only_turned(scene, req) {
            Some((turned, blockers)) => match self.plan_on_finer_grids(scene, &turned)? {
                Ok(mut planned)
                    if planned.plan.status == PlanStatus::Reached
                        && !planned.plan.metrics.violation =>
                {
                    planned.plan.notes.push(format!(
                        "the object fits its goal only turned ({blockers} overlap it there as it \
                         stands): the path was searched for the outline it keeps through the turn"
                    ));
                    Ok(planned)
                }
                _ => first,
            },
            None => first,
        };
        Ok(match result {
            Ok(planned) => InWorld::Planned(planned),
            Err(why) => InWorld::NoPlan(why),
        })
    }

    /// The request again with the C-space of the turned object's outline
    /// ([`WorldConfig::turned_body`]), and what overlaps the object at its goal, when it
    /// fits there only turned: a goal rotation is asked for, points of the scene overlap
    /// the body at the goal as it stands, and none lies deeper than the contact tolerance
    /// in the turned body (a box turned to fit a shelf).
    fn fits_only_turned(&self, scene: &Scene, req: &PlanRequest) -> Option<(PlanRequest, String)> {
        if req.world.turned_body.is_some() {
            return None;
        }
        let rotation = req.annotation.goal_rotation.filter(|r| !r.is_identity())?;
        let world = self.world()?;
        let goal = *world.goals_in_grid.get(req.goal_index)?;
        let blockers = world.blockers_at(scene, &goal);
        if blockers.is_empty() {
            return None;
        }
        let turned = orientation::goal_in_grid(world, &rotation);
        // The planner's hull, where it is this world's body's.
        let fresh;
        let body = match &self.body {
            Some((key, b)) if key.fits(world) => b,
            _ => {
                fresh = metrics::Body::new(world);
                &fresh
            }
        };
        let (depth, _) = body.check_posed(world, &goal, Some(&turned), f32::INFINITY);
        if depth > world.config.contact_tolerance_m {
            return None;
        }
        let mut retry = req.clone();
        retry.world.turned_body = Some(plan_file::rows(&turned));
        Some((retry, crate::world::Blocker::describe(&blockers)))
    }

    /// [`Planner::plan_in_world`]'s grid retries.
    fn plan_on_finer_grids(
        &mut self,
        scene: &Scene,
        req: &PlanRequest,
    ) -> Result<Result<PlannedInWorld, NoPlan>, WorldError> {
        let first = self.plan_on_grid(scene, req)?;
        let base = req.annotation.weights.resolution;
        let why = match &first {
            Err(why) if why.grid_only() => match why {
                NoPlan::StartInObstacle { .. } => "left no room for the object at its start",
                _ => "left no room for the object at the goal",
            },
            Ok(planned) if planned.plan.status == PlanStatus::Closest => {
                "closed the way to the goal"
            }
            _ => return Ok(first),
        };
        let short_of_goal = first.is_ok();
        let mut finer = req.clone();
        for factor in [1.5f32, 2.0] {
            let r = ((base as f32 * factor).round() as u32).min(FINEST_RETRY_RESOLUTION);
            if r <= finer.annotation.weights.resolution {
                break;
            }
            finer.annotation.weights.resolution = r;
            match self.plan_on_grid(scene, &finer)? {
                Ok(planned) if short_of_goal && planned.plan.status == PlanStatus::Closest => {
                    continue;
                }
                Ok(mut planned) => {
                    planned.plan.notes.push(format!(
                        "planned on a {r}³ grid: at {base}³ the grid's one-voxel margin {why}"
                    ));
                    return Ok(Ok(planned));
                }
                Err(why) if why.grid_only() || short_of_goal => continue,
                Err(why) => return Ok(Err(why)),
            }
        }
        Ok(first)
    }

    /// One plan on the grid `req` asks for.
    fn plan_on_grid(
        &mut self,
        scene: &Scene,
        req: &PlanRequest,
    ) -> Result<Result<PlannedInWorld, NoPlan>, WorldError> {
        let t_total = Instant::now();
        let (world, world_ms) = self.world_for(scene, req)?;
        let Some(goal) = self.resting_goal(&world, req.goal_index) else {
            return Err(WorldError::BadGoal {
                index: req.goal_index,
                why: "no such goal".into(),
            });
        };
        let weights = req.variant.apply(&req.annotation.weights);
        let ask = Asked {
            scene,
            req,
            world: &world,
            weights,
            goal,
        };
        let mut notes = Vec::new();

        // The search's ends first: a goal click on a wall (no free state at the goal) is
        // answered without the cost field it would not use.
        let t = Instant::now();
        let repair_m = req.annotation.filters.repair_radius_m.max(0.0);
        let ends = match search_ends(scene, &world, &weights, goal, repair_m, &mut notes) {
            Ok(ends) => ends,
            Err(why) => return Ok(Err(why)),
        };
        let ends_ms = t.elapsed().as_secs_f64() * 1e3;

        let t = Instant::now();
        let field = self.cost_field(&world, &weights, req.variant, goal);
        let fields_ms = t.elapsed().as_secs_f64() * 1e3;

        let t = Instant::now();
        let seeded = match self.seed_stage(&ask, &field, ends, &mut notes)? {
            Ok(seeded) => seeded,
            Err(why) => return Ok(Err(why)),
        };
        let seed_ms = ends_ms + t.elapsed().as_secs_f64() * 1e3;

        let t = Instant::now();
        let refined = self.refine_stage(&ask, &field, &seeded, &mut notes);
        let refine_ms = t.elapsed().as_secs_f64() * 1e3;

        let t = Instant::now();
        let mut plan = self.frames_stage(&ask, seeded, refined, notes);
        plan.timing_ms = PlanTiming {
            world_ms,
            fields_ms,
            seed_ms,
            refine_ms,
            resample_ms: t.elapsed().as_secs_f64() * 1e3,
            total_ms: t_total.elapsed().as_secs_f64() * 1e3,
            risk_ms: 0.0,
        };
        let field = Arc::new(field);
        self.field = Some(field.clone());
        Ok(Ok(PlannedInWorld {
            plan: Box::new(plan),
            world,
            field,
        }))
    }

    /// Goal `index` of the cached `world` at the height where the object rests on the
    /// support under its footprint there ([`resting::resting_pose`], once per world and
    /// goal: a λ change costs nothing here). A goal given as a point off the seen
    /// surface (a source video's track end, a depth-scale error, a noisy pixel) would
    /// otherwise be searched for and approached at its own height, and the curve would
    /// dip into the support before it is set down on it. The goal as given where no
    /// resting pose is free.
    fn resting_goal(&mut self, world: &WorldState, index: usize) -> Option<Vec3> {
        self.resting_poses(world)
            .get(index)
            .map(|(goal, rest)| rest.unwrap_or(*goal))
    }

    /// Each goal of the cached `world` and its resting pose, if one is free (computed
    /// once per world).
    fn resting_poses(&mut self, world: &WorldState) -> &[(Vec3, Option<Vec3>)] {
        if self.resting_goals.is_none() {
            let body = body_for(&mut self.body, world);
            let rest = |g: &Vec3| (*g, resting::resting_pose(world, body, g));
            self.resting_goals = Some(world.goals_in_grid.iter().map(rest).collect());
        }
        self.resting_goals.as_deref().unwrap_or_default()
    }

    /// Via-points, the route sketch's legs and the seed search from the search's `ends`
    /// ([`search_ends`]), with the notes they add: the seed polyline, or why there is none.
    fn seed_stage(
        &mut self,
        ask: &Asked,
        field: &CostField,
        (start_voxel, region): (usize, GoalRegion),
        notes: &mut Vec<String>,
    ) -> Result<Result<Seeded, NoPlan>, WorldError> {
        let Asked {
            scene,
            req,
            world,
            weights,
            goal,
        } = *ask;
        let repair_m = req.annotation.filters.repair_radius_m.max(0.0);
        let via_states = world.via_states()?;
        let vias = match via_targets(scene, world, field, &weights, &via_states, repair_m, notes) {
            Ok(vias) => vias,
            Err(why) => return Ok(Err(why)),
        };
        let [astar, helper] = self
            .astar
            .get_or_insert_with(|| [AStar::new(), AStar::new()]);
        let route = req
            .annotation
            .route
            .as_ref()
            .map(|r| {
                let lifted = route_sketch::lift(scene, world, r);
                let safe = route_sketch::safety(world, &lifted);
                (lifted, safe)
            })
            .filter(|(lifted, _)| lifted.len() >= 2);
        let legs = match &route {
            Some((lifted, safe)) => route_sketch::legs(world, field, lifted, safe, goal, &vias),
            None => vias.clone(),
        };
        let found = match seed_through(
            astar,
            helper,
            world,
            field,
            start_voxel,
            &legs,
            region,
            weights.seed_epsilon,
        ) {
            Ok(found) => found,
            Err(why) => return Ok(Err(why)),
        };
        self.work.expansions += found.expansions as u64;
        if !found.reached {
            notes.push("goal unreachable: this is the closest reachable plan".into());
        }
        notes.extend(unseen_phrases(&world.task));
        let seed = seed_polyline(world, &found, goal);
        Ok(Ok(Seeded {
            via_points: vias.iter().map(|v| v.state).collect(),
            route,
            found,
            seed,
        }))
    }

    /// The refinement of the seed (a route sketch's seed kept by a stronger anchor: the
    /// energy alone slides the curve back to the plan the sketch steers away from), the
    /// curve it gives and the sketch's report on it, with a note where it was skipped,
    /// misses a via-point or leaves an unsafe sketch.
    fn refine_stage(
        &mut self,
        ask: &Asked,
        field: &CostField,
        seeded: &Seeded,
        notes: &mut Vec<String>,
    ) -> Refined {
        let weights = ask.weights;
        let mut refine_weights = weights;
        if seeded.route.is_some() {
            refine_weights.lambda_anchor = weights.lambda_anchor.max(route_sketch::ANCHOR);
        }
        let (refined, settings) = refine_seed(
            ask.world,
            field,
            &refine_weights,
            &ask.req.refine,
            &seeded.seed,
            seeded.found.reached,
            &seeded.via_points,
        );
        self.work.refine_iterations += refined.spent_iterations as u64;
        self.work.energy_evaluations += refined.evaluations as u64;
        let curve: Vec<Vec3> = match &refined.skipped {
            Some(why) => {
                notes.push(why.clone());
                seeded.seed.clone()
            }
            None => refine::evaluate(
                &refined.control,
                &refine::sampling(refined.control.len(), settings.samples.max(160)),
            ),
        };
        let via_distances = via_distances(&curve, &seeded.via_points);
        for (i, d) in via_distances.iter().enumerate() {
            if *d > weights.via_radius + refine::VIA_TOLERANCE_M {
                notes.push(format!(
                    "the path passes via-point {} at {:.1} cm, not within {:.1} cm: obstacles \
                     or the smoothness keep it away",
                    i + 1,
                    d * 100.0,
                    weights.via_radius * 100.0
                ));
            }
        }
        let route = seeded.route.as_ref().map(|(lifted, safe)| {
            let unsafe_share = safe.iter().filter(|s| !**s).count() as f32 / safe.len() as f32;
            if unsafe_share > 0.0 {
                notes.push(format!(
                    "the sketch is unsafe along {:.0} % of it (obstacles, or hazards nearer \
                     than {:.0} cm): the plan leaves it there",
                    unsafe_share * 100.0,
                    super::metrics::HAZARD_CLEARANCE_M * 100.0
                ));
            }
            route_sketch::report(ask.world, lifted, safe, &curve)
        });
        Refined {
            refined,
            curve,
            via_distances,
            route,
        }
    }

    /// The object set down on its support, the 49 frame positions, the turn, the metrics
    /// and the plan record (timings left to the caller).
    fn frames_stage(
        &mut self,
        ask: &Asked,
        seeded: Seeded,
        refined: Refined,
        mut notes: Vec<String>,
    ) -> Plan {
        let Asked {
            req,
            world,
            weights,
            goal,
            ..
        } = *ask;
        let rest = (self.resting_poses(world).get(req.goal_index)).and_then(|(_, rest)| *rest);
        let body = body_for(&mut self.body, world);
        // The search and the refinement end inside the goal region: the object is set
        // down on its support from there.
        let curve = if seeded.found.reached {
            resting::settle(world, body, &refined.curve, &goal, rest)
        } else {
            refined.curve.clone()
        };
        let frames = resample_in_time(&curve, req.frames);
        let turn = orientation::plan_turn(
            world,
            body,
            &frames,
            &req.annotation,
            weights.max_tilt,
            &seeded.via_points,
            &mut notes,
        );
        self.work.metric_frames += frames.len() as u64;
        let metrics = match &turn {
            None => metrics::evaluate(world, body, &frames, &goal),
            Some(turn) => {
                let rotations = &turn.schedule.rotations;
                let mut m = metrics::evaluate_posed(world, body, &frames, rotations, &goal);
                m.orientation = Some(metrics::OrientationMetrics::of(rotations, &turn.goal));
                m
            }
        };
        if metrics.unseen_m >= 0.005 {
            notes.push(format!(
                "the path crosses {:.0} cm of space the camera does not see",
                metrics.unseen_m * 100.0
            ));
        }
        let made = Made {
            curve,
            frames,
            turn,
            metrics,
            notes,
        };
        plan_record(ask, seeded, refined, made)
    }

    /// The cost field for `goal` under `weights`: the λ-scaled safety fields are kept
    /// while the weights they depend on are unchanged, and the last field is
    /// re-evaluated in place unless someone (the editor's view) still holds it.
    fn cost_field(
        &mut self,
        world: &Arc<WorldState>,
        weights: &Weights,
        variant: Variant,
        goal: Vec3,
    ) -> CostField {
        let safety = match &mut self.safety {
            Some(s) if s.fits(weights, variant) => s,
            slot => {
                self.cube_minima = None;
                self.work.safety_cells += world.grid.len() as u64;
                slot.insert(crate::world::safety_fields::SafetyFields::new(
                    world, weights, variant,
                ))
            }
        };
        self.work.field_cells += world.grid.len() as u64;
        let last = self.field.take().and_then(|f| Arc::try_unwrap(f).ok());
        let evaluate = |minima: Option<&Arc<CubeMinima>>| match last {
            Some(mut field) => {
                field.update(world, safety, minima, weights, variant, goal);
                field
            }
            None => CostField::with_safety(world, safety, minima, weights, variant, goal),
        };
        if let Some(minima) = &self.cube_minima {
            return evaluate(Some(minima));
        }
        // A new world or new safety fields: their minima per cube beside the field (the
        // field only carries them), 0.6 of the shelf's 2.1 ms.
        self.work.safety_cells += world.grid.len() as u64;
        let phi = [&safety.phi_obs[..], &safety.phi_haz[..]];
        let minima = || {
            Arc::new(CubeMinima::penalties(
                &world.grid,
                &world.occupied,
                phi,
                &world.lift,
            ))
        };
        let (mut field, minima) = crate::parallel::side_by_side(|| evaluate(None), minima);
        field.carry_minima(&minima, weights, variant);
        self.cube_minima = Some(minima);
        field
    }
}

/// What [`Planner::plan_in_world`] answers: a plan with its world and field, or why
/// there is none.
pub enum InWorld {
    Planned(PlannedInWorld),
    NoPlan(NoPlan),
}

/// What the frames stage made: the settled curve, its frames, the turn along them, the
/// metrics and the notes.
struct Made {
    curve: Vec<Vec3>,
    frames: Vec<Vec3>,
    turn: Option<orientation::PlannedTurn>,
    metrics: metrics::Metrics,
    notes: Vec<String>,
}

/// The plan record (scene frame) of what the stages made.
fn plan_record(ask: &Asked, seeded: Seeded, refined: Refined, made: Made) -> Plan {
    let Asked {
        scene,
        req,
        world,
        weights,
        goal,
    } = *ask;
    let Refined {
        refined,
        via_distances,
        route,
        ..
    } = refined;
    let Made {
        curve,
        frames,
        turn,
        metrics,
        notes,
    } = made;
    let found = &seeded.found;
    let grid = &world.grid;
    let g = grid.grid_from_scene;
    let in_scene = |r: &crate::math::Mat3| plan_file::rows(&(g.transpose() * r * g));
    let to_scene = |v: &Vec3| arr(&grid.to_scene(v));
    Plan {
        version: PLAN_VERSION,
        scene: scene.name.clone(),
        variant: req.variant,
        weights,
        goal_index: req.goal_index,
        status: if found.reached {
            PlanStatus::Reached
        } else {
            PlanStatus::Closest
        },
        frames: frames.iter().map(to_scene).collect(),
        seed: seeded.seed.iter().map(to_scene).collect(),
        curve: curve.iter().map(to_scene).collect(),
        control_points: refined.control.iter().map(to_scene).collect(),
        object: world.object,
        start: to_scene(&world.start_in_grid),
        goal: to_scene(&goal),
        goal_surface: to_scene(&world.goal_surfaces_in_grid[req.goal_index]),
        up: arr(&scene.up),
        metrics,
        energy_trace: refined.energy_trace.clone(),
        energy_terms: refined.terms,
        expansions: found.expansions,
        refine_iterations: refined.iterations,
        vias: seeded
            .via_points
            .iter()
            .zip(&via_distances)
            .map(|(v, &distance_m)| ViaPassage {
                state: to_scene(v),
                distance_m,
            })
            .collect(),
        route,
        rotations: turn
            .as_ref()
            .map(|t| t.schedule.rotations.iter().map(in_scene).collect())
            .unwrap_or_default(),
        turn: turn.as_ref().map(|t| TurnReport {
            goal_rotation: in_scene(&t.goal),
            window: t.schedule.window,
            upright_limit_deg: t.upright_limit_deg,
        }),
        notes,
        risk: None,
        timing_ms: PlanTiming::default(),
        grid_dims: grid.dims,
        cell_m: grid.cell_m,
    }
}

/// What a plan request asks of one world: the stages of [`Planner::plan`] read it.
#[derive(Clone, Copy)]
struct Asked<'a> {
    scene: &'a Scene,
    req: &'a PlanRequest,
    world: &'a WorldState,
    /// The request's weights under its variant.
    weights: Weights,
    /// The goal (grid frame).
    goal: Vec3,
}

/// What the seed stage leaves for the refinement.
struct Seeded {
    /// The via-points' states (grid frame), in order.
    via_points: Vec<Vec3>,
    /// The route sketch lifted into the grid and its safety per point, if one is drawn.
    route: Option<(Vec<Vec3>, Vec<bool>)>,
    found: crate::plan::astar::SearchResult,
    seed: Vec<Vec3>,
}

/// What the refinement stage leaves: the refinement, its curve and the distance of the
/// curve to each via-point.
struct Refined {
    refined: refine::Refined,
    curve: Vec<Vec3>,
    via_distances: Vec<f32>,
    /// The route sketch's report against the curve, if one is drawn.
    route: Option<plan_file::RouteReport>,
}

/// A plan with the world and the cost field it was made in.
pub struct PlannedInWorld {
    pub plan: Box<Plan>,
    pub world: Arc<WorldState>,
    pub field: Arc<CostField>,
}
