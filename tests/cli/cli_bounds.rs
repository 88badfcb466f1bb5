//! Issue 10, "Bound the work by what the input needs" and "Plausible values, and messages
//! that name the flag": each wild input exits 2 at once with one line that names the flag or
//! field and its range, instead of hanging, allocating gigabytes, or printing "RMS inf".

use std::path::Path;
use std::time::{Duration, Instant};

use assert_cmd::Command;

/// Long enough for a slow shared machine to start the binary; far shorter than the hangs
/// and allocations these inputs caused.
const FAST: Duration = Duration::from_secs(60);

fn vsi() -> Command {
    let mut c = Command::cargo_bin("vsi").unwrap();
    c.timeout(FAST);
    c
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

/// Runs vsi in `dir`, expects exit 2 (not a timeout, a panic or an abort) with one line on
/// stderr, and returns it.
fn bad(dir: &Path, args: &[&str]) -> String {
    let start = Instant::now();
    let out = vsi().current_dir(dir).args(args).output().unwrap();
    let err = String::from_utf8(out.stderr).unwrap();
    assert_eq!(out.status.code(), Some(2), "vsi {args:?}: {err}");
    assert!(
        err.starts_with("vsi: error: ") && err.trim_end().lines().count() == 1,
        "vsi {args:?}: not one line: {err}"
    );
    assert!(
        start.elapsed() < FAST,
        "vsi {args:?} took {:?}",
        start.elapsed()
    );
    err
}

fn eye_file(dir: &Path, name: &str, body: &str) -> String {
    std::fs::write(dir.join(name), body).unwrap();
    name.to_string()
}

/// A chart and its depth, as inputs for `vsi render`.
fn chart(dir: &Path) {
    ok(dir, &["chart", "--lines", "1.0", "-o", "c.png", "--quiet"]);
}

/// The CRC-32 of PNG chunks (ISO 3309), so a test can write a header-only PNG.
fn crc32(bytes: &[u8]) -> u32 {
    let mut crc = 0xffff_ffffu32;
    for &b in bytes {
        crc ^= b as u32;
        for _ in 0..8 {
            crc = if crc & 1 == 1 {
                (crc >> 1) ^ 0xedb8_8320
            } else {
                crc >> 1
            };
        }
    }
    !crc
}

/// A PNG of `w x h` that is only a signature, a header and no data: a small file claiming a
/// huge picture.
fn png_header_only(w: u32, h: u32) -> Vec<u8> {
    let mut ihdr = b"IHDR".to_vec();
    ihdr.extend_from_slice(&w.to_be_bytes());
    ihdr.extend_from_slice(&h.to_be_bytes());
    ihdr.extend_from_slice(&[8, 2, 0, 0, 0]);
    let mut png = b"\x89PNG\r\n\x1a\n".to_vec();
    png.extend_from_slice(&13u32.to_be_bytes());
    png.extend_from_slice(&ihdr);
    png.extend_from_slice(&crc32(&ihdr).to_be_bytes());
    // An empty data chunk: the decoder reads the header up to the first one.
    png.extend_from_slice(&0u32.to_be_bytes());
    png.extend_from_slice(b"IDAT");
    png.extend_from_slice(&crc32(b"IDAT").to_be_bytes());
    png
}

#[test]
fn spacing_d_of_1e_9_exits_2_fast_naming_spacing_d() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    chart(d);
    let args = [
        "render",
        "normal",
        "--image",
        "c.png",
        "--depth",
        "c-depth.exr",
        "-o",
        "o.png",
    ];
    for spacing in ["1e-9", "1e-10"] {
        let err = bad(d, &[&args[..], &["--spacing-D", spacing]].concat());
        assert!(err.contains("--spacing-D"), "{err}");
    }
    // A spacing in range whose planes would exceed the cap says how many it needs.
    std::fs::write(
        d.join("near.toml"),
        "[view]\nfov_deg = 6.0\nwidth = 32\nheight = 24\n[[object]]\ndistance_m = 0.1\nsize_m = [0.002, 0.002]\n",
    )
    .unwrap();
    let err = bad(
        d,
        &[
            "scene",
            "near.toml",
            "--eye",
            "normal",
            "--spacing-D",
            "0.001",
            "-o",
            "o.png",
        ],
    );
    assert!(
        err.contains("--spacing-D") && err.contains("planes"),
        "{err}"
    );
    assert!(!d.join("o.png").exists());
}

