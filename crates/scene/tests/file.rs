//! Scene files: defaults, the shipped examples, and errors that name file, field and value.

use scene::{load, parse, rasterize, Shape, DEFAULT_WHITE_CD_M2};
use std::path::Path;

fn err(text: &str) -> String {
    parse(text, "s.toml", "s", Path::new("."), DEFAULT_WHITE_CD_M2)
        .unwrap_err()
        .to_string()
}

#[test]
fn the_shipped_scenes_load_and_have_the_depths_they_promise() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes");
    for (name, near, far) in [
        ("chart-6m-near-card", 0.4, 6.2),
        ("street", 0.5, f32::INFINITY),
        ("tilted-plane", 0.79, 1.35),
        ("occluding-bar", 0.5, 2.0),
    ] {
        let s = load(&root.join(format!("{name}.toml")), DEFAULT_WHITE_CD_M2).unwrap();
        let mut small = s.clone();
        // Depth only needs the centre rays; a coarse view keeps this quick.
        small.supersample = 1;
        let img = rasterize(&small);
        let lo = img.depth_m.iter().cloned().fold(f32::INFINITY, f32::min);
        let hi = img.depth_m.iter().cloned().fold(0.0, f32::max);
        assert!((lo - near).abs() < 0.02, "{name}: nearest {lo}");
        if far.is_finite() {
            assert!((hi - far).abs() < 0.02, "{name}: farthest {hi}");
        } else {
            assert!(hi.is_infinite(), "{name}: farthest {hi}");
        }
    }
}

#[test]
fn depth_is_exact_along_the_line_of_sight_on_a_tilted_plane() {
    let s = parse(
        r#"
        [view]
        fov_deg = 10
        width = 21
        height = 11
        [[object]]
        shape = "plane"
        distance_m = 2.0
        yaw_deg = 40
        "#,
        "t.toml",
        "t",
        Path::new("."),
        DEFAULT_WHITE_CD_M2,
    )
    .unwrap();
    assert_eq!(s.objects[0].surface.shape, Shape::Plane);
    let img = rasterize(&s);
    let (sy, cy) = 40f64.to_radians().sin_cos();
    for col in 0..21 {
        let d = s.view.direction(col as f64 + 0.5, 5.5);
        // Plane points (t cos, t sin + 2) on the ray X = d Z: t = 2 d / (cos - d sin).
        let t = 2.0 * d[0] / (cy - d[0] * sy);
        let z = 2.0 + t * sy;
        assert!((img.depth_m[5 * 21 + col] as f64 - z).abs() < 1e-5);
    }
}

#[test]
fn errors_name_the_file_the_field_and_the_value() {
    let base = "[view]\nwidth = 10\nheight = 10\n";
    let e = err(&format!(
        "{base}[[object]]\nname = \"bar\"\ndistance_m = -2\nsize_m = [1, 1]\n"
    ));
    assert!(
        e.contains("s.toml") && e.contains("\"bar\".distance_m") && e.contains("-2"),
        "{e}"
    );
    let e = err(&format!(
        "{base}[[object]]\ndistance_m = 2\nsize_m = [1, 0]\n"
    ));
    assert!(e.contains("size_m[1]") && e.contains('0'), "{e}");
    let e = err(&format!(
        "{base}[[object]]\ndistance_m = 2\nsize_m = [1, 1]\ncolour = [1, 1, 1]\n"
    ));
    assert!(e.contains("line 7") && e.contains("colour"), "{e}");
    let e = err(&format!(
        "{base}[[object]]\ndistance_m = 2\nsize_m = [1, 1]\ntexture = {{ type = \"marble\" }}\n"
    ));
    assert!(e.contains("marble"), "{e}");
    let e = err("[view]\nwidth = 0\n[[object]]\ndistance_m = 1\nsize_m = [1, 1]\n");
    assert!(e.contains("view.width") && e.contains('0'), "{e}");
    let e = err("[view]\nfov_deg = 200\n[[object]]\ndistance_m = 1\nsize_m = [1, 1]\n");
    assert!(e.contains("view.fov_deg") && e.contains("200"), "{e}");
    let e = err(&format!("{base}[[object]]\ndistance_m = 2\n"));
    assert!(e.contains("size_m") && e.contains("missing"), "{e}");
    let e = err(&format!(
        "{base}[[object]]\ndistance_m = 2\nsize_m = [1, 1]\nyaw_deg = 120\n"
    ));
    assert!(e.contains("yaw_deg") && e.contains("120"), "{e}");
    let e = err(&format!(
        "{base}[[object]]\ndistance_m = 2\nsize_m = [1, 1]\ntexture = {{ type = \"image\", path = \"nope.png\" }}\n"
    ));
    assert!(e.contains("texture.path") && e.contains("nope.png"), "{e}");
    let e = err(&format!(
        "{base}[[object]]\ndistance_m = 2\nsize_m = [1, 1]\ncolor = [1, -1, 1]\n"
    ));
    assert!(e.contains("color") && e.contains("-1"), "{e}");
    assert!(err(base).contains("at least one"));
}

