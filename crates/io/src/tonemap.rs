//! Tone mapping: how linear light is shown on an 8- or 16-bit display, where 1.0 is the
//! display's white and nothing can be brighter.
//!
//! Renders are linear light. A night scene or an EXR input reaches 10^3 and beyond, a dark
//! night scene sits near 10^-4; an sRGB PNG, an H.264 MP4 or an APNG can only hold 0 to 1.
//! [`DisplayMap`] turns a linear value `v` into a linear display value `d` in [0, 1], which
//! the writers then sRGB-encode. EXR and NPY outputs are linear and never go through it.
//!
//! # Formulas
//! Every curve first scales by the exposure, `x = max(v, 0) * 2^EV` (`EV` =
//! [`DisplayMap::exposure_ev`], stops; `|EV| <=` [`MAX_EXPOSURE_EV`]). Then, by
//! [`Tonemap`]:
//! - **clip** (the default): `d = min(x, 1)`. At `EV = 0` this is what vsi always did, to the
//!   bit.
//! - **exposure**: `d = 1 - exp(-x)`, the photographic exposure curve (film's density grows
//!   with the log of exposure and saturates): slope 1 at black, so dark parts are as with clip,
//!   and white is approached but never reached. It darkens the mid tones (1.0 shows as 0.63).
//! - **filmic**: John Hable's "Uncharted 2" operator (Hable, "Filmic Tonemapping Operators",
//!   2010, <http://filmicworlds.com/blog/filmic-tonemapping-operators/>; GDC 2010, "Uncharted
//!   2: HDR Lighting"), normalised so that its linear white `W` maps to 1:
//!   ```text
//!   f(x) = (x (A x + C B) + D E) / (x (A x + B) + D F) - E / F
//!   d    = min(f(x) / f(W), 1)
//!   ```
//!   with A = 0.15 (shoulder strength), B = 0.50 (linear strength), C = 0.10 (linear angle),
//!   D = 0.20 (toe strength), E = 0.02 (toe numerator), F = 0.30 (toe denominator) and
//!   W = 11.2 (linear white point), Hable's published values. It is computed in the equal
//!   form `f(x) = x (A (F - E) x + B (C F - E)) / (F (x (A x + B) + D F))`, in which the
//!   constant terms `D E F` have cancelled: the published form subtracts two numbers near
//!   `E / F` and, for `x` below about 10^-5, gives rounding noise that is not even
//!   monotonic. `f(0) = 0`, and `f` rises for
//!   every `x >= 0`: the numerator of `f'` is `A B (1 - C) x^2 + 2 A D (F - E) x +
//!   B D (C F - E)`, all of whose coefficients are positive with these constants. So a value
//!   ten times the display's white still shows below it (code 252 of 255) and only `W` and
//!   above are white. Hable multiplies by an "exposure bias" of 2 before the curve; vsi leaves
//!   that to `--exposure`, so `--tonemap filmic --exposure 1` is his published look.
//!
//! Every result is in [0, 1]; NaN and negative values (neither a colour) show as black.
//!
//! # Per channel
//! The curve is applied to R, G and B separately, not to luminance with the hue kept. That is
//! how both published filmic curves (Hable's, and the ACES fits) are defined and used, and it
//! keeps every channel within [0, 1] by construction: scaling a colour by its luminance's
//! curve pushes a bright saturated colour (a red traffic light) beyond 1 in its own channel,
//! which would need a second clip that shifts the hue anyway. Per channel, very bright lights
//! go towards white, as they do on film and as a bright light looks to the eye. And clip per
//! channel is exactly the encoding vsi had before tone mapping.

use std::fmt;

/// Largest exposure magnitude accepted, stops. A dark night scene near 10^-4 needs about
/// +13 EV to reach white, an HDR highlight of 10^3 about -10 EV; 40 stops leaves room for
/// both, and keeps `2^EV` (about 10^12 at most) and every scaled value finite in `f32`.
pub const MAX_EXPOSURE_EV: f64 = 40.0;

