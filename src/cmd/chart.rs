//! `vsi chart`: an eye chart at its true angular size, with its depth.

use anyhow::{bail, Context, Result};
use chart::{ChartKind, ChartSpec};
use std::path::{Path, PathBuf};

/// Arcmin in one degree.
const ARCMIN_PER_DEG: f64 = 60.0;
/// Millimetres in an inch, for screen pixel densities.
const MM_PER_INCH: f64 = 25.4;
/// Default angular sampling when none is given.
const DEFAULT_ARCMIN_PER_PX: f64 = 1.0;

/// Draw an eye chart (ETDRS, Snellen, Landolt C, tumbling E) at its true angular size.
#[derive(Debug, clap::Args)]
pub struct ChartArgs {
    /// Chart kind: etdrs, snellen, landolt or tumbling-e.
    #[arg(long, default_value = "etdrs")]
    pub kind: String,
    /// Distance from the eye to the chart in metres (the depth written beside the image).
    #[arg(long, default_value_t = 6.0)]
    pub distance_m: f64,
    /// Angular size of one pixel in arcmin [default: 1].
    #[arg(long, conflicts_with_all = ["fov_deg", "screen_ppi"])]
    pub arcmin_per_px: Option<f64>,
    /// Horizontal field of view of the image in degrees (with --width).
    #[arg(long, conflicts_with = "screen_ppi")]
    pub fov_deg: Option<f64>,
    /// Image width in pixels (default: just wide enough; required meaning with --fov-deg: 1024).
    #[arg(long)]
    pub width: Option<usize>,
    /// Display model: the screen's pixel density in pixels per inch (with --viewing-distance-m).
    #[arg(long, alias = "display-ppi", requires = "viewing_distance_m")]
    pub screen_ppi: Option<f64>,
    /// Display model: the viewer's distance from the screen in metres.
    #[arg(long, requires = "screen_ppi")]
    pub viewing_distance_m: Option<f64>,
    /// Lines as logMAR values: a comma list ("1.0,0.5,0") or a range in 0.1 steps ("1.0:-0.3").
    #[arg(long, allow_hyphen_values = true)]
    pub lines: Option<String>,
    /// Seed for the choice of letters.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Leave out the Snellen/logMAR labels.
    #[arg(long)]
    pub no_labels: bool,
    /// Output image (.png sRGB, .exr or .npy linear): the chart, or with --eye what the eye sees.
    #[arg(short = 'o', long)]
    pub output: PathBuf,
    /// Depth map output (EXR, metres) [default without --eye: OUTPUT with "-depth.exr"].
    #[arg(long)]
    pub depth_out: Option<PathBuf>,
    /// With --eye: also write the sharp chart here.
    #[arg(long, requires = "eye")]
    pub sharp_out: Option<PathBuf>,
    #[command(flatten)]
    pub eye: super::scene::EyeArgs,
}

/// Width used with --fov-deg when --width is not given.
const DEFAULT_FOV_WIDTH_PX: usize = 1024;

/// The chart specification the arguments describe.
pub fn spec(args: &ChartArgs) -> Result<ChartSpec> {
    let kind: ChartKind = args.kind.parse().context("--kind")?;
    let mut width = args.width;
    let a = if let Some(a) = args.arcmin_per_px {
        a
    } else if let Some(fov) = args.fov_deg {
        if !(fov.is_finite() && fov > 0.0) {
            bail!("--fov-deg must be a positive number of degrees, got {fov}");
        }
        let w = *width.get_or_insert(DEFAULT_FOV_WIDTH_PX);
        fov * ARCMIN_PER_DEG / w as f64
    } else if let (Some(ppi), Some(v)) = (args.screen_ppi, args.viewing_distance_m) {
        if !(ppi.is_finite() && ppi > 0.0) {
            bail!("--screen-ppi must be a positive number, got {ppi}");
        }
        if !(v.is_finite() && v > 0.0) {
            bail!("--viewing-distance-m must be a positive number of metres, got {v}");
        }
        let pitch_m = MM_PER_INCH / ppi / 1000.0;
        (pitch_m / v).atan().to_degrees() * ARCMIN_PER_DEG
    } else {
        DEFAULT_ARCMIN_PER_PX
    };
    let lines = match &args.lines {
        None => None,
        Some(text) => Some(chart::layout::parse_lines(text).context("--lines")?),
    };
    Ok(ChartSpec {
        kind,
        arcmin_per_px: a,
        distance_m: args.distance_m,
        lines,
        seed: args.seed,
        labels: !args.no_labels,
        width_px: width,
    })
}

/// The default depth path beside an image: `chart.png` -> `chart-depth.exr`.
pub fn depth_path_for(output: &Path) -> PathBuf {
    let stem = output
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    output.with_file_name(format!("{stem}-depth.exr"))
}

/// The chart as a linear RGB image and its uniform depth, in the renderer's types.
pub fn chart_image(chart: &chart::Chart) -> Result<(render::LinearImage, render::DepthMap)> {
    let (w, h) = (chart.width(), chart.height());
    let gray = chart.luminance().to_vec();
    let image = render::LinearImage::new(
        w,
        h,
        chart.arcmin_per_px(),
        [gray.clone(), gray.clone(), gray],
    )?;
    let depth = render::DepthMap::uniform(w, h, (1.0 / chart.distance_m()) as f32)?;
    Ok((image, depth))
}

/// Runs `vsi chart`.
pub fn run(args: &ChartArgs) -> Result<()> {
    let spec = spec(args)?;
    let chart = chart::draw(&spec)?;
    let (w, h) = (chart.width(), chart.height());
    let summary = format!(
        "{} chart: {w} x {h} px at {:.4} arcmin/px ({:.2} deg wide), {} lines, at {} m",
        chart.kind().name(),
        chart.arcmin_per_px(),
        chart.fov_deg(),
        chart.lines().len(),
        chart.distance_m()
    );
    let depth = vec![chart.distance_m() as f32; w * h];
    let Some(eye_spec) = args.eye.eye.as_deref() else {
        super::output::write_gray(&args.output, w, h, chart.luminance())?;
        let depth_path = args
            .depth_out
            .clone()
            .unwrap_or_else(|| depth_path_for(&args.output));
        super::output::write_depth(&depth_path, w, h, &depth)?;
        println!(
            "{summary} -> {} (depth {})",
            args.output.display(),
            depth_path.display()
        );
        return Ok(());
    };
    let eye = super::scene::resolve_eye(eye_spec)?;
    let (image, depth_map) = chart_image(&chart)?;
    let settings = args.eye.simulate_settings(optics::psf::Method::Auto);
    let sim = scene::simulate::simulate_linear(&image, &depth_map, &eye, &settings)?;
    super::output::write_rgb(&args.output, w, h, sim.image.channels())?;
    if let Some(sharp) = &args.sharp_out {
        super::output::write_gray(sharp, w, h, chart.luminance())?;
    }
    if let Some(depth_path) = &args.depth_out {
        super::output::write_depth(depth_path, w, h, &depth)?;
    }
    println!(
        "{summary}, seen by {} ({:.2} mm pupil, {} PSF of {} px) -> {}",
        eye.name,
        sim.pupil_mm,
        sim.method,
        sim.psf_size,
        args.output.display()
    );
    Ok(())
}
