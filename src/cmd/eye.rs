//! `vsi eye`: list presets, describe an eye, fit Shack-Hartmann slopes, convert a prescription,
//! rescale to another pupil, and make the slopes an eye would give.

use std::path::{Path, PathBuf};

use anyhow::{anyhow, bail, Context, Result};
use clap::{Args, Subcommand};
use optics::fit::{self, FitOptions, SlopeModel};
use optics::limits::{show, Quantity, MAX_PRESCRIPTION_D};
use optics::presets::{DEFAULT_WAVELENGTH_NM, PRESETS};
use optics::pupil::{self, Extrapolation, PupilError};
use optics::refraction::{
    self, at_photopic_peak, PowerVector, RefractionMethod, SpheroCylinder, PHOTOPIC_PEAK_NM,
};
use optics::zernike::{term_count, Mode, MAX_RADIAL_ORDER};
use optics::{Eye, Side};
use vsi_io::eye_file::{self, EyeFileError};
use vsi_io::slopes::{self, SlopesError};

use super::eye_source::{measured, EyeSourceArgs, SideArg};
use crate::exit::Failure;

/// The `vsi eye` subcommands.
#[derive(Debug, Subcommand)]
pub enum EyeCommand {
    /// List the built-in eyes with their pupils, wavelengths and sources.
    List {
        /// Print a JSON array instead of a table.
        #[arg(long)]
        json: bool,
    },
    /// Print an eye's pupil, wavelength, RMS and refraction.
    Info(InfoArgs),
    /// Fit Zernike coefficients to Shack-Hartmann slopes (CSV: x_mm,y_mm,slope_x,slope_y).
    Fit(FitArgs),
    /// Make an eye file from a spectacle prescription.
    FromRx(FromRxArgs),
    /// Describe an eye over a smaller pupil (exact).
    Rescale(RescaleArgs),
    /// Write the slopes a Shack-Hartmann sensor would measure on an eye (square lenslets).
    Slopes(SlopesArgs),
    /// Objective refraction by every method (minimum RMS, paraxial, VSOTF, VSX, NS).
    Refract(super::refract::RefractArgs),
}

/// An eye given on the command line: a preset name or an eye file, with the flags that say
/// how to read it.
#[derive(Debug, Clone, Args)]
pub struct EyeArg {
    /// A preset name (see `vsi eye list`) or an eye file (.json, .toml, or a .csv table of
    /// j,c / n,m,c / n,m,magnitude,axis_deg; see docs/eyes.md, "Eye files").
    pub eye: String,
    #[command(flatten)]
    pub source: EyeSourceArgs,
}

impl EyeArg {
    /// The eye, read or looked up.
    pub fn resolve(&self) -> Result<Eye> {
        self.source.resolve(&self.eye)
    }
}

/// Arguments of `vsi eye info`.
#[derive(Debug, Args)]
#[command(allow_negative_numbers = true)]
pub struct InfoArgs {
    #[command(flatten)]
    eye: EyeArg,
    /// Describe the eye over this pupil diameter (mm) instead of the measured one.
    #[arg(long, value_name = "MM")]
    pupil_mm: Option<f64>,
    /// Allow a pupil larger than the measured one (extrapolates the polynomial).
    #[arg(long)]
    allow_extrapolation: bool,
    /// Refraction from the paraxial curvature (all rho^2 terms) instead of the 2nd order only.
    #[arg(long)]
    higher_order: bool,
    /// Also list the coefficients (j, n, m, um); in JSON as `zernike_um`.
    #[arg(long)]
    coefficients: bool,
    /// Print one JSON object.
    #[arg(long)]
    json: bool,
}

