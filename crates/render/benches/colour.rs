//! The speed figures for real eyes in colour, each against a baseline run in the same process:
//! `cargo bench -p vsi-render --bench colour` (`VSI_BENCH_SIZE=4000x3000` for another size,
//! `VSI_BENCH_EYES=normal,keratoconus` for other eyes).
//!
//! - PSF phase: the simulator's PSFs for every plane of the ground-plane scene (three
//!   wavelengths), by the Nyquist engine and by the fine-grid reference it replaced.
//! - Render: the whole scene through `Simulator::render` (PSFs and layers, no file I/O), in
//!   colour and at one wavelength.
//! - Again: a second picture of the same size through the same simulator, whose PSF cache
//!   leaves only the layers; the baseline is the first render.
//! - Last, the process's peak memory (its high-water mark over all of the above).
//!
//! `vsi render` end to end against an earlier commit, with file I/O and each run's own peak
//! memory, is `bench/compare_commits.sh`; the numpy baseline is `bench/run_numpy_baseline.sh`.
//!
//! The last column gives the speed issue's target where this bench measures that figure
//! (docs/benchmarks.md, "Speed in colour"). Wall times on a shared machine drift with its
//! load: compare the ratios, which come from runs made back to back.

#[path = "scene.rs"]
mod scene;

use std::time::Instant;

use optics::psf::WaveEngine;
use render::simulator::Silent;
use render::{DepthMap, LinearImage, SimulateOptions, Simulator, Spectrum};

/// The one-wavelength render's wavelength (nm), as `vsi render --mono`.
const MONO_NM: f64 = render::simulator::options::MONO_WAVELENGTH_NM;

fn eye(name: &str) -> optics::Eye {
    optics::presets::preset(name)
        .unwrap_or_else(|| panic!("no preset {name}"))
        .eye()
}

/// Pixels spanning the scene's depths, one per step of a fine ramp: the same planes and
/// PSFs as the scene, at next to no layer cost.
fn depth_strip(arcmin: f64) -> (LinearImage, DepthMap) {
    const STRIP_PX: usize = 1024;
    let near_d = 1.0 / scene::NEAR_M;
    let d: Vec<f32> = (0..STRIP_PX)
        .map(|i| (near_d * i as f64 / (STRIP_PX - 1) as f64) as f32)
        .collect();
    let grey = || vec![0.5; STRIP_PX];
    let img = LinearImage::new(STRIP_PX, 1, arcmin, [grey(), grey(), grey()]).unwrap();
    (img, DepthMap::from_diopters(STRIP_PX, 1, d).unwrap())
}

/// CPU seconds this process has used (user + system), from `/proc/self/stat`; NaN where
/// that file is missing. Unlike wall time it hardly grows when other processes load the
/// machine.
fn cpu_seconds() -> f64 {
    // Clock ticks per second of the utime and stime fields on Linux.
    const TICKS_PER_S: f64 = 100.0;
    std::fs::read_to_string("/proc/self/stat")
        .ok()
        .and_then(|s| {
            let after = &s[s.rfind(')')? + 2..];
            let f: Vec<&str> = after.split_whitespace().collect();
            // Fields 14 and 15 of the file (utime, stime) are 11 and 12 after the name.
            Some((f.get(11)?.parse::<f64>().ok()? + f.get(12)?.parse::<f64>().ok()?) / TICKS_PER_S)
        })
        .unwrap_or(f64::NAN)
}

/// The speed issue's target for the PSF phase (s): the normal eye in colour at 1080p.
fn psf_target_s(eye: &str, size: (usize, usize)) -> Option<f64> {
    (eye == "normal" && size == (1920, 1080)).then_some(0.15)
}

/// The speed issue's target for a whole render (s, 2 cores). The targets are end to
/// end with reading and writing, which this bench leaves out, so meeting one here is
/// necessary, not sufficient.
fn render_target_s(eye: &str, spectrum: Spectrum, size: (usize, usize)) -> Option<f64> {
    match (eye, spectrum, size) {
        ("normal", Spectrum::Rgb, (1920, 1080)) => Some(1.0),
        ("keratoconus", Spectrum::Rgb, (1920, 1080)) => Some(2.0),
        ("normal", Spectrum::Mono(_), (1920, 1080)) => Some(0.7),
        ("keratoconus", Spectrum::Rgb, (4000, 3000)) => Some(8.0),
        _ => None,
    }
}

