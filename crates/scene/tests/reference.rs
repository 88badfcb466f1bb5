//! The reference renderer against physics: a flat scene seen through an aberrated eye is the
//! flat image convolved with the geometric PSF, and a tilt moves the image the way
//! `docs/optics.md` section 2 says.

use optics::Wavefront;
use scene::{rasterize, render_reference, ReferenceSettings, Scene, View, DEFAULT_WHITE_CD_M2};
use std::path::Path;

/// Fine pixels per output pixel for the expected image, so that splatting the PSF adds no
/// blur worth speaking of.
const FINE: usize = 4;

fn flat_scene(distance_m: f64, width: usize, height: usize, fov_deg: f64) -> Scene {
    let text = format!(
        r#"
        [view]
        fov_deg = {fov_deg}
        width = {width}
        height = {height}
        [[object]]
        shape = "plane"
        distance_m = {distance_m}
        texture = {{ type = "noise", scale_m = 0.0015, seed = 4, octaves = 2, colors = [[0.1, 0.2, 0.9], [0.9, 0.7, 0.1]] }}
        "#
    );
    scene::parse(
        &text,
        "test.toml",
        "flat",
        Path::new("."),
        DEFAULT_WHITE_CD_M2,
    )
    .unwrap()
}

/// The flat image convolved with the geometric PSF at `D = 1 / distance`, computed from the
/// formula of section 2 alone: the DPSF is the distribution of `-grad W(x) + x D` (ANSI, mrad),
/// a point is perceived at minus that, and image columns are ANSI `-x`, rows ANSI `-y`.
fn convolved_with_geometric_psf(scene: &Scene, w: &Wavefront, distance_m: f64) -> Vec<f32> {
    let view = scene.view;
    let p_mrad = view.tan_per_px() * 1e3;
    let fine_p_mrad = p_mrad / FINE as f64;
    // The kernel on the fine grid, from a dense square grid of pupil points.
    const GRID: usize = 160;
    let r = w.pupil_radius_mm();
    let mut offsets = Vec::new();
    let mut eval = w.evaluator();
    for i in 0..GRID {
        for j in 0..GRID {
            let x = r * (2.0 * (j as f64 + 0.5) / GRID as f64 - 1.0);
            let y = r * (2.0 * (i as f64 + 0.5) / GRID as f64 - 1.0);
            if x * x + y * y > r * r {
                continue;
            }
            let (_, gx, gy) = eval.value_and_gradient(x, y);
            let dpsf = [-gx + x / distance_m, -gy + y / distance_m];
            let perceived = [-dpsf[0], -dpsf[1]];
            // Image column = -x, row = -y.
            offsets.push([-perceived[1] / fine_p_mrad, -perceived[0] / fine_p_mrad]);
        }
    }
    let reach = offsets
        .iter()
        .flat_map(|o| [o[0].abs(), o[1].abs()])
        .fold(0.0, f64::max)
        .ceil() as usize
        + 2;
    let ks = 2 * reach + 1;
    let mut kernel = vec![0.0f64; ks * ks];
    for o in &offsets {
        let (fr, fc) = (o[0] + reach as f64, o[1] + reach as f64);
        let (r0, c0) = (fr.floor(), fc.floor());
        let (ar, ac) = (fr - r0, fc - c0);
        let (r0, c0) = (r0 as usize, c0 as usize);
        kernel[r0 * ks + c0] += (1.0 - ar) * (1.0 - ac);
        kernel[r0 * ks + c0 + 1] += (1.0 - ar) * ac;
        kernel[(r0 + 1) * ks + c0] += ar * (1.0 - ac);
        kernel[(r0 + 1) * ks + c0 + 1] += ar * ac;
    }
    let total: f64 = kernel.iter().sum();
    kernel.iter_mut().for_each(|k| *k /= total);

    // The flat image on the fine grid, with a margin for the kernel's reach.
    let margin = reach.div_ceil(FINE) + 1;
    let (fw, fh) = (
        (view.width + 2 * margin) * FINE,
        (view.height + 2 * margin) * FINE,
    );
    let mut fine = scene.clone();
    fine.supersample = 1;
    fine.view = View {
        width: fw,
        height: fh,
        fov_deg: 2.0 * (0.5 * fw as f64 * fine_p_mrad * 1e-3).atan().to_degrees(),
    };
    let s = rasterize(&fine).rgb;
    let mut out = vec![0.0f32; view.width * view.height * 3];
    for row in 0..view.height {
        for col in 0..view.width {
            let mut sum = [0.0f64; 3];
            for a in 0..FINE {
                for b in 0..FINE {
                    let (fr, fc) = ((row + margin) * FINE + a, (col + margin) * FINE + b);
                    for i in 0..ks {
                        for j in 0..ks {
                            let k = kernel[i * ks + j];
                            if k == 0.0 {
                                continue;
                            }
                            let (sr, sc) = (fr + reach - i, fc + reach - j);
                            for ch in 0..3 {
                                sum[ch] += k * s[(sr * fw + sc) * 3 + ch] as f64;
                            }
                        }
                    }
                }
            }
            for ch in 0..3 {
                out[(row * view.width + col) * 3 + ch] = (sum[ch] / (FINE * FINE) as f64) as f32;
            }
        }
    }
    out
}

