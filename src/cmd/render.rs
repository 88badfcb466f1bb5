//! `vsi render`: the picture an eye sees of an image with depth.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{bail, Context, Result};
use clap::{Args, ValueEnum};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use rayon::prelude::*;

use optics::psf::options::{Grid, Method, MethodUsed, PsfOptions, MAX_SIZE, MAX_VERGENCE_D};
use optics::psf::stack::PsfEngine;
use optics::refraction::{PowerVector, RefractionMethod};
use optics::Eye;
use render::{
    accommodation, default_spacing_d, plan_planes, DepthMap, DepthPlane, LinearImage, PlanePsf,
    RenderSettings,
};
use vsi_io::depth_file::{read_depth, DepthOptions, DepthUnit};
use vsi_io::image_file::{read_image, write_image, OutputKind, PngDepth};

use crate::exit::Failure;

/// Renders take longer than this before the progress bar appears (seconds).
const PROGRESS_AFTER_S: f64 = 1.0;
/// Light a PSF window may lose at its border before the window is enlarged.
const PSF_WINDOW_LOSS: f64 = 1e-3;
/// Factor on the Airy tail that a wave PSF may lose beyond its window on top of
/// [`PSF_WINDOW_LOSS`] (the asymptote is approached from below and above by the rings).
const DIFFRACTION_TAIL_MARGIN: f64 = 1.5;
/// Arcmin per milliradian.
const ARCMIN_PER_MRAD: f64 = 180.0 * 60.0 / (std::f64::consts::PI * 1e3);
/// Columns between the two images of a comparison.
const COMPARE_GAP_PX: usize = 8;

/// Arguments of `vsi render`.
#[derive(Debug, Args)]
pub struct RenderArgs {
    /// Eye: a preset name or an eye file (.json, .toml).
    pub eye: String,
    /// Image: PNG (8/16-bit), JPEG, TIFF (sRGB) or OpenEXR, .npy (H x W x 3, linear).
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
    /// Horizontal field of view of the image in degrees, as a photo's (rectilinear lens,
    /// pinhole geometry): pixels are sampled at the angle they subtend at the image centre.
    #[arg(long, group = "angular", allow_negative_numbers = true)]
    pub fov_deg: Option<f64>,
    /// Angular size of one pixel in arcmin.
    #[arg(long, group = "angular", allow_negative_numbers = true)]
    pub arcmin_per_px: Option<f64>,
    /// Display pixel density (pixels per inch), with --viewing-distance-m.
    #[arg(long, group = "angular", requires = "viewing_distance_m")]
    pub display_ppi: Option<f64>,
    /// Viewing distance of the display in metres, with --display-ppi.
    #[arg(long, requires = "display_ppi")]
    pub viewing_distance_m: Option<f64>,
    /// Accommodation in diopters, relative to the eye's measured state (default 0).
    #[arg(
        long = "accommodation-D",
        alias = "accommodation-d",
        conflicts_with = "fixate_m",
        allow_negative_numbers = true
    )]
    pub accommodation_d: Option<f64>,
    /// Distance in metres the eye fixates (accommodation from refraction and --age).
    #[arg(long, requires = "age")]
    pub fixate_m: Option<f64>,
    /// Age in years, for the amplitude of accommodation with --fixate-m.
    #[arg(long, requires = "fixate_m")]
    pub age: Option<f64>,
    /// Pupil diameter in mm (default: the measured pupil; larger is refused).
    #[arg(long, allow_negative_numbers = true)]
    pub pupil_mm: Option<f64>,
    /// PSF method, as for `vsi psf`.
    #[arg(long, value_enum, default_value_t = MethodArg::Auto)]
    pub method: MethodArg,
    /// Rays per PSF for the geometric method.
    #[arg(long, default_value_t = optics::psf::options::DEFAULT_RAYS)]
    pub rays: usize,
    /// One PSF per colour channel (red, green, blue wavelengths; chromatic aberration).
    #[arg(long)]
    pub rgb: bool,
    /// Depth plane spacing in diopters (default: 1 arcmin / pupil, the seed's Theta / p).
    #[arg(long = "spacing-D", alias = "spacing-d", allow_negative_numbers = true)]
    pub spacing_d: Option<f64>,
    /// Convolve every layer at full resolution (slower, no reduced-resolution layers).
    #[arg(long)]
    pub exact: bool,
    /// Give each pixel of an occluding edge whole to its depth, instead of splitting it
    /// between the near and the far surface by their colours (boundary matting).
    #[arg(long)]
    pub no_edge_matting: bool,
    /// A second eye rendered beside the first (pre-op / post-op).
    #[arg(long)]
    pub compare: Option<String>,
    /// PNG bits per channel.
    #[arg(long, default_value_t = 8, value_parser = clap::value_parser!(u8).range(8..=16))]
    pub bit_depth: u8,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
    /// Output: .png (sRGB), .exr or .npy (linear float); settings go to OUT.json.
    #[arg(short = 'o', long = "output")]
    pub output: PathBuf,
}

