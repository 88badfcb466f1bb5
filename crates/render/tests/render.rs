//! The render against physics and against obvious references: flat scenes, seams, occlusion.

mod common;

use common::*;
use render::{
    default_spacing_d, plan_planes, render, DepthMap, DepthPlane, LinearImage, PlanePsf,
    RenderSettings,
};

const PUPIL_MM: f64 = 6.0;
const ARCMIN: f64 = 1.0;

fn quiet(_: usize, _: usize) {}

fn textured(w: usize, h: usize, seed: u64) -> LinearImage {
    let channels = [0, 1, 2].map(|c| pseudo_random(w * h, seed + c));
    LinearImage::new(w, h, ARCMIN, channels).unwrap()
}

fn max_dev_from(img: &LinearImage, rgb: [f32; 3]) -> f64 {
    (0..3)
        .flat_map(|c| {
            img.channel(c)
                .iter()
                .map(move |&v| ((v - rgb[c]) / rgb[c]).abs() as f64)
        })
        .fold(0.0, f64::max)
}

fn coverage_range(cov: &[Vec<f32>; 3]) -> (f32, f32) {
    cov.iter()
        .flatten()
        .fold((f32::MAX, f32::MIN), |(lo, hi), &v| (lo.min(v), hi.max(v)))
}

/// A flat scene renders to the image convolved with the PSF of exactly its depth, for a small
/// kernel (direct convolution) and a wide one (FFT).
#[test]
fn flat_scene_equals_the_image_convolved_with_its_psf() {
    let (w, h) = (90, 70);
    let img = textured(w, h, 11);
    for (d, a) in [(2.0, 1.9), (2.0, 0.5)] {
        let depth = DepthMap::uniform(w, h, d as f32).unwrap();
        let planes_d = plan_planes(&depth, default_spacing_d(PUPIL_MM));
        assert_eq!(planes_d, vec![d]);
        let planes = defocus_planes(&planes_d, PUPIL_MM, a, ARCMIN);
        let PlanePsf::Mono(psf) = &planes[0].psf else {
            unreachable!()
        };
        let out = render(&img, &depth, &planes, &RenderSettings::default(), &quiet).unwrap();
        let r = psf.center();
        let mut worst: f64 = 0.0;
        for c in 0..3 {
            for row in r..h - r {
                for col in r..w - r {
                    let want = convolve_at(img.channel(c), w, h, psf, row, col);
                    let got = out.image.channel(c)[row * w + col] as f64;
                    worst = worst.max((got - want).abs());
                }
            }
        }
        eprintln!("flat scene, PSF {} px: max error {worst:.2e}", psf.size());
        assert!(worst < 1e-4, "kernel {} px: {worst}", psf.size());
        // The frame's edges are extended, not darkened: the edge-replicated reference holds there too.
        let edge = convolve_at(img.channel(1), w, h, psf, 0, 0);
        assert!((out.image.channel(1)[0] as f64 - edge).abs() < 1e-4);
    }
}

/// Depth running down the image from 0 D to 2 D (41 planes at 6 mm), eye focused at 1 D so
/// blur grows both ways: a uniform plane stays uniform, edges included, before and after
/// normalisation.
#[test]
fn tilted_uniform_plane_has_no_seams() {
    let (w, h) = (120, 160);
    let rgb = [0.6f32, 0.3, 0.1];
    let img = LinearImage::uniform(w, h, ARCMIN, rgb).unwrap();
    let depth: Vec<f32> = (0..w * h)
        .map(|i| 2.0 * (i / w) as f32 / (h - 1) as f32)
        .collect();
    let depth = DepthMap::from_diopters(w, h, depth).unwrap();
    let planes_d = plan_planes(&depth, default_spacing_d(PUPIL_MM));
    assert!(planes_d.len() >= 10, "{}", planes_d.len());
    for rgb_psf in [false, true] {
        let planes: Vec<DepthPlane> = planes_d
            .iter()
            .map(|&d| {
                let mono = defocus_disk(PUPIL_MM, d, 1.0, ARCMIN);
                let psf = if rgb_psf {
                    // Chromatic defocus: red focused 0.4 D nearer, blue 0.6 D farther.
                    PlanePsf::Rgb(Box::new([
                        defocus_disk(PUPIL_MM, d, 1.4, ARCMIN),
                        mono,
                        defocus_disk(PUPIL_MM, d, 0.4, ARCMIN),
                    ]))
                } else {
                    PlanePsf::Mono(mono)
                };
                DepthPlane { diopters: d, psf }
            })
            .collect();
        let out = render(&img, &depth, &planes, &RenderSettings::default(), &quiet).unwrap();
        let dev = max_dev_from(&out.image, rgb);
        let (lo, hi) = coverage_range(&out.coverage);
        eprintln!(
            "tilted plane, {} planes, rgb {rgb_psf}: colour dev {dev:.2e}, coverage {lo:.5}..{hi:.5}",
            planes.len()
        );
        assert!(dev < 0.005, "{dev}");
        // Before normalisation the coverage wobbles where neighbouring planes' PSFs differ
        // most (near focus, sub-pixel disks against 3-pixel ones); normalisation removes it.
        // The plane's layers add (no occluding edge), so the wobble goes both ways (measured
        // 0.960..1.032, 0.972..1.042 in colour; 0.965..1.01 when each layer was put "over" the
        // ones behind it).
        assert!(lo > 0.95 && hi < 1.05, "{lo} {hi}");
    }
}

