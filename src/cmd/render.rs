//! `vsi render`: the picture an eye sees of an image with depth.
//!
//! Every flag is checked and every eye's optics resolved (one [`render::Simulator`] each)
//! before the image is decoded, so a bad flag fails at once.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{bail, Context, Result};
use clap::Args;
use optics::psf::options::MAX_VERGENCE_D;
use optics::psf::Method;
use raster::AngularSize;
use render::{DepthMap, LinearImage, Simulator};
use vsi_io::depth_file::{read_depth, DepthOptions, DepthUnit};
use vsi_io::image_file::{encode_image, read_image, ImageMeta, OutputKind, PngDepth};

use super::report::{EyeReport, Report};
use super::sim_args::{flag_error, SimArgs};
use crate::exit::Failure;

/// Relative difference between a file's recorded angular size and a flag's beyond which vsi
/// warns (the flag wins).
const ANGULAR_DISAGREEMENT: f64 = 0.01;
/// Columns between the two images of a comparison.
const COMPARE_GAP_PX: usize = 8;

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
    /// Unit of the depth map's values.
    #[arg(long, default_value = "m", value_parser = ["m", "mm", "diopters"])]
    pub depth_unit: String,
    /// Factor applied to every depth value before its unit.
    #[arg(long, default_value_t = 1.0, allow_negative_numbers = true)]
    pub depth_scale: f64,
    /// Fill depth holes (0 in integer formats, NaN in float) from the nearest valid depths.
    #[arg(long)]
    pub fill_holes: bool,
    /// A flat scene at this distance in metres (an eye chart on a wall); `inf` for infinity.
    #[arg(long, allow_negative_numbers = true)]
    pub distance_m: Option<f64>,
    /// Horizontal field of view of the image in degrees (rectilinear lens): pixels are
    /// sampled at the angle they subtend at the image centre.
    #[arg(long, group = "angular", allow_negative_numbers = true)]
    pub fov_deg: Option<f64>,
    /// Angular size of one pixel in arcmin.
    #[arg(long, group = "angular", allow_negative_numbers = true)]
    pub arcmin_per_px: Option<f64>,
    /// Focal length in pixels of the camera that took the image.
    #[arg(long, group = "angular", allow_negative_numbers = true)]
    pub focal_px: Option<f64>,
    /// Focal length in mm of the camera that took the image, with --sensor-mm.
    #[arg(
        long,
        group = "angular",
        requires = "sensor_mm",
        allow_negative_numbers = true
    )]
    pub focal_mm: Option<f64>,
    /// Width of the camera's sensor in mm, with --focal-mm.
    #[arg(long, requires = "focal_mm", allow_negative_numbers = true)]
    pub sensor_mm: Option<f64>,
    /// Display pixel density (pixels per inch), with --viewing-distance-m.
    #[arg(
        long,
        group = "angular",
        requires = "viewing_distance_m",
        allow_negative_numbers = true
    )]
    pub display_ppi: Option<f64>,
    /// Viewing distance of the display in metres, with --display-ppi.
    #[arg(long, requires = "display_ppi", allow_negative_numbers = true)]
    pub viewing_distance_m: Option<f64>,
    #[command(flatten)]
    pub sim: SimArgs,
    #[command(flatten)]
    pub eye_source: super::eye_source::EyeSourceArgs,
    /// A second eye rendered beside the first (before / after).
    #[arg(long)]
    pub compare: Option<String>,
    /// The --compare eye's side, as --side is the first eye's.
    #[arg(long, value_enum, value_name = "OD|OS", requires = "compare")]
    pub compare_side: Option<super::eye_source::SideArg>,
    /// The --compare eye's coefficients are mirrored, as --mirrored-x says of the first eye's.
    #[arg(long, requires = "compare")]
    pub compare_mirrored_x: bool,
    /// Labels of the two sides of --compare, "LEFT,RIGHT" [default: the eyes' names], drawn
    /// above the pictures in a built-in font (A-Z, 0-9 and punctuation, upper case; other
    /// characters as spaces) and cut to the picture's width.
    #[arg(long, requires = "compare")]
    pub labels: Option<String>,
    /// PNG bits per channel.
    #[arg(long, default_value_t = 8, value_parser = clap::value_parser!(u8).range(8..=16))]
    pub bit_depth: u8,
    /// No progress bar and no summary line.
    #[arg(long)]
    pub quiet: bool,
    /// Output: .png (sRGB), .exr or .npy (linear float); settings go to OUT.json.
    #[arg(short = 'o', long = "output")]
    pub output: PathBuf,
}

