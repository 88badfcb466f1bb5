//! `vsi render` end to end on a scene this test makes: a 160 x 120 photo (8-bit sRGB PNG) and
//! its depth (16-bit PNG in mm): a wall at 5 m over a floor running to 0.4 m, with a box at
//! 0.5 m. The scene is left in `target/tmp/render-scene/` for trying the command by hand.

use std::path::{Path, PathBuf};

use assert_cmd::Command;

use crate::shared_files::save_png_whole;

const W: u32 = 160;
const H: u32 = 120;

fn depth_mm(x: u32, y: u32) -> u16 {
    if (40..70).contains(&x) && (30..60).contains(&y) {
        500
    } else if y < H / 2 {
        5000
    } else {
        (400 + (H - 1 - y) * (5000 - 400) / (H / 2)) as u16
    }
}

/// Writes the scene into `dir` and returns (photo, depth).
fn make_scene(dir: &Path) -> (PathBuf, PathBuf) {
    std::fs::create_dir_all(dir).unwrap();
    let photo = image::RgbImage::from_fn(W, H, |x, y| {
        let check = ((x / 8 + y / 8) % 2) as u8;
        image::Rgb([30 + 180 * check, (x * 255 / W) as u8, (y * 255 / H) as u8])
    });
    let depth = image::ImageBuffer::<image::Luma<u16>, Vec<u16>>::from_fn(W, H, |x, y| {
        image::Luma([depth_mm(x, y)])
    });
    let (p, d) = (dir.join("photo.png"), dir.join("depth.png"));
    save_png_whole(photo, &p);
    save_png_whole(depth, &d);
    (p, d)
}

/// The shared scene, written once per test process (nextest gives each test its own), each
/// file whole ([`save_png_whole`]).
fn scene() -> (PathBuf, PathBuf) {
    static SCENE: std::sync::OnceLock<(PathBuf, PathBuf)> = std::sync::OnceLock::new();
    SCENE
        .get_or_init(|| make_scene(&Path::new(env!("CARGO_TARGET_TMPDIR")).join("render-scene")))
        .clone()
}

fn vsi() -> Command {
    Command::cargo_bin("vsi").unwrap()
}

fn files_in(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

#[test]
fn renders_the_issue_command_to_png_with_a_sidecar() {
    let (photo, depth) = scene();
    let out_dir = tempfile::tempdir().unwrap();
    let out = out_dir.path().join("seen.png");
    vsi()
        .args(["render", "keratoconus", "--image"])
        .arg(&photo)
        .arg("--depth")
        .arg(&depth)
        .args(["--depth-unit", "mm", "--fov-deg", "40", "--quiet", "-o"])
        .arg(&out)
        .assert()
        .success();
    let img = image::open(&out).unwrap();
    assert_eq!((img.width(), img.height()), (W, H));
    let bytes = std::fs::read(&out).unwrap();
    assert!(
        bytes.windows(12).any(|s| s == b"vsi:settings"),
        "text chunk"
    );
    let json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out_dir.path().join("seen.json")).unwrap()).unwrap();
    assert_eq!(json["eyes"][0]["eye"], "keratoconus");
    assert!(json["eyes"][0]["planes_d"].as_array().unwrap().len() > 10);
    assert_eq!(json["eyes"][0]["edge_matting"], true);
    assert_eq!(files_in(out_dir.path()), ["seen.json", "seen.png"]);
}