/// Renders with identity PSFs on planes `spacing` apart and checks the image comes back.
fn assert_identity_render_gives_back(
    img: &LinearImage,
    depth: &DepthMap,
    spacing: f64,
    what: &str,
) {
    let planes: Vec<DepthPlane> = plan_planes(depth, spacing)
        .into_iter()
        .map(|d| DepthPlane {
            diopters: d,
            psf: PlanePsf::Mono(optics::Psf::delta(1, ARCMIN).unwrap()),
        })
        .collect();
    let out = render(img, depth, &planes, &RenderSettings::default(), &quiet).unwrap();
    for c in 0..3 {
        for (a, b) in out.image.channel(c).iter().zip(img.channel(c)) {
            assert!((a - b).abs() < 1e-5, "{what}: {a} {b}");
        }
    }
}

/// With identity PSFs the layers must add back up to the input exactly, whatever the depth
/// (occlusions, slopes, holes in layers).
#[test]
fn identity_psfs_give_back_the_image() {
    let (w, h) = (64, 48);
    let img = textured(w, h, 5);
    let depth: Vec<f32> = pseudo_random(w * h, 9).iter().map(|v| 3.0 * v).collect();
    let depth = DepthMap::from_diopters(w, h, depth).unwrap();
    assert_identity_render_gives_back(&img, &depth, 0.1, "random depth");
}

/// `progress(done, total)` comes once per non-empty layer, in order, with the same total:
/// planes that no pixel uses are not counted, and batches of layers in flight keep the order.
#[test]
fn progress_is_reported_once_per_non_empty_layer() {
    let (w, h) = (48, 32);
    let img = textured(w, h, 3);
    let depth: Vec<f32> = pseudo_random(w * h, 4).iter().map(|v| 2.0 * v).collect();
    let depth = DepthMap::from_diopters(w, h, depth).unwrap();
    // Two planes beyond every depth: nothing is assigned to them.
    let mut planes_d = plan_planes(&depth, 0.25);
    planes_d.extend([4.0, 5.0]);
    let planes = defocus_planes(&planes_d, PUPIL_MM, 0.0, ARCMIN);
    for in_flight in [1, 3, 0] {
        let calls = std::sync::Mutex::new(Vec::new());
        let settings = RenderSettings {
            layers_in_flight: in_flight,
            ..RenderSettings::default()
        };
        let record = |done: usize, total: usize| calls.lock().unwrap().push((done, total));
        let out = render(&img, &depth, &planes, &settings, &record).unwrap();
        let calls = calls.into_inner().unwrap();
        let n = out.layers.len();
        assert!(n >= 5 && n < planes.len(), "{n} of {} layers", planes.len());
        let want: Vec<(usize, usize)> = (1..=n).map(|d| (d, n)).collect();
        assert_eq!(calls, want, "{in_flight} in flight");
    }
}

