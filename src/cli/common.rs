//! Options shared by the planning subcommands, and their validation.

use std::path::{Path, PathBuf};

use anyhow::{Context as _, bail};
use clap::Args;

use optiworld::export::das::{DasOptions, Fit, PromptFrom};
use optiworld::plan::risk::PerceptionModel;
use optiworld::scene::{Goal, GoalRotation, ViaPoint};
use optiworld::world::vlm::VlmConfig;
use optiworld::{PlanRequest, Scene, Variant};

/// Where the bundled scenes live (next to Cargo.toml, or next to the binary).
pub fn scenes_dir() -> PathBuf {
    let candidates = [
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scenes"),
        PathBuf::from("scenes"),
    ];
    candidates
        .iter()
        .find(|p| p.is_dir())
        .cloned()
        .unwrap_or_else(|| candidates[0].clone())
}

/// Loads a scene folder with the path in any error.
pub fn load_scene(path: &Path) -> anyhow::Result<Scene> {
    Scene::load(path).with_context(|| format!("cannot load scene {}", path.display()))
}

/// The most frame positions a plan may have (`--frames`).
pub const MAX_FRAMES: usize = 10_000;

/// How DaS inputs are framed and prompted.
#[derive(Args, Debug, Clone)]
pub struct DasArgs {
    /// stretch (DaS's own resize, default) or crop (centre crop to 3:2, intrinsics adjusted).
    #[arg(long, default_value = "stretch", value_parser = fit_value())]
    pub fit: Fit,
    /// caption (default: a description of the planned motion, as DaS was trained on) or
    /// instruction (the annotation's instruction; the caption where it is empty).
    #[arg(long, default_value = "caption", value_parser = prompt_from_value())]
    pub prompt_from: PromptFrom,
}

/// A flag that takes one of `names`: clap lists them in the help, completes them and
/// refuses any other as the flags are parsed; `parse` reads the name into its type.
fn one_of<T: Clone + Send + Sync + 'static>(
    names: impl IntoIterator<Item = &'static str>,
    parse: fn(&str) -> Option<T>,
) -> impl clap::builder::TypedValueParser<Value = T> {
    use clap::builder::TypedValueParser as _;
    clap::builder::PossibleValuesParser::new(names)
        .try_map(move |s| parse(&s).ok_or_else(|| format!("{s:?} is not a known value")))
}

/// `--fit`.
fn fit_value() -> impl clap::builder::TypedValueParser<Value = Fit> {
    one_of(["stretch", "crop"], Fit::parse)
}

/// `--prompt-from`.
fn prompt_from_value() -> impl clap::builder::TypedValueParser<Value = PromptFrom> {
    one_of(["caption", "instruction"], PromptFrom::parse)
}

/// `--variant` (and each of `--variants`).
pub fn variant_value() -> impl clap::builder::TypedValueParser<Value = Variant> {
    one_of(Variant::ALL.map(Variant::as_str), Variant::parse)
}

impl DasArgs {
    /// The export options these arguments ask for, with an optional prompt as given.
    pub fn options(&self, prompt: Option<String>) -> anyhow::Result<DasOptions> {
        let (fit, prompt_from) = (self.fit, self.prompt_from);
        if let Some(p) = &prompt
            && optiworld::export::das::one_line(p).is_empty()
        {
            bail!("--prompt is empty: DaS needs a text prompt (leave --prompt out for a caption)");
        }
        if let Some(p) = &prompt {
            optiworld::export::das::check_prompt_length(
                &optiworld::export::das::one_line(p),
                std::path::Path::new("--prompt"),
            )?;
        }
        Ok(DasOptions {
            fit,
            prompt,
            prompt_from,
        })
    }
}

/// Planner options as given on the command line.
/// Where label roles come from.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum RolesFrom {
    // The flag's help says what each does (doc comments here would switch clap to its
    // long help layout).
    Rules,
    Vlm,
}

