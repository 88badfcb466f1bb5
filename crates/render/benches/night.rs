//! What straylight and starbursts cost: `cargo bench -p vsi-render --bench night`
//! (`VSI_BENCH_SIZE=1920x1080` is the default; `VSI_BENCH_EYES=keratoconus` for others).
//!
//! The ground-plane scene in colour through one simulator without either, one with the CIE
//! straylight of a 70-year-old and one with starbursts, each rendering twice: the first
//! render pays for the PSFs, the second only for the layers and the additions. Two ratios:
//! the whole render against the render without, in the same run (sensitive to the machine's
//! load between the runs), and, within each render, its layers plus the addition against its
//! layers alone (the addition's own cost, insensitive to load that changes between renders).
//! The bound for straylight is 1.3x.

#[path = "scene.rs"]
mod scene;

use std::time::Instant;

use optics::straylight::Straylight;
use render::simulator::Silent;
use render::{SimulateOptions, Simulator, StraylightChoice};

fn main() {
    let (w, h) = scene::size_from_env((1920, 1080));
    let eyes = scene::eyes_from_env("normal");
    let (img, depth) = scene::ground_plane(w, h);
    println!(
        "ground plane {w} x {h}, {:.3} arcmin/px, colour; straylight: CIE, age 70, pigmentation 0.5",
        img.arcmin_per_px()
    );
    println!("| eye | addition | render | time | against no addition | addition | (layers + addition) / layers |");
    println!("|---|---|---|---|---|---|---|");
    let model = Straylight::cie(70.0, 0.5).unwrap();
    for name in &eyes {
        let eye = optics::presets::preset(name).unwrap().eye();
        let mut base = [0.0; 2];
        for (what, straylight, starburst) in [
            ("none", StraylightChoice::Off, false),
            ("straylight", StraylightChoice::Model(model), false),
            ("starburst", StraylightChoice::Off, true),
        ] {
            let sim = Simulator::new(
                &eye,
                &SimulateOptions {
                    straylight,
                    starburst,
                    ..SimulateOptions::default()
                },
            )
            .unwrap();
            for (k, pass) in ["first (PSFs + layers)", "again (layers)"]
                .iter()
                .enumerate()
            {
                let start = Instant::now();
                let r = sim.render(&img, &depth, &Silent).unwrap();
                let total = start.elapsed().as_secs_f64();
                let added = r.seconds_straylight + r.seconds_starburst;
                if what == "none" {
                    base[k] = total;
                }
                println!(
                    "| {name} | {what} | {pass} | {total:.2} s | {:.3} | {added:.3} s | {:.3} |",
                    total / base[k],
                    (r.seconds_layers + added) / r.seconds_layers
                );
            }
        }
    }
}