/// Regression: with planes wider apart than an edge's jump, a split edge pixel's near part
/// fell in its far part's layer and replaced it, so the pixel lost its far share. Edge pixels
/// of a textured bar, split or not, must add back up to the image with identity PSFs.
#[test]
fn split_edge_pixels_conserve_colour_whatever_the_plane_spacing() {
    let (w, h) = (48, 32);
    let img = textured(w, h, 11);
    for (bar_d, spacing) in [(0.6f32, 0.3), (2.0, 0.1), (2.0, 0.3)] {
        let depth: Vec<f32> = (0..w * h)
            .map(|i| {
                if (20..30).contains(&(i % w)) {
                    bar_d
                } else {
                    0.5
                }
            })
            .collect();
        let depth = DepthMap::from_diopters(w, h, depth).unwrap();
        let what = format!("bar {bar_d} D, spacing {spacing}");
        assert_identity_render_gives_back(&img, &depth, spacing, &what);
    }
}

/// A bar at 3 D in front of a wall at 0.5 D.
fn bar_scene(w: usize, h: usize, bar: [f32; 3], wall: [f32; 3]) -> (LinearImage, DepthMap) {
    let (x0, x1) = (w / 2 - 10, w / 2 + 10);
    let on_bar = |i: usize| (x0..x1).contains(&(i % w));
    let channels = [0, 1, 2].map(|c| {
        (0..w * h)
            .map(|i| if on_bar(i) { bar[c] } else { wall[c] })
            .collect()
    });
    let depth = (0..w * h)
        .map(|i| if on_bar(i) { 3.0 } else { 0.5 })
        .collect();
    (
        LinearImage::new(w, h, ARCMIN, channels).unwrap(),
        DepthMap::from_diopters(w, h, depth).unwrap(),
    )
}

/// Eye focused on a sharp near bar: the blurred far wall around it keeps its colour and full
/// coverage (no dark halo); without filling the hidden part the coverage would drop.
#[test]
fn sharp_near_bar_leaves_no_dark_halo_on_the_far_wall() {
    let (w, h) = (200, 60);
    let (bar, wall) = ([0.9f32, 0.9, 0.9], [0.2f32, 0.4, 0.6]);
    let (img, depth) = bar_scene(w, h, bar, wall);
    let planes = defocus_planes(&plan_planes(&depth, 0.05), PUPIL_MM, 3.0, ARCMIN);
    assert_eq!(planes.len(), 2);
    let run = |fill_hidden| {
        let s = RenderSettings {
            fill_hidden,
            ..RenderSettings::default()
        };
        render(&img, &depth, &planes, &s, &quiet).unwrap()
    };
    let out = run(true);
    let mut worst: f64 = 0.0;
    for i in 0..w * h {
        if !(w / 2 - 10..w / 2 + 10).contains(&(i % w)) {
            for (c, &v) in wall.iter().enumerate() {
                worst = worst.max(((out.image.channel(c)[i] - v) / v).abs() as f64);
            }
        }
    }
    let (lo, _) = coverage_range(&out.coverage);
    let (lo_unfilled, _) = coverage_range(&run(false).coverage);
    eprintln!(
        "halo: wall colour dev {worst:.2e}, coverage min {lo:.5} (unfilled {lo_unfilled:.3})"
    );
    assert!(worst < 0.005, "{worst}");
    assert!(lo > 0.995, "{lo}");
    assert!(
        lo_unfilled < 0.9,
        "the test must see the halo when filling is off"
    );
}

/// Eye focused on the far wall: the blurred near bar's edge is partly transparent, and the
/// wall's colour (hidden behind the bar in the picture) must show there, as the pupil sees
/// around the bar: out = K*bar_alpha * bar + (1 - K*bar_alpha) * wall.
#[test]
fn blurred_near_bar_shows_the_wall_behind_its_edges() {
    let (w, h) = (200, 60);
    let (bar, wall) = ([0.9f32, 0.1, 0.1], [0.1f32, 0.1, 0.9]);
    let (img, depth) = bar_scene(w, h, bar, wall);
    let planes = defocus_planes(&plan_planes(&depth, 0.05), PUPIL_MM, 0.5, ARCMIN);
    let PlanePsf::Mono(bar_psf) = &planes[1].psf else {
        unreachable!()
    };
    // Full resolution: this checks the occlusion physics; reduction is checked on its own below.
    let full = RenderSettings {
        reduce_tolerance: 0.0,
        ..RenderSettings::default()
    };
    let out = render(&img, &depth, &planes, &full, &quiet).unwrap();
    let bar_mask: Vec<f32> = (0..w * h)
        .map(|i| f32::from((w / 2 - 10..w / 2 + 10).contains(&(i % w))))
        .collect();
    let row = h / 2;
    let mut worst: f64 = 0.0;
    for col in 0..w {
        let a = convolve_at(&bar_mask, w, h, bar_psf, row, col);
        for c in 0..3 {
            let want = a * bar[c] as f64 + (1.0 - a) * wall[c] as f64;
            worst = worst.max((out.image.channel(c)[row * w + col] as f64 - want).abs());
        }
    }
    eprintln!("blurred bar over wall: max error {worst:.2e}");
    assert!(worst < 2e-3, "{worst}");
}

