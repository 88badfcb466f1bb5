use super::*;

/// Energy-weighted RMS distance of the kernel's light from the axis (arcmin): the streaks'
/// angular extent.
fn rms_radius_arcmin(k: &StarburstPsf) -> f64 {
    let c = k.center() as f64;
    let (mut m2, mut sum) = (0.0, 0.0);
    for row in 0..k.size {
        for col in 0..k.size {
            let v = k.at(row, col);
            m2 += v * ((row as f64 - c).powi(2) + (col as f64 - c).powi(2));
            sum += v;
        }
    }
    (m2 / sum).sqrt() * k.arcmin_per_px
}

/// The principal axis of the kernel's light (radians, image coordinates: x = column to the
/// right, y = row down) and the ratio of its second moments (long over short).
fn principal_axis(k: &StarburstPsf) -> (f64, f64) {
    let c = k.center() as f64;
    let (mut xx, mut yy, mut xy) = (0.0, 0.0, 0.0);
    for row in 0..k.size {
        for col in 0..k.size {
            let (x, y, v) = (col as f64 - c, row as f64 - c, k.at(row, col));
            xx += v * x * x;
            yy += v * y * y;
            xy += v * x * y;
        }
    }
    let angle = 0.5 * (2.0 * xy).atan2(xx - yy);
    let mean = 0.5 * (xx + yy);
    let spread = (0.25 * (xx - yy).powi(2) + xy * xy).sqrt();
    (angle, (mean + spread) / (mean - spread))
}

fn line(angle_deg: f64, opacity: f64) -> Line {
    Line {
        angle_rad: angle_deg.to_radians(),
        start_mm: f64::NEG_INFINITY,
        end_mm: f64::INFINITY,
        sigma_um: FIBRE_SIGMA_UM,
        opacity,
    }
}

#[test]
fn the_kernel_sums_to_its_fraction_and_is_finite_and_non_negative() {
    let k = starburst_psf(3.0, 555.0, 2.0, 90.0, 1).unwrap();
    assert_eq!(k.size, 91);
    assert_eq!(k.values.len(), 91 * 91);
    assert!(k.values.iter().all(|v| v.is_finite() && *v >= 0.0));
    let sum: f64 = k.values.iter().sum();
    assert!(
        (sum - k.fraction).abs() <= 1e-12 * k.fraction,
        "{sum} {}",
        k.fraction
    );
    // A few percent of the light, most of it in the window, none in the centre pixel (the
    // core region, 2.3 arcmin, covers it).
    assert!((0.01..0.08).contains(&k.scattered), "{}", k.scattered);
    assert!(
        k.fraction > 0.5 * k.scattered,
        "{} {}",
        k.fraction,
        k.scattered
    );
    assert_eq!(k.at(k.center(), k.center()), 0.0);
    assert!(
        k.transmission < 1.0 && k.transmission > 0.9,
        "{}",
        k.transmission
    );
}

#[test]
fn an_opaque_line_scatters_its_blocked_area_by_parseval() {
    // A Gaussian line of peak opacity 1 across a disc of radius R stops sum D^2 =
    // sigma sqrt(pi) 2R of the light of pi R^2 (the square of the profile integrated).
    let (pupil, sigma) = (3.0, FIBRE_SIGMA_UM * 1e-3);
    let s = LensStructure::from_lines(vec![line(20.0, 1.0)]);
    let k = compute(&s, pupil, 555.0, 2.0, 240.0, 0.0).unwrap();
    let blocked = sigma * std::f64::consts::PI.sqrt() * pupil / (std::f64::consts::PI * 2.25);
    let from_samples = k.scattered * k.transmission;
    println!(
        "opaque line: sum D^2 {from_samples:.6} vs {blocked:.6}; window {:.6} vs Parseval {:.6}",
        k.fraction, k.scattered
    );
    assert!(
        (from_samples / blocked - 1.0).abs() < 0.01,
        "{from_samples} vs {blocked}"
    );
    // Before any core exclusion the far field in a window of 4 degrees holds it all.
    assert!(
        (k.fraction / k.scattered - 1.0).abs() < 0.01,
        "{} vs {}",
        k.fraction,
        k.scattered
    );
}

