//! `vsi eye` with CSV coefficient tables and the eye flags every command shares: every layout,
//! ordering and unit gives the same eye, side and mirroring, bad rows and missing flags
//! (exit code 2, one line naming the file, line and column or the flag), the refraction at
//! 555 nm, and `vsi psf` reading a CSV eye.

use std::fs;
use std::path::Path;

use assert_cmd::Command;
use predicates::prelude::*;
use serde_json::Value;

fn vsi() -> Command {
    Command::cargo_bin("vsi").unwrap()
}

fn info_json(eye: &str, extra: &[&str]) -> Value {
    let out = vsi()
        .args(["eye", "info", eye, "--json"])
        .args(extra)
        .assert()
        .success()
        .get_output()
        .stdout
        .clone();
    serde_json::from_slice(&out).unwrap()
}

fn num(v: &Value, key: &str) -> f64 {
    v[key]
        .as_f64()
        .unwrap_or_else(|| panic!("no number {key} in {v}"))
}

/// Runs `args`, expects exit code 2 and a single stderr line containing every `needle`.
fn bad_input(args: &[&str], needles: &[&str]) {
    let out = vsi().args(args).assert().code(2).get_output().clone();
    let err = String::from_utf8(out.stderr).unwrap();
    assert_eq!(err.trim_end().lines().count(), 1, "{args:?}: {err}");
    assert!(err.starts_with("vsi: error: "), "{err}");
    for n in needles {
        assert!(err.contains(n), "{args:?}: `{n}` not in {err}");
    }
}

/// `eye info --json` for a CSV file at 6 mm and 555 nm, with `extra` flags.
fn csv_info(path: &Path, extra: &[&str]) -> Value {
    let mut args = vec!["--csv-pupil-mm", "6", "--csv-wavelength-nm", "555"];
    args.extend_from_slice(extra);
    info_json(path.to_str().unwrap(), &args)
}

#[test]
fn csv_tables_in_every_layout_ordering_and_unit_describe_the_same_eye() {
    let dir = tempfile::tempdir().unwrap();
    let write = |name: &str, text: &str| {
        let p = dir.path().join(name);
        fs::write(&p, text).unwrap();
        p
    };
    // Oblique astigmatism 0.2, defocus 1.0, vertical coma 0.3 (ANSI unit-RMS, um).
    let ansi = csv_info(&write("ansi.csv", "j,c_um\n3,0.2\n4,1.0\n7,0.3\n"), &[]);
    let n = |n: f64, m0: bool| (if m0 { n + 1.0 } else { 2.0 * (n + 1.0) }).sqrt();
    let variants = [
        (
            "modes.csv",
            "n,m,c_um\n2,-2,0.2\n2,0,1.0\n3,-1,0.3\n".to_string(),
            vec![],
        ),
        (
            "semi.csv",
            "\u{feff}# export\nj;c_um\n3;0,2\n4;1,0\n7;0,3\n".to_string(),
            vec![],
        ),
        (
            "waves.csv",
            format!(
                "j,c\n3,{}\n4,{}\n7,{}\n",
                0.2 / 0.555,
                1.0 / 0.555,
                0.3 / 0.555
            ),
            vec!["--units", "waves"],
        ),
        (
            "noll.csv",
            "j,c\n5,0.2\n4,1.0\n7,0.3\n".to_string(),
            vec!["--csv-ordering", "noll"],
        ),
        (
            // Fringe: Z6 = rho^2 sin 2theta, Z4 = 2 rho^2 - 1, Z8 = coma sin, peak-normalised.
            "fringe.csv",
            format!(
                "j,c\n6,{}\n4,{}\n8,{}\n",
                0.2 * n(2.0, false),
                1.0 * n(2.0, true),
                0.3 * n(3.0, false)
            ),
            vec!["--csv-ordering", "fringe"],
        ),
        (
            // Malacara: U4 = rho^2 sin 2theta_M = 2xy, U5 = 2 rho^2 - 1, U9 = coma cos theta_M
            // (theta_M clockwise from +y, so cos theta_M = y / rho), un-normalised.
            "malacara.csv",
            format!(
                "j,c\n4,{}\n5,{}\n9,{}\n",
                0.2 * n(2.0, false),
                1.0 * n(2.0, true),
                0.3 * n(3.0, false)
            ),
            vec!["--csv-ordering", "malacara"],
        ),
        (
            "magaxis.csv",
            "n,m,magnitude_um,axis_deg\n2,2,0.2,45\n2,0,1.0,\n3,1,0.3,90\n".to_string(),
            vec![],
        ),
    ];
    for (name, text, flags) in variants {
        let v = csv_info(&write(name, &text), &flags);
        for key in ["rms_um", "M_D", "J0_D", "J45_D", "rms_higher_order_um"] {
            assert!(
                (num(&v, key) - num(&ansi, key)).abs() < 1e-9,
                "{name} {key}: {} vs {}",
                num(&v, key),
                num(&ansi, key)
            );
        }
    }
}