#[test]
fn a_flat_scene_seen_by_an_aberrated_eye_is_the_image_convolved_with_the_geometric_psf() {
    // 1 D of defocus at 1 m with coma and astigmatism: an asymmetric PSF, so a sign error in
    // either axis would show.
    let distance_m = 1.0;
    let scene = flat_scene(distance_m, 40, 30, 1.4);
    let mut c = vec![0.0; 10];
    c[5] = 0.15; // astigmatism c(2, 2)
    c[7] = 0.35; // vertical coma c(3, -1)
    c[8] = -0.25; // horizontal coma c(3, 1)
    let w = Wavefront::new(c, 4.0, 550.0).unwrap();
    let got = render_reference(&scene, &w, &ReferenceSettings::default());
    let want = convolved_with_geometric_psf(&scene, &w, distance_m);
    let psnr = scene::compare::psnr_db(&got, &want);
    let worst = got
        .iter()
        .zip(&want)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0f32, f32::max);
    eprintln!("reference vs convolution: PSNR {psnr:.1} dB, worst pixel {worst:.4}");
    assert!(
        psnr > 40.0 && worst < 0.03,
        "PSNR {psnr:.1} dB, worst {worst}"
    );
    // Against the same image convolved with the PSF turned the wrong way, it must disagree.
    let flipped = Wavefront::new(
        w.coefficients_um()
            .iter()
            .enumerate()
            .map(|(j, c)| if j == 7 || j == 8 { -c } else { *c })
            .collect(),
        4.0,
        550.0,
    )
    .unwrap();
    let wrong = convolved_with_geometric_psf(&scene, &flipped, distance_m);
    let wrong_psnr = scene::compare::psnr_db(&got, &wrong);
    eprintln!("against the PSF with coma flipped: PSNR {wrong_psnr:.1} dB");
    assert!(wrong_psnr < psnr - 6.0);
}

#[test]
fn a_positive_x_tilt_moves_a_point_to_the_subjects_left() {
    // W = a x seen through a kept tilt: a straight-ahead point is perceived at +a (ANSI), the
    // examiner's right, which is the subject's left: smaller image columns. c(1,1) = 2 rho
    // cos(theta) c, so dW/dx = 2 c / R mrad.
    let text = r#"
        [view]
        fov_deg = 1.0
        width = 41
        height = 41
        [[object]]
        distance_m = 1000.0
        size_m = [1.5, 1.5]
        color = [1, 1, 1]
    "#;
    let scene = scene::parse(text, "dot.toml", "dot", Path::new("."), DEFAULT_WHITE_CD_M2).unwrap();
    let (c, radius_mm) = (1.0, 1.0);
    let w = Wavefront::new(vec![0.0, 0.0, c], 2.0 * radius_mm, 550.0).unwrap();
    let a_mrad = 2.0 * c / radius_mm;
    let settings = ReferenceSettings {
        remove_tilt: false,
        ..ReferenceSettings::default()
    };
    let img = render_reference(&scene, &w, &settings);
    let centroid = |img: &[f32]| -> (f64, f64) {
        let (mut sx, mut sy, mut s) = (0.0, 0.0, 0.0);
        for r in 0..41 {
            for k in 0..41 {
                let v = img[(r * 41 + k) * 3] as f64;
                sx += v * (k as f64 + 0.5);
                sy += v * (r as f64 + 0.5);
                s += v;
            }
        }
        (sx / s, sy / s)
    };
    let straight = centroid(&render_reference(&scene, &w, &ReferenceSettings::default()));
    let (col, row) = centroid(&img);
    let shift_px = a_mrad * 1e-3 / scene.view.tan_per_px();
    assert!(shift_px > 3.0, "test needs a visible shift, got {shift_px}");
    assert!(
        (col - (straight.0 - shift_px)).abs() < 0.05,
        "column {col}, want {}",
        straight.0 - shift_px
    );
    assert!((row - straight.1).abs() < 0.05);
}

#[test]
fn an_eye_focused_at_the_plane_sees_it_sharp() {
    // A myope whose far point is the plane: c(2,0) = -R^2 M / (4 sqrt 3) with M = -1 D.
    let scene = flat_scene(1.0, 24, 18, 1.0);
    let r: f64 = 2.0;
    let c4 = r * r * 1.0 / (4.0 * 3f64.sqrt());
    let w = Wavefront::new(vec![0.0, 0.0, 0.0, 0.0, c4], 2.0 * r, 550.0).unwrap();
    let got = render_reference(&scene, &w, &ReferenceSettings::default());
    let sharp = rasterize(&scene).rgb;
    assert!(scene::compare::psnr_db(&got, &sharp) > 45.0);
}
