//! `vsi report`: one self-contained HTML page about an eye (or two, side by side) for the
//! clinic: the wavefront, PSF and MTF, RMS by order, the eye chart as the eye sees it, and the
//! same street by day and by night. Every picture is embedded, so the file can be mailed or
//! printed to PDF from a browser.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{bail, Context, Result};
use optics::correction::Correction;
use optics::objective::{objective_refraction, ObjectiveMethod, ObjectiveRefraction};
use optics::psf::metrics::radial_mtf;
use optics::psf::{compute_psf, Grid, PsfOptions};
use optics::zernike::Mode;
use optics::Eye;
use render::{SimulateOptions, Spectrum};
use report::html::{Page, Picture};
use vsi_io::image_file::PngDepth;
use vsi_io::tonemap::{DisplayMap, Tonemap};

use crate::exit::Failure;

mod sections;

/// The street by day (`scenes/street.toml`), built in so that a report needs no files.
const DAY_TOML: &str = include_str!("../../scenes/street.toml");
/// The street by night (`scenes/night-street.toml`).
const NIGHT_TOML: &str = include_str!("../../scenes/night-street.toml");
/// Luminance of the day street's white (cd/m2): a street under an overcast sky, whose mean of
/// a few hundred cd/m2 sets a pupil of about 3 mm.
const DAY_WHITE_CD_M2: f64 = 1000.0;
/// Luminance the night eye adapts to (cd/m2): the lit road, about 1 cd/m2. The mean of the
/// night picture is set by a few lamps of 10^4 cd/m2 and would give a day-sized pupil, while
/// the eye on a night street looks at the road; 1 cd/m2 over the field gives a pupil of about
/// 5.7 mm at 28 by Watson & Yellott, the large pupil that makes night halos.
const NIGHT_ADAPTING_CD_M2: f64 = 1.0;
/// Exposure of the night picture, as in the demo's night row (stops).
const NIGHT_EXPOSURE_EV: f64 = super::demo_night::NIGHT_EXPOSURE_EV;
/// Angular size of the chart's pixels (arcmin): fine enough that the 6/6 line's strokes
/// (1 arcmin) span two pixels, coarse enough that the page stays a few megabytes.
const CHART_ARCMIN_PER_PX: f64 = 0.5;
/// The chart's lines (logMAR): 6/60 down to 6/4.8.
const CHART_LINES: &str = "1.0:-0.1";
/// Width the chart and street pictures are shown at on the page (CSS px).
const SHOWN_WIDTH_PX: u32 = 440;
/// Width of the PSF figure on the page (CSS px).
const PSF_SHOWN_WIDTH_PX: u32 = 900;
/// PSF window side (pixels, odd).
const PSF_SIZE: usize = 201;
/// Geometric blur disc per diopter and mm of pupil (arcmin): p * D radians.
const ARCMIN_PER_D_MM: f64 = 180.0 * 60.0 / std::f64::consts::PI / 1000.0;
/// Margin the PSF window keeps around the defocus disc (factor on its diameter).
const PSF_WINDOW_MARGIN: f64 = 2.0;
/// Finest and coarsest PSF pixels of the figure (arcmin).
const PSF_ARCMIN_RANGE: (f64, f64) = (0.1, 2.0);
/// Defocus range of the acuity curve (D, added to the best-corrected eye; negative is myopic
/// blur): the near range a presbyope asks about and a little beyond distance.
const ACUITY_FOCUS_D: (f64, f64) = (-3.0, 1.0);
/// Step of the acuity curve (D).
const ACUITY_FOCUS_STEP_D: f64 = 0.25;
/// Wavelength of the figures (nm): the peak of photopic sensitivity.
const FIGURE_WAVELENGTH_NM: f64 = 555.0;

/// Arguments of `vsi report`.
#[derive(Debug, clap::Args)]
pub struct ReportArgs {
    /// Eye: a preset name or an eye file.
    pub eye: String,
    /// A second eye shown beside the first (the other eye, or the same eye after surgery).
    #[arg(long, value_name = "EYE")]
    pub compare: Option<String>,
    #[command(flatten)]
    pub eye_source: super::eye_source::EyeSourceArgs,
    /// Pupil diameter in mm for the PSF, the chart and the day street [default: each eye's
    /// measured pupil; smaller is rescaled exactly, larger is refused].
    #[arg(long, value_name = "MM", allow_negative_numbers = true)]
    pub pupil_mm: Option<f64>,
    /// Distance of the eye chart in metres.
    #[arg(
        long,
        value_name = "M",
        default_value_t = 6.0,
        allow_negative_numbers = true
    )]
    pub distance_m: f64,
    /// The patient's age in years (accommodation, the night pupil) [default: 20].
    #[arg(long, value_name = "YEARS", allow_negative_numbers = true)]
    pub age: Option<f64>,
    /// The HTML file to write.
    #[arg(short = 'o', long, value_name = "REPORT.html")]
    pub output: PathBuf,
    /// No progress lines on stderr.
    #[arg(long)]
    pub quiet: bool,
}