#[test]
fn coefficients_of_1e10_to_1e308_are_refused_at_entry_not_hung_in_next_smooth() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    chart(d);
    for c in ["1e10", "1e100", "1e308", "-5000"] {
        let eye = eye_file(
            d,
            "big.json",
            &format!(
                r#"{{"pupil_diameter_mm": 6, "wavelength_nm": 555, "zernike_um": [0, 0, 0, 0, {c}]}}"#
            ),
        );
        let err = bad(
            d,
            &[
                "psf",
                &eye,
                "--arcmin-per-px",
                "0.5",
                "--size",
                "31",
                "-o",
                "p.npy",
            ],
        );
        assert!(
            err.contains("zernike_um") && err.contains("1000 um"),
            "{c}: {err}"
        );
        let err = bad(
            d,
            &[
                "render",
                &eye,
                "--image",
                "c.png",
                "--depth",
                "c-depth.exr",
                "-o",
                "o.png",
            ],
        );
        assert!(err.contains("1000 um"), "{c}: {err}");
        // No "RMS inf, S NaN".
        let err = bad(d, &["eye", "info", &eye]);
        assert!(!err.contains("inf") && !err.contains("NaN"), "{err}");
    }
}

#[test]
fn a_wavelength_of_1e300_nm_is_refused_before_any_psf() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let eye = eye_file(
        d,
        "w.json",
        r#"{"pupil_diameter_mm": 6, "wavelength_nm": 1e300, "zernike_um": [0, 0, 0, 0, 0.1]}"#,
    );
    let err = bad(
        d,
        &[
            "psf",
            &eye,
            "--arcmin-per-px",
            "0.5",
            "--size",
            "31",
            "-o",
            "p.npy",
        ],
    );
    assert!(
        err.contains("wavelength_nm") && err.contains("380 to 1100 nm"),
        "{err}"
    );
}

#[test]
fn wavelength_nm_0_555_in_an_eye_file_asks_did_you_mean_nm() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let eye = eye_file(
        d,
        "um.toml",
        "pupil_diameter_mm = 6\nwavelength_nm = 0.555\nzernike_um = [0, 0, 0, 0, 0.1]\n",
    );
    let err = bad(d, &["eye", "info", &eye]);
    assert!(
        err.contains("wavelength_nm") && err.contains("did you mean 555 nm?"),
        "{err}"
    );
}

#[test]
fn a_pupil_of_1e9_mm_in_an_eye_file_is_refused_with_its_range() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let eye = eye_file(
        d,
        "p.json",
        r#"{"pupil_diameter_mm": 1e9, "wavelength_nm": 555, "zernike_um": [0]}"#,
    );
    let err = bad(d, &["eye", "info", &eye]);
    assert!(
        err.contains("pupil_diameter_mm") && err.contains("0.5 to 10 mm"),
        "{err}"
    );
    // The same ranges for a CSV table's flags.
    std::fs::write(d.join("t.csv"), "j,c_um\n4,0.1\n").unwrap();
    let err = bad(
        d,
        &[
            "eye",
            "info",
            "t.csv",
            "--csv-pupil-mm",
            "1e9",
            "--csv-wavelength-nm",
            "555",
        ],
    );
    assert!(
        err.contains("--csv-pupil-mm") && err.contains("0.5 to 10 mm"),
        "{err}"
    );
    let err = bad(
        d,
        &[
            "eye",
            "info",
            "t.csv",
            "--csv-pupil-mm",
            "6",
            "--csv-wavelength-nm",
            "0.555",
        ],
    );
    assert!(
        err.contains("--csv-wavelength-nm") && err.contains("did you mean"),
        "{err}"
    );
}