#[test]
fn the_far_field_of_the_model_eye_holds_the_light_parseval_says_it_scatters() {
    let k = compute(&LensStructure::eye(5), 3.0, 555.0, 2.0, 240.0, 0.0).unwrap();
    println!(
        "model eye: window {:.6} vs Parseval {:.6}",
        k.fraction, k.scattered
    );
    assert!(
        (k.fraction / k.scattered - 1.0).abs() < 0.01,
        "{} vs {}",
        k.fraction,
        k.scattered
    );
    // The core region holds a tenth of it (the structures' mean opacity diffracts like a
    // faint copy of the disc), left to the core so that the kernel is streaks only.
    let cut = starburst_psf(3.0, 555.0, 2.0, 240.0, 5).unwrap();
    assert!(
        cut.in_core < 0.15 * cut.scattered,
        "{} of {}",
        cut.in_core,
        cut.scattered
    );
    assert!((cut.fraction + cut.in_core - k.fraction).abs() < 1e-12);
}

#[test]
fn twice_the_wavelength_gives_the_same_pattern_twice_as_wide() {
    // At pixels twice as large the samples fall on the same pupil points and the same fine
    // far-field steps, so the two kernels agree to rounding.
    let short = starburst_psf(2.5, 380.0, 1.5, 60.0, 7).unwrap();
    let long = starburst_psf(2.5, 760.0, 3.0, 120.0, 7).unwrap();
    assert_eq!(short.size, long.size);
    let peak = short.values.iter().fold(0.0, |m: f64, v| m.max(*v));
    for (a, b) in short.values.iter().zip(&long.values) {
        assert!((a - b).abs() <= 1e-9 * peak, "{a} vs {b}");
    }
    assert!((2.0 * short.core_radius_arcmin - long.core_radius_arcmin).abs() < 1e-12);
    // On one pixel grid the streaks' extent doubles.
    let short = starburst_psf(2.5, 380.0, 2.0, 200.0, 7).unwrap();
    let long = starburst_psf(2.5, 760.0, 2.0, 200.0, 7).unwrap();
    let ratio = rms_radius_arcmin(&long) / rms_radius_arcmin(&short);
    println!("RMS radius 760 nm / 380 nm: {ratio:.4}");
    assert!((ratio / 2.0 - 1.0).abs() < 0.05, "{ratio}");
}

#[test]
fn a_line_at_phi_streaks_at_phi_plus_90_degrees() {
    for phi in [0.0, 25.0, 70.0, 120.0, 160.0_f64] {
        let s = LensStructure::from_lines(vec![line(phi, 0.5)]);
        let k = starburst_psf_of(&s, 3.0, 555.0, 2.0, 60.0).unwrap();
        let (angle, elongation) = principal_axis(&k);
        // The streak's ANSI direction psi (x to the examiner's right, y up) lies in the image
        // (columns to the subject's right = -x, rows down = -y) along (-cos psi, -sin psi).
        let psi = (phi + 90.0).to_radians();
        let want = (-psi.sin()).atan2(-psi.cos());
        let pi = std::f64::consts::PI;
        let off = (angle - want + 0.5 * pi).rem_euclid(pi) - 0.5 * pi;
        println!(
            "line at {phi} deg: streak off by {:.3} deg, elongation {elongation:.0}",
            off.to_degrees()
        );
        assert!(
            off.abs() < 1f64.to_radians(),
            "phi {phi}: off {}",
            off.to_degrees()
        );
        assert!(elongation > 30.0, "phi {phi}: {elongation}");
    }
}

#[test]
fn streak_length_is_set_by_the_fibre_width_not_by_the_pupil() {
    // The structures are fixed in mm on the lens, so a larger pupil uncovers more of the
    // same fibres: their streaks keep their length (a width scaled with the pupil would make
    // them 1.5 times shorter at 6 mm than at 4 mm).
    let small = starburst_psf(4.0, 555.0, 2.0, 180.0, 3).unwrap();
    let large = starburst_psf(6.0, 555.0, 2.0, 180.0, 3).unwrap();
    let ratio = rms_radius_arcmin(&large) / rms_radius_arcmin(&small);
    println!(
        "RMS radius 6 mm / 4 mm: {ratio:.4}; scattered {:.4} at 4 mm, {:.4} at 6 mm",
        small.scattered, large.scattered
    );
    assert!((ratio - 1.0).abs() < 0.1, "{ratio}");
    // Radial lines cover a smaller share of a larger disc.
    assert!(large.scattered < small.scattered);
}