/// The PSF method.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum MethodArg {
    /// Fourier optics while affordable, geometric beyond.
    Auto,
    /// Fourier optics (diffraction).
    Wave,
    /// Geometric ray histogram.
    Geometric,
}

impl From<MethodArg> for Method {
    fn from(m: MethodArg) -> Method {
        match m {
            MethodArg::Auto => Method::Auto,
            MethodArg::Wave => Method::Wave,
            MethodArg::Geometric => Method::Geometric,
        }
    }
}

/// What one eye's render used, for the sidecar and the PNG text.
#[derive(Debug, serde::Serialize)]
struct EyeReport {
    eye: String,
    eye_source: Option<String>,
    pupil_mm: f64,
    accommodation_d: f64,
    accommodation_from: String,
    method: String,
    seconds_psf: f64,
    seconds_render: f64,
}

/// The sidecar.
#[derive(Debug, serde::Serialize)]
struct Report {
    vsi_version: &'static str,
    image: String,
    depth: String,
    width: usize,
    height: usize,
    arcmin_per_px: f64,
    fov_deg: f64,
    rgb: bool,
    plane_spacing_d: f64,
    planes_d: Vec<f64>,
    reduced_layers: usize,
    exact: bool,
    edge_matting: bool,
    eyes: Vec<EyeReport>,
}

/// Runs `vsi render`.
pub fn run(args: &RenderArgs) -> Result<()> {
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
    let eyes: Vec<Eye> = std::iter::once(&args.eye)
        .chain(&args.compare)
        .map(|spec| vsi_io::resolve_eye(spec).with_context(|| format!("eye {spec:?}")))
        .collect::<Result<_>>()?;
    let decoded = read_image(&args.image)?;
    let (w, h) = (decoded.width, decoded.height);
    let arcmin = arcmin_per_px(args, w)?;
    let image = LinearImage::new(w, h, arcmin, decoded.channels.clone())?;
    let depth = read_scene_depth(args, w, h)?;
    let pupil_mm = args
        .pupil_mm
        .unwrap_or(eyes[0].wavefront.pupil_diameter_mm());
    if !(pupil_mm.is_finite() && pupil_mm > 0.0) {
        bail!("--pupil-mm must be a positive number of mm, got {pupil_mm}");
    }
    let spacing = args
        .spacing_d
        .unwrap_or_else(|| default_spacing_d(pupil_mm));
    if !(spacing.is_finite() && spacing > 0.0) {
        bail!("--spacing-D must be a positive number of diopters, got {spacing}");
    }
    let planes_d = plan_planes(&depth, spacing);
    let settings = RenderSettings {
        reduce_tolerance: if args.exact {
            0.0
        } else {
            RenderSettings::default().reduce_tolerance
        },
        matte_edges: !args.no_edge_matting,
        ..RenderSettings::default()
    };

    let mut outputs = Vec::new();
    let mut reports = Vec::new();
    let mut reduced_layers = 0;
    for eye in &eyes {
        let (accommodation_d, accommodation_from) = accommodation_of(args, eye)?;
        let t = Instant::now();
        // One bar for both phases (PSFs per plane, then layers), shown once the work has
        // taken a second.
        let bar = progress_bar(args.quiet, planes_d.len());
        let show = |done: usize, total: usize| {
            if t.elapsed().as_secs_f64() > PROGRESS_AFTER_S && bar.is_hidden() && !args.quiet {
                bar.set_draw_target(ProgressDrawTarget::stderr());
            }
            bar.set_length(total as u64);
            bar.set_position(done as u64);
        };
        bar.set_message("PSFs");
        let (planes, method) = psf_planes(
            args,
            eye,
            pupil_mm,
            accommodation_d,
            &planes_d,
            arcmin,
            &|done| show(done, planes_d.len()),
        )
        .with_context(|| format!("PSFs of eye {:?}", eye.name))?;
        let seconds_psf = t.elapsed().as_secs_f64();
        let t_render = Instant::now();
        bar.set_message("layers");
        show(0, planes.len());
        let out = render::render(&image, &depth, &planes, &settings, &show)?;
        bar.finish_and_clear();
        reduced_layers = out.layers.iter().filter(|l| l.reduce > 1).count();
        reports.push(EyeReport {
            eye: eye.name.clone(),
            eye_source: eye.source.clone(),
            pupil_mm,
            accommodation_d,
            accommodation_from,
            method,
            seconds_psf,
            seconds_render: t_render.elapsed().as_secs_f64(),
        });
        outputs.push(out.image);
    }
    let result = if outputs.len() == 2 {
        side_by_side(&outputs[0], &outputs[1], &eyes)?
    } else {
        outputs.pop().expect("one render")
    };
    let report = Report {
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
        fov_deg: args.fov_deg.unwrap_or_else(|| image.fov_deg()),
        rgb: args.rgb,
        plane_spacing_d: spacing,
        planes_d,
        reduced_layers,
        exact: args.exact,
        edge_matting: !args.no_edge_matting,
        eyes: reports,
    };
    write_outputs(args, kind, &result, &report)
}

