//! `vsi chart` and `vsi scene` from the command line: outputs, and bad input exiting with 2.

use assert_cmd::Command;
use std::path::Path;

fn vsi() -> Command {
    Command::cargo_bin("vsi").unwrap()
}

fn png_size(path: &Path) -> (u32, u32) {
    let bytes = std::fs::read(path).unwrap();
    assert_eq!(&bytes[1..4], b"PNG");
    let be = |i: usize| u32::from_be_bytes([bytes[i], bytes[i + 1], bytes[i + 2], bytes[i + 3]]);
    (be(16), be(20))
}

#[test]
fn chart_writes_the_image_and_its_depth() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("c.png");
    vsi()
        .args([
            "chart",
            "--kind",
            "tumbling-e",
            "--lines",
            "1.0:0.5",
            "--seed",
            "3",
            "-o",
        ])
        .arg(&out)
        .assert()
        .success();
    assert!(png_size(&out).0 > 100);
    assert!(dir.path().join("c-depth.exr").exists());
}

#[test]
fn chart_fov_sets_the_width() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("c.png");
    vsi()
        .args([
            "chart",
            "--fov-deg",
            "20",
            "--width",
            "900",
            "--lines",
            "1.0:0.0",
            "-o",
        ])
        .arg(&out)
        .assert()
        .success();
    assert_eq!(png_size(&out).0, 900);
}

#[test]
fn chart_bad_input_exits_2_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("c.png");
    let assert = vsi()
        .args(["chart", "--kind", "jaeger", "-o"])
        .arg(&out)
        .assert()
        .code(2);
    let stderr = String::from_utf8_lossy(&assert.get_output().stderr).into_owned();
    assert!(
        stderr.contains("jaeger") && stderr.lines().count() == 1,
        "{stderr}"
    );
    vsi()
        .args(["chart", "--lines", "1.0,x", "-o"])
        .arg(&out)
        .assert()
        .code(2);
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
}

#[test]
fn scene_writes_colour_and_depth_and_the_reference() {
    let dir = tempfile::tempdir().unwrap();
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/occluding-bar.toml");
    let out = dir.path().join("bar.png");
    let depth = dir.path().join("bar.exr");
    vsi()
        .arg("scene")
        .arg(&scene)
        .arg("-o")
        .arg(&out)
        .arg("--depth-out")
        .arg(&depth)
        .assert()
        .success();
    assert_eq!(png_size(&out), (160, 120));
    assert!(depth.exists());
    let reference = dir.path().join("ref.png");
    vsi()
        .arg("scene")
        .arg(&scene)
        .args([
            "--eye",
            "myopia",
            "--reference",
            "--pupil-samples",
            "32",
            "-o",
        ])
        .arg(&reference)
        .assert()
        .success();
    assert_eq!(png_size(&reference), (160, 120));
}

/// The night street gives its lights in cd/m2: in an EXR they come out as luminance over the
/// 100 cd/m2 white, the brightest lamps (1e5 cd/m2) at 1000 and the sky (0.01) at 1e-4, far
/// beyond the 1.0 a PNG clips at.
#[test]
fn scene_night_street_writes_luminance_over_the_white() {
    let dir = tempfile::tempdir().unwrap();
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/night-street.toml");
    let out = dir.path().join("night.exr");
    let depth = dir.path().join("night-depth.exr");
    vsi()
        .arg("scene")
        .arg(&scene)
        .arg("-o")
        .arg(&out)
        .arg("--depth-out")
        .arg(&depth)
        .assert()
        .success();
    let img = image::open(&out).unwrap().to_rgb32f();
    assert_eq!(img.dimensions(), (640, 360));
    let y = |p: &image::Rgb<f32>| 0.2126 * p[0] + 0.7152 * p[1] + 0.0722 * p[2];
    let (lo, hi) = img
        .pixels()
        .map(y)
        .fold((f32::INFINITY, 0.0f32), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        });
    assert!((hi / 1000.0 - 1.0).abs() < 0.01, "brightest {hi}");
    assert!((lo / 1e-4 - 1.0).abs() < 0.01, "darkest {lo}");
    assert!(depth.exists());
}

#[test]
fn scene_bad_file_exits_2_naming_it() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.toml");
    std::fs::write(&bad, "[[object]]\ndistance_m = 1\nsize_m = [1, -3]\n").unwrap();
    let out = dir.path().join("x.png");
    let assert = vsi()
        .arg("scene")
        .arg(&bad)
        .arg("-o")
        .arg(&out)
        .assert()
        .code(2);
    let stderr = String::from_utf8_lossy(&assert.get_output().stderr).into_owned();
    assert!(
        stderr.contains("bad.toml") && stderr.contains("size_m[1]") && stderr.contains("-3"),
        "{stderr}"
    );
    assert!(!out.exists());
    let assert = vsi()
        .arg("scene")
        .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/occluding-bar.toml"))
        .args(["--eye", "nosuch", "--reference", "-o"])
        .arg(&out)
        .assert()
        .code(2);
    let stderr = String::from_utf8_lossy(&assert.get_output().stderr).into_owned();
    assert!(stderr.contains("nosuch"), "{stderr}");
}