#[test]
fn a_chart_texture_has_true_angular_letter_size_at_its_distance() {
    let s = parse(
        r#"
        [view]
        fov_deg = 4
        width = 200
        height = 100
        [[object]]
        distance_m = 4.0
        texture = { type = "chart", lines = "1.0", labels = false }
        "#,
        "c.toml",
        "c",
        Path::new("."),
        DEFAULT_WHITE_CD_M2,
    )
    .unwrap();
    // One line of five letters of logMAR 1.0 (50 arcmin), one letter width apart, so the chart
    // is at least 9 letters wide plus margins; its height is the letter plus margins.
    let letter_m = 4.0 * (50.0f64 / 60.0).to_radians().tan();
    let [w, h] = s.objects[0].extent_m;
    assert!(
        w > 9.0 * letter_m && w < 11.5 * letter_m,
        "{w} vs letter {letter_m}"
    );
    assert!(h > letter_m && h < 2.5 * letter_m, "{h}");
}

#[test]
fn an_image_texture_is_read_as_srgb_and_stretched_over_the_rect() {
    let dir = tempfile::tempdir().unwrap();
    // Left half sRGB 188 (linear 0.5), right half black.
    let img = image::RgbImage::from_fn(4, 2, |x, _| {
        if x < 2 {
            image::Rgb([188; 3])
        } else {
            image::Rgb([0; 3])
        }
    });
    img.save(dir.path().join("tex.png")).unwrap();
    let text = r#"
        [view]
        fov_deg = 10
        width = 40
        height = 20
        supersample = 1
        [[object]]
        distance_m = 1.0
        size_m = [0.1, 0.05]
        texture = { type = "image", path = "tex.png" }
    "#;
    let s = parse(text, "i.toml", "i", dir.path(), DEFAULT_WHITE_CD_M2).unwrap();
    let out = rasterize(&s);
    let at = |col: usize| out.rgb[(10 * 40 + col) * 3];
    // A quarter of the way across the rect is inside the left texels, three quarters the right.
    let half_w_px = 0.05 / s.view.tan_per_px();
    let left = (20.0 - 0.5 * half_w_px) as usize;
    let right = (20.0 + 0.5 * half_w_px) as usize;
    assert!((at(left) - 0.5).abs() < 0.01, "{}", at(left));
    assert!(at(right) < 0.01, "{}", at(right));
}

/// Regression (issue 10, found by `scene_file_never_panics`): a control character in a
/// comment gave a syntax error with an empty message.
#[test]
fn a_control_character_in_a_comment_is_named() {
    let e = parse(
        "# bad \u{0}\n[view]\n",
        "s.toml",
        "s",
        Path::new("."),
        DEFAULT_WHITE_CD_M2,
    )
    .unwrap_err();
    assert_eq!(e.field, "line 1");
    assert!(e.message.contains("'\\0'"), "{e}");
}

/// Regression (issue 10, the `scene_toml` fuzz target's crash): a chart texture with the
/// lines `0.0:28888888888888888.0` aborted on a huge allocation instead of being refused.
#[test]
fn a_chart_texture_with_a_huge_range_of_lines_is_refused() {
    let e = err(
        "[[object]]\ndistance_m = 6.0\ntexture = { type = \"chart\", lines = \"0.0:28888888888888888.0\" }\n",
    );
    assert!(e.contains("texture.lines") && e.contains("outside"), "{e}");
}
