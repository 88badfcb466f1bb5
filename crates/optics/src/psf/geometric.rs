//! The geometric PSF: a histogram of ray directions (Barsky's method).
//!
//! Rays leave the pupil normal to the wavefront: a ray from pupil point `x` (mm) meets the
//! object plane of defocus vergence `V` (diopters) at the angular position
//! `-grad W(x) + x V` (mrad; `docs/optics.md` section 2). The slopes are computed once per
//! pupil sample; each depth is then a multiply-add and a splat, which is what makes a depth
//! stack cheap.
//!
//! Orientation: the perceived image of a point is that distribution rotated by 180 degrees,
//! and image columns run along ANSI `-x`, rows along ANSI `-y`; the two flips cancel, so the
//! ray position `(px, py)` in mrad lands at column `c + px / s`, row `c + py / s`.
//!
//! Sampling: the pupil square `[-1, 1]^2` is cut into `n x n` cells, one jittered sample a
//! cell, mapped onto the disk by the area-preserving concentric map (Shirley and Chiu 1997),
//! so every ray carries the same pupil area. The jitter of cell `k` comes from a hash of
//! `(SEED, k)`, so results do not depend on the number of threads.
//!
//! Splatting: each ray is a box one pixel wide centred on its position and deposits the
//! overlap area into the (up to) four pixels it covers (bilinear weights). Weights are
//! integers (`1/1024` pixel steps times the ray's quantised Stiles-Crawford weight) summed in
//! `u64`, so the sum is exact and the output bytes do not depend on summation order.

use rayon::prelude::*;

use crate::psf::chromatic::stiles_crawford_amplitude;
use crate::psf::options::ComputeError;
use crate::psf::poly::CartesianPoly;
use crate::psf::Psf;
use crate::wavefront::Wavefront;

/// Seed of the jitter hash: fixed so that the same input gives the same bytes.
pub const SEED: u64 = 0x5653_495f_5053_4621;
/// Sub-pixel resolution of the splat weights (steps per pixel): `2^STEP_BITS`.
const SUBPIXEL_STEPS: u32 = 1 << STEP_BITS;
/// Bits of a splat position below the pixel.
const STEP_BITS: u32 = 10;
/// Quantisation of a ray's Stiles-Crawford weight (1.0 = this many units).
const WEIGHT_UNITS: f64 = 4096.0;

/// SplitMix64: a fast, well-mixed 64-bit hash used as a counter-based random source.
fn splitmix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// Two uniform numbers in `[0, 1)` for cell `k`.
fn jitter(k: u64) -> (f64, f64) {
    let h = splitmix64(SEED ^ splitmix64(k));
    let scale = 1.0 / (1u64 << 32) as f64;
    ((h >> 32) as f64 * scale, (h & 0xffff_ffff) as f64 * scale)
}

/// Concentric map of `[-1, 1]^2` onto the unit disk (area preserving).
fn concentric(u: f64, v: f64) -> (f64, f64) {
    use std::f64::consts::FRAC_PI_4;
    if u == 0.0 && v == 0.0 {
        return (0.0, 0.0);
    }
    let (r, phi) = if u.abs() > v.abs() {
        (u, FRAC_PI_4 * (v / u))
    } else {
        (v, 2.0 * FRAC_PI_4 - FRAC_PI_4 * (u / v))
    };
    (r * phi.cos(), r * phi.sin())
}

/// Pupil sample point `(x, y)` in mm for cell `(i, j)` of an `n x n` stratification.
pub fn sample_point(i: usize, j: usize, n: usize, radius_mm: f64) -> (f64, f64) {
    let (a, b) = jitter((i * n + j) as u64);
    let u = -1.0 + 2.0 * (j as f64 + a) / n as f64;
    let v = -1.0 + 2.0 * (i as f64 + b) / n as f64;
    let (x, y) = concentric(u, v);
    (radius_mm * x, radius_mm * y)
}

/// One ray: `-grad W` (mrad) and the pupil point (mm), as `f32` for a compact table.
#[derive(Debug, Clone, Copy, Default)]
struct Ray {
    ax: f32,
    ay: f32,
    bx: f32,
    by: f32,
}

/// Rays per chunk of the centre-intensity sum (fixed, so its bits do not depend on threads).
const STREHL_CHUNK: usize = 1 << 16;

