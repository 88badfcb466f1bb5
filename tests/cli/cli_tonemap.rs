//! `--tonemap` and `--exposure` end to end: PNG and video frames are the EXR output of the
//! same render through the display map, a filmic curve keeps an overexposed area below white,
//! the map is recorded, and bad values exit 2 naming the flag.

use std::path::Path;

use assert_cmd::Command;
use raster::linear_to_srgb;

const W: usize = 40;
const H: usize = 24;

fn vsi() -> Command {
    Command::cargo_bin("vsi").unwrap()
}

/// Writes `H x W x 3` float32 linear RGB as a `.npy` file (format 1.0).
fn write_npy(path: &Path, rgb: &[f32]) {
    let dict = format!("{{'descr': '<f4', 'fortran_order': False, 'shape': ({H}, {W}, 3), }}");
    // The header is padded with spaces to a multiple of 64 bytes, ending in a newline.
    let unpadded = 10 + dict.len() + 1;
    let header = format!(
        "{dict}{}\n",
        " ".repeat(unpadded.next_multiple_of(64) - unpadded)
    );
    let mut bytes = b"\x93NUMPY\x01\x00".to_vec();
    bytes.extend_from_slice(&(header.len() as u16).to_le_bytes());
    bytes.extend_from_slice(header.as_bytes());
    for v in rgb {
        bytes.extend_from_slice(&v.to_le_bytes());
    }
    std::fs::write(path, bytes).unwrap();
}

/// A linear HDR picture: a colour ramp from 0 to 1.5 with, in its middle, a patch ten times
/// the display's white, wide enough that a normal eye's blur leaves its centre at 10.
fn hdr_picture(dir: &Path) -> String {
    let mut rgb = Vec::with_capacity(W * H * 3);
    for y in 0..H {
        for x in 0..W {
            let patch = (14..26).contains(&x) && (6..18).contains(&y);
            let ramp = 1.5 * x as f32 / (W - 1) as f32;
            let px = if patch {
                [10.0; 3]
            } else {
                [ramp, 0.6 * ramp, 0.2 + 0.1 * (y as f32 / H as f32)]
            };
            rgb.extend_from_slice(&px);
        }
    }
    write_npy(&dir.join("hdr.npy"), &rgb);
    "hdr.npy".to_string()
}

/// `vsi render normal` of the picture in `dir` with `extra` flags; asserts success.
fn render(dir: &Path, out: &str, extra: &[&str]) {
    let image = hdr_picture(dir);
    vsi()
        .current_dir(dir)
        .args(["render", "normal", "--mono", "--image", &image])
        .args([
            "--distance-m",
            "6",
            "--arcmin-per-px",
            "1",
            "--quiet",
            "-o",
            out,
        ])
        .args(extra)
        .assert()
        .success();
}

fn linear(path: &Path) -> Vec<f32> {
    image::open(path).unwrap().to_rgb32f().into_raw()
}

fn rgb8(path: &Path) -> Vec<u8> {
    image::open(path).unwrap().to_rgb8().into_raw()
}

/// The 8-bit sRGB code of linear `v` one stop brighter and clipped: sRGB(min(2v, 1)).
fn one_stop_up(v: f32) -> u8 {
    (linear_to_srgb((2.0 * v).min(1.0)) * 255.0).round() as u8
}

fn sidecar(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

#[test]
fn one_stop_of_exposure_is_the_linear_render_doubled_and_clipped() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // Two names: the sidecar is OUT.json for either.
    render(d, "linear.exr", &[]);
    render(d, "seen.png", &["--exposure", "1"]);
    let exr = linear(&d.join("linear.exr"));
    assert!(exr.iter().any(|v| *v > 1.0), "the render keeps its HDR");
    let png = rgb8(&d.join("seen.png"));
    assert_eq!(png.len(), exr.len());
    for (i, (p, e)) in png.iter().zip(&exr).enumerate() {
        assert_eq!(*p, one_stop_up(*e), "sample {i}: linear {e}");
    }
    // Recorded in the sidecar and the PNG's text; the EXR's sidecar says it is linear.
    let json = sidecar(&d.join("seen.json"));
    assert_eq!(
        json["display"],
        serde_json::json!({"tonemap": "clip", "exposure_ev": 1.0})
    );
    let bytes = std::fs::read(d.join("seen.png")).unwrap();
    assert!(bytes.windows(15).any(|s| s == b"vsi:exposure_ev"));
    assert!(sidecar(&d.join("linear.json"))["display"].is_null());
}

