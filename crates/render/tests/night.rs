//! Straylight through the simulator, measured as the issue asks: one lit pixel on black,
//! 801 x 801 pixels of 6 arcmin, the source 1000 m away; the profile `L(theta) / E` against
//! the CIE equation and the straylight parameter, and the light kept.

use optics::straylight::Straylight;
use render::simulator::Silent;
use render::{DepthMap, LinearImage, SimulateOptions, Simulator, Spectrum, StraylightChoice};

const SIDE: usize = 801;
const ARCMIN: f64 = 6.0;

/// The render of one lit pixel (value 1, so `E = a^2` with `a` the pixel's side in rad).
fn point_source(model: Option<Straylight>) -> Vec<f32> {
    let eye = optics::presets::preset("ideal").unwrap().eye();
    let options = SimulateOptions {
        spectrum: Spectrum::Mono(555.0),
        straylight: model.map_or(StraylightChoice::Off, StraylightChoice::Model),
        ..SimulateOptions::default()
    };
    let sim = Simulator::new(&eye, &options).unwrap();
    let mut grey = vec![0.0f32; SIDE * SIDE];
    grey[SIDE / 2 * SIDE + SIDE / 2] = 1.0;
    let image = LinearImage::new(SIDE, SIDE, ARCMIN, [grey.clone(), grey.clone(), grey]).unwrap();
    let depth = DepthMap::uniform(SIDE, SIDE, 1e-3).unwrap();
    sim.render(&image, &depth, &Silent)
        .unwrap()
        .image
        .channel(1)
        .to_vec()
}

/// `L(theta) / E` (sr^-1), the mean over the pixels of the ring at `theta_deg` (one pixel
/// wide), as a user would measure it: value over `a^2`.
fn profile(img: &[f32], theta_deg: f64) -> f64 {
    let a = (ARCMIN / 60.0_f64).to_radians();
    let c = (SIDE / 2) as f64;
    let r_px = theta_deg * 60.0 / ARCMIN;
    let (mut sum, mut n) = (0.0, 0);
    for (i, &v) in img.iter().enumerate() {
        let (x, y) = ((i % SIDE) as f64 - c, (i / SIDE) as f64 - c);
        if (x.hypot(y) - r_px).abs() < 0.5 {
            sum += v as f64;
            n += 1;
        }
    }
    sum / n as f64 / (a * a)
}

/// The light of the model's wide part beyond the frame, as seen from its centre: what the
/// picture cannot hold.
fn beyond_frame(model: &Straylight) -> f64 {
    let half = SIDE as f64 / 2.0 * ARCMIN / 60.0;
    // The wide part is smooth beyond the frame (10 degrees and more from the source).
    let step: f64 = 0.05;
    let a = step.to_radians();
    let mut lost = 0.0;
    let n = (half / step).ceil() as isize * 3;
    for j in -n..=n {
        for i in -n..=n {
            let (x, y) = (i as f64 * step, j as f64 * step);
            if x.abs() <= half && y.abs() <= half {
                continue;
            }
            let t = x.hypot(y);
            lost += model.psf_sr(t) * a * a * t.to_radians().sin() / t.to_radians();
        }
    }
    lost
}

#[test]
fn cie_profile_matches_the_equation_from_1_to_30_degrees_at_25_and_70() {
    for age in [25.0, 70.0] {
        let model = Straylight::cie(age, 0.5).unwrap();
        let img = point_source(Some(model));
        for theta in [1.0, 3.0, 10.0, 30.0] {
            let got = profile(&img, theta);
            let want = model.formula_sr(theta);
            let err = got / want - 1.0;
            eprintln!(
                "age {age} theta {theta}: {got:.5} vs CIE {want:.5} ({:+.1} %)",
                100.0 * err
            );
            assert!(
                err.abs() < 0.10,
                "age {age} at {theta} deg: {got} vs {want}"
            );
        }
    }
}

#[test]
fn straylight_parameter_holds_theta_squared_psf_over_the_meters_range() {
    for log_s in [1.0, 1.5] {
        let model = Straylight::log_s(log_s).unwrap();
        let img = point_source(Some(model));
        let s = 10f64.powf(log_s);
        for theta in [1.0, 2.0, 5.0, 10.0, 20.0, 30.0] {
            let got = theta * theta * profile(&img, theta);
            eprintln!("log s {log_s} theta {theta}: theta^2 PSF = {got:.3} vs {s:.3}");
            assert!(
                (got / s - 1.0).abs() < 0.10,
                "log s {log_s} at {theta}: {got} vs {s}"
            );
        }
    }
}