#[test]
fn chart_with_an_eye_writes_what_it_sees_and_the_sharp_chart() {
    let dir = tempfile::tempdir().unwrap();
    let (seen, sharp) = (dir.path().join("seen.png"), dir.path().join("sharp.png"));
    vsi()
        .args(["chart", "--lines", "1.0:0.7", "--eye", "myopia", "-o"])
        .arg(&seen)
        .arg("--sharp-out")
        .arg(&sharp)
        .assert()
        .success();
    assert_eq!(png_size(&seen), png_size(&sharp));
}

#[test]
fn scene_compare_reference_reports_psnr_and_writes_three_images() {
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("small.toml");
    std::fs::write(
        &scene,
        "[view]\nfov_deg = 4\nwidth = 48\nheight = 32\n[[object]]\nshape = \"plane\"\ndistance_m = 1.0\nyaw_deg = 60\n\
         texture = { type = \"noise\", scale_m = 0.02, seed = 1 }\n",
    )
    .unwrap();
    let out = dir.path().join("l.png");
    let assert = vsi()
        .arg("scene")
        .arg(&scene)
        .args([
            "--eye",
            "normal",
            "--compare-reference",
            "--pupil-samples",
            "128",
            "-o",
        ])
        .arg(&out)
        .assert()
        .success();
    let stdout = String::from_utf8_lossy(&assert.get_output().stdout).into_owned();
    assert!(
        stdout.contains("PSNR") && stdout.contains("SSIM"),
        "{stdout}"
    );
    for name in ["l.png", "l-reference.png", "l-difference.png"] {
        assert_eq!(png_size(&dir.path().join(name)), (48, 32), "{name}");
    }
}

/// Regression: `--depth-out` wrote depth through the colour writer, so a `.npy` came out
/// H x W x 3 and a `.png` as 8-bit sRGB, neither of which `vsi render` could take.
#[test]
fn scene_depth_out_in_every_format_is_readable_by_vsi_render() {
    let dir = tempfile::tempdir().unwrap();
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/occluding-bar.toml");
    let img = dir.path().join("s.png");
    // `None`: the default, `s-depth.exr` beside the image.
    let formats = [
        None,
        Some("d.npy"),
        Some("d.pfm"),
        Some("d.exr"),
        Some("d.png"),
    ];
    for name in formats {
        let depth = dir.path().join(name.unwrap_or("s-depth.exr"));
        let unit = if name == Some("d.png") { "mm" } else { "m" };
        let mut cmd = vsi();
        cmd.arg("scene").arg(&scene).arg("-o").arg(&img);
        if name.is_some() {
            cmd.arg("--depth-out").arg(&depth);
        }
        cmd.assert().success();
        let out = dir.path().join("r.png");
        vsi()
            .args(["render", "ideal", "--quiet", "--arcmin-per-px", "3"])
            .args(["--depth-unit", unit, "--image"])
            .arg(&img)
            .arg("--depth")
            .arg(&depth)
            .arg("-o")
            .arg(&out)
            .assert()
            .success();
        assert_eq!(png_size(&out), (160, 120));
    }
}

#[test]
fn scene_depth_a_png_cannot_hold_and_bad_extensions_exit_2_leaving_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let street = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/street.toml");
    let out = vsi()
        .arg("scene")
        .arg(&street)
        .arg("-o")
        .arg(dir.path().join("s.png"))
        .arg("--depth-out")
        .arg(dir.path().join("d.png"))
        .assert()
        .code(2);
    let err = String::from_utf8_lossy(&out.get_output().stderr).into_owned();
    assert!(err.contains("d.png") && err.contains("inf"), "{err}");
    let bar = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/occluding-bar.toml");
    vsi()
        .arg("scene")
        .arg(&bar)
        .arg("-o")
        .arg(dir.path().join("s.bmp"))
        .assert()
        .code(2);
    vsi()
        .args(["chart", "-o"])
        .arg(dir.path().join("c.jpg"))
        .assert()
        .code(2);
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
}

#[test]
fn demo_writes_a_gallery_whose_pictures_all_exist() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("gallery");
    vsi().args(["demo", "-o"]).arg(&out).assert().success();
    let html = std::fs::read_to_string(out.join("index.html")).unwrap();
    let mut count = 0;
    for piece in html.split("src=\"").skip(1) {
        let name = &piece[..piece.find('"').unwrap()];
        assert!(out.join(name).exists(), "{name} is missing");
        count += 1;
    }
    // Chart, street and the focus pull, then PSF, chart and street for each of the seven eyes,
    // then the night street as drawn and as four eyes see it.
    assert_eq!(count, 3 + 3 * 7 + 1 + 4);
    // The focus pull is an animated PNG with every frame.
    let decoder = image::codecs::png::PngDecoder::new(std::io::BufReader::new(
        std::fs::File::open(out.join("focus-pull.apng")).unwrap(),
    ))
    .unwrap();
    assert!(decoder.is_apng().unwrap());
    use image::AnimationDecoder;
    assert_eq!(decoder.apng().unwrap().into_frames().count(), 20);
    for label in [
        "Aberration-free",
        "Keratoconus",
        "Post-LASIK, night",
        "Post-LASIK, 6 mm night pupil",
        "Cataract, with its straylight",
        "RMS",
        "refraction",
    ] {
        assert!(html.contains(label), "{label}");
    }
}
