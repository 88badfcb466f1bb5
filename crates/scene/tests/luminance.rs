//! Objects and skies given in cd/m2: resolution against the white, the errors, and the light
//! of small lamps kept through antialiasing (pixel value times pixel solid angle summed over
//! the image is the lamp's luminance times its solid angle).

use scene::luminance::rec709_y;
use scene::{parse, rasterize, Scene, SceneImage, Shape, DEFAULT_WHITE_CD_M2};
use std::path::Path;

fn scene_at(text: &str, white_cd_m2: f64) -> Scene {
    parse(text, "l.toml", "l", Path::new("."), white_cd_m2).unwrap()
}

fn err(text: &str) -> String {
    parse(text, "l.toml", "l", Path::new("."), DEFAULT_WHITE_CD_M2)
        .unwrap_err()
        .to_string()
}

/// Linear RGB of pixel `(col, row)`.
fn px(img: &SceneImage, col: usize, row: usize) -> [f32; 3] {
    let i = 3 * (row * img.width + col);
    [img.rgb[i], img.rgb[i + 1], img.rgb[i + 2]]
}

const LAMP: &str = r#"
    [view]
    width = 8
    height = 8
    supersample = 1
    [[object]]
    name = "lamp"
    distance_m = 10
    size_m = [100, 100]
    color = [1.0, 0.5, 0.25]
    luminance_cd_m2 = 20000
"#;

#[test]
fn a_luminance_is_divided_by_the_white_and_keeps_its_chromaticity() {
    for white in [DEFAULT_WHITE_CD_M2, 1000.0, 0.5] {
        let s = scene_at(LAMP, white);
        assert_eq!(s.white_cd_m2, white);
        assert_eq!(s.objects[0].luminance_cd_m2, Some(20000.0));
        let c = px(&rasterize(&s), 4, 4);
        let want = 20000.0 / white;
        assert!((rec709_y(c) / want - 1.0).abs() < 1e-5, "{c:?} at {white}");
        // Chromaticity: the ratios of the colour given.
        assert!((c[1] / c[0] - 0.5).abs() < 1e-6 && (c[2] / c[0] - 0.25).abs() < 1e-6);
    }
}

#[test]
fn colours_without_a_luminance_stay_relative_to_the_white() {
    let text = LAMP.replace("luminance_cd_m2 = 20000\n", "");
    for white in [DEFAULT_WHITE_CD_M2, 1000.0] {
        let s = scene_at(&text, white);
        assert_eq!(s.objects[0].luminance_cd_m2, None);
        assert_eq!(px(&rasterize(&s), 4, 4), [1.0, 0.5, 0.25]);
    }
}

#[test]
fn the_night_sky_has_its_luminance_and_tint() {
    let text = "[view]\nwidth = 4\nheight = 4\nbackground = [1.0, 0.9, 0.8]\n\
                background_cd_m2 = 0.01\n[[object]]\ndistance_m = 1\nsize_m = [1e-6, 1e-6]\n";
    let s = scene_at(text, DEFAULT_WHITE_CD_M2);
    assert!(
        (rec709_y(s.background) - 1e-4).abs() < 1e-10,
        "{:?}",
        s.background
    );
    assert!((s.background[2] / s.background[0] - 0.8).abs() < 1e-6);
    // Without a tint the sky is white of that luminance.
    let s = scene_at(&text.replace("background = [1.0, 0.9, 0.8]\n", ""), 1.0);
    assert!(s.background.iter().all(|&c| (c - 0.01).abs() < 1e-9));
}

#[test]
fn a_textured_emitter_has_the_luminance_at_its_brightest_colour() {
    let text = LAMP.replace(
        "color = [1.0, 0.5, 0.25]",
        "texture = { type = \"checker\", size_m = 50, colors = [[0.2, 0.2, 0.2], [0.5, 0.5, 0.5]] }",
    );
    let s = scene_at(&text, DEFAULT_WHITE_CD_M2);
    let img = rasterize(&s);
    // The checker's squares meet at the centre: the brighter one is 200, the darker 80.
    let ys: Vec<f64> = [(2, 2), (5, 2)]
        .iter()
        .map(|&(c, r)| rec709_y(px(&img, c, r)))
        .collect();
    let (lo, hi) = (ys[0].min(ys[1]), ys[0].max(ys[1]));
    assert!(
        (hi - 200.0).abs() < 1e-3 && (lo - 80.0).abs() < 1e-3,
        "{ys:?}"
    );
}