/// Everything `vsi render` will do, checked before any file is read.
struct Plan {
    kind: OutputKind,
    png_depth: PngDepth,
    simulators: Vec<Simulator>,
    labels: Vec<String>,
    angular: Option<AngularSize>,
    depth_unit: DepthUnit,
}

impl Plan {
    fn new(args: &RenderArgs) -> Result<Plan> {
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
        if let Some(c) = &args.compare {
            files.input("--compare", Path::new(c));
        }
        if let Some(d) = &args.depth {
            files.input("--depth", d);
        }
        files.output("-o", &args.output)?;
        files.output("the settings sidecar", &sidecar_path(&args.output))?;
        let angular = angular_size(args)?;
        let depth_unit: DepthUnit = args.depth_unit.parse().map_err(anyhow::Error::msg)?;
        if let Some(m) = args.distance_m {
            flat_diopters(m)?;
            // The depth map's options would do nothing for a flat scene.
            if args.depth_scale != 1.0 || args.fill_holes || args.depth_unit != "m" {
                bail!("--depth-unit, --depth-scale and --fill-holes are for a --depth map, not a flat scene at --distance-m {m}");
            }
        }
        let specs: Vec<&String> = std::iter::once(&args.eye).chain(&args.compare).collect();
        let options = args.sim.options(specs.len(), Method::Auto)?;
        args.sim.memory_limit()?;
        let mut simulators = Vec::new();
        // --side and --mirrored-x describe the first eye, --compare-side and
        // --compare-mirrored-x the second; the CSV flags describe the format of both.
        let compare_source = super::eye_source::EyeSourceArgs {
            side: args.compare_side,
            mirrored_x: args.compare_mirrored_x,
            ..args.eye_source.clone()
        };
        for (i, (spec, opts)) in specs.iter().zip(&options).enumerate() {
            let source = if i == 0 {
                &args.eye_source
            } else {
                &compare_source
            };
            let eye = source
                .resolve(spec)
                .with_context(|| format!("eye {spec:?}"))?;
            let sim = Simulator::new(&eye, opts)
                .map_err(flag_error)
                .with_context(|| format!("eye {spec:?}"))?;
            simulators.push(sim);
        }
        let labels = match &args.labels {
            None => simulators.iter().map(|s| s.optics().eye.clone()).collect(),
            Some(text) => {
                let l: Vec<String> = text.split(',').map(|s| s.trim().to_string()).collect();
                if l.len() != 2 {
                    bail!("--labels takes two labels, \"LEFT,RIGHT\", got {text:?}");
                }
                l
            }
        };
        Ok(Plan {
            kind,
            png_depth: if args.bit_depth == 16 {
                PngDepth::Sixteen
            } else {
                PngDepth::Eight
            },
            simulators,
            labels,
            angular,
            depth_unit,
        })
    }
}

/// The angular size the flags give, checked (`None`: the image must say).
fn angular_size(args: &RenderArgs) -> Result<Option<AngularSize>> {
    let a = match (
        args.fov_deg,
        args.arcmin_per_px,
        args.focal_px,
        args.focal_mm.zip(args.sensor_mm),
        args.display_ppi.zip(args.viewing_distance_m),
    ) {
        (Some(f), ..) => AngularSize::FovDeg(f),
        (_, Some(a), ..) => AngularSize::ArcminPerPx(a),
        (_, _, Some(f), ..) => AngularSize::FocalPx(f),
        (_, _, _, Some((focal_mm, sensor_mm)), _) => AngularSize::FocalMm {
            focal_mm,
            sensor_mm,
        },
        (.., Some((ppi, viewing_distance_m))) => AngularSize::Display {
            ppi,
            viewing_distance_m,
        },
        _ => return Ok(None),
    };
    a.check()
        .map_err(|e| anyhow::anyhow!("--{}: {e}", e.field.replace('_', "-")))?;
    Ok(Some(a))
}

