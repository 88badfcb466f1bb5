//! PSF speed: geometric rays per second (stack splat, slope tracing, and the naive per-ray
//! Zernike baseline in the same run) and the time of a 255 x 255 Fourier PSF.
//!
//! Run with `cargo bench -p vsi-optics --bench psf`. Throughput lines (`thrpt`) are in rays
//! (elements) per second.

use criterion::{black_box, criterion_group, criterion_main, Criterion, Throughput};
use optics::psf::geometric::{sample_point, RaySet};
use optics::psf::{Grid, Method, PsfEngine, PsfOptions};

/// Rays in the geometric benchmarks (2^22, about 4.2 million).
const RAYS: usize = 1 << 22;
/// Depth planes splatted per iteration of the stack benchmark.
const PLANES: usize = 8;
/// Rays in the naive baseline (it is slow).
const NAIVE_RAYS: usize = 1 << 16;

fn keratoconus() -> optics::Eye {
    optics::presets::preset("keratoconus")
        .expect("built-in preset")
        .eye()
}

fn geometric(c: &mut Criterion) {
    let eye = keratoconus();
    let w = eye.wavefront.without_tilt();
    let set = RaySet::new(&w, RAYS, 0.0);
    let grid = Grid::new(255, 0.5).unwrap();
    let mrad = grid.mrad_per_px();
    let mut g = c.benchmark_group("geometric");
    g.sample_size(10);
    g.throughput(Throughput::Elements((set.len() * PLANES) as u64));
    g.bench_function("stack splat, 8 planes x 4.2M rays, 255x255", |b| {
        b.iter(|| {
            for k in 0..PLANES {
                black_box(set.histogram(255, mrad, -1.0 + 0.25 * k as f64));
            }
        })
    });
    g.throughput(Throughput::Elements(RAYS as u64));
    g.bench_function("trace slopes, 4.2M rays (order 6)", |b| {
        b.iter(|| black_box(RaySet::new(&w, RAYS, 0.0)))
    });
    g.throughput(Throughput::Elements(NAIVE_RAYS as u64));
    g.bench_function(
        "baseline: naive per-ray Zernike + nearest splat, 65k rays",
        |b| {
            let n = (NAIVE_RAYS as f64).sqrt() as usize;
            let radius = w.pupil_radius_mm();
            b.iter(|| {
                let mut grid = vec![0.0f64; 255 * 255];
                for i in 0..n {
                    for j in 0..n {
                        let (x, y) = sample_point(i, j, n, radius);
                        let (gx, gy) = w.gradient_mrad(x, y);
                        let col = (127.0 - gx / mrad).round() as i64;
                        let row = (127.0 - gy / mrad).round() as i64;
                        if (0..255).contains(&col) && (0..255).contains(&row) {
                            grid[(row * 255 + col) as usize] += 1.0;
                        }
                    }
                }
                black_box(grid)
            })
        },
    );
    g.finish();
}

fn fourier(c: &mut Criterion) {
    let eye = keratoconus();
    let grid = Grid::new(255, 0.5).unwrap();
    let opts = PsfOptions {
        method: Method::Wave,
        ..PsfOptions::default()
    };
    let mut g = c.benchmark_group("fourier");
    g.sample_size(10);
    g.bench_function(
        "keratoconus 255x255 at 0.5 arcmin: plan + PSF + Strehl",
        |b| b.iter(|| black_box(optics::psf::compute_psf(&eye, &opts, grid).unwrap())),
    );
    let engine = PsfEngine::new(&eye, &opts, grid, &[0.0]).unwrap();
    g.bench_function(
        "keratoconus 255x255 at 0.5 arcmin: one depth of a stack",
        |b| b.iter(|| black_box(engine.compute(0, 0.0, false).unwrap())),
    );
    g.finish();
}

criterion_group!(benches, geometric, fourier);
criterion_main!(benches);
