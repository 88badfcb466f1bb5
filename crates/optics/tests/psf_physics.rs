//! PSFs against physics: diffraction, geometric blur, orientation, energy, chromatic focus.
//! Figures are printed (run with `--nocapture`) so that the README can quote them.

use optics::psf::chromatic::chromatic_eye_rx_d;
use optics::psf::metrics::{centroid, encircled_energy, encircled_energy_radius, radial_mtf};
use optics::psf::{
    compute_psf, depth_planes, ComputeError, Grid, Method, MethodUsed, PsfEngine, PsfOptions,
};
use optics::{Eye, Psf, Wavefront};

const ARCMIN_PER_RAD: f64 = 180.0 * 60.0 / std::f64::consts::PI;

fn eye(coefficients: Vec<f64>, pupil_mm: f64, lambda_nm: f64) -> Eye {
    Eye {
        name: "test".into(),
        source: None,
        side: None,
        wavefront: Wavefront::new(coefficients, pupil_mm, lambda_nm).unwrap(),
        straylight: None,
    }
}

fn opts(method: Method) -> PsfOptions {
    PsfOptions {
        method,
        rays: 1 << 20,
        ..PsfOptions::default()
    }
}

fn assert_normalised(p: &Psf) {
    let s: f64 = p.data().iter().sum();
    assert!((s - 1.0).abs() < 1e-12, "sum {s}");
    assert_eq!(p.size() % 2, 1);
}

/// Bessel `J_n(x)` by the trapezoid rule on its periodic integral (spectrally accurate).
fn bessel_j(n: i32, x: f64) -> f64 {
    let k = 256;
    (0..k)
        .map(|i| {
            let t = 2.0 * std::f64::consts::PI * i as f64 / k as f64;
            (n as f64 * t - x * t.sin()).cos()
        })
        .sum::<f64>()
        / k as f64
}

/// Analytic encircled energy of the Airy pattern at `theta` (rad) for pupil `p` and `lambda`
/// (same length unit): `1 - J0(v)^2 - J1(v)^2`, `v = pi p theta / lambda`.
fn airy_ee(theta: f64, p: f64, lambda: f64) -> f64 {
    let v = std::f64::consts::PI * p * theta / lambda;
    1.0 - bessel_j(0, v).powi(2) - bessel_j(1, v).powi(2)
}

#[test]
fn aberration_free_eye_gives_the_airy_pattern() {
    let (p_mm, lambda_nm) = (2.0, 550.0);
    let e = eye(vec![], p_mm, lambda_nm);
    let grid = Grid::new(121, 0.05).unwrap();
    let c = compute_psf(&e, &opts(Method::Wave), grid).unwrap();
    assert_eq!(c.method, MethodUsed::Wave);
    assert_normalised(&c.psf);
    let psf = &c.psf;
    let mid = psf.center();
    // First minimum along the centre row, refined by a parabola through three pixels.
    let row: Vec<f64> = (mid..psf.size()).map(|col| psf.at(mid, col)).collect();
    let i = (1..row.len() - 1)
        .find(|&i| row[i] <= row[i - 1] && row[i] <= row[i + 1])
        .unwrap();
    let (a, b, cc) = (row[i - 1], row[i], row[i + 1]);
    let zero_px = i as f64 + 0.5 * (a - cc) / (a - 2.0 * b + cc);
    let zero = zero_px * grid.arcmin_per_px;
    let want = 1.21967 * lambda_nm * 1e-9 / (p_mm * 1e-3) * ARCMIN_PER_RAD;
    let rel = (zero - want).abs() / want;
    eprintln!(
        "Airy first zero: {zero:.4} arcmin, analytic {want:.4}, error {:.3} %",
        rel * 100.0
    );
    assert!(rel < 0.01);
    // Encircled energy against 1 - J0^2 - J1^2.
    let lambda_over_p = lambda_nm * 1e-9 / (p_mm * 1e-3);
    let mut worst: f64 = 0.0;
    for k in [0.5, 1.0, 1.5, 2.0, 3.0] {
        let r = k * lambda_over_p;
        let got = encircled_energy(psf, r * ARCMIN_PER_RAD);
        let want = airy_ee(r, p_mm, lambda_nm * 1e-6);
        worst = worst.max((got - want).abs());
    }
    eprintln!("Airy EE: worst absolute error {worst:.4} at 0.5..3 lambda/p");
    assert!(worst < 0.01);
    for f in [0.5, 0.8] {
        // Analytic radius by bisection.
        let (mut lo, mut hi) = (0.0, 5.0 * lambda_over_p);
        for _ in 0..60 {
            let m = 0.5 * (lo + hi);
            if airy_ee(m, p_mm, lambda_nm * 1e-6) < f {
                lo = m;
            } else {
                hi = m;
            }
        }
        let want = lo * ARCMIN_PER_RAD;
        let got = encircled_energy_radius(psf, f).unwrap();
        let rel = (got - want).abs() / want;
        eprintln!(
            "Airy EE{:.0}: {got:.4} arcmin, analytic {want:.4}, error {:.2} %",
            f * 100.0,
            rel * 100.0
        );
        assert!(rel < 0.02);
    }
    // Diffraction limited: both Strehl figures are 1.
    assert!((c.strehl.unwrap() - 1.0).abs() < 1e-9);
    assert!((c.strehl_center - 1.0).abs() < 1e-9);
}