#[test]
fn a_flat_scene_in_rgb_to_exr_and_a_comparison_to_npy() {
    let (photo, _) = scene();
    let dir = tempfile::tempdir().unwrap();
    let exr = dir.path().join("chart.exr");
    vsi()
        .args(["render", "myopia", "--image"])
        .arg(&photo)
        .args([
            "--distance-m",
            "2",
            "--arcmin-per-px",
            "1",
            "--rgb",
            "--quiet",
            "-o",
        ])
        .arg(&exr)
        .assert()
        .success();
    let img = image::open(&exr).unwrap();
    assert_eq!((img.width(), img.height()), (W, H));
    let npy = dir.path().join("both.npy");
    vsi()
        .args(["render", "keratoconus", "--compare", "normal", "--image"])
        .arg(&photo)
        .args([
            "--distance-m",
            "inf",
            "--display-ppi",
            "100",
            "--viewing-distance-m",
            "0.6",
        ])
        .args([
            "--fixate-m",
            "0.6",
            "--age",
            "30",
            "--pupil-mm",
            "4",
            "--quiet",
            "-o",
        ])
        .arg(&npy)
        .assert()
        .success();
    let arr = vsi_io::npy::read_npy(&npy).unwrap();
    // The two renders side by side, under a band that holds their labels.
    assert_eq!(arr.shape[1..], [2 * W as usize + 8, 3]);
    assert!(arr.shape[0] > H as usize);
    let json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("both.json")).unwrap()).unwrap();
    assert_eq!(json["eyes"][1]["eye"], "normal");
}

/// Runs a render that must fail with exit code 2, leaving nothing in the output folder.
fn fails_cleanly(extra: &[&str], depth: Option<&Path>, expect: &str) {
    fails_cleanly_to("out.png", extra, depth, expect);
}

fn fails_cleanly_to(out_name: &str, extra: &[&str], depth: Option<&Path>, expect: &str) {
    let (photo, _) = scene();
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join(out_name);
    let mut cmd = vsi();
    cmd.args(["render", "normal", "--image"]).arg(&photo);
    if let Some(d) = depth {
        cmd.arg("--depth").arg(d);
    }
    cmd.args(extra).arg("-o").arg(&out);
    let assert = cmd.assert().code(2);
    let stderr = String::from_utf8_lossy(&assert.get_output().stderr).into_owned();
    assert!(stderr.contains(expect), "{stderr}");
    assert_eq!(stderr.trim().lines().count(), 1, "one line: {stderr}");
    assert!(
        files_in(dir.path()).is_empty(),
        "{:?}",
        files_in(dir.path())
    );
}

#[test]
fn bad_inputs_exit_2_and_leave_no_output() {
    let dir = tempfile::tempdir().unwrap();
    // A depth map of the wrong size.
    let small = dir.path().join("small.png");
    image::ImageBuffer::<image::Luma<u16>, Vec<u16>>::from_pixel(10, 10, image::Luma([1000]))
        .save(&small)
        .unwrap();
    fails_cleanly(&["--fov-deg", "40"], Some(&small), "10 x 10");
    // A negative depth, named by its pixel.
    let neg = dir.path().join("neg.npy");
    let mut v = vec![1.0f32; (W * H) as usize];
    v[(3 * W + 5) as usize] = -2.0;
    vsi_io::npy::write_npy_f32(&neg, &[H as usize, W as usize], &v).unwrap();
    fails_cleanly(&["--fov-deg", "40"], Some(&neg), "row 3, column 5");
    // A depth nearer than 1 cm (here millimetres read as metres), named by its pixel.
    let near = dir.path().join("near.npy");
    let mut v = vec![1.0f32; (W * H) as usize];
    v[(4 * W + 6) as usize] = 0.005;
    vsi_io::npy::write_npy_f32(&near, &[H as usize, W as usize], &v).unwrap();
    fails_cleanly(
        &["--fov-deg", "40"],
        Some(&near),
        "row 4, column 6 is 0.0050 m",
    );
    // Holes without --fill-holes, then with it.
    let holes = dir.path().join("holes.png");
    image::ImageBuffer::<image::Luma<u16>, Vec<u16>>::from_fn(W, H, |x, y| {
        image::Luma([if x < 3 && y < 2 { 0 } else { 1500 }])
    })
    .save(&holes)
    .unwrap();
    fails_cleanly(
        &["--fov-deg", "40", "--depth-unit", "mm"],
        Some(&holes),
        "6 pixels",
    );
    let (photo, _) = scene();
    let out = dir.path().join("filled.png");
    vsi()
        .args(["render", "normal", "--image"])
        .arg(&photo)
        .arg("--depth")
        .arg(&holes)
        .args([
            "--depth-unit",
            "mm",
            "--fill-holes",
            "--fov-deg",
            "40",
            "--quiet",
            "-o",
        ])
        .arg(&out)
        .assert()
        .success();
    // No angular size, a bad output extension, an unknown eye, a pupil larger than measured.
    fails_cleanly(&["--distance-m", "1"], None, "angular size");
    fails_cleanly_to(
        "out.bmp",
        &["--distance-m", "1", "--fov-deg", "40"],
        None,
        "out.bmp",
    );
    fails_cleanly(
        &["--distance-m=-1", "--fov-deg", "40"],
        None,
        "--distance-m",
    );
    fails_cleanly(
        &["--distance-m", "1", "--fov-deg", "40", "--pupil-mm", "9"],
        None,
        "pupil",
    );
    // Options that would be silently ignored: a PNG bit depth for EXR, an age with no fixation.
    fails_cleanly_to(
        "out.exr",
        &["--distance-m", "1", "--fov-deg", "40", "--bit-depth", "16"],
        None,
        "--bit-depth",
    );
}

