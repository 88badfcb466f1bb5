use super::*;
use crate::psf::chromatic::refraction_shift_d;
use crate::refraction::{wavefront_from_rx, RefractionMethod};

/// The exact second-order refraction, for eyes without higher orders.
fn second_order(w: &Wavefront) -> PowerVector {
    PowerVector::from_wavefront(w, RefractionMethod::Zernike)
}

/// How far a searched refraction may land from the exact one (D): twice the search's stopping
/// tolerance.
const SEARCH_D: f64 = 2.0 * crate::objective::SEARCH_TOLERANCE_D;
/// Residual RMS that a refraction `SEARCH_D` off leaves over a 6 mm pupil (um): the defocus
/// coefficient `r^2 dM / (4 sqrt 3)` and as much again of astigmatism.
const SEARCH_RMS_UM: f64 = 2.0 * 9.0 * SEARCH_D / 6.93;
/// Leftover sphero-cylinder a second search may find in an eye already corrected (D): the
/// visual Strehl of keratoconus is flat near its peak.
const RESEARCH_D: f64 = 0.05;

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol
}

fn rx(sphere_d: f64, cylinder_d: f64, axis_deg: f64) -> SpheroCylinder {
    SpheroCylinder {
        sphere_d,
        cylinder_d,
        axis_deg,
    }
}

/// The wavefront as the eye has it at `wavelength_nm`: the chromatic shift added as defocus
/// (the PSF engines add it as the vergence `dRx`, `W - dRx r^2 / 2`).
fn at_wavelength(w: &Wavefront, wavelength_nm: f64) -> Wavefront {
    let shift = PowerVector {
        m_d: refraction_shift_d(wavelength_nm, w.wavelength_nm()),
        j0_d: 0.0,
        j45_d: 0.0,
    };
    let (_, c20, _) = shift.to_zernike_um(w.pupil_radius_mm());
    w.with_coefficient(DEFOCUS.ansi(), w.coefficient_of(DEFOCUS) + c20)
        .unwrap()
}

#[test]
fn sphcyl_leaves_a_pure_sphero_cylinder_emmetropic_at_the_refraction_wavelength() {
    for measured_nm in [555.0, 840.0, 460.0] {
        let w = wavefront_from_rx(rx(-3.0, -1.5, 12.0), 6.0, measured_nm).unwrap();
        let c = Correction::SphCyl.apply(&w, 555.0).unwrap();
        let seen = at_wavelength(&c.wavefront, 555.0);
        assert!(
            seen.rms_um() < SEARCH_RMS_UM,
            "{measured_nm} nm: {}",
            seen.rms_um()
        );
        // The correction is the eye's 555 nm refraction: more myopic than measured in the
        // infrared, less in the blue.
        let want = -3.0 - 0.75 + refraction_shift_d(555.0, measured_nm);
        assert!(close(c.at_cornea.m_d, want, SEARCH_D), "{:?}", c.at_cornea);
        let s = c.at_cornea.to_sphero_cylinder();
        assert!(close(s.cylinder_d, -1.5, 2.0 * SEARCH_D) && close(s.axis_deg, 12.0, 1.0));
    }
}

#[test]
fn sphcyl_keeps_the_higher_orders() {
    let eye = crate::presets::preset("keratoconus").unwrap().eye();
    let w = &eye.wavefront;
    let c = Correction::SphCyl.apply(w, 555.0).unwrap();
    for j in 6..w.coefficients_um().len() {
        assert_eq!(c.wavefront.coefficient_um(j), w.coefficient_um(j), "j={j}");
    }
    let left = objective_sphcyl(&c.wavefront, 555.0).unwrap();
    assert!(
        left.m_d.abs() < RESEARCH_D
            && left.j0_d.abs() < RESEARCH_D
            && left.j45_d.abs() < RESEARCH_D,
        "{left:?}"
    );
    assert!(close(
        c.wavefront.rms_higher_order_um(),
        w.rms_higher_order_um(),
        1e-15
    ));
}

#[test]
fn a_contact_lens_of_the_eyes_own_prescription_is_the_sphcyl_correction() {
    let own = rx(-2.0, -1.0, 30.0);
    let w = wavefront_from_rx(own, 5.0, 555.0).unwrap();
    let lens = Lens::new(own, 0.0, 0.0).unwrap();
    let by_lens = Correction::Lens(lens).apply(&w, 555.0).unwrap();
    let by_sphcyl = Correction::SphCyl.apply(&w, 555.0).unwrap();
    for j in 0..6 {
        assert!(close(
            by_lens.wavefront.coefficient_um(j),
            by_sphcyl.wavefront.coefficient_um(j),
            SEARCH_RMS_UM
        ));
    }
    assert!(by_lens.wavefront.rms_um() < 1e-12);
}

