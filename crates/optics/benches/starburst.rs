//! Starburst speed: one kernel for a 6 mm pupil at 555 nm, 1.25 arcmin per pixel, out to
//! 2 degrees (the figure in `docs/starburst.md`), the widest pupil, and a window that needs
//! the largest FFT allowed.
//!
//! Run with `cargo bench -p vsi-optics --bench starburst`.

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use optics::starburst::starburst_psf;

fn starburst(c: &mut Criterion) {
    let mut g = c.benchmark_group("starburst");
    g.sample_size(10);
    g.bench_function("6 mm, 555 nm, 1.25 arcmin/px, radius 2 deg", |b| {
        b.iter(|| black_box(starburst_psf(6.0, 555.0, 1.25, 120.0, 0).unwrap()))
    });
    g.bench_function("10 mm, 555 nm, 1.25 arcmin/px, radius 2 deg", |b| {
        b.iter(|| black_box(starburst_psf(10.0, 555.0, 1.25, 120.0, 0).unwrap()))
    });
    g.bench_function(
        "6 mm, 555 nm, 1.25 arcmin/px, radius 280 arcmin (FFT 4096, the cap)",
        |b| b.iter(|| black_box(starburst_psf(6.0, 555.0, 1.25, 280.0, 0).unwrap())),
    );
    g.finish();
}

criterion_group!(benches, starburst);
criterion_main!(benches);
