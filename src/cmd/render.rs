//! `vsi render`: the picture an eye sees of an image with depth.
//!
//! Every flag is checked and every eye's optics resolved (one [`render::Simulator`] each)
//! before the image is decoded, so a bad flag fails at once.

use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::time::Instant;

use anyhow::{bail, Context, Result};
use clap::Args;
use raster::AngularSize;
use render::simulator::Cancel;
use render::Progress;
use render::{DepthMap, LinearImage};
use vsi_io::image_file::{encode_image, read_image, ImageMeta, OutputKind, PngDepth};

use super::report::{EyeReport, Report};
use super::sim_args::{flag_error, SimArgs};
use super::sim_cache::SimulatorCache;
use super::view::{flat_diopters, join_sides, picture_arcmin, DepthReading, Eyes};
use crate::exit::Failure;

/// Arguments of `vsi render`.
#[derive(Debug, Args)]
pub struct RenderArgs {
    /// Eye: a preset name or an eye file (.json, .toml, or a .csv coefficient table).
    pub eye: String,
    /// Image: PNG (8/16-bit), JPEG, TIFF (sRGB), OpenEXR (linear), .npy (H x W x 3: float
    /// linear, uint8/uint16 sRGB).
    #[arg(long)]
    pub image: PathBuf,
    /// Depth map of the image's size: .exr, .pfm, .npy (float) or 16-bit .png.
    #[arg(
        long,
        conflicts_with = "distance_m",
        required_unless_present = "distance_m"
    )]
    pub depth: Option<PathBuf>,
    #[command(flatten)]
    pub depth_flags: super::view::DepthFlags,
    #[command(flatten)]
    pub angular: super::view::AngularArgs,
    #[command(flatten)]
    pub sim: SimArgs,
    #[command(flatten)]
    pub eye_source: super::eye_source::EyeSourceArgs,
    #[command(flatten)]
    pub compare: super::view::CompareArgs,
    #[command(flatten)]
    pub display: super::display::DisplayArgs,
    /// PNG bits per channel.
    #[arg(long, default_value_t = 8, value_parser = clap::value_parser!(u8).range(8..=16))]
    pub bit_depth: u8,
    /// No progress bar and no summary line.
    #[arg(long)]
    pub quiet: bool,
    /// Output: .png (sRGB, through --tonemap), .exr or .npy (linear float); settings go to
    /// OUT.json.
    #[arg(short = 'o', long = "output")]
    pub output: PathBuf,
}

/// Everything `vsi render` will do, checked before any file is read.
pub struct Plan {
    png_depth: PngDepth,
    /// `None` for EXR and NPY, which are linear.
    display: Option<vsi_io::tonemap::DisplayMap>,
    /// The eyes, resolved to simulators.
    pub eyes: Eyes,
    angular: Option<AngularSize>,
    depth: DepthReading,
}

impl Plan {
    /// Checks every flag and output path of `args` and resolves the eyes, taking their
    /// simulators from `cache` where it has them.
    pub fn new(args: &RenderArgs, cache: Option<&SimulatorCache>) -> Result<Plan> {
        let kind = super::output::image_kind(&args.output)?;
        if args.bit_depth != 8 && args.bit_depth != 16 {
            bail!("--bit-depth must be 8 or 16, got {}", args.bit_depth);
        }
        if args.bit_depth != 8 && kind != OutputKind::Png {
            bail!(
                "{}: --bit-depth is for PNG output; EXR and NPY are written as linear float",
                args.output.display()
            );
        }
        let mut files = super::outputs::Files::new();
        files
            .input("eye", Path::new(&args.eye))
            .input("--image", &args.image);
        if let Some(c) = &args.compare.compare {
            files.input("--compare", Path::new(c));
        }
        if let Some(d) = &args.depth {
            files.input("--depth", d);
        }
        files.output("-o", &args.output)?;
        files.output("the settings sidecar", &sidecar_path(&args.output))?;
        let display = args.display.for_picture(&args.output, kind)?;
        let angular = args.angular.angular()?;
        let depth = args.depth_flags.reading(args.quiet)?;
        let eyes =
            Eyes::resolve_with(&args.eye, &args.eye_source, &args.compare, &args.sim, cache)?;
        Ok(Plan {
            png_depth: if args.bit_depth == 16 {
                PngDepth::Sixteen
            } else {
                PngDepth::Eight
            },
            display,
            eyes,
            angular,
            depth,
        })
    }
}

/// The picture and its depth, read and checked, and what reading them took.
pub struct Inputs {
    /// The picture in linear light, with its angular size.
    pub image: LinearImage,
    /// Its depth in diopters.
    pub depth: DepthMap,
    /// Seconds spent reading and decoding the picture.
    pub seconds_read_image: f64,
    /// Seconds spent reading the depth (or making a flat one).
    pub seconds_read_depth: f64,
}

/// Reads `--image` and `--depth` (or makes the flat depth of `--distance-m`), and checks that
/// rendering them fits the memory allowed.
pub fn read_inputs(args: &RenderArgs, plan: &Plan) -> Result<Inputs> {
    let reading = Instant::now();
    let decoded = read_image(&args.image)?;
    let seconds_read_image = reading.elapsed().as_secs_f64();
    let (w, h) = (decoded.width, decoded.height);
    let arcmin = picture_arcmin(
        plan.angular,
        decoded.angular,
        (w, h),
        &args.image,
        args.quiet,
    )?;
    args.sim.check_memory(w, h, plan.eyes.simulators.len())?;
    let image = LinearImage::new(w, h, arcmin, decoded.channels)?;
    let reading = Instant::now();
    let depth = match (args.depth_flags.distance_m, &args.depth) {
        (Some(m), _) => DepthMap::uniform(w, h, flat_diopters(m)? as f32)?,
        (None, Some(path)) => plan.depth.read(path, w, h)?,
        (None, None) => bail!("give --depth FILE or --distance-m M"),
    };
    Ok(Inputs {
        image,
        depth,
        seconds_read_image,
        seconds_read_depth: reading.elapsed().as_secs_f64(),
    })
}

