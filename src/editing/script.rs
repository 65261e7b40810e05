//! Headless scripts: the steps the headless editor runs (`view --script`), as data.
//!
//! Parsing and validation live in the core so the CLI can refuse a bad script before
//! starting a renderer, and so the fuzz target exercises the same code the editor runs.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::invalid::InvalidValue;
use crate::plan::Variant;
use crate::scene::Role;

/// A camera step: a named view or orbit angles (degrees).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(untagged)]
pub enum CameraStep {
    /// `"photo"`, `"top"` or `"focus"`.
    Named(String),
    Orbit {
        yaw: f32,
        pitch: f32,
        #[serde(default)]
        distance: Option<f32>,
    },
}

/// One script step. See `assets/headless_example.json`.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(rename_all = "snake_case")]
pub enum Step {
    LoadAnnotation(PathBuf),
    SelectObject(u16),
    SetGoal {
        #[serde(default)]
        pixel: Option<[u32; 2]>,
        #[serde(default)]
        point: Option<[f32; 3]>,
        #[serde(default)]
        add: bool,
    },
    /// Append a via-point: `{"via": {"pixel": [u, v], "height_m": 0.08}}` (or a scene
    /// `point`).
    Via {
        #[serde(default)]
        pixel: Option<[u32; 2]>,
        #[serde(default)]
        point: Option<[f32; 3]>,
        #[serde(default)]
        height_m: f32,
    },
    /// Drag frame position `frame` of the current plan over the surface seen at image
    /// pixel `to_pixel`, `height_m` above it: a via-point inserted where the path passes
    /// that frame, as a drag in the editor makes it.
    DragPath {
        frame: usize,
        to_pixel: [u32; 2],
        #[serde(default)]
        height_m: f32,
    },
    /// Remove every via-point: `{"clear_via": {}}`.
    ClearVia {},
    /// Sketch the route on the image: `{"sketch_route": {"points": [[u, v], …],
    /// "height_m": 0.05}}`; an empty list removes it.
    SketchRoute {
        points: Vec<[f32; 2]>,
        #[serde(default)]
        height_m: f32,
    },
    /// Turn the object at the goal: `{"goal_rotation": {"yaw_deg": 90}}` or
    /// `{"goal_rotation": {"axis_angle_deg": [0, -30, 0]}}`; `null` removes the turn.
    GoalRotation(Option<crate::scene::GoalRotation>),
    /// Let an object that carries liquid tilt (pouring): `{"allow_tilt": true}`.
    AllowTilt(bool),
    /// A brush stroke: screen points in image pixels, radius in pixels.
    Paint {
        points: Vec<[f32; 2]>,
        radius: f32,
        #[serde(default = "default_role")]
        role: Role,
        #[serde(default = "default_risk")]
        risk: f32,
        #[serde(default)]
        erase: bool,
    },
    /// Grow a segment from image pixels and add it as a label:
    /// `{"segment": {"pixels": [[408, 72]], "name": "bottle of oil", "object": true}}`.
    Segment {
        pixels: Vec<[u32; 2]>,
        name: String,
        /// Also make it the object to move.
        #[serde(default)]
        object: bool,
        /// Largest depth step between neighbours, as a fraction of the depth.
        #[serde(default)]
        tolerance: Option<f32>,
    },
    /// Add the proposed supports and objects as labels: `{"propose_labels": {}}`.
    ProposeLabels {},
    /// `{"rename_label": {"id": 3, "name": "shelf board"}}`.
    RenameLabel {
        id: u16,
        name: String,
    },
    /// `{"delete_label": {"id": 3}}`.
    DeleteLabel {
        id: u16,
    },
    /// Paint pixels into (or out of) a label with the brush: screen points as in `paint`.
    LabelPaint {
        id: u16,
        points: Vec<[f32; 2]>,
        radius: f32,
        #[serde(default)]
        erase: bool,
    },
    /// Weights by name, e.g. `{"set": {"safe": 0.0}}`.
    Set(BTreeMap<String, f32>),
    Variant(Variant),
    /// `photo`, `role`, `risk`, `cost`.
    ColorMode(String),
    /// `off`, `slice`, `terrain`; `slice_quantity` `potential`/`stretch`.
    Landscape(String),
    SliceQuantity(String),
    Camera(CameraStep),
    Frame(usize),
    /// `speed`, `risk` (by each frame's violation probability) or `flat` (a single
    /// colour, for pixel tests).
    PathColor(String),
    /// Show or hide the side panels.
    Panels(bool),
    WaitPlan,
    /// Run the sweep tool and wait for it: `{"sweep": {"name": "safe", "start": 0, "stop": 3, "steps": 3}}`.
    Sweep {
        name: String,
        start: f32,
        stop: f32,
        steps: usize,
    },
    Screenshot(String),
    /// A key pressed as a person presses it, through the editor's own keyboard handling:
    /// `{"key": "O"}`, `{"key": "Ctrl+E"}`, `{"key": "Enter"}` ([`KeyChord`]).
    Key(String),
    /// A left click as a person makes it, through the pointer, the pick and the tool in
    /// use: at a point of the rendered image (`at`, image pixels), or where the view
    /// shows pixel `pixel` of the scene's image; Shift or Ctrl held as asked.
    Click {
        #[serde(default)]
        at: Option<[f32; 2]>,
        #[serde(default)]
        pixel: Option<[u32; 2]>,
        #[serde(default)]
        shift: bool,
        #[serde(default)]
        ctrl: bool,
    },
    ExportDas(PathBuf),
    /// Save the annotation to the scene's file (fails the script if the file changed on
    /// disk since it was opened).
    Save,
    /// Write the autosave of unsaved edits now.
    Autosave,
    Quit,
}

