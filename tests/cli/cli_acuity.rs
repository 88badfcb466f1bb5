//! `vsi acuity` end to end: the done-when (myopia from `vsi eye from-rx`), JSON, the
//! through-focus table and plot, and refusal of bad flags with exit code 2.

use assert_cmd::Command;
use std::path::Path;

fn vsi() -> Command {
    Command::cargo_bin("vsi").unwrap()
}

fn json(args: &[&str]) -> serde_json::Value {
    let a = vsi().args(args).assert().success();
    serde_json::from_slice(&a.get_output().stdout).unwrap()
}

fn from_rx(dir: &Path, sphere: &str) -> String {
    let out = dir.join(format!("rx{sphere}.json"));
    vsi()
        .args([
            "eye",
            "from-rx",
            "--sphere",
            sphere,
            "--pupil-mm",
            "4",
            "-o",
        ])
        .arg(&out)
        .assert()
        .success();
    out.display().to_string()
}

#[test]
fn myopia_from_rx_reads_worse_with_each_diopter() {
    let dir = tempfile::tempdir().unwrap();
    let mut logmar = Vec::new();
    for s in ["0", "-0.5", "-1", "-2"] {
        let eye = from_rx(dir.path(), s);
        let v = json(&[
            "acuity",
            &eye,
            "--distance-m",
            "6",
            "--pupil-mm",
            "4",
            "--json",
        ]);
        for key in [
            "snellen",
            "mar_arcmin",
            "pupil_mm",
            "distance_m",
            "criterion",
            "seed",
        ] {
            assert!(!v[key].is_null(), "{key} missing in {v}");
        }
        assert_eq!(v["pupil_mm"], 4.0);
        assert_eq!(v["distance_m"], 6.0);
        logmar.push(v["logMAR"].as_f64().unwrap());
    }
    assert!(logmar.windows(2).all(|w| w[0] < w[1]), "{logmar:?}");
    assert!((-0.4..=0.0).contains(&logmar[0]), "{logmar:?}");
    assert!((0.15..=0.7).contains(&logmar[2]), "{logmar:?}");
}

#[test]
fn through_focus_tabulates_and_plots() {
    let dir = tempfile::tempdir().unwrap();
    let png = dir.path().join("tf.png");
    let png_arg = png.display().to_string();
    let v = json(&[
        "acuity",
        "ideal",
        "--pupil-mm",
        "3",
        "--distance-m",
        "inf",
        "--age",
        "70",
        "--through-focus",
        "-1:1:1",
        "--plot",
        &png_arg,
        "--json",
    ]);
    assert_eq!(v["distance_m"], "inf");
    let tf = v["through_focus"].as_array().unwrap();
    assert_eq!(tf.len(), 3);
    let l: Vec<f64> = tf.iter().map(|p| p["logMAR"].as_f64().unwrap()).collect();
    assert!(l[1] < l[0] && l[1] < l[2], "{l:?}");
    assert!((l[1] - v["logMAR"].as_f64().unwrap()).abs() < 1e-12);
    let img = image::open(&png).unwrap();
    assert!(img.width() > 100);
    // Without --json: a sentence and the table.
    let a = vsi()
        .args([
            "acuity",
            "normal",
            "--pupil-mm",
            "4",
            "--through-focus",
            "0:0.5:0.5",
        ])
        .assert()
        .success();
    let text = String::from_utf8(a.get_output().stdout.clone()).unwrap();
    assert!(text.contains("logMAR") && text.contains("20/"), "{text}");
    assert_eq!(text.lines().count(), 5, "{text}");
}

#[test]
fn bad_flags_exit_2_naming_the_flag_and_value() {
    let dir = tempfile::tempdir().unwrap();
    let jpg = dir.path().join("x.jpg").display().to_string();
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (vec!["--contrast", "0"], "--contrast 0"),
        (vec!["--criterion", "1.5"], "--criterion 1.5"),
        (vec!["--distance-m", "-1"], "--distance-m -1"),
        (vec!["--trials", "0"], "--trials"),
        (vec!["--pupil-mm", "9"], "--pupil-mm"),
        (vec!["--wavelength-nm", "100"], "--wavelength-nm 100"),
        (
            vec!["--through-focus", "-4:4:0.01"],
            "--through-focus -4:4:0.01",
        ),
        (vec!["--through-focus", "0:1:0.5", "--plot", &jpg], "--plot"),
        (vec!["--plot", "a.png"], "--plot a.png"),
    ];
    for (extra, needle) in cases {
        let a = vsi()
            .args(["acuity", "ideal"])
            .args(&extra)
            .assert()
            .code(2);
        let err = String::from_utf8(a.get_output().stderr.clone()).unwrap();
        assert!(err.contains(needle), "{extra:?}: {err}");
    }
}