#[test]
fn a_minus_10_spectacle_at_12_mm_is_minus_8_93_at_the_cornea() {
    assert!(close(effective_power_d(-10.0, 12.0), -8.928_571, 1e-6));
    let lens = Lens::new(rx(-10.0, 0.0, 0.0), SPECTACLE_VERTEX_MM, 0.0).unwrap();
    let c = lens.at_cornea();
    assert!(close(c.sphere_d, -10.0 / 1.12, 1e-12) && c.cylinder_d == 0.0);
    // A plus lens gains power as it moves away from the eye.
    assert!(close(effective_power_d(10.0, 12.0), 10.0 / 0.88, 1e-12));
    assert_eq!(effective_power_d(-10.0, 0.0), -10.0);
}

#[test]
fn a_cylinder_at_vertex_converts_per_meridian() {
    // -2.00 -4.00 x 30: -2 D along 30 deg, -6 D along 120 deg.
    let c = Lens::new(rx(-2.0, -4.0, 30.0), 12.0, 0.0)
        .unwrap()
        .at_cornea();
    let along = -2.0 / (1.0 + 0.012 * 2.0);
    let across = -6.0 / (1.0 + 0.012 * 6.0);
    assert!(close(c.sphere_d, along, 1e-12), "{c:?}");
    assert!(close(c.cylinder_d, across - along, 1e-12), "{c:?}");
    assert!(close(c.axis_deg, 30.0, 1e-9), "{c:?}");
    // The same lens written in plus cylinder is the same lens.
    let plus = Lens::new(rx(-6.0, 4.0, 120.0), 12.0, 0.0)
        .unwrap()
        .at_cornea();
    assert!(close(plus.sphere_d, c.sphere_d, 1e-12) && close(plus.cylinder_d, c.cylinder_d, 1e-12));
    assert!(close(plus.axis_deg, 30.0, 1e-9));
}

#[test]
fn a_reading_addition_leaves_the_eye_focused_near() {
    let emmetrope = Wavefront::flat(4.0, 555.0).unwrap();
    let lens = Lens::new(rx(0.0, 0.0, 0.0), 0.0, 2.0).unwrap();
    let c = Correction::Lens(lens).apply(&emmetrope, 555.0).unwrap();
    assert!(close(c.at_cornea.m_d, 2.0, 1e-12));
    // The eye behind +2 D is a 2 D myope: in focus at 50 cm.
    assert!(close(second_order(&c.wavefront).m_d, -2.0, 1e-12));
    // A -2 D myope with its distance prescription and a 2.5 D addition is focused at 40 cm.
    let myope = wavefront_from_rx(rx(-2.0, 0.0, 0.0), 4.0, 555.0).unwrap();
    let lens = Lens::new(rx(-2.0, 0.0, 0.0), 0.0, 2.5).unwrap();
    let c = Correction::Lens(lens).apply(&myope, 555.0).unwrap();
    assert!(close(second_order(&c.wavefront).m_d, -2.5, 1e-12));
    // At the spectacle plane the addition is carried to the cornea with the sphere.
    let at_12 = Lens::new(rx(-2.0, 0.0, 0.0), 12.0, 2.5)
        .unwrap()
        .at_cornea();
    assert!(close(at_12.sphere_d, effective_power_d(0.5, 12.0), 1e-12));
}

#[test]
fn none_leaves_the_wavefront_alone() {
    let w = wavefront_from_rx(rx(-1.0, -0.5, 80.0), 6.0, 840.0).unwrap();
    let c = Correction::None.apply(&w, 555.0).unwrap();
    assert_eq!(c.wavefront, w);
    assert_eq!(c.at_cornea.m_d, 0.0);
    assert_eq!(Correction::None.name(), "none");
    assert_eq!(Correction::SphCyl.name(), "sphcyl");
}

#[test]
fn nonsense_lenses_are_refused_by_name() {
    let cases = [
        (rx(-31.0, 0.0, 0.0), 12.0, 0.0, "sphere_D"),
        (rx(0.0, 30.5, 0.0), 12.0, 0.0, "cylinder_D"),
        (rx(0.0, -1.0, 181.0), 12.0, 0.0, "axis_deg"),
        (rx(0.0, -1.0, -1.0), 12.0, 0.0, "axis_deg"),
        (rx(-2.0, 0.0, 0.0), 26.0, 0.0, "vertex_mm"),
        (rx(-2.0, 0.0, 0.0), -1.0, 0.0, "vertex_mm"),
        (rx(-2.0, 0.0, 0.0), 12.0, 4.5, "add_D"),
        (rx(-2.0, 0.0, 0.0), 12.0, -1.0, "add_D"),
        (rx(f64::NAN, 0.0, 0.0), 12.0, 0.0, "sphere_D"),
    ];
    for (r, v, a, field) in cases {
        match Lens::new(r, v, a) {
            Err(CorrectionError::OutOfRange { field: f, .. }) => assert_eq!(f, field),
            other => panic!("{field}: {other:?}"),
        }
    }
    assert!(Lens::new(rx(30.0, -30.0, 180.0), 25.0, 4.0).is_ok());
}
