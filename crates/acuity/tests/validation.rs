//! The model against its calibration target and against physics and published expectations
//! (docs/acuity.md): each test predicts only a few acuities, so the file runs in seconds.

use acuity::{calibration_eye, higher_order_only, predict, AcuityError, AcuityOptions, RangeLimit};
use optics::refraction::{wavefront_from_rx, SpheroCylinder};
use optics::Eye;

fn sphere_eye(sphere_d: f64, pupil_mm: f64) -> Eye {
    let rx = SpheroCylinder {
        sphere_d,
        cylinder_d: 0.0,
        axis_deg: 0.0,
    };
    Eye {
        name: format!("sphere {sphere_d}"),
        source: None,
        side: None,
        wavefront: wavefront_from_rx(rx, pupil_mm, 555.0).unwrap(),
        straylight: None,
    }
}

fn at(pupil_mm: f64) -> AcuityOptions {
    AcuityOptions {
        pupil_mm: Some(pupil_mm),
        ..AcuityOptions::default()
    }
}

fn preset(name: &str) -> Eye {
    optics::presets::preset(name).unwrap().eye()
}

#[test]
fn the_calibration_eye_reads_its_target() {
    let a = predict(&calibration_eye(), &at(4.0)).unwrap();
    assert!(
        (a.logmar + 0.10).abs() <= 0.01,
        "calibration eye reads {}",
        a.logmar
    );
    assert!(a.limit.is_none());
    assert!((a.mar_arcmin - 10f64.powf(a.logmar)).abs() < 1e-12);
    // The samples bracket the criterion and rise with size.
    let p = &a.psychometric;
    assert!(p.first().unwrap().proportion_correct < 0.5);
    assert!(p.last().unwrap().proportion_correct >= 0.5);
    assert!(p
        .windows(2)
        .all(|w| w[0].proportion_correct <= w[1].proportion_correct + 0.01));
    assert_eq!(a.psf.pupil_mm, 4.0);
    assert_eq!(a.psf.wavelength_nm, 555.0);
}

#[test]
fn myopia_worsens_acuity_within_the_issues_ranges() {
    let l: Vec<f64> = [0.0, -0.5, -1.0, -2.0]
        .iter()
        .map(|&s| predict(&sphere_eye(s, 4.0), &at(4.0)).unwrap().logmar)
        .collect();
    assert!(l.windows(2).all(|w| w[0] < w[1]), "{l:?}");
    assert!((-0.4..=0.0).contains(&l[0]), "0 D reads {}", l[0]);
    assert!((0.15..=0.7).contains(&l[2]), "-1 D reads {}", l[2]);
}

#[test]
fn ideal_reads_better_than_normal_better_than_keratoconus_at_5_mm() {
    let read = |e: &Eye| predict(e, &at(5.0)).unwrap().logmar;
    let (i, n, k) = (
        read(&preset("ideal")),
        read(&preset("normal")),
        read(&preset("keratoconus")),
    );
    assert!(i < n && n < k, "ideal {i}, normal {n}, keratoconus {k}");
    // With their sphero-cylinders corrected, keratoconus still reads worst.
    let ho = |name: &str| read(&higher_order_only(&preset(name), 5.0).unwrap());
    let (n_ho, k_ho) = (ho("normal"), ho("keratoconus"));
    assert!(
        i <= n_ho + 0.005 && n_ho < k_ho,
        "ideal {i}, normal {n_ho}, keratoconus {k_ho}"
    );
    assert!(k_ho < k, "correcting keratoconus helps: {k_ho} vs {k}");
}