#[test]
fn from_rx_sphere_1e308_names_sphere() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let cases = [
        (
            "1e308",
            "0",
            "--sphere: must be -50 to 50 diopters, got 1e308",
        ),
        (
            "-2",
            "-1e308",
            "--cyl: must be -50 to 50 diopters, got -1e308",
        ),
        ("-51", "0", "--sphere: must be -50 to 50 diopters, got -51"),
    ];
    for (sphere, cyl, expected) in cases {
        let args = [
            "eye",
            "from-rx",
            "--sphere",
            sphere,
            "--cyl",
            cyl,
            "--axis",
            "90",
            "--pupil-mm",
            "6",
            "-o",
            "e.json",
        ];
        let err = bad(d, &args);
        assert!(err.contains(expected), "{err}");
        assert!(!err.contains("Zernike coefficient"), "{err}");
    }
    let err = bad(
        d,
        &[
            "eye",
            "from-rx",
            "--sphere",
            "-2",
            "--pupil-mm",
            "1e-300",
            "-o",
            "e.json",
        ],
    );
    assert!(
        err.contains("--pupil-mm") && err.contains("0.5 to 10 mm"),
        "{err}"
    );
    assert!(!d.join("e.json").exists());
}

#[test]
fn pupil_mm_1e_9_names_the_flag_not_object_d() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    for pupil in ["1e-9", "1e-300", "0.1"] {
        let err = bad(
            d,
            &[
                "chart",
                "--lines",
                "1.0",
                "--eye",
                "normal",
                "--pupil-mm",
                pupil,
                "-o",
                "c.png",
            ],
        );
        assert!(err.contains("--pupil-mm") && err.contains("0.5"), "{err}");
        assert!(!err.contains("object_D"), "{err}");
        // eye info --pupil-mm 1e-300 gave nulls in JSON.
        let err = bad(d, &["eye", "info", "normal", "--pupil-mm", pupil, "--json"]);
        assert!(
            err.contains("--pupil-mm") && err.contains("0.5 to 10 mm"),
            "{err}"
        );
    }
}

#[test]
fn size_minus_1_and_age_minus_5_parse_as_numbers_and_fail_on_range() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let err = bad(
        d,
        &[
            "psf",
            "normal",
            "--arcmin-per-px",
            "0.5",
            "--size",
            "-1",
            "-o",
            "p.npy",
        ],
    );
    assert!(err.contains("--size: must be 1 to 1023, got -1"), "{err}");
    assert!(!err.contains("unexpected argument"), "{err}");
    for age in ["-5", "1e308", "121"] {
        let err = bad(
            d,
            &[
                "chart", "--lines", "1.0", "--eye", "normal", "--age", age, "-o", "c.png",
            ],
        );
        assert!(
            err.contains("--age") && err.contains("between 0 and 120 years"),
            "{age}: {err}"
        );
    }
}

#[test]
fn every_count_has_a_documented_maximum_named_with_its_flag() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(
        d.join("s.toml"),
        "[view]\nfov_deg = 6.0\nwidth = 16\nheight = 12\n[[object]]\nshape = \"plane\"\ndistance_m = 2.0\n",
    )
    .unwrap();
    let cases: [(&[&str], &str, &str); 7] = [
        (
            &[
                "scene",
                "s.toml",
                "--eye",
                "normal",
                "--reference",
                "--pupil-samples",
                "1000000000",
                "-o",
                "o.png",
            ],
            "--pupil-samples",
            "1 to 16384",
        ),
        (
            &[
                "scene",
                "s.toml",
                "--eye",
                "normal",
                "--reference",
                "--pupil-samples",
                "0",
                "-o",
                "o.png",
            ],
            "--pupil-samples",
            "1 to 16384",
        ),
        (
            &[
                "psf",
                "normal",
                "--arcmin-per-px",
                "0.5",
                "--size",
                "1000001",
                "-o",
                "p.npy",
            ],
            "--size",
            "1 to 1023",
        ),
        (
            &[
                "psf",
                "normal",
                "--arcmin-per-px",
                "0.5",
                "--size",
                "31",
                "--rays",
                "1000000000",
                "-o",
                "p.npy",
            ],
            "--rays",
            "1 to 33554432",
        ),
        (
            &["chart", "--eye", "normal", "--rays", "0", "-o", "c.png"],
            "--rays",
            "1 to 33554432",
        ),
        (
            &["chart", "--width", "1000000000", "-o", "c.png"],
            "--width",
            "1 to 16384",
        ),
        (
            &["chart", "--lines", "1e300:-1e300", "-o", "c.png"],
            "--lines",
            "outside -0.5 to 2",
        ),
    ];
    for (args, flag, range) in cases {
        let err = bad(d, args);
        assert!(err.contains(flag) && err.contains(range), "{args:?}: {err}");
    }
    // vsi eye fit --order and vsi eye slopes --lenslet-mm.
    std::fs::write(d.join("s.csv"), "x_mm,y_mm,slope_x,slope_y\n0,0,0,0\n").unwrap();
    let err = bad(
        d,
        &[
            "eye",
            "fit",
            "s.csv",
            "--pupil-mm",
            "6",
            "--order",
            "99",
            "-o",
            "e.json",
        ],
    );
    assert!(err.contains("--order") && err.contains("1 to 30"), "{err}");
    let err = bad(
        d,
        &[
            "eye",
            "slopes",
            "normal",
            "--lenslet-mm",
            "1e-6",
            "-o",
            "s2.csv",
        ],
    );
    assert!(
        err.contains("--lenslet-mm") && err.contains("1000000"),
        "{err}"
    );
}

