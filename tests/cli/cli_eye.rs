//! The `vsi eye` commands end to end: outputs, round trips, and bad input (exit code 2, one
//! line naming the file and field, no output file left behind).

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

fn only_files(dir: &Path) -> Vec<String> {
    let mut v: Vec<_> = fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

#[test]
fn list_names_every_preset_with_its_source() {
    let out = vsi()
        .args(["eye", "list"])
        .assert()
        .success()
        .get_output()
        .stdout
        .clone();
    let text = String::from_utf8(out).unwrap();
    for name in [
        "ideal",
        "normal",
        "myopia",
        "astigmatism",
        "keratoconus",
        "post-lasik",
        "presbyopic-lasik",
        "cataract",
    ] {
        assert!(text.lines().any(|l| l.starts_with(name)), "{name}");
    }
    assert!(text.contains("Thibos") && text.contains("VisSimFramework"));
}

#[test]
fn info_json_has_the_documented_keys_and_keratoconus_values() {
    let v = info_json("keratoconus", &[]);
    for key in [
        "pupil_diameter_mm",
        "wavelength_nm",
        "rms_um",
        "rms_higher_order_um",
        "M_D",
        "J0_D",
        "J45_D",
        "sphere_D",
        "cylinder_D",
        "axis_deg",
    ] {
        assert!(v[key].is_number(), "{key}");
    }
    assert_eq!(num(&v, "pupil_diameter_mm"), 5.0);
    assert_eq!(num(&v, "wavelength_nm"), 470.0);
    assert!((num(&v, "M_D") + 3.1).abs() < 0.05);
    assert!(num(&v, "cylinder_D") < -0.2);
    assert!((num(&v, "rms_higher_order_um") - 0.894).abs() < 0.002);
}

#[test]
fn refraction_presets_read_back_their_prescriptions() {
    let m = info_json("myopia", &[]);
    assert!((num(&m, "M_D") + 2.0).abs() < 1e-12);
    let a = info_json("astigmatism", &[]);
    assert!((num(&a, "sphere_D") + 1.0).abs() < 1e-12);
    assert!((num(&a, "cylinder_D") + 1.5).abs() < 1e-12);
    assert!((num(&a, "axis_deg") - 90.0).abs() < 1e-9);
    vsi()
        .args(["eye", "info", "astigmatism"])
        .assert()
        .success()
        .stdout(predicate::str::contains("S -1.00 C -1.50 x 90"));
    // Refraction does not depend on the pupil for a pure sphero-cylinder.
    let small = info_json("astigmatism", &["--pupil-mm", "3"]);
    assert!((num(&small, "cylinder_D") + 1.5).abs() < 1e-12);
    assert_eq!(num(&small, "pupil_diameter_mm"), 3.0);
}

#[test]
fn from_rx_round_trips_the_published_example() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("rx.json");
    vsi()
        .args([
            "eye", "from-rx", "--sphere", "-6", "--cyl", "-3", "--axis", "102",
        ])
        .args(["--pupil-mm", "5", "-o"])
        .arg(&out)
        .assert()
        .success()
        .stdout(predicate::str::contains("c(2,0) 6.76582 um"));
    let file: Value = serde_json::from_str(&fs::read_to_string(&out).unwrap()).unwrap();
    let c = file["zernike_um"].as_array().unwrap();
    let c = |j: usize| c[j].as_f64().unwrap();
    assert!((c(4) - 6.76582).abs() < 5e-6);
    assert!((c(5) - 1.74822).abs() < 5e-6);
    assert!((c(3) - 0.77836).abs() < 5e-6);
    let v = info_json(out.to_str().unwrap(), &[]);
    assert!((num(&v, "sphere_D") + 6.0).abs() < 1e-12);
    assert!((num(&v, "cylinder_D") + 3.0).abs() < 1e-12);
    assert!((num(&v, "axis_deg") - 102.0).abs() < 1e-10);
}