/// Regression: an antialiased edge pixel, part bar and part wall, went whole to the depth of
/// its centre, so part of the bar's colour was blurred as wall (a dark line along the edge) and
/// leaked into the fill behind the bar. Split by matting, the edges equal the blur of the bar's
/// exact fractional coverage, as the pupil sees it.
#[test]
fn antialiased_edge_pixels_are_split_between_bar_and_wall() {
    let (w, h) = (200, 60);
    let (bar, wall) = ([0.05f32, 0.05, 0.3], [0.8f32, 0.7, 0.5]);
    // Coverage of the bar per column: edges at 89.7 and 110.4 (pixel 89 holds 30 %, 110 40 %).
    let cover = |x: usize| (x as f32 + 1.0).min(110.4) - (x as f32).max(89.7);
    let mask: Vec<f32> = (0..w * h).map(|i| cover(i % w).clamp(0.0, 1.0)).collect();
    let channels = [0, 1, 2].map(|c| {
        mask.iter()
            .map(|a| a * bar[c] + (1.0 - a) * wall[c])
            .collect()
    });
    // Each pixel at the depth of its centre: the 30 % pixel is wall, the 40 % pixel bar.
    let depth: Vec<f32> = (0..w * h)
        .map(|i| {
            if (90..111).contains(&(i % w)) {
                3.0
            } else {
                0.5
            }
        })
        .collect();
    let img = LinearImage::new(w, h, ARCMIN, channels).unwrap();
    let depth = DepthMap::from_diopters(w, h, depth).unwrap();
    let planes = defocus_planes(&plan_planes(&depth, 0.05), PUPIL_MM, 0.5, ARCMIN);
    let PlanePsf::Mono(bar_psf) = &planes[1].psf else {
        unreachable!()
    };
    let worst = |matte_edges| {
        let s = RenderSettings {
            reduce_tolerance: 0.0,
            matte_edges,
            ..RenderSettings::default()
        };
        let out = render(&img, &depth, &planes, &s, &quiet).unwrap();
        let row = h / 2;
        let mut worst: f64 = 0.0;
        for col in 0..w {
            let a = convolve_at(&mask, w, h, bar_psf, row, col);
            for c in 0..3 {
                let want = a * bar[c] as f64 + (1.0 - a) * wall[c] as f64;
                worst = worst.max((out.image.channel(c)[row * w + col] as f64 - want).abs());
            }
        }
        worst
    };
    let (split, whole) = (worst(true), worst(false));
    eprintln!("antialiased edges: max error {split:.2e} split, {whole:.2e} whole");
    assert!(split < 2e-3, "{split}");
    assert!(
        whole > 1e-2,
        "the test must see the line when matting is off: {whole}"
    );
}

