//! What a clip costs with fixed optics: `cargo bench -p vsi-render --bench frames`
//! (`VSI_BENCH_SIZE=1920x1080`, `VSI_BENCH_FRAMES=24`, `VSI_BENCH_EYES=keratoconus` for others).
//!
//! N frames of the ground-plane scene, each panned one pixel further, go through one
//! simulator, as `vsi video` sends a clip. The baseline is the bound the clip should stay
//! under: N times the first frame's layer time plus its PSF time, measured in the same run.
//! A second clip also moves its depth map with the picture (a depth map per frame) and is
//! prepared first with the planes of all its frames (`Simulator::prepare`), as `vsi video
//! --depth-frames` does.

#[path = "scene.rs"]
mod scene;

use std::time::Instant;

use render::simulator::Silent;
use render::{DepthMap, LinearImage, SimulateOptions, Simulator};

/// `img` panned left by `k` pixels (wrapping around).
fn panned(img: &LinearImage, k: usize) -> LinearImage {
    let (w, h) = (img.width(), img.height());
    let channels = img.channels().clone().map(|c| {
        let mut out = Vec::with_capacity(w * h);
        for row in c.chunks_exact(w) {
            out.extend_from_slice(&row[k % w..]);
            out.extend_from_slice(&row[..k % w]);
        }
        out
    });
    LinearImage::new(w, h, img.arcmin_per_px(), channels).unwrap()
}

/// `depth` panned as [`panned`] pans a picture.
fn panned_depth(depth: &DepthMap, k: usize) -> DepthMap {
    let (w, h) = (depth.width(), depth.height());
    let mut out = Vec::with_capacity(w * h);
    for row in depth.diopters().chunks_exact(w) {
        out.extend_from_slice(&row[k % w..]);
        out.extend_from_slice(&row[..k % w]);
    }
    DepthMap::from_diopters(w, h, out).unwrap()
}

fn main() {
    let (w, h) = scene::size_from_env((1280, 720));
    let frames: usize = std::env::var("VSI_BENCH_FRAMES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(8);
    let eyes = scene::eyes_from_env("normal");
    let (img, depth) = scene::ground_plane(w, h);
    println!(
        "ground plane {w} x {h}, {:.3} arcmin/px, colour, {frames} frames panned 1 px each",
        img.arcmin_per_px()
    );
    println!("| clip | eye | time | baseline: N x layers + PSFs of frame 1 | ratio | PSFs after frame 1 |");
    println!("|---|---|---|---|---|---|");
    for name in &eyes {
        let eye = optics::presets::preset(name).unwrap().eye();
        for moving_depth in [false, true] {
            let sim = Simulator::new(&eye, &SimulateOptions::default()).unwrap();
            let start = Instant::now();
            if moving_depth {
                let planes: Vec<f64> = (0..frames)
                    .flat_map(|k| sim.plan(&panned_depth(&depth, k)).unwrap())
                    .collect();
                sim.prepare(&planes, img.arcmin_per_px(), &Silent).unwrap();
            }
            let prepared_s = start.elapsed().as_secs_f64();
            let mut first = None;
            let mut later_psfs = 0;
            for k in 0..frames {
                let d = if moving_depth {
                    panned_depth(&depth, k)
                } else {
                    depth.clone()
                };
                let r = sim.render(&panned(&img, k), &d, &Silent).unwrap();
                match first {
                    None => first = Some((r.seconds_psf + prepared_s, r.seconds_layers)),
                    Some(_) => later_psfs += r.psfs_computed,
                }
            }
            let total = start.elapsed().as_secs_f64();
            let (psf_s, layers_s) = first.unwrap();
            let bound = frames as f64 * layers_s + psf_s;
            println!(
                "| {} | {name} | {total:.2} s | {bound:.2} s ({frames} x {layers_s:.2} + {psf_s:.2}) | {:.2} | {later_psfs} |",
                if moving_depth { "depth per frame, prepared" } else { "fixed depth" },
                total / bound
            );
        }
    }
}
