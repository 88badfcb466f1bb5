//! Never lose a user's file (issue 10): outputs are resolved before any work and refused when
//! they clash with an input or with each other, a command's outputs are committed together,
//! and interrupted or killed runs leave nothing behind.

use std::path::Path;

use assert_cmd::Command;

fn vsi() -> Command {
    Command::cargo_bin("vsi").unwrap()
}

/// Runs vsi in `dir`, expects exit 2 and returns stderr.
fn refused(dir: &Path, args: &[&str]) -> String {
    let out = vsi().current_dir(dir).args(args).output().unwrap();
    let err = String::from_utf8(out.stderr).unwrap();
    assert_eq!(out.status.code(), Some(2), "vsi {args:?}: {err}");
    err
}

fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

/// A folder with a small photo `img.png` and the eye file `subject.json`.
fn folder() -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    image::RgbImage::from_pixel(16, 12, image::Rgb([90, 120, 200]))
        .save(dir.path().join("img.png"))
        .unwrap();
    let eye = r#"{"pupil_diameter_mm": 5, "wavelength_nm": 555, "zernike_um": {"4": 0.5}}"#;
    std::fs::write(dir.path().join("subject.json"), eye).unwrap();
    dir
}

#[test]
fn the_settings_sidecar_never_replaces_the_eye_file() {
    let dir = folder();
    let d = dir.path();
    let err = refused(
        d,
        &[
            "render",
            "subject.json",
            "--image",
            "img.png",
            "--distance-m",
            "2",
            "--fov-deg",
            "20",
            "-o",
            "subject.png",
        ],
    );
    assert!(
        err.contains("subject.json") && err.contains("sidecar"),
        "{err}"
    );
    assert!(std::fs::read_to_string(d.join("subject.json"))
        .unwrap()
        .contains("zernike_um"));
    assert_eq!(names(d), ["img.png", "subject.json"]);
}

#[test]
fn an_output_that_is_an_input_is_refused_however_it_is_spelt() {
    let dir = folder();
    let d = dir.path();
    let before = std::fs::read(d.join("img.png")).unwrap();
    for out in ["img.png", "./img.png"] {
        let err = refused(
            d,
            &[
                "render",
                "normal",
                "--image",
                "img.png",
                "--distance-m",
                "2",
                "--fov-deg",
                "20",
                "-o",
                out,
            ],
        );
        assert!(
            err.contains("--image") && err.contains("same file"),
            "{err}"
        );
    }
    assert_eq!(std::fs::read(d.join("img.png")).unwrap(), before);
    let err = refused(
        d,
        &[
            "eye",
            "rescale",
            "subject.json",
            "--pupil-mm",
            "4",
            "-o",
            "subject.json",
        ],
    );
    assert!(err.contains("same file"), "{err}");
}

#[test]
fn outputs_of_one_command_that_name_one_file_are_refused() {
    let dir = folder();
    let d = dir.path();
    let cases: [&[&str]; 4] = [
        &[
            "psf",
            "normal",
            "--arcmin-per-px",
            "1",
            "--size",
            "31",
            "-o",
            "p.png",
            "--plot",
            "p.png",
        ],
        &["chart", "-o", "c.png", "--depth-out", "c.png"],
        &[
            "chart",
            "--eye",
            "normal",
            "-o",
            "c.png",
            "--sharp-out",
            "./c.png",
        ],
        &[
            "render",
            "normal",
            "--compare",
            "myopia",
            "--image",
            "img.png",
            "--distance-m",
            "2",
            "--fov-deg",
            "20",
            "-o",
            "x.json",
        ],
    ];
    for args in cases {
        refused(d, args);
    }
    std::fs::write(d.join("o.toml"), "[view]\nwidth = 8\nheight = 6\n").unwrap();
    let err = refused(
        d,
        &["scene", "o.toml", "-o", "o.png", "--depth-out", "o.png"],
    );
    assert!(err.contains("--depth-out"), "{err}");
    assert_eq!(names(d), ["img.png", "o.toml", "subject.json"]);
}

/// Regression: `echo OLD > o.png; mkdir o.json; vsi render ... -o o.png` left no `o.png`.
#[test]
fn a_sidecar_that_cannot_be_written_keeps_the_older_output() {
    let dir = folder();
    let d = dir.path();
    std::fs::write(d.join("o.png"), "OLD").unwrap();
    std::fs::create_dir(d.join("o.json")).unwrap();
    let err = refused(
        d,
        &[
            "render",
            "normal",
            "--image",
            "img.png",
            "--distance-m",
            "2",
            "--fov-deg",
            "20",
            "-o",
            "o.png",
        ],
    );
    assert!(err.contains("o.json") && err.contains("folder"), "{err}");
    assert_eq!(std::fs::read_to_string(d.join("o.png")).unwrap(), "OLD");
}