#[test]
fn slopes_of_1e308_are_refused_instead_of_writing_an_infinite_residual() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    ok(d, &["eye", "slopes", "normal", "-o", "s.csv"]);
    let text = std::fs::read_to_string(d.join("s.csv")).unwrap();
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    let row = lines
        .iter()
        .position(|l| l.starts_with(|c: char| c == '-' || c.is_ascii_digit()))
        .unwrap();
    let cells: Vec<&str> = lines[row].split(',').collect();
    lines[row] = format!("{},{},1e308,{}", cells[0], cells[1], cells[3]);
    std::fs::write(d.join("s.csv"), lines.join("\n")).unwrap();
    let err = bad(
        d,
        &["eye", "fit", "s.csv", "--pupil-mm", "6", "-o", "e.json"],
    );
    assert!(
        err.contains("slope_x") && err.contains("1000 mrad"),
        "{err}"
    );
    assert!(!d.join("e.json").exists());
}

#[test]
fn a_pfm_with_a_nan_scale_says_so() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    chart(d);
    let mut pfm = b"Pf\n2 2\nnan\n".to_vec();
    pfm.extend_from_slice(&[0u8; 16]);
    std::fs::write(d.join("d.pfm"), pfm).unwrap();
    let err = bad(
        d,
        &[
            "render", "normal", "--image", "c.png", "--depth", "d.pfm", "-o", "o.png",
        ],
    );
    assert!(err.contains("scale") && err.contains("nan"), "{err}");
}

#[test]
fn a_pfm_header_of_4294967296_squared_does_not_wrap_past_the_pixel_limit() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    chart(d);
    std::fs::write(d.join("d.pfm"), b"Pf\n4294967296 4294967296\n-1\n\0\0\0\0").unwrap();
    let err = bad(
        d,
        &[
            "render", "normal", "--image", "c.png", "--depth", "d.pfm", "-o", "o.png",
        ],
    );
    assert!(
        err.contains("4294967296 x 4294967296") && err.contains("pixels"),
        "{err}"
    );
}

#[test]
fn a_20000_px_scene_texture_is_refused_by_the_decode_limits() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(d.join("huge.png"), png_header_only(20000, 20000)).unwrap();
    std::fs::write(
        d.join("t.toml"),
        "[view]\nfov_deg = 6.0\nwidth = 16\nheight = 12\n[[object]]\ndistance_m = 2.0\n\
         size_m = [1.0, 1.0]\ntexture = { type = \"image\", path = \"huge.png\" }\n",
    )
    .unwrap();
    let err = bad(d, &["scene", "t.toml", "-o", "o.png"]);
    assert!(
        err.contains("huge.png") && err.contains("20000 x 20000") && err.contains("pixels"),
        "{err}"
    );
    // The same file as a picture to render.
    let err = bad(
        d,
        &[
            "render",
            "normal",
            "--image",
            "huge.png",
            "--distance-m",
            "2",
            "--fov-deg",
            "5",
            "-o",
            "o.png",
        ],
    );
    assert!(err.contains("20000 x 20000"), "{err}");
}