#[test]
fn generated_slopes_fit_back_to_the_eye() {
    let dir = tempfile::tempdir().unwrap();
    let slopes = dir.path().join("post-lasik.csv");
    let fitted = dir.path().join("fit.json");
    vsi()
        .args(["eye", "slopes", "post-lasik", "--lenslet-mm", "0.5", "-o"])
        .arg(&slopes)
        .assert()
        .success();
    vsi()
        .args(["eye", "fit"])
        .arg(&slopes)
        .args([
            "--pupil-mm",
            "6",
            "--order",
            "6",
            "--lenslet-mm",
            "0.5",
            "--wavelength-nm",
            "460",
        ])
        .args(["--side", "OD", "-o"])
        .arg(&fitted)
        .assert()
        .success()
        .stdout(predicate::str::contains("condition number"));
    let truth = info_json("post-lasik", &[]);
    let fit = info_json(fitted.to_str().unwrap(), &[]);
    for key in ["rms_um", "rms_higher_order_um", "M_D", "J0_D", "J45_D"] {
        assert!((num(&truth, key) - num(&fit, key)).abs() < 1e-9, "{key}");
    }
    let file: Value = serde_json::from_str(&fs::read_to_string(&fitted).unwrap()).unwrap();
    assert_eq!(file["eye"], "OD");
    assert_eq!(file["zernike_um"].as_array().unwrap().len(), 28);
    // A smaller fit pupil drops the outer lenslets with a warning saying how many.
    let small = dir.path().join("small.json");
    vsi()
        .args(["eye", "fit"])
        .arg(&slopes)
        .args(["--pupil-mm", "4", "-o"])
        .arg(&small)
        .assert()
        .success()
        .stderr(predicate::str::is_match("warning: .*dropped [0-9]+ of 112 lenslets").unwrap());
}

#[test]
fn eye_files_in_toml_noll_and_csv_agree() {
    let dir = tempfile::tempdir().unwrap();
    let ansi = dir.path().join("a.json");
    let noll = dir.path().join("n.toml");
    let csv = dir.path().join("c.csv");
    fs::write(
        &ansi,
        r#"{"pupil_diameter_mm": 6, "wavelength_nm": 555, "zernike_um": {"3": 0.2, "4": 1.0, "12": 0.1}}"#,
    )
    .unwrap();
    // ANSI 3 = Noll 5, ANSI 4 = Noll 4, ANSI 12 = Noll 11.
    fs::write(
        &noll,
        "pupil_diameter_mm = 6\nwavelength_nm = 555\nordering = \"noll\"\n[zernike_um]\n5 = 0.2\n4 = 1.0\n11 = 0.1\n",
    )
    .unwrap();
    fs::write(&csv, "j,c_um\n3,0.2\n4,1.0\n12,0.1\n").unwrap();
    let a = info_json(ansi.to_str().unwrap(), &[]);
    let n = info_json(noll.to_str().unwrap(), &[]);
    let c = info_json(
        csv.to_str().unwrap(),
        &["--csv-pupil-mm", "6", "--csv-wavelength-nm", "555"],
    );
    for key in ["rms_um", "M_D", "J45_D", "rms_higher_order_um"] {
        assert_eq!(num(&a, key), num(&n, key), "{key}");
        assert_eq!(num(&a, key), num(&c, key), "{key}");
    }
    bad_input(
        &["eye", "info", csv.to_str().unwrap()],
        &["c.csv", "--csv-pupil-mm"],
    );
}

#[test]
fn rescale_refuses_a_larger_pupil_unless_allowed() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("r.json");
    let o = out.to_str().unwrap();
    bad_input(
        &["eye", "rescale", "normal", "--pupil-mm", "7", "-o", o],
        &["--pupil-mm 7", "--allow-extrapolation"],
    );
    assert!(!out.exists());
    vsi()
        .args([
            "eye",
            "rescale",
            "normal",
            "--pupil-mm",
            "7",
            "--allow-extrapolation",
            "-o",
            o,
        ])
        .assert()
        .success()
        .stderr(predicate::str::contains("warning"));
    // An order-4 eye: the top spherical term scales exactly as c'(4,0) = e^4 c(4,0).
    let src = dir.path().join("o4.json");
    fs::write(
        &src,
        r#"{"pupil_diameter_mm": 6, "wavelength_nm": 555, "zernike_um": {"4": 1.0, "12": 0.3, "7": 0.1}}"#,
    )
    .unwrap();
    vsi()
        .args([
            "eye",
            "rescale",
            src.to_str().unwrap(),
            "--pupil-mm",
            "4",
            "-o",
            o,
        ])
        .assert()
        .success();
    let file: Value = serde_json::from_str(&fs::read_to_string(&out).unwrap()).unwrap();
    let c12 = file["zernike_um"][12].as_f64().unwrap();
    assert!((c12 - (4.0f64 / 6.0).powi(4) * 0.3).abs() < 1e-14);
    assert_eq!(file["pupil_diameter_mm"], 4.0);
}

