//! Benchmark figures for the README, as one process per run so that peak memory is the
//! render's own: `cargo run --release -p vsi-render --example render_figures -- MODE W H`
//! with MODE `fast`, `naive` or `flat`. Prints seconds, planes and peak resident memory.

#[path = "../benches/scene.rs"]
mod scene;

use std::time::Instant;

use render::{render, DepthMap, RenderSettings};

fn peak_rss_mb() -> f64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmHWM:"))
                .and_then(|l| l.split_whitespace().nth(1)?.parse::<f64>().ok())
        })
        .map_or(f64::NAN, |kb| kb / 1024.0)
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let mode = args.get(1).map_or("fast", String::as_str);
    let w: usize = args.get(2).and_then(|v| v.parse().ok()).unwrap_or(1920);
    let h: usize = args.get(3).and_then(|v| v.parse().ok()).unwrap_or(1080);
    let accommodation: f64 = args.get(4).and_then(|v| v.parse().ok()).unwrap_or(0.0);
    let (img, mut depth) = scene::ground_plane(w, h);
    if mode == "flat" {
        depth = DepthMap::uniform(w, h, 1.0).unwrap();
    }
    let planes = scene::planes(&depth, img.arcmin_per_px(), accommodation);
    let settings = if mode == "naive" {
        RenderSettings::naive()
    } else {
        RenderSettings::default()
    };
    let t = Instant::now();
    let out = render(&img, &depth, &planes, &settings, &|_, _| {}).unwrap();
    let secs = t.elapsed().as_secs_f64();
    let reduced = out.layers.iter().filter(|l| l.reduce > 1).count();
    let area: usize = out
        .layers
        .iter()
        .map(|l| l.region.width() * l.region.height())
        .sum();
    println!(
        "{mode} {w}x{h}: {secs:.3} s, {} planes ({reduced} reduced), {:.1} frames of layer area, \
         {:.1} ms/plane, peak {:.0} MB, threads {}",
        out.layers.len(),
        area as f64 / (w * h) as f64,
        1e3 * secs / out.layers.len() as f64,
        peak_rss_mb(),
        rayon::current_num_threads()
    );
}