/// Where a splat puts rays: padded grid side `m`, centre offset, pixel scale, vergence.
struct SplatGeometry {
    offset: f32,
    inv_s: f32,
    v: f32,
    m: usize,
}

/// Splats `rays` into the padded grid with area (bilinear) weights; `weight(k)` is ray `k`'s
/// quantised intensity weight.
///
/// A ray's position is rounded once to sub-pixel steps, `p = round(f * steps)`: its pixel is
/// `p >> STEP_BITS` and its fraction `p & (steps - 1)`. As `steps` is a power of two the
/// product is exact, and for windows below 4096 px so is the rounding, so this is the same
/// split as taking the pixel and then rounding the fraction: a fraction that rounds up to a
/// whole step lands on the next pixel with fraction 0, which carries the same weights.
/// Negative and NaN positions fall on the padding's first cell or outside, and are dropped.
/// It costs two float-to-integer conversions a ray instead of four.
#[inline]
fn splat(grid: &mut [u64], rays: &[Ray], g: &SplatGeometry, weight: impl Fn(usize) -> u64) {
    let steps = SUBPIXEL_STEPS as f32;
    let s = SUBPIXEL_STEPS as u64;
    let fraction = SUBPIXEL_STEPS as i32 - 1;
    // A ray touches the window when its box's lower-left pixel is in 0 ..= m - 2.
    let limit = (g.m - 1) as u32;
    let m = g.m;
    for (k, r) in rays.iter().enumerate() {
        let px = ((g.offset + (r.ax + r.bx * g.v) * g.inv_s) * steps + 0.5) as i32;
        let py = ((g.offset + (r.ay + r.by * g.v) * g.inv_s) * steps + 0.5) as i32;
        let (ix, iy) = (px >> STEP_BITS, py >> STEP_BITS);
        if ix as u32 >= limit || iy as u32 >= limit {
            continue;
        }
        let (tx, ty) = ((px & fraction) as u64, (py & fraction) as u64);
        let w = weight(k);
        let (wx0, wx1) = ((s - tx) * w, tx * w);
        let (wy0, wy1) = (s - ty, ty);
        let i = iy as usize * m + ix as usize;
        let cell = &mut grid[i..i + m + 2];
        cell[0] += wx0 * wy0;
        cell[1] += wx1 * wy0;
        cell[m] += wx0 * wy1;
        cell[m + 1] += wx1 * wy1;
    }
}

/// The ray table of one wavefront: slopes computed once, splatted at any vergence.
#[derive(Debug, Clone)]
pub struct RaySet {
    rays: Vec<Ray>,
    /// `W` (um) at each ray's pupil point, for the centre-intensity Strehl.
    w_um: Vec<f32>,
    /// Quantised intensity weights (Stiles-Crawford), `None` when uniform.
    weights: Option<Vec<u32>>,
    total_units: u64,
    /// `(int a)^2 / int a^2` over the pupil (mm^2): the aperture factor of the diffraction
    /// limited peak, `I0 = (int a)^2 / (lambda^2 int a^2)` per steradian for unit power.
    aperture_factor_mm2: f64,
}

impl RaySet {
    /// Traces `rays` rays (rounded up to a square number) through `w`, with Stiles-Crawford
    /// coefficient `rho` (`mm^-2`, 0 = off).
    pub fn new(w: &Wavefront, rays: usize, rho: f64) -> RaySet {
        let n = (rays as f64).sqrt().ceil().max(1.0) as usize;
        let radius = w.pupil_radius_mm();
        let mut table = vec![Ray::default(); n * n];
        let mut w_um = vec![0f32; n * n];
        // Monomial Horner form where it is well conditioned, Zernike recurrences beyond.
        let poly = CartesianPoly::fit(w);
        table
            .par_chunks_mut(n)
            .zip(w_um.par_chunks_mut(n))
            .enumerate()
            .for_each_init(
                || w.evaluator(),
                |ev, (i, (row, w_row))| {
                    for (j, ray) in row.iter_mut().enumerate() {
                        let (x, y) = sample_point(i, j, n, radius);
                        let (value, gx, gy) = match &poly {
                            Some(p) => p.value_and_gradient(x, y),
                            None => ev.value_and_gradient(x, y),
                        };
                        w_row[j] = value as f32;
                        *ray = Ray {
                            ax: -gx as f32,
                            ay: -gy as f32,
                            bx: x as f32,
                            by: y as f32,
                        };
                    }
                },
            );
        let area = std::f64::consts::PI * radius * radius;
        let (weights, aperture_factor_mm2) = if rho > 0.0 {
            let amps: Vec<f64> = table
                .iter()
                .map(|r| {
                    let r2 = (r.bx as f64).powi(2) + (r.by as f64).powi(2);
                    stiles_crawford_amplitude(rho, r2)
                })
                .collect();
            let mean_a = amps.iter().sum::<f64>() / amps.len() as f64;
            let mean_a2 = amps.iter().map(|a| a * a).sum::<f64>() / amps.len() as f64;
            let q: Vec<u32> = amps
                .iter()
                .map(|a| (a * a * WEIGHT_UNITS).round().max(1.0) as u32)
                .collect();
            (Some(q), area * mean_a * mean_a / mean_a2)
        } else {
            (None, area)
        };
        let per_ray = (SUBPIXEL_STEPS as u64).pow(2);
        let total_units = match &weights {
            Some(q) => q.iter().map(|&v| v as u64 * per_ray).sum(),
            None => table.len() as u64 * WEIGHT_UNITS as u64 * per_ray,
        };
        RaySet {
            rays: table,
            w_um,
            weights,
            total_units,
            aperture_factor_mm2,
        }
    }