#[test]
fn side_is_recorded_and_mirroring_flips_horizontal_but_not_vertical_terms() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("os.csv");
    // x-tilt, y-tilt, vertical coma, horizontal coma.
    fs::write(&csv, "j,c_um\n1,0.1\n2,0.2\n7,0.3\n8,0.4\n").unwrap();
    let plain = csv_info(&csv, &["--coefficients", "--side", "OS"]);
    assert_eq!(plain["side"], "OS");
    let flipped = csv_info(&csv, &["--coefficients", "--side", "OS", "--mirrored-x"]);
    let c = |v: &Value, j: usize| v["zernike_um"][j].as_f64().unwrap();
    assert_eq!(c(&flipped, 1), c(&plain, 1), "y-tilt");
    assert_eq!(c(&flipped, 2), -c(&plain, 2), "x-tilt");
    assert_eq!(c(&flipped, 7), c(&plain, 7), "vertical coma");
    assert_eq!(c(&flipped, 8), -c(&plain, 8), "horizontal coma");
    // Mirroring the written (mirrored) eye again gives the file's coefficients back.
    let once = dir.path().join("once.json");
    vsi()
        .args(["eye", "rescale", csv.to_str().unwrap(), "--pupil-mm", "6"])
        .args([
            "--csv-pupil-mm",
            "6",
            "--csv-wavelength-nm",
            "555",
            "--mirrored-x",
        ])
        .arg("-o")
        .arg(&once)
        .assert()
        .success();
    let twice = info_json(once.to_str().unwrap(), &["--coefficients", "--mirrored-x"]);
    assert_eq!(twice["zernike_um"], plain["zernike_um"]);
    // A side that contradicts the eye is bad input: the cataract preset is a left eye.
    bad_input(
        &["eye", "info", "cataract", "--side", "OD"],
        &["--side OD", "cataract", "OS"],
    );
}

#[test]
fn bad_csv_eye_input_exits_2_naming_file_line_column_or_flag() {
    let dir = tempfile::tempdir().unwrap();
    let write = |name: &str, text: &str| {
        let p = dir.path().join(name);
        fs::write(&p, text).unwrap();
        p.to_str().unwrap().to_string()
    };
    let flags = ["--csv-pupil-mm", "6", "--csv-wavelength-nm", "555"];
    let cases = [
        (
            "mode.csv",
            "n,m,c\n3,0,0.1\n",
            vec!["mode.csv", "line 2", "column `m`", "(3, 0)"],
        ),
        (
            "order.csv",
            "n,m,c\n22,0,0.1\n",
            vec!["order.csv", "line 2", "column `n`", "22"],
        ),
        (
            "num.csv",
            "j;c_um\n4;abc\n",
            vec!["num.csv", "line 2", "column `c_um`", "abc"],
        ),
        (
            "head.csv",
            "j,coef\n4,1\n",
            vec!["head.csv", "line 1", "column `header`", "coef"],
        ),
        (
            "axis.csv",
            "n,m,magnitude,axis\n3,1,0.2,north\n",
            vec!["axis.csv", "line 2", "column `axis`", "north"],
        ),
    ];
    for (name, text, needles) in cases {
        let path = write(name, text);
        let mut args = vec!["eye", "info", path.as_str()];
        args.extend_from_slice(&flags);
        bad_input(&args, &needles);
    }
    let ok = write("ok.csv", "j,c_um\n4,1\n");
    bad_input(
        &["eye", "info", &ok, "--csv-pupil-mm", "6"],
        &["--csv-wavelength-nm"],
    );
    bad_input(
        &[
            "eye",
            "info",
            &ok,
            "--csv-pupil-mm",
            "-6",
            "--csv-wavelength-nm",
            "555",
        ],
        &["--csv-pupil-mm", "-6"],
    );
    bad_input(
        &[
            "eye",
            "info",
            &ok,
            "--units",
            "waves",
            "--csv-pupil-mm",
            "6",
            "--csv-wavelength-nm",
            "555",
        ],
        // The header says micrometres; the flag says waves.
        &["ok.csv", "column `header`", "waves"],
    );
}

#[test]
fn info_gives_the_refraction_wavelength_and_the_refraction_at_555_nm() {
    // The keratoconus preset is measured at 470 nm; the chromatic eye is about 0.62 D less
    // myopic at 555 nm (Thibos et al. 1992), with the same cylinder and axis.
    let v = info_json("keratoconus", &[]);
    assert_eq!(num(&v, "refraction_wavelength_nm"), 470.0);
    let at = &v["refraction_at_555nm"];
    let rx = |l: f64| 1.68524 - 0.63346 / (l / 1000.0 - 0.21410);
    let shift = rx(555.0) - rx(470.0);
    assert!((shift - 0.617).abs() < 0.01, "{shift}");
    assert!((num(at, "M_D") - (num(&v, "M_D") + shift)).abs() < 1e-9);
    assert!((num(at, "sphere_D") - (num(&v, "sphere_D") + shift)).abs() < 1e-9);
    assert_eq!(num(at, "cylinder_D"), num(&v, "cylinder_D"));
    assert_eq!(num(at, "axis_deg"), num(&v, "axis_deg"));
    vsi()
        .args(["eye", "info", "keratoconus"])
        .assert()
        .success()
        .stdout(predicate::str::contains("at 470 nm"))
        .stdout(predicate::str::contains(
            "at 555 nm    S -2.27 C -0.46 x 19",
        ));
}

#[test]
fn psf_takes_a_csv_eye_with_its_flags() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("kc.csv");
    fs::write(&csv, "n,m,c_um\n2,0,0.5\n3,-1,0.2\n").unwrap();
    let out = dir.path().join("psf.npy");
    let run = |extra: &[&str]| {
        vsi()
            .args([
                "psf",
                csv.to_str().unwrap(),
                "--arcmin-per-px",
                "1",
                "--size",
                "31",
            ])
            .args(extra)
            .arg("-o")
            .arg(&out)
            .assert()
    };
    run(&["--csv-pupil-mm", "4", "--csv-wavelength-nm", "555"]).success();
    assert!(out.is_file());
    let err = run(&[]).code(2).get_output().stderr.clone();
    let err = String::from_utf8(err).unwrap();
    assert!(
        err.contains("kc.csv") && err.contains("--csv-pupil-mm"),
        "{err}"
    );
}
