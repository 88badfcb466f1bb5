//! Errors the audit of 2026-12-22 found without the flag or its value, each exiting 2 with
//! one line that names what to change.

use std::path::Path;

use assert_cmd::Command;

/// Runs vsi in `dir`, expecting exit 2 and nothing written; returns stderr.
fn refused(dir: &Path, args: &[&str]) -> String {
    let out = Command::cargo_bin("vsi")
        .unwrap()
        .current_dir(dir)
        .args(args)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2), "vsi {args:?}: {out:?}");
    assert!(
        !dir.join("out.png").exists(),
        "vsi {args:?} wrote its output"
    );
    String::from_utf8(out.stderr).unwrap()
}

/// CRC-32 (ISO-HDLC) of `bytes`, as a PNG chunk's.
fn crc32(bytes: &[u8]) -> u32 {
    let mut c = !0u32;
    for &b in bytes {
        c ^= b as u32;
        for _ in 0..8 {
            c = if c & 1 != 0 {
                (c >> 1) ^ 0xEDB8_8320
            } else {
                c >> 1
            };
        }
    }
    !c
}

#[test]
fn errors_name_the_flag_and_value_that_make_a_picture_unusable() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    image::RgbImage::new(1, 50)
        .save(d.join("thin.png"))
        .unwrap();
    image::RgbImage::new(40, 30)
        .save(d.join("small.png"))
        .unwrap();
    let render = |picture: &str, fov: &str| {
        refused(
            d,
            &[
                "render",
                "normal",
                "--image",
                picture,
                "--distance-m",
                "2",
                "--fov-deg",
                fov,
                "-o",
                "out.png",
            ],
        )
    };
    // One pixel across 40 degrees: the flag was "the angular flag given".
    let e = render("thin.png", "40");
    assert!(e.contains("--fov-deg 40 makes a pixel 2163"), "{e}");
    // 0 was said to be "between 0 and 180".
    let e = render("small.png", "0");
    assert!(e.contains("more than 0 and less than 180"), "{e}");
    // A PNG header of 4294967295 x 4294967295: "Memory limit exceeded" and no more.
    let mut ihdr = b"IHDR".to_vec();
    ihdr.extend([0xFF; 8]);
    ihdr.extend([8, 2, 0, 0, 0]);
    let mut png = b"\x89PNG\r\n\x1a\n\0\0\0\x0d".to_vec();
    png.extend(&ihdr);
    png.extend(crc32(&ihdr).to_be_bytes());
    std::fs::write(d.join("huge.png"), png).unwrap();
    let e = render("huge.png", "40");
    assert!(
        e.contains("huge.png: its header asks for a picture too large"),
        "{e}"
    );
}

#[test]
fn psf_and_chart_errors_name_their_flags() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let psf = |arcmin: &str, size: &str| {
        refused(
            d,
            &[
                "psf",
                "normal",
                "--arcmin-per-px",
                arcmin,
                "--size",
                size,
                "-o",
                "out.png",
            ],
        )
    };
    let e = psf("0", "255");
    assert!(e.contains("--arcmin-per-px: "), "{e}");
    let e = psf("0.5", "256");
    assert!(e.contains("--size 256: "), "{e}");
    let e = refused(
        d,
        &[
            "chart",
            "--display-ppi",
            "100000",
            "--viewing-distance-m",
            "100",
            "-o",
            "out.png",
        ],
    );
    assert!(
        e.contains("--display-ppi 100000 with --viewing-distance-m 100: the chart would be"),
        "{e}"
    );
}