/// Arguments of `vsi eye fit`.
#[derive(Debug, Args)]
#[command(allow_negative_numbers = true)]
pub struct FitArgs {
    /// Slope file: CSV with columns x_mm,y_mm,slope_x,slope_y (mrad, slope = +dW/dx).
    slopes: PathBuf,
    /// Pupil diameter (mm) over which to define the coefficients.
    #[arg(long, value_name = "MM")]
    pupil_mm: f64,
    /// Highest radial order to fit (5 = 20 terms, j = 1..20), at most 30.
    #[arg(long, default_value_t = i64::from(fit::DEFAULT_ORDER))]
    order: i64,
    /// Wavelength (nm) recorded in the eye file.
    #[arg(long, value_name = "NM", default_value_t = DEFAULT_WAVELENGTH_NM)]
    wavelength_nm: f64,
    /// Square lenslet side (mm): model each slope as the average over the lenslet (exact);
    /// without it, as the gradient at the lenslet centre.
    #[arg(long, value_name = "MM")]
    lenslet_mm: Option<f64>,
    /// Name stored in the eye file (default: the slope file's name).
    #[arg(long)]
    name: Option<String>,
    /// Which eye was measured.
    #[arg(long, value_enum)]
    side: Option<SideArg>,
    /// Output eye file (JSON).
    #[arg(short, long)]
    output: PathBuf,
}

/// Arguments of `vsi eye from-rx`.
#[derive(Debug, Args)]
#[command(allow_negative_numbers = true)]
pub struct FromRxArgs {
    /// Sphere in diopters.
    #[arg(long)]
    sphere: f64,
    /// Cylinder in diopters (either sign).
    #[arg(
        long,
        alias = "cylinder",
        default_value_t = 0.0,
        allow_hyphen_values = true
    )]
    cyl: f64,
    /// Cylinder axis in degrees (0 to 180); needed when the cylinder is not zero.
    #[arg(long)]
    axis: Option<f64>,
    /// Pupil diameter (mm).
    #[arg(long, value_name = "MM")]
    pupil_mm: f64,
    /// Wavelength (nm) recorded in the eye file.
    #[arg(long, value_name = "NM", default_value_t = DEFAULT_WAVELENGTH_NM)]
    wavelength_nm: f64,
    /// Name stored in the eye file.
    #[arg(long)]
    name: Option<String>,
    /// Output eye file (JSON).
    #[arg(short, long)]
    output: PathBuf,
}

/// Arguments of `vsi eye rescale`.
#[derive(Debug, Args)]
#[command(allow_negative_numbers = true)]
pub struct RescaleArgs {
    #[command(flatten)]
    eye: EyeArg,
    /// New pupil diameter (mm).
    #[arg(long, value_name = "MM")]
    pupil_mm: f64,
    /// Allow a pupil larger than the measured one (extrapolates the polynomial).
    #[arg(long)]
    allow_extrapolation: bool,
    /// Output eye file (JSON).
    #[arg(short, long)]
    output: PathBuf,
}

/// Arguments of `vsi eye slopes`.
#[derive(Debug, Args)]
#[command(allow_negative_numbers = true)]
pub struct SlopesArgs {
    #[command(flatten)]
    eye: EyeArg,
    /// Lenslet pitch (mm) of the square grid over the eye's pupil; slopes are averaged over
    /// each lenslet.
    #[arg(long, value_name = "MM", default_value_t = 0.5)]
    lenslet_mm: f64,
    /// Output slope file (CSV).
    #[arg(short, long)]
    output: PathBuf,
}

/// Runs a `vsi eye` subcommand.
pub fn run(command: EyeCommand) -> Result<()> {
    match command {
        EyeCommand::List { json } => list(json),
        EyeCommand::Info(a) => info(a),
        EyeCommand::Fit(a) => fit(a),
        EyeCommand::FromRx(a) => from_rx(a),
        EyeCommand::Rescale(a) => rescale(a),
        EyeCommand::Slopes(a) => write_slopes(a),
        EyeCommand::Refract(a) => super::refract::run(a),
    }
}

/// A command-line number that must be positive and finite.
fn positive(flag: &str, value: f64) -> Result<f64> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        bail!("{flag}: must be a positive finite number, got {value}")
    }
}