/// "met" or "missed" against a target, with the target; empty without one.
fn against(target_s: Option<f64>, seconds: f64) -> String {
    match target_s {
        Some(t) if seconds <= t => format!("{t:.2} s: met"),
        Some(t) => format!("{t:.2} s: missed ({:.1}x over)", seconds / t),
        None => String::new(),
    }
}

/// Wall and CPU seconds of the PSF phase, and the PSFs computed.
fn psf_seconds(name: &str, engine: WaveEngine, arcmin: f64) -> (f64, f64, usize) {
    let opts = SimulateOptions {
        wave_engine: engine,
        ..SimulateOptions::default()
    };
    let sim = Simulator::new(&eye(name), &opts).unwrap();
    let (img, depth) = depth_strip(arcmin);
    let cpu = cpu_seconds();
    let out = sim.render(&img, &depth, &Silent).unwrap();
    (out.seconds_psf, cpu_seconds() - cpu, out.psfs_computed)
}

fn main() {
    let (w, h) = scene::size_from_env((1920, 1080));
    let eyes = scene::eyes_from_env("normal,keratoconus");
    let (img, depth) = scene::ground_plane(w, h);
    let arcmin = img.arcmin_per_px();
    println!("ground plane {w} x {h}, {arcmin:.3} arcmin/px, colour unless marked mono");
    println!("| figure | eye | time | baseline | ratio | speed target |");
    println!("|---|---|---|---|---|---|");
    for name in &eyes {
        // VSI_BENCH_NO_BASELINE skips the slow reference (for profiling the fast path).
        let (fine, fine_cpu, _) = if std::env::var_os("VSI_BENCH_NO_BASELINE").is_some() {
            (f64::NAN, f64::NAN, 0)
        } else {
            psf_seconds(name, WaveEngine::FineGrid, arcmin)
        };
        let (fast, fast_cpu, count) = psf_seconds(name, WaveEngine::Nyquist, arcmin);
        println!(
            "| PSF phase ({count} PSFs), baseline fine grid | {name} | {fast:.3} s ({fast_cpu:.2} s CPU) | {fine:.3} s ({fine_cpu:.2} s CPU) | {:.1}x ({:.1}x CPU) | {} |",
            fine / fast,
            fine_cpu / fast_cpu,
            against(psf_target_s(name, (w, h)), fast)
        );
    }
    if std::env::var_os("VSI_BENCH_PSF_ONLY").is_some() {
        return;
    }
    for name in &eyes {
        for spectrum in [Spectrum::Rgb, Spectrum::Mono(MONO_NM)] {
            let opts = SimulateOptions {
                spectrum,
                ..SimulateOptions::default()
            };
            let label = match spectrum {
                Spectrum::Rgb => name.clone(),
                Spectrum::Mono(_) => format!("{name}, mono"),
            };
            let sim = Simulator::new(&eye(name), &opts).unwrap();
            let t = Instant::now();
            let first = sim.render(&img, &depth, &Silent).unwrap();
            let first_s = t.elapsed().as_secs_f64();
            // Another picture of the same size and depth: the channels rotated.
            let [r, g, b] = img.channels().clone();
            let other = LinearImage::new(w, h, arcmin, [g, b, r]).unwrap();
            let t = Instant::now();
            let again = sim.render(&other, &depth, &Silent).unwrap();
            let again_s = t.elapsed().as_secs_f64();
            println!(
                "| render (PSFs {:.2} s + layers {:.2} s) | {label} | {first_s:.2} s | | | {} |",
                first.seconds_psf,
                first.seconds_layers,
                against(render_target_s(name, spectrum, (w, h)), first_s)
            );
            println!(
                "| render again, {} PSFs computed, baseline the first | {label} | {again_s:.2} s | {first_s:.2} s | {:.2}x | |",
                again.psfs_computed,
                first_s / again_s
            );
        }
    }
    // The high-water mark of every render above together (the largest of them sets it).
    println!("peak memory of the process: {:.0} MB", scene::peak_rss_mb());
}
