//! `vsi report` end to end: one self-contained HTML file that a browser renders without
//! errors, and refusal of bad input before any work.

use assert_cmd::Command;
use std::path::Path;

fn vsi() -> Command {
    Command::cargo_bin("vsi").unwrap()
}

/// Every way an HTML file can pull in something from outside itself.
const EXTERNAL: [&str; 7] = [
    "http://",
    "https://",
    "<link",
    "<script src",
    "url(",
    "@import",
    "src=\"file",
];

/// Prints `page` to PDF and takes a screenshot in headless Chromium, and returns what it said
/// on stderr; `None` without Chromium.
fn chromium(page: &Path, dir: &Path) -> Option<(String, Vec<u8>, Vec<u8>)> {
    if std::process::Command::new("chromium")
        .arg("--version")
        .output()
        .is_err()
    {
        eprintln!("note: no chromium on PATH; the report's rendering in a browser is not tested");
        return None;
    }
    let pdf = dir.join("report.pdf");
    let png = dir.join("report.png");
    let out = std::process::Command::new("chromium")
        .args(["--headless", "--no-sandbox", "--disable-gpu"])
        .args(["--no-first-run", "--disable-background-networking"])
        .args(["--disable-component-update", "--disable-sync"])
        .arg(format!("--user-data-dir={}", dir.join("profile").display()))
        .args([
            "--enable-logging=stderr",
            "--v=0",
            "--window-size=1200,3000",
        ])
        .arg(format!("--print-to-pdf={}", pdf.display()))
        .arg(format!("--screenshot={}", png.display()))
        .arg(format!("file://{}", page.display()))
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    Some((
        stderr,
        std::fs::read(&pdf).unwrap_or_default(),
        std::fs::read(&png).unwrap_or_default(),
    ))
}

#[test]
fn keratoconus_report_is_one_file_that_a_browser_renders() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("report.html");
    vsi()
        .args(["report", "keratoconus", "--quiet", "-o"])
        .arg(&out)
        .assert()
        .success();
    let entries: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
    assert_eq!(entries.len(), 1, "only the report is written");
    let html = std::fs::read_to_string(&out).unwrap();
    let images = html.matches("src=\"data:image/png;base64,").count();
    assert!(images >= 4, "{images} embedded images");
    assert_eq!(html.matches("<img").count(), images, "every image embedded");
    for e in EXTERNAL {
        assert!(!html.contains(e), "external reference {e:?} in the report");
    }
    assert!(html.contains("predicted logMAR"), "no predicted acuity");
    for section in [
        "Wavefront",
        "RMS",
        "Objective refraction",
        "Predicted acuity",
        "eye chart",
        "By day and by night",
    ] {
        assert!(html.contains(section), "section {section:?} missing");
    }
    if let Some((stderr, pdf, png)) = chromium(&out, dir.path()) {
        assert!(pdf.starts_with(b"%PDF"), "no PDF printed: {stderr}");
        assert!(png.starts_with(b"\x89PNG"), "no screenshot: {stderr}");
        for line in stderr.lines() {
            assert!(
                !line.contains("CONSOLE") && !line.contains("Uncaught"),
                "console message: {line}"
            );
        }
    }
}

#[test]
fn bad_report_flags_are_refused_before_work() {
    let dir = tempfile::tempdir().unwrap();
    let html = dir.path().join("r.html");
    let cases: [(&[&str], &str); 4] = [
        (&["report", "keratoconus", "-o", "r.txt"], "r.txt"),
        (
            &["report", "keratoconus", "--pupil-mm", "9", "-o"],
            "--pupil-mm 9",
        ),
        (
            &["report", "keratoconus", "--distance-m", "0", "-o"],
            "--distance-m 0",
        ),
        (&["report", "no-such-eye", "-o"], "no-such-eye"),
    ];
    for (args, needle) in cases {
        let mut cmd = vsi();
        cmd.args(args);
        if args.last() == Some(&"-o") {
            cmd.arg(&html);
        }
        let a = cmd.assert().code(2);
        let stderr = String::from_utf8(a.get_output().stderr.clone()).unwrap();
        assert!(stderr.contains(needle), "{args:?}: {stderr}");
        assert!(!html.exists(), "{args:?} wrote the report");
    }
}
