//! `vsi acuity`: an eye's predicted letter acuity (logMAR), optionally through focus with a
//! plot. The model is the `vsi-acuity` crate's (docs/acuity.md).

use std::path::PathBuf;

use acuity::{predict, Acuity, AcuityError, AcuityOptions, RangeLimit};
use anyhow::{bail, Context, Result};
use clap::Args;
use optics::correction::Correction;
use optics::psf::ComputeError;
use optics::Eye;
use rayon::prelude::*;

use crate::exit::Failure;

/// Most points a through-focus curve may have.
pub const MAX_FOCUS_STEPS: usize = 81;

/// Arguments of `vsi acuity`.
#[derive(Debug, Args)]
#[command(allow_negative_numbers = true)]
pub struct AcuityArgs {
    #[command(flatten)]
    pub eye: super::eye::EyeArg,
    #[command(flatten)]
    pub correct: super::correct_args::CorrectArgs,
    /// Viewing distance (m; `inf` for infinity): the eye accommodates for it by the
    /// fixation rule, A = clamp(1/d + M, 0, amplitude(age)).
    #[arg(long = "distance-m", value_name = "M", default_value_t = acuity::DEFAULT_DISTANCE_M)]
    pub distance_m: f64,
    /// Pupil diameter (mm; default: the measured pupil; smaller pupils are rescaled exactly).
    #[arg(long = "pupil-mm", value_name = "P")]
    pub pupil_mm: Option<f64>,
    /// Wavelength of the (monochromatic) light (nm).
    #[arg(long = "wavelength-nm", value_name = "L", default_value_t = acuity::DEFAULT_WAVELENGTH_NM)]
    pub wavelength_nm: f64,
    /// Age (years), for the amplitude of accommodation (Hofstetter: 18.5 - 0.3 x age D).
    #[arg(long, value_name = "YEARS", default_value_t = acuity::DEFAULT_AGE_YEARS)]
    pub age: f64,
    /// Weber contrast of the letters, in (0, 1]; 1 = black on white.
    #[arg(long, value_name = "C", default_value_t = 1.0)]
    pub contrast: f64,
    /// Proportion correct at threshold, between chance (0.1) and 1.
    #[arg(long, value_name = "P", default_value_t = acuity::DEFAULT_CRITERION)]
    pub criterion: f64,
    /// Seed of the observer's noise (one seed, one answer).
    #[arg(long, value_name = "N", default_value_t = 1)]
    pub seed: u64,
    /// Monte Carlo trials per letter size.
    #[arg(long, value_name = "N", default_value_t = acuity::DEFAULT_TRIALS as i64)]
    pub trials: i64,
    /// Defocus added after accommodation (D; negative = myopic blur, as a more myopic eye).
    #[arg(
        long = "defocus-D",
        alias = "defocus-d",
        value_name = "D",
        default_value_t = 0.0
    )]
    pub defocus_d: f64,
    /// Acuity through added defocus from A to B diopters in steps of STEP (on top of
    /// --defocus-D; at most 81 points).
    #[arg(
        long = "through-focus",
        value_name = "A:B:STEP",
        allow_hyphen_values = true
    )]
    pub through_focus: Option<String>,
    /// Draw the through-focus curve into this PNG (needs --through-focus).
    #[arg(long, value_name = "OUT.png")]
    pub plot: Option<PathBuf>,
    /// Print the prediction as one JSON object.
    #[arg(long)]
    pub json: bool,
}

/// The defocus values of `A:B:STEP`.
fn focus_steps(spec: &str) -> Result<Vec<f64>> {
    let bad = |why: &str| anyhow::anyhow!("--through-focus {spec}: {why}");
    let parts: Vec<&str> = spec.split(':').collect();
    let [a, b, step] = parts[..] else {
        return Err(bad("expected A:B:STEP, e.g. -3:1:0.25"));
    };
    let num = |s: &str| {
        s.trim()
            .parse::<f64>()
            .ok()
            .filter(|v| v.is_finite())
            .ok_or_else(|| bad(&format!("`{s}` is not a finite number")))
    };
    let (a, b, step) = (num(a)?, num(b)?, num(step)?);
    if b < a {
        return Err(bad("B must not be below A"));
    }
    if step <= 0.0 {
        return Err(bad("STEP must be positive"));
    }
    // A span that is a whole number of steps up to rounding gets exactly that many.
    let n = ((b - a) / step + 1e-9).floor() as usize + 1;
    if n > MAX_FOCUS_STEPS {
        return Err(bad(&format!(
            "{n} points; at most {MAX_FOCUS_STEPS} (use a larger STEP)"
        )));
    }
    Ok((0..n).map(|i| a + i as f64 * step).collect())
}

