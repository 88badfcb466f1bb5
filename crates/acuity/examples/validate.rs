//! Prints the validation tables of `docs/acuity.md` (the calibration, myopia, presets and
//! Blendowske's blur relation).
//!
//! `cargo run --release -p vsi-acuity --example validate`

use acuity::{predict, Acuity, AcuityOptions};
use optics::refraction::{wavefront_from_rx, SpheroCylinder};
use optics::Eye;
use std::time::Instant;

fn rx_eye(sphere_d: f64, cyl_d: f64, axis_deg: f64, pupil_mm: f64) -> Eye {
    let rx = SpheroCylinder {
        sphere_d,
        cylinder_d: cyl_d,
        axis_deg,
    };
    Eye {
        name: format!("rx {sphere_d} {cyl_d} x {axis_deg}"),
        source: None,
        side: None,
        wavefront: wavefront_from_rx(rx, pupil_mm, acuity::DEFAULT_WAVELENGTH_NM).unwrap(),
        straylight: None,
    }
}

fn run(eye: &Eye, opts: &AcuityOptions) -> Acuity {
    let t = Instant::now();
    let a = predict(eye, opts).unwrap();
    eprintln!(
        "  [{}: {:.3} in {:.2} s, psf {} {} px at {} arcmin, V {:.3} D]",
        eye.name,
        a.logmar,
        t.elapsed().as_secs_f64(),
        a.psf.method,
        a.psf.size,
        a.psf.arcmin_per_px,
        a.psf.vergence_d
    );
    a
}

fn main() {
    let at = |p: f64| AcuityOptions {
        pupil_mm: Some(p),
        ..AcuityOptions::default()
    };
    let cal = run(&acuity::calibration_eye(), &at(4.0));
    println!("calibration eye, 4 mm, 6 m: logMAR {:.3}", cal.logmar);

    println!("\npure myopia, 4 mm, 6 m");
    for s in [0.0, -0.25, -0.5, -1.0, -1.5, -2.0, -3.0] {
        let a = run(&rx_eye(s, 0.0, 0.0, 4.0), &at(4.0));
        println!("{s:>6.2} D  logMAR {:.3}", a.logmar);
    }

    println!("\npresets at 5 mm, 6 m: as measured | second order zeroed");
    for name in ["ideal", "normal", "keratoconus"] {
        let eye = optics::presets::preset(name).unwrap().eye();
        let a = run(&eye, &at(5.0));
        let h = run(&acuity::higher_order_only(&eye, 5.0).unwrap(), &at(5.0));
        println!("{name:<12} {:.3} | {:.3}", a.logmar, h.logmar);
    }

    println!("\nBlendowske 2015: logMAR(b) - logMAR(0) vs log10(1 + b^2), myopic defocus");
    let bs = [0.25, 0.5, 1.0, 1.5, 2.0, 3.0];
    for pupil in [3.0, 4.0, 5.0] {
        for (label, eye) in [
            ("ideal", rx_eye(0.0, 0.0, 0.0, pupil)),
            (
                "normal HO",
                acuity::higher_order_only(&optics::presets::preset("normal").unwrap().eye(), pupil)
                    .unwrap(),
            ),
        ] {
            let base = run(&eye, &at(pupil)).logmar;
            print!("{pupil} mm {label:<10} base {base:.3}:");
            for b in bs {
                let a = run(
                    &eye,
                    &AcuityOptions {
                        defocus_d: -b,
                        ..at(pupil)
                    },
                );
                print!(
                    "  b={b}: {:.3} (B {:.3})",
                    a.logmar - base,
                    (1.0 + b * b).log10()
                );
            }
            println!();
        }
    }
}