#[test]
fn bad_luminances_name_the_file_the_field_and_the_value() {
    let lamp = |v: &str| LAMP.replace("20000", v);
    // As the file gives them, and as the message shows them.
    for (v, shown) in [
        ("-1.0", "got -1"),
        ("nan", "got NaN"),
        ("inf", "got inf"),
        ("-inf", "got -inf"),
        ("2e9", "got 2000000000"),
    ] {
        let e = err(&lamp(v));
        assert!(
            e.starts_with("l.toml: object[0] \"lamp\".luminance_cd_m2: ") && e.contains(shown),
            "{v}: {e}"
        );
    }
    // A black colour has no chromaticity to give the luminance to.
    let e = err(&LAMP.replace("[1.0, 0.5, 0.25]", "[0, 0, 0]"));
    assert!(
        e.contains("\"lamp\".luminance_cd_m2") && e.contains("black"),
        "{e}"
    );
    let sky = |v: &str| {
        format!("[view]\nbackground_cd_m2 = {v}\n[[object]]\ndistance_m = 1\nsize_m = [1, 1]\n")
    };
    let e = err(&sky("-0.01"));
    assert!(
        e.contains("view.background_cd_m2") && e.contains("-0.01"),
        "{e}"
    );
    let e = err(&sky("0.01").replace("[[object]]", "background = [0, 0, 0]\n[[object]]"));
    assert!(
        e.contains("view.background_cd_m2") && e.contains("black"),
        "{e}"
    );
    // A white that no luminance can be divided by.
    for white in [0.0, -100.0, f64::NAN, f64::INFINITY] {
        let e = parse(LAMP, "l.toml", "l", Path::new("."), white).unwrap_err();
        assert!(e.field.contains("white") && e.message.contains(&format!("{white}")));
    }
    // A legal luminance over a tiny white would overflow f32: refused, not infinite.
    let e = parse(LAMP, "l.toml", "l", Path::new("."), 1e-35).unwrap_err();
    assert!(e.field.contains("luminance_cd_m2"), "{e}");
}

#[test]
fn a_disc_takes_its_diameter() {
    let disc = |size: &str| {
        format!(
            "[[object]]\nname = \"globe\"\nshape = \"disc\"\ndistance_m = 5\n{size}color = [1, 1, 1]\n"
        )
    };
    let s = scene_at(&disc("size_m = 0.4\n"), DEFAULT_WHITE_CD_M2);
    assert_eq!(s.objects[0].surface.shape, Shape::Disc { diameter_m: 0.4 });
    assert_eq!(s.objects[0].extent_m, [0.4, 0.4]);
    let e = err(&disc("size_m = [0.4, 0.4]\n"));
    assert!(
        e.contains("\"globe\".size_m") && e.contains("diameter"),
        "{e}"
    );
    let e = err(&disc(""));
    assert!(
        e.contains("\"globe\".size_m") && e.contains("missing"),
        "{e}"
    );
    let e = err(&disc("size_m = -0.4\n"));
    assert!(e.contains("\"globe\".size_m") && e.contains("-0.4"), "{e}");
    let e = err(&disc("size_m = 0.4\n").replace("disc", "rect"));
    assert!(
        e.contains("\"globe\".size_m") && e.contains("[width, height]"),
        "{e}"
    );
    let e = err(&disc("size_m = 0.4\n").replace("disc", "ball"));
    assert!(e.contains("\"disc\"") && e.contains("ball"), "{e}");
}

/// How close the summed light of a small lamp must come to its luminance times its solid
/// angle (measured: at most 1.1% over the cases below).
const FLUX_TOLERANCE: f64 = 0.02;

/// Solid angle of the pixel at `(col, row)`: `p^2 cos^3` of its centre's direction, with `p`
/// the tangent step (exact to O(p^2) for a pinhole grid).
fn pixel_solid_angle(s: &Scene, col: usize, row: usize) -> f64 {
    let p = s.view.tan_per_px();
    let d = s.view.direction(col as f64 + 0.5, row as f64 + 0.5);
    p * p / (1.0 + d[0] * d[0] + d[1] * d[1]).powf(1.5)
}

/// Sum over the image of linear `Y` times pixel solid angle (steradians, linear 1.0 units).
fn flux(s: &Scene, img: &SceneImage) -> f64 {
    let mut sum = 0.0;
    for row in 0..img.height {
        for col in 0..img.width {
            sum += rec709_y(px(img, col, row)) * pixel_solid_angle(s, col, row);
        }
    }
    sum
}

/// A lamp of luminance 1e4 cd/m2 (linear 100) on black: `shape` at `center_m`, tilted.
fn small_lamp(shape: &str, center_m: [f64; 3], yaw_deg: f64, supersample: usize) -> Scene {
    scene_at(
        &format!(
            "[view]\nfov_deg = 5\nwidth = 48\nheight = 32\nsupersample = {supersample}\n\
             [[object]]\nname = \"lamp\"\ncenter_m = {center_m:?}\nyaw_deg = {yaw_deg}\n\
             {shape}\ncolor = [1, 1, 1]\nluminance_cd_m2 = 1e4\n"
        ),
        DEFAULT_WHITE_CD_M2,
    )
}