/// Hable's shoulder strength.
const HABLE_A: f64 = 0.15;
/// Hable's linear strength.
const HABLE_B: f64 = 0.50;
/// Hable's linear angle.
const HABLE_C: f64 = 0.10;
/// Hable's toe strength.
const HABLE_D: f64 = 0.20;
/// Hable's toe numerator.
const HABLE_E: f64 = 0.02;
/// Hable's toe denominator.
const HABLE_F: f64 = 0.30;
/// Hable's linear white point: the scaled value that shows as the display's white.
pub const FILMIC_WHITE: f64 = 11.2;

/// The curve that brings linear light into the display's range (module docs for formulas).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Tonemap {
    /// `min(x, 1)`: everything above white is white.
    #[default]
    Clip,
    /// `1 - exp(-x)`: the photographic exposure curve.
    Exposure,
    /// Hable's "Uncharted 2" filmic curve, its white point at 1.
    Filmic,
}

impl Tonemap {
    /// The curve's name as the `--tonemap` flag and the sidecars spell it.
    pub fn name(self) -> &'static str {
        match self {
            Tonemap::Clip => "clip",
            Tonemap::Exposure => "exposure",
            Tonemap::Filmic => "filmic",
        }
    }
}

impl fmt::Display for Tonemap {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// An exposure that is not a finite number of stops within [`MAX_EXPOSURE_EV`].
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error(
    "exposure must be a number of stops from -{MAX_EXPOSURE_EV} to {MAX_EXPOSURE_EV}, got {value}"
)]
pub struct ExposureError {
    /// The exposure given, EV.
    pub value: f64,
}

/// How linear light is mapped to a display of white 1: an exposure, then a curve.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize)]
pub struct DisplayMap {
    /// The curve.
    pub tonemap: Tonemap,
    /// Exposure in stops: linear values are multiplied by `2^exposure_ev` first.
    pub exposure_ev: f64,
}

/// The PNG `tEXt` keyword under which a PNG records its [`Tonemap`] when it is not the
/// default clip at 0 EV (a PNG without it was clipped at 1).
pub const TONEMAP_KEY: &str = "vsi:tonemap";
/// The PNG `tEXt` keyword of the exposure, EV, beside [`TONEMAP_KEY`].
pub const EXPOSURE_KEY: &str = "vsi:exposure_ev";

impl DisplayMap {
    /// A display map, its exposure checked: finite and within [`MAX_EXPOSURE_EV`].
    pub fn new(tonemap: Tonemap, exposure_ev: f64) -> Result<DisplayMap, ExposureError> {
        if !(exposure_ev.is_finite() && exposure_ev.abs() <= MAX_EXPOSURE_EV) {
            return Err(ExposureError { value: exposure_ev });
        }
        Ok(DisplayMap {
            tonemap,
            exposure_ev,
        })
    }

    /// Whether this is clip at 0 EV, the encoding vsi had before tone mapping.
    pub fn is_default(&self) -> bool {
        *self == DisplayMap::default()
    }

    /// The curve ready to apply, its constants worked out once for a whole picture.
    pub fn curve(&self) -> Curve {
        // An exposure beyond the bound (the fields are public) is held to it, so that the
        // scale stays finite and above zero; NaN gives 0 EV.
        let ev = if self.exposure_ev.is_nan() {
            0.0
        } else {
            self.exposure_ev.clamp(-MAX_EXPOSURE_EV, MAX_EXPOSURE_EV)
        };
        Curve {
            tonemap: self.tonemap,
            scale: ev.exp2() as f32,
            filmic_white: hable(FILMIC_WHITE),
        }
    }

    /// The display value of linear `v`, in [0, 1]. For many values, take [`curve`](Self::curve)
    /// once.
    pub fn map(&self, v: f32) -> f32 {
        self.curve().map(v)
    }

    /// The PNG text chunks that record this map: none for the default (module docs).
    pub fn png_text(&self) -> Vec<(String, String)> {
        if self.is_default() {
            return Vec::new();
        }
        vec![
            (TONEMAP_KEY.to_string(), self.tonemap.name().to_string()),
            // `Display` for f64 is the shortest text that parses back to the same value.
            (EXPOSURE_KEY.to_string(), self.exposure_ev.to_string()),
        ]
    }
}

/// A [`DisplayMap`] prepared for one picture: the exposure as a factor and the filmic
/// curve's white.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Curve {
    tonemap: Tonemap,
    /// `2^EV`.
    scale: f32,
    /// `f(W)`, Hable's curve at its white point.
    filmic_white: f64,
}