#[test]
fn bad_eye_files_exit_2_naming_file_and_field() {
    let dir = tempfile::tempdir().unwrap();
    let write = |name: &str, text: &str| {
        let p = dir.path().join(name);
        fs::write(&p, text).unwrap();
        p.to_str().unwrap().to_string()
    };
    let cases = [
        (
            "missing.json",
            r#"{"wavelength_nm": 555, "zernike_um": [0]}"#,
            "pupil_diameter_mm",
        ),
        (
            "neg.json",
            r#"{"pupil_diameter_mm": -6, "wavelength_nm": 555, "zernike_um": [0]}"#,
            "pupil_diameter_mm",
        ),
        (
            "zero.json",
            r#"{"pupil_diameter_mm": 0, "wavelength_nm": 555, "zernike_um": [0]}"#,
            "pupil_diameter_mm",
        ),
        (
            "ord.json",
            r#"{"pupil_diameter_mm": 6, "wavelength_nm": 555, "zernike_um": [0], "ordering": "zemax"}"#,
            "ordering",
        ),
        (
            "range.json",
            r#"{"pupil_diameter_mm": 6, "wavelength_nm": 555, "zernike_um": {"100000": 1}}"#,
            "zernike_um.100000",
        ),
        (
            "nan.toml",
            "pupil_diameter_mm = 6\nwavelength_nm = nan\nzernike_um = [0.0]\n",
            "wavelength_nm",
        ),
        (
            "inf.toml",
            "pupil_diameter_mm = 6\nwavelength_nm = 555\nzernike_um = [0.0, -inf]\n",
            "zernike_um[1]",
        ),
    ];
    for (name, text, field) in cases {
        let path = write(name, text);
        bad_input(&["eye", "info", &path], &[name, field]);
    }
    bad_input(
        &["eye", "info", "keratokonus"],
        &["keratokonus", "did you mean `keratoconus`"],
    );
    bad_input(
        &["eye", "info", "nothere/eye.json"],
        &["nothere/eye.json", "no such eye file"],
    );
}

#[test]
fn bad_slope_files_exit_2_and_write_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out.json");
    let good: String = {
        let mut s = String::from("x_mm,y_mm,slope_x,slope_y\n");
        for i in 0..12 {
            for k in 0..12 {
                let (x, y) = (0.5 * i as f64 - 2.75, 0.5 * k as f64 - 2.75);
                s.push_str(&format!("{x},{y},{},{}\n", 0.1 * x, -0.2 * y));
            }
        }
        s
    };
    let cases: Vec<(&str, String, Vec<&str>)> = vec![
        ("empty.csv", String::new(), vec!["empty.csv", "empty"]),
        (
            "header.csv",
            "x_mm,y_mm,slope_x,slope_y\n".into(),
            vec!["header.csv", "no lenslet rows"],
        ),
        (
            "cols.csv",
            "x,y,sx,sy\n0,0,0,0\n".into(),
            vec!["cols.csv", "line 1", "wrong columns"],
        ),
        (
            "nan.csv",
            good.clone() + "9,9,nan,0\n",
            vec!["nan.csv", "line 146", "slope_x"],
        ),
        (
            "dup.csv",
            good.clone() + "-2.75,-2.75,1,1\n",
            vec!["dup.csv", "line 146", "duplicates line 2"],
        ),
        (
            "few.csv",
            "x_mm,y_mm,slope_x,slope_y\n0,0,0,0\n1,0,0,0\n".into(),
            vec!["few.csv", "2 lenslets", "unknowns"],
        ),
    ];
    for (name, text, needles) in cases {
        let path = dir.path().join(name);
        fs::write(&path, text).unwrap();
        let p = path.to_str().unwrap();
        bad_input(
            &[
                "eye",
                "fit",
                p,
                "--pupil-mm",
                "6",
                "-o",
                out.to_str().unwrap(),
            ],
            &needles,
        );
        assert!(!out.exists(), "{name}");
    }
    // The good file fits; bad numbers on the command line are refused.
    let path = dir.path().join("good.csv");
    fs::write(&path, &good).unwrap();
    let p = path.to_str().unwrap();
    let o = out.to_str().unwrap();
    for (flags, needle) in [
        (vec!["--pupil-mm", "0"], "--pupil-mm"),
        (vec!["--pupil-mm", "-6"], "--pupil-mm"),
        (vec!["--pupil-mm", "NaN"], "--pupil-mm"),
        (
            vec!["--pupil-mm", "6", "--lenslet-mm", "inf"],
            "--lenslet-mm",
        ),
        (
            vec!["--pupil-mm", "6", "--wavelength-nm", "0"],
            "--wavelength-nm",
        ),
        (vec!["--pupil-mm", "6", "--order", "0"], "order"),
    ] {
        let mut args = vec!["eye", "fit", p];
        args.extend(flags);
        args.extend(["-o", o]);
        bad_input(&args, &[needle]);
        assert!(!out.exists());
    }
    vsi()
        .args(["eye", "fit", p, "--pupil-mm", "6", "--order", "2", "-o", o])
        .assert()
        .success();
    assert!(out.exists());
    assert_eq!(
        only_files(dir.path())
            .iter()
            .filter(|f| f.ends_with(".tmp"))
            .count(),
        0
    );
}