/// The keys a [`Step::Key`] can name (besides the modifiers): letters, digits, `F1`–`F12`
/// and these.
pub const NAMED_KEYS: &[&str] = &[
    "Enter",
    "Escape",
    "Space",
    "Tab",
    "Backspace",
    "Delete",
    "Left",
    "Right",
    "Up",
    "Down",
    "PageUp",
    "PageDown",
    "Slash",
];

/// A key with its modifiers, as a [`Step::Key`] names it: `Ctrl+Shift+Z`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct KeyChord {
    pub ctrl: bool,
    pub shift: bool,
    pub alt: bool,
    /// `A`–`Z`, `0`–`9`, `F1`–`F12` or one of [`NAMED_KEYS`].
    pub key: String,
}

impl KeyChord {
    /// Reads `Ctrl+E`, `shift+/`… (modifiers in any case and order, `+`-separated).
    pub fn parse(text: &str) -> Result<KeyChord, String> {
        let mut chord = KeyChord {
            ctrl: false,
            shift: false,
            alt: false,
            key: String::new(),
        };
        let parts: Vec<&str> = text.split('+').map(str::trim).collect();
        let (key, modifiers) = parts.split_last().ok_or("no key")?;
        for m in modifiers {
            match m.to_ascii_lowercase().as_str() {
                "ctrl" | "control" => chord.ctrl = true,
                "shift" => chord.shift = true,
                "alt" => chord.alt = true,
                other => return Err(format!("unknown modifier {other:?} (Ctrl, Shift, Alt)")),
            }
        }
        let single = key.len() == 1 && key.chars().all(|c| c.is_ascii_alphanumeric());
        let function = key
            .strip_prefix(['F', 'f'])
            .and_then(|n| n.parse::<u8>().ok())
            .is_some_and(|n| (1..=12).contains(&n));
        chord.key = if single || function {
            key.to_ascii_uppercase()
        } else if let Some(named) = NAMED_KEYS.iter().find(|n| n.eq_ignore_ascii_case(key)) {
            named.to_string()
        } else if *key == "/" {
            "Slash".into()
        } else {
            return Err(format!(
                "unknown key {key:?} (a letter, a digit, F1–F12, {})",
                NAMED_KEYS.join(", ")
            ));
        };
        Ok(chord)
    }
}

fn default_role() -> Role {
    Role::SafetyHazard
}

fn default_risk() -> f32 {
    0.9
}

/// A headless script.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Script {
    /// Render size (default 1280×720).
    #[serde(default = "default_size")]
    pub size: [u32; 2],
    /// Per-step timeout in seconds.
    #[serde(default = "default_timeout")]
    pub timeout_s: f32,
    pub steps: Vec<Step>,
}

fn default_size() -> [u32; 2] {
    [1280, 720]
}

fn default_timeout() -> f32 {
    120.0
}

/// Why a script could not be read.
#[derive(Debug, thiserror::Error)]
pub enum ScriptError {
    #[error("{path}: {source}")]
    Read {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{path}: invalid script: {source}")]
    Json {
        path: PathBuf,
        source: serde_json::Error,
    },
    #[error("{path}: invalid script: {source}")]
    Invalid { path: PathBuf, source: InvalidValue },
}

impl Script {
    /// Reads a script (JSON) and checks it ([`Script::validate`]).
    pub fn load(path: &Path) -> Result<Script, ScriptError> {
        let path_buf = || path.to_path_buf();
        let text = crate::files::read_text(path).map_err(|source| ScriptError::Read {
            path: path_buf(),
            source,
        })?;
        let script: Script = serde_json::from_str(&text).map_err(|source| ScriptError::Json {
            path: path_buf(),
            source,
        })?;
        script.validate().map_err(|source| ScriptError::Invalid {
            path: path_buf(),
            source,
        })?;
        Ok(script)
    }

