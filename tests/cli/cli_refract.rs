//! `vsi eye refract` and the visual metrics of `vsi psf` end to end: a pure sphero-cylinder
//! comes back by every method, through-focus tables and plots, and bad flags (exit code 2,
//! one line naming the flag and value).

use std::fs;

use assert_cmd::Command;
use serde_json::Value;

fn vsi() -> Command {
    Command::cargo_bin("vsi").unwrap()
}

fn tmp(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("vsi-refract-{}-{name}", std::process::id()));
    fs::create_dir_all(&dir).unwrap();
    dir
}

fn json(args: &[&str]) -> Value {
    let out = vsi()
        .args(args)
        .assert()
        .success()
        .get_output()
        .stdout
        .clone();
    serde_json::from_slice(&out).unwrap()
}

/// Runs `args`, expects exit code 2 and one stderr line containing every `needle`.
fn bad_input(args: &[&str], needles: &[&str]) {
    let out = vsi().args(args).assert().code(2).get_output().clone();
    let err = String::from_utf8(out.stderr).unwrap();
    assert_eq!(err.trim_end().lines().count(), 1, "{args:?}: {err}");
    for n in needles {
        assert!(err.contains(n), "{args:?}: `{n}` not in {err}");
    }
}

#[test]
fn a_sphero_cylinder_from_rx_is_refracted_back_by_every_method() {
    let dir = tmp("rx");
    let eye = dir.join("e.json");
    let eye_s = eye.to_str().unwrap();
    vsi()
        .args([
            "eye", "from-rx", "--sphere", "-2", "--cyl", "-1", "--axis", "30",
        ])
        .args(["--pupil-mm", "6", "-o", eye_s])
        .assert()
        .success();
    let v = json(&["eye", "refract", eye_s, "--json"]);
    assert_eq!(v["pupil_mm"].as_f64(), Some(6.0));
    assert_eq!(v["wavelength_nm"].as_f64(), Some(555.0));
    let methods = v["methods"].as_array().unwrap();
    let names: Vec<&str> = methods
        .iter()
        .map(|m| m["method"].as_str().unwrap())
        .collect();
    assert_eq!(names, ["minimum_rms", "paraxial", "vsotf", "vsx", "ns"]);
    for m in methods {
        let f = |k: &str| m[k].as_f64().unwrap_or_else(|| panic!("{k} in {m}"));
        assert!((f("sphere_D") + 2.0).abs() < 0.01, "{m}");
        assert!((f("cylinder_D") + 1.0).abs() < 0.01, "{m}");
        assert!((f("axis_deg") - 30.0).abs() < 1.0, "{m}");
    }
    // The table names every method.
    let out = vsi().args(["eye", "refract", eye_s]).assert().success();
    let text = String::from_utf8(out.get_output().stdout.clone()).unwrap();
    for n in names {
        assert!(text.contains(n), "{text}");
    }
    assert!(text.contains("-2.00") && text.contains("-1.00"), "{text}");
    fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn psf_json_has_visual_metrics_and_a_through_focus_table_and_plot() {
    let dir = tmp("focus");
    let out = dir.join("p.npy");
    let plot = dir.join("focus.png");
    let args = [
        "psf",
        "ideal",
        "--pupil-mm",
        "3",
        "--arcmin-per-px",
        "0.5",
        "--size",
        "63",
        "--wavelength-nm",
        "555",
    ];
    let v = json(
        &[
            &args[..],
            &[
                "-o",
                out.to_str().unwrap(),
                "--json",
                "--through-focus",
                "-1:1:0.5",
            ],
            &["--through-focus-plot", plot.to_str().unwrap()],
        ]
        .concat(),
    );
    for k in ["vsotf", "vsx", "ns"] {
        let x = v[k].as_f64().unwrap();
        assert!((x - 1.0).abs() < 1e-6, "{k} {v}");
    }
    let tf = v["through_focus"].as_array().unwrap();
    assert_eq!(tf.len(), 5);
    let at = |i: usize, k: &str| tf[i][k].as_f64().unwrap();
    assert_eq!(at(0, "defocus_D"), -1.0);
    // Best at focus, falling either side, symmetric for a perfect eye.
    for k in ["strehl", "vsotf", "vsx", "ns"] {
        assert!(at(2, k) > at(1, k) && at(1, k) > at(0, k), "{k}: {v}");
        assert!((at(1, k) - at(3, k)).abs() < 1e-6, "{k}: {v}");
    }
    assert!(image::open(&plot).unwrap().width() > 0);
    // Without --json, a table on stdout.
    let o = vsi()
        .args(args)
        .args(["-o", out.to_str().unwrap(), "--through-focus", "0:0.5:0.25"])
        .assert()
        .success();
    let text = String::from_utf8(o.get_output().stdout.clone()).unwrap();
    assert!(
        text.contains("vsotf") && text.lines().count() == 4,
        "{text}"
    );
    fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bad_flags_exit_2_naming_flag_and_value() {
    let dir = tmp("bad");
    let out = dir.join("p.npy");
    let o = out.to_str().unwrap();
    let psf = [
        "psf",
        "ideal",
        "--arcmin-per-px",
        "0.5",
        "--size",
        "31",
        "-o",
        o,
    ];
    for (tf, why) in [
        ("1:0:0.1", "1:0:0.1"),
        ("0:1:0", "STEP"),
        ("0:1:-1", "STEP"),
        ("a:1:0.1", "`a`"),
        ("0:1", "A:B:STEP"),
        ("-10:10:0.01", "positions"),
    ] {
        bad_input(
            &[&psf[..], &["--through-focus", tf]].concat(),
            &["--through-focus", why],
        );
    }
    bad_input(
        &[&psf[..], &["--through-focus-plot", "x.png"]].concat(),
        &["--through-focus-plot", "--through-focus"],
    );
    bad_input(
        &["eye", "refract", "normal", "--wavelength-nm", "2000"],
        &["--wavelength-nm", "2000"],
    );
    bad_input(
        &["eye", "refract", "normal", "--pupil-mm", "9"],
        &["--pupil-mm", "9"],
    );
    bad_input(&["eye", "refract", "no-such-eye"], &["no-such-eye"]);
    assert!(!out.exists());
    fs::remove_dir_all(&dir).unwrap();
}