/// Angular sampling from the field of view, the pixel size, or the display.
fn arcmin_per_px(args: &RenderArgs, width: usize) -> Result<f64> {
    let a = match (args.fov_deg, args.arcmin_per_px, args.display_ppi) {
        (Some(fov), _, _) => {
            if !(fov.is_finite() && fov > 0.0 && fov < 180.0) {
                bail!("--fov-deg must be between 0 and 180 degrees, got {fov}");
            }
            pinhole_arcmin_per_px(fov, width)
        }
        (_, Some(a), _) => a,
        (_, _, Some(ppi)) => {
            let v = args.viewing_distance_m.expect("clap requires it");
            if !(ppi.is_finite() && ppi > 0.0 && v.is_finite() && v > 0.0) {
                bail!("--display-ppi and --viewing-distance-m must be positive, got {ppi} and {v}");
            }
            let pitch_m = 0.0254 / ppi;
            2.0 * (pitch_m / (2.0 * v)).atan() * 1e3 * ARCMIN_PER_MRAD
        }
        _ => bail!("give the image's angular size: --fov-deg, --arcmin-per-px, or --display-ppi with --viewing-distance-m"),
    };
    if !(a.is_finite() && a > 0.0 && a <= optics::psf::options::MAX_ARCMIN_PER_PX) {
        bail!(
            "angular size of a pixel must be in (0, {}] arcmin, got {a}",
            optics::psf::options::MAX_ARCMIN_PER_PX
        );
    }
    Ok(a)
}

/// The angle (arcmin) one pixel subtends at the centre of a rectilinear image `width` pixels
/// and `fov_deg` degrees wide: `atan(2 tan(fov / 2) / width)`, as `vsi scene` samples its
/// images. Over 40 degrees this is 4 % more than `fov / width`, the mean over the frame.
fn pinhole_arcmin_per_px(fov_deg: f64, width: usize) -> f64 {
    let tan_per_px = 2.0 * (0.5 * fov_deg).to_radians().tan() / width as f64;
    tan_per_px.atan().to_degrees() * 60.0
}

