//! The benchmark scene: a textured ground plane under a sky, depth from 0.3 m at the bottom
//! row to infinity at the horizon (half way up), so every plane of the default spacing is used.
#![allow(dead_code)]

use optics::Psf;
use render::{default_spacing_d, plan_planes, DepthMap, DepthPlane, LinearImage, PlanePsf};

/// Pupil diameter of the benchmark in mm.
pub const PUPIL_MM: f64 = 6.0;
/// Horizontal field of view in degrees.
pub const FOV_DEG: f64 = 40.0;
/// Nearest depth (bottom row) in metres.
pub const NEAR_M: f64 = 0.3;

/// Image and depth of the ground-plane scene at `w x h`.
pub fn ground_plane(w: usize, h: usize) -> (LinearImage, DepthMap) {
    let arcmin = FOV_DEG * 60.0 / w as f64;
    let horizon = h / 2;
    let mut s = 0x2545_f491_4f6c_dd1du64;
    let mut noise = || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 40) as f32 / (1u64 << 24) as f32
    };
    let mut channels: [Vec<f32>; 3] = std::array::from_fn(|_| Vec::with_capacity(w * h));
    let mut depth = Vec::with_capacity(w * h);
    for y in 0..h {
        for x in 0..w {
            let d = if y < horizon {
                0.0
            } else {
                (1.0 / NEAR_M) * (y - horizon) as f64 / (h - 1 - horizon) as f64
            };
            depth.push(d as f32);
            let checker = ((x / 24 + y / 24) % 2) as f32;
            let n = noise();
            let rgb = if y < horizon {
                [0.35 + 0.1 * n, 0.5 + 0.1 * n, 0.8]
            } else {
                [0.2 + 0.5 * checker * n, 0.3 + 0.4 * n, 0.1 + 0.2 * checker]
            };
            for c in 0..3 {
                channels[c].push(rgb[c]);
            }
        }
    }
    (
        LinearImage::new(w, h, arcmin, channels).unwrap(),
        DepthMap::from_diopters(w, h, depth).unwrap(),
    )
}

/// Geometric defocus disk (angular diameter p |D - A| rad), area-weighted per pixel.
pub fn defocus_disk(d: f64, accommodation_d: f64, arcmin_per_px: f64) -> Psf {
    let diameter_px =
        PUPIL_MM * 1e-3 * (d - accommodation_d).abs() * (180.0 / std::f64::consts::PI) * 60.0
            / arcmin_per_px;
    let r = 0.5 * diameter_px;
    if r < 0.5 {
        return Psf::delta(1, arcmin_per_px).unwrap();
    }
    let half = (r + 0.5).ceil() as usize;
    let size = 2 * half + 1;
    const SUB: usize = 8;
    let data = (0..size * size)
        .map(|i| {
            let (row, col) = (
                (i / size) as f64 - half as f64,
                (i % size) as f64 - half as f64,
            );
            let mut n = 0;
            for a in 0..SUB {
                for b in 0..SUB {
                    let y = row - 0.5 + (a as f64 + 0.5) / SUB as f64;
                    let x = col - 0.5 + (b as f64 + 0.5) / SUB as f64;
                    n += usize::from(x * x + y * y <= r * r);
                }
            }
            n as f64
        })
        .collect();
    Psf::from_samples(size, arcmin_per_px, data, 0.0).unwrap()
}

/// The default planes for the scene with geometric PSFs, eye focused at `accommodation_d`.
pub fn planes(depth: &DepthMap, arcmin_per_px: f64, accommodation_d: f64) -> Vec<DepthPlane> {
    plan_planes(depth, default_spacing_d(PUPIL_MM))
        .into_iter()
        .map(|d| DepthPlane {
            diopters: d,
            psf: PlanePsf::Mono(defocus_disk(d, accommodation_d, arcmin_per_px)),
        })
        .collect()
}

/// The process's peak resident memory (MB), from `/proc/self/status`; NaN where missing.
pub fn peak_rss_mb() -> f64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmHWM:"))
                .and_then(|l| l.split_whitespace().nth(1)?.parse::<f64>().ok())
        })
        .map_or(f64::NAN, |kb| kb / 1024.0)
}

/// The picture size `VSI_BENCH_SIZE` gives (`1920x1080`), else `default`.
pub fn size_from_env(default: (usize, usize)) -> (usize, usize) {
    std::env::var("VSI_BENCH_SIZE")
        .ok()
        .and_then(|s| {
            let (a, b) = s.split_once('x')?;
            Some((a.parse().ok()?, b.parse().ok()?))
        })
        .unwrap_or(default)
}

/// The eyes `VSI_BENCH_EYES` names (`normal,keratoconus`), else `default`.
pub fn eyes_from_env(default: &str) -> Vec<String> {
    std::env::var("VSI_BENCH_EYES")
        .unwrap_or_else(|_| default.into())
        .split(',')
        .map(str::to_string)
        .collect()
}