/// Runs `vsi render`.
pub fn run(args: &RenderArgs) -> Result<()> {
    let plan = Plan::new(args)?;
    let reading = Instant::now();
    let decoded = read_image(&args.image)?;
    let seconds_read_image = reading.elapsed().as_secs_f64();
    let (w, h) = (decoded.width, decoded.height);
    let angular = match plan.angular.or(decoded.angular) {
        Some(a) => a,
        None => bail!(
            "{}: the image does not say its angular size: give --fov-deg, --arcmin-per-px, --focal-px, --focal-mm with --sensor-mm, or --display-ppi with --viewing-distance-m",
            args.image.display()
        ),
    };
    let arcmin = angular
        .arcmin_per_px(w, h)
        .map_err(|e| anyhow::anyhow!("{}: {e}", args.image.display()))?;
    let given = match plan.angular {
        Some(_) => "the angular flag given",
        None => "the angular size the file records",
    };
    let max = optics::psf::options::MAX_ARCMIN_PER_PX;
    if arcmin > max {
        bail!(
            "{}: {given} makes a pixel {arcmin:.3} arcmin wide, more than the {max} vsi renders ({w} x {h} px)",
            args.image.display()
        );
    }
    if let (Some(_), Some(AngularSize::ArcminPerPx(recorded))) = (plan.angular, decoded.angular) {
        // Both said: the flag wins, but a file that disagrees deserves a word.
        if (recorded - arcmin).abs() > ANGULAR_DISAGREEMENT * recorded && !args.quiet {
            eprintln!(
                "vsi: warning: {} records {recorded:.4} arcmin per pixel; using the flag's {arcmin:.4}",
                args.image.display()
            );
        }
    }
    args.sim.check_memory(w, h, plan.simulators.len())?;
    let image = LinearImage::new(w, h, arcmin, decoded.channels)?;
    let reading = Instant::now();
    let depth = read_scene_depth(args, plan.depth_unit, w, h)?;
    let seconds_read_depth = reading.elapsed().as_secs_f64();

    let mut outputs = Vec::new();
    let mut eyes = Vec::new();
    for (i, sim) in plan.simulators.iter().enumerate() {
        let label = if plan.simulators.len() > 1 {
            format!("{}: ", plan.labels[i])
        } else {
            String::new()
        };
        let bar = super::progress::Bar::new(args.quiet, &label);
        let out = sim.render(&image, &depth, &bar).map_err(flag_error);
        bar.finish();
        let out = out.with_context(|| format!("eye {:?}", sim.optics().eye))?;
        // The report is taken first so that the picture can move out, not be copied: at
        // 12 megapixels a copy is 144 MB more at the peak.
        eyes.push(EyeReport::new(sim, &out, &plan.labels[i]));
        outputs.push(out.image);
    }
    let result = if outputs.len() == 2 {
        render::label::labelled_row(
            &[
                (&outputs[0], plan.labels[0].as_str()),
                (&outputs[1], plan.labels[1].as_str()),
            ],
            COMPARE_GAP_PX,
        )?
    } else {
        outputs.pop().expect("one render")
    };
    let mut report = Report {
        vsi_version: env!("CARGO_PKG_VERSION"),
        image: args.image.display().to_string(),
        depth: match (&args.depth, args.distance_m) {
            (Some(p), _) => format!(
                "{} ({}, scale {})",
                p.display(),
                args.depth_unit,
                args.depth_scale
            ),
            (None, Some(m)) => format!("flat at {m} m"),
            _ => unreachable!("clap requires one"),
        },
        width: w,
        height: h,
        arcmin_per_px: arcmin,
        fov_deg: AngularSize::fov_deg_of(arcmin, w),
        eyes,
        seconds_read_image,
        seconds_read_depth,
        seconds_encode: None,
    };
    write_outputs(args, &plan, &result, &mut report)?;
    if !args.quiet {
        println!("{}", report.summary(&args.output));
    }
    Ok(())
}

