//! Absolute luminance (cd/m2) and the display white that turns it into linear values.
//!
//! A scene's linear values are relative to a white: linear 1.0 is a surface of
//! `white_cd_m2` (the display white by default, [`DEFAULT_WHITE_CD_M2`]). Objects whose
//! luminance is given in cd/m2 (street lamps, lit windows, the night sky) are resolved into
//! linear values by dividing by that white, so the same file gives the same light on the
//! retina whatever the white; objects given only as colours stay relative to the white, as a
//! photograph's pixels are.
//!
//! Luminance is the Rec.709 / sRGB primaries' `Y = 0.2126 R + 0.7152 G + 0.0722 B`
//! (ITU-R BT.709-6), the photopic luminance of linear RGB on those primaries.

use crate::texture::Rgb;

/// What linear 1.0 means when nothing else is said: a typical display white, 100 cd/m2
/// (the sRGB reference display, IEC 61966-2-1).
pub const DEFAULT_WHITE_CD_M2: f64 = 100.0;

/// Largest luminance a scene file may give, cd/m2. Nothing at night comes near it (a bare
/// high-pressure lamp arc is about 1e7 to 1e8; the sun's disc, 1.6e9, is just beyond): a
/// larger value is taken as a slip of the exponent rather than a scene.
pub const MAX_LUMINANCE_CD_M2: f64 = 1e9;

/// Rec.709 luminance weights of linear R, G and B (ITU-R BT.709-6, item 3.2).
pub const REC709_Y: [f64; 3] = [0.2126, 0.7152, 0.0722];

/// Rec.709 luminance `Y` of a linear RGB colour, relative to its white.
pub fn rec709_y(c: Rgb) -> f64 {
    REC709_Y[0] * c[0] as f64 + REC709_Y[1] * c[1] as f64 + REC709_Y[2] * c[2] as f64
}

/// Checks a luminance from a file: a finite number from 0 to [`MAX_LUMINANCE_CD_M2`]. Zero is
/// allowed (a lamp that is off is black); the message says what was given.
pub fn check_cd_m2(v: f64) -> Result<f64, String> {
    if v.is_finite() && (0.0..=MAX_LUMINANCE_CD_M2).contains(&v) {
        Ok(v)
    } else {
        Err(format!(
            "must be a luminance from 0 to {MAX_LUMINANCE_CD_M2:e} cd/m2, got {v}"
        ))
    }
}

/// Checks the white: a positive luminance, at most [`MAX_LUMINANCE_CD_M2`].
pub fn check_white(white_cd_m2: f64) -> Result<f64, String> {
    if white_cd_m2.is_finite() && white_cd_m2 > 0.0 && white_cd_m2 <= MAX_LUMINANCE_CD_M2 {
        Ok(white_cd_m2)
    } else {
        Err(format!(
            "the white (what linear 1.0 means) must be a positive luminance up to \
             {MAX_LUMINANCE_CD_M2:e} cd/m2, got {white_cd_m2}"
        ))
    }
}

/// The factor that turns colours whose brightest has luminance `peak_y` into linear values of
/// a surface whose brightest luminance is `cd_m2`, with linear 1.0 at `white_cd_m2`; `max_c`
/// is the largest colour component, so that the result is known to stay a finite `f32`.
///
/// The colour then gives only the chromaticity and the pattern: its scale is replaced.
pub fn scale_to(cd_m2: f64, white_cd_m2: f64, peak_y: f64, max_c: f64) -> Result<f32, String> {
    if !(peak_y > 0.0 && peak_y.is_finite()) {
        return Err(format!(
            "{cd_m2} cd/m2 needs a colour that is not black: the colour gives only the \
             chromaticity, scaled so that its luminance is {cd_m2} cd/m2"
        ));
    }
    let k = cd_m2 / white_cd_m2 / peak_y;
    let top = k * max_c;
    if !top.is_finite() || top > f32::MAX as f64 {
        return Err(format!(
            "{cd_m2} cd/m2 at a white of {white_cd_m2} cd/m2 is beyond what a linear value can \
             hold"
        ));
    }
    Ok(k as f32)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rec709_white_has_unit_luminance() {
        assert!((rec709_y([1.0; 3]) - 1.0).abs() < 1e-12);
        assert!((rec709_y([0.0, 1.0, 0.0]) - 0.7152).abs() < 1e-7);
    }

    #[test]
    fn a_luminance_becomes_linear_values_relative_to_the_white() {
        // A white 20000 cd/m2 lamp at the 100 cd/m2 display white is linear 200.
        assert_eq!(scale_to(20000.0, 100.0, 1.0, 1.0).unwrap(), 200.0);
        // A red lamp keeps its chromaticity and gets the luminance asked for.
        let red: Rgb = [1.0, 0.1, 0.1];
        let k = scale_to(50.0, 100.0, rec709_y(red), 1.0).unwrap();
        let lit = red.map(|c| c * k);
        assert!((rec709_y(lit) - 0.5).abs() < 1e-6);
    }

    #[test]
    fn bad_luminances_are_refused_with_their_value() {
        for v in [-1.0, f64::NAN, f64::INFINITY, 2e9] {
            let e = check_cd_m2(v).unwrap_err();
            assert!(e.contains(&v.to_string()), "{e}");
        }
        assert_eq!(check_cd_m2(0.0), Ok(0.0));
        assert!(check_white(0.0).is_err() && check_white(f64::NAN).is_err());
        assert!(scale_to(1.0, 100.0, 0.0, 0.0)
            .unwrap_err()
            .contains("black"));
        assert!(scale_to(1e9, 1e-40, 1.0, 1.0).is_err());
    }
}
