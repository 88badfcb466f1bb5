//! The light flags every rendering command shares: what a value of 1.0 means in cd/m^2, the
//! eye's straylight, starbursts, and the observer for `--pupil-mm auto`.

use anyhow::{anyhow, bail, Result};
use clap::Args;
use optics::pupil_light::{Eyes, REFERENCE_AGE_YEARS};
use optics::straylight::{Straylight, DEFAULT_PIGMENTATION};
use render::adapting::{AdaptedPupil, MAX_WHITE_CD_M2};
use render::StraylightChoice;

/// Luminance of a linear 1.0 when none is given (cd/m^2): a display's white.
pub const DEFAULT_LUMINANCE_CD_M2: f64 = scene::DEFAULT_WHITE_CD_M2;

/// Light: luminance scale, straylight, starbursts, the observer.
#[derive(Debug, Clone, Args)]
pub struct LightArgs {
    /// What a linear value of 1.0 in the picture means, in cd/m^2 (the display white for an
    /// sRGB photo; 1 for an EXR in cd/m^2). Sets the pupil of --pupil-mm auto; recorded in
    /// the sidecar.
    #[arg(
        long = "luminance",
        value_name = "CD_M2",
        default_value_t = DEFAULT_LUMINANCE_CD_M2,
        allow_negative_numbers = true
    )]
    pub luminance_cd_m2: f64,
    /// The eye's wide-angle scatter: none; cie (the CIE 146:2002 glare equation for --age
    /// and --pigmentation); or a measured straylight parameter log10(s), as a C-Quant meter
    /// reports it (about 0.9 young, 1.2-1.4 at 70, 1.5-2 with cataract) [default: the eye's
    /// own value (the cataract preset's), else none].
    #[arg(
        long,
        value_name = "none|cie|S",
        allow_hyphen_values = true,
        requires = "eye"
    )]
    pub straylight: Option<String>,
    /// Ocular pigmentation for --straylight cie: 0 dark brown, 0.5 brown, 1.0 blue-green,
    /// 1.2 very light blue [default: 0.5].
    #[arg(
        long,
        value_name = "P",
        allow_negative_numbers = true,
        requires = "eye"
    )]
    pub pigmentation: Option<f64>,
    /// Add starbursts: the radial streaks that the lens's suture and fibres and the pupil's
    /// irregular margin diffract around bright lights (docs/starburst.md has the model).
    #[arg(long, requires = "eye")]
    pub starburst: bool,
    /// Eyes open, for --pupil-mm auto: 1 or 2.
    #[arg(
        long,
        value_name = "1|2",
        default_value_t = 2,
        allow_negative_numbers = true
    )]
    pub eyes: i64,
}

impl LightArgs {
    /// `--luminance`, checked.
    pub fn luminance(&self) -> Result<f64> {
        let l = self.luminance_cd_m2;
        if !(l.is_finite() && l > 0.0 && l <= MAX_WHITE_CD_M2) {
            bail!("--luminance {l}: must be a luminance in cd/m^2 above 0 and at most {MAX_WHITE_CD_M2:e}");
        }
        Ok(l)
    }

    /// `--eyes`, checked.
    pub fn eyes(&self) -> Result<Eyes> {
        match self.eyes {
            1 => Ok(Eyes::One),
            2 => Ok(Eyes::Two),
            n => bail!("--eyes {n}: give 1 (one eye open) or 2"),
        }
    }

    /// The straylight of one eye whose age is `age_years` (`--age`, if given).
    pub fn straylight(&self, age_years: Option<f64>) -> Result<StraylightChoice> {
        let Some(text) = &self.straylight else {
            if self.pigmentation.is_some() {
                bail!("--pigmentation is for --straylight cie, and no --straylight is given");
            }
            return Ok(StraylightChoice::Eye);
        };
        let t = text.trim();
        let flag_error = |e: optics::straylight::StraylightError| match &e {
            optics::straylight::StraylightError::Setting { field, .. } => match *field {
                "age" => anyhow!("--age: {e}"),
                "pigmentation" => anyhow!("--pigmentation: {e}"),
                _ => anyhow!("--straylight {text:?}: {e}"),
            },
        };
        if self.pigmentation.is_some() && !t.eq_ignore_ascii_case("cie") {
            bail!("--pigmentation is for --straylight cie, not --straylight {text:?}");
        }
        if t.eq_ignore_ascii_case("none") {
            return Ok(StraylightChoice::Off);
        }
        if t.eq_ignore_ascii_case("cie") {
            let Some(age) = age_years else {
                bail!("--straylight cie needs --age (the CIE equation grows with age)");
            };
            let p = self.pigmentation.unwrap_or(DEFAULT_PIGMENTATION);
            return Straylight::cie(age, p)
                .map(StraylightChoice::Model)
                .map_err(flag_error);
        }
        let s: f64 = t.parse().map_err(|_| {
            anyhow!("--straylight {text:?}: give none, cie, or a straylight parameter log10(s) such as 1.2")
        })?;
        Straylight::log_s(s)
            .map(StraylightChoice::Model)
            .map_err(flag_error)
    }
}

/// The pupil the light of `picture` sets for `eye` (whose `--age` is `age_years`) by the
/// light flags, said on stderr unless `quiet`, with a warning where the eye's measured pupil
/// is smaller than the one that light would open.
pub fn pupil_from_light(
    eye: &optics::Eye,
    light: &LightArgs,
    age_years: Option<f64>,
    picture: &render::LinearImage,
    quiet: bool,
) -> Result<AdaptedPupil> {
    let adapting = render::adapting::Adapting::of(picture, light.luminance()?);
    let p = render::adapting::adapted_pupil(eye, adapting, pupil_age(age_years), light.eyes()?);
    if !quiet {
        eprintln!("vsi: eye {:?}: {}", eye.name, describe_pupil(&p));
        if p.limited_by_measurement {
            eprintln!(
                "vsi: warning: eye {:?}: the light ({:.3e} cd/m2 mean) would open the pupil to {:.2} mm, more than the {:.2} mm over which the eye was measured; using {:.2} mm",
                eye.name, adapting.luminance_cd_m2, p.formula.diameter_mm, p.pupil_mm, p.pupil_mm
            );
        }
    }
    Ok(p)
}

/// The age for `--pupil-mm auto`: `--age`, or Watson & Yellott's reference age.
pub fn pupil_age(age_years: Option<f64>) -> f64 {
    age_years.unwrap_or(REFERENCE_AGE_YEARS)
}

/// An adapted pupil in words, for the summary line and warnings.
pub fn describe_pupil(p: &AdaptedPupil) -> String {
    let mut text = format!(
        "pupil {:.2} mm from the light: mean {:.3e} cd/m2 over {:.0} deg2, age {} (Watson & Yellott 2012)",
        p.pupil_mm,
        p.adapting.luminance_cd_m2,
        p.adapting.field_deg2,
        p.formula.age_used_years
    );
    if p.formula.age_clamped {
        text.push_str(" [age outside the formula's 20-83 years: its nearer end used]");
    }
    text
}

/// The sidecar's record of an adapted pupil.
pub fn pupil_json(p: &AdaptedPupil) -> serde_json::Value {
    serde_json::json!({
        "adapting_luminance_cd_m2": p.adapting.luminance_cd_m2,
        "field_deg2": p.adapting.field_deg2,
        "age_years": p.formula.age_used_years,
        "formula_pupil_mm": p.formula.diameter_mm,
        "pupil_mm": p.pupil_mm,
        "limited_by_measured_pupil": p.limited_by_measurement,
        "formula": "Watson & Yellott 2012, J Vis 12(10):12",
    })
}