/// Width (px) at half the central plateau along the centre row.
fn half_plateau_width(p: &Psf) -> f64 {
    let mid = p.center();
    let row: Vec<f64> = (0..p.size()).map(|col| p.at(mid, col)).collect();
    let plateau = row[mid - 3..=mid + 3].iter().sum::<f64>() / 7.0;
    let half = 0.5 * plateau;
    let cross = |range: Vec<usize>| -> f64 {
        for w in range.windows(2) {
            let (a, b) = (row[w[0]], row[w[1]]);
            if a >= half && b < half {
                let t = (a - half) / (a - b);
                return w[0] as f64 + t * (w[1] as f64 - w[0] as f64);
            }
        }
        panic!("no edge");
    };
    cross((mid..p.size()).collect()) - cross((0..=mid).rev().collect())
}

#[test]
fn geometric_defocus_blur_disk_has_diameter_p_times_vergence() {
    let e = eye(vec![], 4.0, 550.0);
    let grid = Grid::new(41, 0.5).unwrap();
    // 4 mm and 1 D: 4e-3 rad = 13.75 arcmin = 27.5 px; D - A < 0 works the same way.
    for (d, a) in [(1.0, 0.0), (0.5, 1.5)] {
        let o = PsfOptions {
            object_diopters: d,
            accommodation_diopters: a,
            ..opts(Method::Geometric)
        };
        let c = compute_psf(&e, &o, grid).unwrap();
        assert_normalised(&c.psf);
        let want = 4e-3 * (d - a).abs() * ARCMIN_PER_RAD / grid.arcmin_per_px;
        let got = half_plateau_width(&c.psf);
        eprintln!(
            "blur disk D-A={}: {got:.2} px, expected {want:.2} px",
            d - a
        );
        assert!((got - want).abs() < 1.0);
    }
}

#[test]
fn wave_and_geometric_agree_for_large_defocus() {
    let e = eye(
        vec![
            0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.05, 0.0, 0.0, 0.0, 0.0, 0.03,
        ],
        3.0,
        550.0,
    );
    for (d, size) in [(2.0, 63), (3.0, 81)] {
        let grid = Grid::new(size, 0.5).unwrap();
        let w = compute_psf(
            &e,
            &PsfOptions {
                object_diopters: d,
                ..opts(Method::Wave)
            },
            grid,
        )
        .unwrap();
        let g = compute_psf(
            &e,
            &PsfOptions {
                object_diopters: d,
                ..opts(Method::Geometric)
            },
            grid,
        )
        .unwrap();
        for f in [0.5, 0.8] {
            let (a, b) = (
                encircled_energy_radius(&w.psf, f).unwrap(),
                encircled_energy_radius(&g.psf, f).unwrap(),
            );
            let rel = (a - b).abs() / b;
            eprintln!(
                "{d} D: EE{:.0} wave {a:.3} geometric {b:.3} arcmin ({:.2} %)",
                f * 100.0,
                rel * 100.0
            );
            assert!(rel < 0.05);
        }
    }
}

fn peak(p: &Psf) -> (usize, usize) {
    let (i, _) = p
        .data()
        .iter()
        .enumerate()
        .fold((0, f64::MIN), |b, (i, &v)| if v > b.1 { (i, v) } else { b });
    (i / p.size(), i % p.size())
}

