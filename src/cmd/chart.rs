//! `vsi chart`: an eye chart at its true angular size, with its depth.

use anyhow::{Context, Result};
use chart::{ChartKind, ChartSpec};
use raster::AngularSize;
use std::path::{Path, PathBuf};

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
    #[arg(long, conflicts_with_all = ["fov_deg", "display_ppi"], allow_negative_numbers = true)]
    pub arcmin_per_px: Option<f64>,
    /// Horizontal field of view of the image in degrees (with --width), rectilinear: pixels
    /// are sampled at the angle they subtend at the centre, as in vsi render.
    #[arg(long, conflicts_with = "display_ppi", allow_negative_numbers = true)]
    pub fov_deg: Option<f64>,
    /// Image width in pixels, at most 16384 [default: just wide enough for the lines; with
    /// --fov-deg, 1024].
    #[arg(long, allow_negative_numbers = true)]
    pub width: Option<i64>,
    /// Display model: the screen's pixel density in pixels per inch (with --viewing-distance-m).
    #[arg(
        long,
        alias = "screen-ppi",
        requires = "viewing_distance_m",
        allow_negative_numbers = true
    )]
    pub display_ppi: Option<f64>,
    /// Display model: the viewer's distance from the screen in metres.
    #[arg(long, requires = "display_ppi", allow_negative_numbers = true)]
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
    /// Depth map output by extension: .exr, .pfm, .npy (metres) or 16-bit .png (mm)
    /// [default without --eye: OUTPUT with "-depth.exr"].
    #[arg(long)]
    pub depth_out: Option<PathBuf>,
    /// With --eye: also write the sharp chart here.
    #[arg(long, requires = "eye")]
    pub sharp_out: Option<PathBuf>,
    /// Render what this eye sees of the chart (a preset name or an eye file).
    #[arg(long)]
    pub eye: Option<String>,
    #[command(flatten)]
    pub sim: super::sim_args::SimArgs,
    #[command(flatten)]
    pub eye_source: super::eye_source::EyeSourceArgs,
    #[command(flatten)]
    pub display: super::display::DisplayArgs,
    /// No summary line.
    #[arg(long)]
    pub quiet: bool,
}

/// Width used with --fov-deg when --width is not given.
const DEFAULT_FOV_WIDTH_PX: usize = 1024;