#[test]
fn light_is_conserved_to_one_percent_counting_what_leaves_the_frame() {
    let bare: f64 = point_source(None).iter().map(|&v| v as f64).sum();
    assert!((bare - 1.0).abs() < 1e-3, "{bare}");
    for model in [
        Straylight::cie(25.0, 0.5).unwrap(),
        Straylight::cie(70.0, 0.5).unwrap(),
        Straylight::log_s(1.0).unwrap(),
        Straylight::log_s(1.5).unwrap(),
    ] {
        let total: f64 = point_source(Some(model)).iter().map(|&v| v as f64).sum();
        let lost = beyond_frame(&model);
        eprintln!(
            "{}: in frame {total:.4}, beyond {lost:.4}, scattered {:.4}",
            model.describe(),
            model.scattered_fraction()
        );
        assert!(
            (total + lost - 1.0).abs() < 0.01,
            "{}: {total} + {lost}",
            model.describe()
        );
    }
}

/// A lamp (one lit pixel of 10^4) at 20 m before a dim wall at 40 m, 1 arcmin per pixel,
/// seen by the post-LASIK eye at `pupil_mm`, with every layer at full resolution or not.
fn lamp(pupil_mm: f64, exact: bool) -> (Vec<f32>, usize) {
    let eye = optics::presets::preset("post-lasik").unwrap().eye();
    let options = SimulateOptions {
        spectrum: Spectrum::Mono(555.0),
        pupil_mm: Some(pupil_mm),
        straylight: StraylightChoice::Off,
        exact,
        ..SimulateOptions::default()
    };
    let sim = Simulator::new(&eye, &options).unwrap();
    let side = 241;
    let c = side / 2 * side + side / 2;
    let mut grey = vec![1e-3f32; side * side];
    grey[c] = 1e4;
    // The lamp's post stands at 20 m too: a column below it, so that the lamp's layer is
    // more than one pixel and its edges are matted against the wall.
    let mut d = vec![1.0 / 40.0f32; side * side];
    for y in side / 2..side {
        d[y * side + side / 2] = 1.0 / 20.0;
        d[y * side + side / 2 + 1] = 1.0 / 20.0;
    }
    let image = LinearImage::new(side, side, 1.0, [grey.clone(), grey.clone(), grey]).unwrap();
    let depth = DepthMap::from_diopters(side, side, d).unwrap();
    let seen = sim.render(&image, &depth, &Silent).unwrap();
    (seen.image.channel(1).to_vec(), side)
}

/// Mean of the rings of `img` (side `side`, source at the centre) at each whole radius.
fn rings(img: &[f32], side: usize) -> Vec<f64> {
    let c = (side / 2) as f64;
    let n = side / 2;
    let (mut sum, mut count) = (vec![0.0; n], vec![0usize; n]);
    for (i, &v) in img.iter().enumerate() {
        let r = ((i % side) as f64 - c).hypot((i / side) as f64 - c).round() as usize;
        if r < n {
            sum[r] += v as f64;
            count[r] += 1;
        }
    }
    sum.iter().zip(&count).map(|(s, &k)| s / k as f64).collect()
}

#[test]
fn a_lamps_halo_survives_to_1e4_of_its_peak_in_reduced_layers() {
    for pupil in [3.0, 6.0] {
        let (fast, side) = lamp(pupil, false);
        let (exact, _) = lamp(pupil, true);
        let (pf, pe) = (rings(&fast, side), rings(&exact, side));
        let peak = pe.iter().cloned().fold(0.0, f64::max);
        // The wall's own light (1e-3 around) is far below; compare where the halo is.
        let mut checked = 0;
        for (r, (f, e)) in pf.iter().zip(&pe).enumerate() {
            if *e > 1e-4 * peak {
                checked += 1;
                assert!(
                    (f / e - 1.0).abs() < 0.05,
                    "{pupil} mm, r {r}: {f} vs {e} (peak {peak})"
                );
            }
        }
        eprintln!("{pupil} mm: peak {peak:.3}, {checked} radii above 1e-4 of it agree to 5 %");
        assert!(checked > 5);
    }
}

#[test]
fn a_6mm_night_pupil_spreads_more_halo_than_the_3mm_day_pupil() {
    let light_beyond = |img: &[f32], side: usize, r_px: f64| -> f64 {
        let c = (side / 2) as f64;
        img.iter()
            .enumerate()
            .filter(|(i, _)| ((i % side) as f64 - c).hypot((i / side) as f64 - c) > r_px)
            .map(|(_, &v)| v as f64 - 1e-3)
            .sum()
    };
    let (day, side) = lamp(3.0, false);
    let (night, _) = lamp(6.0, false);
    let (d, n) = (
        light_beyond(&day, side, 10.0),
        light_beyond(&night, side, 10.0),
    );
    eprintln!("lamp light beyond 10 arcmin: 3 mm {d:.1}, 6 mm {n:.1} of 1e4");
    assert!(n > 2.0 * d, "{n} vs {d}");
}

