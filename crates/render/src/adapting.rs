//! The light a picture puts into the eye, and the pupil that light sets.
//!
//! A picture's linear values are relative: `white_cd_m2` says what 1.0 is (the display white,
//! about 100 cd/m^2, for an sRGB photo; 1 for an EXR already in cd/m^2). Its adapting
//! luminance is the mean of its Rec. 709 luminance `Y = 0.2126 R + 0.7152 G + 0.0722 B`
//! times that scale, its field the picture's angular area; with the observer's age and eyes
//! these give the light-adapted pupil of Watson & Yellott ([`optics::pupil_light`]). The
//! formula is only used up to the pupil over which the eye was measured: the wavefront
//! outside it is unknown.

use optics::pupil_light::{light_adapted_pupil, Eyes, LightPupil};
use optics::Eye;

use crate::LinearImage;

/// Rec. 709 (sRGB) luminance weights of linear R, G, B.
pub const LUMINANCE_WEIGHTS: [f64; 3] = [0.2126, 0.7152, 0.0722];
/// Brightest white accepted (cd/m^2): the sun's disc is about 1.6e9.
pub const MAX_WHITE_CD_M2: f64 = 1e10;

/// A picture's adapting light.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Adapting {
    /// Mean luminance (cd/m^2).
    pub luminance_cd_m2: f64,
    /// Angular area (square degrees).
    pub field_deg2: f64,
}

impl Adapting {
    /// The adapting light of `image`, whose 1.0 is `white_cd_m2`.
    pub fn of(image: &LinearImage, white_cd_m2: f64) -> Adapting {
        let n = (image.width() * image.height()).max(1) as f64;
        let mean: f64 = (0..3)
            .map(|c| {
                let sum: f64 = image.channel(c).iter().map(|&v| v.max(0.0) as f64).sum();
                LUMINANCE_WEIGHTS[c] * sum / n
            })
            .sum();
        let deg_per_px = image.arcmin_per_px() / 60.0;
        Adapting {
            luminance_cd_m2: mean * white_cd_m2,
            field_deg2: image.width() as f64 * image.height() as f64 * deg_per_px * deg_per_px,
        }
    }
}

/// The pupil a picture's light sets for an eye.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AdaptedPupil {
    /// The light it came from.
    pub adapting: Adapting,
    /// Watson & Yellott's pupil for that light.
    pub formula: LightPupil,
    /// The pupil used (mm): the formula's, or the measured one where the formula's is larger.
    pub pupil_mm: f64,
    /// Whether the measured pupil limited it.
    pub limited_by_measurement: bool,
}

/// The pupil `adapting` light sets for `eye` at `age_years`, seen with `eyes`.
pub fn adapted_pupil(eye: &Eye, adapting: Adapting, age_years: f64, eyes: Eyes) -> AdaptedPupil {
    let formula = light_adapted_pupil(
        adapting.luminance_cd_m2,
        adapting.field_deg2,
        age_years,
        eyes,
    );
    let measured = eye.wavefront.pupil_diameter_mm();
    let limited = formula.diameter_mm > measured;
    AdaptedPupil {
        adapting,
        formula,
        pupil_mm: if limited {
            measured
        } else {
            formula.diameter_mm
        },
        limited_by_measurement: limited,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_grey_picture_at_display_white_adapts_to_its_luminance() {
        // 600 x 300 px at 6 arcmin: 60 x 30 degrees.
        let image = LinearImage::uniform(600, 300, 6.0, [0.18, 0.18, 0.18]).unwrap();
        let a = Adapting::of(&image, 100.0);
        assert!((a.luminance_cd_m2 - 18.0).abs() < 1e-4, "{a:?}");
        assert!((a.field_deg2 - 1800.0).abs() < 1e-9);
    }

    #[test]
    fn a_dark_scene_opens_the_pupil_only_to_the_measured_one() {
        let eye = optics::presets::preset("cataract").unwrap().eye(); // measured at 4 mm
        let dark = Adapting {
            luminance_cd_m2: 0.01,
            field_deg2: 1800.0,
        };
        let p = adapted_pupil(&eye, dark, 28.58, Eyes::Two);
        assert!(p.formula.diameter_mm > 6.0 && p.limited_by_measurement);
        assert_eq!(p.pupil_mm, 4.0);
        let bright = Adapting {
            luminance_cd_m2: 1000.0,
            ..dark
        };
        let p = adapted_pupil(&eye, bright, 28.58, Eyes::Two);
        assert!(!p.limited_by_measurement && p.pupil_mm < 4.0);
    }
}
