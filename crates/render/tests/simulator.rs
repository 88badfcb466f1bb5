//! The one simulator: settings checked and resolved once, PSFs cached by optical state,
//! progress and cancellation.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Mutex;

use optics::psf::Method;
use render::simulator::options::{MAX_PLANES, MONO_WAVELENGTH_NM};
use render::simulator::{Cancel, Silent};
use render::{
    Accommodation, DepthMap, LinearImage, Phase, SimulateError, SimulateOptions, Simulator,
    Spectrum,
};

/// Cheap PSFs: geometric, few rays.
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

/// A small textured picture with depth ramping from `far_d` to `near_d` across its columns.
fn picture(far_d: f32, near_d: f32) -> (LinearImage, DepthMap) {
    let (w, h) = (48, 32);
    let rgb: Vec<f32> = (0..w * h * 3)
        .map(|i| ((i * 7919) % 101) as f32 / 100.0)
        .collect();
    let image = LinearImage::from_interleaved(w, h, 2.0, &rgb).unwrap();
    let d = (0..w * h)
        .map(|i| far_d + (near_d - far_d) * (i % w) as f32 / (w - 1) as f32)
        .collect();
    (image, DepthMap::from_diopters(w, h, d).unwrap())
}

#[test]
fn ten_frames_with_one_simulator_compute_each_plane_psf_once() {
    let sim = Simulator::new(&eye("normal"), &quick()).unwrap();
    let (image, depth) = picture(0.0, 1.0);
    let first = sim.render(&image, &depth, &Silent).unwrap();
    let planes = first.planes_d.len();
    assert!(planes > 10, "{planes}");
    // Colour: three PSFs per plane.
    assert_eq!(first.psfs_computed, 3 * planes);
    for _ in 0..9 {
        let again = sim.render(&image, &depth, &Silent).unwrap();
        assert_eq!(again.psfs_computed, 0);
        assert_eq!(again.planes_reused, planes);
        assert_eq!(again.image, first.image, "the cache changes nothing");
    }
    assert_eq!(sim.psfs_computed(), 3 * planes);
}

#[test]
fn pictures_with_different_depth_ranges_share_their_planes() {
    let sim = Simulator::new(&eye("myopia"), &quick()).unwrap();
    let (image, depth) = picture(0.0, 1.0);
    let a = sim.render(&image, &depth, &Silent).unwrap();
    let (image, depth) = picture(0.5, 1.5);
    let b = sim.render(&image, &depth, &Silent).unwrap();
    // The planes from 0.5 to 1 D are on the same grid (multiples of the spacing).
    let shared = b.planes_d.iter().filter(|d| a.planes_d.contains(d)).count();
    assert!(shared > 5, "{shared}");
    assert_eq!(b.planes_reused, shared);
    assert_eq!(b.psfs_computed, 3 * (b.planes_d.len() - shared));
}

#[test]
fn progress_hears_of_every_plane_then_every_layer() {
    let sim = Simulator::new(&eye("normal"), &quick()).unwrap();
    let (image, depth) = picture(0.0, 0.6);
    let seen: Mutex<Vec<(Phase, usize, usize)>> = Mutex::new(Vec::new());
    let progress =
        |p: Phase, done: usize, total: usize| seen.lock().unwrap().push((p, done, total));
    let out = sim.render(&image, &depth, &progress).unwrap();
    let seen = seen.into_inner().unwrap();
    let planes = out.planes_d.len();
    let last_psf = seen.iter().rposition(|s| s.0 == Phase::Psfs).unwrap();
    let first_layer = seen.iter().position(|s| s.0 == Phase::Layers).unwrap();
    assert!(last_psf < first_layer, "PSFs first");
    assert_eq!(seen[last_psf], (Phase::Psfs, planes, planes));
    assert_eq!(
        seen.last().unwrap().1,
        seen.last().unwrap().2,
        "layers finished"
    );
}

