//! `--correct none|sphcyl|rx` end to end: the best-corrected keratoconic eye sees an ETDRS chart
//! at 6 m better than uncorrected and worse than the aberration-free eye; a myope's contact lens
//! is its sphcyl correction, its spectacle at 12 mm leaves the vertex residual; bad flags exit 2
//! naming the flag.

use std::path::Path;

use assert_cmd::Command;

fn vsi() -> Command {
    Command::cargo_bin("vsi").unwrap()
}

/// The chart's lines (logMAR): 0.5 and 0.3, letters 16 and 10 arcmin high at 1 arcmin/px.
const LINES: &str = "0.5,0.3";

/// Renders the ETDRS chart at 6 m for `eye` at `pupil` with `extra` flags into `dir/name.npy`
/// (linear light) and the sharp chart beside it; returns the summary line.
fn chart(dir: &Path, name: &str, eye: &str, extra: &[&str]) -> String {
    let out = vsi()
        .current_dir(dir)
        .args([
            "chart",
            "--kind",
            "etdrs",
            "--distance-m",
            "6",
            "--lines",
            LINES,
            "--eye",
            eye,
            "--mono",
            "-o",
            &format!("{name}.npy"),
            "--sharp-out",
            "sharp.npy",
        ])
        .args(extra)
        .assert()
        .success();
    String::from_utf8_lossy(&out.get_output().stdout).into_owned()
}

fn read(dir: &Path, name: &str) -> Vec<f64> {
    vsi_io::npy::read_npy(&dir.join(format!("{name}.npy")))
        .unwrap()
        .data
}

/// RMS difference between two pictures of the same size (linear light).
fn rms(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    (a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum::<f64>() / a.len() as f64).sqrt()
}

#[test]
fn corrected_keratoconus_lies_between_uncorrected_and_the_ideal_eye() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let pupil = ["--pupil-mm", "5"];
    chart(d, "kc", "keratoconus", &pupil);
    let corrected = chart(
        d,
        "kc-sphcyl",
        "keratoconus",
        &["--pupil-mm", "5", "--correct", "sphcyl"],
    );
    chart(d, "ideal", "ideal", &pupil);
    let sharp = read(d, "sharp");
    let (kc, kc_corrected, ideal) = (
        rms(&read(d, "kc"), &sharp),
        rms(&read(d, "kc-sphcyl"), &sharp),
        rms(&read(d, "ideal"), &sharp),
    );
    eprintln!("RMS to the sharp chart: keratoconus {kc:.4}, corrected {kc_corrected:.4}, ideal {ideal:.4}");
    assert!(kc_corrected < 0.9 * kc, "{kc_corrected} vs {kc}");
    assert!(ideal < 0.9 * kc_corrected, "{ideal} vs {kc_corrected}");
    assert!(corrected.contains("corrected: sphcyl"), "{corrected}");
}

#[test]
fn a_myopes_contact_lens_is_its_sphcyl_and_its_spectacle_leaves_the_vertex_residual() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    vsi()
        .current_dir(d)
        .args([
            "eye",
            "from-rx",
            "--sphere",
            "-2",
            "--pupil-mm",
            "4",
            "-o",
            "my.json",
        ])
        .assert()
        .success();
    chart(d, "none", "my.json", &[]);
    chart(d, "sphcyl", "my.json", &["--correct", "sphcyl"]);
    chart(
        d,
        "contact",
        "my.json",
        &["--correct", "rx", "--rx", "-2 0 x 0", "--vertex-mm", "0"],
    );
    let specs = chart(
        d,
        "specs",
        "my.json",
        &["--correct", "rx", "--rx", "-2.00 +0.00 x 0"],
    );
    let sharp = read(d, "sharp");
    let sphcyl = read(d, "sphcyl");
    let contact = rms(&read(d, "contact"), &sphcyl);
    let specs_off = rms(&read(d, "specs"), &sphcyl);
    let none_off = rms(&read(d, "none"), &sphcyl);
    eprintln!(
        "RMS to the sphcyl view: contact lens {contact:.2e}, spectacles at 12 mm {specs_off:.4}, uncorrected {none_off:.4}; sphcyl to sharp {:.4}",
        rms(&sphcyl, &sharp)
    );
    assert!(contact < 1e-6, "{contact}");
    // -2 D at 12 mm is -1.953 D at the cornea: 0.05 D left, a small blur.
    assert!(specs_off > 10.0 * contact.max(1e-7), "{specs_off}");
    assert!(specs_off < 0.2 * none_off, "{specs_off} vs {none_off}");
    assert!(specs.contains("-1.95 +0.00 x 0 at the cornea"), "{specs}");
}

