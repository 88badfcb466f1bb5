//! Night vision from the command line (issue 13): straylight measured as the issue says (one
//! lit pixel, `--luminance 1 --distance-m 1000 --arcmin-per-px 6`, 801 x 801, a linear
//! `.npy`), the pupil the light sets, and the flags' errors.

use std::path::Path;

use assert_cmd::Command;

fn vsi() -> Command {
    Command::cargo_bin("vsi").unwrap()
}

/// Runs vsi in `dir`; panics with stderr on failure; returns (stdout, stderr).
fn ok(dir: &Path, args: &[&str]) -> (String, String) {
    let out = vsi().current_dir(dir).args(args).output().unwrap();
    assert!(
        out.status.success(),
        "vsi {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    (
        String::from_utf8(out.stdout).unwrap(),
        String::from_utf8(out.stderr).unwrap(),
    )
}

/// Runs vsi in `dir`, expects exit 2, and returns stderr.
fn bad(dir: &Path, args: &[&str]) -> String {
    let out = vsi().current_dir(dir).args(args).output().unwrap();
    assert_eq!(out.status.code(), Some(2), "vsi {args:?}");
    String::from_utf8(out.stderr).unwrap()
}

fn sidecar(path: &Path) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(path).unwrap()).unwrap()
}

const SIDE: usize = 801;

/// `point.npy`: one lit pixel of 1.0 at the centre of a black 801 x 801 picture.
fn point(dir: &Path) {
    let mut rgb = vec![0.0f32; SIDE * SIDE * 3];
    let c = (SIDE / 2 * SIDE + SIDE / 2) * 3;
    rgb[c..c + 3].fill(1.0);
    vsi_io::npy::write_npy_f32(&dir.join("point.npy"), &[SIDE, SIDE, 3], &rgb).unwrap();
}

#[test]
fn cie_straylight_of_a_point_source_follows_the_equation_and_keeps_the_light() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    point(d);
    let common = [
        "render",
        "ideal",
        "--image",
        "point.npy",
        "--luminance",
        "1",
        "--distance-m",
        "1000",
        "--arcmin-per-px",
        "6",
        "--mono",
        "--quiet",
    ];
    let mut args = common.to_vec();
    args.extend(["--straylight", "cie", "--age", "70", "-o", "seen.npy"]);
    ok(d, &args);
    let img = vsi_io::npy::read_npy(&d.join("seen.npy")).unwrap().data;
    let a = (6.0f64 / 60.0).to_radians();
    let c = (SIDE / 2) as f64;
    for theta in [1.0, 3.0, 10.0, 30.0] {
        let r = theta * 10.0;
        let (mut sum, mut n) = (0.0, 0);
        for (i, v) in img.iter().step_by(3).enumerate() {
            let (x, y) = ((i % SIDE) as f64 - c, (i / SIDE) as f64 - c);
            if (x.hypot(y) - r).abs() < 0.5 {
                sum += v;
                n += 1;
            }
        }
        let got = sum / n as f64 / (a * a);
        let age = 1.0 + (70.0f64 / 62.5).powi(4);
        let want = 10.0 / theta.powi(3) + (5.0 / (theta * theta) + 0.05 / theta) * age + 0.00125;
        assert!(
            (got / want - 1.0).abs() < 0.1,
            "{theta} deg: {got} vs {want}"
        );
    }
    let total: f64 = img.iter().step_by(3).sum();
    // 3.3 % of the light falls beyond this 80 degree frame (the model's own integral).
    assert!((total - 0.967).abs() < 0.01, "{total}");
    let json = sidecar(&d.join("seen.json"));
    assert_eq!(json["luminance_cd_m2"], 1.0);
    let eye = &json["eyes"][0];
    assert!(
        eye["straylight"].as_str().unwrap().contains("age 70"),
        "{eye}"
    );
    let f = eye["scattered_fraction"].as_f64().unwrap();
    assert!((0.2..0.25).contains(&f), "{f}");
}

#[test]
fn the_cataract_preset_brings_its_straylight_and_none_turns_it_off() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let base = [
        "render",
        "cataract",
        "--image",
        "grey.npy",
        "--distance-m",
        "5",
        "--arcmin-per-px",
        "10",
        "--mono",
        "--quiet",
    ];
    let grey = vec![0.2f32; 60 * 40 * 3];
    vsi_io::npy::write_npy_f32(&d.join("grey.npy"), &[40, 60, 3], &grey).unwrap();
    let mut own = base.to_vec();
    own.extend(["-o", "own.npy"]);
    ok(d, &own);
    let json = sidecar(&d.join("own.json"));
    let s = json["eyes"][0]["straylight"].as_str().unwrap();
    assert!(s.contains("1.25"), "{s}");
    let mut off = base.to_vec();
    off.extend(["--straylight", "none", "-o", "off.npy"]);
    ok(d, &off);
    let json = sidecar(&d.join("off.json"));
    assert!(json["eyes"][0].get("straylight").is_none());
    assert_eq!(json["eyes"][0]["scattered_fraction"], 0.0);
}