#[test]
fn a_seed_gives_one_structure_and_another_seed_another() {
    let a = starburst_psf(3.0, 555.0, 2.0, 60.0, 11).unwrap();
    assert_eq!(a, starburst_psf(3.0, 555.0, 2.0, 60.0, 11).unwrap());
    assert_ne!(
        a.values,
        starburst_psf(3.0, 555.0, 2.0, 60.0, 12).unwrap().values
    );
    let s = LensStructure::eye(11);
    assert_eq!(s.lines.len(), 3 + FIBRE_COUNT);
    let rms = (0..360)
        .map(|d| s.margin_offset_um((d as f64).to_radians()).powi(2))
        .sum::<f64>()
        / 360.0;
    assert!(
        (rms.sqrt() / MARGIN_RMS_UM - 1.0).abs() < 0.05,
        "{}",
        rms.sqrt()
    );
}

#[test]
fn the_three_primaries_share_one_window() {
    let [r, g, b] = starburst_rgb(3.0, 2.0, 60.0, 2).unwrap();
    for (k, nm) in [
        (&r, RGB_WAVELENGTHS_NM[0]),
        (&g, RGB_WAVELENGTHS_NM[1]),
        (&b, RGB_WAVELENGTHS_NM[2]),
    ] {
        assert_eq!(k.wavelength_nm, nm);
        assert_eq!(k.size, 61);
        let sum: f64 = k.values.iter().sum();
        assert!((sum - k.fraction).abs() <= 1e-12 * k.fraction);
    }
    // Longer waves spread further.
    assert!(rms_radius_arcmin(&r) > rms_radius_arcmin(&g));
    assert!(rms_radius_arcmin(&g) > rms_radius_arcmin(&b));
}

#[test]
fn arguments_out_of_range_are_refused_by_name() {
    let field_of = |r: Result<StarburstPsf, StarburstError>| match r.unwrap_err() {
        StarburstError::OutOfRange { field, value, .. } => (field, value),
        e => panic!("{e}"),
    };
    for p in [0.0, -1.0, 10.5, f64::NAN] {
        let (f, v) = field_of(starburst_psf(p, 555.0, 1.25, 120.0, 0));
        assert_eq!(f, "pupil_mm");
        assert!(v.is_nan() || v == p);
    }
    for nm in [349.0, 801.0, f64::INFINITY] {
        assert_eq!(
            field_of(starburst_psf(6.0, nm, 1.25, 120.0, 0)),
            ("wavelength_nm", nm)
        );
    }
    for s in [0.0, -1.0, 61.0] {
        assert_eq!(
            field_of(starburst_psf(6.0, 555.0, s, 120.0, 0)),
            ("arcmin_per_px", s)
        );
    }
    for r in [0.0, 0.5, f64::NAN] {
        let (f, _) = field_of(starburst_psf(6.0, 555.0, 1.25, r, 0));
        assert_eq!(f, "max_radius_arcmin");
    }
    let e = starburst_psf(6.0, 555.0, 1.25, 1200.0, 0).unwrap_err();
    assert!(
        matches!(e, StarburstError::TooLarge { field: "max_radius_arcmin", value, .. } if value == 1200.0),
        "{e}"
    );
    assert!(e.to_string().contains("max_radius_arcmin = 1200"), "{e}");
    let e = starburst_psf(6.0, 555.0, 0.05, 5.0, 0).unwrap_err();
    assert!(
        matches!(
            e,
            StarburstError::TooLarge {
                field: "arcmin_per_px",
                ..
            }
        ),
        "{e}"
    );
    // A custom structure's lines are checked, and a line too thin to sample is named.
    let custom =
        |l: Line| starburst_psf_of(&LensStructure::from_lines(vec![l]), 3.0, 555.0, 2.0, 60.0);
    for (l, name) in [
        (
            Line {
                sigma_um: 0.0,
                ..line(0.0, 0.5)
            },
            "line.sigma_um",
        ),
        (
            Line {
                opacity: 1.5,
                ..line(0.0, 0.5)
            },
            "line.opacity",
        ),
        (
            Line {
                angle_rad: f64::NAN,
                ..line(0.0, 0.5)
            },
            "line.angle_rad",
        ),
        (
            Line {
                start_mm: 2.0,
                end_mm: 1.0,
                ..line(0.0, 0.5)
            },
            "line.start_mm",
        ),
    ] {
        assert_eq!(field_of(custom(l)).0, name);
    }
    let e = custom(Line {
        sigma_um: 0.1,
        ..line(0.0, 0.5)
    })
    .unwrap_err();
    assert!(
        matches!(
            e,
            StarburstError::TooLarge {
                field: "line.sigma_um",
                ..
            }
        ),
        "{e}"
    );
    // A radius beyond counting saturates instead of wrapping.
    let e = starburst_psf(6.0, 555.0, 1.25, 1e300, 0).unwrap_err();
    assert!(
        matches!(
            e,
            StarburstError::TooLarge {
                needed: usize::MAX,
                ..
            }
        ),
        "{e}"
    );
}

