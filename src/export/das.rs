//! Diffusion as Shader inputs (appendix "Generation"; facts in shared/reference/formats.md):
//! the 720×480 first frame, the 49-frame tracking video, the prompt, the per-frame object
//! motions and the exact `demo.py` command.
//!
//! The tracking video follows DaS's MoGe path (`visualize_tracking_moge`) to the pixel:
//! - every valid point-map pixel is a point, coloured once from frame 0 on the output grid:
//!   R = column, G = row (numpy's `linspace(0, 255, n)` over the columns and rows the fit
//!   frames into 720×480, truncated to `uint8`), B = inverse depth normalised by the 2nd
//!   and 98th percentiles (numpy's linear percentile) of the framed points, clipped, ×255,
//!   truncated;
//! - per frame the object's points get the planned rigid motion M_t (DaS's
//!   `M_t = T(c)·A_t·T(−c)`: the object turned by R_t about its centroid c and carried
//!   along the path), the rest stay static; a moved point is M_t·p evaluated in double
//!   precision and rounded to single;
//! - projection with the scene intrinsics rescaled to 720×480; pixel = truncation of
//!   (u, v), kept when 0 ≤ u < 720 and 0 < v < 480; a filled 3×3 square clipped to the
//!   frame; painter's order far → near, no z-buffer; black background.
//!
//! `object_motions.json` is this project's file (no DaS code reads a motions file): 49
//! row-major 4×4 matrices M_t, metric, in the scene's OpenCV camera frame, mapping an
//! object point at frame 0 to frame t as p′ = M_t·p (homogeneous). They are DaS's
//! `M_t = T(c)·A_t·T(−c)` with A_t = [R_t | Δ_t]: p′ = R_t (p − c) + c + Δ_t, c the
//! object's centroid in frame 0 (`plan.json`'s `start`), R_t the plan's rotation at frame
//! t (I when the object does not turn) and Δ_t = frames[t] − frames[0]; so the upper
//! left 3×3 block is R_t and the last column c + Δ_t − R_t c. DaS's own `apply_motion`
//! works in MoGe-v1 units with x and y translation divided by the image size; these
//! matrices are not in those units.
//!
//! Points are sorted by depth once: the background never moves and a translation shifts
//! all object depths equally, so each frame merges two presorted lists in O(n). A turned
//! object's points are sorted again per frame (far first; points of equal depth in their
//! frame-0 order), then merged with the background's (the background first where depths
//! are equal).

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::ExportError;
pub use super::prompt::{PromptFrom, das_prompt, one_line};
use super::video;
use crate::math::{Vec3, vec3};
use crate::plan::Plan;
use crate::scene::{Intrinsics, Scene};

/// DaS's frame size.
pub const DAS_WIDTH: u32 = 720;
pub const DAS_HEIGHT: u32 = 480;
/// DaS's frame count (one constant: the planner resamples to it).
pub use crate::plan::time_law::DAS_FRAMES;
/// fps written to the MP4 (DaS uses 8 for image input; the model ignores it).
pub const DAS_FPS: u32 = 8;

/// How the scene image is framed into 720×480.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Fit {
    /// Resize without keeping the aspect ratio, exactly as DaS's `demo.py` does.
    #[default]
    Stretch,
    /// Centre-crop to 3:2, then resize; intrinsics shifted and scaled to match.
    Crop,
}

impl Fit {
    /// Parses `stretch` / `crop`.
    pub fn parse(s: &str) -> Option<Fit> {
        match s {
            "stretch" => Some(Fit::Stretch),
            "crop" => Some(Fit::Crop),
            _ => None,
        }
    }

    /// The crop window `(x0, y0, w, h)` in source pixels.
    pub fn window(self, width: u32, height: u32) -> (u32, u32, u32, u32) {
        match self {
            Fit::Stretch => (0, 0, width, height),
            Fit::Crop => {
                let target = DAS_WIDTH as f64 / DAS_HEIGHT as f64;
                let aspect = width as f64 / height as f64;
                if aspect > target {
                    let w = (height as f64 * target).round() as u32;
                    ((width - w) / 2, 0, w, height)
                } else {
                    let h = (width as f64 / target).round() as u32;
                    (0, (height - h) / 2, width, h)
                }
            }
        }
    }