/// Everything the page says about one eye.
struct EyeFindings {
    eye: Eye,
    pupil_mm: f64,
    rms_by_order: Vec<(u32, f64)>,
    psf_png: Vec<u8>,
    refractions: Vec<ObjectiveRefraction>,
    /// The best correction in words (`corrected: sphcyl -2.27 -0.46 x 19`).
    correction_text: String,
    chart_png: Vec<u8>,
    corrected_chart_png: Vec<u8>,
    acuity_uncorrected: acuity::Acuity,
    acuity_corrected: acuity::Acuity,
    acuity_curve_png: Vec<u8>,
    day_png: Vec<u8>,
    day_pupil_mm: f64,
    night_png: Vec<u8>,
    night_pupil_mm: f64,
}

/// Runs `vsi report`.
pub fn run(a: &ReportArgs) -> Result<()> {
    let t = Instant::now();
    let ext = a.output.extension().and_then(|e| e.to_str());
    if !matches!(ext, Some(e) if e.eq_ignore_ascii_case("html") || e.eq_ignore_ascii_case("htm")) {
        bail!(
            "-o {}: the report is an HTML file (.html)",
            a.output.display()
        );
    }
    let mut files = super::outputs::Files::new();
    files.input("eye", Path::new(&a.eye));
    if let Some(c) = &a.compare {
        files.input("--compare", Path::new(c));
    }
    files.output("-o", &a.output)?;
    if !(a.distance_m.is_finite() && a.distance_m >= 0.1) {
        bail!(
            "--distance-m {}: give a distance of at least 0.1 m",
            a.distance_m
        );
    }
    if let Some(age) = a.age {
        if !(age.is_finite() && (0.0..=render::simulator::options::MAX_AGE_YEARS).contains(&age)) {
            bail!("--age {age}: give an age in years between 0 and 120");
        }
    }
    let mut specs = vec![a.eye.as_str()];
    specs.extend(a.compare.as_deref());
    // Every eye is read, and its pupil checked, before any picture is made.
    let eyes: Vec<Eye> = specs
        .iter()
        .map(|s| a.eye_source.resolve(s))
        .collect::<Result<_>>()?;
    for e in &eyes {
        if let Some(p) = a.pupil_mm {
            let measured = e.wavefront.pupil_diameter_mm();
            if !(p.is_finite() && p > 0.0) {
                bail!("--pupil-mm {p}: give a diameter in mm");
            }
            if p > measured * (1.0 + 1e-9) {
                bail!("--pupil-mm {p}: larger than the {measured} mm over which eye {:?} was measured (extrapolation is refused)", e.name);
            }
        }
    }
    let chart = chart::draw(&chart_spec(a.distance_m)?)?;
    let findings: Vec<EyeFindings> = eyes
        .into_iter()
        .map(|e| {
            let name = e.name.clone();
            findings(e, a, &chart).with_context(|| format!("eye {name:?}"))
        })
        .collect::<Result<_>>()?;
    let page = sections::page(&findings, &chart, a)?;
    let html = page.render();
    vsi_io::write_bytes_atomic(&a.output, html.as_bytes()).map_err(|e| Failure(e.to_string()))?;
    if !a.quiet {
        println!(
            "report on {} ({} pictures, {:.1} MB) -> {} in {:.1} s",
            findings
                .iter()
                .map(|f| f.eye.name.as_str())
                .collect::<Vec<_>>()
                .join(" and "),
            page.picture_count(),
            html.len() as f64 / 1e6,
            a.output.display(),
            t.elapsed().as_secs_f64()
        );
    }
    Ok(())
}

/// The chart the report shows, at `distance_m`.
fn chart_spec(distance_m: f64) -> Result<chart::ChartSpec> {
    Ok(chart::ChartSpec {
        lines: Some(chart::layout::parse_lines(CHART_LINES)?),
        distance_m,
        ..chart::ChartSpec::new(chart::ChartKind::Etdrs, CHART_ARCMIN_PER_PX)
    })
}

