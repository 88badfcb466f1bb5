//! One simulator behind every command (issue 9): the same pixels from `vsi render`,
//! `vsi chart --eye` and `vsi scene --eye`, one spelling per flag, and the regressions found
//! when the commands were tried as a new user would.

use std::path::{Path, PathBuf};

use assert_cmd::Command;

fn vsi() -> Command {
    Command::cargo_bin("vsi").unwrap()
}

/// Runs vsi in `dir` and returns stdout; panics with stderr on failure.
fn ok(dir: &Path, args: &[&str]) -> String {
    let out = vsi().current_dir(dir).args(args).output().unwrap();
    assert!(
        out.status.success(),
        "vsi {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

/// Runs vsi in `dir`, expects exit 2, and returns stderr.
fn bad(dir: &Path, args: &[&str]) -> String {
    let out = vsi().current_dir(dir).args(args).output().unwrap();
    assert_eq!(out.status.code(), Some(2), "vsi {args:?}");
    String::from_utf8(out.stderr).unwrap()
}

fn npy(path: PathBuf) -> Vec<f64> {
    vsi_io::npy::read_npy(&path).unwrap().data
}

fn sidecar(path: PathBuf) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(path).unwrap()).unwrap()
}

/// A small scene: a dark bar at 0.5 m before a textured wall at 2 m.
const BAR: &str = r#"
[view]
fov_deg = 6.0
width = 96
height = 64
[[object]]
shape = "plane"
distance_m = 2.0
texture = { type = "noise", scale_m = 0.01, seed = 2, colors = [[0.2, 0.2, 0.2], [0.8, 0.8, 0.8]] }
[[object]]
distance_m = 0.5
size_m = [0.008, 1.0]
color = [0.05, 0.05, 0.05]
"#;

#[test]
fn render_chart_and_scene_give_the_same_pixels_for_the_same_picture_and_eye() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // A chart through vsi chart --eye, and its sharp EXR through vsi render (which reads the
    // chart's arcmin per pixel from the file).
    let chart = ["chart", "--lines", "1.0:0.6", "--distance-m", "4"];
    ok(d, &[&chart[..], &["-o", "chart.exr"]].concat());
    ok(
        d,
        &[
            &chart[..],
            &["--eye", "keratoconus", "-o", "chart-seen.npy"],
        ]
        .concat(),
    );
    ok(
        d,
        &[
            "render",
            "keratoconus",
            "--image",
            "chart.exr",
            "--distance-m",
            "4",
            "-o",
            "chart-render.npy",
        ],
    );
    assert_eq!(
        npy(d.join("chart-seen.npy")),
        npy(d.join("chart-render.npy"))
    );
    // A scene through vsi scene --eye, and its picture and depth through vsi render.
    std::fs::write(d.join("bar.toml"), BAR).unwrap();
    ok(
        d,
        &[
            "scene",
            "bar.toml",
            "-o",
            "bar.exr",
            "--depth-out",
            "bar-depth.exr",
        ],
    );
    ok(
        d,
        &["scene", "bar.toml", "--eye", "normal", "-o", "bar-seen.npy"],
    );
    ok(
        d,
        &[
            "render",
            "normal",
            "--image",
            "bar.exr",
            "--depth",
            "bar-depth.exr",
            "-o",
            "bar-render.npy",
        ],
    );
    let (a, b) = (npy(d.join("bar-seen.npy")), npy(d.join("bar-render.npy")));
    assert_eq!(a, b);
    assert!(a.iter().any(|v| *v < 0.1) && a.iter().any(|v| *v > 0.5));
}