fn read_scene_depth(args: &RenderArgs, w: usize, h: usize) -> Result<DepthMap> {
    if let Some(m) = args.distance_m {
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
        return Ok(DepthMap::uniform(w, h, d as f32)?);
    }
    let path = args
        .depth
        .as_ref()
        .expect("clap requires --depth or --distance-m");
    let unit: DepthUnit = args.depth_unit.parse().map_err(anyhow::Error::msg)?;
    let read = read_depth(
        path,
        &DepthOptions {
            unit,
            scale: args.depth_scale,
            fill_holes: args.fill_holes,
        },
    )?;
    let d = read.depth;
    if (d.width(), d.height()) != (w, h) {
        bail!(
            "{}: depth map is {} x {}, the image {} is {w} x {h}",
            path.display(),
            d.width(),
            d.height(),
            args.image.display()
        );
    }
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

/// Accommodation and where it came from.
fn accommodation_of(args: &RenderArgs, eye: &Eye) -> Result<(f64, String)> {
    if let Some(a) = args.accommodation_d {
        if !a.is_finite() {
            bail!("--accommodation-D must be a number of diopters, got {a}");
        }
        return Ok((a, "--accommodation-D".into()));
    }
    if let (Some(x), Some(age)) = (args.fixate_m, args.age) {
        let bad_x = x.is_nan() || x <= 0.0;
        if bad_x || !(age.is_finite() && age >= 0.0) {
            bail!("--fixate-m must be a positive distance and --age a non-negative age, got {x} and {age}");
        }
        let m = PowerVector::from_wavefront(&eye.wavefront, RefractionMethod::Zernike).m_d;
        let a = accommodation::for_fixation(x, m, age);
        return Ok((a, format!("fixating {x} m at age {age} (M = {m:.2} D)")));
    }
    Ok((0.0, "relaxed (default)".into()))
}

/// Energy a wave PSF of a pupil `pupil_mm` wide at `lambda_nm` has outside a window of
/// `size` pixels of `arcmin` by diffraction alone, with a margin: the Airy pattern's
/// `1 - EE(theta) ~ 2 lambda / (pi^2 D theta)` at the window's half-width (the pupil edge
/// diffracts the same way when defocused). Doubling the window for this tail would never
/// end: it falls only as `1 / theta`.
fn diffraction_tail(lambda_nm: f64, pupil_mm: f64, size: usize, arcmin: f64) -> f64 {
    let theta_rad = 0.5 * size as f64 * arcmin / ARCMIN_PER_MRAD * 1e-3;
    let lambda_mm = lambda_nm * 1e-6;
    DIFFRACTION_TAIL_MARGIN * 2.0 * lambda_mm
        / (std::f64::consts::PI.powi(2) * pupil_mm * theta_rad)
}

/// PSF window side (odd) for a vergence, from the geometric blur and the aberrations' spread.
fn window_size(pupil_mm: f64, vergence_d: f64, slope_mrad: f64, arcmin: f64) -> usize {
    let spread_mrad = 0.5 * pupil_mm * vergence_d.abs() + slope_mrad;
    // Diffraction and Fourier ringing: a margin of a few pixels and 20 % of the spread.
    let half_px = (1.2 * spread_mrad * ARCMIN_PER_MRAD / arcmin).ceil() as usize + 4;
    (2 * half_px + 1).min(MAX_SIZE)
}

/// The depth planes with their PSFs (mono or RGB), and the method used.
fn psf_planes(
    args: &RenderArgs,
    eye: &Eye,
    pupil_mm: f64,
    accommodation_d: f64,
    planes_d: &[f64],
    arcmin: f64,
    progress: &dyn Fn(usize),
) -> Result<(Vec<DepthPlane>, String)> {
    let opts = PsfOptions {
        method: args.method.into(),
        accommodation_diopters: accommodation_d,
        pupil_mm: Some(pupil_mm),
        rays: args.rays,
        ..PsfOptions::default()
    };
    let wf = &eye.wavefront;
    // Chromatic defocus reaches about 1.2 D at the blue primary relative to green.
    let chroma_margin_d = if args.rgb { 1.2 } else { 0.0 };
    let slope = optics::psf::fourier::max_slope_mrad(wf, &[0.0]);
    let mut sizes: Vec<usize> = planes_d
        .iter()
        .map(|&d| {
            window_size(
                pupil_mm,
                (d - accommodation_d).abs() + chroma_margin_d,
                slope,
                arcmin,
            )
        })
        .collect();
    let mut result: Vec<Option<PlanePsf>> = vec![None; planes_d.len()];
    let mut methods: Vec<MethodUsed> = Vec::new();
    // Geometric engines on every grid share one set of traced rays.
    let mut traced: Option<PsfEngine> = None;
    // Planes sharing a window size share an engine; a window that loses light is doubled.
    loop {
        let mut todo: Vec<usize> = (0..planes_d.len())
            .filter(|&i| result[i].is_none())
            .collect();
        if todo.is_empty() {
            break;
        }
        todo.sort_by_key(|&i| sizes[i]);
        let groups: Vec<Vec<usize>> = todo
            .chunk_by(|&a, &b| sizes[a] == sizes[b])
            .map(<[usize]>::to_vec)
            .collect();
        for group in groups {
            let size = sizes[group[0]];
            let depths: Vec<f64> = group.iter().map(|&i| planes_d[i]).collect();
            let grid = Grid::new(size, arcmin)?;
            let engine =
                PsfEngine::sharing_rays(eye, &opts, grid, &depths, args.rgb, traced.as_ref())?;
            let used = engine.method();
            if !methods.contains(&used) {
                methods.push(used);
            }
            let computed: Vec<Vec<optics::psf::stack::ComputedPsf>> = group
                .par_iter()
                .map(|&i| {
                    (0..engine.channels())
                        .map(|c| engine.compute(c, planes_d[i], false))
                        .collect::<Result<Vec<_>, _>>()
                })
                .collect::<Result<_, _>>()?;
            // The longest wavelength has the widest diffraction tail.
            let tail = match used {
                MethodUsed::Wave => {
                    let lambda_nm = (0..engine.channels())
                        .map(|c| engine.wavelength_nm(c))
                        .fold(0.0, f64::max);
                    diffraction_tail(lambda_nm, pupil_mm, size, arcmin)
                }
                MethodUsed::Geometric => 0.0,
            };
            for (&i, psfs) in group.iter().zip(computed) {
                let lost = psfs
                    .iter()
                    .map(|p| p.psf.energy_outside_window())
                    .fold(0.0, f64::max);
                if lost > PSF_WINDOW_LOSS + tail && size < MAX_SIZE {
                    sizes[i] = (2 * size + 1).min(MAX_SIZE);
                    continue;
                }
                let mut it = psfs.into_iter().map(|p| p.psf);
                result[i] = Some(if args.rgb {
                    let rgb: [optics::Psf; 3] =
                        std::array::from_fn(|_| it.next().expect("three channels"));
                    PlanePsf::Rgb(Box::new(rgb))
                } else {
                    PlanePsf::Mono(it.next().expect("one channel"))
                });
            }
            progress(result.iter().filter(|r| r.is_some()).count());
            if used == MethodUsed::Geometric {
                traced = Some(engine);
            }
        }
    }
    let planes = planes_d
        .iter()
        .zip(result)
        .map(|(&d, psf)| DepthPlane {
            diopters: d,
            psf: psf.expect("every plane computed"),
        })
        .collect();
    let method = match methods.as_slice() {
        [one] => one.to_string(),
        _ => "wave near focus, geometric beyond".to_string(),
    };
    Ok((planes, method))
}

fn progress_bar(quiet: bool, len: usize) -> ProgressBar {
    let bar = ProgressBar::with_draw_target(Some(len as u64), ProgressDrawTarget::hidden());
    if !quiet {
        bar.set_style(
            ProgressStyle::with_template("{msg:6} {bar:40} {pos}/{len} {elapsed}")
                .unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
    }
    bar
}

/// The two renders side by side with their eyes' names, "pre-op" on the left.
fn side_by_side(a: &LinearImage, b: &LinearImage, eyes: &[Eye]) -> Result<LinearImage> {
    let mut joined = a.beside(b, COMPARE_GAP_PX, [0.0; 3])?;
    let scale = render::label::label_scale(a.height());
    let pad = 2 * scale;
    for (x0, tag, eye) in [
        (0, "pre-op", &eyes[0]),
        (a.width() + COMPARE_GAP_PX, "post-op", &eyes[1]),
    ] {
        let text = format!("{tag}: {}", eye.name);
        render::label::draw_label(&mut joined, &text, pad, x0 + pad, scale, [1.0; 3], [0.0; 3]);
    }
    Ok(joined)
}

fn write_outputs(
    args: &RenderArgs,
    kind: OutputKind,
    img: &LinearImage,
    report: &Report,
) -> Result<()> {
    let json = serde_json::to_string_pretty(report).map_err(|e| Failure(e.to_string()))?;
    let text: Vec<(String, String)> = if kind == OutputKind::Png {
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
    let depth = if args.bit_depth == 16 {
        PngDepth::Sixteen
    } else {
        PngDepth::Eight
    };
    write_image(
        &args.output,
        img.width(),
        img.height(),
        img.channels(),
        depth,
        &text,
    )
    .map_err(|e| anyhow::Error::new(Failure(e.to_string())))?;
    let sidecar = sidecar_path(&args.output);
    if let Err(e) = vsi_io::write_bytes_atomic(&sidecar, json.as_bytes()) {
        // The image without its settings is half an output: take it back.
        let _ = std::fs::remove_file(&args.output);
        return Err(anyhow::Error::new(Failure(e.to_string())));
    }
    Ok(())
}

/// `OUT.json` beside `OUT.png`.
fn sidecar_path(out: &Path) -> PathBuf {
    out.with_extension("json")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_photo_field_of_view_samples_the_centre_pixel_as_vsi_scene_does() {
        // 640 px over 40 degrees: vsi scene's street at 3.910 arcmin per pixel.
        let a = pinhole_arcmin_per_px(40.0, 640);
        let view_tan = 2.0 * 20f64.to_radians().tan() / 640.0;
        assert!((a - view_tan.atan().to_degrees() * 60.0).abs() < 1e-12);
        assert!((a - 3.910).abs() < 1e-3, "{a}");
        // Narrow fields agree with fov / width.
        assert!((pinhole_arcmin_per_px(2.0, 600) - 0.2).abs() < 1e-4);
    }
}