/// A prescription power (diopters) within +-[`MAX_PRESCRIPTION_D`], named by its flag.
fn power(flag: &str, value: f64) -> Result<f64> {
    if value.is_finite() && value.abs() <= MAX_PRESCRIPTION_D {
        Ok(value)
    } else {
        bail!(
            "{flag}: must be -{MAX_PRESCRIPTION_D} to {MAX_PRESCRIPTION_D} diopters, got {}",
            show(value)
        )
    }
}

/// Diopters as printed: two decimals with a sign, no "-0.00".
fn diopters(v: f64) -> String {
    let r = (v * 100.0).round() / 100.0 + 0.0;
    format!("{r:+.2}")
}

fn save_eye(path: &Path, eye: &Eye) -> Result<()> {
    eye_file::write_eye_json(path, eye).map_err(|e| match e {
        EyeFileError::Write(w) => anyhow!(Failure(w.to_string())),
        other => other.into(),
    })
}

fn list(json: bool) -> Result<()> {
    if json {
        let items: Vec<_> = PRESETS
            .iter()
            .map(|p| {
                serde_json::json!({
                    "name": p.name,
                    "pupil_diameter_mm": p.pupil_diameter_mm,
                    "wavelength_nm": p.wavelength_nm,
                    "description": p.description,
                    "source": p.source,
                })
            })
            .collect();
        println!("{}", serde_json::to_string_pretty(&items)?);
        return Ok(());
    }
    for p in PRESETS {
        println!(
            "{:<17} {:>4} mm {:>4} nm  {}",
            p.name, p.pupil_diameter_mm, p.wavelength_nm, p.description
        );
    }
    Ok(())
}

fn extrapolation(allow: bool) -> Extrapolation {
    if allow {
        Extrapolation::Allow
    } else {
        Extrapolation::Refuse
    }
}

/// The eye over `pupil_mm` (when given), warning on extrapolation.
pub(super) fn at_pupil(mut eye: Eye, pupil_mm: Option<f64>, allow: bool) -> Result<Eye> {
    if let Some(p) = pupil_mm {
        let p = measured("--pupil-mm", Quantity::PupilMm, p)?;
        let measured = eye.wavefront.pupil_diameter_mm();
        eye.wavefront =
            pupil::rescale(&eye.wavefront, p, extrapolation(allow)).map_err(|e| match e {
                PupilError::Extrapolation { .. } => anyhow!(
                    "--pupil-mm {p}: larger than the measured {measured} mm pupil of `{}`; the \
                     aberrations outside it are unknown (--allow-extrapolation continues the polynomial)",
                    eye.name
                ),
                other => anyhow!("--pupil-mm {p}: {other}"),
            })?;
        if p > measured {
            eprintln!(
                "vsi: warning: {p} mm is larger than the measured {measured} mm pupil; the \
                 wavefront outside it is extrapolated and may be far from the real eye"
            );
        }
    }
    Ok(eye)
}

/// The Zernike refraction of `w` at 555 nm, as `vsi eye info --json` gives it.
pub fn refraction_at_555(w: &optics::Wavefront) -> serde_json::Value {
    let pv = PowerVector::from_wavefront(w, RefractionMethod::Zernike);
    let at = at_photopic_peak(pv, pv.to_sphero_cylinder(), w.wavelength_nm());
    let (shift_d, m_555, rx) = (at.shift_d, at.m_d, at.rx);
    serde_json::json!({
        "wavelength_nm": PHOTOPIC_PEAK_NM,
        "chromatic_shift_D": shift_d + 0.0,
        "M_D": m_555 + 0.0,
        "sphere_D": rx.sphere_d + 0.0,
        "cylinder_D": rx.cylinder_d + 0.0,
        "axis_deg": rx.axis_deg + 0.0,
    })
}