/// Regression: `vsi render normal --compare keratoconus` failed ("pupil 6 mm is larger than
/// the measured 5 mm") and the swapped order rendered `normal` at 5 mm.
#[test]
fn each_side_of_a_comparison_uses_its_own_measured_pupil_and_label() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    ok(d, &["chart", "--lines", "1.0:0.7", "-o", "c.png"]);
    for (a, b) in [("normal", "keratoconus"), ("keratoconus", "normal")] {
        let out = ok(
            d,
            &[
                "render",
                a,
                "--compare",
                b,
                "--image",
                "c.png",
                "--distance-m",
                "6",
                "--labels",
                "before,after",
                "--quiet",
                "-o",
                "cmp.png",
            ],
        );
        assert!(out.is_empty(), "--quiet prints nothing: {out}");
        let json = sidecar(d.join("cmp.json"));
        let pupil = |i: usize| json["eyes"][i]["pupil_mm"].as_f64().unwrap();
        let want = |e: &str| if e == "normal" { 6.0 } else { 5.0 };
        assert_eq!((pupil(0), pupil(1)), (want(a), want(b)));
        assert_eq!(json["eyes"][1]["label"], "after");
    }
    // Each side its own pupil and focus.
    ok(
        d,
        &[
            "render",
            "post-lasik",
            "--compare",
            "post-lasik",
            "--pupil-mm",
            "3,6",
            "--accommodation-D",
            "0,0.5",
            "--image",
            "c.png",
            "--distance-m",
            "6",
            "-o",
            "day-night.png",
        ],
    );
    let json = sidecar(d.join("day-night.json"));
    assert_eq!(json["eyes"][0]["pupil_mm"], 3.0);
    assert_eq!(json["eyes"][1]["pupil_mm"], 6.0);
    assert_eq!(json["eyes"][1]["accommodation_d"], 0.5);
    let err = bad(
        d,
        &[
            "render",
            "normal",
            "--image",
            "c.png",
            "--distance-m",
            "6",
            "--pupil-mm",
            "3,4",
            "-o",
            "x.png",
        ],
    );
    assert!(
        err.contains("--pupil-mm") && err.contains("one value"),
        "{err}"
    );
    assert!(!d.join("x.png").exists());
}

/// Regression: `vsi scene ... --spacing-d 0` panicked (exit 101) and `-1` rendered one plane.
#[test]
fn a_plane_spacing_must_be_positive_and_finite() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(d.join("bar.toml"), BAR).unwrap();
    for (flag, value) in [
        ("--spacing-d", "0"),
        ("--spacing-D", "-1"),
        ("--spacing-D", "nan"),
    ] {
        let err = bad(
            d,
            &[
                "scene", "bar.toml", "--eye", "normal", flag, value, "-o", "s.png",
            ],
        );
        assert!(
            err.contains("--spacing-D") && err.contains("spacing_D"),
            "{err}"
        );
        assert!(!d.join("s.png").exists());
    }
}

/// Regression: `vsi chart --fov-deg 40 --width 640` used 3.75 arcmin per pixel while
/// `vsi render --fov-deg 40` on a 640 px image used 3.91.
#[test]
fn chart_and_render_share_one_field_of_view_formula() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let out = ok(
        d,
        &[
            "chart",
            "--fov-deg",
            "40",
            "--width",
            "640",
            "--lines",
            "1.0",
            "-o",
            "c.png",
        ],
    );
    assert!(
        out.contains("3.9101 arcmin/px") && out.contains("40.00 deg"),
        "{out}"
    );
    // The chart is 640 px wide; vsi render with --fov-deg 40 samples it the same.
    ok(
        d,
        &[
            "render",
            "ideal",
            "--image",
            "c.png",
            "--distance-m",
            "6",
            "--fov-deg",
            "40",
            "--mono",
            "-o",
            "a.png",
        ],
    );
    ok(
        d,
        &[
            "render",
            "ideal",
            "--image",
            "c.png",
            "--distance-m",
            "6",
            "--mono",
            "-o",
            "b.png",
        ],
    );
    let a = sidecar(d.join("a.json"))["arcmin_per_px"].as_f64().unwrap();
    let b = sidecar(d.join("b.json"))["arcmin_per_px"].as_f64().unwrap();
    assert!((a - 3.9101).abs() < 1e-4, "{a}");
    assert!((a - b).abs() < 1e-12, "{a} {b}");
}

