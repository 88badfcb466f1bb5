use super::*;
use crate::psf::fourier::{max_slope_mrad, FourierEngine, Layout, MAX_FFT};
use crate::psf::Psf;

/// The fine-grid reference with `q` samples a pixel (odd) on the same period and pupil
/// samples as a Nyquist engine of period `period`: its midpoint sums converge to the exact
/// pixel integrals as `q` grows.
fn fine_grid(w: &Wavefront, grid: Grid, q: usize, period: usize) -> FourierEngine {
    let lambda = w.wavelength_nm();
    let fine = grid.mrad_per_px() / q as f64;
    let n = period * q;
    let dx_mm = lambda * 1e-3 / (n as f64 * fine);
    let layout = Layout {
        n,
        q,
        fine_mrad: fine,
        dx_mm,
        half: (0.5 * w.pupil_diameter_mm() / dx_mm + 0.5).ceil() as usize,
    };
    let mut planner = FftPlanner::new();
    FourierEngine::with_layout(
        w,
        w.pupil_diameter_mm(),
        lambda,
        0.0,
        grid,
        layout,
        &mut planner,
    )
}

fn eye(pupil_mm: f64, lambda_nm: f64) -> Wavefront {
    // Coma, astigmatism, trefoil and spherical aberration: no symmetry to hide a flipped axis.
    let mut c = vec![0.0; 15];
    c[3] = 0.08;
    c[5] = -0.11;
    c[6] = 0.05;
    c[7] = 0.09;
    c[12] = 0.06;
    Wavefront::new(c, pupil_mm, lambda_nm).unwrap()
}