fn info(a: InfoArgs) -> Result<()> {
    let eye = at_pupil(a.eye.resolve()?, a.pupil_mm, a.allow_extrapolation)?;
    let w = &eye.wavefront;
    let method = if a.higher_order {
        RefractionMethod::HigherOrder
    } else {
        RefractionMethod::Zernike
    };
    let pv = PowerVector::from_wavefront(w, method);
    let rx = pv.to_sphero_cylinder();
    let at = at_photopic_peak(pv, rx, w.wavelength_nm());
    let (shift_d, m_555, rx_555) = (at.shift_d, at.m_d, at.rx);
    if a.json {
        let mut obj = serde_json::json!({
            "name": eye.name,
            "pupil_diameter_mm": w.pupil_diameter_mm(),
            "wavelength_nm": w.wavelength_nm(),
            "rms_um": w.rms_um() + 0.0,
            "rms_higher_order_um": w.rms_higher_order_um() + 0.0,
            "M_D": pv.m_d + 0.0,
            "J0_D": pv.j0_d + 0.0,
            "J45_D": pv.j45_d + 0.0,
            "sphere_D": rx.sphere_d + 0.0,
            "cylinder_D": rx.cylinder_d + 0.0,
            "axis_deg": rx.axis_deg + 0.0,
            "refraction_method": if a.higher_order { "higher-order" } else { "zernike" },
            "refraction_wavelength_nm": w.wavelength_nm(),
            "refraction_at_555nm": {
                "wavelength_nm": PHOTOPIC_PEAK_NM,
                "chromatic_shift_D": shift_d + 0.0,
                "M_D": m_555 + 0.0,
                "sphere_D": rx_555.sphere_d + 0.0,
                "cylinder_D": rx_555.cylinder_d + 0.0,
                "axis_deg": rx_555.axis_deg + 0.0,
            },
        });
        if let Some(side) = eye.side {
            obj["side"] = if side == Side::OD { "OD" } else { "OS" }.into();
        }
        if a.coefficients {
            obj["zernike_um"] = w.coefficients_um().into();
        }
        println!("{}", serde_json::to_string_pretty(&obj)?);
        return Ok(());
    }
    println!("eye          {}", eye.name);
    if let Some(s) = &eye.source {
        println!("source       {s}");
    }
    if let Some(side) = eye.side {
        println!(
            "side         {}",
            if side == Side::OD {
                "OD (right)"
            } else {
                "OS (left)"
            }
        );
    }
    println!("pupil        {} mm", w.pupil_diameter_mm());
    println!("wavelength   {} nm", w.wavelength_nm());
    println!(
        "terms        {} (to radial order {})",
        w.coefficients_um().len(),
        w.max_order()
    );
    // `+ 0.0` turns the -0.0 of an empty sum into 0.
    println!(
        "RMS          {:.4} um total, {:.4} um higher order",
        w.rms_um() + 0.0,
        w.rms_higher_order_um() + 0.0
    );
    let label = if a.higher_order {
        " (higher-order)"
    } else {
        ""
    };
    println!(
        "power vector M {} D, J0 {} D, J45 {} D{label}",
        diopters(pv.m_d),
        diopters(pv.j0_d),
        diopters(pv.j45_d)
    );
    println!(
        "refraction   S {} C {} x {:.0}{label} at {} nm (the measurement wavelength)",
        diopters(rx.sphere_d),
        diopters(rx.cylinder_d),
        rx.axis_deg,
        w.wavelength_nm()
    );
    println!(
        "at {PHOTOPIC_PEAK_NM} nm    S {} C {} x {:.0}, M {} D (chromatic shift {} D)",
        diopters(rx_555.sphere_d),
        diopters(rx_555.cylinder_d),
        rx_555.axis_deg,
        diopters(m_555),
        diopters(shift_d)
    );
    if a.coefficients {
        println!("   j  n   m   c_um");
        for (j, c) in w.coefficients_um().iter().enumerate() {
            let mode = Mode::from_ansi(j)?;
            println!("{j:>4} {:>2} {:>3}   {c:+.6}", mode.n, mode.m);
        }
    }
    Ok(())
}