/// Regression: a near bar whose depth lies between two planes was composited as two partial
/// copies, one over the other, so its blurred silhouette came out too opaque (the wall behind
/// showed through too little). Its edge must equal the blur by the PSF interpolated half way.
#[test]
fn split_near_bar_edge_is_not_doubly_opaque() {
    let (w, h) = (200, 40);
    let (bar, wall) = ([0.9f32, 0.1, 0.1], [0.1f32, 0.1, 0.9]);
    let (img, _) = bar_scene(w, h, bar, wall);
    let dd = 0.1;
    let bar_d = 0.5 + 25.5 * dd;
    let on_bar = |i: usize| (w / 2 - 10..w / 2 + 10).contains(&(i % w));
    let depth: Vec<f32> = (0..w * h)
        .map(|i| if on_bar(i) { bar_d as f32 } else { 0.5 })
        .collect();
    let depth = DepthMap::from_diopters(w, h, depth).unwrap();
    let planes_d = plan_planes(&depth, dd);
    assert_eq!(planes_d.len(), 3, "{planes_d:?}");
    let planes = defocus_planes(&planes_d, PUPIL_MM, 0.5, ARCMIN);
    let full = RenderSettings {
        reduce_tolerance: 0.0,
        ..RenderSettings::default()
    };
    let out = render(&img, &depth, &planes, &full, &quiet).unwrap();
    let psf = |i: usize| match &planes[i].psf {
        PlanePsf::Mono(p) => p.clone(),
        PlanePsf::Rgb(_) => unreachable!(),
    };
    let (k1, k2) = (psf(1), psf(2));
    let mask: Vec<f32> = (0..w * h).map(|i| f32::from(on_bar(i))).collect();
    let row = h / 2;
    let mut worst: f64 = 0.0;
    for col in 0..w {
        let t = (bar_d - planes_d[1]) / (planes_d[2] - planes_d[1]);
        let a = (1.0 - t) * convolve_at(&mask, w, h, &k1, row, col)
            + t * convolve_at(&mask, w, h, &k2, row, col);
        for c in 0..3 {
            let want = a * bar[c] as f64 + (1.0 - a) * wall[c] as f64;
            worst = worst.max((out.image.channel(c)[row * w + col] as f64 - want).abs());
        }
    }
    eprintln!("split bar over wall: max error {worst:.2e}");
    assert!(worst < 2e-3, "{worst}");
}

/// Reduced-resolution convolution of wide layers stays close to full resolution on texture.
#[test]
fn reduced_resolution_stays_close_to_full_resolution() {
    let (w, h) = (120, 120);
    let img = textured(w, h, 21);
    let depth: Vec<f32> = (0..w * h)
        .map(|i| 3.0 * (i / w) as f32 / (h - 1) as f32)
        .collect();
    let depth = DepthMap::from_diopters(w, h, depth).unwrap();
    let planes = defocus_planes(&plan_planes(&depth, 0.1), PUPIL_MM, 0.0, ARCMIN);
    let fast = render(&img, &depth, &planes, &RenderSettings::default(), &quiet).unwrap();
    assert!(
        fast.layers.iter().any(|l| l.reduce.iter().any(|&f| f > 1)),
        "some layer is reduced"
    );
    let full = RenderSettings {
        reduce_tolerance: 0.0,
        ..RenderSettings::default()
    };
    let exact = render(&img, &depth, &planes, &full, &quiet).unwrap();
    let worst = (0..3)
        .flat_map(|c| {
            fast.image
                .channel(c)
                .iter()
                .zip(exact.image.channel(c))
                .map(|(a, b)| (a - b).abs())
        })
        .fold(0.0f32, f32::max);
    eprintln!("reduced vs full resolution: max error {worst:.2e}");
    assert!(worst < 0.02, "{worst}");
}

/// A PSF sampled more finely than the image is resampled by area, so a half-arcmin Gaussian
/// PSF and the same Gaussian at 1 arcmin give the same flat render.
#[test]
fn psf_sampling_is_matched_to_the_image() {
    let (w, h) = (40, 40);
    let img = textured(w, h, 3);
    let depth = DepthMap::uniform(w, h, 1.0).unwrap();
    let plane = |psf| {
        vec![DepthPlane {
            diopters: 1.0,
            psf: PlanePsf::Mono(psf),
        }]
    };
    let fine = render(
        &img,
        &depth,
        &plane(gaussian(6.0, 0.0, 0.0, 0.5)),
        &Default::default(),
        &quiet,
    )
    .unwrap();
    let coarse = render(
        &img,
        &depth,
        &plane(gaussian(3.0, 0.0, 0.0, 1.0)),
        &Default::default(),
        &quiet,
    )
    .unwrap();
    let worst = fine
        .image
        .channel(0)
        .iter()
        .zip(coarse.image.channel(0))
        .map(|(a, b)| (a - b).abs())
        .fold(0.0f32, f32::max);
    assert!(worst < 5e-3, "{worst}");
}

#[test]
fn bad_planes_and_sizes_are_errors() {
    let img = LinearImage::uniform(4, 4, ARCMIN, [0.5; 3]).unwrap();
    let depth = DepthMap::uniform(4, 3, 1.0).unwrap();
    let planes = defocus_planes(&[1.0], PUPIL_MM, 1.0, ARCMIN);
    let err = render(&img, &depth, &planes, &Default::default(), &quiet).unwrap_err();
    assert!(err.to_string().contains("4 x 3"), "{err}");
    let depth = DepthMap::uniform(4, 4, 1.0).unwrap();
    let planes = defocus_planes(&[1.0, 0.5], PUPIL_MM, 1.0, ARCMIN);
    assert!(render(&img, &depth, &planes, &Default::default(), &quiet).is_err());
    assert!(render(
        &img,
        &depth,
        &[] as &[DepthPlane],
        &Default::default(),
        &quiet
    )
    .is_err());
}

