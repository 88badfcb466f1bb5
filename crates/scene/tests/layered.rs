//! The layered renderer against the exact pupil-sampling reference (issue 5's yardstick), and
//! the reference itself against the exact answer at an occluding edge.

use render::{SimulateOptions, Simulator};
use scene::{load, parse, rasterize, render_reference, ReferenceSettings, DEFAULT_WHITE_CD_M2};
use std::path::Path;

/// PSNR (dB) of the layered render against the reference: the simulator every command uses,
/// at its defaults (colour, each channel with its chromatic focus shift) but with geometric
/// PSFs, as the reference is geometric optics.
fn layered_vs_reference(scene_name: &str, eye_name: &str) -> f64 {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes");
    let s = load(
        &root.join(format!("{scene_name}.toml")),
        DEFAULT_WHITE_CD_M2,
    )
    .unwrap();
    psnr_of(&s, eye_name)
}

/// [`layered_vs_reference`] for a scene already loaded.
fn psnr_of(s: &scene::Scene, eye_name: &str) -> f64 {
    let eye = optics::presets::preset(eye_name).unwrap().eye();
    let sim = Simulator::new(
        &eye,
        &SimulateOptions {
            method: optics::psf::Method::Geometric,
            ..Default::default()
        },
    )
    .unwrap();
    let (image, depth) = rasterize(s).pictures().unwrap();
    let layered = sim
        .render(&image, &depth, &render::simulator::Silent)
        .unwrap()
        .image
        .to_interleaved();
    let o = sim.optics();
    let settings = ReferenceSettings {
        accommodation_d: o.accommodation_d,
        focus_shift_d: std::array::from_fn(|c| o.channels[c].focus_shift_d),
        ..ReferenceSettings::default()
    };
    let exact = render_reference(s, &eye.wavefront, &settings);
    let psnr = scene::compare::psnr_db(&layered, &exact);
    eprintln!("{}, {eye_name}: PSNR {psnr:.2} dB", s.name);
    psnr
}

#[test]
fn the_tilted_plane_is_within_40_db_of_the_reference() {
    for eye in ["normal", "keratoconus"] {
        assert!(layered_vs_reference("tilted-plane", eye) >= 40.0, "{eye}");
    }
}

#[test]
fn the_occluding_bar_is_within_40_db_of_the_reference() {
    for eye in ["ideal", "myopia"] {
        assert!(layered_vs_reference("occluding-bar", eye) >= 40.0, "{eye}");
    }
}

/// Regression: a wire 2.75 px wide is all edge pixels, so matting found no colour for it and
/// left its antialiased fringe at the wall's depth, a ghost line beside it (30.0 dB).
#[test]
fn a_thin_near_wire_leaves_no_ghost_on_the_far_wall() {
    let text = r#"
        [view]
        fov_deg = 2.0
        width = 120
        height = 120
        [[object]]
        distance_m = 0.5
        size_m = [0.0004, 1.0]
        color = [1, 1, 1]
        [[object]]
        shape = "plane"
        distance_m = 5.0
        color = [0.02, 0.02, 0.02]
    "#;
    let s = parse(
        text,
        "wire.toml",
        "wire",
        Path::new("."),
        DEFAULT_WHITE_CD_M2,
    )
    .unwrap();
    let psnr = psnr_of(&s, "ideal");
    assert!(psnr >= 40.0, "{psnr}");
}

#[ignore = "survey of every preset, for the figures in the notes"]
#[test]
fn every_preset_against_the_reference() {
    for eye in optics::presets::preset_names() {
        for scene in ["occluding-bar", "tilted-plane"] {
            layered_vs_reference(scene, eye);
        }
    }
}

#[test]
fn at_an_occluding_edge_the_reference_sees_around_the_bar_exactly() {
    // A dark bar at 0.5 m before a uniform wall at 2 m, seen by the aberration-free eye focused
    // at infinity: from pupil point x the bar hides directions shifted by x D_bar, so the
    // fraction of the pupil that sees the bar is the bar's indicator averaged over a disk of
    // radius R D_bar, and the colour mixes bar and wall in that proportion.
    let text = r#"
        [view]
        fov_deg = 8.0
        width = 160
        height = 9
        [[object]]
        shape = "plane"
        distance_m = 2.0
        color = [0.5, 0.5, 0.5]
        [[object]]
        distance_m = 0.5
        size_m = [0.01, 1.0]
        color = [0.05, 0.05, 0.05]
    "#;
    let s = parse(
        text,
        "edge.toml",
        "edge",
        Path::new("."),
        DEFAULT_WHITE_CD_M2,
    )
    .unwrap();
    let eye = optics::presets::preset("ideal").unwrap().eye();
    let got = render_reference(&s, &eye.wavefront, &ReferenceSettings::default());
    let (half_bar, blur) = (0.005 / 0.5, eye.wavefront.pupil_radius_mm() * 1e-3 * 2.0);
    const GRID: usize = 300;
    let mut worst: f64 = 0.0;
    for col in 55..106 {
        let u = s.view.direction(col as f64 + 0.5, 4.5)[0];
        let (mut hit, mut all) = (0usize, 0usize);
        for i in 0..GRID {
            for j in 0..GRID {
                let x = 2.0 * (i as f64 + 0.5) / GRID as f64 - 1.0;
                let y = 2.0 * (j as f64 + 0.5) / GRID as f64 - 1.0;
                if x * x + y * y <= 1.0 {
                    all += 1;
                    hit += usize::from((u + x * blur).abs() < half_bar);
                }
            }
        }
        let a = hit as f64 / all as f64;
        let want = 0.05 * a + 0.5 * (1.0 - a);
        worst = worst.max((got[(4 * 160 + col) * 3] as f64 - want).abs());
    }
    assert!(worst < 0.006, "worst difference {worst}");
}
