//! Render speed on the README's benchmark scene (a 1920 x 1080 ground plane under a sky, depth
//! from 0.3 m to infinity, 6 mm pupil, eye focused at infinity, geometric defocus PSFs), with
//! the straightforward method (whole-frame FFT of every layer) and the same image at one depth
//! as baselines in the same run. `cargo bench -p vsi-render --bench render`; set
//! `RAYON_NUM_THREADS=2` for the 2-core figure. `VSI_BENCH_SIZE=WxH` changes the frame.

mod scene;

use criterion::{criterion_group, criterion_main, Criterion};
use render::{render, DepthMap, RenderSettings};

/// Dioptric distance of the one-depth baseline (1 m).
const FLAT_D: f32 = 1.0;

fn size() -> (usize, usize) {
    std::env::var("VSI_BENCH_SIZE")
        .ok()
        .and_then(|s| {
            let (w, h) = s.split_once('x')?;
            Some((w.parse().ok()?, h.parse().ok()?))
        })
        .unwrap_or((1920, 1080))
}

fn bench(c: &mut Criterion) {
    let (w, h) = size();
    let (img, depth) = scene::ground_plane(w, h);
    let planes = scene::planes(&depth, img.arcmin_per_px(), 0.0);
    let flat = DepthMap::uniform(w, h, FLAT_D).unwrap();
    let flat_planes = scene::planes(&flat, img.arcmin_per_px(), 0.0);
    let mut g = c.benchmark_group(format!("render {w}x{h}, {} planes", planes.len()));
    g.sample_size(10);
    let quiet = |_: usize, _: usize| {};
    g.bench_function("vsi", |b| {
        b.iter(|| render(&img, &depth, &planes, &RenderSettings::default(), &quiet).unwrap())
    });
    g.bench_function("one depth (1 m)", |b| {
        b.iter(|| {
            render(
                &img,
                &flat,
                &flat_planes,
                &RenderSettings::default(),
                &quiet,
            )
            .unwrap()
        })
    });
    g.bench_function("vsi, full resolution", |b| {
        let s = RenderSettings {
            reduce_tolerance: 0.0,
            ..RenderSettings::default()
        };
        b.iter(|| render(&img, &depth, &planes, &s, &quiet).unwrap())
    });
    g.bench_function("naive whole-frame", |b| {
        b.iter(|| render(&img, &depth, &planes, &RenderSettings::naive(), &quiet).unwrap())
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