/// Regression: `psf -o p.png --plot nodir/plot.png`, `scene -o nodir/o.png --depth-out d.exr`
/// and `chart -o c.png --depth-out nodir/d.exr` left one output of the set behind.
#[test]
fn a_missing_output_folder_leaves_no_output_of_the_set() {
    let dir = folder();
    let d = dir.path();
    std::fs::write(d.join("s.toml"), "[view]\nwidth = 8\nheight = 6\n").unwrap();
    let cases: [&[&str]; 3] = [
        &[
            "psf",
            "normal",
            "--arcmin-per-px",
            "1",
            "--size",
            "31",
            "-o",
            "p.png",
            "--plot",
            "nodir/plot.png",
        ],
        &[
            "scene",
            "s.toml",
            "-o",
            "nodir/o.png",
            "--depth-out",
            "d.exr",
        ],
        &["chart", "-o", "c.png", "--depth-out", "nodir/d.exr"],
    ];
    for args in cases {
        let err = refused(d, args);
        assert!(
            err.contains("nodir") && err.contains("does not exist"),
            "{err}"
        );
    }
    assert_eq!(names(d), ["img.png", "s.toml", "subject.json"]);
}

#[test]
fn temporary_files_left_by_a_killed_run_are_removed_by_the_next() {
    let dir = folder();
    let d = dir.path();
    // A process id above the kernel's limit (4194304) belongs to no process.
    let stale = ".c.png.4999999.tmp";
    std::fs::write(d.join(stale), "half a chart").unwrap();
    let out = vsi()
        .current_dir(d)
        .args(["chart", "-o", "c.png"])
        .output()
        .unwrap();
    assert!(out.status.success());
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(err.contains(stale) && err.contains("4999999"), "{err}");
    assert!(!d.join(stale).exists());
}

#[cfg(unix)]
#[test]
fn an_interrupted_render_exits_with_the_signal_and_leaves_nothing() {
    let dir = folder();
    let d = dir.path();
    let bin = assert_cmd::cargo::cargo_bin("vsi");
    for (signal, code) in [(libc_sigterm(), 143), (libc_sigint(), 130)] {
        // A render slow enough to be interrupted: the most rays a geometric PSF may trace
        // (tracing alone takes over a second).
        let mut child = std::process::Command::new(&bin)
            .current_dir(d)
            .args([
                "chart",
                "--eye",
                "keratoconus",
                "--arcmin-per-px",
                "0.25",
                "--method",
                "geometric",
                "-o",
                "slow.png",
            ])
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        std::thread::sleep(std::time::Duration::from_millis(500));
        assert!(
            child.try_wait().unwrap().is_none(),
            "finished before the signal"
        );
        let status = std::process::Command::new("kill")
            .args([format!("-{signal}"), child.id().to_string()])
            .status()
            .unwrap();
        assert!(status.success());
        let exit = child.wait().unwrap();
        assert_eq!(exit.code(), Some(code), "signal {signal}");
        assert_eq!(names(d), ["img.png", "subject.json"]);
    }
}

#[cfg(unix)]
fn libc_sigterm() -> i32 {
    15
}

#[cfg(unix)]
fn libc_sigint() -> i32 {
    2
}

/// Regression: an 8000 x 8000 PNG of 75 KB rendered with 6.9 GB; the render's memory is now
/// estimated (bytes per pixel) and checked against --max-memory before rendering.
#[test]
fn a_render_that_would_exceed_max_memory_stops_before_rendering() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    image::RgbImage::from_pixel(2000, 1500, image::Rgb([128, 128, 128]))
        .save(d.join("big.png"))
        .unwrap();
    let render = |limit: &str| {
        vsi()
            .current_dir(d)
            .args([
                "render",
                "ideal",
                "--image",
                "big.png",
                "--distance-m",
                "2",
                "--fov-deg",
                "40",
            ])
            .args(["--max-memory", limit, "--mono", "--quiet", "-o", "seen.png"])
            .output()
            .unwrap()
    };
    let out = render("200M");
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(
        err.contains("2000 x 1500") && err.contains("--max-memory"),
        "{err}"
    );
    assert!(!d.join("seen.png").exists());
    let err = String::from_utf8(render("lots").stderr).unwrap();
    assert!(
        err.contains("--max-memory") && err.contains("lots"),
        "{err}"
    );
}

/// Regression: a `--compare` whose second eye could not be rendered failed after the first
/// eye's render (27 s); every eye's settings are now checked before the first render starts.
#[test]
fn every_eye_of_a_comparison_is_checked_before_the_first_renders() {
    let dir = folder();
    let d = dir.path();
    // The keratoconus eye was measured over 5 mm: a 6 mm pupil for it is refused at once.
    let err = refused(
        d,
        &[
            "render",
            "normal",
            "--compare",
            "keratoconus",
            "--pupil-mm",
            "6,6",
            "--image",
            "img.png",
            "--distance-m",
            "2",
            "--fov-deg",
            "20",
            "-o",
            "cmp.png",
        ],
    );
    assert!(
        err.contains("keratoconus") && err.contains("--pupil-mm"),
        "{err}"
    );
    assert_eq!(names(d), ["img.png", "subject.json"]);
}

#[test]
fn an_output_folder_that_cannot_be_written_is_refused_before_the_render() {
    // The audit's read-only folder was found only after the whole render, by the sidecar's
    // write (exit 1). /proc takes no new files even for root, who may write in a folder of
    // mode 555.
    let dir = folder();
    let err = refused(
        dir.path(),
        &[
            "render",
            "normal",
            "--image",
            "img.png",
            "--fov-deg",
            "10",
            "--distance-m",
            "2",
            "-o",
            "/proc/seen.png",
        ],
    );
    assert!(
        err.contains("-o /proc/seen.png: cannot write in folder /proc"),
        "{err}"
    );
    assert!(!err.contains("render:"), "it rendered first: {err}");
    assert_eq!(names(dir.path()), ["img.png", "subject.json"]);
}