#[test]
fn the_sidecar_records_each_sides_correction() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    vsi()
        .current_dir(d)
        .args(["chart", "--lines", "0.5", "-o", "c.png", "--quiet"])
        .assert()
        .success();
    let out = vsi()
        .current_dir(d)
        .args([
            "render",
            "myopia",
            "--compare",
            "myopia",
            "--image",
            "c.png",
            "--distance-m",
            "6",
            "--mono",
            "--pupil-mm",
            "3",
            "--correct",
            "none,rx",
            "--rx",
            "-2 -0.5 x 90",
            "--vertex-mm",
            "0",
            "--add",
            "0,1",
            "-o",
            "seen.png",
        ])
        .assert()
        .success();
    let stdout = String::from_utf8_lossy(&out.get_output().stdout).into_owned();
    assert!(
        stdout.contains("corrected: rx -2.00 -0.50 x 90 add +1.00"),
        "{stdout}"
    );
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("seen.json")).unwrap()).unwrap();
    let eyes = json["eyes"].as_array().unwrap();
    assert_eq!(eyes[0]["correction"]["method"], "none");
    let c = &eyes[1]["correction"];
    assert_eq!(c["method"], "rx");
    assert_eq!(c["vertex_mm"], 0.0);
    assert_eq!(c["add_D"], 1.0);
    assert_eq!(c["rx"]["cylinder_D"], -0.5);
    // At vertex 0 the cornea gets the lens plus the addition: -1.00 -0.50 x 90.
    let sphere = c["at_cornea"]["sphere_D"].as_f64().unwrap();
    assert!((sphere + 1.0).abs() < 1e-12, "{c}");
}

#[test]
fn bad_correction_flags_exit_2_naming_the_flag() {
    let dir = tempfile::tempdir().unwrap();
    let cases: &[(&[&str], &str)] = &[
        (&["--correct", "glasses"], "--correct"),
        (&["--correct", "rx"], "--rx"),
        (&["--rx", "-2 -1 x 30"], "--rx"),
        (&["--vertex-mm", "12"], "--vertex-mm"),
        (&["--add", "2"], "--add"),
        (&["--correct", "none,sphcyl"], "--correct"),
        (&["--correct", "rx", "--rx", "-31 0 x 0"], "--rx"),
        (&["--correct", "rx", "--rx", "-2 -31 x 0"], "cylinder"),
        (&["--correct", "rx", "--rx", "-2 -1 x 190"], "axis"),
        (&["--correct", "rx", "--rx", "-2 -1"], "--rx"),
        (&["--correct", "rx", "--rx", "minus two"], "--rx"),
        (
            &["--correct", "rx", "--rx", "-2", "--vertex-mm", "30"],
            "--vertex-mm",
        ),
        (&["--correct", "rx", "--rx", "-2", "--add", "5"], "--add"),
        (&["--correct", "rx", "--rx", "-2", "--add", "-1"], "--add"),
    ];
    for (flags, named) in cases {
        let out = vsi()
            .current_dir(dir.path())
            .args(["chart", "--lines", "0.5", "--eye", "myopia", "-o", "c.png"])
            .args(*flags)
            .assert()
            .code(2);
        let stderr = String::from_utf8_lossy(&out.get_output().stderr).into_owned();
        assert!(stderr.contains(named), "{flags:?}: {stderr}");
        assert!(!stderr.contains("panicked"), "{flags:?}: {stderr}");
    }
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
}