/// The chart specification the arguments describe.
pub fn spec(args: &ChartArgs) -> Result<ChartSpec> {
    let kind: ChartKind = args.kind.parse().context("--kind")?;
    let mut width = args
        .width
        .map(|w| super::count("--width", w, chart::layout::MAX_SIDE_PX))
        .transpose()?;
    let angular = given_angular(args);
    if matches!(angular, Some(AngularSize::FovDeg(_))) {
        width.get_or_insert(DEFAULT_FOV_WIDTH_PX);
    }
    let angular = angular.unwrap_or(AngularSize::ArcminPerPx(DEFAULT_ARCMIN_PER_PX));
    // Only a field of view depends on the width (the height is not used).
    let a = angular
        .arcmin_per_px(width.unwrap_or(1), 1)
        .map_err(|e| anyhow::anyhow!("--{}: {e}", e.field.replace('_', "-")))?;
    // A chart vsi cannot render (or vsi render read back) is refused here.
    let max = optics::psf::options::MAX_ARCMIN_PER_PX;
    if a > max {
        anyhow::bail!("the chart would have {a} arcmin per pixel, more than the {max} vsi renders: give a finer --arcmin-per-px, a wider --width or a smaller --fov-deg");
    }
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

/// The angular size the flags give (`None`: the default), the first of `--arcmin-per-px`,
/// `--fov-deg` and `--display-ppi` with `--viewing-distance-m`.
fn given_angular(args: &ChartArgs) -> Option<AngularSize> {
    if let Some(a) = args.arcmin_per_px {
        Some(AngularSize::ArcminPerPx(a))
    } else if let Some(fov) = args.fov_deg {
        Some(AngularSize::FovDeg(fov))
    } else if let (Some(ppi), Some(v)) = (args.display_ppi, args.viewing_distance_m) {
        Some(AngularSize::Display {
            ppi,
            viewing_distance_m: v,
        })
    } else {
        None
    }
}

/// The flags that set the chart's sampling, as typed, for errors.
fn angular_flags(args: &ChartArgs) -> String {
    given_angular(args).map_or_else(
        || format!("the default {DEFAULT_ARCMIN_PER_PX} arcmin per pixel"),
        |a| super::view::flag_words(&a),
    )
}

/// Runs `vsi chart`.
pub fn run(args: &ChartArgs) -> Result<()> {
    let spec = spec(args)?;
    let kind = super::output::image_kind(&args.output)?;
    // The -o picture's map (the sharp chart's too); EXR and NPY files ignore it.
    let display = args
        .display
        .for_picture(&args.output, kind)?
        .unwrap_or_default();
    let mut files = super::outputs::Files::new();
    if let Some(e) = &args.eye {
        files.input("--eye", Path::new(e));
    }
    files.output("-o", &args.output)?;
    let depth_out = match (&args.depth_out, &args.eye) {
        (Some(p), _) => Some(p.clone()),
        (None, None) => Some(depth_path_for(&args.output)),
        (None, Some(_)) => None,
    };
    if let Some(p) = &depth_out {
        files.output("--depth-out", p)?;
    }
    if let Some(p) = &args.sharp_out {
        files.output("--sharp-out", p)?;
    }
    // The eye's optics are resolved before the chart is drawn: a bad flag fails at once.
    let simulator = match args.eye.as_deref() {
        None => None,
        Some(e) => Some(super::scene::simulator_for(
            e,
            &args.eye_source,
            &args.sim,
            optics::psf::Method::Auto,
        )?),
    };
    let chart = chart::draw(&spec).map_err(|e| match e {
        // Too large or too narrow at the sampling the angular flags give: say which.
        chart::layout::ChartError::TooLarge { .. }
        | chart::layout::ChartError::TooNarrow { .. } => {
            anyhow::anyhow!("{}: {e}", angular_flags(args))
        }
        e => e.into(),
    })?;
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
    let Some(sim) = simulator else {
        let tx = vsi_io::atomic::begin();
        super::output::write_gray(
            &args.output,
            w,
            h,
            chart.luminance(),
            chart.arcmin_per_px(),
            display,
        )?;
        let depth_path = depth_out.expect("a chart without --eye writes its depth");
        super::output::write_depth(&depth_path, w, h, &depth)?;
        super::output::commit(tx)?;
        if !args.quiet {
            println!(
                "{summary} -> {} (depth {})",
                args.output.display(),
                depth_path.display()
            );
        }
        return Ok(());
    };
    args.sim.check_memory(w, h, 1)?;
    let (image, depth_map) = chart_image(&chart)?;
    let sim = super::scene::adapt(
        sim,
        &args.sim,
        optics::psf::Method::Auto,
        &image,
        args.quiet,
    )?;
    let bar = super::progress::Bar::new(args.quiet, "");
    let seen = sim.render(&image, &depth_map, &bar);
    bar.finish();
    let seen = seen.map_err(super::sim_args::flag_error)?;
    let tx = vsi_io::atomic::begin();
    super::output::write_rgb(
        &args.output,
        w,
        h,
        seen.image.channels(),
        chart.arcmin_per_px(),
        display,
    )?;
    if let Some(sharp) = &args.sharp_out {
        super::output::write_gray(
            sharp,
            w,
            h,
            chart.luminance(),
            chart.arcmin_per_px(),
            display,
        )?;
    }
    if let Some(depth_path) = &depth_out {
        super::output::write_depth(depth_path, w, h, &depth)?;
    }
    super::output::commit(tx)?;
    if !args.quiet {
        println!(
            "{summary}, seen by {} -> {}",
            super::scene::seen_by(&sim, &seen),
            args.output.display()
        );
    }
    Ok(())
}
