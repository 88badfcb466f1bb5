use super::*;
use crate::eye::Eye;
use crate::psf::options::{Grid, Method, PsfOptions};
use crate::psf::{compute_psf, Psf};

fn eye(w: Wavefront) -> Eye {
    Eye {
        name: "test".into(),
        source: None,
        side: None,
        wavefront: w,
        straylight: None,
    }
}

fn resolved(w: Wavefront, lambda_nm: f64) -> Resolved {
    PsfOptions {
        wavelength_nm: Some(lambda_nm),
        ..PsfOptions::default()
    }
    .resolve(&eye(w))
    .unwrap()
}

/// A 4 mm eye with defocus, spherical aberration and coma (um, ANSI).
fn aberrated(pupil_mm: f64) -> Wavefront {
    let mut c = vec![0.0; 13];
    c[4] = 0.08;
    c[7] = 0.05;
    c[12] = 0.04;
    Wavefront::new(c, pupil_mm, 555.0).unwrap()
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

#[test]
fn the_csf_has_mannos_and_sakrisons_shape_and_stops_at_the_neural_limit() {
    assert!((neural_csf(0.0) - 2.6 * 0.0192).abs() < 1e-15);
    let peak = (1..600).map(|i| i as f64 * 0.05).fold((0.0, 0.0), |b, f| {
        if neural_csf(f) > b.1 {
            (f, neural_csf(f))
        } else {
            b
        }
    });
    assert!((7.0..9.5).contains(&peak.0), "{peak:?}");
    assert!((0.95..1.01).contains(&peak.1), "{peak:?}");
    assert!(neural_csf(59.9) > 0.0);
    assert_eq!(neural_csf(60.1), 0.0);
    assert_eq!(neural_csf(f64::NAN), 0.0);
    assert_eq!(neural_csf(-8.0), neural_csf(8.0));
}

#[test]
fn the_aberration_free_eye_scores_one_on_every_metric() {
    for (pupil, lambda) in [(2.0, 555.0), (4.0, 470.0), (6.0, 650.0)] {
        let r = resolved(Wavefront::flat(pupil, 555.0).unwrap(), lambda);
        // The chromatic defocus of another wavelength is a vergence; at 555 nm there is none.
        let m = visual_metrics(&r, &[0.0]).unwrap()[0];
        for v in [m.strehl, m.vsotf, m.vsx, m.ns] {
            assert!((v - 1.0).abs() < 1e-6, "{pupil} mm: {m:?}");
        }
    }
}

#[test]
fn every_metric_falls_with_defocus_at_4_mm() {
    let r = resolved(Wavefront::flat(4.0, 555.0).unwrap(), 555.0);
    let m = visual_metrics(&r, &[0.0, 0.25, 0.5, 1.0]).unwrap();
    for pair in m.windows(2) {
        let (a, b) = (pair[0], pair[1]);
        assert!(b.strehl < a.strehl, "{m:?}");
        assert!(b.vsotf < a.vsotf, "{m:?}");
        assert!(b.vsx < a.vsx, "{m:?}");
        assert!(b.ns < a.ns, "{m:?}");
    }
    // Pure defocus is symmetric in its sign.
    let both = visual_metrics(&r, &[-0.5, 0.5]).unwrap();
    assert!(rel(both[0].vsotf, both[1].vsotf) < 1e-9, "{both:?}");
    assert!(m[3].vsotf < 0.5, "{m:?}");
}

#[test]
fn the_metrics_do_not_depend_on_the_samples() {
    let r = resolved(aberrated(5.0), 555.0);
    let v = [0.0, 0.4];
    let a = visual_metrics(&r, &v).unwrap();
    let b = visual_metrics_sampled(
        &r,
        &v,
        Sampling {
            pupil: 1.7,
            pad: 1.4,
        },
    )
    .unwrap();
    // VSX of a Strehl-0.03 PSF moves most (2.4 % here): it depends on where the peak is
    // placed between samples.
    for (x, y) in a.iter().zip(&b) {
        assert!(rel(x.strehl, y.strehl) < 0.02, "{x:?} {y:?}");
        assert!(rel(x.vsotf, y.vsotf) < 0.02, "{x:?} {y:?}");
        assert!(rel(x.vsx, y.vsx) < 0.03, "{x:?} {y:?}");
        assert!(rel(x.ns, y.ns) < 0.02, "{x:?} {y:?}");
    }
}

#[test]
fn a_psf_that_peaks_at_the_origin_has_vsx_equal_to_vsotf() {
    // Rotationally symmetric and mild: the peak stays on the axis.
    let mut c = vec![0.0; 13];
    c[12] = 0.03;
    let r = resolved(Wavefront::new(c, 4.0, 555.0).unwrap(), 555.0);
    let m = visual_metrics(&r, &[0.1]).unwrap()[0];
    assert!(rel(m.vsx, m.vsotf) < 1e-12, "{m:?}");
    assert!(m.vsotf < 0.99);
}

/// 2-D DFT of a centred PSF (centre pixel moved to index 0), as `[row * n + col]`.
fn otf_of(psf: &Psf) -> Vec<Complex64> {
    let n = psf.size();
    let c = psf.center();
    let mut a = vec![Complex64::new(0.0, 0.0); n * n];
    for r in 0..n {
        for col in 0..n {
            a[((r + n - c) % n) * n + (col + n - c) % n] = Complex64::new(psf.at(r, col), 0.0);
        }
    }
    let fft = FftPlanner::new().plan_fft_forward(n);
    fft2_in_place(&fft, &mut a, n);
    a
}

/// The diffraction-limited OTF of a circular pupil at `s = f / f_cutoff`.
fn otf_dl(s: f64) -> f64 {
    if s >= 1.0 {
        0.0
    } else {
        2.0 / std::f64::consts::PI * (s.acos() - s * (1.0 - s * s).sqrt())
    }
}

/// The slow, obvious VSOTF: the OTF by a DFT of the renderer's pixel-integrated PSF (divided
/// by the pixel's box transfer), the diffraction-limited OTF from its closed form.
fn slow_vsotf(psf: &Psf, pupil_mm: f64, lambda_nm: f64) -> f64 {
    let n = psf.size();
    let otf = otf_of(psf);
    let dc = otf[0].re;
    let df_cpd = 60.0 / (n as f64 * psf.arcmin_per_px());
    let cutoff_cpd = pupil_mm / (lambda_nm * 1e-6) / DEG_PER_RAD;
    let sinc = |x: f64| {
        if x == 0.0 {
            1.0
        } else {
            (std::f64::consts::PI * x).sin() / (std::f64::consts::PI * x)
        }
    };
    let (mut num, mut den) = (0.0, 0.0);
    for r in 0..n {
        for c in 0..n {
            let (fy, fx) = (signed(r, n), signed(c, n));
            let f = fx.hypot(fy) * df_cpd;
            let csf = neural_csf(f);
            if csf == 0.0 {
                continue;
            }
            let pixel = sinc(fx / n as f64) * sinc(fy / n as f64);
            num += csf * otf[r * n + c].re / dc / pixel;
            den += csf * otf_dl(f / cutoff_cpd);
        }
    }
    num / den
}

#[test]
fn vsotf_and_ns_match_slow_references_on_two_psf_grids() {
    let w = aberrated(4.0);
    let r = resolved(w.clone(), 555.0);
    let fast = visual_metrics(&r, &[0.0]).unwrap()[0];
    let opts = PsfOptions {
        method: Method::Wave,
        ..PsfOptions::default()
    };
    let flat = eye(Wavefront::flat(4.0, 555.0).unwrap());
    for (size, arcmin) in [(201, 0.2), (135, 0.3)] {
        let grid = Grid::new(size, arcmin).unwrap();
        let psf = compute_psf(&eye(w.clone()), &opts, grid).unwrap().psf;
        let slow = slow_vsotf(&psf, 4.0, 555.0);
        assert!(rel(fast.vsotf, slow) < 0.03, "{arcmin}: {fast:?} vs {slow}");
        // NS: the Gaussian at the brightest pixel, over the same for the perfect eye.
        let dl = compute_psf(&flat, &opts, grid).unwrap().psf;
        let ns_sum = |p: &Psf| {
            let (i, _) = p
                .data()
                .iter()
                .enumerate()
                .fold((0, f64::MIN), |b, (i, &v)| if v > b.1 { (i, v) } else { b });
            let (pr, pc) = ((i / size) as f64, (i % size) as f64);
            p.data()
                .iter()
                .enumerate()
                .map(|(j, v)| {
                    let d2 = ((j / size) as f64 - pr).powi(2) + ((j % size) as f64 - pc).powi(2);
                    v * (-d2 * arcmin * arcmin / (2.0 * NS_SIGMA_ARCMIN.powi(2))).exp()
                })
                .sum::<f64>()
        };
        let slow_ns = ns_sum(&psf) / ns_sum(&dl);
        assert!(
            rel(fast.ns, slow_ns) < 0.03,
            "{arcmin}: {fast:?} vs {slow_ns}"
        );
    }
}

#[test]
fn too_steep_or_too_many_is_refused() {
    let mut c = vec![0.0; 5];
    c[4] = 40.0;
    let r = resolved(Wavefront::new(c, 8.0, 555.0).unwrap(), 555.0);
    assert!(matches!(
        visual_metrics(&r, &[0.0]),
        Err(VisualError::Undersampled { .. })
    ));
    let ok = resolved(Wavefront::flat(3.0, 555.0).unwrap(), 555.0);
    assert!(matches!(
        visual_metrics(&ok, &vec![0.0; MAX_FOCUS_POSITIONS + 1]),
        Err(VisualError::FocusCount(_))
    ));
    assert!(visual_metrics(&ok, &[]).is_err());
    assert!(visual_metrics(&ok, &[f64::NAN]).is_err());
}