#[test]
fn filmic_keeps_a_ten_times_overexposed_area_below_white_where_clip_saturates() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    render(d, "clip.png", &[]);
    render(d, "filmic.png", &["--tonemap", "filmic"]);
    let centre = 3 * ((H / 2) * W + W / 2);
    let (clip, filmic) = (rgb8(&d.join("clip.png")), rgb8(&d.join("filmic.png")));
    for c in 0..3 {
        assert_eq!(clip[centre + c], 255, "clip saturates");
        let f = filmic[centre + c];
        assert!((240..255).contains(&f), "filmic shows 10 x white as {f}");
    }
    let json = sidecar(&d.join("filmic.json"));
    assert_eq!(json["display"]["tonemap"], "filmic");
}

#[test]
fn video_frames_take_the_exposure_and_exr_frames_stay_linear() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::create_dir(d.join("in")).unwrap();
    let image = hdr_picture(d);
    for f in 0..2 {
        std::fs::copy(d.join(&image), d.join(format!("in/{f}.npy"))).unwrap();
    }
    let video = |out: &str, extra: &[&str]| {
        vsi()
            .current_dir(d)
            .args(["video", "normal", "--mono", "--frames", "in/%d.npy"])
            .args(["--distance-m", "6", "--arcmin-per-px", "1", "--quiet"])
            .args(["-o", out])
            .args(extra)
            .assert()
            .success();
    };
    video("exr/%d.exr", &[]);
    video("png/%d.png", &["--exposure", "1", "--tonemap", "clip"]);
    for f in 0..2 {
        let exr = linear(&d.join(format!("exr/{f}.exr")));
        let png = rgb8(&d.join(format!("png/{f}.png")));
        for (i, (p, e)) in png.iter().zip(&exr).enumerate() {
            assert_eq!(*p, one_stop_up(*e), "frame {f} sample {i}");
        }
    }
    let json = sidecar(&d.join("png/vsi-video.json"));
    assert_eq!(json["display"]["exposure_ev"], 1.0);
    assert!(sidecar(&d.join("exr/vsi-video.json"))["display"].is_null());
}

/// Runs vsi in `dir`, expects exit 2 with one line on stderr, and returns it.
fn refused(dir: &Path, args: &[&str]) -> String {
    let out = vsi().current_dir(dir).args(args).output().unwrap();
    let err = String::from_utf8(out.stderr).unwrap();
    assert_eq!(out.status.code(), Some(2), "vsi {args:?}: {err}");
    assert!(
        err.starts_with("vsi: error: ") && err.trim_end().lines().count() == 1,
        "vsi {args:?}: not one line: {err}"
    );
    err
}

#[test]
fn bad_exposures_and_flags_for_linear_output_exit_2_naming_the_flag() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let image = hdr_picture(d);
    std::fs::create_dir(d.join("in")).unwrap();
    std::fs::copy(d.join(&image), d.join("in/0.npy")).unwrap();
    let picture = [
        "--image",
        &image,
        "--distance-m",
        "6",
        "--arcmin-per-px",
        "1",
    ];
    let commands: [Vec<&str>; 5] = [
        [&["render", "normal"][..], &picture, &["-o", "o.png"]].concat(),
        vec!["chart", "-o", "o.png"],
        vec!["scene", "missing.toml", "-o", "o.png"],
        vec![
            "video",
            "normal",
            "--frames",
            "in/%d.npy",
            "--distance-m",
            "6",
            "--arcmin-per-px",
            "1",
            "-o",
            "o.mp4",
        ],
        [&["animate", "pupil", "normal"][..], &picture]
            .concat()
            .into_iter()
            .chain(["--from-mm", "3", "--to-mm", "4", "-o", "o.mp4"])
            .collect(),
    ];
    for cmd in &commands {
        for (value, shown) in [("nan", "NaN"), ("1e9", "1000000000"), ("-41", "-41")] {
            let err = refused(d, &[&cmd[..], &["--exposure", value]].concat());
            assert!(
                err.contains(&format!("--exposure {shown}")),
                "{cmd:?} {value}: {err}"
            );
        }
    }
    // EXR and NPY stay linear: the flags are refused rather than silently doing nothing.
    let err = refused(
        d,
        &[
            &["render", "normal"][..],
            &picture,
            &["-o", "o.exr", "--exposure", "2"],
        ]
        .concat(),
    );
    assert!(err.contains("o.exr") && err.contains("linear"), "{err}");
    let err = refused(d, &["chart", "-o", "c.npy", "--tonemap", "filmic"]);
    assert!(err.contains("--tonemap"), "{err}");
    // An unknown curve is clap's error, naming the flag (exit 2 too).
    let out = vsi()
        .current_dir(d)
        .args(["chart", "-o", "c.png", "--tonemap", "reinhard"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--tonemap"));
    // Nothing was written by the refused runs.
    for name in ["o.png", "o.exr", "o.mp4", "c.npy", "c.png"] {
        assert!(!d.join(name).exists(), "{name}");
    }
}
