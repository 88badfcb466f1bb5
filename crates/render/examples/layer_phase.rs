//! The layer phase of `vsi render` alone, on an eye's own PSFs, for profiling it without the
//! PSF phase (which dominates a profile otherwise and is measured elsewhere):
//!
//! ```sh
//! # once: the ground-plane scene's planes and PSFs for an eye (colour, or mono at 555 nm)
//! cargo run --release -p vsi-render --example layer_phase -- dump normal rgb 1920 1080 /tmp/normal.planes
//! # then as often as needed, under perf or callgrind too
//! cargo run --release -p vsi-render --example layer_phase -- run /tmp/normal.planes 1920 1080
//! ```
//!
//! `run` renders the scene of `render_figures` (the picture `render_figures -- write` gives
//! `vsi render`) with the settings `vsi render` uses, and prints the seconds, layers, reduced
//! layers and peak memory. `VSI_OUT=FILE` also writes the result (raw little-endian `f32`, linear RGB, `H x W x 3`)
//! for comparing two builds (`layer_phase -- compare A B`: largest difference and PSNR);
//! `VSI_PER_CHANNEL=1` reduces each colour channel by its own factor
//! (`RenderSettings::reduce_per_channel`), `VSI_TOLERANCE=X` sets
//! `RenderSettings::reduce_tolerance`; `VSI_LAYERS=1` prints each layer's region, kernel
//! radius and reduction factors.

#[path = "../benches/scene.rs"]
mod scene;

use std::io::{Read, Write};
use std::time::Instant;

use optics::Psf;
use render::{render, DepthPlane, PlanePsf, SimulateOptions, Simulator, Spectrum};

fn put_psf(out: &mut Vec<u8>, p: &Psf) {
    out.extend((p.size() as u64).to_le_bytes());
    out.extend(p.arcmin_per_px().to_le_bytes());
    p.data().iter().for_each(|v| out.extend(v.to_le_bytes()));
}

fn get_f64(b: &mut &[u8]) -> f64 {
    let (v, rest) = b.split_at(8);
    *b = rest;
    f64::from_le_bytes(v.try_into().unwrap())
}

fn get_u64(b: &mut &[u8]) -> u64 {
    let (v, rest) = b.split_at(8);
    *b = rest;
    u64::from_le_bytes(v.try_into().unwrap())
}

fn get_psf(b: &mut &[u8]) -> Psf {
    let size = get_u64(b) as usize;
    let arcmin = get_f64(b);
    let data = (0..size * size).map(|_| get_f64(b)).collect();
    Psf::from_samples(size, arcmin, data, 0.0).unwrap()
}

fn dump(eye: &str, spectrum: &str, w: usize, h: usize, path: &str) {
    let eye = optics::presets::preset(eye).unwrap().eye();
    let options = SimulateOptions {
        spectrum: match spectrum {
            "rgb" => Spectrum::Rgb,
            _ => Spectrum::Mono(render::simulator::options::MONO_WAVELENGTH_NM),
        },
        ..SimulateOptions::default()
    };
    let sim = Simulator::new(&eye, &options).unwrap();
    let (img, depth) = scene::ground_plane(w, h);
    let (planes, _) = sim.depth_planes(&depth, img.arcmin_per_px()).unwrap();
    let mut out = Vec::new();
    out.extend((planes.len() as u64).to_le_bytes());
    for p in &planes {
        out.extend(p.diopters.to_le_bytes());
        match &p.psf {
            PlanePsf::Mono(psf) => {
                out.extend(1u64.to_le_bytes());
                put_psf(&mut out, psf);
            }
            PlanePsf::Rgb(psfs) => {
                out.extend(3u64.to_le_bytes());
                psfs.iter().for_each(|psf| put_psf(&mut out, psf));
            }
        }
    }
    std::fs::File::create(path)
        .unwrap()
        .write_all(&out)
        .unwrap();
    println!("wrote {} planes to {path}", planes.len());
}