#[test]
fn tilt_moves_the_point_toward_the_subjects_left_and_up() {
    // W = 2 c x / R (ANSI j = 2) with c = 0.5 um, R = 1.5 mm: slope 0.6667 mrad = 2.292 arcmin.
    // The subject sees the point at +x (examiner's right = subject's LEFT): lower column.
    let grid = Grid::new(31, 0.5).unwrap();
    let c = grid.size / 2; // 15
    let shift = 2.0 * 0.5 / 1.5 * 1e-3 * ARCMIN_PER_RAD / grid.arcmin_per_px; // 4.584 px
    for method in [Method::Wave, Method::Geometric] {
        let o = PsfOptions {
            keep_tilt: true,
            ..opts(method)
        };
        let x = compute_psf(&eye(vec![0.0, 0.0, 0.5], 3.0, 550.0), &o, grid).unwrap();
        assert_eq!(
            peak(&x.psf),
            (15, 10),
            "{method:?}: x tilt peak pixel (row, col)"
        );
        let (r, col) = centroid(&x.psf);
        assert!(
            (col - (c as f64 - shift)).abs() < 0.1 && (r - c as f64).abs() < 0.05,
            "{method:?} {r} {col}"
        );
        // W = 2 c y / R (j = 1): perceived at +y (up): lower row.
        let y = compute_psf(&eye(vec![0.0, 0.5], 3.0, 550.0), &o, grid).unwrap();
        assert_eq!(
            peak(&y.psf),
            (10, 15),
            "{method:?}: y tilt peak pixel (row, col)"
        );
        // Without --keep-tilt the point stays centred.
        let no = compute_psf(&eye(vec![0.0, 0.5, 0.5], 3.0, 550.0), &opts(method), grid).unwrap();
        assert_eq!(peak(&no.psf), (15, 15));
    }
}

#[test]
fn vertical_coma_flares_upward_in_the_image() {
    // c(3,-1) = 0.3 um at R = 2 mm. Rays land at -grad W: the pupil centre (the head of the
    // comet) at +2 c sqrt8 / R in ANSI y (image row below centre), the rim up to -7 c sqrt8 / R
    // (rows above); the centroid is at -c sqrt8 / R = -1.459 arcmin = 2.92 px above centre.
    let e = eye(vec![0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.3], 4.0, 550.0);
    // A window wide enough that the flare's diffraction stays inside it.
    let grid = Grid::new(81, 0.5).unwrap();
    let c = 40.0;
    let unit = 0.3 * 8f64.sqrt() / 2.0 * 1e-3 * ARCMIN_PER_RAD / grid.arcmin_per_px;
    let mut centroids = vec![];
    for method in [Method::Wave, Method::Geometric] {
        let p = compute_psf(&e, &opts(method), grid).unwrap().psf;
        let (r, col) = centroid(&p);
        eprintln!(
            "coma {method:?}: centroid row {r:.2} col {col:.2}, peak {:?}",
            peak(&p)
        );
        assert!(
            (r - (c - unit)).abs() < 0.15,
            "{method:?}: centroid row {r}, want {}",
            c - unit
        );
        assert!((col - c).abs() < 0.05);
        // The brightest part (the head) lies below the centre, the flare above it.
        let (pr, pc) = peak(&p);
        assert!(pr > 40 && pc == 40, "{method:?}: peak {pr},{pc}");
        let skew: f64 = p
            .data()
            .iter()
            .enumerate()
            .map(|(i, v)| v * ((i / p.size()) as f64 - r).powi(3))
            .sum();
        assert!(
            skew < 0.0,
            "{method:?}: the tail must point up (negative row skew)"
        );
        centroids.push(r);
    }
    assert!((centroids[0] - centroids[1]).abs() < 0.2);
}