#[test]
fn a_cancelled_simulation_stops_and_says_so() {
    let sim = Simulator::new(&eye("normal"), &quick()).unwrap();
    let (image, depth) = picture(0.0, 1.0);
    let flag = AtomicBool::new(false);
    // Cancelled while the PSFs are computed, from the progress callback itself.
    let stop_after_psfs = Cancel {
        inner: |p: Phase, _: usize, _: usize| {
            if p == Phase::Psfs {
                flag.store(true, Ordering::Relaxed)
            }
        },
        flag: &flag,
    };
    let err = sim.render(&image, &depth, &stop_after_psfs).unwrap_err();
    assert_eq!(err, SimulateError::Cancelled);
    // The simulator still works afterwards.
    flag.store(false, Ordering::Relaxed);
    let quiet = Cancel {
        inner: Silent,
        flag: &flag,
    };
    assert!(sim.render(&image, &depth, &quiet).is_ok());
}

#[test]
fn bad_settings_name_their_field_and_value() {
    let kc = eye("keratoconus");
    let field_of = |opts: SimulateOptions| match Simulator::new(&kc, &opts).unwrap_err() {
        SimulateError::Setting { field, value, .. } => (field, value),
        SimulateError::PupilTooLarge { requested_mm, .. } => ("pupil_mm (measured)", requested_mm),
        other => panic!("{other}"),
    };
    let with = |f: &dyn Fn(&mut SimulateOptions)| {
        let mut o = quick();
        f(&mut o);
        o
    };
    assert_eq!(
        field_of(with(&|o| o.pupil_mm = Some(12.0))),
        ("pupil_mm", 12.0)
    );
    assert_eq!(
        field_of(with(&|o| o.pupil_mm = Some(6.0))),
        ("pupil_mm (measured)", 6.0)
    );
    assert_eq!(
        field_of(with(&|o| o.spacing_d = Some(0.0))),
        ("spacing_D", 0.0)
    );
    assert_eq!(
        field_of(with(&|o| o.spacing_d = Some(-1.0))),
        ("spacing_D", -1.0)
    );
    assert_eq!(
        field_of(with(&|o| o.spectrum = Spectrum::Mono(300.0))),
        ("wavelength_nm", 300.0)
    );
    let fixate = |distance_m, age_years| Accommodation::Fixate {
        distance_m,
        age_years,
    };
    assert_eq!(
        field_of(with(&|o| o.accommodation = fixate(0.001, None))),
        ("fixate_m", 0.001)
    );
    assert_eq!(
        field_of(with(&|o| o.accommodation = fixate(1.0, Some(200.0)))),
        ("age", 200.0)
    );
    let msg = Simulator::new(&kc, &with(&|o| o.pupil_mm = Some(12.0)))
        .unwrap_err()
        .to_string();
    assert!(msg.starts_with("pupil_mm = 12 is out of range"), "{msg}");
}

#[test]
fn more_planes_than_the_limit_is_an_error_naming_the_spacing() {
    let sim = Simulator::new(
        &eye("normal"),
        &SimulateOptions {
            spacing_d: Some(0.001),
            ..quick()
        },
    )
    .unwrap();
    let (image, depth) = picture(0.0, 5.0);
    match sim.render(&image, &depth, &Silent).unwrap_err() {
        SimulateError::TooManyPlanes { planes, .. } => assert!(planes > MAX_PLANES),
        other => panic!("{other}"),
    }
}

#[test]
fn a_preset_measured_in_blue_renders_in_colour_with_each_primarys_focus_shift() {
    let sim = Simulator::new(&eye("keratoconus"), &SimulateOptions::default()).unwrap();
    let o = sim.optics();
    assert_eq!(o.measured_wavelength_nm, 470.0);
    let nm: Vec<f64> = o.channels.iter().map(|c| c.wavelength_nm).collect();
    assert_eq!(nm, optics::psf::chromatic::RGB_WAVELENGTHS_NM);
    for c in &o.channels {
        let want = optics::psf::chromatic::refraction_shift_d(c.wavelength_nm, 470.0);
        assert_eq!(c.focus_shift_d, want);
    }
    // Red focuses about 0.9 D less myopic than the 470 nm measurement.
    assert!((o.channels[0].focus_shift_d - 0.88).abs() < 0.01);
    // One channel: 555 nm unless asked.
    let mono = Simulator::new(
        &eye("keratoconus"),
        &SimulateOptions {
            spectrum: Spectrum::Mono(MONO_WAVELENGTH_NM),
            ..SimulateOptions::default()
        },
    )
    .unwrap();
    assert_eq!(mono.optics().channels.len(), 1);
    assert_eq!(mono.optics().channels[0].wavelength_nm, 555.0);
}