#[test]
fn every_rendering_command_spells_its_optics_flags_the_same() {
    let shared = [
        "--method",
        "--spacing-D",
        "--accommodation-D",
        "--fixate-m",
        "--age",
        "--pupil-mm",
        "--mono",
        "--wavelength-nm",
        "--exact",
        "--no-edge-matting",
    ];
    for cmd in ["render", "chart", "scene"] {
        let help = String::from_utf8(vsi().args([cmd, "--help"]).output().unwrap().stdout).unwrap();
        for flag in shared {
            assert!(help.contains(flag), "vsi {cmd} --help lacks {flag}");
        }
        for old in [
            "--psf-method",
            "--screen-ppi",
            "--spacing-d ",
            "--accommodation-d ",
        ] {
            assert!(!help.contains(old), "vsi {cmd} --help shows {old}");
        }
    }
    let chart =
        String::from_utf8(vsi().args(["chart", "--help"]).output().unwrap().stdout).unwrap();
    assert!(chart.contains("--display-ppi"));
    // Old spellings still work, and a flag that would do nothing is refused.
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    ok(
        d,
        &[
            "chart",
            "--lines",
            "1.0",
            "--screen-ppi",
            "100",
            "--viewing-distance-m",
            "0.5",
            "-o",
            "c.png",
        ],
    );
    ok(
        d,
        &[
            "chart",
            "--lines",
            "1.0",
            "--eye",
            "ideal",
            "--psf-method",
            "geometric",
            "--spacing-d",
            "0.1",
            "-o",
            "e.png",
        ],
    );
    let err = bad(
        d,
        &[
            "chart",
            "--allow-extrapolation",
            "--eye",
            "ideal",
            "-o",
            "x.png",
        ],
    );
    assert!(err.contains("--allow-extrapolation"), "{err}");
    let err = bad(d, &["chart", "--pupil-mm", "3", "-o", "x.png"]);
    assert!(err.contains("--eye"), "{err}");
}

#[test]
fn fixation_and_age_each_work_alone() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    ok(d, &["chart", "--lines", "1.0", "-o", "c.png"]);
    let run = |extra: &[&str]| {
        let args = [
            &[
                "render",
                "myopia",
                "--image",
                "c.png",
                "--distance-m",
                "0.4",
                "--mono",
                "-o",
                "f.png",
            ][..],
            extra,
        ]
        .concat();
        ok(d, &args);
        sidecar(d.join("f.json"))["eyes"][0].clone()
    };
    let fix = run(&["--fixate-m", "0.4"]);
    assert!((fix["accommodation_d"].as_f64().unwrap() - 0.5).abs() < 1e-9);
    assert!(fix["accommodation_from"]
        .as_str()
        .unwrap()
        .contains("assumed"));
    // Age alone: fixating infinity, a -2 D myope stays relaxed.
    let aged = run(&["--age", "50"]);
    assert_eq!(aged["accommodation_d"], 0.0);
    assert!(aged["accommodation_from"].as_str().unwrap().contains("inf"));
}

#[test]
fn a_photo_without_an_angular_size_asks_for_one_and_a_vsi_picture_says_its_own() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    image::RgbImage::from_pixel(40, 30, image::Rgb([120, 60, 200]))
        .save(d.join("photo.png"))
        .unwrap();
    let err = bad(
        d,
        &[
            "render",
            "normal",
            "--image",
            "photo.png",
            "--distance-m",
            "2",
            "-o",
            "x.png",
        ],
    );
    assert!(
        err.contains("photo.png") && err.contains("--fov-deg"),
        "{err}"
    );
    for a in [
        &["--focal-px", "500"][..],
        &["--focal-mm", "500", "--sensor-mm", "36"],
        &["--display-ppi", "100", "--viewing-distance-m", "0.6"],
    ] {
        ok(
            d,
            &[
                &[
                    "render",
                    "normal",
                    "--image",
                    "photo.png",
                    "--distance-m",
                    "2",
                    "--quiet",
                    "-o",
                    "y.png",
                ][..],
                a,
            ]
            .concat(),
        );
    }
    let err = bad(
        d,
        &[
            "render",
            "normal",
            "--image",
            "photo.png",
            "--distance-m",
            "2",
            "--focal-px",
            "-3",
            "-o",
            "x.png",
        ],
    );
    assert!(err.contains("--focal-px"), "{err}");
    assert!(!d.join("x.png").exists());
}