#[test]
fn strehl_follows_marechal_for_small_rms() {
    // Spherical aberration 0.02 um RMS and some coma at 550 nm: sigma = 0.0283 um.
    let e = eye(
        vec![
            0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.02, 0.0, 0.0, 0.0, 0.0, 0.02,
        ],
        3.0,
        550.0,
    );
    let grid = Grid::new(31, 0.25).unwrap();
    let c = compute_psf(&e, &opts(Method::Wave), grid).unwrap();
    assert_normalised(&c.psf);
    let sigma = c.rms_um;
    assert!((sigma - 0.02f64.hypot(0.02)).abs() < 1e-12);
    let marechal = (-(2.0 * std::f64::consts::PI * sigma / 0.55).powi(2)).exp();
    let (s, sc) = (c.strehl.unwrap(), c.strehl_center);
    eprintln!("Marechal {marechal:.4}: Strehl {s:.4}, centre Strehl {sc:.4}");
    assert!((s - marechal).abs() < 0.01 && (sc - marechal).abs() < 0.01);
    // The peak of an aberrated PSF can move off centre: never below the centre figure.
    assert!(s >= sc - 1e-9);
}

#[test]
fn best_focus_shift_between_450_and_650_nm_matches_the_chromatic_eye() {
    let e = eye(vec![], 3.0, 550.0);
    let grid = Grid::new(15, 0.25).unwrap();
    let depths: Vec<f64> = (0..=60).map(|i| -1.5 + 0.05 * i as f64).collect();
    let mut best = vec![];
    for lambda in [450.0, 650.0] {
        let o = PsfOptions {
            wavelength_nm: Some(lambda),
            ..opts(Method::Wave)
        };
        let engine = PsfEngine::new(&e, &o, grid, &depths).unwrap();
        let peaks: Vec<f64> = engine
            .stack(&depths)
            .unwrap()
            .iter()
            .map(|ch| ch[0].psf.at(7, 7))
            .collect();
        let i = (1..peaks.len() - 1)
            .max_by(|&a, &b| peaks[a].total_cmp(&peaks[b]))
            .unwrap();
        let (a, b, c) = (peaks[i - 1], peaks[i], peaks[i + 1]);
        best.push(depths[i] + 0.05 * 0.5 * (a - c) / (a - 2.0 * b + c));
    }
    let got = best[0] - best[1];
    let want = chromatic_eye_rx_d(650.0) - chromatic_eye_rx_d(450.0);
    eprintln!(
        "best focus 450 nm at {:.4} D, 650 nm at {:.4} D: shift {got:.4} D, formula {want:.4} D",
        best[0], best[1]
    );
    assert!((got - want).abs() < 0.01);
}

#[test]
fn a_stack_is_the_same_as_single_psfs_and_reuses_one_method() {
    let e = eye(vec![0.0, 0.0, 0.0, 0.1, 0.3, 0.0, 0.0, 0.1], 5.0, 550.0);
    let grid = Grid::new(31, 1.0).unwrap();
    let depths = depth_planes(0.0, 0.5, None, 5.0).unwrap();
    // dD = 1 arcmin / 5 mm = 0.05818 D: planes 0, 0.058, ..., 0.524.
    assert_eq!(depths.len(), 10);
    assert!((depths[1] - (std::f64::consts::PI / 10800.0) / 5e-3).abs() < 1e-12);
    for method in [Method::Wave, Method::Geometric] {
        let engine = PsfEngine::new(&e, &opts(method), grid, &depths).unwrap();
        let stack = engine.stack(&depths).unwrap();
        let o = PsfOptions {
            object_diopters: depths[7],
            ..opts(method)
        };
        let one = PsfEngine::new(&e, &o, grid, &depths)
            .unwrap()
            .compute(0, depths[7], false)
            .unwrap();
        assert_eq!(stack[7][0].psf, one.psf);
        stack.iter().for_each(|p| assert_normalised(&p[0].psf));
    }
}

#[test]
fn rgb_triple_carries_chromatic_defocus() {
    // An eye in focus at 549.1 nm (its measurement wavelength): blue blurs more than red.
    let e = eye(vec![], 4.0, 549.1);
    let grid = Grid::new(31, 0.5).unwrap();
    let rgb = optics::psf::compute_rgb(&e, &opts(Method::Auto), grid).unwrap();
    assert_eq!(
        rgb.each_ref().map(|c| c.wavelength_nm),
        [611.3, 549.1, 464.3]
    );
    assert!((rgb[1].strehl_center - 1.0).abs() < 1e-9);
    // 4 mm: blue is 0.64 D myopic, red 0.30 D hyperopic relative to green.
    let ee = |c: &optics::psf::ComputedPsf| encircled_energy_radius(&c.psf, 0.5).unwrap();
    assert!(ee(&rgb[2]) > ee(&rgb[0]) && ee(&rgb[0]) > ee(&rgb[1]));
    // Blue focuses in front of the retina (more myopic: negative vergence offset).
    assert!(rgb[2].vergence_d < 0.0 && rgb[0].vergence_d > 0.0);
}

