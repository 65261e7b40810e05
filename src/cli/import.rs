//! `optiworld import rgbd`.

use std::path::PathBuf;

use anyhow::{Context as _, bail};
use clap::{Parser, Subcommand};

use optiworld::files::{Input, check_output_folder};
use optiworld::scene::manifest::{MANIFEST_FORMAT, MANIFEST_VERSION, Manifest, RgbdSource};
use optiworld::scene::{Intrinsics, Scene};

#[derive(Subcommand, Debug)]
pub enum Import {
    /// Make a scene folder from an RGB-D frame: colour image, 16-bit depth PNG, depth
    /// scale and intrinsics (Open3D JSON or --fx/--fy/--cx/--cy in OpenCV's convention).
    Rgbd(Rgbd),
}

impl Import {
    pub fn run(&self) -> anyhow::Result<()> {
        match self {
            Import::Rgbd(r) => r.run(),
        }
    }
}

#[derive(Parser, Debug)]
pub struct Rgbd {
    /// Colour image (PNG or JPEG).
    #[arg(long)]
    color: PathBuf,
    /// 16-bit depth PNG (0 = invalid).
    #[arg(long)]
    depth: PathBuf,
    /// Depth units per metre (TUM 5000, Redwood/Open3D 1000).
    #[arg(long, default_value_t = 1000.0)]
    depth_scale: f32,
    /// Open3D PinholeCameraIntrinsic JSON.
    #[arg(long)]
    intrinsics: Option<PathBuf>,
    #[arg(long)]
    fx: Option<f32>,
    #[arg(long)]
    fy: Option<f32>,
    #[arg(long)]
    cx: Option<f32>,
    #[arg(long)]
    cy: Option<f32>,
    /// Output scene folder, new or empty (the frame's files are copied into it).
    #[arg(long)]
    out: PathBuf,
}

impl Rgbd {
    pub fn run(&self) -> anyhow::Result<()> {
        let mut inputs = vec![Input::File(&self.color), Input::File(&self.depth)];
        if let Some(j) = &self.intrinsics {
            inputs.push(Input::File(j));
        }
        check_output_folder("--out", &self.out, &inputs)?;
        // A new scene goes into a new (or empty) folder: nothing there is replaced.
        if let Ok(mut entries) = std::fs::read_dir(&self.out)
            && entries.next().is_some()
        {
            bail!(
                "--out {}: the folder is not empty (an existing scene?); import into a new folder",
                self.out.display()
            );
        }
        std::fs::create_dir_all(&self.out)
            .with_context(|| format!("cannot create {}", self.out.display()))?;
        let copy = |src: &PathBuf, name: &str| -> anyhow::Result<String> {
            let ext = src.extension().and_then(|e| e.to_str()).unwrap_or("png");
            let file = format!("{name}.{ext}");
            let bytes = std::fs::read(src)
                .with_context(|| format!("cannot copy {}", src.display()))?;
            optiworld::files::write_atomic(&self.out.join(&file), &bytes)?;
            Ok(file)
        };
        let image = copy(&self.color, "color")?;
        let depth = copy(&self.depth, "depth")?;
        let (intrinsics, intrinsics_json) =
            match (&self.intrinsics, self.fx, self.fy, self.cx, self.cy) {
                (Some(j), ..) => (None, Some(copy(j, "intrinsics")?)),
                (None, Some(fx), Some(fy), Some(cx), Some(cy)) => {
                    let (w, h) = image::image_dimensions(&self.color)
                        .with_context(|| format!("cannot read {}", self.color.display()))?;
                    // OpenCV's integer pixel centres → this project's half-integer centres.
                    (
                        Some(Intrinsics {
                            fx,
                            fy,
                            cx: cx + 0.5,
                            cy: cy + 0.5,
                            width: w,
                            height: h,
                        }),
                        None,
                    )
                }
                _ => bail!("give --intrinsics FILE.json or all of --fx --fy --cx --cy"),
            };
        let manifest = Manifest {
            format: MANIFEST_FORMAT.into(),
            version: MANIFEST_VERSION,
            name: None,
            image,
            points: None,
            rgbd: Some(RgbdSource {
                depth,
                depth_scale: self.depth_scale,
                intrinsics_json,
            }),
            mask: None,
            fov: None,
            intrinsics,
            labels: Default::default(),
            up: None,
            annotation: "annotation.json".into(),
            point_cloud: None,
        };
        manifest.save(&self.out.join("scene.json"))?;
        let scene = Scene::load(&self.out)
            .with_context(|| format!("the imported scene {} does not load", self.out.display()))?;
        outln!(
            "imported {}x{} RGB-D frame, {} valid points → {}",
            scene.width,
            scene.height,
            scene.valid_count(),
            self.out.display()
        );
        Ok(())
    }
}