    /// Checks what a script may ask for: a render size of 64..=8192 per side, a step
    /// timeout within (0, 3600] s, sweeps of at most 256 steps, screenshot names and
    /// export folders inside the output folder.
    pub fn validate(&self) -> Result<(), InvalidValue> {
        let [w, h] = self.size;
        if !(64..=8192).contains(&w) || !(64..=8192).contains(&h) {
            return Err(InvalidValue::new(
                format!("size {w}x{h}"),
                "each side must be within 64..=8192",
            ));
        }
        if !self.timeout_s.is_finite() || self.timeout_s <= 0.0 || self.timeout_s > 3600.0 {
            return Err(InvalidValue::new(
                format!("timeout_s {}", self.timeout_s),
                "must be within (0, 3600] seconds",
            ));
        }
        for (i, step) in self.steps.iter().enumerate() {
            step.validate()
                .map_err(|why| InvalidValue::new(format!("step {i}"), why))?;
        }
        Ok(())
    }
}

impl Step {
    /// Why this step cannot run, if it cannot (its values out of range or not finite).
    fn validate(&self) -> Result<(), String> {
        match self {
            Step::Sweep {
                steps, start, stop, ..
            } if *steps == 0 || *steps > 256 || !start.is_finite() || !stop.is_finite() => {
                Err("sweep needs 1..=256 steps and finite start/stop".into())
            }
            Step::Screenshot(name) => {
                crate::paths::check_relative(name).map_err(|e| format!("screenshot {e}"))
            }
            Step::Paint {
                points,
                radius,
                risk,
                ..
            } => {
                check_brush("paint", *radius, points)?;
                if !(0.0..=1.0).contains(risk) {
                    return Err(format!("paint risk {risk} must be within [0, 1]"));
                }
                Ok(())
            }
            Step::Key(chord) => KeyChord::parse(chord)
                .map(|_| ())
                .map_err(|e| format!("key {e}")),
            Step::Click { at, pixel, .. } => {
                let point_ok = at.is_none_or(|p| p.iter().all(|c| c.is_finite()));
                if at.is_some() == pixel.is_some() || !point_ok {
                    return Err(
                        "click needs either a finite `at` (image point) or a `pixel`".into(),
                    );
                }
                Ok(())
            }
            Step::ExportDas(dir) => crate::paths::check_relative(&dir.to_string_lossy())
                .map_err(|e| format!("export_das {e}")),
            Step::Segment {
                pixels, tolerance, ..
            } => {
                if pixels.is_empty() {
                    return Err("segment needs at least one pixel".into());
                }
                match tolerance {
                    Some(t) if !(t.is_finite() && *t > 0.0 && *t <= 1.0) => {
                        Err(format!("segment tolerance {t} must be in (0, 1]"))
                    }
                    _ => Ok(()),
                }
            }
            Step::Via {
                pixel,
                point,
                height_m,
            } => {
                let via = crate::scene::ViaPoint {
                    pixel: *pixel,
                    point: *point,
                    height_m: *height_m,
                };
                let probe = crate::scene::Annotation {
                    via_points: vec![via],
                    ..Default::default()
                };
                probe.validate().map_err(|e| e.to_string())
            }
            Step::SketchRoute { points, height_m } if !points.is_empty() => {
                let route = crate::scene::RouteSketch {
                    points: points.clone(),
                    height_m: *height_m,
                };
                route.validate().map_err(|e| e.to_string())
            }
            Step::GoalRotation(Some(rotation)) => rotation.validate().map_err(|e| e.to_string()),
            Step::DragPath { height_m, .. } => {
                let max = crate::scene::annotation::MAX_VIA_HEIGHT_M;
                if !(0.0..=max).contains(height_m) {
                    return Err(format!(
                        "drag_path height_m {height_m} must be within 0..={max}"
                    ));
                }
                Ok(())
            }
            Step::LabelPaint { points, radius, .. } => check_brush("label_paint", *radius, points),
            _ => Ok(()),
        }
    }
}

/// A brush stroke's radius (pixels) and points: within (0, 4096] and finite.
fn check_brush(what: &str, radius: f32, points: &[[f32; 2]]) -> Result<(), String> {
    if !(radius.is_finite() && radius > 0.0 && radius <= 4096.0) {
        return Err(format!(
            "{what} radius {radius} must be within (0, 4096] pixels"
        ));
    }
    match points.iter().find(|p| !p.iter().all(|c| c.is_finite())) {
        Some(p) => Err(format!("{what} point {p:?} is not finite")),
        None => Ok(()),
    }
}