/// Refuses an output that is the command's input or whose folder is missing, before work.
fn check_output(input_flag: &str, input: &Path, output: &Path) -> Result<()> {
    super::outputs::Files::new()
        .input(input_flag, input)
        .output("-o", output)
        .map(drop)
}

fn fit(a: FitArgs) -> Result<()> {
    check_output("the slopes", &a.slopes, &a.output)?;
    let pupil_mm = measured("--pupil-mm", Quantity::PupilMm, a.pupil_mm)?;
    let wavelength_nm = measured("--wavelength-nm", Quantity::WavelengthNm, a.wavelength_nm)?;
    // Within 1..=MAX_RADIAL_ORDER (30), so the conversion to u32 cannot fail.
    let order = super::count("--order", a.order, MAX_RADIAL_ORDER as usize)? as u32;
    let model = match a.lenslet_mm {
        Some(p) => SlopeModel::Averaged {
            pitch_mm: positive("--lenslet-mm", p)?,
        },
        None => SlopeModel::Centre,
    };
    let lenslets = slopes::read_slopes(&a.slopes)?;
    let options = FitOptions {
        pupil_diameter_mm: pupil_mm,
        max_order: order,
        wavelength_nm,
        model,
    };
    let result = fit::fit_slopes(&lenslets, &options)
        .with_context(|| format!("{}: cannot fit", a.slopes.display()))?;
    if result.lenslets_dropped > 0 {
        eprintln!(
            "vsi: warning: {}: dropped {} of {} lenslets whose centre lies outside the {pupil_mm} mm pupil",
            a.slopes.display(),
            result.lenslets_dropped,
            lenslets.len()
        );
    }
    let name = a.name.unwrap_or_else(|| {
        a.slopes
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "fit".into())
    });
    let model_text = match model {
        SlopeModel::Centre => "centre gradient".to_string(),
        SlopeModel::Averaged { pitch_mm } => format!("averaged over {pitch_mm} mm lenslets"),
    };
    let eye = Eye {
        name,
        source: Some(format!(
            "Shack-Hartmann fit of {} ({} lenslets, order {}, {model_text}, residual RMS {:.3e} mrad, condition number {:.3})",
            a.slopes.display(),
            result.lenslets_used,
            order,
            result.residual_rms_mrad,
            result.condition_number
        )),
        side: a.side.map(Side::from),
        wavefront: result.wavefront,
        straylight: None,
    };
    save_eye(&a.output, &eye)?;
    let rx =
        PowerVector::from_wavefront(&eye.wavefront, RefractionMethod::Zernike).to_sphero_cylinder();
    println!(
        "fitted {} terms (order {}) to {} lenslets ({model_text}): residual RMS {:.3e} mrad, condition number {:.3}",
        term_count(order) - 1,
        order,
        result.lenslets_used,
        result.residual_rms_mrad,
        result.condition_number
    );
    println!(
        "RMS {:.4} um, higher order {:.4} um; refraction S {} C {} x {:.0}; wrote {}",
        eye.wavefront.rms_um(),
        eye.wavefront.rms_higher_order_um(),
        diopters(rx.sphere_d),
        diopters(rx.cylinder_d),
        rx.axis_deg,
        a.output.display()
    );
    Ok(())
}