#[derive(Args, Debug, Clone)]
pub struct PlannerArgs {
    /// Goal as a 3D surface point in the scene frame, metres: X,Y,Z.
    #[arg(long, value_name = "X,Y,Z", allow_hyphen_values = true)]
    pub goal: Option<String>,
    /// Goal as the surface seen at pixel U,V of the first frame.
    #[arg(long, value_name = "U,V")]
    pub goal_pixel: Option<String>,
    /// A via-point the path passes on its way, as a 3D point in the scene frame, metres:
    /// X,Y,Z (the object's bottom passes through it). Repeatable, in order; given, these
    /// and --via-pixel replace the annotation's via-points (--via ones first).
    #[arg(long = "via", value_name = "X,Y,Z", allow_hyphen_values = true)]
    pub via: Vec<String>,
    /// A via-point HEIGHT_M metres (default 0.03) above the surface seen at pixel U,V of
    /// the first frame. Repeatable, in order.
    #[arg(long = "via-pixel", value_name = "U,V[,HEIGHT_M]")]
    pub via_pixel: Vec<String>,
    /// A route sketched on the first frame, followed where it is safe: a JSON file
    /// `{"points": [[u, v], …], "height_m": 0.05}` (image pixels in order).
    #[arg(long, value_name = "FILE.json")]
    pub route_stroke: Option<PathBuf>,
    /// Plan without the annotation's via-points.
    #[arg(long, conflicts_with_all = ["via", "via_pixel"])]
    pub no_via: bool,
    /// Turn the object by DEG degrees about up by the goal (positive: counter-clockwise
    /// seen from above). Replaces the annotation's goal rotation.
    #[arg(long, value_name = "DEG", allow_hyphen_values = true)]
    pub goal_yaw: Option<f32>,
    /// Turn the object by the goal by a rotation vector in the scene frame, degrees:
    /// RX,RY,RZ (the axis times the angle, right-handed).
    #[arg(
        long,
        value_name = "RX,RY,RZ",
        allow_hyphen_values = true,
        conflicts_with = "goal_yaw"
    )]
    pub goal_rotation: Option<String>,
    /// Plan without the annotation's goal rotation (the object is carried without turning).
    #[arg(long, conflicts_with_all = ["goal_yaw", "goal_rotation"])]
    pub no_rotation: bool,
    /// Let an object that carries liquid tilt past `max_tilt` (pouring).
    #[arg(long)]
    pub allow_tilt: bool,
    /// Which annotated goal to plan to (when no --goal is given).
    #[arg(long, default_value_t = 0)]
    pub goal_index: usize,
    /// Planner variant (the paper's ablations).
    #[arg(long, default_value = "full", value_parser = variant_value())]
    pub variant: Variant,
    /// Set a weight or parameter, e.g. --set safe=0 --set resolution=64 (repeatable;
    /// `optiworld weights` lists them with their ranges).
    #[arg(long = "set", value_name = "NAME=VALUE")]
    pub set: Vec<String>,
    /// Number of frame positions (4 to 10000; DaS takes 49).
    #[arg(long, default_value_t = 49)]
    pub frames: usize,
    /// Label id of the object to move (overrides the annotation).
    #[arg(long)]
    pub object: Option<u16>,
    /// Where label roles come from: `rules` (the rule table) or `vlm` (ask the model at
    /// --vlm-url first; what it gets wrong or leaves out falls back to the rules).
    #[arg(long, value_enum, default_value_t = RolesFrom::Rules)]
    pub roles: RolesFrom,
    /// OpenAI-compatible endpoint (vLLM, Ollama, llama.cpp server), e.g.
    /// http://localhost:8000/v1 (or OPTIWORLD_VLM_URL).
    #[arg(long)]
    pub vlm_url: Option<String>,
    /// Model name, e.g. Qwen/Qwen2.5-VL-7B-Instruct (or OPTIWORLD_VLM_MODEL).
    #[arg(long)]
    pub vlm_model: Option<String>,
    /// Seconds to wait for the model.
    #[arg(long, default_value_t = 60.0)]
    pub vlm_timeout_s: f32,
    /// Accept a plan that does not reach the goal (status "closest": it ends where the
    /// goal is nearest in reach) with exit code 0; without it such a plan exits with 3.
    #[arg(long)]
    pub allow_partial: bool,
    /// Worlds sampled from the perception model to estimate the plan's violation
    /// probability (0: no estimate).
    #[arg(long, default_value_t = 32, value_parser = clap::value_parser!(u32).range(0..=1024))]
    pub samples: u32,
    /// Seed of the sampled worlds.
    #[arg(long, default_value_t = 1)]
    pub risk_seed: u64,
    /// A perception model parameter, e.g. --perception depth_scale=0.05 (repeatable):
    /// depth_scale (σ of the log depth scale), depth_noise (least per-pixel depth noise,
    /// relative), mask_px (σ of the mask boundary, pixels), thickness (σ of the log unseen
    /// thickness).
    #[arg(long = "perception", value_name = "NAME=VALUE")]
    pub perception: Vec<String>,
}