fn max_diff(a: &Psf, b: &Psf) -> f64 {
    a.data()
        .iter()
        .zip(b.data())
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

fn peak(p: &Psf) -> f64 {
    p.data().iter().cloned().fold(0.0, f64::max)
}

/// How far the fine grid with each of `qs` samples a pixel (on the same period and pupil
/// samples) is from the Nyquist engine at vergence `v`, as fractions of the peak.
fn fine_grid_errors(w: &Wavefront, grid: Grid, v: f64, qs: &[usize]) -> Vec<f64> {
    let fast = NyquistEngine::new(w, w.wavelength_nm(), 0.0, grid, &[v], MAX_FFT).unwrap();
    let period = fast.layout().period_px;
    let nyq = fast.compute(v, false).unwrap().psf;
    qs.iter()
        .map(|&q| {
            let slow = fine_grid(w, grid, q, period).compute(v, false).unwrap().psf;
            max_diff(&nyq, &slow) / peak(&nyq)
        })
        .collect()
}

#[test]
fn pixel_integrals_equal_the_fine_grid_reference_as_its_samples_grow() {
    let w = eye(5.0, 550.0);
    let grid = Grid::new(21, 1.0).unwrap();
    for v in [0.0, 0.6] {
        // The reference's error falls as q grows; the Nyquist engine is the limit.
        let errs = fine_grid_errors(&w, grid, v, &[9, 27, 81]);
        assert!(errs[0] > errs[1] && errs[1] > errs[2], "{errs:?}");
        assert!(errs[2] < 2e-4, "V = {v}: {errs:?}");
    }
}

#[test]
fn the_same_period_gives_the_same_light_as_the_fine_grid() {
    // Energy outside the window is a property of the physics, not of the sampling.
    let w = eye(6.0, 600.0);
    let grid = Grid::new(31, 0.75).unwrap();
    let v = 1.2;
    let fast = NyquistEngine::new(&w, 600.0, 0.0, grid, &[v], MAX_FFT).unwrap();
    let a = fast.compute(v, true).unwrap();
    let slow = fine_grid(&w, grid, 45, fast.layout().period_px)
        .compute(v, true)
        .unwrap();
    let (la, lb) = (
        a.psf.energy_outside_window(),
        slow.psf.energy_outside_window(),
    );
    assert!((la - lb).abs() < 1e-4, "{la} vs {lb}");
    let (sa, sb) = (a.strehl.unwrap(), slow.strehl.unwrap());
    // The peaks are refined to 1/64 of each grid's own step, so they agree to that.
    assert!((sa - sb).abs() < 1e-5 * sb, "{sa} vs {sb}");
    assert!((a.strehl_center - slow.strehl_center).abs() < 1e-9);
}

#[test]
fn an_image_offset_is_the_negative_frequency() {
    // Pure tilt dW/dx > 0 sends the light to theta_x > 0, which is image column offset < 0
    // (docs/optics.md section 2); likewise dW/dy > 0 to rows above the centre.
    let mut c = vec![0.0; 3];
    c[2] = 1.0; // Z(1, 1): W = 2 c x / R
    let w = Wavefront::new(c, 4.0, 550.0).unwrap();
    let grid = Grid::new(41, 1.0).unwrap();
    let e = NyquistEngine::new(&w, 550.0, 0.0, grid, &[0.0], MAX_FFT).unwrap();
    let p = e.compute(0.0, false).unwrap().psf;
    let (mut best, mut at) = (0.0, (0, 0));
    for r in 0..41 {
        for col in 0..41 {
            if p.at(r, col) > best {
                best = p.at(r, col);
                at = (r, col);
            }
        }
    }
    // 2 c / R = 1 mrad = 3.44 arcmin: column 20 - 3.
    assert_eq!(at, (20, 17), "{at:?}");
}

#[test]
fn a_whole_period_holds_all_the_light_through_the_pupil() {
    // A diffraction-limited pupil whose window is most of the period: Parseval through both
    // transforms and the fold.
    let w = Wavefront::flat(3.0, 550.0).unwrap();
    let grid = Grid::new(101, 0.2).unwrap();
    let e = NyquistEngine::new(&w, 550.0, 0.0, grid, &[0.0], MAX_FFT).unwrap();
    let out = e.compute(0.0, true).unwrap();
    // The Airy pattern's light beyond 10 arcmin of a 3 mm pupil: about 2 lambda / (pi^2 p
    // theta) = 1.3 %; the hard edge's diffraction past the period adds a little.
    let lost = out.psf.energy_outside_window();
    assert!(lost > 0.004 && lost < 0.03, "{lost}");
    assert!((out.strehl.unwrap() - 1.0).abs() < 1e-3, "{:?}", out.strehl);
}

#[test]
fn layouts_sample_the_intensity_at_its_nyquist_rate_with_small_factors() {
    let grid = Grid::new(65, 1.25).unwrap();
    for (p, l) in [(6.0, 464.3), (6.0, 611.3), (3.0, 555.0), (8.0, 400.0)] {
        let a = NyquistLayout::new(&grid, p, l, 4.0);
        assert!(a.n >= 2 * a.side() - 1, "{a:?}");
        assert_eq!(a.n, a.q * a.period_px);
        assert!(a.period_px >= 67);
        assert_eq!(next_smooth(a.n), Some(a.n));
        assert_eq!(a.n % 2, 0);
        // Not more than the next sample a pixel beyond the bound.
        let s = grid.mrad_per_px();
        assert!((a.q as f64) < 2.0 * p * s / l * 1e3 + 2.0, "{a:?}");
    }
    assert_eq!(NyquistLayout::new(&grid, 6.0, 1e300, 0.0).n, usize::MAX);
    assert!(NyquistLayout::new(&grid, 6.0, 550.0, 1e300).n > MAX_FFT);
    assert!(NyquistLayout::new(&grid, 1e-300, 550.0, 0.0).n > MAX_FFT);
}

#[test]
fn the_slope_bound_keeps_the_phase_step_under_pi() {
    let w = eye(7.0, 500.0);
    let grid = Grid::new(25, 1.0).unwrap();
    let v = [3.0];
    let e = NyquistEngine::new(&w, 500.0, 0.0, grid, &v, MAX_FFT).unwrap();
    let out = e.compute(3.0, false).unwrap();
    assert!(out.max_phase_step_rad < std::f64::consts::PI / SLOPE_MARGIN + 0.2);
    let slope = max_slope_mrad(&w, &v);
    assert!(e.layout().period_px as f64 * grid.mrad_per_px() >= 2.0 * SLOPE_MARGIN * slope);
}

#[test]
fn the_fine_grid_differences_on_the_presets_are_its_own_midpoint_error() {
    // The normal eye at 0.5 D in green, where the default fine grid (q = 13) differs most
    // from the Nyquist engine: its difference shrinks as 1 / q^2 when q grows.
    let eye = crate::presets::preset("normal").unwrap().eye();
    let w = eye
        .wavefront
        .without_tilt()
        .with_wavelength_nm(549.1)
        .unwrap();
    let grid = Grid::new(21, 1.25).unwrap();
    let v = 0.5;
    let errs = fine_grid_errors(&w, grid, v, &[13, 39, 117]);
    println!("fine grid q = 13, 39, 117 against Nyquist: {errs:?}");
    // Tripling q divides a midpoint rule's error by about 9.
    assert!(
        errs[0] / errs[1] > 6.0 && errs[1] / errs[2] > 6.0,
        "{errs:?}"
    );
    assert!(errs[2] < 1e-4, "{errs:?}");
}
