//! Corrected eyes in the simulator: the correction applied over the pupil used, before the
//! accommodation rule, and recorded in the optics.

use optics::correction::{objective_sphcyl, Correction, Lens};
use optics::psf::Method;
use optics::refraction::SpheroCylinder;
use render::simulator::options::FOCUS_WAVELENGTH_NM;
use render::simulator::Silent;
use render::{Accommodation, DepthMap, LinearImage, SimulateOptions, Simulator, Spectrum};

fn quick() -> SimulateOptions {
    SimulateOptions {
        method: Method::Geometric,
        rays: 1 << 14,
        ..SimulateOptions::default()
    }
}

fn eye(name: &str) -> optics::Eye {
    optics::presets::preset(name).unwrap().eye()
}

fn rx(sphere_d: f64) -> SpheroCylinder {
    SpheroCylinder {
        sphere_d,
        cylinder_d: 0.0,
        axis_deg: 0.0,
    }
}

fn fixating(distance_m: f64, age: f64, correction: Correction) -> SimulateOptions {
    SimulateOptions {
        accommodation: Accommodation::Fixate {
            distance_m,
            age_years: Some(age),
        },
        correction,
        ..quick()
    }
}

#[test]
fn a_corrected_myope_sees_what_the_ideal_eye_sees() {
    let (w, h) = (40, 30);
    let rgb: Vec<f32> = (0..w * h * 3)
        .map(|i| ((i * 7919) % 101) as f32 / 100.0)
        .collect();
    let image = LinearImage::from_interleaved(w, h, 1.0, &rgb).unwrap();
    let depth = DepthMap::from_diopters(w, h, vec![0.0; w * h]).unwrap();
    let opts = SimulateOptions {
        spectrum: Spectrum::Mono(FOCUS_WAVELENGTH_NM),
        pupil_mm: Some(4.0),
        method: Method::Wave,
        ..quick()
    };
    let see = |name: &str, correction| {
        let o = SimulateOptions {
            correction,
            ..opts.clone()
        };
        Simulator::new(&eye(name), &o)
            .unwrap()
            .render(&image, &depth, &Silent)
            .unwrap()
            .image
    };
    let ideal = see("ideal", Correction::None);
    let blurred = see("myopia", Correction::None);
    let corrected = see("myopia", Correction::SphCyl);
    let diff = |a: &LinearImage, b: &LinearImage| {
        a.channels()
            .iter()
            .flatten()
            .zip(b.channels().iter().flatten())
            .fold(0f32, |m, (x, y)| m.max((x - y).abs()))
    };
    assert!(
        diff(&corrected, &ideal) < 1e-4,
        "{}",
        diff(&corrected, &ideal)
    );
    assert!(diff(&blurred, &ideal) > 0.05, "{}", diff(&blurred, &ideal));
}

#[test]
fn a_corrected_myope_accommodates_like_an_emmetrope() {
    let myope = eye("myopia");
    let a = |o: &SimulateOptions| Simulator::new(&myope, o).unwrap().optics().accommodation_d;
    // Uncorrected the -2 D myope reads 40 cm with 0.5 D; corrected it needs the full 2.5 D.
    assert!((a(&fixating(0.4, 30.0, Correction::None)) - 0.5).abs() < 1e-9);
    assert!((a(&fixating(0.4, 30.0, Correction::SphCyl)) - 2.5).abs() < 1e-9);
    // A 60-year-old (amplitude 0.5 D) with distance contacts and a 2.5 D addition reads
    // 40 cm relaxed.
    let lens = Lens::new(rx(-2.0), 0.0, 2.5).unwrap();
    assert!(a(&fixating(0.4, 60.0, Correction::Lens(lens))).abs() < 1e-9);
}

#[test]
fn the_correction_is_found_over_the_pupil_used_and_recorded() {
    let kc = eye("keratoconus");
    let at = |p: f64| {
        let o = SimulateOptions {
            pupil_mm: Some(p),
            correction: Correction::SphCyl,
            ..quick()
        };
        Simulator::new(&kc, &o).unwrap().optics().correction.clone()
    };
    let (full, small) = (at(5.0), at(3.0));
    assert_eq!(full.correction, Correction::SphCyl);
    assert_eq!(full.refracted_at_nm, FOCUS_WAVELENGTH_NM);
    let rescaled =
        optics::pupil::rescale(&kc.wavefront, 3.0, optics::pupil::Extrapolation::Refuse).unwrap();
    // The VSOTF refraction at 555 nm, chromatic shift included.
    let want = objective_sphcyl(&rescaled, FOCUS_WAVELENGTH_NM).unwrap();
    let got = optics::refraction::PowerVector::from_sphero_cylinder(small.at_cornea);
    assert!((got.m_d - want.m_d).abs() < 1e-9, "{got:?} {want:?}");
    assert!((got.j0_d - want.j0_d).abs() < 1e-9);
    // Keratoconus's coma and spherical aberration change the best sphere with the pupil.
    assert!(
        (full.at_cornea.sphere_d - small.at_cornea.sphere_d).abs() > 0.05,
        "{full:?} {small:?}"
    );
    // Uncorrected records no power.
    let none = Simulator::new(&kc, &quick())
        .unwrap()
        .optics()
        .correction
        .clone();
    assert_eq!(none.correction, Correction::None);
    assert_eq!(none.at_cornea.sphere_d, 0.0);
}