/// A uint8 `.npy` image is sRGB-encoded like an 8-bit PNG, not linear 0..255.
#[test]
fn a_uint8_npy_image_renders_as_the_png_of_the_same_codes() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let (w, h) = (24usize, 16usize);
    let codes: Vec<u8> = (0..w * h * 3).map(|i| (i * 37 % 256) as u8).collect();
    image::RgbImage::from_raw(w as u32, h as u32, codes.clone())
        .unwrap()
        .save(d.join("p.png"))
        .unwrap();
    let mut bytes = b"\x93NUMPY\x01\x00".to_vec();
    let mut header =
        format!("{{'descr': '|u1', 'fortran_order': False, 'shape': ({h}, {w}, 3), }}");
    while (10 + header.len() + 1) % 64 != 0 {
        header.push(' ');
    }
    header.push('\n');
    bytes.extend((header.len() as u16).to_le_bytes());
    bytes.extend(header.as_bytes());
    bytes.extend(&codes);
    std::fs::write(d.join("p.npy"), bytes).unwrap();
    let common = [
        "--distance-m",
        "1",
        "--arcmin-per-px",
        "1",
        "--mono",
        "--quiet",
    ];
    ok(
        d,
        &[
            &["render", "myopia", "--image", "p.png", "-o", "a.npy"][..],
            &common,
        ]
        .concat(),
    );
    ok(
        d,
        &[
            &["render", "myopia", "--image", "p.npy", "-o", "b.npy"][..],
            &common,
        ]
        .concat(),
    );
    assert_eq!(npy(d.join("a.npy")), npy(d.join("b.npy")));
}

#[test]
fn a_colour_render_of_a_blue_measured_preset_records_its_wavelengths_and_focus_shifts() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    ok(d, &["chart", "--lines", "1.0", "-o", "c.png"]);
    let out = ok(
        d,
        &[
            "render",
            "keratoconus",
            "--image",
            "c.png",
            "--distance-m",
            "6",
            "-o",
            "kc.png",
        ],
    );
    assert!(
        out.starts_with("render: c.png") && out.contains("colour 611/549/464 nm"),
        "{out}"
    );
    let eye = &sidecar(d.join("kc.json"))["eyes"][0];
    assert_eq!(eye["measured_wavelength_nm"], 470.0);
    assert_eq!(eye["colour"], "rgb");
    let ch = eye["channels"].as_array().unwrap();
    let nm: Vec<f64> = ch
        .iter()
        .map(|c| c["wavelength_nm"].as_f64().unwrap())
        .collect();
    assert_eq!(nm, [611.3, 549.1, 464.3]);
    let shift: Vec<f64> = ch
        .iter()
        .map(|c| c["focus_shift_d"].as_f64().unwrap())
        .collect();
    assert!(
        (shift[0] - 0.881).abs() < 1e-3 && (shift[2] + 0.056).abs() < 1e-3,
        "{shift:?}"
    );
    // --mono: one channel at 555 nm.
    ok(
        d,
        &[
            "render",
            "keratoconus",
            "--image",
            "c.png",
            "--distance-m",
            "6",
            "--mono",
            "-o",
            "m.png",
        ],
    );
    let eye = &sidecar(d.join("m.json"))["eyes"][0];
    assert_eq!(eye["channels"][0]["wavelength_nm"], 555.0);
    assert_eq!(eye["channels"].as_array().unwrap().len(), 1);
}

/// The example program builds with the tests (`cargo test` builds examples) and writes what
/// `vsi render` writes for the same inputs.
#[test]
fn the_example_program_sees_what_vsi_render_sees() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(d.join("bar.toml"), BAR).unwrap();
    ok(
        d,
        &[
            "scene",
            "bar.toml",
            "-o",
            "bar.png",
            "--depth-out",
            "bar-depth.exr",
        ],
    );
    ok(
        d,
        &[
            "render",
            "normal",
            "--image",
            "bar.png",
            "--depth",
            "bar-depth.exr",
            "--fov-deg",
            "6",
            "-o",
            "cli.png",
        ],
    );
    let exe = std::env::current_exe().unwrap();
    let example = exe
        .parent()
        .and_then(Path::parent)
        .unwrap()
        .join("examples")
        .join(format!("see{}", std::env::consts::EXE_SUFFIX));
    assert!(
        example.exists(),
        "{} missing: run the whole `cargo test`, which builds the examples",
        example.display()
    );
    let out = std::process::Command::new(&example)
        .current_dir(d)
        .args(["normal", "bar.png", "bar-depth.exr", "6", "example.png"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let a = image::open(d.join("cli.png")).unwrap().to_rgb8();
    let b = image::open(d.join("example.png")).unwrap().to_rgb8();
    assert_eq!(a, b);
}

/// Regressions found by the new-user audit of the simulator's commands.
#[test]
fn labels_names_and_paths_beyond_latin1_are_written() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    ok(d, &["chart", "--lines", "1.0", "-o", "kätzchen_猫.png"]);
    ok(
        d,
        &[
            "render",
            "myopia",
            "--compare",
            "normal",
            "--image",
            "kätzchen_猫.png",
            "--distance-m",
            "6",
            "--labels",
            "Prä-OP,Nach OP ✓",
            "--quiet",
            "-o",
            "vergleich.png",
        ],
    );
    assert!(image::open(d.join("vergleich.png")).is_ok());
}

