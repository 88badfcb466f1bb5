//! `scenes/night-street.toml` holds the light its header promises: a 0.01 cd/m2 sky, lamps of
//! 10^4 to 10^5 cd/m2 from 8 to 80 m, headlights, lit windows and a dimly lit road, each at its
//! own depth, and lamp pixels at luminance / white.

use scene::luminance::rec709_y;
use scene::{load, rasterize, Scene, SceneImage, DEFAULT_WHITE_CD_M2};
use std::path::Path;

/// The least luminance of a lamp, a headlight or a tail light in the file (windows are 50
/// at most).
const LAMP_CD_M2: f64 = 300.0;

fn night_street() -> Scene {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes/night-street.toml");
    load(&path, DEFAULT_WHITE_CD_M2).unwrap()
}

/// The luminance in cd/m2 the file gives the object called `name`.
fn cd_m2(s: &Scene, name: &str) -> f64 {
    let o = s.objects.iter().find(|o| o.name == name).unwrap();
    o.luminance_cd_m2.unwrap()
}

/// The pixel whose centre is nearest the direction of `p` (view coordinates, metres).
fn pixel_of(s: &Scene, p: [f64; 3]) -> (usize, usize) {
    let t = s.view.tan_per_px();
    let col = p[0] / p[2] / t + 0.5 * s.view.width as f64;
    let row = 0.5 * s.view.height as f64 - p[1] / p[2] / t;
    (col as usize, row as usize)
}

fn y_at(img: &SceneImage, (col, row): (usize, usize)) -> f64 {
    let i = 3 * (row * img.width + col);
    rec709_y([img.rgb[i], img.rgb[i + 1], img.rgb[i + 2]])
}

#[test]
fn every_object_has_the_luminance_its_kind_is_given() {
    let s = night_street();
    assert_eq!(
        (s.view.width, s.view.height, s.view.fov_deg),
        (640, 360, 40.0)
    );
    // The sky: 0.01 cd/m2 at the 100 cd/m2 white.
    assert!((rec709_y(s.background) * DEFAULT_WHITE_CD_M2 - 0.01).abs() < 1e-9);
    let mut lamps = 0;
    for o in &s.objects {
        let l = o
            .luminance_cd_m2
            .unwrap_or_else(|| panic!("{}: every object of a night scene has cd/m2", o.name));
        let n = o.name.as_str();
        let range = if n.ends_with("pole") || n.ends_with("arm") {
            0.1..=2.0
        } else if n.contains("lamp") || n.contains("lantern") || n.contains("headlight") {
            lamps += 1;
            1e4..=1e5
        } else if n.contains("tail light") {
            1e2..=1e4
        } else if n.starts_with("window") {
            10.0..=50.0
        } else {
            // Road, pavement, house fronts, car bodies.
            0.1..=2.0
        };
        assert!(range.contains(&l), "{n}: {l} cd/m2");
    }
    // Two lanterns, four road lamps, four headlights.
    assert_eq!(lamps, 10);
}

