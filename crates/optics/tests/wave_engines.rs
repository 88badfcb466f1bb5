//! The Nyquist engine against the fine-grid engine it replaced, on every preset eye, in
//! colour, at planes from far to near: the same PSFs to a small fraction of their peak.
//!
//! The fine grid sums `q x q` midpoint samples a pixel (q = 13 at these settings), which is
//! itself an approximation of the pixel integral the Nyquist engine computes exactly; the
//! bound below is what that midpoint rule leaves, and `nyquist_tests.rs` shows the fine grid
//! converging to the Nyquist engine as its `q` grows (error falling as `1 / q^2`).

use optics::psf::{Grid, Method, PsfEngine, PsfOptions, WaveEngine};

/// Largest difference allowed, as a fraction of the PSF's peak: the fine grid's own midpoint
/// error at q = 13 (measured up to 7.5e-3, normal eye at 0.5 D in green; with q tripled
/// twice on the same samples it falls to 6.1e-4 and 6.7e-5, `nyquist_tests.rs`).
const AGREEMENT: f64 = 1e-2;
/// Output pixel (arcmin): the ground-plane benchmark's sampling.
const ARCMIN_PER_PX: f64 = 1.25;
/// Window side (pixels): holds the blur of the planes below for a 6 mm pupil.
const SIZE: usize = 61;
/// Object vergences (diopters): infinity, 2 m, 1 m, 50 cm.
const PLANES_D: [f64; 4] = [0.0, 0.5, 1.0, 2.0];

#[test]
fn nyquist_psfs_equal_the_fine_grid_psfs_on_every_preset() {
    let grid = Grid::new(SIZE, ARCMIN_PER_PX).unwrap();
    let mut worst: f64 = 0.0;
    for name in optics::presets::preset_names() {
        let eye = optics::presets::preset(name).unwrap().eye();
        let opts = |wave_engine| PsfOptions {
            method: Method::Wave,
            wave_engine,
            ..PsfOptions::default()
        };
        let (Ok(fast), Ok(slow)) = (
            PsfEngine::rgb(&eye, &opts(WaveEngine::Nyquist), grid, &PLANES_D),
            PsfEngine::rgb(&eye, &opts(WaveEngine::FineGrid), grid, &PLANES_D),
        ) else {
            // Too aberrated for the wave method at this window: both refuse alike.
            assert!(PsfEngine::rgb(&eye, &opts(WaveEngine::FineGrid), grid, &PLANES_D).is_err());
            continue;
        };
        for &d in &PLANES_D {
            for c in 0..3 {
                let a = fast.compute(c, d, false).unwrap().psf;
                let b = slow.compute(c, d, false).unwrap().psf;
                let peak = b.data().iter().cloned().fold(0.0, f64::max);
                let diff = a
                    .data()
                    .iter()
                    .zip(b.data())
                    .map(|(x, y)| (x - y).abs())
                    .fold(0.0, f64::max)
                    / peak;
                println!("{name} {d} D channel {c}: {diff:.2e} of the peak");
                worst = worst.max(diff);
                assert!(diff < AGREEMENT, "{name} at {d} D, channel {c}: {diff:.2e}");
                let lost = (a.energy_outside_window() - b.energy_outside_window()).abs();
                assert!(
                    lost < 1e-3,
                    "{name} at {d} D: light outside differs by {lost}"
                );
            }
        }
    }
    println!("worst: {worst:.2e} of the peak");
}

/// Regression (halo doubling traced rays it threw away): the simulator asks
/// `PsfEngine::method_for` whether a doubled window would turn geometric before building it,
/// so that answer must be the method the engine then uses, wave and geometric alike.
#[test]
fn method_for_names_the_method_the_engine_uses() {
    let mut seen = Vec::new();
    for name in ["ideal", "normal", "keratoconus"] {
        let eye = optics::presets::preset(name).unwrap().eye();
        for size in [31, 61, 201, 401] {
            let grid = Grid::new(size, ARCMIN_PER_PX).unwrap();
            for rgb in [false, true] {
                let opts = PsfOptions::default();
                let planned = PsfEngine::method_for(&eye, &opts, grid, &PLANES_D, rgb).unwrap();
                let built = PsfEngine::sharing_rays(&eye, &opts, grid, &PLANES_D, rgb, None)
                    .unwrap()
                    .method();
                assert_eq!(planned, built, "{name}, {size} px, rgb {rgb}");
                if !seen.contains(&built) {
                    seen.push(built);
                }
            }
        }
    }
    assert_eq!(seen.len(), 2, "both methods exercised: {seen:?}");
}

/// `PsfEngine::psf` (what the renderer calls) is `compute`'s PSF, bit for bit, by either
/// method.
#[test]
fn the_psf_alone_is_the_computed_psf() {
    let eye = optics::presets::preset("keratoconus").unwrap().eye();
    let grid = Grid::new(SIZE, ARCMIN_PER_PX).unwrap();
    for method in [Method::Wave, Method::Geometric] {
        let opts = PsfOptions {
            method,
            rays: 1 << 16,
            ..PsfOptions::default()
        };
        let e = PsfEngine::rgb(&eye, &opts, grid, &PLANES_D).unwrap();
        for c in 0..3 {
            let full = e.compute(c, 1.0, false).unwrap();
            assert!(full.strehl_center.is_finite());
            assert_eq!(e.psf(c, 1.0).unwrap(), full.psf, "{method:?} channel {c}");
        }
    }
}