#[test]
fn a_small_lamp_keeps_its_light_through_antialiasing() {
    let z = 10.0;
    let probe = small_lamp("shape = \"disc\"\nsize_m = 1", [0.0, 0.0, z], 0.0, 4);
    let p_m = probe.view.tan_per_px() * z; // one pixel at the lamp's distance
    let mut worst: f64 = 0.0;
    for supersample in [1, 4] {
        for diameter_px in [0.25, 0.4, 0.7, 1.0, 1.6, 3.0, 7.0] {
            // Sub-pixel positions off the grid, on and off the axis.
            for (k, offset_px) in [[0.0, 0.0], [0.31, 0.17], [0.5, 0.5], [9.77, -6.4]]
                .iter()
                .enumerate()
            {
                let d = diameter_px * p_m;
                let c = [offset_px[0] * p_m, offset_px[1] * p_m, z];
                let s = small_lamp(
                    &format!("shape = \"disc\"\nsize_m = {d}"),
                    c,
                    0.0,
                    supersample,
                );
                let r = 0.5 * d;
                let dist2 = c[0] * c[0] + c[1] * c[1] + z * z;
                // A frontal disc: pi r^2 cos / R^2, cos = z / R (r << R).
                let omega = std::f64::consts::PI * r * r * z / dist2.powf(1.5);
                let ratio = flux(&s, &rasterize(&s)) / (100.0 * omega);
                assert!(
                    (ratio - 1.0).abs() < FLUX_TOLERANCE,
                    "disc {diameter_px} px at offset {k}, supersample {supersample}: {ratio}"
                );
                worst = worst.max((ratio - 1.0).abs());
            }
        }
    }
    // A rect turned 60 degrees: its solid angle is its area times cos 60 over z^2.
    for w_px in [0.5, 2.0] {
        let (w, h) = (w_px * p_m, 0.8 * p_m);
        let s = small_lamp(
            &format!("size_m = [{w}, {h}]"),
            [0.13 * p_m, 0.41 * p_m, z],
            60.0,
            4,
        );
        let omega = w * h * 60f64.to_radians().cos() / (z * z);
        let ratio = flux(&s, &rasterize(&s)) / (100.0 * omega);
        assert!(
            (ratio - 1.0).abs() < FLUX_TOLERANCE,
            "rect {w_px} px: {ratio}"
        );
    }
    eprintln!("worst disc flux error {:.2}%", 100.0 * worst);
}

#[test]
fn a_lamp_smaller_than_a_pixel_gives_the_pixel_its_own_depth() {
    // A 0.4 px lamp at 10 m on a corner of four pixels, before a wall at 100 m: the centre
    // rays of all four miss it, but its light is most of theirs.
    let probe = small_lamp("shape = \"disc\"\nsize_m = 1", [0.0, 0.0, 10.0], 0.0, 4);
    let p_m = probe.view.tan_per_px() * 10.0;
    let text = format!(
        "[view]\nfov_deg = 5\nwidth = 48\nheight = 32\n\
         [[object]]\nname = \"wall\"\ndistance_m = 100\nsize_m = [100, 100]\ncolor = [1, 1, 1]\n\
         [[object]]\nname = \"lamp\"\nshape = \"disc\"\ndistance_m = 10\nsize_m = {}\n\
         luminance_cd_m2 = 1e4\n",
        0.4 * p_m
    );
    let s = scene_at(&text, DEFAULT_WHITE_CD_M2);
    let img = rasterize(&s);
    for (col, row) in [(23, 15), (24, 15), (23, 16), (24, 16)] {
        assert_eq!(img.depth_m[row * 48 + col], 10.0, "pixel {col}, {row}");
    }
    // Elsewhere the wall keeps its depth.
    assert_eq!(img.depth_m[10 * 48 + 10], 100.0);
}

#[test]
fn an_ordinary_scene_renders_the_same_at_any_white() {
    // Objects without cd/m2 take no notice of the white, ray for ray.
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes");
    let mut a = scene::load(&root.join("occluding-bar.toml"), DEFAULT_WHITE_CD_M2).unwrap();
    let mut b = scene::load(&root.join("occluding-bar.toml"), 3.0).unwrap();
    a.supersample = 1;
    b.supersample = 1;
    b.white_cd_m2 = a.white_cd_m2;
    assert_eq!(a, b);
}
