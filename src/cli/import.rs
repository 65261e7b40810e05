//! `optiworld import rgbd` and `optiworld import pcd`.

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
    /// Make a scene folder from an organised PCL point cloud (.pcd v0.7: ascii, binary or
    /// binary_compressed; x y z with rgb or rgba). Intrinsics are recovered from the
    /// organised points unless --fx/--fy/--cx/--cy are given.
    Pcd(Pcd),
}

impl Import {
    pub fn run(&self) -> anyhow::Result<()> {
        match self {
            Import::Rgbd(r) => r.run(),
            Import::Pcd(p) => p.run(),
        }
    }
}

/// Refuses a non-empty output folder: a new scene goes into a new (or empty) folder.
fn check_new_folder(out: &std::path::Path) -> anyhow::Result<()> {
    if let Ok(mut entries) = std::fs::read_dir(out)
        && entries.next().is_some()
    {
        bail!(
            "--out {}: the folder is not empty (an existing scene?); import into a new folder",
            out.display()
        );
    }
    Ok(())
}

#[derive(Parser, Debug)]
pub struct Pcd {
    /// The point cloud (organised: HEIGHT > 1).
    file: PathBuf,
    /// Take the scene's labels from this integer field of the cloud (e.g. `label`); 0 is
    /// unlabelled, every other value one label.
    #[arg(long, value_name = "FIELD")]
    labels_from_field: Option<String>,
    /// Intrinsics in OpenCV's convention (all four, or none to recover them).
    #[arg(long)]
    fx: Option<f32>,
    #[arg(long)]
    fy: Option<f32>,
    #[arg(long)]
    cx: Option<f32>,
    #[arg(long)]
    cy: Option<f32>,
    /// Output scene folder, new or empty.
    #[arg(long)]
    out: PathBuf,
}

impl Pcd {
    pub fn run(&self) -> anyhow::Result<()> {
        use optiworld::scene::pcd;
        check_output_folder("--out", &self.out, &[Input::File(&self.file)])?;
        check_new_folder(&self.out)?;
        let cloud = pcd::read_pcd(&self.file)?;
        let (w, h) = (cloud.width, cloud.height);
        if !cloud.is_organised() {
            bail!(
                "{}: an unorganised cloud ({w} points in one row); a scene needs an organised \
                 cloud (an image of points, HEIGHT > 1)",
                self.file.display()
            );
        }
        let k = match (self.fx, self.fy, self.cx, self.cy) {
            (Some(fx), Some(fy), Some(cx), Some(cy)) => Intrinsics {
                fx,
                fy,
                cx: cx + 0.5,
                cy: cy + 0.5,
                width: w as u32,
                height: h as u32,
            },
            (None, None, None, None) => pcd::recover_intrinsics(&cloud).with_context(|| {
                format!(
                    "{}: the points do not follow one pinhole camera (or too few are valid); \
                     give --fx --fy --cx --cy",
                    self.file.display()
                )
            })?,
            _ => bail!("give all of --fx --fy --cx --cy, or none to recover them"),
        };
        let labels = match &self.labels_from_field {
            None => None,
            Some(name) => Some(pcd::label_ids(&cloud, name, &self.file)?),
        };
        optiworld::files::create_folder_in(&self.out, std::path::Path::new(""))?;
        let name = self
            .file
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned());
        pcd::write_scene_folder(&cloud, &k, labels.as_deref(), name, &self.out)?;
        let scene = Scene::load(&self.out)
            .with_context(|| format!("the imported scene {} does not load", self.out.display()))?;
        outln!(
            "imported {w}x{h} point cloud, {} valid points, fx {:.1} fy {:.1} cx {:.1} cy {:.1} \
             (OpenCV), {} labels → {}",
            scene.valid_count(),
            k.fx,
            k.fy,
            k.cx - 0.5,
            k.cy - 0.5,
            scene.labels.len(),
            self.out.display()
        );
        Ok(())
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
        check_new_folder(&self.out)?;
        std::fs::create_dir_all(&self.out)
            .with_context(|| format!("cannot create {}", self.out.display()))?;
        let copy = |src: &PathBuf, name: &str| -> anyhow::Result<String> {
            let ext = src.extension().and_then(|e| e.to_str()).unwrap_or("png");
            let file = format!("{name}.{ext}");
            let bytes =
                std::fs::read(src).with_context(|| format!("cannot copy {}", src.display()))?;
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
