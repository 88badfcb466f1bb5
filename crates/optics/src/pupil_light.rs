//! The pupil that the light sets: Watson & Yellott's unified formula (J Vis 2012 12(10):12).
//!
//! The light-adapted pupil diameter depends on the corneal flux density `F = L a M / 846`:
//! `L` the adapting (field) luminance in cd/m^2, `a` the field area in deg^2, `M` 1 for two
//! eyes and 0.1 for one. With `k = F^0.41` the Stanley & Davies diameter is
//! `D_SD = 7.75 - 5.75 k / (k + 2)` mm, and age `y` shifts it:
//! `D = D_SD + (y - 28.58) (0.02132 - 0.009562 D_SD)`. The age term was fitted to observers
//! from 20 to 83 years, so ages outside are taken at the nearer end of that range
//! ([`FITTED_AGE_YEARS`]) and [`LightPupil::age_clamped`] says so.

/// Age at which the age term vanishes (years): the mean age of the data Watson & Yellott fit.
pub const REFERENCE_AGE_YEARS: f64 = 28.58;
/// Ages the age term was fitted over (years).
pub const FITTED_AGE_YEARS: (f64, f64) = (20.0, 83.0);
/// Flux density that normalises `F` (cd/m^2 deg^2): Stanley & Davies's constant.
const FLUX_SCALE: f64 = 846.0;
/// Exponent of the flux density.
const FLUX_EXPONENT: f64 = 0.41;
/// Largest diameter of the Stanley & Davies curve, in the dark (mm).
const DARK_DIAMETER_MM: f64 = 7.75;
/// How far the Stanley & Davies curve falls from dark to bright (mm).
const DIAMETER_RANGE_MM: f64 = 5.75;
/// The half-saturation constant of `k`.
const HALF_SATURATION: f64 = 2.0;
/// The age term: diameter change per year, and its dependence on `D_SD` (per year).
const AGE_SLOPE_MM: f64 = 0.02132;
const AGE_SLOPE_PER_MM: f64 = 0.009562;
/// The weight of one eye's flux against two eyes' (the formula's `M`).
const ONE_EYE_WEIGHT: f64 = 0.1;

/// Which eyes see the light.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Eyes {
    /// One eye (the other covered).
    One,
    /// Both eyes.
    Two,
}

/// A light-adapted pupil and what it came from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LightPupil {
    /// The diameter the formula gives (mm).
    pub diameter_mm: f64,
    /// The corneal flux density `L a M` (cd/m^2 deg^2), before the 846 scale.
    pub flux_cd_m2_deg2: f64,
    /// The age the formula used (years): the age given, within [`FITTED_AGE_YEARS`].
    pub age_used_years: f64,
    /// Whether the age given was outside [`FITTED_AGE_YEARS`].
    pub age_clamped: bool,
}

/// The light-adapted pupil for adapting luminance `luminance_cd_m2` over a field of
/// `field_deg2` square degrees, at `age_years`, seen with `eyes`. Inputs must be finite and
/// not negative (zero luminance gives the dark pupil).
pub fn light_adapted_pupil(
    luminance_cd_m2: f64,
    field_deg2: f64,
    age_years: f64,
    eyes: Eyes,
) -> LightPupil {
    let m = match eyes {
        Eyes::One => ONE_EYE_WEIGHT,
        Eyes::Two => 1.0,
    };
    let flux = luminance_cd_m2.max(0.0) * field_deg2.max(0.0) * m;
    let k = (flux / FLUX_SCALE).powf(FLUX_EXPONENT);
    let d_sd = DARK_DIAMETER_MM - DIAMETER_RANGE_MM * k / (k + HALF_SATURATION);
    let (lo, hi) = FITTED_AGE_YEARS;
    let age = age_years.clamp(lo, hi);
    let diameter_mm = d_sd + (age - REFERENCE_AGE_YEARS) * (AGE_SLOPE_MM - AGE_SLOPE_PER_MM * d_sd);
    LightPupil {
        diameter_mm,
        flux_cd_m2_deg2: flux,
        age_used_years: age,
        age_clamped: age != age_years,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Watson & Yellott's own expansion of the unified formula for ages 20 to 83 (their
    /// appendix, equation 27), with `f = (L a M)^0.41` not divided by 846: an independent
    /// spelling of the same function, its constants rounded to six figures.
    fn appendix_form(l: f64, a: f64, y: f64, m: f64) -> f64 {
        let f = (l * a * m).powf(0.41);
        (18.5172 + 0.122165 * f - 0.105569 * y + 0.000138645 * f * y) / (2.0 + 0.0630635 * f)
    }

    #[test]
    fn matches_the_papers_expanded_form_from_starlight_to_daylight() {
        // Their figures run from 1e-4 to 1e4 cd/m^2; a 60 degree circular field (area
        // pi 30^2), ages 20 to 83, one and two eyes.
        let field = std::f64::consts::PI * 30.0 * 30.0;
        for e in -4..=4 {
            let l = 10f64.powi(e);
            for y in [20.0, 28.58, 45.0, 60.0, 83.0] {
                for (eyes, m) in [(Eyes::Two, 1.0), (Eyes::One, 0.1)] {
                    let got = light_adapted_pupil(l, field, y, eyes).diameter_mm;
                    let want = appendix_form(l, field, y, m);
                    assert!((got - want).abs() < 0.01, "L {l} age {y}: {got} vs {want}");
                }
            }
        }
    }

    #[test]
    fn the_reference_observer_in_the_dark_and_in_bright_light() {
        // In the dark the pupil is the curve's 7.75 mm at the reference age; it narrows with
        // light and with age.
        let dark = light_adapted_pupil(0.0, 100.0, REFERENCE_AGE_YEARS, Eyes::Two);
        assert!((dark.diameter_mm - 7.75).abs() < 1e-12);
        let bright = light_adapted_pupil(1e4, 3600.0, REFERENCE_AGE_YEARS, Eyes::Two);
        assert!(bright.diameter_mm < 3.0, "{}", bright.diameter_mm);
        let old = light_adapted_pupil(1.0, 3600.0, 70.0, Eyes::Two);
        let young = light_adapted_pupil(1.0, 3600.0, 25.0, Eyes::Two);
        assert!(old.diameter_mm < young.diameter_mm);
    }

    #[test]
    fn ages_outside_the_fitted_range_are_held_at_its_ends() {
        let child = light_adapted_pupil(1.0, 900.0, 8.0, Eyes::Two);
        assert!(child.age_clamped && child.age_used_years == 20.0);
        let at = light_adapted_pupil(1.0, 900.0, 20.0, Eyes::Two);
        assert_eq!(child.diameter_mm, at.diameter_mm);
        assert!(!at.age_clamped);
    }
}