    /// Intrinsics of the 720×480 output.
    pub fn intrinsics(self, k: &Intrinsics) -> Intrinsics {
        let (x0, y0, w, h) = self.window(k.width, k.height);
        k.cropped(x0 as f32, y0 as f32, w, h)
            .resized(DAS_WIDTH, DAS_HEIGHT)
    }
}

/// The first frame as DaS sees it (720×480).
pub fn first_frame(scene: &Scene, fit: Fit) -> image::RgbImage {
    let (x0, y0, w, h) = fit.window(scene.width as u32, scene.height as u32);
    let view = image::imageops::crop_imm(&scene.image, x0, y0, w, h).to_image();
    image::imageops::resize(
        &view,
        DAS_WIDTH,
        DAS_HEIGHT,
        image::imageops::FilterType::Triangle,
    )
}

/// numpy's `np.percentile(values, q)` with linear interpolation, on sorted values.
pub fn percentile_sorted(sorted: &[f32], q: f64) -> f32 {
    if sorted.is_empty() {
        return 0.0;
    }
    let pos = q / 100.0 * (sorted.len() - 1) as f64;
    let lo = pos.floor() as usize;
    let hi = pos.ceil() as usize;
    let t = pos - lo as f64;
    (sorted[lo] as f64 * (1.0 - t) + sorted[hi] as f64 * t) as f32
}

/// Points of the tracking video: position, fixed colour, whether it moves.
pub struct TrackingPoints {
    /// Static points sorted far → near.
    pub statics: Vec<([f32; 3], [u8; 3])>,
    /// Object points sorted far → near.
    pub moving: Vec<([f32; 3], [u8; 3])>,
}

/// numpy's `np.linspace(0, 255, n)[k]` cast to `uint8` (DaS's R and G ramps): `k·step`
/// in double precision, the last value exactly 255, truncated. `k` outside `0..n` is
/// clamped (a pixel outside the crop window takes the nearest edge's colour).
pub fn ramp(k: i64, n: u32) -> u8 {
    if n < 2 || k <= 0 {
        return 0;
    }
    if k >= n as i64 - 1 {
        return 255;
    }
    let step = 255.0 / (n - 1) as f64;
    (k as f64 * step) as u8
}

/// DaS colours for every valid point; `moving(i)` says which pixels belong to the object.
///
/// DaS computes its colours on the 720×480 grid it renders to, so they are taken over the
/// part of the point map `fit` frames into the output: R and G run 0 → 255 across the
/// window's columns and rows, and the B percentiles are those of the points inside it.
/// Colours are truncated as DaS's `uint8` casts do.
pub fn tracking_points(scene: &Scene, fit: Fit, moving: impl Fn(usize) -> bool) -> TrackingPoints {
    let w = scene.width;
    let (x0, y0, ww, wh) = fit.window(scene.width as u32, scene.height as u32);
    let inside = |i: usize| {
        let (x, y) = ((i % w) as u32, (i / w) as u32);
        x >= x0 && x < x0 + ww && y >= y0 && y < y0 + wh
    };
    let mut inv: Vec<f32> = scene
        .valid_indices()
        .filter(|&i| inside(i))
        .map(|i| 1.0 / scene.points[i][2])
        .filter(|v| v.is_finite())
        .collect();
    inv.sort_by(f32::total_cmp);
    let p2 = percentile_sorted(&inv, 2.0) as f64;
    let p98 = percentile_sorted(&inv, 98.0) as f64;
    let span = (p98 - p2).max(1e-12);
    let mut statics = Vec::new();
    let mut movers = Vec::new();
    for i in scene.valid_indices() {
        let p = scene.points[i];
        if p[2] <= 0.0 {
            continue;
        }
        let (x, y) = ((i % w) as i64, (i / w) as i64);
        let b = ((1.0 / p[2] as f64 - p2) / span).clamp(0.0, 1.0);
        let color = [
            ramp(x - x0 as i64, ww),
            ramp(y - y0 as i64, wh),
            (b * 255.0) as u8,
        ];
        if moving(i) {
            movers.push((p, color));
        } else {
            statics.push((p, color));
        }
    }
    // Far first; a stable sort keeps pixel order among equal depths.
    statics.sort_by(|a, b| b.0[2].total_cmp(&a.0[2]));
    movers.sort_by(|a, b| b.0[2].total_cmp(&a.0[2]));
    TrackingPoints {
        statics,
        moving: movers,
    }
}