    /// Number of rays traced.
    pub fn len(&self) -> usize {
        self.rays.len()
    }

    /// True when no rays were traced (never, by construction).
    pub fn is_empty(&self) -> bool {
        self.rays.is_empty()
    }

    /// `(int a)^2 / int a^2` over the pupil (mm^2): the pupil area for a uniform pupil.
    pub fn aperture_factor_mm2(&self) -> f64 {
        self.aperture_factor_mm2
    }

    /// Centre-intensity Strehl `|mean a e^(i phi)|^2 / (mean a)^2` at vergence `v_d`
    /// (diopters) and `lambda_nm`, by quadrature over the equal-area ray samples.
    ///
    /// Summed in fixed chunks of 65 536 rays (`STREHL_CHUNK`), in parallel, and the chunk sums added
    /// in order: a `sincos` per ray is the dearest step of a geometric PSF, and the fixed
    /// chunks keep the bits independent of the number of threads.
    pub fn strehl_center(&self, lambda_nm: f64, v_d: f64) -> f64 {
        let k = 2.0 * std::f64::consts::PI / (lambda_nm * 1e-3);
        let parts: Vec<(f64, f64, f64)> = self
            .rays
            .par_chunks(STREHL_CHUNK)
            .zip(self.w_um.par_chunks(STREHL_CHUNK))
            .enumerate()
            .map(|(c, (rays, w_um))| {
                let (mut re, mut im, mut sum_a) = (0.0, 0.0, 0.0);
                for (i, (r, &w)) in rays.iter().zip(w_um).enumerate() {
                    let a = match &self.weights {
                        Some(q) => (q[c * STREHL_CHUNK + i] as f64 / WEIGHT_UNITS).sqrt(),
                        None => 1.0,
                    };
                    let r2 = (r.bx as f64).powi(2) + (r.by as f64).powi(2);
                    let (sin, cos) = (k * (w as f64 - 0.5 * v_d * r2)).sin_cos();
                    re += a * cos;
                    im += a * sin;
                    sum_a += a;
                }
                (re, im, sum_a)
            })
            .collect();
        let (re, im, sum_a) = parts
            .iter()
            .fold((0.0, 0.0, 0.0), |s, p| (s.0 + p.0, s.1 + p.1, s.2 + p.2));
        (re * re + im * im) / (sum_a * sum_a)
    }