/// The flag that sets the library option `name`.
fn flag(name: &str) -> &str {
    match name {
        "distance_m" => "--distance-m",
        "age_years" => "--age",
        "defocus_d" => "--defocus-D",
        "contrast" => "--contrast",
        "criterion" => "--criterion",
        "trials" => "--trials",
        "pupil_mm" => "--pupil-mm",
        "wavelength_nm" => "--wavelength-nm",
        other => other,
    }
}

/// A library error in the command line's words.
fn explain(e: AcuityError) -> anyhow::Error {
    match e {
        AcuityError::Option {
            name,
            value,
            expected,
        } => anyhow::anyhow!("{} {value}: must be {expected}", flag(name)),
        AcuityError::Psf(ComputeError::OutOfRange {
            field,
            value,
            range,
        }) => {
            anyhow::anyhow!("{} {value}: must be in {range}", flag(field))
        }
        AcuityError::Psf(e @ ComputeError::PupilTooLarge { .. }) => {
            anyhow::Error::new(e).context("--pupil-mm")
        }
        other => anyhow::Error::new(other),
    }
}

/// The eye as corrected by `correction` over the pupil used (`pupil_mm`, or the measured
/// one), refracted at 555 nm as the renders are; its wavefront is then already at that pupil.
pub fn corrected_eye(eye: Eye, correction: &Correction, pupil_mm: Option<f64>) -> Result<Eye> {
    if matches!(correction, Correction::None) {
        return Ok(eye);
    }
    let at_pupil = optics::psf::PsfOptions {
        pupil_mm,
        keep_tilt: true,
        ..optics::psf::PsfOptions::default()
    }
    .resolve(&eye)
    .map_err(|e| anyhow::anyhow!("--pupil-mm: {e}"))?
    .wavefront;
    let corrected = correction
        .apply(&at_pupil, render::simulator::options::FOCUS_WAVELENGTH_NM)
        .map_err(|e| anyhow::anyhow!("--correct {}: {e}", correction.name()))?;
    Ok(Eye {
        wavefront: corrected.wavefront,
        ..eye
    })
}

fn limit_text(l: Option<RangeLimit>) -> Option<&'static str> {
    l.map(|l| match l {
        RangeLimit::BetterThanMin => "better_than_min",
        RangeLimit::WorseThanMax => "worse_than_max",
    })
}

pub fn logmar_json(a: &Acuity) -> serde_json::Value {
    serde_json::json!({
        "logMAR": a.logmar,
        "snellen": chart::layout::snellen_fraction(a.logmar),
        "mar_arcmin": a.mar_arcmin,
        "limit": limit_text(a.limit),
    })
}

/// One prediction of `vsi acuity` and what it was made of.
pub struct Predicted {
    /// The eye as corrected.
    pub eye: Eye,
    /// Its correction.
    pub correction: Correction,
    /// The prediction's options.
    pub options: AcuityOptions,
    /// The predicted acuity at `--defocus-D`.
    pub acuity: Acuity,
}

/// The acuity `a` asks for (without its through-focus curve).
pub fn predict_args(a: &AcuityArgs) -> Result<Predicted> {
    let trials = super::count("--trials", a.trials, acuity::MAX_TRIALS)?;
    let correction = a.correct.corrections(1)?.remove(0);
    let eye = corrected_eye(a.eye.resolve()?, &correction, a.pupil_mm)?;
    let options = AcuityOptions {
        pupil_mm: a.pupil_mm,
        wavelength_nm: a.wavelength_nm,
        distance_m: a.distance_m,
        age_years: a.age,
        defocus_d: a.defocus_d,
        contrast: a.contrast,
        criterion: a.criterion,
        seed: a.seed,
        trials,
        ..AcuityOptions::default()
    };
    let acuity = predict(&eye, &options).map_err(explain)?;
    Ok(Predicted {
        eye,
        correction,
        options,
        acuity,
    })
}