/// Regression (the acceptance audit's streaks on steep textured slopes): a slope textured
/// with black and white stripes, depth running down the image over many planes. A continuous
/// surface hides none of its parts, so each pixel's light is spread by the PSF interpolated to
/// its depth and nothing is hidden: the render must equal that sum, done pixel by pixel (the
/// slow, obvious reference), divided by the sum of the PSFs alone. Each plane's layer put
/// "over" the one behind it, with its hidden part filled, drew a line at each plane boundary.
#[test]
fn a_textured_slope_shows_no_line_at_plane_boundaries() {
    let (w, h) = (96, 200);
    let stripes: Vec<f32> = (0..w * h)
        .map(|i| if (i % w) / 6 % 2 == 0 { 1.0 } else { 0.02 })
        .collect();
    let img = LinearImage::new(w, h, ARCMIN, [0, 1, 2].map(|_| stripes.clone())).unwrap();
    let diopters: Vec<f32> = (0..w * h)
        .map(|i| 0.5 + 1.5 * (i / w) as f32 / (h - 1) as f32)
        .collect();
    let depth = DepthMap::from_diopters(w, h, diopters.clone()).unwrap();
    let planes_d = plan_planes(&depth, default_spacing_d(PUPIL_MM));
    assert!(planes_d.len() >= 20, "{}", planes_d.len());
    let planes = defocus_planes(&planes_d, PUPIL_MM, 0.0, ARCMIN);
    let psf = |k: usize| match &planes[k].psf {
        PlanePsf::Mono(p) => p,
        PlanePsf::Rgb(_) => unreachable!(),
    };
    // Pixel p's kernel at offset (dy, dx): its two planes' PSFs weighted linearly in diopters.
    let kernel = |p: usize, dy: isize, dx: isize| {
        let d = diopters[p] as f64;
        let k = planes_d
            .partition_point(|&pd| pd <= d)
            .clamp(1, planes_d.len() - 1)
            - 1;
        let t = ((d - planes_d[k]) / (planes_d[k + 1] - planes_d[k])).clamp(0.0, 1.0);
        let tap = |k: usize| {
            let (q, c) = (psf(k), psf(k).center() as isize);
            let (u, v) = (c + dy, c + dx);
            let inside = (0..q.size() as isize).contains(&u) && (0..q.size() as isize).contains(&v);
            if inside {
                q.at(u as usize, v as usize)
            } else {
                0.0
            }
        };
        (1.0 - t) * tap(k) + t * tap(k + 1)
    };
    let reach = (0..planes.len()).map(|k| psf(k).center()).max().unwrap() as isize;
    // Away from the frame, whose edges the render extends by replication.
    let margin = reach as usize + 1;
    let worst_error = |settings: &RenderSettings| {
        let out = render(&img, &depth, &planes, settings, &quiet).unwrap();
        let g = out.image.channel(1);
        let mut worst: f64 = 0.0;
        for y in margin..h - margin {
            for x in margin..w - margin {
                let (mut light, mut weight) = (0.0, 0.0);
                for sy in y as isize - reach..=y as isize + reach {
                    for sx in x as isize - reach..=x as isize + reach {
                        let p = sy as usize * w + sx as usize;
                        let k = kernel(p, y as isize - sy, x as isize - sx);
                        light += k * stripes[p] as f64;
                        weight += k;
                    }
                }
                worst = worst.max((g[y * w + x] as f64 - light / weight).abs());
            }
        }
        worst
    };
    let exact = RenderSettings {
        reduce_tolerance: 0.0,
        ..RenderSettings::default()
    };
    let added = worst_error(&exact);
    let over = worst_error(&RenderSettings {
        slopes_add: false,
        ..exact.clone()
    });
    eprintln!("textured slope, {} planes, against the pixel-by-pixel sum: max error {added:.2e} (layers over each other: {over:.2e})", planes.len());
    assert!(added < 1e-4, "{added}");
}