/// RMS of each radial order `n >= 2` (um): the root sum of squares of its coefficients.
fn rms_by_order(w: &optics::Wavefront) -> Vec<(u32, f64)> {
    let mut sums = vec![0.0; w.max_order() as usize + 1];
    for (j, c) in w.coefficients_um().iter().enumerate() {
        if let Ok(m) = Mode::from_ansi(j) {
            sums[m.n as usize] += c * c;
        }
    }
    sums.iter()
        .enumerate()
        .skip(2)
        .map(|(n, s)| (n as u32, s.sqrt()))
        .collect()
}

/// A PSF window that holds the eye's defocus disc at `pupil_mm`: pixels of
/// `disc * margin / size`, within [`PSF_ARCMIN_RANGE`].
fn psf_grid(eye: &Eye, pupil_mm: f64) -> Result<Grid> {
    let pv = optics::refraction::PowerVector::from_wavefront(
        &eye.wavefront,
        optics::refraction::RefractionMethod::Zernike,
    );
    let worst_d = pv.m_d.abs() + pv.j0_d.hypot(pv.j45_d);
    let disc_arcmin = pupil_mm * worst_d * ARCMIN_PER_D_MM;
    let (lo, hi) = PSF_ARCMIN_RANGE;
    let a = (disc_arcmin * PSF_WINDOW_MARGIN / PSF_SIZE as f64).clamp(lo, hi);
    Ok(Grid::new(PSF_SIZE, a)?)
}

/// A rendered picture as PNG bytes, through `display`.
fn png(image: &render::LinearImage, display: DisplayMap) -> Result<Vec<u8>> {
    vsi_io::encode_png(
        image.width(),
        image.height(),
        image.channels(),
        PngDepth::Eight,
        &display,
        &[],
    )
    .map_err(|e| anyhow::anyhow!("encoding a picture of the report: {e}"))
}

/// The simulator of `eye` at `pupil_mm` for the report's pictures, corrected by `correction`.
fn simulator(
    eye: &Eye,
    pupil_mm: f64,
    age: Option<f64>,
    correction: Correction,
) -> Result<render::Simulator> {
    let opts = SimulateOptions {
        pupil_mm: Some(pupil_mm),
        correction,
        accommodation: render::Accommodation::Fixate {
            distance_m: f64::INFINITY,
            age_years: age,
        },
        spectrum: Spectrum::Rgb,
        ..SimulateOptions::default()
    };
    render::Simulator::new(eye, &opts).map_err(super::sim_args::flag_error)
}

/// How a street's light sets the pupil.
enum Adaptation {
    /// To the picture's mean luminance.
    PictureMean,
    /// To a field of this luminance (cd/m2).
    Field(f64),
}

/// A scene as the eye sees it, with the pupil the light sets (Watson & Yellott, at most the
/// measured pupil and `max_pupil_mm`).
#[allow(clippy::too_many_arguments)]
fn street(
    eye: &Eye,
    toml: &str,
    name: &str,
    white_cd_m2: f64,
    adaptation: Adaptation,
    max_pupil_mm: f64,
    age: Option<f64>,
    display: DisplayMap,
) -> Result<(Vec<u8>, f64)> {
    let s = scene::parse(toml, name, name, Path::new("."), white_cd_m2)?;
    let img = scene::rasterize(&s);
    let (linear, depth) = img.pictures()?;
    let mut adapting = render::adapting::Adapting::of(&linear, white_cd_m2);
    if let Adaptation::Field(l) = adaptation {
        adapting.luminance_cd_m2 = l;
    }
    let p = render::adapting::adapted_pupil(
        eye,
        adapting,
        super::light::pupil_age(age),
        optics::pupil_light::Eyes::Two,
    );
    let pupil_mm = p.pupil_mm.min(max_pupil_mm);
    let sim = simulator(eye, pupil_mm, age, Correction::SphCyl)?;
    let seen = sim
        .render(&linear, &depth, &render::simulator::Silent)
        .map_err(super::sim_args::flag_error)?;
    Ok((png(&seen.image, display)?, pupil_mm))
}