impl PlannerArgs {
    /// The perception model the flags ask for, `None` with `--samples 0`.
    pub fn perception_model(&self) -> anyhow::Result<Option<PerceptionModel>> {
        let mut m = PerceptionModel {
            samples: self.samples as usize,
            seed: self.risk_seed,
            ..Default::default()
        };
        for a in &self.perception {
            let (name, value) = a
                .split_once('=')
                .with_context(|| format!("--perception {a}: expected NAME=VALUE"))?;
            let v: f32 = value
                .trim()
                .parse()
                .with_context(|| format!("--perception {a}: {value:?} is not a number"))?;
            let slot = match name.trim() {
                "depth_scale" => &mut m.depth_scale,
                "depth_noise" => &mut m.depth_noise,
                "mask_px" => &mut m.mask_px,
                "thickness" => &mut m.thickness,
                other => bail!(
                    "--perception {a}: unknown parameter {other:?}; known: depth_scale, \
                     depth_noise, mask_px, thickness"
                ),
            };
            *slot = v;
        }
        m.validate()
            .map_err(|e| anyhow::anyhow!("--perception: {e}"))?;
        Ok((m.samples > 0).then_some(m))
    }

    /// The files these options read (besides the scene): inputs no output may replace.
    pub fn input_files(&self) -> Vec<&Path> {
        self.route_stroke.iter().map(PathBuf::as_path).collect()
    }

    /// An error (exit code 3) when `plan` does not reach its goal and partial plans are
    /// not allowed; `written` is where the plan was saved for inspection, if anywhere.
    pub fn accept(
        &self,
        plan: &optiworld::Plan,
        written: Option<&std::path::Path>,
    ) -> anyhow::Result<()> {
        match plan.unreached() {
            Some(why) if !self.allow_partial => Err(super::PartialPlan {
                why,
                written: written.map(std::path::Path::to_path_buf),
            }
            .into()),
            _ => Ok(()),
        }
    }
}

pub fn parse_floats<const N: usize>(s: &str, what: &str) -> anyhow::Result<[f32; N]> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    if parts.len() != N {
        bail!("{what} needs {N} comma-separated numbers, got {s:?}");
    }
    let mut out = [0f32; N];
    for (o, p) in out.iter_mut().zip(parts) {
        *o = p
            .parse()
            .with_context(|| format!("{what}: {p:?} is not a number"))?;
        if !o.is_finite() {
            bail!("{what}: {p:?} is not finite");
        }
    }
    Ok(out)
}

/// Height of a `--via-pixel` via-point above its surface when none is given, metres.
pub const DEFAULT_VIA_HEIGHT_M: f32 = 0.03;

impl PlannerArgs {
    /// The via-points of `--via` and `--via-pixel`, in that order.
    fn via_points(&self) -> anyhow::Result<Vec<ViaPoint>> {
        let mut out = Vec::new();
        for v in &self.via {
            out.push(ViaPoint {
                pixel: None,
                point: Some(parse_floats::<3>(v, "--via")?),
                height_m: 0.0,
            });
        }
        for v in &self.via_pixel {
            let parts = v.split(',').count();
            let (u, px, height_m) = if parts == 3 {
                let [u, px, h] = parse_floats::<3>(v, "--via-pixel")?;
                (u, px, h)
            } else {
                let [u, px] = parse_floats::<2>(v, "--via-pixel")?;
                (u, px, DEFAULT_VIA_HEIGHT_M)
            };
            if u < 0.0 || px < 0.0 || u > u32::MAX as f32 || px > u32::MAX as f32 {
                bail!("--via-pixel {v:?}: pixel coordinates must be non-negative");
            }
            if !(0.0..=optiworld::scene::annotation::MAX_VIA_HEIGHT_M).contains(&height_m) {
                bail!(
                    "--via-pixel {v:?}: the height must be within 0..={} m",
                    optiworld::scene::annotation::MAX_VIA_HEIGHT_M
                );
            }
            out.push(ViaPoint {
                pixel: Some([u as u32, px as u32]),
                point: None,
                height_m,
            });
        }
        Ok(out)
    }

    /// Where `--roles vlm` asks (`None` for the rules): the endpoint, the model and the
    /// timeout, from the flags or `OPTIWORLD_VLM_URL` / `OPTIWORLD_VLM_MODEL`.
    pub fn vlm(&self) -> anyhow::Result<Option<VlmConfig>> {
        if self.roles != RolesFrom::Vlm {
            return Ok(None);
        }
        let env = |k: &str| std::env::var(k).ok().filter(|v| !v.is_empty());
        let Some(url) = self.vlm_url.clone().or_else(|| env("OPTIWORLD_VLM_URL")) else {
            bail!("--roles vlm needs --vlm-url (or OPTIWORLD_VLM_URL)");
        };
        let model = self
            .vlm_model
            .clone()
            .or_else(|| env("OPTIWORLD_VLM_MODEL"))
            .unwrap_or_else(|| optiworld::world::vlm::DEFAULT_MODEL.to_string());
        if !(self.vlm_timeout_s.is_finite() && self.vlm_timeout_s > 0.0) {
            bail!("--vlm-timeout-s must be a positive number of seconds");
        }
        Ok(Some(VlmConfig {
            url,
            model,
            timeout: std::time::Duration::from_secs_f32(self.vlm_timeout_s.min(3600.0)),
        }))
    }