/// DaS's `draw_rectangle(side_length=2)` at a projected point: the pixel is the
/// truncation of (u, v), kept when `0 ≤ u < W` and `0 < v < H` (DaS's `valid_mask`, row 0
/// excluded as there), and the filled 3×3 square around it is clipped to the frame.
#[inline]
fn splat(frame: &mut [u8], k: &Intrinsics, p: [f32; 3], c: [u8; 3]) {
    if p[2] <= 1e-6 {
        return;
    }
    let u = k.fx * p[0] / p[2] + k.cx;
    let v = k.fy * p[1] / p[2] + k.cy;
    if !(u.is_finite() && v.is_finite()) {
        return;
    }
    // Truncation toward zero, as numpy's `astype(int)`.
    let (px, py) = (u as i64, v as i64);
    let (w, h) = (k.width as i64, k.height as i64);
    if px < 0 || px >= w || py <= 0 || py >= h {
        return;
    }
    for y in (py - 1).max(0)..=(py + 1).min(h - 1) {
        let row = (y * w) as usize;
        for x in (px - 1).max(0)..=(px + 1).min(w - 1) {
            let o = (row + x as usize) * 3;
            frame[o..o + 3].copy_from_slice(&c);
        }
    }
}

/// Renders one tracking frame (RGB, `k.width`×`k.height`) with the object translated by `shift`.
pub fn render_frame(points: &TrackingPoints, k: &Intrinsics, shift: Vec3) -> Vec<u8> {
    let mut frame = vec![0u8; (k.width * k.height * 3) as usize];
    let (mut i, mut j) = (0, 0);
    let (s, m) = (&points.statics, &points.moving);
    let moved = |p: [f32; 3]| [p[0] + shift.x, p[1] + shift.y, p[2] + shift.z];
    while i < s.len() || j < m.len() {
        let take_static = j >= m.len() || (i < s.len() && s[i].0[2] >= m[j].0[2] + shift.z);
        if take_static {
            splat(&mut frame, k, s[i].0, s[i].1);
            i += 1;
        } else {
            splat(&mut frame, k, moved(m[j].0), m[j].1);
            j += 1;
        }
    }
    frame
}

/// Frame `t`'s position of an object point: `m·p` in double precision, rounded to single.
#[inline]
pub fn moved(m: &[[f32; 4]; 4], p: [f32; 3]) -> [f32; 3] {
    let (x, y, z) = (p[0] as f64, p[1] as f64, p[2] as f64);
    let row =
        |r: &[f32; 4]| (r[0] as f64 * x + r[1] as f64 * y + r[2] as f64 * z + r[3] as f64) as f32;
    [row(&m[0]), row(&m[1]), row(&m[2])]
}

/// Whether the motion `m` only translates (its 3×3 block is exactly the identity).
fn translates_only(m: &[[f32; 4]; 4]) -> bool {
    (0..3).all(|i| (0..3).all(|j| m[i][j] == if i == j { 1.0 } else { 0.0 }))
}

/// Renders one tracking frame (RGB, `k.width`×`k.height`) with the object moved by `m`
/// (an `object_motions.json` matrix).
pub fn render_frame_moved(points: &TrackingPoints, k: &Intrinsics, m: &[[f32; 4]; 4]) -> Vec<u8> {
    if translates_only(m) {
        return render_frame(points, k, Vec3::new(m[0][3], m[1][3], m[2][3]));
    }
    let mut movers: Vec<([f32; 3], [u8; 3])> = points
        .moving
        .iter()
        .map(|(p, c)| (moved(m, *p), *c))
        .collect();
    // Far first; the stable sort keeps the frame-0 order among equal depths.
    movers.sort_by(|a, b| b.0[2].total_cmp(&a.0[2]));
    let mut frame = vec![0u8; (k.width * k.height * 3) as usize];
    let (mut i, mut j) = (0, 0);
    let s = &points.statics;
    while i < s.len() || j < movers.len() {
        let take_static = j >= movers.len() || (i < s.len() && s[i].0[2] >= movers[j].0[2]);
        if take_static {
            splat(&mut frame, k, s[i].0, s[i].1);
            i += 1;
        } else {
            splat(&mut frame, k, movers[j].0, movers[j].1);
            j += 1;
        }
    }
    frame
}