fn from_rx(a: FromRxArgs) -> Result<()> {
    super::outputs::Files::new().output("-o", &a.output)?;
    let sphere_d = power("--sphere", a.sphere)?;
    let cylinder_d = power("--cyl", a.cyl)?;
    let axis_deg = match a.axis {
        Some(x) if x.is_finite() && (0.0..=180.0).contains(&x) => x,
        Some(x) => bail!("--axis: must be 0 to 180 degrees, got {x}"),
        None if cylinder_d != 0.0 => bail!("--axis: needed with a non-zero --cyl {cylinder_d}"),
        None => 0.0,
    };
    let pupil_mm = measured("--pupil-mm", Quantity::PupilMm, a.pupil_mm)?;
    let wavelength_nm = measured("--wavelength-nm", Quantity::WavelengthNm, a.wavelength_nm)?;
    let rx = SpheroCylinder {
        sphere_d,
        cylinder_d,
        axis_deg,
    };
    let wavefront = refraction::wavefront_from_rx(rx, pupil_mm, wavelength_nm)?;
    let text = format!(
        "S {} C {} x {axis_deg}",
        diopters(sphere_d),
        diopters(cylinder_d)
    );
    let eye = Eye {
        name: a.name.unwrap_or_else(|| format!("rx {text}")),
        source: Some(format!(
            "prescription {text} at a {pupil_mm} mm pupil (power vectors, Thibos et al. 2004)"
        )),
        side: None,
        wavefront,
        straylight: None,
    };
    save_eye(&a.output, &eye)?;
    let w = &eye.wavefront;
    let back = PowerVector::from_wavefront(w, RefractionMethod::Zernike).to_sphero_cylinder();
    println!(
        "c(2,-2) {:.5} um, c(2,0) {:.5} um, c(2,2) {:.5} um over {pupil_mm} mm (back: S {} C {} x {:.0}); wrote {}",
        w.coefficient_um(3),
        w.coefficient_um(4),
        w.coefficient_um(5),
        diopters(back.sphere_d),
        diopters(back.cylinder_d),
        back.axis_deg,
        a.output.display()
    );
    Ok(())
}

fn rescale(a: RescaleArgs) -> Result<()> {
    check_output("the eye", Path::new(&a.eye.eye), &a.output)?;
    let mut eye = at_pupil(a.eye.resolve()?, Some(a.pupil_mm), a.allow_extrapolation)?;
    if let Some(s) = &eye.source {
        eye.source = Some(format!("{s}; rescaled to a {} mm pupil", a.pupil_mm));
    }
    save_eye(&a.output, &eye)?;
    println!(
        "{} over {} mm: RMS {:.4} um, higher order {:.4} um; wrote {}",
        eye.name,
        a.pupil_mm,
        eye.wavefront.rms_um(),
        eye.wavefront.rms_higher_order_um(),
        a.output.display()
    );
    Ok(())
}

/// Most lenslets `vsi eye slopes` generates (a 1000 x 1000 grid).
const MAX_GENERATED_LENSLETS: usize = 1_000_000;

fn write_slopes(a: SlopesArgs) -> Result<()> {
    check_output("the eye", Path::new(&a.eye.eye), &a.output)?;
    let eye = a.eye.resolve()?;
    let pitch_mm = positive("--lenslet-mm", a.lenslet_mm)?;
    // Real sensors have a few hundred to a few thousand lenslets; the cap keeps a typo such as
    // 0.001 mm from asking for millions of lenslets and gigabytes.
    let across = eye.wavefront.pupil_diameter_mm() / pitch_mm;
    if across * across > MAX_GENERATED_LENSLETS as f64 {
        bail!(
            "--lenslet-mm {pitch_mm}: a {} mm pupil would hold about {:.0} lenslets, more than the \
             {MAX_GENERATED_LENSLETS} this command writes",
            eye.wavefront.pupil_diameter_mm(),
            across * across * std::f64::consts::FRAC_PI_4
        );
    }
    let centres = fit::square_grid(eye.wavefront.pupil_diameter_mm(), pitch_mm);
    if centres.is_empty() {
        bail!(
            "--lenslet-mm {pitch_mm}: no lenslet centre falls inside the {} mm pupil",
            eye.wavefront.pupil_diameter_mm()
        );
    }
    let lenslets = fit::model_slopes(&eye.wavefront, &centres, SlopeModel::Averaged { pitch_mm });
    slopes::write_slopes(&a.output, &lenslets).map_err(|e| match e {
        SlopesError::Write(w) => anyhow!(Failure(w.to_string())),
        other => other.into(),
    })?;
    println!(
        "{} lenslets of {pitch_mm} mm over the {} mm pupil of {}; wrote {}",
        lenslets.len(),
        eye.wavefront.pupil_diameter_mm(),
        eye.name,
        a.output.display()
    );
    Ok(())
}