/// The dioptric distance of a flat scene `m` metres away, checked.
fn flat_diopters(m: f64) -> Result<f64> {
    if m.is_nan() || m <= 0.0 {
        bail!("--distance-m must be a positive distance in metres (or inf), got {m}");
    }
    let d = if m.is_infinite() { 0.0 } else { 1.0 / m };
    if d > MAX_VERGENCE_D {
        bail!(
            "--distance-m {m} is nearer than the {} m vsi simulates",
            1.0 / MAX_VERGENCE_D
        );
    }
    Ok(d)
}

fn read_scene_depth(args: &RenderArgs, unit: DepthUnit, w: usize, h: usize) -> Result<DepthMap> {
    if let Some(m) = args.distance_m {
        return Ok(DepthMap::uniform(w, h, flat_diopters(m)? as f32)?);
    }
    let path = args
        .depth
        .as_ref()
        .expect("clap requires --depth or --distance-m");
    let read = read_depth(
        path,
        &DepthOptions {
            unit,
            scale: args.depth_scale,
            fill_holes: args.fill_holes,
            expected_size: Some((w, h)),
        },
    )?;
    let d = read.depth;
    // read_depth checked the size against the picture (expected_size) before any value.
    // PSFs are computed for vergences up to MAX_VERGENCE_D: nearer than 1 cm is not an eye's
    // world, and most likely a unit mistake.
    if let Some(i) = d.diopters().iter().position(|&v| v as f64 > MAX_VERGENCE_D) {
        bail!(
            "{}: depth at row {}, column {} is {:.4} m ({:.1} D), nearer than the {} m vsi simulates; check --depth-unit ({}) and --depth-scale ({})",
            path.display(),
            i / w,
            i % w,
            1.0 / d.diopters()[i],
            d.diopters()[i],
            1.0 / MAX_VERGENCE_D,
            args.depth_unit,
            args.depth_scale
        );
    }
    if read.holes_filled > 0 && !args.quiet {
        eprintln!(
            "vsi: filled {} depth holes from the nearest valid depths",
            read.holes_filled
        );
    }
    Ok(d)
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
    let json = to_json(report)?;
    let text: Vec<(String, String)> = if plan.kind == OutputKind::Png {
        let mut t = vec![
            (
                "Software".to_string(),
                format!("vsi {}", report.vsi_version),
            ),
            ("vsi:settings".to_string(), json.clone()),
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
    };
    // The sidecar is staged first and both are committed together: an image never stands
    // without its settings, and a failure leaves older files of these names as they were.
    let failure = |e: &dyn std::fmt::Display| anyhow::Error::new(Failure(e.to_string()));
    let encoding = Instant::now();
    let bytes = encode_image(
        &args.output,
        img.width(),
        img.height(),
        img.channels(),
        plan.png_depth,
        &meta,
    )
    .map_err(|e| failure(&e))?;
    report.seconds_encode = Some(encoding.elapsed().as_secs_f64());
    let json = to_json(report)?;
    let tx = vsi_io::atomic::begin();
    vsi_io::write_bytes_atomic(&sidecar_path(&args.output), json.as_bytes())
        .map_err(|e| failure(&e))?;
    vsi_io::write_bytes_atomic(&args.output, &bytes).map_err(|e| failure(&e))?;
    tx.commit().map_err(|e| failure(&e))
}

/// `OUT.json` beside `OUT.png`.
fn sidecar_path(out: &Path) -> PathBuf {
    out.with_extension("json")
}