/// Renders all frames for per-frame object motions (`object_motions.json`'s matrices),
/// in parallel over the cores.
pub fn render_motions(
    points: &TrackingPoints,
    k: &Intrinsics,
    motions: &[[[f32; 4]; 4]],
) -> Vec<Vec<u8>> {
    let threads = crate::parallel::cores().clamp(1, 8);
    let chunk = motions.len().div_ceil(threads).max(1);
    std::thread::scope(|s| {
        let handles: Vec<_> = motions
            .chunks(chunk)
            .map(|part| {
                s.spawn(move || {
                    part.iter()
                        .map(|m| render_frame_moved(points, k, m))
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        handles
            .into_iter()
            .flat_map(|h| h.join().unwrap_or_default())
            .collect()
    })
}

/// Per-frame object translations of a plan (frame t minus frame 0), scene frame.
pub fn plan_shifts(plan: &Plan) -> Vec<Vec3> {
    let f = plan.frame_points();
    let Some(&p0) = f.first() else {
        return Vec::new();
    };
    f.iter().map(|p| p - p0).collect()
}

/// DaS's `[T,4,4]` object motions of a plan: M_t = T(c)·A_t·T(−c), p′ = R_t (p − c) + c +
/// Δ_t (see the module's documentation); `[I | Δ_t]` for an object that does not turn.
pub fn plan_motions(plan: &Plan) -> Vec<[[f32; 4]; 4]> {
    let shifts = plan_shifts(plan);
    if plan.rotations.is_empty() {
        return shifts
            .iter()
            .map(|d| {
                [
                    [1.0, 0.0, 0.0, d.x],
                    [0.0, 1.0, 0.0, d.y],
                    [0.0, 0.0, 1.0, d.z],
                    [0.0, 0.0, 0.0, 1.0],
                ]
            })
            .collect();
    }
    let c = vec3(plan.start);
    shifts
        .iter()
        .zip(plan.frame_rotations())
        .map(|(d, r)| {
            let t = c + d - r * c;
            [
                [r[(0, 0)], r[(0, 1)], r[(0, 2)], t.x],
                [r[(1, 0)], r[(1, 1)], r[(1, 2)], t.y],
                [r[(2, 0)], r[(2, 1)], r[(2, 2)], t.z],
                [0.0, 0.0, 0.0, 1.0],
            ]
        })
        .collect()
}

/// Options of a DaS export.
#[derive(Clone, Debug, Default)]
pub struct DasOptions {
    pub fit: Fit,
    /// The prompt as given (never empty); `prompt_from` decides otherwise.
    pub prompt: Option<String>,
    /// Caption (default) or instruction.
    pub prompt_from: PromptFrom,
}

/// What was written.
#[derive(Clone, Debug, Serialize)]
pub struct DasExport {
    pub dir: PathBuf,
    pub frames: usize,
    pub render_ms: f64,
    pub encode_ms: f64,
}

/// `text` as one POSIX shell word: single-quoted, with `'` written as `'\''`, so no
/// `$`, backtick or quote in a prompt is ever interpreted by the shell.
pub fn shell_quote(text: &str) -> String {
    format!("'{}'", text.replace('\'', "'\\''"))
}

/// The shell script that runs DaS's `demo.py` on an export folder, from any working
/// directory: `DAS_ROOT=/path/to/DiffusionAsShader sh DIR/das_command.txt`. It runs
/// inside the DaS checkout (DaS loads its own files relative to it) with the export's
/// files given as absolute paths; the video goes to `DIR/outputs/`. `PYTHON` picks the
/// interpreter (default `python`, as DaS's README runs it).
///
/// The prompt is passed as `--prompt=TEXT` (argparse reads a separate word that begins
/// with `-` as an option), `CDPATH` is unset (it would redirect the `cd`s), and `cd --`
/// takes folder names that begin with `-`.
pub fn das_command(prompt: &str) -> String {
    format!(
        "#!/bin/sh\n\
         # Diffusion as Shader on this export: DAS_ROOT=/path/to/DiffusionAsShader sh das_command.txt\n\
         set -e\n\
         unset CDPATH\n\
         here=$(cd -- \"$(dirname -- \"$0\")\" && pwd)\n\
         cd -- \"${{DAS_ROOT:?set DAS_ROOT to your DiffusionAsShader checkout}}\"\n\
         exec \"${{PYTHON:-python}}\" demo.py --input_path \"$here/first_frame.png\" --prompt={} \
         --tracking_path \"$here/tracking.mp4\" --checkpoint_path EXCAI/Diffusion-As-Shader \
         --output_dir \"$here/outputs\"\n",
        shell_quote(prompt)
    )
}

/// The longest DaS prompt, in bytes: Linux passes one argument of at most 128 KiB
/// (`MAX_ARG_STRLEN`), and `--prompt=` with the terminating NUL takes 10 of them. (DaS's
/// T5 encoder reads the first 226 tokens; a prompt this long is a mistake.)
pub const MAX_PROMPT_BYTES: usize = 128 * 1024 - 10;

/// Refuses a prompt DaS cannot be given as one argument.
pub fn check_prompt_length(prompt: &str, file: &Path) -> Result<(), ExportError> {
    if prompt.len() > MAX_PROMPT_BYTES {
        return Err(ExportError::format(
            file,
            format!(
                "the prompt is {} bytes; one command-line argument holds at most \
                 {MAX_PROMPT_BYTES} (DaS reads only its first 226 tokens): shorten it",
                prompt.len()
            ),
        ));
    }
    Ok(())
}

/// Refuses an export folder whose path holds a control character: `sh` strips the
/// trailing newlines of `$(pwd)`, so a folder ending in one would point DaS at a
/// sibling folder, and a newline inside splits the lists DaS reads.
pub fn check_folder_name(dir: &Path) -> Result<(), ExportError> {
    let abs = crate::files::resolve(dir);
    if abs.to_string_lossy().chars().any(char::is_control) {
        return Err(ExportError::format(
            dir,
            "the export folder's path holds a control character (a newline?); DaS's \
             command line cannot name it: choose a plain folder name",
        ));
    }
    Ok(())
}

fn write_text(path: &Path, text: &str) -> Result<(), ExportError> {
    crate::files::write_atomic(path, text.as_bytes()).map_err(Into::into)
}

/// Writes the full DaS input folder for `plan` on `scene`.
pub fn export_das(
    scene: &Scene,
    plan: &Plan,
    options: &DasOptions,
    dir: &Path,
) -> Result<DasExport, ExportError> {
    if plan.frames.len() != DAS_FRAMES {
        return Err(ExportError::format(
            dir,
            format!(
                "the plan to export has {} frame positions; DaS takes {DAS_FRAMES}",
                plan.frames.len()
            ),
        ));
    }
    let prompt = match &options.prompt {
        Some(text) => one_line(text),
        None => das_prompt(scene, plan, options.prompt_from),
    };
    if prompt.is_empty() {
        return Err(ExportError::format(
            dir.join("prompt.txt"),
            "the prompt is empty; DaS needs a text prompt (leave the prompt out for a \
             caption of the motion)",
        ));
    }
    check_plan_object(scene, plan, dir)?;
    check_folder_name(dir)?;
    check_prompt_length(&prompt, &dir.join("prompt.txt"))?;
    // The folder may be the scene's own (the editor's folder dialog): no file written
    // here may be one the scene reads.
    let inputs: Vec<PathBuf> = scene.input_files();
    let inputs: Vec<crate::files::Input> = inputs
        .iter()
        .map(|f| crate::files::Input::File(f))
        .collect();
    for name in DAS_FILES {
        crate::files::check_output_file("the export folder", &dir.join(name), &inputs)?;
    }
    std::fs::create_dir_all(dir).map_err(|e| ExportError::create_folder(dir, e))?;
    write_first_frame(scene, options.fit, &dir.join("first_frame.png"))?;

    let t = std::time::Instant::now();
    let k = options.fit.intrinsics(&scene.intrinsics);
    let object = plan.object;
    let points = tracking_points(scene, options.fit, |i| scene.label_map[i] == object);
    let motions = plan_motions(plan);
    let frames = render_motions(&points, &k, &motions);
    let render_ms = t.elapsed().as_secs_f64() * 1e3;

    let t = std::time::Instant::now();
    let video_path = dir.join("tracking.mp4");
    video::write_mp4(
        &video_path,
        DAS_WIDTH as usize,
        DAS_HEIGHT as usize,
        DAS_FPS,
        &frames,
    )
    .map_err(|e| ExportError::format(&video_path, e.to_string()))?;
    let encode_ms = t.elapsed().as_secs_f64() * 1e3;

    write_text(&dir.join("prompt.txt"), &format!("{prompt}\n"))?;
    let motions = serde_json::to_string(&motions).unwrap_or_default();
    write_text(&dir.join("object_motions.json"), &motions)?;
    plan.save(&dir.join("plan.json"))?;
    write_text(&dir.join("das_command.txt"), &das_command(&prompt))?;
    Ok(DasExport {
        dir: dir.to_path_buf(),
        frames: frames.len(),
        render_ms,
        encode_ms,
    })
}

/// The files [`export_das`] writes into its folder.
pub const DAS_FILES: [&str; 6] = [
    "first_frame.png",
    "tracking.mp4",
    "prompt.txt",
    "object_motions.json",
    "plan.json",
    "das_command.txt",
];

/// Reads `object_motions.json` back (for checks).
pub fn read_object_motions(path: &Path) -> Result<Vec<[[f32; 4]; 4]>, ExportError> {
    let text = crate::files::read_text(path).map_err(|e| ExportError::read(path, e))?;
    serde_json::from_str(&text)
        .map_err(|e| ExportError::format(path, format!("invalid motions: {e}")))
}

/// The scene-frame position of a point after frame `t`'s motion.
pub fn apply_motion(m: &[[f32; 4]; 4], p: [f32; 3]) -> Vec3 {
    let v = vec3(p);
    Vec3::new(
        m[0][0] * v.x + m[0][1] * v.y + m[0][2] * v.z + m[0][3],
        m[1][0] * v.x + m[1][1] * v.y + m[1][2] * v.z + m[1][3],
        m[2][0] * v.x + m[2][1] * v.y + m[2][2] * v.z + m[2][3],
    )
}

/// Refuses a plan whose object the scene does not show (a plan file made on another
/// scene, or an id the labels lack): its video would hold no moving point at all.
fn check_plan_object(scene: &Scene, plan: &Plan, out: &Path) -> Result<(), ExportError> {
    let id = plan.object;
    let seen = scene.label(id).is_some() && scene.valid_indices().any(|i| scene.label_map[i] == id);
    if seen {
        return Ok(());
    }
    Err(ExportError::format(
        out,
        format!(
            "the plan moves label {id}, which scene {} {}; export a plan made on this scene",
            scene.name,
            if scene.label(id).is_some() {
                "has no valid point of"
            } else {
                "does not have"
            }
        ),
    ))
}

/// Writes the scene's first frame at DaS's size as PNG.
fn write_first_frame(scene: &Scene, fit: Fit, path: &Path) -> Result<(), ExportError> {
    let image = first_frame(scene, fit);
    crate::files::write_png(
        path,
        image.width(),
        image.height(),
        image::ExtendedColorType::Rgb8,
        image.as_raw(),
    )
    .map_err(Into::into)
}

/// Writes one DaS sample: the scene's first frame at DaS's size and the plan's tracking
/// video (the files `export das` and the dataset layout hold).
pub fn write_das_sample(
    scene: &Scene,
    plan: &Plan,
    fit: Fit,
    image: &Path,
    tracking: &Path,
) -> Result<(), ExportError> {
    check_plan_object(scene, plan, tracking)?;
    write_first_frame(scene, fit, image)?;
    let k = fit.intrinsics(&scene.intrinsics);
    let points = tracking_points(scene, fit, |p| scene.label_map[p] == plan.object);
    let frames = render_motions(&points, &k, &plan_motions(plan));
    video::write_mp4(
        tracking,
        DAS_WIDTH as usize,
        DAS_HEIGHT as usize,
        DAS_FPS,
        &frames,
    )
    .map_err(|e| ExportError::format(tracking, e.to_string()))
}
