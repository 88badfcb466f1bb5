use super::*;

/// A deterministic normal sample (xorshift64* with Box-Muller), so tests need no RNG crate.
struct Gauss(u64);

impl Gauss {
    fn uniform(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        let v = self.0.wrapping_mul(0x2545_F491_4F6C_DD1D);
        ((v >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }

    fn next(&mut self) -> f64 {
        let (u, v) = (self.uniform(), self.uniform());
        (-2.0 * u.ln()).sqrt() * (2.0 * std::f64::consts::PI * v).cos()
    }
}

/// An order-5 eye with every term present, normal-eye magnitudes plus some defocus.
fn eye_order_5() -> Wavefront {
    let c: Vec<f64> = (0..term_count(5))
        .map(|j| {
            if j == 0 {
                0.0
            } else {
                0.3 * ((j as f64) * 2.1 + 0.3).sin()
            }
        })
        .collect();
    Wavefront::new(c, 6.0, 555.0).unwrap()
}

fn options(order: u32, model: SlopeModel) -> FitOptions {
    FitOptions {
        pupil_diameter_mm: 6.0,
        max_order: order,
        wavelength_nm: 555.0,
        model,
    }
}

fn max_error(a: &Wavefront, b: &Wavefront) -> f64 {
    (0..a.coefficients_um().len().max(b.coefficients_um().len()))
        .map(|j| (a.coefficient_um(j) - b.coefficient_um(j)).abs())
        .fold(0.0, f64::max)
}

#[test]
fn gauss_legendre_is_exact_to_degree_2n_minus_1() {
    for n in 1..8 {
        let nodes = gauss_legendre(n);
        for k in 0..2 * n {
            let got: f64 = nodes.iter().map(|(x, w)| w * x.powi(k as i32)).sum();
            let want = if k % 2 == 1 {
                0.0
            } else {
                2.0 / (k as f64 + 1.0)
            };
            assert!((got - want).abs() < 1e-14, "n={n} k={k}: {got}");
        }
    }
}

#[test]
fn averaged_model_matches_the_mean_gradient_over_the_square() {
    // Slow, independent reference: the analytic gradient averaged by a 2-D tensor
    // Gauss-Legendre rule (10 x 10 nodes, exact to degree 19 per axis).
    let w = Wavefront::new(
        (0..term_count(8))
            .map(|j| 0.1 * (j as f64 * 0.9).cos())
            .collect(),
        6.0,
        555.0,
    )
    .unwrap();
    let pitch = 0.7;
    let centres = [(0.0, 0.0), (1.35, -0.35), (-2.45, 1.05), (2.8, 0.9)];
    let fast = model_slopes(&w, &centres, SlopeModel::Averaged { pitch_mm: pitch });
    let nodes = gauss_legendre(10);
    for (l, &(x, y)) in fast.iter().zip(&centres) {
        let (mut gx, mut gy) = (0.0, 0.0);
        for &(u, wu) in &nodes {
            for &(v, wv) in &nodes {
                let (a, b) = w.gradient_mrad(x + u * pitch / 2.0, y + v * pitch / 2.0);
                gx += wu * wv * a / 4.0;
                gy += wu * wv * b / 4.0;
            }
        }
        assert!((l.slope_x_mrad - gx).abs() < 1e-12, "{l:?} vs {gx}");
        assert!((l.slope_y_mrad - gy).abs() < 1e-12, "{l:?} vs {gy}");
    }
    // For a pitch -> 0 the average becomes the centre gradient.
    let tiny = model_slopes(&w, &centres, SlopeModel::Averaged { pitch_mm: 1e-4 });
    let centre = model_slopes(&w, &centres, SlopeModel::Centre);
    for (a, b) in tiny.iter().zip(&centre) {
        assert!((a.slope_x_mrad - b.slope_x_mrad).abs() < 1e-6);
    }
}

#[test]
fn noise_free_slopes_give_the_coefficients_back() {
    let truth = eye_order_5();
    for (pitch, model) in [
        (0.5, SlopeModel::Averaged { pitch_mm: 0.5 }),
        (0.75, SlopeModel::Averaged { pitch_mm: 0.75 }),
        (0.5, SlopeModel::Centre),
    ] {
        let centres = square_grid(6.0, pitch);
        assert!((50..=200).contains(&centres.len()), "{}", centres.len());
        let slopes = model_slopes(&truth, &centres, model);
        let fit = fit_slopes(&slopes, &options(5, model)).unwrap();
        let err = max_error(&fit.wavefront, &truth);
        eprintln!(
            "noise-free {model:?}: {} lenslets, max |dc| = {err:.2e} um, residual {:.2e} mrad, \
             condition {:.3}",
            fit.lenslets_used, fit.residual_rms_mrad, fit.condition_number
        );
        assert!(err < 1e-9, "{model:?}: {err}");
        assert!(fit.residual_rms_mrad < 1e-9);
        assert!(fit.condition_number.is_finite() && fit.condition_number < 100.0);
        assert_eq!(fit.wavefront.coefficients_um().len(), term_count(5));
        assert_eq!(fit.wavefront.coefficient_um(0), 0.0);
    }
}

#[test]
fn a_published_eye_is_recovered_at_its_own_order() {
    // The keratoconus preset has terms to order 6 at 5 mm; fit order 6 on a 0.4 mm grid.
    let truth = crate::presets::preset("keratoconus")
        .unwrap()
        .eye()
        .wavefront;
    let model = SlopeModel::Averaged { pitch_mm: 0.4 };
    let centres = square_grid(5.0, 0.4);
    let slopes = model_slopes(&truth, &centres, model);
    let mut opts = options(6, model);
    opts.pupil_diameter_mm = 5.0;
    let fit = fit_slopes(&slopes, &opts).unwrap();
    assert!(max_error(&fit.wavefront, &truth) < 1e-9);
}

#[test]
fn five_percent_slope_noise_gives_a_small_reported_error() {
    let truth = eye_order_5();
    let model = SlopeModel::Averaged { pitch_mm: 0.5 };
    let centres = square_grid(6.0, 0.5);
    let clean = model_slopes(&truth, &centres, model);
    let slope_rms = (clean
        .iter()
        .map(|l| l.slope_x_mrad.powi(2) + l.slope_y_mrad.powi(2))
        .sum::<f64>()
        / (2 * clean.len()) as f64)
        .sqrt();
    let sigma = 0.05 * slope_rms;
    let mut g = Gauss(0x9E37_79B9_7F4A_7C15);
    let noisy: Vec<Lenslet> = clean
        .iter()
        .map(|l| Lenslet {
            slope_x_mrad: l.slope_x_mrad + sigma * g.next(),
            slope_y_mrad: l.slope_y_mrad + sigma * g.next(),
            ..*l
        })
        .collect();
    let fit = fit_slopes(&noisy, &options(5, model)).unwrap();
    let err_rms = (1..term_count(5))
        .map(|j| (fit.wavefront.coefficient_um(j) - truth.coefficient_um(j)).powi(2))
        .sum::<f64>()
        .sqrt();
    let relative = err_rms / truth.rms_um();
    eprintln!(
        "5% noise: {} lenslets, slope noise {sigma:.4} mrad, coefficient error RMS {err_rms:.4} um \
         ({:.2}% of the {:.3} um wavefront RMS), residual {:.4} mrad, condition {:.3}",
        fit.lenslets_used,
        100.0 * relative,
        truth.rms_um(),
        fit.residual_rms_mrad,
        fit.condition_number
    );
    // Least squares averages the noise over ~5 equations per unknown.
    assert!(relative < 0.05, "{relative}");
    // The residual estimates the noise level (2L - U degrees of freedom).
    assert!((fit.residual_rms_mrad / sigma - 1.0).abs() < 0.25);
}

#[test]
fn the_centre_model_is_biased_on_averaged_slopes() {
    // Averaging over a 0.75 mm lenslet changes higher-order slopes measurably, so using the
    // wrong model leaves an error far above the exact model's.
    let truth = eye_order_5();
    let avg = SlopeModel::Averaged { pitch_mm: 0.75 };
    let slopes = model_slopes(&truth, &square_grid(6.0, 0.75), avg);
    let wrong = fit_slopes(&slopes, &options(5, SlopeModel::Centre)).unwrap();
    let right = fit_slopes(&slopes, &options(5, avg)).unwrap();
    assert!(max_error(&wrong.wavefront, &truth) > 1e-3);
    assert!(max_error(&right.wavefront, &truth) < 1e-9);
}

#[test]
fn lenslets_outside_the_pupil_are_dropped_and_counted() {
    let truth = eye_order_5();
    let model = SlopeModel::Averaged { pitch_mm: 0.5 };
    let mut centres = square_grid(6.0, 0.5);
    let inside = centres.len();
    centres.extend([(3.5, 0.0), (0.0, -4.0), (2.5, 2.5)]);
    let slopes = model_slopes(&truth, &centres, model);
    let fit = fit_slopes(&slopes, &options(5, model)).unwrap();
    assert_eq!((fit.lenslets_used, fit.lenslets_dropped), (inside, 3));
    assert!(max_error(&fit.wavefront, &truth) < 1e-9);
}

#[test]
fn too_few_or_degenerate_lenslets_are_refused() {
    let l = |x: f64, y: f64| Lenslet {
        x_mm: x,
        y_mm: y,
        slope_x_mrad: 0.1,
        slope_y_mrad: -0.2,
    };
    // 9 lenslets = 18 slopes < 20 unknowns of order 5.
    let few: Vec<_> = (0..9).map(|i| l(0.3 * i as f64 - 1.2, 0.1)).collect();
    assert!(matches!(
        fit_slopes(&few, &options(5, SlopeModel::Centre)),
        Err(FitError::TooFewLenslets {
            lenslets: 9,
            unknowns: 20,
            ..
        })
    ));
    // Enough slopes, but all from one point: rank 2.
    let same: Vec<_> = (0..12).map(|_| l(0.5, 0.5)).collect();
    assert!(matches!(
        fit_slopes(&same, &options(2, SlopeModel::Centre)),
        Err(FitError::RankDeficient { .. })
    ));
    let grid: Vec<_> = square_grid(6.0, 1.0)
        .into_iter()
        .map(|(x, y)| l(x, y))
        .collect();
    assert!(matches!(
        fit_slopes(&grid, &options(0, SlopeModel::Centre)),
        Err(FitError::BadOrder(0))
    ));
    assert!(matches!(
        fit_slopes(&grid, &options(2, SlopeModel::Averaged { pitch_mm: -1.0 })),
        Err(FitError::BadPitch(_))
    ));
    let mut bad = grid.clone();
    bad[3].slope_x_mrad = f64::NAN;
    assert!(matches!(
        fit_slopes(&bad, &options(2, SlopeModel::Centre)),
        Err(FitError::NonFinite { index: 3 })
    ));
    let mut opts = options(2, SlopeModel::Centre);
    opts.pupil_diameter_mm = 0.0;
    assert!(matches!(
        fit_slopes(&grid, &opts),
        Err(FitError::BadPupil(_))
    ));
}

#[test]
fn refitting_on_a_smaller_pupil_equals_exact_rescaling() {
    // Slopes of the 6 mm eye measured only inside 4 mm, fitted over a 4 mm pupil, must give
    // the closed-form rescaled coefficients: two independent routes to the same polynomial.
    let truth = eye_order_5();
    let model = SlopeModel::Averaged { pitch_mm: 0.3 };
    let centres = square_grid(4.0, 0.3);
    let slopes = model_slopes(&truth, &centres, model);
    let mut opts = options(5, model);
    opts.pupil_diameter_mm = 4.0;
    let refit = fit_slopes(&slopes, &opts).unwrap();
    let exact = crate::pupil::rescale(&truth, 4.0, crate::pupil::Extrapolation::Refuse).unwrap();
    // Piston is invisible to slopes.
    let exact = exact.with_coefficient(0, 0.0).unwrap();
    assert!(max_error(&refit.wavefront, &exact) < 1e-9);
}
