//! The planning stage end to end (§4.4, Eq. 8): world → cost fields → A* seed → refined
//! curve γ* → frame trajectory τ*, with metrics. [`Planner`] caches the world (grid and
//! distance transforms) between requests, so a λ change re-plans without rebuilding it.

use std::sync::Arc;
use std::sync::atomic::Ordering;
use std::time::Instant;

use serde::{Deserialize, Serialize};

use super::astar::{AStar, Budget, GoalRegion, SearchResult};
use super::coarse_bound::CubeMinima;
use super::metrics::{self, Metrics};
use super::refine::{self, EnergyTerms, Problem, RefineSettings};
use super::time_law::{DAS_FRAMES, resample_in_time};
use super::variant::Variant;
use super::weights::Weights;
use crate::math::Vec3;
use crate::parallel::side_by_side;
use crate::plan::CostField;
use crate::scene::point_filter::{GeometryFilter, filter_scene_geometry};
use crate::scene::{Annotation, Goal, HazardStroke, LabelOverride, Scene};
use crate::world::grid::Grid;
use crate::world::working_scene::{WorkingScene, block_for_size, block_for_voxels};
use crate::world::world_state::Blocker;
use crate::world::{WorldConfig, WorldError, WorldState};

/// Current `plan.json` version.
pub const PLAN_VERSION: u32 = 1;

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

/// Whether the plan ends in the goal set.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PlanStatus {
    /// The path ends inside G(g).
    Reached,
    /// The goal is unreachable; the path ends at the closest reachable state.
    Closest,
}

/// Timings of one plan, milliseconds.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct PlanTiming {
    /// World build (0 when the cached world was reused).
    #[serde(alias = "world")]
    pub world_ms: f64,
    #[serde(alias = "fields")]
    pub fields_ms: f64,
    #[serde(alias = "seed")]
    pub seed_ms: f64,
    #[serde(alias = "refine")]
    pub refine_ms: f64,
    /// Time law, metrics and output conversion.
    #[serde(alias = "resample")]
    pub resample_ms: f64,
    #[serde(alias = "total")]
    pub total_ms: f64,
}

/// A plan: the `plan.json` document. Points are in the scene frame, metres.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Plan {
    pub version: u32,
    pub scene: String,
    pub variant: Variant,
    /// Weights as used (after the variant).
    pub weights: Weights,
    pub goal_index: usize,
    pub status: PlanStatus,
    /// T frame positions of the object's centroid.
    pub frames: Vec<[f32; 3]>,
    /// The A* seed as points (start, voxel centres, goal).
    pub seed: Vec<[f32; 3]>,
    /// The refined curve, densely sampled.
    pub curve: Vec<[f32; 3]>,
    pub control_points: Vec<[f32; 3]>,
    /// Object label id, start centroid, goal centroid, goal surface point.
    pub object: u16,
    pub start: [f32; 3],
    pub goal: [f32; 3],
    pub goal_surface: [f32; 3],
    /// Gravity up (scene frame).
    pub up: [f32; 3],
    pub metrics: Metrics,
    /// Total energy after each accepted refinement step.
    pub energy_trace: Vec<f32>,
    pub energy_terms: EnergyTerms,
    pub expansions: usize,
    pub refine_iterations: usize,
    /// Notes for the user (goal moved off an obstacle, refinement skipped, …).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub notes: Vec<String>,
    /// Informational: a plan without timings (stripped for comparison) still loads.
    #[serde(default)]
    pub timing_ms: PlanTiming,
    /// Voxel counts of the grid.
    pub grid_dims: [usize; 3],
    pub cell_m: f32,
}

