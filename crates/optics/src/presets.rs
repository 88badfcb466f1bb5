//! Built-in eyes, each citing where its numbers come from.
//!
//! Coefficients are ANSI-indexed (`c[j]`, um) over the stated pupil; the published ones are
//! copied from `docs/optics.md` section 5 and keep their low orders (tilt, defocus,
//! astigmatism) as measured. The eyes defined by a refraction are built through
//! [`crate::refraction::wavefront_from_rx`].

use crate::eye::{Eye, Side};
use crate::refraction::{wavefront_from_rx, SpheroCylinder};
use crate::straylight::Straylight;
use crate::wavefront::Wavefront;

/// Wavelength (nm) for presets whose source gives none: the peak of photopic sensitivity.
pub const DEFAULT_WAVELENGTH_NM: f64 = 555.0;
/// Pupil (mm) of the presets defined by a refraction or a population mean.
const STANDARD_PUPIL_MM: f64 = 6.0;

/// How a preset's wavefront is given.
#[derive(Debug, Clone, Copy)]
enum Data {
    /// ANSI coefficients from `j = 0` (um).
    Coefficients(&'static [f64]),
    /// A prescription that the eye needs.
    Rx(SpheroCylinder),
}

/// One built-in eye.
#[derive(Debug, Clone, Copy)]
pub struct Preset {
    /// The name to ask for it by.
    pub name: &'static str,
    /// What it is, with its source, pupil and wavelength.
    pub description: &'static str,
    /// Short citation, stored in the eye's `source`.
    pub source: &'static str,
    /// Pupil diameter in mm over which the coefficients hold.
    pub pupil_diameter_mm: f64,
    /// Wavelength in nm.
    pub wavelength_nm: f64,
    side: Option<Side>,
    data: Data,
    /// Straylight parameter log10(s) from the literature, where the preset's condition
    /// scatters more than a normal eye.
    straylight_log_s: Option<f64>,
}

/// Straylight of eyes with cataract, log10(s) (C-Quant): the mean over 1443 eyes of the three
/// common morphologies, 1.22 nuclear (592 eyes), 1.26 cortical (776), 1.48 posterior
/// subcapsular (75), in Labuz, Reus & van den Berg's review (J Ophthalmol 2017, 5649532);
/// a healthy young eye measures about 0.9.
pub const CATARACT_STRAYLIGHT_LOG_S: f64 = 1.25;

/// Thibos, Hong, Bradley & Cheng 2002, mean of 200 normal eyes at 6 mm (j = 0..=14).
const NORMAL: [f64; 15] = [
    0.0, 0.0, 0.0, -0.019, 0.335, -0.170, -0.021, -0.032, 0.002, -0.003, -0.017, 0.009, 0.094,
    -0.010, -0.011,
];

const KERATOCONUS: [f64; 28] = [
    0.0, -1.932, 0.3986, -0.179, 2.809, -0.2337, 0.4966, -0.6013, 0.132, -0.3414, 0.1196, -0.0396,
    0.1141, -0.1321, 0.074, 0.0038, -0.0353, 0.0498, -0.0116, 0.0226, -0.0151, 0.0008, -0.0122,
    0.0081, -0.0244, 0.0215, -0.0066, 0.0002,
];

const POST_LASIK: [f64; 28] = [
    0.0, -0.453, -1.001, 0.133, 2.586, -0.375, -0.02, -0.191, -0.43, -0.036, 0.101, -0.035, 0.741,
    -0.083, 0.078, -0.128, -0.003, -0.01, -0.008, 0.028, -0.007, 0.026, -0.014, -0.017, 0.062,
    -0.018, 0.024, -0.01,
];

const PRESBYOPIC_LASIK: [f64; 28] = [
    0.0, -0.1552, 0.0414, 0.216, 0.659, -0.1926, 0.0269, -0.0445, 0.0223, 0.09, -0.005, -0.0056,
    -0.0801, 0.0126, -0.0096, 0.0007, -0.0012, 0.0014, 0.0009, -0.003, -0.0024, 0.0001, 0.0003,
    0.0001, 0.0023, -0.0005, 0.0004, -0.0002,
];

const CATARACT: [f64; 15] = [
    0.0, -1.15, 0.15, 0.2714, 0.4567, -1.4055, 0.025, -0.378, 0.062, -0.048, 0.036, 0.044, 0.372,
    0.043, 0.028,
];

const VISSIM: &str = "Csoba & Kunkli, VisSimFramework (BSD-2) published preset";

/// All built-in eyes, in the order `vsi eye list` shows them.
pub const PRESETS: &[Preset] = &[
    Preset {
        name: "ideal",
        description: "aberration-free eye (diffraction-limited reference); 6 mm pupil, 555 nm (photopic peak)",
        source: "no aberration by definition",
        pupil_diameter_mm: STANDARD_PUPIL_MM,
        wavelength_nm: DEFAULT_WAVELENGTH_NM,
        side: None,
        data: Data::Coefficients(&[]),
        straylight_log_s: None,
    },
    Preset {
        name: "normal",
        description: "mean of 200 normal eyes, j = 3..14 incl. the mean residual defocus c4 = +0.335 um \
                      (Thibos, Hong, Bradley & Cheng 2002, JOSA A 19:2329); 6 mm pupil; 555 nm chosen here",
        source: "Thibos et al. 2002, JOSA A 19:2329, population mean",
        pupil_diameter_mm: STANDARD_PUPIL_MM,
        wavelength_nm: DEFAULT_WAVELENGTH_NM,
        side: None,
        data: Data::Coefficients(&NORMAL),
        straylight_log_s: None,
    },
    Preset {
        name: "myopia",
        description: "simple myopia of -2.00 D, no astigmatism or higher orders (prescription \
                      converted by Thibos et al. 2004 power vectors); 6 mm pupil, 555 nm",
        source: "prescription S -2.00; power-vector conversion, Thibos et al. 2004",
        pupil_diameter_mm: STANDARD_PUPIL_MM,
        wavelength_nm: DEFAULT_WAVELENGTH_NM,
        side: None,
        data: Data::Rx(SpheroCylinder {
            sphere_d: -2.0,
            cylinder_d: 0.0,
            axis_deg: 0.0,
        }),
        straylight_log_s: None,
    },
    Preset {
        name: "astigmatism",
        description: "compound myopic astigmatism S -1.00 C -1.50 x 90, no higher orders (prescription \
                      converted by Thibos et al. 2004 power vectors); 6 mm pupil, 555 nm",
        source: "prescription S -1.00 C -1.50 x 90; power-vector conversion, Thibos et al. 2004",
        pupil_diameter_mm: STANDARD_PUPIL_MM,
        wavelength_nm: DEFAULT_WAVELENGTH_NM,
        side: None,
        data: Data::Rx(SpheroCylinder {
            sphere_d: -1.0,
            cylinder_d: -1.5,
            axis_deg: 90.0,
        }),
        straylight_log_s: None,
    },
    Preset {
        name: "keratoconus",
        description: "keratoconic eye, about -3.1 D with astigmatism, strong vertical coma, HO RMS 0.894 um \
                      (Csoba & Kunkli, VisSimFramework, BSD-2); 5 mm pupil, 470 nm",
        source: VISSIM,
        pupil_diameter_mm: 5.0,
        wavelength_nm: 470.0,
        side: None,
        data: Data::Coefficients(&KERATOCONUS),
        straylight_log_s: None,
    },
    Preset {
        name: "post-lasik",
        description: "eye after myopic LASIK, about -2.0 D residual, raised spherical aberration, HO RMS \
                      0.906 um (Csoba & Kunkli, VisSimFramework, BSD-2); 6 mm pupil, 460 nm",
        source: VISSIM,
        pupil_diameter_mm: 6.0,
        wavelength_nm: 460.0,
        side: None,
        data: Data::Coefficients(&POST_LASIK),
        straylight_log_s: None,
    },
    Preset {
        name: "presbyopic-lasik",
        description: "eye after presbyopic LASIK, HO RMS 0.134 um (Csoba & Kunkli, VisSimFramework, \
                      BSD-2); 3 mm pupil, 460 nm",
        source: VISSIM,
        pupil_diameter_mm: 3.0,
        wavelength_nm: 460.0,
        side: None,
        data: Data::Coefficients(&PRESBYOPIC_LASIK),
        straylight_log_s: None,
    },
    Preset {
        name: "cataract",
        description: "left eye with cataract before surgery, HO RMS 0.542 um (Csoba & Kunkli, \
                      VisSimFramework, BSD-2); 4 mm pupil, 600 nm",
        source: VISSIM,
        pupil_diameter_mm: 4.0,
        wavelength_nm: 600.0,
        side: Some(Side::OS),
        data: Data::Coefficients(&CATARACT),
        straylight_log_s: Some(CATARACT_STRAYLIGHT_LOG_S),
    },
];

impl Preset {
    /// The eye this preset describes.
    pub fn eye(&self) -> Eye {
        let wavefront = match self.data {
            Data::Coefficients(c) => {
                Wavefront::new(c.to_vec(), self.pupil_diameter_mm, self.wavelength_nm)
            }
            Data::Rx(rx) => wavefront_from_rx(rx, self.pupil_diameter_mm, self.wavelength_nm),
        }
        .expect("preset data are finite with a positive pupil and wavelength");
        Eye {
            name: self.name.to_string(),
            source: Some(self.source.to_string()),
            side: self.side,
            wavefront,
            straylight: self
                .straylight_log_s
                .map(|s| Straylight::log_s(s).expect("preset straylight is in range")),
        }
    }
}

/// The preset called `name` (exact match).
pub fn preset(name: &str) -> Option<&'static Preset> {
    PRESETS.iter().find(|p| p.name == name)
}