#[test]
fn absurd_requests_are_refused() {
    let e = eye(vec![0.0, 0.0, 0.0, 0.0, 0.3], 5.0, 550.0);
    assert!(Grid::new(64, 0.5).is_err());
    assert!(Grid::new(2047, 0.5).is_err());
    assert!(Grid::new(31, 0.0).is_err());
    assert!(Grid::new(31, f64::NAN).is_err());
    let grid = Grid::new(31, 0.5).unwrap();
    let bad = [
        PsfOptions {
            pupil_mm: Some(6.0),
            ..PsfOptions::default()
        },
        PsfOptions {
            pupil_mm: Some(0.0),
            ..PsfOptions::default()
        },
        PsfOptions {
            pupil_mm: Some(f64::INFINITY),
            ..PsfOptions::default()
        },
        PsfOptions {
            wavelength_nm: Some(300.0),
            ..PsfOptions::default()
        },
        PsfOptions {
            wavelength_nm: Some(800.0),
            ..PsfOptions::default()
        },
        PsfOptions {
            object_diopters: f64::NAN,
            ..PsfOptions::default()
        },
        PsfOptions {
            stiles_crawford: Some(-0.1),
            ..PsfOptions::default()
        },
    ];
    for o in bad {
        assert!(compute_psf(&e, &o, grid).is_err(), "{o:?}");
    }
    let steep = eye(vec![0.0, 0.0, 0.0, 0.0, 300.0], 8.0, 550.0);
    let r = compute_psf(
        &steep,
        &PsfOptions {
            method: Method::Wave,
            ..PsfOptions::default()
        },
        grid,
    );
    assert!(matches!(r, Err(ComputeError::Undersampled { .. })), "{r:?}");
    // auto falls back to rays for the same eye.
    let a = compute_psf(
        &steep,
        &PsfOptions {
            rays: 10_000,
            ..PsfOptions::default()
        },
        Grid::new(31, 60.0).unwrap(),
    )
    .unwrap();
    assert_eq!(a.method, MethodUsed::Geometric);
}

#[test]
fn stiles_crawford_narrows_the_blur_of_a_defocused_eye() {
    let e = eye(vec![], 6.0, 550.0);
    let grid = Grid::new(81, 0.5).unwrap();
    let base = PsfOptions {
        object_diopters: 1.5,
        ..opts(Method::Geometric)
    };
    let plain = compute_psf(&e, &base, grid).unwrap();
    let sc = compute_psf(
        &e,
        &PsfOptions {
            stiles_crawford: Some(0.05),
            ..base.clone()
        },
        grid,
    )
    .unwrap();
    let (a, b) = (
        encircled_energy_radius(&plain.psf, 0.5).unwrap(),
        encircled_energy_radius(&sc.psf, 0.5).unwrap(),
    );
    assert!(b < 0.95 * a, "{b} vs {a}");
    let w = compute_psf(
        &e,
        &PsfOptions {
            method: Method::Wave,
            ..base
        },
        grid,
    )
    .unwrap();
    assert_normalised(&w.psf);
}

#[test]
fn diffraction_limited_mtf_matches_the_analytic_curve() {
    // 3 mm, 550 nm: cutoff p / lambda = 95.2 cycles/degree; pixel Nyquist at 0.2 arcmin = 150.
    let e = eye(vec![], 3.0, 550.0);
    let grid = Grid::new(201, 0.2).unwrap();
    let c = compute_psf(&e, &opts(Method::Wave), grid).unwrap();
    let cutoff = 3e-3 / 550e-9 * std::f64::consts::PI / 180.0;
    let mut worst: f64 = 0.0;
    for p in radial_mtf(&c.psf) {
        let v = (p.cycles_per_degree / cutoff).min(1.0);
        let want = 2.0 / std::f64::consts::PI * (v.acos() - v * (1.0 - v * v).sqrt());
        if p.cycles_per_degree < 0.9 * cutoff {
            worst = worst.max((p.mtf - want).abs());
        }
    }
    eprintln!("diffraction-limited MTF: worst error {worst:.4} below 0.9 cutoff");
    assert!(worst < 0.03);
}