#[test]
fn fft_lengths_are_even_and_3_smooth() {
    assert_eq!(next_fast_len(2198), Some(2304));
    assert_eq!(next_fast_len(2304), Some(2304));
    assert_eq!(next_fast_len(1), Some(2));
    assert_eq!(next_fast_len(4097), Some(4374));
    assert_eq!(next_fast_len(usize::MAX), None);
    let n = (1 << 62) + 1;
    let mut k = next_fast_len(n).unwrap();
    assert!(k >= n && k.is_multiple_of(2));
    while k.is_multiple_of(2) {
        k /= 2;
    }
    while k.is_multiple_of(3) {
        k /= 3;
    }
    assert_eq!(k, 1);
}

#[test]
fn a_pinhole_pupil_leaves_everything_to_the_core() {
    // Its Airy core (3 radii = 2.3 degrees) covers the whole window.
    let k = starburst_psf(0.05, 555.0, 2.0, 60.0, 0).unwrap();
    assert!(k.values.iter().all(|v| *v == 0.0));
    assert_eq!(k.fraction, 0.0);
    assert!(k.in_core.is_finite() && k.scattered.is_finite());
}

#[test]
fn the_widest_pupil_at_each_end_of_the_spectrum_fits_the_fft_cap() {
    for nm in [350.0, 555.0, 800.0] {
        let k = starburst_psf(10.0, nm, 1.25, 60.0, 0).unwrap();
        assert!(k.fft_len <= MAX_FFT);
    }
}

/// The figures in `docs/starburst.md`: run with
/// `cargo test --release -p vsi-optics starburst_figures -- --nocapture`.
#[test]
fn starburst_figures() {
    let start = std::time::Instant::now();
    let k = starburst_psf(6.0, 555.0, 1.25, 120.0, 0).unwrap();
    let elapsed = start.elapsed();
    println!(
        "6 mm, 555 nm, 1.25 arcmin/px, radius 2 deg: {} x {} px, FFT {}, {:.3} s",
        k.size,
        k.size,
        k.fft_len,
        elapsed.as_secs_f64()
    );
    println!(
        "scattered {:.4}, in kernel {:.4}, in core ({:.2} arcmin) {:.5}, outside window {:.5}, transmission {:.4}, streak RMS radius {:.1} arcmin",
        k.scattered,
        k.fraction,
        k.core_radius_arcmin,
        k.in_core,
        k.outside_window(),
        k.transmission,
        rms_radius_arcmin(&k)
    );
    assert!(k.values.iter().all(|v| v.is_finite() && *v >= 0.0));
    for k in starburst_rgb(6.0, 1.25, 120.0, 0).unwrap() {
        println!(
            "{} nm: in kernel {:.4}, outside window {:.5}, streak RMS radius {:.1} arcmin",
            k.wavelength_nm,
            k.fraction,
            k.outside_window(),
            rms_radius_arcmin(&k)
        );
    }
    for p in [3.0, 4.0, 8.0] {
        let k = starburst_psf(p, 555.0, 1.25, 120.0, 0).unwrap();
        println!(
            "{p} mm: scattered {:.4}, in kernel {:.4}, in core {:.5}, streak RMS radius {:.1} arcmin",
            k.scattered,
            k.fraction,
            k.in_core,
            rms_radius_arcmin(&k)
        );
    }
}