#[test]
fn pupil_auto_follows_the_light_and_stops_at_the_measured_pupil() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // A uniform grey of 0.5: 50 cd/m2 at the default display white, 8 x 6 degrees.
    let grey = vec![0.5f32; 96 * 72 * 3];
    vsi_io::npy::write_npy_f32(&d.join("grey.npy"), &[72, 96, 3], &grey).unwrap();
    let base = [
        "render",
        "normal",
        "--image",
        "grey.npy",
        "--distance-m",
        "5",
        "--arcmin-per-px",
        "5",
        "--mono",
        "--pupil-mm",
        "auto",
    ];
    let mut day = base.to_vec();
    day.extend(["-o", "day.npy", "--age", "40"]);
    let (_, err) = ok(d, &day);
    assert!(err.contains("Watson & Yellott"), "{err}");
    let json = sidecar(&d.join("day.json"));
    let p = &json["eyes"][0]["pupil_from_light"];
    assert!(
        (p["adapting_luminance_cd_m2"].as_f64().unwrap() - 50.0).abs() < 1e-3,
        "{p}"
    );
    assert!(
        (p["field_deg2"].as_f64().unwrap() - 48.0).abs() < 1e-9,
        "{p}"
    );
    // The formula by hand: F = 50 x 48 / 846, k = F^0.41, D_SD = 7.75 - 5.75 k / (k + 2).
    let k = (50.0f64 * 48.0 / 846.0).powf(0.41);
    let d_sd = 7.75 - 5.75 * k / (k + 2.0);
    let want = d_sd + (40.0 - 28.58) * (0.02132 - 0.009562 * d_sd);
    let got = json["eyes"][0]["pupil_mm"].as_f64().unwrap();
    assert!((got - want).abs() < 0.05, "{got} vs {want}");
    // At night the formula opens the pupil past the 6 mm the eye was measured over.
    let mut night = base.to_vec();
    night.extend(["-o", "night.npy", "--luminance", "0.01"]);
    let (_, err) = ok(d, &night);
    assert!(err.contains("warning") && err.contains("6.00 mm"), "{err}");
    let json = sidecar(&d.join("night.json"));
    assert_eq!(json["eyes"][0]["pupil_mm"], 6.0);
    assert_eq!(
        json["eyes"][0]["pupil_from_light"]["limited_by_measured_pupil"],
        true
    );
}

#[test]
fn bad_light_flags_name_the_flag_and_the_value() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let grey = vec![0.2f32; 8 * 8 * 3];
    vsi_io::npy::write_npy_f32(&d.join("g.npy"), &[8, 8, 3], &grey).unwrap();
    let run = |extra: &[&str]| {
        let mut args = vec![
            "render",
            "normal",
            "--image",
            "g.npy",
            "--distance-m",
            "2",
            "--arcmin-per-px",
            "1",
            "-o",
            "o.png",
        ];
        args.extend_from_slice(extra);
        bad(d, &args)
    };
    assert!(run(&["--straylight", "cie"]).contains("--straylight cie needs --age"));
    let e = run(&["--straylight", "4"]);
    assert!(e.contains("--straylight") && e.contains("= 4"), "{e}");
    assert!(run(&["--straylight", "lots"]).contains("give none, cie"));
    let e = run(&["--straylight", "cie", "--age", "40", "--pigmentation", "7"]);
    assert!(e.contains("--pigmentation") && e.contains("= 7"), "{e}");
    let e = run(&["--straylight", "1.2", "--pigmentation", "0.5"]);
    assert!(e.contains("--pigmentation is for --straylight cie"), "{e}");
    assert!(run(&["--luminance", "-3"]).contains("--luminance -3"));
    assert!(run(&["--luminance", "nan"]).contains("--luminance NaN"));
    assert!(run(&["--pupil-mm", "auto", "--eyes", "3"]).contains("--eyes 3"));
    assert!(run(&["--pupil-mm", "automatic"]).contains("--pupil-mm"));
    assert!(!d.join("o.png").exists());
}

#[test]
fn night_street_halos_grow_from_the_3mm_day_pupil_to_the_6mm_night_pupil() {
    // The demo's night row, measured: the post-LASIK eye on scenes/night-street.toml, the
    // light it adds to the sharp scene 8 to 30 pixels (0.5 to 1.9 degrees) around the
    // brightest lamp.
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/night-street.toml");
    let scene = scene.to_str().unwrap();
    ok(
        d,
        &[
            "scene",
            scene,
            "-o",
            "sharp.exr",
            "--depth-out",
            "depth.exr",
            "--quiet",
        ],
    );
    let read = |name: &str| vsi_io::image_file::read_image(&d.join(name)).unwrap();
    let sharp = read("sharp.exr");
    let (w, h) = (sharp.width, sharp.height);
    let g = &sharp.channels[1];
    let lamp = (0..w * h).max_by(|&a, &b| g[a].total_cmp(&g[b])).unwrap();
    let (lx, ly) = ((lamp % w) as f64, (lamp / w) as f64);
    let mut around = Vec::new();
    for pupil in ["3", "6"] {
        let out = format!("seen-{pupil}.exr");
        ok(
            d,
            &[
                "scene",
                scene,
                "--eye",
                "post-lasik",
                "--pupil-mm",
                pupil,
                "--mono",
                "-o",
                &out,
                "--quiet",
            ],
        );
        let seen = read(&out);
        let halo: f64 = (0..w * h)
            .filter(|&i| {
                let r = ((i % w) as f64 - lx).hypot((i / w) as f64 - ly);
                (8.0..30.0).contains(&r)
            })
            .map(|i| (seen.channels[1][i] - g[i]) as f64)
            .sum();
        around.push(halo);
    }
    eprintln!(
        "light added 8 to 30 px around the brightest lamp: 3 mm {:.1}, 6 mm {:.1}",
        around[0], around[1]
    );
    // At 3 mm the blur keeps the lamp's light close (the ring even loses a little to the
    // lamp's own blur beyond 30 px); at 6 mm the halo spreads hundreds of the lamp's units
    // into it (measured -15.9 and 313).
    assert!(around[1] > around[0].max(0.0) + 100.0, "{around:?}");
}