/// Names of all presets, in listing order.
pub fn preset_names() -> impl Iterator<Item = &'static str> {
    PRESETS.iter().map(|p| p.name)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::refraction::{PowerVector, RefractionMethod};

    fn refraction(name: &str) -> (PowerVector, SpheroCylinder) {
        let eye = preset(name).unwrap().eye();
        let pv = PowerVector::from_wavefront(&eye.wavefront, RefractionMethod::Zernike);
        (pv, pv.to_sphero_cylinder())
    }

    #[test]
    fn published_higher_order_rms_matches_the_transcription() {
        // A typo in the tables would move these published figures.
        for (name, ho) in [
            ("keratoconus", 0.894),
            ("post-lasik", 0.906),
            ("presbyopic-lasik", 0.134),
            ("cataract", 0.542),
        ] {
            let got = preset(name).unwrap().eye().wavefront.rms_higher_order_um();
            assert!((got - ho).abs() < 0.0015, "{name}: {got} vs {ho}");
        }
    }

    #[test]
    fn normal_eye_higher_order_rms_is_below_the_population_rms() {
        // The RMS of the mean (0.10 um) is below the mean of the per-eye RMS (0.279 um), as it
        // must be: the individual aberrations partly cancel in the mean.
        let w = preset("normal").unwrap().eye().wavefront;
        assert!(w.rms_higher_order_um() < 0.279);
        assert!((w.coefficient_um(12) - 0.094).abs() < 1e-15);
    }

    #[test]
    fn refraction_presets_give_their_prescriptions_back() {
        let (pv, _) = refraction("myopia");
        assert!((pv.m_d + 2.0).abs() < 1e-12);
        let (_, rx) = refraction("astigmatism");
        assert!((rx.sphere_d + 1.0).abs() < 1e-12);
        assert!((rx.cylinder_d + 1.5).abs() < 1e-12);
        assert!((rx.axis_deg - 90.0).abs() < 1e-9);
        assert!(preset("ideal").unwrap().eye().wavefront.rms_um() == 0.0);
    }

    #[test]
    fn keratoconus_and_post_lasik_refractions_are_as_published() {
        let (pv, rx) = refraction("keratoconus");
        assert!((pv.m_d + 3.11).abs() < 0.01, "{pv:?}");
        assert!(rx.cylinder_d < -0.2, "{rx:?}");
        let (pv, _) = refraction("post-lasik");
        assert!((pv.m_d + 2.0).abs() < 0.05, "{pv:?}");
    }

    #[test]
    fn names_are_unique_and_as_specified() {
        let names: Vec<_> = preset_names().collect();
        assert_eq!(
            names,
            [
                "ideal",
                "normal",
                "myopia",
                "astigmatism",
                "keratoconus",
                "post-lasik",
                "presbyopic-lasik",
                "cataract"
            ]
        );
        for p in PRESETS {
            p.eye();
            assert!(p.description.contains("mm"));
        }
    }
}