/// The predicted acuity of `eye` at the chart's distance, uncorrected and best-corrected, and
/// the best-corrected eye's acuity through focus as a PNG.
fn predicted_acuity(
    eye: &Eye,
    pupil_mm: f64,
    a: &ReportArgs,
) -> Result<(acuity::Acuity, acuity::Acuity, Vec<u8>)> {
    use rayon::prelude::*;
    let opts = acuity::AcuityOptions {
        pupil_mm: Some(pupil_mm),
        distance_m: a.distance_m,
        age_years: a.age.unwrap_or(acuity::DEFAULT_AGE_YEARS),
        ..acuity::AcuityOptions::default()
    };
    let explain = |e: acuity::AcuityError| anyhow::anyhow!("predicting acuity: {e}");
    let uncorrected = acuity::predict(eye, &opts).map_err(explain)?;
    let best = super::acuity::corrected_eye(eye.clone(), &Correction::SphCyl, Some(pupil_mm))?;
    let corrected = acuity::predict(&best, &opts).map_err(explain)?;
    let (lo, hi) = ACUITY_FOCUS_D;
    let steps = ((hi - lo) / ACUITY_FOCUS_STEP_D).round() as usize;
    let points: Vec<report::FocusPoint> = (0..=steps)
        .into_par_iter()
        .map(|i| {
            let d = lo + i as f64 * ACUITY_FOCUS_STEP_D;
            let o = acuity::AcuityOptions {
                defocus_d: d,
                ..opts.clone()
            };
            acuity::predict(&best, &o)
                .map(|r| report::FocusPoint {
                    defocus_d: d,
                    logmar: r.logmar,
                })
                .map_err(explain)
        })
        .collect::<Result<_>>()?;
    let png = report::acuity_plot::acuity_through_focus_png(
        &format!(
            "{}, best-corrected: predicted acuity through focus ({pupil_mm} mm pupil)",
            eye.name
        ),
        &points,
    )
    .map_err(|e| Failure(e.to_string()))?;
    Ok((uncorrected, corrected, png))
}

/// What the page says about `eye`.
fn findings(eye: Eye, a: &ReportArgs, chart: &chart::Chart) -> Result<EyeFindings> {
    let t = Instant::now();
    let measured_mm = eye.wavefront.pupil_diameter_mm();
    let pupil_mm = a.pupil_mm.unwrap_or(measured_mm);
    let opts = PsfOptions {
        pupil_mm: Some(pupil_mm),
        wavelength_nm: Some(FIGURE_WAVELENGTH_NM),
        ..PsfOptions::default()
    };
    let resolved = opts.resolve(&eye)?;
    let grid = psf_grid(&eye, pupil_mm)?;
    let psf = compute_psf(&eye, &opts, grid)?;
    let psf_png = report::psf_plot::psf_png(
        &format!(
            "{}: pupil {pupil_mm} mm, {FIGURE_WAVELENGTH_NM} nm, object at infinity, relaxed",
            eye.name
        ),
        &psf.psf,
        &resolved.wavefront,
        psf.vergence_d,
        psf.wavelength_nm,
        &radial_mtf(&psf.psf),
    )
    .map_err(|e| Failure(e.to_string()))?;
    let (acuity_uncorrected, acuity_corrected, acuity_curve_png) =
        predicted_acuity(&eye, pupil_mm, a)?;
    let refractions = ObjectiveMethod::ALL
        .iter()
        .map(|&m| objective_refraction(&resolved.wavefront, FIGURE_WAVELENGTH_NM, m))
        .collect::<Result<Vec<_>, _>>()?;
    let (image, depth) = super::chart::chart_image(chart)?;
    let mut charts = Vec::new();
    let mut correction_text = String::new();
    for correction in [Correction::None, Correction::SphCyl] {
        let sim = simulator(&eye, pupil_mm, a.age, correction)?;
        if let Some(t) = super::correct_args::summary(&sim.optics().correction) {
            correction_text = t;
        }
        let seen = sim
            .render(&image, &depth, &render::simulator::Silent)
            .map_err(super::sim_args::flag_error)?;
        charts.push(png(&seen.image, DisplayMap::default())?);
    }
    let corrected_chart_png = charts.pop().expect("two charts");
    let chart_png = charts.pop().expect("two charts");
    let (day_png, day_pupil_mm) = street(
        &eye,
        DAY_TOML,
        "street",
        DAY_WHITE_CD_M2,
        Adaptation::PictureMean,
        pupil_mm,
        a.age,
        DisplayMap::default(),
    )?;
    let (night_png, night_pupil_mm) = street(
        &eye,
        NIGHT_TOML,
        "night-street",
        scene::DEFAULT_WHITE_CD_M2,
        Adaptation::Field(NIGHT_ADAPTING_CD_M2),
        measured_mm,
        a.age,
        DisplayMap::new(Tonemap::Filmic, NIGHT_EXPOSURE_EV)?,
    )?;
    if !a.quiet {
        eprintln!(
            "vsi: report: eye {:?} in {:.1} s",
            eye.name,
            t.elapsed().as_secs_f64()
        );
    }
    Ok(EyeFindings {
        rms_by_order: rms_by_order(&resolved.wavefront),
        eye,
        pupil_mm,
        psf_png,
        refractions,
        correction_text,
        chart_png,
        corrected_chart_png,
        acuity_uncorrected,
        acuity_corrected,
        acuity_curve_png,
        day_png,
        day_pupil_mm,
        night_png,
        night_pupil_mm,
    })
}