#[test]
fn acuity_worsens_monotonically_with_defocus_of_either_sign_for_a_presbyope() {
    // At 70 the eye cannot accommodate, so hyperopic defocus blurs as myopic does.
    let eye = calibration_eye();
    let read = |d: f64| {
        predict(
            &eye,
            &AcuityOptions {
                defocus_d: d,
                age_years: 70.0,
                distance_m: f64::INFINITY,
                ..at(4.0)
            },
        )
        .unwrap()
        .logmar
    };
    let myopic: Vec<f64> = [0.0, -0.5, -1.0, -1.5, -2.5]
        .iter()
        .map(|&d| read(d))
        .collect();
    assert!(myopic.windows(2).all(|w| w[0] < w[1]), "{myopic:?}");
    let hyperopic = read(1.0);
    assert!(hyperopic > myopic[0] + 0.1, "{hyperopic} vs {}", myopic[0]);
}

#[test]
fn a_young_eye_accommodates_away_hyperopia_but_not_myopia() {
    let hyperope = predict(&sphere_eye(2.0, 4.0), &at(4.0)).unwrap();
    let emmetrope = predict(&sphere_eye(0.0, 4.0), &at(4.0)).unwrap();
    assert!((hyperope.logmar - emmetrope.logmar).abs() < 0.02);
    assert!((hyperope.psf.accommodation_d - (2.0 + 1.0 / 6.0)).abs() < 1e-9);
    let old = predict(
        &sphere_eye(2.0, 4.0),
        &AcuityOptions {
            age_years: 70.0,
            ..at(4.0)
        },
    )
    .unwrap();
    assert!(old.logmar > emmetrope.logmar + 0.3, "{}", old.logmar);
}

#[test]
fn lower_contrast_reads_worse_and_a_seed_gives_one_answer() {
    let eye = calibration_eye();
    let full = predict(&eye, &at(4.0)).unwrap();
    let again = predict(&eye, &at(4.0)).unwrap();
    assert_eq!(full, again);
    let low = predict(
        &eye,
        &AcuityOptions {
            contrast: 0.1,
            ..at(4.0)
        },
    )
    .unwrap();
    assert!(
        low.logmar > full.logmar + 0.1,
        "{} vs {}",
        low.logmar,
        full.logmar
    );
    let other_seed = predict(
        &eye,
        &AcuityOptions {
            seed: 99,
            ..at(4.0)
        },
    )
    .unwrap();
    assert!((other_seed.logmar - full.logmar).abs() < 0.02);
}

#[test]
fn bad_options_are_refused_by_name() {
    let eye = preset("ideal");
    let bad = |o: AcuityOptions, name: &str| match predict(&eye, &o) {
        Err(AcuityError::Option { name: n, .. }) => assert_eq!(n, name),
        other => panic!("{name}: {other:?}"),
    };
    bad(
        AcuityOptions {
            contrast: 0.0,
            ..at(4.0)
        },
        "contrast",
    );
    bad(
        AcuityOptions {
            criterion: 0.1,
            ..at(4.0)
        },
        "criterion",
    );
    bad(
        AcuityOptions {
            trials: 10,
            ..at(4.0)
        },
        "trials",
    );
    bad(
        AcuityOptions {
            distance_m: 0.0,
            ..at(4.0)
        },
        "distance_m",
    );
    bad(
        AcuityOptions {
            defocus_d: f64::NAN,
            ..at(4.0)
        },
        "defocus_d",
    );
    bad(
        AcuityOptions {
            age_years: -1.0,
            ..at(4.0)
        },
        "age_years",
    );
    assert!(matches!(predict(&eye, &at(7.0)), Err(AcuityError::Psf(_))));
}

#[test]
fn an_eye_too_good_or_too_bad_for_the_range_says_so() {
    let eye = calibration_eye();
    let good = predict(
        &eye,
        &AcuityOptions {
            noise_psd_deg2: acuity::NOISE_PSD_DEG2 * 1e-4,
            ..at(4.0)
        },
    )
    .unwrap();
    assert_eq!(good.limit, Some(RangeLimit::BetterThanMin));
    assert_eq!(good.logmar, acuity::MIN_LOGMAR);
    let bad = predict(
        &eye,
        &AcuityOptions {
            contrast: 1e-4,
            ..at(4.0)
        },
    )
    .unwrap();
    assert_eq!(bad.limit, Some(RangeLimit::WorseThanMax));
}