/// What the eyes of `plan` see of `inputs` (side by side under their labels when there are
/// two), and the settings that made it; stops early once `cancel` is set.
pub fn see(
    args: &RenderArgs,
    plan: &mut Plan,
    inputs: &Inputs,
    cancel: &AtomicBool,
) -> Result<(LinearImage, Report)> {
    let image = &inputs.image;
    plan.eyes.adapt(image, &args.sim, args.quiet)?;
    let mut outputs = Vec::new();
    let mut eyes = Vec::new();
    for (i, sim) in plan.eyes.simulators.iter().enumerate() {
        let bar = super::progress::Bar::new(args.quiet, &plan.eyes.bar_label(i));
        let progress = Cancel {
            inner: |phase, done, total| bar.update(phase, done, total),
            flag: cancel,
        };
        let out = sim
            .render(image, &inputs.depth, &progress)
            .map_err(flag_error);
        bar.finish();
        let out = out.with_context(|| format!("eye {:?}", sim.optics().eye))?;
        // The report is taken first so that the picture can move out, not be copied: at
        // 12 megapixels a copy is 144 MB more at the peak.
        eyes.push(EyeReport::new(
            sim,
            &out,
            &plan.eyes.labels[i],
            plan.eyes.adapted[i].as_ref(),
        ));
        outputs.push(out.image);
    }
    let result = join_sides(outputs, &plan.eyes.labels)?;
    let arcmin = image.arcmin_per_px();
    let report = Report {
        vsi_version: env!("CARGO_PKG_VERSION"),
        image: args.image.display().to_string(),
        depth: args.depth_flags.describe(
            args.depth
                .as_ref()
                .map(|p| p.display().to_string())
                .as_deref(),
        ),
        width: image.width(),
        height: image.height(),
        arcmin_per_px: arcmin,
        fov_deg: AngularSize::fov_deg_of(arcmin, image.width()),
        luminance_cd_m2: args.sim.light.luminance()?,
        display: plan.display,
        eyes,
        seconds_read_image: inputs.seconds_read_image,
        seconds_read_depth: inputs.seconds_read_depth,
        seconds_encode: None,
    };
    Ok((result, report))
}

/// Runs `vsi render`.
pub fn run(args: &RenderArgs) -> Result<()> {
    let mut plan = Plan::new(args, None)?;
    let inputs = read_inputs(args, &plan)?;
    let (result, mut report) = see(args, &mut plan, &inputs, &AtomicBool::new(false))?;
    drop(inputs);
    write_outputs(args, &plan, &result, &mut report)?;
    if !args.quiet {
        println!("{}", report.summary(&args.output));
    }
    Ok(())
}

/// `img` encoded as `path`'s kind says (PNG through the plan's display map, with the settings
/// in its text; EXR or NPY linear), as `vsi render` writes it.
pub fn encode(path: &Path, plan: &Plan, img: &LinearImage, report: &Report) -> Result<Vec<u8>> {
    let json = serde_json::to_string_pretty(report).map_err(|e| Failure(e.to_string()))?;
    let kind = super::output::image_kind(path)?;
    let text: Vec<(String, String)> = if kind == OutputKind::Png {
        let mut t = vec![
            (
                "Software".to_string(),
                format!("vsi {}", report.vsi_version),
            ),
            ("vsi:settings".to_string(), json),
        ];
        for e in &report.eyes {
            t.push(("vsi:eye".into(), e.eye.clone()));
        }
        t
    } else {
        Vec::new()
    };
    let meta = ImageMeta {
        arcmin_per_px: Some(img.arcmin_per_px()),
        text,
        display: plan.display.unwrap_or_default(),
    };
    encode_image(
        path,
        img.width(),
        img.height(),
        img.channels(),
        plan.png_depth,
        &meta,
    )
    .map_err(|e| anyhow::Error::new(Failure(e.to_string())))
}

/// Encodes the picture, then stages the sidecar and the picture and commits both; the sidecar
/// so can say how long the encoding took, which the copy of the settings inside a PNG, made
/// before it, cannot.
fn write_outputs(
    args: &RenderArgs,
    plan: &Plan,
    img: &LinearImage,
    report: &mut Report,
) -> Result<()> {
    let to_json = |r: &Report| serde_json::to_string_pretty(r).map_err(|e| Failure(e.to_string()));
    // The sidecar is staged first and both are committed together: an image never stands
    // without its settings, and a failure leaves older files of these names as they were.
    let failure = |e: &dyn std::fmt::Display| anyhow::Error::new(Failure(e.to_string()));
    let encoding = Instant::now();
    let bytes = encode(&args.output, plan, img, report)?;
    report.seconds_encode = Some(encoding.elapsed().as_secs_f64());
    let json = to_json(report)?;
    let tx = vsi_io::atomic::begin();
    vsi_io::write_bytes_atomic(&sidecar_path(&args.output), json.as_bytes())
        .map_err(|e| failure(&e))?;
    vsi_io::write_bytes_atomic(&args.output, &bytes).map_err(|e| failure(&e))?;
    tx.commit().map_err(|e| failure(&e))
}

/// `OUT.json` beside `OUT.png`.
pub fn sidecar_path(out: &Path) -> PathBuf {
    out.with_extension("json")
}