/// `--quiet` silences stderr entirely: no progress bar and no notices. Without it the one
/// notice a render can give (depth holes filled) is there, so the test sees the switch work;
/// the progress bar itself stays hidden here because stderr is not a terminal.
#[test]
fn quiet_renders_write_nothing_to_stderr() {
    let dir = tempfile::tempdir().unwrap();
    let holes = dir.path().join("holes.png");
    image::ImageBuffer::<image::Luma<u16>, Vec<u16>>::from_fn(W, H, |x, y| {
        image::Luma([if x < 3 && y < 2 { 0 } else { depth_mm(x, y) }])
    })
    .save(&holes)
    .unwrap();
    let (photo, _) = scene();
    let run = |quiet: bool| {
        let mut cmd = vsi();
        cmd.args(["render", "myopia", "--image"])
            .arg(&photo)
            .arg("--depth")
            .arg(&holes)
            .args(["--depth-unit", "mm", "--fill-holes", "--fov-deg", "40"]);
        if quiet {
            cmd.arg("--quiet");
        }
        let out = cmd
            .arg("-o")
            .arg(dir.path().join("seen.png"))
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        String::from_utf8(out.stderr).unwrap()
    };
    let loud = run(false);
    assert!(loud.contains("filled 6 depth holes"), "{loud}");
    assert_eq!(run(true), "");
}

/// Regression: a wave PSF's diffraction tail beyond its window falls only as 1 / angle, so
/// the window-loss check doubled the windows of planes near focus until the method flipped
/// to geometric rays (no diffraction where it matters most), at several times the cost.
#[test]
fn near_focus_planes_keep_the_wave_method() {
    let (photo, depth) = scene();
    let out_dir = tempfile::tempdir().unwrap();
    let out = out_dir.path().join("seen.png");
    vsi()
        .args(["render", "ideal", "--image"])
        .arg(&photo)
        .arg("--depth")
        .arg(&depth)
        .args([
            "--depth-unit",
            "mm",
            "--arcmin-per-px",
            "1",
            "--quiet",
            "-o",
        ])
        .arg(&out)
        .assert()
        .success();
    let json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out_dir.path().join("seen.json")).unwrap()).unwrap();
    assert_eq!(json["eyes"][0]["method"], "wave");
}

#[test]
fn a_depth_scale_of_minus_1_names_the_flag_before_the_picture_is_read() {
    // The audit's case: the scale was refused only by the depth reader, after the picture was
    // decoded, and without naming the flag. Files that do not exist show that none is read.
    let dir = tempfile::tempdir().unwrap();
    let (photo, depth) = (dir.path().join("none.png"), dir.path().join("none.npy"));
    for scale in ["-1", "0", "nan", "inf"] {
        let out = vsi()
            .args([
                "render",
                "normal",
                "--fov-deg",
                "40",
                "--depth-scale",
                scale,
            ])
            .arg("--image")
            .arg(&photo)
            .arg("--depth")
            .arg(&depth)
            .arg("-o")
            .arg(dir.path().join("x.png"))
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(2), "{scale}: {out:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            err.to_lowercase()
                .contains(&format!("--depth-scale {scale}")),
            "{err}"
        );
        assert!(files_in(dir.path()).is_empty());
    }
}
