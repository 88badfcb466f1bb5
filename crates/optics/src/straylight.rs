//! Straylight: the eye's point spread at wide angles, from scatter in cornea, lens and fundus.
//!
//! Beyond a few tenths of a degree the eye's PSF is set by scatter, not by the wavefront. Two
//! models, both as a PSF `P(theta)` in sr^-1 (the veiling luminance in cd/m^2 per lux of glare
//! illuminance at the eye), `theta` in degrees from the source:
//!
//! - **CIE** General Disability Glare equation (CIE 146:2002; Vos, Clin Exp Optom 2003
//!   86:363), valid from 0.1 to 100 degrees, with age `A` (years) and ocular pigmentation `p`
//!   (0 dark brown, 0.5 brown, 1.0 blue-green, 1.2 very light blue):
//!   `P = 10 / theta^3 + (5 / theta^2 + 0.1 p / theta) (1 + (A / 62.5)^4) + 0.0025 p`.
//! - **Straylight parameter** `log10(s)`, as a C-Quant straylight meter reports it (van den
//!   Berg): `theta^2 P(theta) = s` over the meter's range, 1 to 30 degrees (`P = s / theta^2`,
//!   the age-adjusted Stiles-Holladay form with a measured `s`). About 0.9 for a healthy young
//!   eye, 1.2 to 1.4 at 70, 1.5 to 2.0 with cataract. Beyond 30 degrees the measurement says
//!   nothing; there the model falls as `theta^-4` from its value at 30 degrees
//!   ([`PARAMETER_RANGE_DEG`]), so that the scattered light stays finite, a modelling choice.
//!
//! The wide part is the formula from an inner angle out to [`OUTER_DEG`] (the CIE equation's
//! range), and constant at its inner value inside: the core is the wavefront PSF's, and a flat
//! cap keeps the wide part smooth enough to be convolved at a reduced resolution. The inner
//! angle is [`INNER_DEG`] for the CIE equation and 1 degree, where its range starts, for a
//! straylight parameter. The eye's whole PSF is `(1 - f) W + P`, `W` the wavefront PSF (unit
//! light), `f` = [`Straylight::scattered_fraction`] the light of `P` over the sphere, so the
//! eye's PSF holds unit light: the wavefront PSF's shape stays, and the light that scatter
//! takes comes out of it.

use std::f64::consts::PI;

/// Angle inside which the wide part is held at its value there (degrees).
pub const INNER_DEG: f64 = 0.5;
/// Angle beyond which the wide part is zero (degrees): the CIE equation's range.
pub const OUTER_DEG: f64 = 100.0;
/// Range over which a straylight parameter `s` holds as `theta^2 P = s` (degrees): the range
/// of the C-Quant measurement and of Stiles-Holladay's form.
pub const PARAMETER_RANGE_DEG: (f64, f64) = (1.0, 30.0);
/// Ocular pigmentation when none is given: brown eyes, the CIE's middle value.
pub const DEFAULT_PIGMENTATION: f64 = 0.5;
/// Pigmentations the CIE equation is given for (0 dark brown to 1.2 very light blue).
pub const PIGMENTATION_RANGE: (f64, f64) = (0.0, 1.2);
/// Ages accepted (years).
pub const AGE_RANGE_YEARS: (f64, f64) = (0.0, 120.0);
/// Most light the wide part may take from the core: an eye that scatters more sees no image
/// at all, and a straylight value that implies it is a typo.
pub const MAX_SCATTERED_FRACTION: f64 = 0.9;
/// Radial steps of the numerical integral over the sphere (per decade of angle, log-spaced).
const STEPS_PER_DECADE: usize = 2000;

/// A straylight model that cannot be used: the setting and its value.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StraylightError {
    /// A setting out of its range.
    #[error("{field} = {value} is out of range: {expected}")]
    Setting {
        /// `age`, `pigmentation` or `straylight` (the log straylight parameter).
        field: &'static str,
        /// Its value.
        value: f64,
        /// What it must be.
        expected: String,
    },
}

/// The eye's wide-angle scatter.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Straylight {
    /// The CIE General Disability Glare equation for an age and pigmentation.
    Cie {
        /// Age (years).
        age_years: f64,
        /// Ocular pigmentation (0 dark brown .. 1.2 very light blue).
        pigmentation: f64,
    },
    /// A measured straylight parameter `log10(s)`.
    LogS(f64),
}