#[test]
fn bad_prescriptions_exit_2_and_write_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("rx.json");
    let o = out.to_str().unwrap();
    for (flags, needle) in [
        (vec!["--sphere", "-2", "--pupil-mm", "0"], "--pupil-mm"),
        (vec!["--sphere", "nan", "--pupil-mm", "5"], "--sphere"),
        (
            vec!["--sphere", "-2", "--cyl", "-1", "--pupil-mm", "5"],
            "--axis",
        ),
        (
            vec![
                "--sphere",
                "-2",
                "--cyl",
                "-1",
                "--axis",
                "200",
                "--pupil-mm",
                "5",
            ],
            "--axis",
        ),
    ] {
        let mut args = vec!["eye", "from-rx"];
        args.extend(flags);
        args.extend(["-o", o]);
        bad_input(&args, &[needle]);
        assert!(!out.exists());
    }
    assert!(only_files(dir.path()).is_empty());
}

/// An output whose folder is missing is refused before any work, as bad input the user can
/// fix (exit 2, naming the folder); a write that fails anyway (a full disk) exits 1.
#[test]
fn an_output_in_a_missing_folder_is_refused_before_work() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("no-such-dir").join("rx.json");
    vsi()
        .args(["eye", "from-rx", "--sphere", "-1", "--pupil-mm", "5", "-o"])
        .arg(&out)
        .assert()
        .code(2)
        .stderr(
            predicate::str::contains("no-such-dir").and(predicate::str::contains("does not exist")),
        );
}

/// The code blocks of docs/eyes.md between `heading` and the next `## ` heading.
fn readme_blocks(heading: &str) -> Vec<(String, String)> {
    let readme = fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/docs/eyes.md")).unwrap();
    let start = readme
        .find(heading)
        .unwrap_or_else(|| panic!("docs/eyes.md lacks {heading}"));
    let section = &readme[start + heading.len()..];
    let section = &section[..section.find("\n## ").unwrap_or(section.len())];
    let mut blocks = Vec::new();
    let mut rest = section;
    while let Some(open) = rest.find("```") {
        let after = &rest[open + 3..];
        let lang_end = after.find('\n').unwrap();
        let body = &after[lang_end + 1..];
        let close = body.find("```").unwrap();
        blocks.push((after[..lang_end].to_string(), body[..close].to_string()));
        rest = &body[close + 3..];
    }
    blocks
}

#[test]
fn readme_eye_file_examples_read() {
    let dir = tempfile::tempdir().unwrap();
    let mut checked = 0;
    for (k, (lang, body)) in readme_blocks("## Eye files").into_iter().enumerate() {
        let (ext, flags) = match lang.as_str() {
            "json" | "toml" => (lang.clone(), &[][..]),
            "csv" => (
                lang.clone(),
                &["--csv-pupil-mm", "6", "--csv-wavelength-nm", "555"][..],
            ),
            _ => continue,
        };
        let path = dir.path().join(format!("example{k}.{ext}"));
        fs::write(&path, body).unwrap();
        let v = info_json(path.to_str().unwrap(), flags);
        assert_eq!(num(&v, "pupil_diameter_mm"), 6.0);
        checked += 1;
    }
    // Two eye files (JSON, TOML) and the three CSV layouts.
    assert_eq!(checked, 5);
}

#[test]
fn readme_vsi_eye_commands_run_in_order() {
    let dir = tempfile::tempdir().unwrap();
    let mut ran = 0;
    for (lang, body) in readme_blocks("## `vsi eye`") {
        if lang != "sh" {
            continue;
        }
        for line in body.lines() {
            let command = line.split('#').next().unwrap().trim();
            let Some(args) = command.strip_prefix("vsi ") else {
                continue;
            };
            vsi()
                .current_dir(dir.path())
                .args(args.split_whitespace())
                .assert()
                .success();
            ran += 1;
        }
    }
    assert!(ran >= 9, "{ran}");
    let fitted = dir.path().join("fitted.json");
    let fit = info_json(fitted.to_str().unwrap(), &[]);
    let truth = info_json("keratoconus", &[]);
    assert!((num(&fit, "rms_um") - num(&truth, "rms_um")).abs() < 1e-9);
}

#[test]
fn info_prints_no_negative_zero_for_an_eye_without_higher_orders() {
    // An empty f64 sum is -0.0, which printed as "-0.0000 um higher order" and "-0.0" in JSON.
    for extra in [&["--json"][..], &[][..]] {
        let out = vsi()
            .args(["eye", "info", "myopia"])
            .args(extra)
            .assert()
            .success()
            .get_output()
            .stdout
            .clone();
        let text = String::from_utf8(out).unwrap();
        assert!(!text.contains("-0.0"), "{text}");
    }
}