#[test]
fn the_psf_window_holds_everything_above_1e4_of_the_peak() {
    // A window that cut a halo would show it at its border.
    for (name, pupil) in [("post-lasik", 3.0), ("normal", 6.0), ("keratoconus", 5.0)] {
        let eye = optics::presets::preset(name).unwrap().eye();
        let options = SimulateOptions {
            pupil_mm: Some(pupil),
            spectrum: Spectrum::Mono(555.0),
            straylight: StraylightChoice::Off,
            ..SimulateOptions::default()
        };
        let sim = Simulator::new(&eye, &options).unwrap();
        // Planes from 50 m to 1.3 m: the in-focus ones, whose rings are the sharpest.
        let d: Vec<f32> = (0..64).map(|i| 0.02 + 0.012 * i as f32).collect();
        let depth = DepthMap::from_diopters(8, 8, d).unwrap();
        let (planes, _) = sim.depth_planes(&depth, 1.0).unwrap();
        let mut worst: f64 = 0.0;
        for plane in &planes {
            let psfs: Vec<&optics::Psf> = match &plane.psf {
                render::PlanePsf::Mono(p) => vec![p],
                render::PlanePsf::Rgb(p) => p.iter().collect(),
            };
            for p in psfs {
                let n = p.size();
                let peak = p.data().iter().cloned().fold(0.0, f64::max);
                let border = (0..n)
                    .flat_map(|i| [p.at(0, i), p.at(n - 1, i), p.at(i, 0), p.at(i, n - 1)])
                    .fold(0.0, f64::max);
                worst = worst.max(border / peak);
            }
        }
        eprintln!(
            "{name} at {pupil} mm: border / peak at most {worst:.2e} over {} planes",
            planes.len()
        );
        assert!(
            worst <= render::simulator::HALO_FLOOR,
            "{name} {pupil} mm: {worst}"
        );
    }
}

#[test]
fn starbursts_keep_the_light_and_streak_a_point() {
    let render = |starburst: bool| {
        let eye = optics::presets::preset("normal").unwrap().eye();
        let options = SimulateOptions {
            spectrum: Spectrum::Mono(555.0),
            straylight: StraylightChoice::Off,
            starburst,
            ..SimulateOptions::default()
        };
        let sim = Simulator::new(&eye, &options).unwrap();
        let side = 241;
        let mut grey = vec![0.0f32; side * side];
        grey[side / 2 * side + side / 2] = 1.0;
        let image = LinearImage::new(side, side, 1.0, [grey.clone(), grey.clone(), grey]).unwrap();
        let depth = DepthMap::uniform(side, side, 1e-3).unwrap();
        let seen = sim.render(&image, &depth, &Silent).unwrap();
        (seen.image.channel(1).to_vec(), side)
    };
    let (plain, side) = render(false);
    let (burst, _) = render(true);
    let sum = |v: &[f32]| v.iter().map(|&x| x as f64).sum::<f64>();
    assert!(
        (sum(&burst) / sum(&plain) - 1.0).abs() < 0.01,
        "{} vs {}",
        sum(&burst),
        sum(&plain)
    );
    // Around a ring 40 arcmin out the streaks make the light vary with the angle.
    let c = (side / 2) as f64;
    let ring: Vec<f64> = burst
        .iter()
        .enumerate()
        .filter(|(i, _)| (((i % side) as f64 - c).hypot((i / side) as f64 - c) - 40.0).abs() < 0.5)
        .map(|(_, &v)| v as f64)
        .collect();
    let (lo, hi) = ring
        .iter()
        .fold((f64::MAX, 0.0f64), |(l, h), &v| (l.min(v), h.max(v)));
    let plain_ring: f64 = plain
        .iter()
        .enumerate()
        .filter(|(i, _)| (((i % side) as f64 - c).hypot((i / side) as f64 - c) - 40.0).abs() < 0.5)
        .map(|(_, &v)| v as f64)
        .sum();
    eprintln!("ring at 40 arcmin: min {lo:.3e} max {hi:.3e}; without starburst its sum is {plain_ring:.3e}");
    assert!(hi > 3.0 * lo && ring.iter().sum::<f64>() > 10.0 * plain_ring);
}