fn setting(field: &'static str, value: f64, expected: String) -> StraylightError {
    StraylightError::Setting {
        field,
        value,
        expected,
    }
}

impl Straylight {
    /// The CIE model for `age_years` and `pigmentation`, checked.
    pub fn cie(age_years: f64, pigmentation: f64) -> Result<Straylight, StraylightError> {
        let (a0, a1) = AGE_RANGE_YEARS;
        if !(age_years.is_finite() && (a0..=a1).contains(&age_years)) {
            return Err(setting(
                "age",
                age_years,
                format!("must be between {a0} and {a1} years"),
            ));
        }
        let (p0, p1) = PIGMENTATION_RANGE;
        if !(pigmentation.is_finite() && (p0..=p1).contains(&pigmentation)) {
            return Err(setting(
                "pigmentation",
                pigmentation,
                format!("must be between {p0} (dark brown) and {p1} (very light blue)"),
            ));
        }
        Ok(Straylight::Cie {
            age_years,
            pigmentation,
        })
    }

    /// A measured straylight parameter `log10(s)`, checked: it must leave the core at least
    /// `1 - MAX_SCATTERED_FRACTION` of the light.
    pub fn log_s(log_s: f64) -> Result<Straylight, StraylightError> {
        let max = max_log_s();
        if !(log_s.is_finite() && log_s > 0.0 && log_s <= max) {
            return Err(setting(
                "straylight",
                log_s,
                format!(
                    "a straylight parameter log10(s) must be above 0 and at most {max:.2} (beyond, more than {:.0} % of the light would be scattered); healthy young eyes measure about 0.9, cataract 1.5 to 2",
                    100.0 * MAX_SCATTERED_FRACTION
                ),
            ));
        }
        Ok(Straylight::LogS(log_s))
    }

    /// The model's formula at `theta_deg` (sr^-1), over its whole range (no inner cap).
    pub fn formula_sr(&self, theta_deg: f64) -> f64 {
        let t = theta_deg;
        match *self {
            Straylight::Cie {
                age_years,
                pigmentation: p,
            } => {
                let age = 1.0 + (age_years / 62.5).powi(4);
                10.0 / t.powi(3) + (5.0 / (t * t) + 0.1 * p / t) * age + 0.0025 * p
            }
            Straylight::LogS(log_s) => {
                let s = 10f64.powf(log_s);
                let edge = PARAMETER_RANGE_DEG.1;
                if t <= edge {
                    s / (t * t)
                } else {
                    s * edge * edge / t.powi(4)
                }
            }
        }
    }

    /// The angle inside which the wide part is flat (degrees): [`INNER_DEG`] for the CIE
    /// equation; for a straylight parameter the start of its range, since the measurement
    /// says nothing inside.
    pub fn inner_deg(&self) -> f64 {
        match self {
            Straylight::Cie { .. } => INNER_DEG,
            Straylight::LogS(_) => PARAMETER_RANGE_DEG.0,
        }
    }

    /// The wide part at `theta_deg` (sr^-1): the formula from [`Straylight::inner_deg`] to
    /// [`OUTER_DEG`], its value at the inner angle inside, zero beyond.
    pub fn psf_sr(&self, theta_deg: f64) -> f64 {
        if theta_deg > OUTER_DEG {
            0.0
        } else {
            self.formula_sr(theta_deg.max(self.inner_deg()))
        }
    }

    /// The light of the wide part over the sphere: the integral of [`Straylight::psf_sr`]
    /// times `2 pi sin(theta)` over `theta`.
    pub fn scattered_fraction(&self) -> f64 {
        let inner_deg = self.inner_deg();
        let inner = inner_deg.to_radians();
        // Inside the cap the PSF is constant: its light is P (2 pi (1 - cos theta)).
        let cap = self.psf_sr(inner_deg) * 2.0 * PI * (1.0 - inner.cos());
        // Outside, integrate in ln(theta) (the terms are powers of theta), by the midpoint rule.
        let decades = (OUTER_DEG / inner_deg).log10();
        let n = (decades * STEPS_PER_DECADE as f64).ceil() as usize;
        let step = (OUTER_DEG / inner_deg).ln() / n as f64;
        let ring: f64 = (0..n)
            .map(|i| {
                let t_deg = inner_deg * ((i as f64 + 0.5) * step).exp();
                let t = t_deg.to_radians();
                // d theta = theta d(ln theta).
                self.formula_sr(t_deg) * 2.0 * PI * t.sin() * t * step
            })
            .sum();
        cap + ring
    }

