//! `vsi eye refract`: the objective refraction of an eye by every method (minimum RMS,
//! paraxial, and the lenses that maximise VSOTF, VSX and neural sharpness).

use anyhow::{anyhow, bail, Result};
use clap::Args;
use optics::objective::{objective_refraction, ObjectiveError, ObjectiveMethod};
use optics::psf::options::WAVELENGTH_RANGE_NM;

use super::eye::EyeArg;
use crate::exit::Failure;

/// Wavelength (nm) at which the eye is refracted unless told otherwise: the peak of the
/// photopic luminous efficiency V(lambda), as `vsi eye info` uses.
const DEFAULT_REFRACTION_NM: f64 = 555.0;

/// Arguments of `vsi eye refract`.
#[derive(Debug, Args)]
#[command(allow_negative_numbers = true)]
pub struct RefractArgs {
    #[command(flatten)]
    eye: EyeArg,
    /// Refract over this pupil diameter (mm; default the measured one, smaller is exact).
    #[arg(long, value_name = "MM")]
    pupil_mm: Option<f64>,
    /// Wavelength (nm) at which the eye is refracted; the chromatic eye's focus shift from
    /// the measurement wavelength is applied.
    #[arg(long, value_name = "NM", default_value_t = DEFAULT_REFRACTION_NM)]
    wavelength_nm: f64,
    /// Allow a pupil larger than the measured one (continues the Zernike polynomial beyond
    /// its measured disc, where the aberrations are unknown).
    #[arg(long)]
    allow_extrapolation: bool,
    /// Print one JSON object.
    #[arg(long)]
    json: bool,
}

/// Adds zero so that a "-0" prints as "0".
fn clean(v: f64) -> f64 {
    v + 0.0
}

/// Runs `vsi eye refract`.
pub fn run(a: RefractArgs) -> Result<()> {
    let (lo, hi) = WAVELENGTH_RANGE_NM;
    if !(a.wavelength_nm.is_finite() && (lo..=hi).contains(&a.wavelength_nm)) {
        bail!(
            "--wavelength-nm: must be {lo} to {hi} nm, got {}",
            a.wavelength_nm
        );
    }
    let eye = super::eye::at_pupil(a.eye.resolve()?, a.pupil_mm, a.allow_extrapolation)?;
    let w = &eye.wavefront;
    let results = ObjectiveMethod::ALL
        .into_iter()
        .map(|m| {
            objective_refraction(w, a.wavelength_nm, m).map_err(|e| match e {
                // A wavefront too steep to sample is this program's limit, not bad input.
                ObjectiveError::Visual(v) => anyhow!(Failure(format!("{}: {v}", m.name()))),
                other => anyhow!("{}: {other}", m.name()),
            })
        })
        .collect::<Result<Vec<_>>>()?;
    if a.json {
        let methods: Vec<_> = results
            .iter()
            .map(|r| {
                let mut o = serde_json::json!({
                    "method": r.method.name(),
                    "sphere_D": clean(r.rx.sphere_d),
                    "cylinder_D": clean(r.rx.cylinder_d),
                    "axis_deg": clean(r.rx.axis_deg),
                    "M_D": clean(r.power.m_d),
                    "J0_D": clean(r.power.j0_d),
                    "J45_D": clean(r.power.j45_d),
                });
                if let Some(v) = r.metric {
                    o["metric"] = v.into();
                    o["evaluations"] = r.evaluations.into();
                }
                o
            })
            .collect();
        let v = serde_json::json!({
            "eye": eye.name,
            "pupil_mm": w.pupil_diameter_mm(),
            "wavelength_nm": a.wavelength_nm,
            "measured_wavelength_nm": w.wavelength_nm(),
            "methods": methods,
        });
        println!("{v}");
        return Ok(());
    }
    println!(
        "{}: pupil {} mm, refracted at {} nm (measured at {} nm)",
        eye.name,
        w.pupil_diameter_mm(),
        a.wavelength_nm,
        w.wavelength_nm()
    );
    println!(
        "{:<12} {:>8} {:>9} {:>6} {:>8}",
        "method", "sphere", "cylinder", "axis", "metric"
    );
    for r in &results {
        let metric = r.metric.map_or(String::from("-"), |v| format!("{v:.4}"));
        println!(
            "{:<12} {:>+8.2} {:>+9.2} {:>6.0} {:>8}",
            r.method.name(),
            clean((r.rx.sphere_d * 100.0).round() / 100.0),
            clean((r.rx.cylinder_d * 100.0).round() / 100.0),
            r.rx.axis_deg.round() % 180.0,
            metric
        );
    }
    Ok(())
}