fn load(path: &str) -> Vec<DepthPlane> {
    let mut bytes = Vec::new();
    std::fs::File::open(path)
        .unwrap()
        .read_to_end(&mut bytes)
        .unwrap();
    let mut b = bytes.as_slice();
    let n = get_u64(&mut b);
    (0..n)
        .map(|_| {
            let diopters = get_f64(&mut b);
            let psf = match get_u64(&mut b) {
                1 => PlanePsf::Mono(get_psf(&mut b)),
                _ => PlanePsf::Rgb(Box::new(std::array::from_fn(|_| get_psf(&mut b)))),
            };
            DepthPlane { diopters, psf }
        })
        .collect()
}

fn run(path: &str, w: usize, h: usize) {
    let planes = load(path);
    let (img, depth) = scene::ground_plane(w, h);
    // The settings `vsi render` uses by default (Simulator::new without --exact).
    let settings = render::RenderSettings {
        reduce_per_channel: std::env::var_os("VSI_PER_CHANNEL").is_some(),
        reduce_tolerance: std::env::var("VSI_TOLERANCE")
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(render::RenderSettings::default().reduce_tolerance),
        ..render::RenderSettings::default()
    };
    let t = Instant::now();
    let out = render(&img, &depth, &planes, &settings, &|_, _| {}).unwrap();
    let secs = t.elapsed().as_secs_f64();
    let reduced = out
        .layers
        .iter()
        .filter(|l| l.reduce.iter().any(|&f| f > 1))
        .count();
    println!(
        "{path} {w}x{h}: {secs:.3} s, {} layers ({reduced} reduced), peak {:.0} MB, threads {}",
        out.layers.len(),
        scene::peak_rss_mb(),
        rayon::current_num_threads()
    );
    if std::env::var_os("VSI_LAYERS").is_some() {
        for l in &out.layers {
            let r = l.region;
            println!(
                "{:.4} D: region {}x{} at ({}, {}), kernel radius {}, reduce {:?}",
                l.diopters,
                r.width(),
                r.height(),
                r.x0,
                r.y0,
                l.kernel_radius,
                l.reduce
            );
        }
    }
    if let Ok(file) = std::env::var("VSI_OUT") {
        let rgb = out.image.to_interleaved();
        let mut bytes = Vec::with_capacity(4 * rgb.len());
        rgb.iter().for_each(|v| bytes.extend(v.to_le_bytes()));
        std::fs::write(file, bytes).unwrap();
    }
}

/// Largest difference and PSNR (peak 1) between two results written by `run`.
fn compare(a: &str, b: &str) {
    let read = |p: &str| -> Vec<f32> {
        std::fs::read(p)
            .unwrap()
            .chunks_exact(4)
            .map(|c| f32::from_le_bytes(c.try_into().unwrap()))
            .collect()
    };
    let (a, b) = (read(a), read(b));
    assert_eq!(a.len(), b.len(), "sizes differ");
    let worst = a
        .iter()
        .zip(&b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0f32, f32::max);
    let mse = a
        .iter()
        .zip(&b)
        .map(|(x, y)| ((x - y) as f64).powi(2))
        .sum::<f64>()
        / a.len() as f64;
    println!(
        "max difference {worst:.3e}, PSNR {:.1} dB",
        -10.0 * mse.log10()
    );
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let arg = |i: usize| args.get(i).map(String::as_str).unwrap_or("");
    let num = |i: usize, d: usize| arg(i).parse().unwrap_or(d);
    match arg(1) {
        "dump" => dump(arg(2), arg(3), num(4, 1920), num(5, 1080), arg(6)),
        "run" => run(arg(2), num(3, 1920), num(4, 1080)),
        "compare" => compare(arg(2), arg(3)),
        _ => {
            eprintln!("usage: layer_phase dump EYE rgb|mono W H FILE | run FILE W H | compare A B")
        }
    }
}