#[test]
fn flags_that_would_do_nothing_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    ok(d, &["chart", "--lines", "1.0", "-o", "c.png"]);
    // Depth options without a depth map.
    let err = bad(
        d,
        &[
            "render",
            "normal",
            "--image",
            "c.png",
            "--distance-m",
            "2",
            "--depth-scale",
            "-1",
            "-o",
            "x.png",
        ],
    );
    assert!(err.contains("--depth"), "{err}");
    // Layered-render options on the pupil-sampling reference.
    std::fs::write(d.join("bar.toml"), BAR).unwrap();
    let err = bad(
        d,
        &[
            "scene",
            "bar.toml",
            "--eye",
            "normal",
            "--reference",
            "--method",
            "wave",
            "-o",
            "x.png",
        ],
    );
    assert!(err.contains("--method"), "{err}");
    // A chart too coarse for vsi to render.
    let err = bad(d, &["chart", "--arcmin-per-px", "100", "-o", "x.png"]);
    assert!(err.contains("arcmin"), "{err}");
    assert!(!d.join("x.png").exists());
}

#[test]
fn a_depth_map_of_another_picture_is_named_as_such() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    ok(d, &["chart", "--lines", "1.0", "-o", "c.png"]);
    // 16 x 4 with holes (zeros): the size is what is wrong.
    image::ImageBuffer::<image::Luma<u16>, Vec<u16>>::from_fn(16, 4, |x, _| {
        image::Luma([x as u16 * 100])
    })
    .save(d.join("small.png"))
    .unwrap();
    let err = bad(
        d,
        &[
            "render",
            "normal",
            "--image",
            "c.png",
            "--depth",
            "small.png",
            "--depth-unit",
            "mm",
            "-o",
            "x.png",
        ],
    );
    assert!(err.contains("16 x 4") && !err.contains("no depth"), "{err}");
}

#[test]
fn each_eye_of_a_comparison_has_its_own_side_and_mirroring() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    ok(d, &["chart", "--lines", "1.0", "-o", "c.png"]);
    let os =
        r#"{"eye": "OS", "pupil_diameter_mm": 5, "wavelength_nm": 555, "zernike_um": {"8": 0.3}}"#;
    let od =
        r#"{"eye": "OD", "pupil_diameter_mm": 5, "wavelength_nm": 555, "zernike_um": {"8": 0.3}}"#;
    std::fs::write(d.join("os.json"), os).unwrap();
    std::fs::write(d.join("od.json"), od).unwrap();
    ok(
        d,
        &[
            "render",
            "os.json",
            "--side",
            "OS",
            "--mirrored-x",
            "--compare",
            "od.json",
            "--compare-side",
            "OD",
            "--image",
            "c.png",
            "--distance-m",
            "6",
            "--mono",
            "-o",
            "both.npy",
        ],
    );
    let json = sidecar(d.join("both.json"));
    assert_eq!(json["eyes"][0]["side"], "OS");
    assert_eq!(json["eyes"][1]["side"], "OD");
    assert!(json["eyes"][0]["eye_source"]
        .as_str()
        .unwrap()
        .contains("mirrored"));
    let second = json["eyes"][1]["eye_source"].as_str().unwrap_or("");
    assert!(!second.contains("mirrored"), "{second}");
}