#[test]
fn a_fixating_myope_accommodates_for_its_refraction() {
    // The -2 D myope measured at 555 nm reads at 40 cm with A = 0.5 D (its far point is 50 cm).
    let opts = |age_years| SimulateOptions {
        accommodation: Accommodation::Fixate {
            distance_m: 0.4,
            age_years,
        },
        ..quick()
    };
    let sim = Simulator::new(&eye("myopia"), &opts(Some(30.0))).unwrap();
    assert!((sim.optics().accommodation_d - 0.5).abs() < 1e-9);
    // Without an age the default amplitude (a 20-year-old's) is assumed, and said.
    let sim = Simulator::new(&eye("myopia"), &opts(None)).unwrap();
    assert!((sim.optics().accommodation_d - 0.5).abs() < 1e-9);
    assert!(sim.optics().accommodation_from.contains("20 assumed"));
    // A presbyope of 60 (amplitude 0.5 D) emmetrope cannot focus 40 cm fully.
    let sim = Simulator::new(&eye("ideal"), &opts(Some(60.0))).unwrap();
    assert!((sim.optics().accommodation_d - 0.5).abs() < 1e-9);
}

#[test]
fn a_depth_nearer_than_a_centimetre_names_its_pixel() {
    let sim = Simulator::new(&eye("normal"), &quick()).unwrap();
    let (image, _) = picture(0.0, 1.0);
    let mut d = vec![1.0f32; 48 * 32];
    d[48 * 3 + 5] = 150.0;
    let depth = DepthMap::from_diopters(48, 32, d).unwrap();
    match sim.render(&image, &depth, &Silent).unwrap_err() {
        SimulateError::TooNear { row, col, .. } => assert_eq!((row, col), (3, 5)),
        other => panic!("{other}"),
    }
}

/// Regression (halo doubling traced rays it threw away): near planes of the normal eye at
/// 1.25 arcmin per pixel have wave PSFs brighter than the halo floor at their border, and
/// doubling their windows would need the geometric method, so they keep their wave windows.
/// Each is computed once: the geometric PSF of the doubled window, which used to be traced,
/// splatted and discarded, is no longer computed at all.
#[test]
fn halo_doubling_computes_no_geometric_psf_it_would_throw_away() {
    let opts = SimulateOptions {
        spectrum: Spectrum::Mono(MONO_WAVELENGTH_NM),
        ..SimulateOptions::default()
    };
    let sim = Simulator::new(&eye("normal"), &opts).unwrap();
    // 1.25 arcmin per pixel, depth from 2.9 to 3.0 D: four planes, all of them doubled
    // for their halo on the ground-plane scene of the benchmarks.
    let w = 8;
    let image = LinearImage::from_interleaved(w, 1, 1.25, &vec![0.5; 3 * w]).unwrap();
    let d = (0..w)
        .map(|i| 2.9 + 0.1 * i as f32 / (w - 1) as f32)
        .collect();
    let depth = DepthMap::from_diopters(w, 1, d).unwrap();
    let out = sim.render(&image, &depth, &Silent).unwrap();
    let planes = out.planes_d.len();
    assert!(planes >= 2, "{:?}", out.planes_d);
    assert!(
        out.methods
            .iter()
            .all(|m| *m == optics::psf::MethodUsed::Wave),
        "{:?}",
        out.methods
    );
    assert_eq!(out.psfs_computed, planes, "sizes {:?}", out.psf_sizes);
}