/// Runs `vsi acuity`.
pub fn run(a: &AcuityArgs) -> Result<()> {
    let trials = super::count("--trials", a.trials, acuity::MAX_TRIALS)?;
    let steps = a.through_focus.as_deref().map(focus_steps).transpose()?;
    if let Some(p) = &a.plot {
        if steps.is_none() {
            bail!(
                "--plot {}: draws the through-focus curve; add --through-focus A:B:STEP",
                p.display()
            );
        }
        if p.extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase)
            .as_deref()
            != Some("png")
        {
            bail!("--plot {}: the plot is written as .png", p.display());
        }
        super::outputs::Files::new().output("--plot", p)?;
    }
    let Predicted {
        eye,
        correction,
        options: opts,
        acuity: main,
    } = predict_args(a)?;
    let curve: Option<Vec<(f64, Acuity)>> = match &steps {
        Some(steps) => Some(
            steps
                .par_iter()
                .map(|&d| {
                    let o = AcuityOptions {
                        defocus_d: a.defocus_d + d,
                        ..opts.clone()
                    };
                    predict(&eye, &o).map(|r| (d, r)).map_err(explain)
                })
                .collect::<Result<_>>()
                .context("--through-focus")?,
        ),
        None => None,
    };
    if let (Some(p), Some(c)) = (&a.plot, &curve) {
        let points: Vec<report::FocusPoint> = c
            .iter()
            .map(|(d, r)| report::FocusPoint {
                defocus_d: *d,
                logmar: r.logmar,
            })
            .collect();
        let title = format!(
            "{}: predicted acuity through focus, pupil {} mm, {} nm, at {}",
            eye.name,
            main.psf.pupil_mm,
            main.psf.wavelength_nm,
            distance_text(a.distance_m)
        );
        report::plot_acuity_through_focus(p, &title, &points)
            .map_err(|e| Failure(e.to_string()))?;
    }
    if a.json {
        let mut v = logmar_json(&main);
        let distance = if a.distance_m.is_finite() {
            serde_json::json!(a.distance_m)
        } else {
            serde_json::json!("inf")
        };
        let extra = serde_json::json!({
            "eye": eye.name,
            "correction": correction.name(),
            "pupil_mm": main.psf.pupil_mm,
            "distance_m": distance,
            "wavelength_nm": main.psf.wavelength_nm,
            "age_years": a.age,
            "defocus_D": a.defocus_d,
            "contrast": a.contrast,
            "criterion": main.criterion,
            "seed": a.seed,
            "trials": trials,
            "accommodation_D": main.psf.accommodation_d,
            "vergence_D": main.psf.vergence_d,
            "psf": {
                "method": main.psf.method.to_string(),
                "size": main.psf.size,
                "arcmin_per_px": main.psf.arcmin_per_px,
                "rms_um": main.psf.rms_um,
                "strehl_center": main.psf.strehl_center,
                "energy_outside_window": main.psf.energy_outside_window,
            },
            "psychometric": main.psychometric.iter().map(|s| serde_json::json!({
                "logMAR": s.logmar, "proportion_correct": s.proportion_correct
            })).collect::<Vec<_>>(),
        });
        if let (Some(obj), serde_json::Value::Object(more)) = (v.as_object_mut(), extra) {
            obj.extend(more);
        }
        if let Some(c) = &curve {
            v["through_focus"] = c
                .iter()
                .map(|(d, r)| {
                    let mut p = logmar_json(r);
                    p["defocus_D"] = (*d).into();
                    p
                })
                .collect::<Vec<_>>()
                .into();
        }
        println!("{v}");
    } else {
        println!("{}: {}", eye.name, describe(&main));
        println!(
            "  pupil {} mm, {} nm, distance {}, accommodation {:.2} D, residual defocus {:.2} D, \
             contrast {}, criterion {} correct of the 10 Sloan letters, seed {}",
            main.psf.pupil_mm,
            main.psf.wavelength_nm,
            distance_text(a.distance_m),
            main.psf.accommodation_d,
            main.psf.vergence_d,
            a.contrast,
            main.criterion,
            a.seed
        );
        if let Some(c) = &curve {
            println!("  added defocus (D)  logMAR  Snellen");
            for (d, r) in c {
                println!(
                    "  {d:>17.2}  {:>6.2}  {}",
                    r.logmar,
                    chart::layout::snellen_fraction(r.logmar)
                );
            }
        }
    }
    Ok(())
}

fn distance_text(distance_m: f64) -> String {
    if distance_m.is_finite() {
        format!("{distance_m} m")
    } else {
        "infinity".to_string()
    }
}

fn describe(a: &Acuity) -> String {
    let core = format!(
        "logMAR {:.2} ({}), MAR {:.2} arcmin",
        a.logmar,
        chart::layout::snellen_fraction(a.logmar),
        a.mar_arcmin
    );
    match a.limit {
        None => format!("predicted {core}"),
        Some(RangeLimit::BetterThanMin) => format!("predicted at least as good as {core}"),
        Some(RangeLimit::WorseThanMax) => format!("predicted worse than {core}"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn focus_steps_parse_and_bound() {
        assert_eq!(
            focus_steps("-1:1:0.5").unwrap(),
            vec![-1.0, -0.5, 0.0, 0.5, 1.0]
        );
        assert_eq!(focus_steps("0:0:1").unwrap(), vec![0.0]);
        assert_eq!(focus_steps("-4:4:0.1").unwrap().len(), 81);
        for bad in ["1:0:0.5", "0:1:0", "0:1", "a:1:0.5", "-4:4:0.05", "0:1:inf"] {
            assert!(focus_steps(bad).is_err(), "{bad}");
        }
    }
}
