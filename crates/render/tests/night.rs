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
    let step = 0.05;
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
            eprintln!("age {age} theta {theta}: {got:.5} vs CIE {want:.5} ({:+.1} %)", 100.0 * err);
            assert!(err.abs() < 0.10, "age {age} at {theta} deg: {got} vs {want}");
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
            assert!((got / s - 1.0).abs() < 0.10, "log s {log_s} at {theta}: {got} vs {s}");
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
        assert!((total + lost - 1.0).abs() < 0.01, "{}: {total} + {lost}", model.describe());
    }
}