    /// Splats every ray at defocus vergence `v_d` (diopters) into a `size x size` grid of
    /// `mrad_per_px`; returns the integer histogram and the units that fell outside.
    ///
    /// The rays are cut into one contiguous part per worker, each splatted into its own grid
    /// with a one-pixel border (so the four taps of any ray that touches the window need no
    /// per-tap bounds logic); the grids are then summed and the border dropped.
    pub fn histogram(&self, size: usize, mrad_per_px: f64, v_d: f64) -> (Vec<u64>, u64) {
        let m = size + 2;
        let parts = rayon::current_num_threads().max(1);
        let per = self.rays.len().div_ceil(parts).max(1);
        let geometry = SplatGeometry {
            // Pixel i of the window is at padded index i + 1; pixel centres are integers.
            offset: (size / 2 + 1) as f32,
            inv_s: (1.0 / mrad_per_px) as f32,
            v: v_d as f32,
            m,
        };
        let grids: Vec<Vec<u64>> = self
            .rays
            .par_chunks(per)
            .enumerate()
            .map(|(p, rays)| {
                let mut grid = vec![0u64; m * m];
                match &self.weights {
                    None => splat(&mut grid, rays, &geometry, |_| WEIGHT_UNITS as u64),
                    Some(q) => {
                        let q = &q[p * per..p * per + rays.len()];
                        splat(&mut grid, rays, &geometry, |k| q[k] as u64)
                    }
                }
                grid
            })
            .collect();
        let mut out = vec![0u64; size * size];
        for g in &grids {
            for r in 0..size {
                let src = &g[(r + 1) * m + 1..(r + 1) * m + 1 + size];
                out[r * size..(r + 1) * size]
                    .iter_mut()
                    .zip(src)
                    .for_each(|(o, v)| *o += v);
            }
        }
        let inside: u64 = out.iter().sum();
        (out, self.total_units - inside)
    }

