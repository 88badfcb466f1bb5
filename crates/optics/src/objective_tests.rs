use super::*;
use crate::psf::visual::visual_metrics;
use crate::refraction::wavefront_from_rx;

fn axis_diff(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(180.0);
    d.min(180.0 - d)
}

#[test]
fn names_round_trip() {
    for m in ObjectiveMethod::ALL {
        assert_eq!(ObjectiveMethod::from_name(m.name()), Some(m));
    }
    assert_eq!(ObjectiveMethod::from_name("strehl"), None);
}

#[test]
fn a_pure_sphero_cylinder_gets_its_prescription_back_by_every_method() {
    let rx = SpheroCylinder {
        sphere_d: -2.0,
        cylinder_d: -1.0,
        axis_deg: 30.0,
    };
    let w = wavefront_from_rx(rx, 6.0, 555.0).unwrap();
    for method in ObjectiveMethod::ALL {
        let r = objective_refraction(&w, 555.0, method).unwrap();
        let got = r.rx;
        assert!((got.sphere_d + 2.0).abs() < 0.01, "{method:?}: {r:?}");
        assert!((got.cylinder_d + 1.0).abs() < 0.01, "{method:?}: {r:?}");
        assert!(axis_diff(got.axis_deg, 30.0) < 1.0, "{method:?}: {r:?}");
        if let Some(v) = r.metric {
            // Corrected exactly, the eye is diffraction limited.
            assert!((v - 1.0).abs() < 1e-4, "{method:?}: {r:?}");
            assert!(r.evaluations <= MAX_EVALUATIONS);
        }
    }
}

#[test]
fn another_wavelength_adds_the_chromatic_shift_to_every_method() {
    let rx = SpheroCylinder {
        sphere_d: -1.0,
        cylinder_d: 0.0,
        axis_deg: 0.0,
    };
    let w = wavefront_from_rx(rx, 4.0, 555.0).unwrap();
    let shift = refraction_shift_d(470.0, 555.0);
    assert!(shift < -0.3);
    for method in [ObjectiveMethod::MinimumRms, ObjectiveMethod::Vsotf] {
        let r = objective_refraction(&w, 470.0, method).unwrap();
        assert!((r.rx.sphere_d - (-1.0 + shift)).abs() < 0.01, "{r:?}");
    }
}

#[test]
fn spherical_aberration_separates_paraxial_from_minimum_rms() {
    let (c20, c40) = (0.5, 0.15);
    let mut c = vec![0.0; 13];
    c[4] = c20;
    c[12] = c40;
    let w = Wavefront::new(c, 6.0, 555.0).unwrap();
    let r2 = 9.0;
    let rms = objective_refraction(&w, 555.0, ObjectiveMethod::MinimumRms).unwrap();
    let par = objective_refraction(&w, 555.0, ObjectiveMethod::Paraxial).unwrap();
    let want_rms = -4.0 * 3f64.sqrt() * c20 / r2;
    let want_par = (-4.0 * 3f64.sqrt() * c20 + 12.0 * 5f64.sqrt() * c40) / r2;
    assert!((rms.power.m_d - want_rms).abs() < 1e-12, "{rms:?}");
    assert!((par.power.m_d - want_par).abs() < 1e-12, "{par:?}");
    assert!((par.power.m_d - rms.power.m_d).abs() > 0.4);
    // The metric refractions lie between the two, and carry no cylinder.
    let vs = objective_refraction(&w, 555.0, ObjectiveMethod::Vsotf).unwrap();
    assert!(
        vs.power.m_d > want_rms - 0.1 && vs.power.m_d < want_par + 0.1,
        "{vs:?}"
    );
    assert!(vs.power.j0_d.hypot(vs.power.j45_d) < 0.02, "{vs:?}");
}

#[test]
fn keratoconus_gets_a_plausible_refraction_that_beats_its_start() {
    let w = crate::presets::preset("keratoconus")
        .unwrap()
        .eye()
        .wavefront;
    let rms = objective_refraction(&w, 555.0, ObjectiveMethod::MinimumRms).unwrap();
    let par = objective_refraction(&w, 555.0, ObjectiveMethod::Paraxial).unwrap();
    eprintln!("minimum_rms {:?}\nparaxial {:?}", rms.rx, par.rx);
    // The eye behind its minimum-RMS lens at 555 nm: the higher orders alone (that lens
    // carries the chromatic shift too, so no vergence is left).
    let residual = w
        .with_coefficient(3, 0.0)
        .and_then(|x| x.with_coefficient(4, 0.0))
        .and_then(|x| x.with_coefficient(5, 0.0))
        .unwrap();
    let eye = crate::eye::Eye {
        name: "k".into(),
        source: None,
        side: None,
        wavefront: residual,
        straylight: None,
    };
    let resolved = crate::psf::PsfOptions {
        wavelength_nm: Some(555.0),
        ..Default::default()
    }
    .resolve(&eye)
    .unwrap();
    let at_rms = visual_metrics(&resolved, &[0.0]).unwrap()[0];
    eprintln!("at the minimum-RMS lens: {at_rms:?}");
    for method in [
        ObjectiveMethod::Vsotf,
        ObjectiveMethod::Vsx,
        ObjectiveMethod::NeuralSharpness,
    ] {
        let t = std::time::Instant::now();
        let r = objective_refraction(&w, 555.0, method).unwrap();
        eprintln!("{method:?} {:?} {:?} in {:?}", r.rx, r, t.elapsed());
        let lo = rms.power.m_d.min(par.power.m_d) - 1.0;
        let hi = rms.power.m_d.max(par.power.m_d) + 1.0;
        assert!((lo..hi).contains(&r.power.m_d), "{r:?}");
        assert!(r.rx.cylinder_d > -4.0, "{r:?}");
        // Better than the minimum-RMS lens, by the same metric.
        let start = match method {
            ObjectiveMethod::Vsotf => at_rms.vsotf,
            ObjectiveMethod::Vsx => at_rms.vsx,
            _ => at_rms.ns,
        };
        assert!(r.metric.unwrap() >= start * 0.999, "{r:?} vs {start}");
        assert!(r.metric.unwrap() > 0.0 && r.metric.unwrap() <= 1.0, "{r:?}");
    }
}

#[test]
fn a_bad_wavelength_is_refused() {
    let w = Wavefront::flat(4.0, 555.0).unwrap();
    for l in [f64::NAN, 100.0, 2000.0] {
        assert!(matches!(
            objective_refraction(&w, l, ObjectiveMethod::Vsotf),
            Err(ObjectiveError::Wavelength(_))
        ));
    }
}