    /// The model in words, for logs and sidecars.
    pub fn describe(&self) -> String {
        match *self {
            Straylight::Cie {
                age_years,
                pigmentation,
            } => {
                format!("CIE 146:2002 glare equation, age {age_years}, pigmentation {pigmentation}")
            }
            Straylight::LogS(log_s) => format!("straylight parameter log10(s) = {log_s}"),
        }
    }
}

/// The largest `log10(s)` whose wide part scatters at most [`MAX_SCATTERED_FRACTION`]: the
/// fraction is proportional to `s`, so one evaluation gives it.
pub fn max_log_s() -> f64 {
    let unit = Straylight::LogS(0.0).scattered_fraction();
    (MAX_SCATTERED_FRACTION / unit).log10()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cie_formula_at_one_degree_for_a_young_brown_eye() {
        // 10 + (5 + 0.05) (1 + (25/62.5)^4) + 0.00125 = 15.1818...
        let s = Straylight::cie(25.0, 0.5).unwrap();
        let want = 10.0 + 5.05 * (1.0 + 0.4f64.powi(4)) + 0.00125;
        assert!((s.formula_sr(1.0) - want).abs() < 1e-12);
    }

    #[test]
    fn the_parameter_holds_over_the_meters_range() {
        let s = Straylight::log_s(1.5).unwrap();
        for t in [1.0, 3.0, 10.0, 30.0] {
            assert!((t * t * s.psf_sr(t) - 10f64.powf(1.5)).abs() < 1e-9);
        }
        // Continuous at the edge of the range.
        let edge = PARAMETER_RANGE_DEG.1;
        assert!((s.formula_sr(edge) - s.formula_sr(edge * (1.0 + 1e-12))).abs() < 1e-9);
    }

    #[test]
    fn scattered_fraction_matches_the_closed_form_of_the_parameter_model() {
        // Small-angle closed form, corrected below by the exact sphere: for s / theta^2 the
        // planar integral from a to b is 2 pi s (pi/180)^2 ln(b/a); with sin(theta) for theta
        // the far part is a little less. Bound it between the two.
        let s = Straylight::log_s(1.0).unwrap();
        let k = 2.0 * PI * 10.0 * (PI / 180.0).powi(2);
        let (a, b) = PARAMETER_RANGE_DEG;
        let planar = k * (0.5 + (b / a).ln() + 0.5 * (1.0 - (b / OUTER_DEG).powi(2)));
        let got = s.scattered_fraction();
        assert!(got < planar && got > 0.93 * planar, "{got} vs {planar}");
        // A healthy young eye scatters about a tenth of its light.
        assert!((0.05..0.15).contains(&got), "{got}");
    }

    #[test]
    fn older_eyes_scatter_more_and_pigmentation_adds_far_light() {
        let young = Straylight::cie(25.0, 0.5).unwrap().scattered_fraction();
        let old = Straylight::cie(70.0, 0.5).unwrap().scattered_fraction();
        let blue = Straylight::cie(25.0, 1.2).unwrap().scattered_fraction();
        assert!(old > young * 1.3, "{old} vs {young}");
        assert!(blue > young);
        assert!(young > 0.05 && old < 0.5, "{young} {old}");
    }

    #[test]
    fn bad_settings_are_refused_with_their_value() {
        let e = Straylight::cie(f64::NAN, 0.5).unwrap_err();
        assert!(e.to_string().contains("age = NaN"), "{e}");
        let e = Straylight::cie(30.0, 3.0).unwrap_err();
        assert!(e.to_string().contains("pigmentation = 3"), "{e}");
        assert!(Straylight::log_s(0.0).is_err());
        assert!(Straylight::log_s(max_log_s() + 0.01).is_err());
        assert!(Straylight::log_s(2.0).is_ok());
        let e = Straylight::log_s(9.0).unwrap_err();
        assert!(e.to_string().contains("straylight = 9"), "{e}");
    }

    #[test]
    fn the_largest_parameter_scatters_the_largest_fraction() {
        let f = Straylight::LogS(max_log_s()).scattered_fraction();
        assert!((f - MAX_SCATTERED_FRACTION).abs() < 1e-9, "{f}");
    }
}
