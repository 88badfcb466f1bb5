//! `vsi psf` end to end: outputs, JSON figures, plot, and refusal of bad input.

use assert_cmd::Command;

fn vsi() -> Command {
    Command::cargo_bin("vsi").unwrap()
}

#[test]
fn keratoconus_psf_to_npy_with_json() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("kc.npy");
    let a = vsi()
        .args([
            "psf",
            "keratoconus",
            "--arcmin-per-px",
            "0.5",
            "--size",
            "255",
            "-o",
        ])
        .arg(&out)
        .arg("--json")
        .assert()
        .success();
    let stdout = String::from_utf8(a.get_output().stdout.clone()).unwrap();
    let v: serde_json::Value = serde_json::from_str(stdout.trim()).unwrap();
    for key in [
        "method",
        "arcmin_per_px",
        "size",
        "strehl",
        "strehl_center",
        "rms_um",
        "ee50_arcmin",
        "ee80_arcmin",
        "energy_outside_window",
    ] {
        assert!(!v[key].is_null(), "{key} missing in {v}");
    }
    assert_eq!(v["size"], 255);
    assert_eq!(v["method"], "wave");
    let arr = vsi_io::npy::read_npy(&out).unwrap();
    assert_eq!(arr.shape, vec![255, 255]);
    let sum: f64 = arr.data.iter().sum();
    assert!((sum - 1.0).abs() < 1e-9);
}

#[test]
fn rgb_png_exr_and_plot() {
    let dir = tempfile::tempdir().unwrap();
    let npy = dir.path().join("n.npy");
    vsi()
        .args([
            "psf",
            "normal",
            "--arcmin-per-px",
            "1",
            "--size",
            "31",
            "--rgb",
            "-o",
        ])
        .arg(&npy)
        .assert()
        .success();
    let arr = vsi_io::npy::read_npy(&npy).unwrap();
    assert_eq!(arr.shape, vec![31, 31, 3]);
    for c in 0..3 {
        let s: f64 = arr.data.iter().skip(c).step_by(3).sum();
        assert!((s - 1.0).abs() < 1e-9);
    }
    let png = dir.path().join("n.png");
    let plot = dir.path().join("plot.png");
    vsi()
        .args([
            "psf",
            "normal",
            "--arcmin-per-px",
            "1",
            "--size",
            "31",
            "--method",
            "geometric",
        ])
        .args(["--rays", "10000", "--object-D", "-0.5", "-o"])
        .arg(&png)
        .arg("--plot")
        .arg(&plot)
        .assert()
        .success();
    assert!(png.exists() && plot.exists());
    let exr = dir.path().join("n.exr");
    vsi()
        .args([
            "psf",
            "ideal",
            "--arcmin-per-px",
            "0.5",
            "--size",
            "15",
            "--pupil-mm",
            "3",
            "-o",
        ])
        .arg(&exr)
        .assert()
        .success();
    assert!(exr.exists());
}

#[test]
fn bad_input_is_one_line_and_exit_code_2_with_no_output() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("x.npy");
    let cases: &[&[&str]] = &[
        &["--arcmin-per-px", "0.5", "--size", "254"],
        &["--arcmin-per-px", "0.5", "--size", "5001"],
        &["--arcmin-per-px", "0", "--size", "31"],
        &["--arcmin-per-px", "-1", "--size", "31"],
        &["--arcmin-per-px", "nan", "--size", "31"],
        &["--arcmin-per-px", "0.5", "--size", "31", "--pupil-mm", "11"],
        &["--arcmin-per-px", "0.5", "--size", "31", "--pupil-mm", "0"],
        &["--arcmin-per-px", "0.5", "--size", "31", "--pupil-mm", "-2"],
        &[
            "--arcmin-per-px",
            "0.5",
            "--size",
            "31",
            "--wavelength-nm",
            "300",
        ],
        &[
            "--arcmin-per-px",
            "0.5",
            "--size",
            "31",
            "--wavelength-nm",
            "inf",
        ],
        &[
            "--arcmin-per-px",
            "0.5",
            "--size",
            "31",
            "--object-D",
            "nan",
        ],
    ];
    for args in cases {
        let a = vsi()
            .args(["psf", "keratoconus"])
            .args(*args)
            .arg("-o")
            .arg(&out)
            .assert()
            .code(2);
        let err = String::from_utf8(a.get_output().stderr.clone()).unwrap();
        assert_eq!(err.trim_end().lines().count(), 1, "{args:?}: {err}");
        assert!(err.starts_with("vsi: error:"), "{err}");
        assert!(!out.exists());
    }
}