/// Notes for the things the instruction names that no label is: nothing keeps the path
/// away from an unlabelled hazard, and an unlabelled destination is only a goal point.
fn unseen_phrases(scene: &Scene, annotation: &crate::scene::Annotation) -> Vec<String> {
    use crate::scene::vocabulary;
    let intent = crate::world::instruction::Intent::parse(&annotation.instruction);
    intent
        .unmatched(scene.labels.iter().map(|l| l.name.as_str()))
        .into_iter()
        .map(|(kind, phrase)| {
            // Labels of the same kind (a "wine glass" for "glassware"): their own roles
            // still apply.
            let group = vocabulary::classify(&phrase).map(|m| m.group);
            let kin: Vec<&str> = scene
                .labels
                .iter()
                .filter(|l| {
                    group.is_some() && vocabulary::classify(&l.name).map(|m| m.group) == group
                })
                .map(|l| l.name.as_str())
                .collect();
            let kin = if kin.is_empty() {
                String::new()
            } else {
                format!(
                    " (labels of that kind keep their own roles: {})",
                    kin.join(", ")
                )
            };
            match kind {
                "avoid" => format!(
                    "the instruction says to avoid \"{phrase}\" but no label is called that, so \
                     nothing keeps the path away from it{kin}: label it (Segment tool S, or \
                     `optiworld label SCENE --segment U,V --name \"{phrase}\"`)"
                ),
                _ => format!(
                    "the instruction's destination \"{phrase}\" is not a label: the goal is the \
                     point given, not that thing{kin} (label it to plan onto it)"
                ),
            }
        })
        .collect()
}

/// The most points one list of a plan file may hold (frames, seed, curve, control
/// points); the planner writes a few thousand at most.
pub const MAX_PLAN_POINTS: usize = 1_000_000;

/// Why no plan exists. "No path" is an outcome, not an error.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub enum NoPlan {
    /// The object's start is inside an obstacle (no free state within the repair
    /// radius); `blockers` says what overlaps it.
    StartInObstacle {
        radius_m: f32,
        blockers: String,
        /// No point overlaps the body: only the grid's one-voxel conservatism blocks it.
        grid_only: bool,
    },
    /// The goal (object resting on the chosen surface) collides with an obstacle.
    GoalInObstacle {
        radius_m: f32,
        blockers: String,
        grid_only: bool,
    },
}

impl NoPlan {
    /// Whether only the grid's conservatism blocks the plan (a finer grid may not).
    pub fn grid_only(&self) -> bool {
        match self {
            NoPlan::StartInObstacle { grid_only, .. }
            | NoPlan::GoalInObstacle { grid_only, .. } => *grid_only,
        }
    }
}

impl std::fmt::Display for NoPlan {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            NoPlan::StartInObstacle {
                radius_m, blockers, ..
            } => write!(
                f,
                "the object's start is inside an obstacle, with no free state within {:.0} cm: \
                 {blockers}; erase those points with the brush, fix the label's role or the \
                 object mask, or check the up direction",
                radius_m * 100.0
            ),
            NoPlan::GoalInObstacle {
                radius_m, blockers, ..
            } => write!(
                f,
                "the goal is inside an obstacle, with no free state within {:.0} cm: {blockers}; \
                 the object does not fit there: pick another surface point",
                radius_m * 100.0
            ),
        }
    }
}

/// Result of planning.
#[derive(Clone, Debug, PartialEq)]
pub enum PlanOutcome {
    Planned(Box<Plan>),
    NoPlan(NoPlan),
}

impl PlanOutcome {
    /// The plan, if any.
    pub fn plan(&self) -> Option<&Plan> {
        match self {
            PlanOutcome::Planned(p) => Some(p),
            PlanOutcome::NoPlan(_) => None,
        }
    }
}

/// What decides the world: everything but the λ weights.
#[derive(Clone, Debug, PartialEq)]
struct WorldKey {
    object: Option<u16>,
    goals: Vec<Goal>,
    instruction: String,
    overrides: std::collections::BTreeMap<u16, LabelOverride>,
    strokes: Vec<HazardStroke>,
    filters: crate::scene::PointFilters,
    /// Voxels along the longest side (`weights.resolution`, the one weight that is not a λ).
    resolution: u32,
    config: WorldConfig,
}