    /// The geometric PSF at defocus vergence `v_d` (diopters) on a `size x size` grid.
    pub fn psf(&self, size: usize, arcmin_per_px: f64, v_d: f64) -> Result<Psf, ComputeError> {
        let mrad = arcmin_per_px * crate::psf::options::MRAD_PER_ARCMIN;
        let (grid, outside) = self.histogram(size, mrad, v_d);
        let inside = self.total_units - outside;
        if inside == 0 {
            return Err(ComputeError::EmptyWindow { size });
        }
        let data = grid.iter().map(|&u| u as f64).collect();
        let frac_out = outside as f64 / self.total_units as f64;
        Ok(Psf::from_samples(size, arcmin_per_px, data, frac_out)?)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The splat as it was written first: floor, then the fraction rounded to a step (four
    /// float-to-integer conversions a ray). The one-rounding splat must give the same window.
    fn splat_floor_then_fraction(grid: &mut [u64], rays: &[Ray], g: &SplatGeometry) {
        let steps = SUBPIXEL_STEPS as f32;
        let s = SUBPIXEL_STEPS as u64;
        let limit = (g.m - 1) as u32;
        let m = g.m;
        let shift = 1024.0f32;
        for r in rays {
            let fx = g.offset + (r.ax + r.bx * g.v) * g.inv_s;
            let fy = g.offset + (r.ay + r.by * g.v) * g.inv_s;
            // Wrapping, as release builds did: a ray far off the window wraps to a skipped
            // index (a debug build's overflow check would stop on it instead).
            let ix = ((fx + shift) as i32).wrapping_sub(shift as i32);
            let iy = ((fy + shift) as i32).wrapping_sub(shift as i32);
            if ix as u32 >= limit || iy as u32 >= limit {
                continue;
            }
            let tx = ((fx - ix as f32) * steps + 0.5) as i32 as u64;
            let ty = ((fy - iy as f32) * steps + 0.5) as i32 as u64;
            let w = WEIGHT_UNITS as u64;
            let i = iy as usize * m + ix as usize;
            grid[i] += (s - tx) * w * (s - ty);
            grid[i + 1] += tx * w * (s - ty);
            grid[i + m] += (s - tx) * w * ty;
            grid[i + m + 1] += tx * w * ty;
        }
    }

    #[test]
    fn rounding_a_ray_once_splats_the_window_as_floor_then_fraction_did() {
        // Real rays (a keratoconic eye) at several vergences and window sizes, and rays put
        // on and just beside pixel and step boundaries, at the window's edges, outside it,
        // and NaN.
        let eye = crate::presets::preset("keratoconus").expect("preset").eye();
        let mut rays = RaySet::new(&eye.wavefront, 1 << 14, 0.0).rays;
        for i in -40..40 {
            for d in [
                -1e-4f32,
                -1e-7,
                0.0,
                1e-7,
                1e-4,
                0.5 / 1024.0,
                1.0 - 0.5 / 1024.0,
            ] {
                let a = i as f32 * 0.37 + d;
                rays.push(Ray {
                    ax: a,
                    ay: -a,
                    bx: 0.0,
                    by: 0.0,
                });
                rays.push(Ray {
                    ax: i as f32 + d,
                    ay: 0.25,
                    bx: 0.0,
                    by: 0.0,
                });
            }
        }
        rays.push(Ray {
            ax: f32::NAN,
            ay: 0.0,
            bx: 0.0,
            by: 0.0,
        });
        rays.push(Ray {
            ax: 1e30,
            ay: -1e30,
            bx: 0.0,
            by: 0.0,
        });
        for size in [1usize, 2, 31, 101, 1023] {
            for (v, inv_s) in [(0.0f32, 1.0f32), (0.7, 3.3), (-2.5, 0.9), (4.0, 17.0)] {
                let m = size + 2;
                let g = SplatGeometry {
                    offset: (size / 2 + 1) as f32,
                    inv_s,
                    v,
                    m,
                };
                let (mut new, mut old) = (vec![0u64; m * m], vec![0u64; m * m]);
                splat(&mut new, &rays, &g, |_| WEIGHT_UNITS as u64);
                splat_floor_then_fraction(&mut old, &rays, &g);
                for r in 1..=size {
                    assert_eq!(
                        new[r * m + 1..r * m + 1 + size],
                        old[r * m + 1..r * m + 1 + size],
                        "size {size}, v {v}, row {r}"
                    );
                }
            }
        }
    }

    #[test]
    fn concentric_map_stays_on_the_disk_and_covers_it_evenly() {
        let n = 64;
        let mut inner = 0;
        for i in 0..n {
            for j in 0..n {
                let (x, y) = sample_point(i, j, n, 1.0);
                let r2 = x * x + y * y;
                assert!(r2 <= 1.0 + 1e-12);
                if r2 < 0.25 {
                    inner += 1;
                }
            }
        }
        // A quarter of the area lies within half the radius.
        let frac = inner as f64 / (n * n) as f64;
        assert!((frac - 0.25).abs() < 0.01, "{frac}");
    }

    /// Slow, obvious reference: per-ray Zernike gradient in f64 and f64 bilinear weights.
    fn reference(w: &Wavefront, n: usize, size: usize, mrad: f64, v: f64) -> Vec<f64> {
        let mut grid = vec![0.0; size * size];
        let c = (size / 2) as f64;
        for i in 0..n {
            for j in 0..n {
                let (x, y) = sample_point(i, j, n, w.pupil_radius_mm());
                let (gx, gy) = w.gradient_mrad(x, y);
                let fx = c + (-gx + x * v) / mrad;
                let fy = c + (-gy + y * v) / mrad;
                let (x0, y0) = (fx.floor(), fy.floor());
                for (dy, wy) in [(0, 1.0 - (fy - y0)), (1, fy - y0)] {
                    for (dx, wx) in [(0, 1.0 - (fx - x0)), (1, fx - x0)] {
                        let (r, col) = (y0 as i64 + dy, x0 as i64 + dx);
                        if r >= 0 && col >= 0 && (r as usize) < size && (col as usize) < size {
                            grid[r as usize * size + col as usize] += wx * wy;
                        }
                    }
                }
            }
        }
        let s: f64 = grid.iter().sum();
        grid.iter().map(|g| g / s).collect()
    }

    #[test]
    fn fast_splat_matches_the_slow_reference() {
        let mut c = vec![0.0; 15];
        c[4] = 0.4;
        c[7] = 0.2;
        c[12] = -0.1;
        let w = Wavefront::new(c, 4.0, 550.0).unwrap();
        let n = 200;
        let set = RaySet::new(&w, n * n, 0.0);
        let psf = set.psf(41, 0.8, 0.7).unwrap();
        let slow = reference(&w, n, 41, 0.8 * crate::psf::options::MRAD_PER_ARCMIN, 0.7);
        let max_diff = psf
            .data()
            .iter()
            .zip(&slow)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        let peak = slow.iter().cloned().fold(0.0, f64::max);
        // f32 slopes and 1/1024-pixel weights: differences far below one ray's weight.
        assert!(max_diff < 1e-3 * peak, "{max_diff} vs peak {peak}");
    }

    #[test]
    fn same_input_gives_the_same_bytes() {
        let w = Wavefront::new(vec![0.0, 0.0, 0.0, 0.1, 0.5, 0.0, 0.0, 0.3], 5.0, 550.0).unwrap();
        let a = RaySet::new(&w, 100_000, 0.05).psf(31, 1.0, 0.0).unwrap();
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap();
        let b = pool.install(|| RaySet::new(&w, 100_000, 0.05).psf(31, 1.0, 0.0).unwrap());
        assert_eq!(a, b);
    }
}