    /// The request these options make on `scene`, with the labels' roles from where
    /// `--roles` says: the flags read ([`PlannerArgs::request`]), then, with `--roles
    /// vlm`, the model asked.
    pub fn request_with_roles(&self, scene: &Scene) -> anyhow::Result<PlanRequest> {
        let mut req = self.request(scene)?;
        if let Some(cfg) = self.vlm()? {
            ask_vlm_roles(scene, &mut req.annotation, &cfg);
        }
        Ok(req)
    }

    /// The request these options make on `scene`: the flags read and checked against
    /// the scene and nothing asked of anyone.
    pub fn request(&self, scene: &Scene) -> anyhow::Result<PlanRequest> {
        if !(4..=MAX_FRAMES).contains(&self.frames) {
            bail!("--frames {}: must be within 4..={MAX_FRAMES}", self.frames);
        }
        let mut ann = scene.annotation.clone();
        if let Some(o) = self.object {
            if scene.label(o).is_none() {
                bail!("label {o} does not exist in {}", scene.dir.display());
            }
            ann.object = Some(o);
        }
        let mut goal_index = self.goal_index;
        if let Some(g) = &self.goal {
            ann.goals = vec![Goal {
                pixel: None,
                point: Some(parse_floats::<3>(g, "--goal")?),
            }];
            goal_index = 0;
        } else if let Some(g) = &self.goal_pixel {
            let [u, v] = parse_floats::<2>(g, "--goal-pixel")?;
            if u < 0.0 || v < 0.0 {
                bail!("--goal-pixel must be non-negative");
            }
            ann.goals = vec![Goal {
                pixel: Some([u as u32, v as u32]),
                point: None,
            }];
            goal_index = 0;
        }
        if self.no_via {
            ann.via_points.clear();
        } else if !self.via.is_empty() || !self.via_pixel.is_empty() {
            ann.via_points = self.via_points()?;
        }
        if let Some(path) = &self.route_stroke {
            ann.route = Some(optiworld::scene::RouteSketch::load(path)?);
        }
        if self.no_rotation {
            ann.goal_rotation = None;
        } else if let Some(deg) = self.goal_yaw {
            ann.goal_rotation = Some(GoalRotation::YawDeg(deg));
        } else if let Some(v) = &self.goal_rotation {
            ann.goal_rotation = Some(GoalRotation::AxisAngleDeg(parse_floats::<3>(
                v,
                "--goal-rotation",
            )?));
        }
        if let Some(r) = &ann.goal_rotation {
            r.validate()
                .map_err(|e| anyhow::anyhow!("--goal-yaw/--goal-rotation: {e}"))?;
        }
        if self.allow_tilt {
            ann.allow_tilt = true;
        }
        if goal_index >= ann.goals.len().max(1) {
            bail!(
                "--goal-index {goal_index} but the annotation has {} goal(s)",
                ann.goals.len()
            );
        }
        for s in &self.set {
            ann.weights
                .set_from_str(s)
                .with_context(|| format!("--set {s}"))?;
        }
        ann.validate()
            .map_err(|e| anyhow::anyhow!("the plan request: {e}"))?;
        Ok(PlanRequest {
            frames: self.frames,
            risk: self.perception_model()?,
            ..PlanRequest::for_goal(ann, self.variant, goal_index)
        })
    }
}

/// Asks the model at `cfg` for the roles of `scene`'s labels and stores its answer in
/// `annotation` as label overrides marked with the model's name; what it leaves out or
/// gets wrong stays with the rules, and where it cannot be reached the rules decide all
/// (each said on stderr).
fn ask_vlm_roles(scene: &Scene, annotation: &mut optiworld::Annotation, cfg: &VlmConfig) {
    match optiworld::world::vlm::ask(scene, annotation, cfg) {
        Ok(answer) => {
            for d in &answer.dropped {
                eprintln!("note: VLM answer: {d} (the rules decide that label)");
            }
            let mark = optiworld::world::vlm::source_mark(&cfg.model);
            optiworld::world::vlm::apply(annotation, &answer, &mark);
        }
        Err(e) => eprintln!("warning: VLM roles unavailable, using the rules: {e}"),
    }
}