#[test]
fn lamps_are_luminance_over_white_at_their_own_depth() {
    let mut s = night_street();
    // One ray per pixel is enough away from the lamps; near them the rasterizer adds its own.
    s.supersample = 1;
    let img = rasterize(&s);
    let white = DEFAULT_WHITE_CD_M2;
    // Lamps many pixels across: their centre pixel is L / white.
    for (name, centre) in [
        ("lantern 8 m", [-1.2, 1.4, 7.99]),
        ("lantern 20 m", [-1.2, 1.4, 19.99]),
        ("oncoming car left headlight", [1.9, -0.9, 39.98]),
    ] {
        let at = pixel_of(&s, centre);
        let want = cd_m2(&s, name) / white;
        assert!((y_at(&img, at) / want - 1.0).abs() < 1e-3, "{name}");
        let z = img.depth_m[at.1 * img.width + at.0];
        assert!((z as f64 - centre[2]).abs() < 0.01, "{name}: depth {z}");
    }
    // A road lamp seen nearly edge-on (0.8 px tall at 60 m; the one at 80 m is partly behind
    // the pole at 50 m) and the far car's headlights (1 px): the pixels there hold the lamp's
    // light, L times its solid angle, and the lamp's depth.
    for (name, centre, omega_sr) in [
        (
            "road lamp 60 m far side",
            [7.2, 6.35, 60.0],
            disc_seen_from_below(0.5, [7.2, 6.35, 60.0]),
        ),
        (
            "far car left headlight",
            [2.6, -0.9, 120.0],
            frontal_disc(0.18, [2.6, -0.9, 120.0]),
        ),
    ] {
        let (col, row) = pixel_of(&s, centre);
        let t = s.view.tan_per_px();
        let (mut light, mut background) = (0.0, 0.0);
        for r in row - 3..=row + 3 {
            for c in col - 4..=col + 4 {
                let d = s.view.direction(c as f64 + 0.5, r as f64 + 0.5);
                let omega = t * t / (1.0 + d[0] * d[0] + d[1] * d[1]).powf(1.5);
                light += y_at(&img, (c, r)) * omega;
                background += omega;
            }
        }
        let want = cd_m2(&s, name) / white * omega_sr;
        // What else is in the window (sky, road at 1.5 cd/m2 at most) is below 1e-4 of it.
        let rest_bound = 0.015 * background;
        assert!(
            (light - want).abs() < 0.02 * want + rest_bound,
            "{name}: {light} vs {want}"
        );
        // A depth on the lamp (the road lamp's lens spans 59.75 to 60.25 m).
        let z = img.depth_m[row * img.width + col];
        assert!((z as f64 - centre[2]).abs() <= 0.25, "{name}: depth {z}");
    }
}

/// Solid angle of a frontal disc of `diameter_m` at `c` (small against its distance).
fn frontal_disc(diameter_m: f64, c: [f64; 3]) -> f64 {
    let r2 = c[0] * c[0] + c[1] * c[1] + c[2] * c[2];
    std::f64::consts::PI * 0.25 * diameter_m * diameter_m * c[2] / r2.powf(1.5)
}

/// Solid angle of a horizontal disc (its normal `Y`) at `c`, seen from the eye below it.
fn disc_seen_from_below(diameter_m: f64, c: [f64; 3]) -> f64 {
    let r2 = c[0] * c[0] + c[1] * c[1] + c[2] * c[2];
    std::f64::consts::PI * 0.25 * diameter_m * diameter_m * c[1].abs() / r2.powf(1.5)
}

#[test]
fn the_street_spans_depths_from_7_m_to_the_sky_and_shows_every_lamp() {
    let mut s = night_street();
    s.supersample = 1;
    let img = rasterize(&s);
    let near = img.depth_m.iter().cloned().fold(f32::INFINITY, f32::min);
    // The pavement at the bottom edge, nearer than the nearest lamp (8 m).
    assert!(near > 7.0 && near < 8.0, "nearest {near}");
    assert!(
        img.depth_m.iter().any(|d| d.is_infinite()),
        "the sky is in view"
    );
    // Every light (a lamp, a headlight, a tail light, a window) is in view, and every lamp
    // wholly: near it the street gives at least the light the lamp gives alone on black, so
    // no pole hides part of it (a window may be, as one is behind the nearest lantern pole).
    for (k, o) in s.objects.iter().enumerate() {
        let l = o.luminance_cd_m2.unwrap();
        if l < 10.0 {
            continue;
        }
        let mut alone = s.clone();
        alone.objects = vec![s.objects[k].clone()];
        alone.background = [0.0; 3];
        let own = rasterize(&alone);
        let lit: Vec<usize> = (0..own.width * own.height)
            .filter(|&i| own.rgb[3 * i..3 * i + 3].iter().any(|&v| v > 0.0))
            .collect();
        let on_black: f64 = lit.iter().map(|&i| y_of(&own, i)).sum();
        let in_street: f64 = lit.iter().map(|&i| y_of(&img, i)).sum();
        assert!(on_black > 0.0, "{} is out of view", o.name);
        if l >= LAMP_CD_M2 {
            assert!(
                in_street > 0.99 * on_black,
                "{} is partly hidden: {in_street} of {on_black}",
                o.name
            );
        }
    }
}

fn y_of(img: &SceneImage, i: usize) -> f64 {
    rec709_y([img.rgb[3 * i], img.rgb[3 * i + 1], img.rgb[3 * i + 2]])
}
