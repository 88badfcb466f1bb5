//! Analytic PSFs and scenes for the render tests.
#![allow(dead_code)]

use optics::Psf;
use render::{DepthPlane, PlanePsf};

/// Area of the disk of radius `r` (centred at the origin) inside the pixel square centred on
/// `(x, y)`, integrated column by column (exact up to the quadrature of a smooth function).
fn disk_area_in_pixel(r: f64, x: f64, y: f64) -> f64 {
    const STEPS: usize = 64;
    let mut area = 0.0;
    for s in 0..STEPS {
        let u = x - 0.5 + (s as f64 + 0.5) / STEPS as f64;
        if u.abs() >= r {
            continue;
        }
        let half = (r * r - u * u).sqrt();
        let lo = (y - 0.5).max(-half);
        let hi = (y + 0.5).min(half);
        area += (hi - lo).max(0.0) / STEPS as f64;
    }
    area
}

/// A uniform geometric blur disk of diameter `diameter_px`, each pixel weighted by its area
/// inside the disk; a disk smaller than a pixel is a delta.
pub fn disk(diameter_px: f64, arcmin_per_px: f64) -> Psf {
    let r = 0.5 * diameter_px;
    if r < 0.5 {
        return Psf::delta(1, arcmin_per_px).unwrap();
    }
    let half = (r + 0.5).ceil() as usize;
    let size = 2 * half + 1;
    let data = (0..size * size)
        .map(|i| {
            let (row, col) = (i / size, i % size);
            disk_area_in_pixel(r, col as f64 - half as f64, row as f64 - half as f64)
        })
        .collect();
    Psf::from_samples(size, arcmin_per_px, data, 0.0).unwrap()
}

/// The geometric defocus disk for pupil `pupil_mm`, plane `d` and accommodation `a` (OPTICS.md
/// section 2: angular diameter p |D - A| rad).
pub fn defocus_disk(pupil_mm: f64, d: f64, a: f64, arcmin_per_px: f64) -> Psf {
    let diameter_arcmin = pupil_mm * 1e-3 * (d - a).abs() * (180.0 / std::f64::consts::PI) * 60.0;
    disk(diameter_arcmin / arcmin_per_px, arcmin_per_px)
}

/// A Gaussian of standard deviation `sigma_px`, shifted by `(dx, dy)` px, window radius 4 sigma.
pub fn gaussian(sigma_px: f64, dx: f64, dy: f64, arcmin_per_px: f64) -> Psf {
    let half = (4.0 * sigma_px + dx.abs().max(dy.abs())).ceil() as usize;
    let size = 2 * half + 1;
    let data = (0..size * size)
        .map(|i| {
            let (row, col) = (
                (i / size) as f64 - half as f64,
                (i % size) as f64 - half as f64,
            );
            let (x, y) = (col - dx, row - dy);
            (-(x * x + y * y) / (2.0 * sigma_px * sigma_px)).exp()
        })
        .collect();
    Psf::from_samples(size, arcmin_per_px, data, 0.0).unwrap()
}

/// Depth planes with geometric defocus PSFs.
pub fn defocus_planes(
    diopters: &[f64],
    pupil_mm: f64,
    accommodation_d: f64,
    arcmin_per_px: f64,
) -> Vec<DepthPlane> {
    diopters
        .iter()
        .map(|&d| DepthPlane {
            diopters: d,
            psf: PlanePsf::Mono(defocus_disk(pupil_mm, d, accommodation_d, arcmin_per_px)),
        })
        .collect()
}

/// Reproducible values in 0..1.
pub fn pseudo_random(n: usize, seed: u64) -> Vec<f32> {
    let mut s = seed;
    (0..n)
        .map(|_| {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (s >> 40) as f32 / (1u64 << 24) as f32
        })
        .collect()
}

/// The image convolved with a kernel at `(row, col)`, the frame extended by edge replication,
/// summed in f64 straight from the definition.
pub fn convolve_at(ch: &[f32], w: usize, h: usize, psf: &Psf, row: usize, col: usize) -> f64 {
    let (s, c) = (psf.size() as isize, psf.center() as isize);
    let mut acc = 0.0;
    for u in 0..s {
        for v in 0..s {
            let y = (row as isize - (u - c)).clamp(0, h as isize - 1) as usize;
            let x = (col as isize - (v - c)).clamp(0, w as isize - 1) as usize;
            acc += psf.at(u as usize, v as usize) * ch[y * w + x] as f64;
        }
    }
    acc
}