impl WorldKey {
    fn of(req: &PlanRequest) -> Self {
        let a = &req.annotation;
        Self {
            object: a.object,
            goals: a.goals.clone(),
            instruction: a.instruction.clone(),
            overrides: a.label_overrides.clone(),
            strokes: a.hazard_strokes.clone(),
            filters: a.filters,
            resolution: a.weights.resolution,
            config: req.world,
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
    /// The object's hull for the metrics (depends on the world only).
    body: Option<metrics::Body>,
    /// The object-independent point-map filtering of the last scene, with its scene's
    /// fingerprint: reused by every world rebuild of that scene (goal click, paint).
    geometry: Option<(SceneFingerprint, Arc<GeometryFilter>)>,
    /// The last large scene in blocks ([`WorkingScene`]), with what it was made from.
    working: Option<(WorkingKey, Arc<WorkingScene>)>,
    /// Search buffers: the seed's, and its helper's (the coarse-bound try beside it).
    astar: Option<[AStar; 2]>,
}

/// What a [`WorkingScene`] is made from.
#[derive(Clone, Debug, PartialEq)]
struct WorkingKey {
    print: SceneFingerprint,
    labels: u64,
    object: Option<u16>,
    settings: crate::scene::PointFilters,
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

    /// Builds (or reuses) the world for `req`. Returns it and the build time (0 if cached).
    pub fn world_for(
        &mut self,
        scene: &Scene,
        req: &PlanRequest,
    ) -> Result<(Arc<WorldState>, f64), WorldError> {
        let key = WorldKey::of(req);
        if let Some((k, w)) = &self.world
            && *k == key
        {
            return Ok((w.clone(), 0.0));
        }
        let t = Instant::now();
        let print = SceneFingerprint::of(scene);
        let filters = &req.annotation.filters;
        let geometry = match &self.geometry {
            Some((p, g)) if *p == print && g.settings == filters.geometry_part() => g.clone(),
            _ => {
                let g = Arc::new(filter_scene_geometry(
                    &scene.points,
                    &scene.valid,
                    scene.width,
                    scene.height,
                    filters,
                ));
                self.geometry = Some((print.clone(), g.clone()));
                g
            }
        };
        let previous = self.world.as_ref().map(|(_, w)| w.clone());
        let previous = previous.as_deref();
        let mut block = block_for_size(scene.width, scene.height, key.config.working_pixels);
        let w = loop {
            if block == 1 {
                break WorldState::build_with(
                    scene,
                    &req.annotation,
                    &key.config,
                    Some(&geometry),
                    previous,
                )?;
            }
            let working = self.working_for(scene, &print, &geometry, &req.annotation, block);
            let annotation = working.annotation(scene, &geometry, &req.annotation)?;
            let mut w = WorldState::build_with(
                &working.scene,
                &annotation,
                &key.config,
                Some(&working.geometry),
                previous,
            )?;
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
        self.body = None;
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

    /// The blocks of `scene` at `block` (cached per scene, labels, object, filters and
    /// block).
    fn working_for(
        &mut self,
        scene: &Scene,
        print: &SceneFingerprint,
        geometry: &GeometryFilter,
        annotation: &Annotation,
        block: usize,
    ) -> Arc<WorkingScene> {
        let key = WorkingKey {
            print: print.clone(),
            labels: labels_hash(&scene.label_map),
            object: annotation.object,
            settings: annotation.filters,
            block,
        };
        if let Some((k, w)) = &self.working
            && *k == key
        {
            return w.clone();
        }
        let w = Arc::new(WorkingScene::of(
            scene,
            geometry,
            annotation.object,
            &annotation.filters,
            block,
        ));
        self.working = Some((key, w.clone()));
        w
    }

    /// Plans `req` on `scene`.
    pub fn plan(&mut self, scene: &Scene, req: &PlanRequest) -> Result<PlanOutcome, WorldError> {
        Ok(match self.plan_in_world(scene, req)? {
            Ok(planned) => PlanOutcome::Planned(planned.plan),
            Err(why) => PlanOutcome::NoPlan(why),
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
        let Some(&goal) = world.goals_in_grid.get(req.goal_index) else {
            return Err(WorldError::BadGoal {
                index: req.goal_index,
                why: "no such goal".into(),
            });
        };
        let weights = req.variant.apply(&req.annotation.weights);
        let grid = &world.grid;
        let mut notes = Vec::new();

        let t = Instant::now();
        let field = self.cost_field(&world, &weights, req.variant, goal);
        let fields_ms = t.elapsed().as_secs_f64() * 1e3;

        let t = Instant::now();
        let repair_m = req.annotation.filters.repair_radius_m.max(0.0);
        let (start_voxel, region) =
            match search_ends(scene, &world, &weights, goal, repair_m, &mut notes) {
                Ok(ends) => ends,
                Err(why) => return Ok(Err(why)),
            };
        let [astar, helper] = self
            .astar
            .get_or_insert_with(|| [AStar::new(), AStar::new()]);
        let found = seed_search(
            astar,
            helper,
            grid,
            &field,
            start_voxel,
            region,
            weights.seed_epsilon,
        );
        let seed_ms = t.elapsed().as_secs_f64() * 1e3;
        if !found.reached {
            notes.push("goal unreachable: this is the closest reachable plan".into());
        }
        notes.extend(unseen_phrases(scene, &req.annotation));
        let seed = seed_polyline(&world, &found, goal);

        let t = Instant::now();
        let (refined, settings) =
            refine_seed(&world, &field, &weights, &req.refine, &seed, found.reached);
        let refine_ms = t.elapsed().as_secs_f64() * 1e3;

        // Curve and frames.
        let t = Instant::now();
        let curve: Vec<Vec3> = match &refined.skipped {
            Some(why) => {
                notes.push(why.clone());
                seed.clone()
            }
            None => refine::evaluate(
                &refined.control,
                &refine::sampling(refined.control.len(), settings.samples.max(160)),
            ),
        };
        let frames = resample_in_time(&curve, req.frames);
        let body = self.body.get_or_insert_with(|| metrics::Body::new(&world));
        let metrics = metrics::evaluate(&world, body, &frames, &goal);
        let to_scene = |v: &Vec3| arr(&grid.to_scene(v));
        let mut plan = Plan {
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
            seed: seed.iter().map(to_scene).collect(),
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
            notes,
            timing_ms: PlanTiming::default(),
            grid_dims: grid.dims,
            cell_m: grid.cell_m,
        };
        plan.timing_ms = PlanTiming {
            world_ms,
            fields_ms,
            seed_ms,
            refine_ms,
            resample_ms: t.elapsed().as_secs_f64() * 1e3,
            total_ms: t_total.elapsed().as_secs_f64() * 1e3,
        };
        let field = Arc::new(field);
        self.field = Some(field.clone());
        Ok(Ok(PlannedInWorld {
            plan: Box::new(plan),
            world,
            field,
        }))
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
                slot.insert(crate::world::safety_fields::SafetyFields::new(
                    world, weights, variant,
                ))
            }
        };
        let minima = self.cube_minima.get_or_insert_with(|| {
            let phi = [&safety.phi_obs[..], &safety.phi_haz[..]];
            Arc::new(CubeMinima::penalties(
                &world.grid,
                &world.occupied,
                phi,
                &world.lift,
            ))
        });
        match self.field.take().and_then(|f| Arc::try_unwrap(f).ok()) {
            Some(mut field) => {
                field.update(world, safety, Some(minima), weights, variant, goal);
                field
            }
            None => CostField::with_safety(world, safety, Some(minima), weights, variant, goal),
        }
    }
}

/// A plan with the world and the cost field it was made in.
pub struct PlannedInWorld {
    pub plan: Box<Plan>,
    pub world: Arc<WorldState>,
    pub field: Arc<CostField>,
}

/// The start voxel and the goal region of the search, each moved off obstacles within
/// `repair_m` if needed (with a note naming what overlapped the object there).
fn search_ends(
    scene: &Scene,
    world: &WorldState,
    weights: &Weights,
    goal: Vec3,
    repair_m: f32,
    notes: &mut Vec<String>,
) -> Result<(usize, GoalRegion), NoPlan> {
    let grid = &world.grid;
    let cell = grid.cell_m;
    let repair_cells = ((repair_m / cell).ceil() as i64).max(1);
    // Points overlapping the body are looked up only where the voxel is blocked (not on
    // every re-plan); blocked only by the grid's one-voxel conservatism, the start moves
    // silently, blocked by points, the note says which.
    let start_cell = grid.cell_clamped(&world.start_in_grid);
    let start_blockers = if world.occupied[grid.index(start_cell[0], start_cell[1], start_cell[2])]
    {
        world.blockers_at(scene, &world.start_in_grid)
    } else {
        Vec::new()
    };
    let Some(start_voxel) = nearest_free(world, &world.start_in_grid, repair_cells) else {
        return Err(NoPlan::StartInObstacle {
            radius_m: repair_m,
            blockers: Blocker::describe(&start_blockers),
            grid_only: start_blockers.is_empty(),
        });
    };
    if !start_blockers.is_empty() {
        let c = grid.center_in_grid(grid.coords(start_voxel));
        notes.push(format!(
            "start moved {:.1} cm to the nearest free state: {} overlap the object at rest",
            (c - world.start_in_grid).norm() * 100.0,
            Blocker::describe(&start_blockers)
        ));
    }
    let goal_radius = weights.goal_radius.max(0.866 * cell);
    if grid
        .voxels_within(&goal, goal_radius)
        .any(|i| !world.occupied[i])
    {
        let region = GoalRegion {
            center: goal,
            radius: goal_radius,
        };
        return Ok((start_voxel, region));
    }
    let blockers = world.blockers_at(scene, &goal);
    let Some(v) = nearest_free(world, &goal, repair_cells) else {
        return Err(NoPlan::GoalInObstacle {
            radius_m: repair_m,
            blockers: Blocker::describe(&blockers),
            grid_only: blockers.is_empty(),
        });
    };
    let c = grid.center_in_grid(grid.coords(v));
    let moved = (c - goal).norm() * 100.0;
    notes.push(if blockers.is_empty() {
        format!("goal region moved {moved:.1} cm to the nearest free state")
    } else {
        format!(
            "goal region moved {moved:.1} cm to the nearest free state: {} overlap the object there",
            Blocker::describe(&blockers)
        )
    });
    let region = GoalRegion {
        center: c,
        radius: 0.5 * cell,
    };
    Ok((start_voxel, region))
}

/// How many expansions each weighted direction may spend before handing over.
const DIRECTIONAL_EXPANSION_CAP: usize = 60_000;

/// The first weighted search: the analytic heuristic alone, for 8 k expansions (most
/// seeds end within them, sooner than the coarse bound is computed).
const ANALYTIC_BUDGET: Budget = Budget {
    expansions: 8_000,
    coarse_bound: false,
};

/// The weighted searches with the coarse bound, one direction each.
const COARSE_BUDGET: Budget = Budget {
    expansions: DIRECTIONAL_EXPANSION_CAP,
    coarse_bound: true,
};

/// How long the coarse-bound try waits before it starts (an eighth of what the analytic
/// try's cap takes here).
const HELPER_DELAY: std::time::Duration = std::time::Duration::from_micros(500);

/// The seed search. ε > 1: weighted A*, cost ≤ ε × optimal (much faster, same refined
/// paths on the benchmark sets); ε = 1: the optimal bidirectional search.
///
/// Two tries at once, on two cores: the straight-line heuristic within
/// [`ANALYTIC_BUDGET`] here, and on `helper`'s thread the coarse cost-to-go added
/// to it (computing it takes ~2–3 ms at 96³; it follows the detours the straight line
/// misses and needs a tenth of the expansions there). The first try's result is taken
/// if it found a path, else the second's — a rule on the first try's expansion count,
/// never on timing, so the seed is the same on any machine (one core: one after the
/// other). The helper is stopped when its result is not needed.
///
/// A goal under an overhang (a shelf board, a table top, a lid: C-space blocked straight
/// above it) is a pocket: searched from outside, the forward search floods the space in
/// front of it (the shelf: 159 k expansions), searched from the goal it walks out (1.3 k).
/// Such goals are searched backwards first. Each coarse-bound direction stops at 60 k
/// expansions and hands over to the other, then to the optimal search.
fn seed_search(
    astar: &mut AStar,
    helper: &mut AStar,
    grid: &Grid,
    field: &CostField,
    start: usize,
    region: GoalRegion,
    epsilon: f32,
) -> SearchResult {
    if epsilon <= 1.0 {
        return astar.search_bidirectional(grid, field, start, region);
    }
    let backward_first = covered_from_above(grid, field, &region.center);
    let tries = SeedTries {
        grid,
        field,
        start,
        region,
        epsilon,
    };
    let mut spent = 0;
    let mut found = |r: SearchResult| {
        spent += r.expansions;
        (!r.path.is_empty()).then_some(SearchResult {
            expansions: spent,
            ..r
        })
    };
    let (first, second) = tries.analytic_beside_coarse(astar, helper, backward_first);
    for r in std::iter::once(first).chain(second) {
        if let Some(r) = found(r) {
            return r;
        }
    }
    if let Some(r) = found(tries.run(astar, !backward_first, COARSE_BUDGET)) {
        return r;
    }
    let mut optimal = astar.search_bidirectional(grid, field, start, region);
    optimal.expansions += spent;
    optimal
}

/// The weighted tries of one seed search.
struct SeedTries<'a> {
    grid: &'a Grid,
    field: &'a CostField,
    start: usize,
    region: GoalRegion,
    epsilon: f32,
}

impl SeedTries<'_> {
    /// One weighted search, from the goal region if `backward`.
    fn run(&self, a: &mut AStar, backward: bool, budget: Budget) -> SearchResult {
        let Self {
            grid,
            field,
            start,
            region,
            epsilon,
        } = *self;
        if backward {
            a.search_weighted_reverse(grid, field, start, region, epsilon, budget)
        } else {
            a.search_weighted(grid, field, start, region, epsilon, budget)
        }
    }

    /// The analytic try on `astar` and, unless it finds a path, the coarse-bound try on
    /// `helper`: started beside it on another core (after [`HELPER_DELAY`], or as soon
    /// as the analytic try ends) and stopped when its result is not needed.
    fn analytic_beside_coarse(
        &self,
        astar: &mut AStar,
        helper: &mut AStar,
        backward: bool,
    ) -> (SearchResult, Option<SearchResult>) {
        if std::thread::available_parallelism().map_or(1, |n| n.get()) < 2 {
            let first = self.run(astar, backward, ANALYTIC_BUDGET);
            let second = first
                .path
                .is_empty()
                .then(|| self.run(helper, backward, COARSE_BUDGET));
            return (first, second);
        }
        let stop = helper.stop_handle();
        stop.store(false, Ordering::Relaxed);
        let (ended, wait) = std::sync::mpsc::channel::<()>();
        let (first, second) = side_by_side(
            move || {
                let first = self.run(astar, backward, ANALYTIC_BUDGET);
                if !first.path.is_empty() {
                    stop.store(true, Ordering::Relaxed);
                }
                drop(ended); // wakes the helper
                first
            },
            move || {
                // Most seeds end sooner: then the helper does nothing.
                let _ = wait.recv_timeout(HELPER_DELAY);
                self.run(helper, backward, COARSE_BUDGET)
            },
        );
        (first, Some(second))
    }
}

/// Whether some voxel straight above `p` (grid frame, z up) is blocked in C-space.
fn covered_from_above(grid: &Grid, field: &CostField, p: &Vec3) -> bool {
    let c = grid.cell_clamped(p);
    (c[2] + 1..grid.dims[2])
        .any(|k| field.cells[grid.index(c[0], c[1], k)][crate::plan::cost_field::BLOCKED].is_nan())
}

/// Continuous refinement of `seed` (Eq. 8), with more control points when the smoothed
/// seed cuts a corner (up to 4×).
fn refine_seed(
    world: &WorldState,
    field: &CostField,
    weights: &Weights,
    base: &RefineSettings,
    seed: &[Vec3],
    reached: bool,
) -> (refine::Refined, RefineSettings) {
    let (start_contact, end_contact) = refine::contact_zones(seed, reached, world.grid.cell_m);
    let k0 = base.control_points.max(4);
    let ladder: Vec<usize> = [k0, 2 * k0, 4 * k0]
        .into_iter()
        .take_while(|&k| k == k0 || k / 2 < seed.len())
        .collect();
    refine::refine_escalating(&ladder, |k| {
        let initial = refine::resample_polyline(seed, k);
        let problem = Problem {
            world,
            field,
            lambda_dyn: weights.lambda_dyn,
            lambda_anchor: weights.lambda_anchor,
            anchor: initial.clone(),
            end_in_goal: reached,
            start_contact_m: start_contact,
            end_contact_m: end_contact,
        };
        let settings = RefineSettings {
            control_points: k,
            samples: base.samples.max(4 * k),
            ..*base
        };
        (problem, initial, settings)
    })
}

/// The seed polyline in the grid frame: the start, the searched voxel centres, and the
/// goal when reached (repeated points dropped; at least two points).
fn seed_polyline(world: &WorldState, found: &SearchResult, goal: Vec3) -> Vec<Vec3> {
    let grid = &world.grid;
    let mut seed: Vec<Vec3> = vec![world.start_in_grid];
    seed.extend(
        found
            .path
            .iter()
            .map(|&v| grid.center_in_grid(grid.coords(v))),
    );
    if found.reached {
        seed.push(goal);
    }
    seed.dedup_by(|a, b| (*a - *b).norm() < 1e-6);
    if seed.len() < 2 {
        seed.push(world.start_in_grid);
    }
    seed
}

/// The free voxel nearest to `p` (grid frame) within `radius` cells.
fn nearest_free(world: &WorldState, p: &Vec3, radius: i64) -> Option<usize> {
    let grid = &world.grid;
    let c = grid.cell_clamped(p);
    let mut best: Option<(f32, usize)> = None;
    for dk in -radius..=radius {
        for dj in -radius..=radius {
            for di in -radius..=radius {
                let (i, j, k) = (c[0] as i64 + di, c[1] as i64 + dj, c[2] as i64 + dk);
                if i < 0
                    || j < 0
                    || k < 0
                    || i >= grid.dims[0] as i64
                    || j >= grid.dims[1] as i64
                    || k >= grid.dims[2] as i64
                {
                    continue;
                }
                let idx = grid.index(i as usize, j as usize, k as usize);
                if world.occupied[idx] {
                    continue;
                }
                let d = (grid.center_in_grid([i as usize, j as usize, k as usize]) - p).norm();
                if best.is_none_or(|(bd, bi)| d < bd || (d == bd && idx < bi)) {
                    best = Some((d, idx));
                }
            }
        }
    }
    best.map(|(_, i)| i)
}

impl Plan {
    /// Why the plan is not what was asked, when it does not reach the goal (status
    /// closest): where it ends. Batch runs record it as the case's failure; `plan` exits
    /// with it unless partial plans are allowed.
    pub fn unreached(&self) -> Option<String> {
        (self.status != PlanStatus::Reached).then(|| {
            format!(
                "the plan does not reach the goal: it ends {:.1} cm from it (status closest)",
                self.metrics.goal_error * 100.0
            )
        })
    }

    /// Frame positions as vectors.
    pub fn frame_points(&self) -> Vec<Vec3> {
        self.frames.iter().map(|p| crate::math::vec3(*p)).collect()
    }

    /// Writes `plan.json` atomically.
    pub fn save(&self, path: &std::path::Path) -> Result<(), crate::scene::SceneError> {
        let text = serde_json::to_string_pretty(self).map_err(|e| {
            crate::scene::SceneError::format(path, format!("cannot serialise: {e}"))
        })?;
        crate::files::write_atomic(path, text.as_bytes()).map_err(Into::into)
    }

    /// Reads a `plan.json` and checks every value it holds ([`Plan::validate`]), as an
    /// annotation is checked: a plan file comes from outside like any other.
    pub fn load(path: &std::path::Path) -> Result<Plan, crate::scene::SceneError> {
        use crate::scene::SceneError;
        let text = crate::files::read_text(path).map_err(|e| SceneError::io(path, e))?;
        let plan: Plan = serde_json::from_str(&text)
            .map_err(|e| SceneError::format(path, format!("invalid plan JSON: {e}")))?;
        plan.validate()
            .map_err(|why| SceneError::format(path, why))?;
        Ok(plan)
    }

    /// Checks what a plan file may hold: weights in range (the annotation's rules), at
    /// most [`MAX_PLAN_POINTS`] points per list, every point finite and within
    /// [`crate::scene::annotation::MAX_COORDINATE_M`] of the camera, a unit-length `up`.
    pub fn validate(&self) -> Result<(), String> {
        use crate::scene::annotation::MAX_COORDINATE_M;
        self.weights
            .validate()
            .map_err(|e| format!("weights: {e}"))?;
        if self.frames.len() < 2 {
            return Err(format!(
                "frames: {} frame positions, at least 2 needed",
                self.frames.len()
            ));
        }
        let lists: [(&str, &[[f32; 3]]); 4] = [
            ("frames", &self.frames),
            ("seed", &self.seed),
            ("curve", &self.curve),
            ("control_points", &self.control_points),
        ];
        let singles = [
            ("start", self.start),
            ("goal", self.goal),
            ("goal_surface", self.goal_surface),
        ];
        for (name, list) in lists {
            if list.len() > MAX_PLAN_POINTS {
                return Err(format!(
                    "{name}: {} points, at most {MAX_PLAN_POINTS}",
                    list.len()
                ));
            }
            let points = list
                .iter()
                .enumerate()
                .map(|(i, p)| (format!("{name}[{i}]"), *p));
            for (what, p) in points.chain(singles.iter().map(|(n, p)| (n.to_string(), *p))) {
                if p.iter()
                    .any(|c| !c.is_finite() || c.abs() > MAX_COORDINATE_M)
                {
                    return Err(format!(
                        "{what}: {p:?} must be finite and within {MAX_COORDINATE_M} m of the camera"
                    ));
                }
            }
        }
        let n = (self.up[0].powi(2) + self.up[1].powi(2) + self.up[2].powi(2)).sqrt();
        if !(n.is_finite() && (n - 1.0).abs() < 1e-2) {
            return Err(format!("up: {:?} is not a unit vector", self.up));
        }
        if !(self.cell_m.is_finite() && self.cell_m >= 0.0) {
            return Err(format!("cell_m: {} must be finite and ≥ 0", self.cell_m));
        }
        Ok(())
    }
}
