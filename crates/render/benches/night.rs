//! What straylight costs: `cargo bench -p vsi-render --bench night`
//! (`VSI_BENCH_SIZE=1920x1080` is the default; `VSI_BENCH_EYES=keratoconus` for others).
//!
//! The ground-plane scene in colour, rendered by one simulator without straylight and one
//! with the CIE straylight of a 70-year-old, each twice: the first render pays for the PSFs,
//! the second only for the layers (and the straylight). The baseline is the render without,
//! in the same run; the bound is 1.3x.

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
    println!("| eye | render | without | with | of which straylight | ratio |");
    println!("|---|---|---|---|---|---|");
    let model = Straylight::cie(70.0, 0.5).unwrap();
    for name in &eyes {
        let eye = optics::presets::preset(name).unwrap().eye();
        let mut times = Vec::new();
        for straylight in [StraylightChoice::Off, StraylightChoice::Model(model)] {
            let sim = Simulator::new(
                &eye,
                &SimulateOptions {
                    straylight,
                    ..SimulateOptions::default()
                },
            )
            .unwrap();
            let mut t = Vec::new();
            for _ in 0..2 {
                let start = Instant::now();
                let r = sim.render(&img, &depth, &Silent).unwrap();
                t.push((start.elapsed().as_secs_f64(), r.seconds_straylight));
            }
            times.push(t);
        }
        for (k, what) in ["first (PSFs + layers)", "again (layers)"]
            .iter()
            .enumerate()
        {
            let (without, _) = times[0][k];
            let (with, stray) = times[1][k];
            println!(
                "| {name} | {what} | {without:.2} s | {with:.2} s | {stray:.3} s | {:.3} |",
                with / without
            );
        }
    }
}