/// Hable's curve `f(x)` (module docs), before normalisation, in the form without
/// cancellation.
fn hable(x: f64) -> f64 {
    let (a, b, c, d, e, f) = (HABLE_A, HABLE_B, HABLE_C, HABLE_D, HABLE_E, HABLE_F);
    x * (a * (f - e) * x + b * (c * f - e)) / (f * (x * (a * x + b) + d * f))
}

impl Curve {
    /// The display value of linear `v`, in [0, 1].
    pub fn map(&self, v: f32) -> f32 {
        // `max` gives 0 for NaN too: neither is a colour.
        let x = v.max(0.0) * self.scale;
        match self.tonemap {
            // In f32, so that at 0 EV (a scale of exactly 1) the value is today's to the bit.
            Tonemap::Clip => x.min(1.0),
            // `exp_m1` keeps the slope-1 start exact for the darkest values.
            Tonemap::Exposure => (-(-(x as f64)).exp_m1()) as f32,
            Tonemap::Filmic => {
                let x = x as f64;
                // At and beyond the white, white: also keeps an infinite x from giving inf/inf.
                if x >= FILMIC_WHITE {
                    1.0
                } else {
                    (hable(x) / self.filmic_white).clamp(0.0, 1.0) as f32
                }
            }
        }
    }

    /// The sRGB-encoded display value of linear `v`, in [0, 1]: what PNG and video samples
    /// are made from.
    pub fn srgb(&self, v: f32) -> f32 {
        raster::linear_to_srgb(self.map(v))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const ALL: [Tonemap; 3] = [Tonemap::Clip, Tonemap::Exposure, Tonemap::Filmic];

    fn map(t: Tonemap, ev: f64, v: f32) -> f32 {
        DisplayMap::new(t, ev).unwrap().map(v)
    }

    /// Linear values from 10^-6 to 10^6, and some special ones.
    fn samples() -> Vec<f32> {
        let mut v: Vec<f32> = (-600..=600).map(|k| 10f32.powf(k as f32 / 100.0)).collect();
        v.extend([0.0, 1.0, FILMIC_WHITE as f32, f32::MAX, f32::INFINITY]);
        v.sort_by(f32::total_cmp);
        v
    }

    #[test]
    fn clip_at_0_ev_is_the_identity_on_0_to_1_and_todays_encoding() {
        let c = DisplayMap::default().curve();
        for i in 0..=10_000 {
            let v = i as f32 / 10_000.0;
            assert_eq!(c.map(v).to_bits(), v.to_bits(), "{v}");
        }
        for v in samples().into_iter().chain([-1.0, f32::NAN, -0.0]) {
            assert_eq!(c.srgb(v), raster::linear_to_srgb(v), "{v}");
        }
    }

    #[test]
    fn every_curve_maps_0_to_0_rises_and_stays_within_1() {
        for t in ALL {
            for ev in [-MAX_EXPOSURE_EV, -3.5, 0.0, 1.0, 13.0, MAX_EXPOSURE_EV] {
                assert_eq!(map(t, ev, 0.0), 0.0, "{t} at {ev} EV");
                let mut last = 0.0f32;
                for v in samples() {
                    let d = map(t, ev, v);
                    assert!((0.0..=1.0).contains(&d), "{t} at {ev} EV: {v} -> {d}");
                    assert!(d >= last, "{t} at {ev} EV falls at {v}: {d} < {last}");
                    last = d;
                }
            }
            // Not colours: black, never NaN.
            for v in [f32::NAN, -1.0, f32::NEG_INFINITY] {
                assert_eq!(map(t, 0.0, v), 0.0, "{t}: {v}");
            }
        }
    }

    #[test]
    fn one_stop_doubles_before_the_curve() {
        for t in ALL {
            for v in samples() {
                let twice = v * 2.0;
                assert_eq!(map(t, 1.0, v), map(t, 0.0, twice), "{t}: {v}");
                assert_eq!(map(t, -1.0, twice), map(t, 0.0, v), "{t}: {v}");
            }
        }
        assert_eq!(map(Tonemap::Clip, 1.0, 0.3), 0.6);
        assert_eq!(map(Tonemap::Clip, 1.0, 0.6), 1.0);
    }

    #[test]
    fn the_curves_are_the_published_formulas() {
        let e = |x: f64| map(Tonemap::Exposure, 0.0, x as f32) as f64;
        for x in [1e-4, 0.1, 1.0, 3.0] {
            assert!((e(x) - (1.0 - (-x).exp())).abs() < 1e-6, "{x}");
        }
        // Slope 1 at black: dark parts are as with clip.
        assert!((e(1e-4) / 1e-4 - 1.0).abs() < 1e-3);
        // Hable's curve at its constants, worked by hand: f(W) = 0.72513, f(1) = 0.22066.
        assert!((hable(FILMIC_WHITE) - 0.725_129_4).abs() < 1e-6);
        assert!((hable(1.0) - 0.220_657_7).abs() < 1e-6);
        assert_eq!(hable(0.0), 0.0);
        // The same as the published form, where that is not rounding noise.
        let (a, b, c, d, e, f) = (HABLE_A, HABLE_B, HABLE_C, HABLE_D, HABLE_E, HABLE_F);
        let published = |x: f64| (x * (a * x + c * b) + d * e) / (x * (a * x + b) + d * f) - e / f;
        for x in [1e-3, 0.05, 0.5, 2.0, 10.0, FILMIC_WHITE, 1e3] {
            assert!((hable(x) - published(x)).abs() < 1e-12, "{x}");
        }
        // Slope at black: B (C F - E) / (D F^2) = 0.278, 0.38 of clip's once divided by f(W).
        let slope = hable(1e-9) / 1e-9;
        assert!(
            (slope - b * (c * f - e) / (d * f * f)).abs() < 1e-6,
            "{slope}"
        );
    }

    #[test]
    fn filmic_white_maps_to_1_and_ten_times_white_stays_below_it() {
        let f = DisplayMap::new(Tonemap::Filmic, 0.0).unwrap().curve();
        assert_eq!(f.map(FILMIC_WHITE as f32), 1.0);
        assert_eq!(f.map(1e9), 1.0);
        assert!((f.map(FILMIC_WHITE as f32 * 0.999_99) - 1.0).abs() < 1e-5);
        // Ten times the display's white, an overexposed area, shows below 8-bit white.
        let code = (f.srgb(10.0) * 255.0).round();
        assert!(code < 255.0, "{code}");
        assert_eq!(
            (DisplayMap::default().curve().srgb(10.0) * 255.0).round(),
            255.0
        );
    }

    #[test]
    fn exposures_beyond_the_bound_or_not_numbers_are_refused() {
        for bad in [f64::NAN, f64::INFINITY, 1e9, -40.5, 41.0] {
            let err = DisplayMap::new(Tonemap::Clip, bad).unwrap_err();
            assert!(err.to_string().contains(&bad.to_string()), "{err}");
        }
        assert!(DisplayMap::new(Tonemap::Clip, MAX_EXPOSURE_EV).is_ok());
        assert!(DisplayMap::new(Tonemap::Clip, -MAX_EXPOSURE_EV).is_ok());
        // Set past the check through the public fields: held to the bound, never inf or 0.
        let wild = DisplayMap {
            tonemap: Tonemap::Exposure,
            exposure_ev: 1e9,
        };
        assert_eq!(
            wild.map(1e-30),
            map(Tonemap::Exposure, MAX_EXPOSURE_EV, 1e-30)
        );
        let nan = DisplayMap {
            tonemap: Tonemap::Clip,
            exposure_ev: f64::NAN,
        };
        assert_eq!(nan.map(0.5), 0.5);
    }

    #[test]
    fn only_a_map_other_than_the_default_is_recorded_in_png_text() {
        assert!(DisplayMap::default().png_text().is_empty());
        let m = DisplayMap::new(Tonemap::Filmic, -2.5).unwrap();
        assert_eq!(
            m.png_text(),
            vec![
                (TONEMAP_KEY.to_string(), "filmic".to_string()),
                (EXPOSURE_KEY.to_string(), "-2.5".to_string()),
            ]
        );
        assert_eq!(
            serde_json::to_value(m).unwrap(),
            serde_json::json!({"tonemap": "filmic", "exposure_ev": -2.5})
        );
    }
}
