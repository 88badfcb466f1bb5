//! The eye's structures and their sampled aperture: the lines on the lens (suture arms and
//! fibres) and the iris edge's departure from the circle, all fixed in millimetres, and the
//! pupil samples of `D = P - a` that the far field is taken of.

use rayon::prelude::*;

use super::{
    EDGE_FLAT_SIGMAS, FIBRE_COUNT, FIBRE_OPACITY, FIBRE_SIGMA_UM, FIBRE_START_RANGE_MM,
    MARGIN_EDGE_SIGMA_UM, MARGIN_HARMONICS, MARGIN_RMS_UM, MARGIN_TABLE, PROFILE_CUTOFF_SIGMAS,
    SUTURE_ARM_ANGLES_DEG, SUTURE_ARM_MM, SUTURE_OPACITY, SUTURE_SIGMA_UM,
};

/// One thin radial feature: the points `t (cos angle, sin angle)` for `t` in
/// `[start_mm, end_mm]`, with a Gaussian opacity profile across it and soft ends.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Line {
    /// Direction (radians, ANSI: counterclockwise from the examiner's right, y up).
    pub angle_rad: f64,
    /// Where it starts along its direction (mm; may be negative or `-inf`).
    pub start_mm: f64,
    /// Where it ends (mm; may be `inf`).
    pub end_mm: f64,
    /// Standard deviation of the opacity profile across it (um).
    pub sigma_um: f64,
    /// Peak opacity, one minus the amplitude transmission on its axis (0..1).
    pub opacity: f64,
}

/// The eye's structures, fixed in millimetres: lines on the lens and the iris edge's
/// departure from the circle.
#[derive(Debug, Clone, PartialEq)]
pub struct LensStructure {
    /// The suture's arms and the fibres.
    pub lines: Vec<Line>,
    /// The margin's departure (um) at `MARGIN_TABLE` angles over one turn; empty for a
    /// circular margin.
    margin_um: Vec<f64>,
}

/// splitmix64 (Steele, Lea & Flood 2014): a tiny, well-mixed generator, so the structure is
/// the same for a seed on every platform without a dependency.
struct SplitMix64(u64);

impl SplitMix64 {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in `[0, 1)` from the top 53 bits.
    fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }
}

impl LensStructure {
    /// The model eye for `seed`: the suture, [`FIBRE_COUNT`] fibres and an irregular margin.
    pub fn eye(seed: u64) -> LensStructure {
        let tau = std::f64::consts::TAU;
        let mut rng = SplitMix64(seed);
        let mut lines: Vec<Line> = SUTURE_ARM_ANGLES_DEG
            .iter()
            .map(|a| Line {
                angle_rad: a.to_radians(),
                start_mm: 0.0,
                end_mm: SUTURE_ARM_MM,
                sigma_um: SUTURE_SIGMA_UM,
                opacity: SUTURE_OPACITY,
            })
            .collect();
        let (r0, r1) = FIBRE_START_RANGE_MM;
        for _ in 0..FIBRE_COUNT {
            lines.push(Line {
                angle_rad: tau * rng.unit(),
                start_mm: r0 + (r1 - r0) * rng.unit(),
                end_mm: f64::INFINITY,
                sigma_um: FIBRE_SIGMA_UM,
                opacity: FIBRE_OPACITY,
            });
        }
        let (m0, m1) = MARGIN_HARMONICS;
        let harmonics: Vec<(f64, f64, f64)> = (m0..=m1)
            .map(|m| (m as f64, 1.0 / m as f64, tau * rng.unit()))
            .collect();
        // RMS of sum a_m cos(m phi + psi_m) is sqrt(sum a_m^2 / 2).
        let rms = (harmonics.iter().map(|h| h.1 * h.1).sum::<f64>() / 2.0).sqrt();
        let margin_um = (0..MARGIN_TABLE)
            .map(|k| {
                let phi = tau * k as f64 / MARGIN_TABLE as f64;
                let d: f64 = harmonics
                    .iter()
                    .map(|(m, a, p)| a * (m * phi + p).cos())
                    .sum();
                d * MARGIN_RMS_UM / rms
            })
            .collect();
        LensStructure { lines, margin_um }
    }

    /// Only `lines`, with a circular margin.
    pub fn from_lines(lines: Vec<Line>) -> LensStructure {
        LensStructure {
            lines,
            margin_um: Vec::new(),
        }
    }

    /// The margin's departure from the circle at `angle_rad` (um, positive outward).
    pub fn margin_offset_um(&self, angle_rad: f64) -> f64 {
        let n = self.margin_um.len();
        if n == 0 {
            return 0.0;
        }
        let u = angle_rad.rem_euclid(std::f64::consts::TAU) / std::f64::consts::TAU * n as f64;
        let k = (u.floor() as usize).min(n - 1);
        let f = u - k as f64;
        self.margin_um[k] * (1.0 - f) + self.margin_um[(k + 1) % n] * f
    }

    /// The largest departure of the margin (um).
    pub(super) fn margin_reach_um(&self) -> f64 {
        self.margin_um.iter().fold(0.0, |m: f64, d| m.max(d.abs()))
    }

    /// The narrowest profile (um), which sets the pupil sampling.
    pub(super) fn min_sigma_um(&self) -> f64 {
        self.lines
            .iter()
            .map(|l| l.sigma_um)
            .fold(MARGIN_EDGE_SIGMA_UM, f64::min)
    }
}

/// The standard normal distribution function, from erf by Abramowitz & Stegun 7.1.26
/// (absolute error below 1.5e-7), smooth enough for soft edges.
fn normal_cdf(z: f64) -> f64 {
    const P: f64 = 0.327_591_1;
    const A: [f64; 5] = [
        0.254_829_592,
        -0.284_496_736,
        1.421_413_741,
        -1.453_152_027,
        1.061_405_429,
    ];
    let x = z.abs() * std::f64::consts::FRAC_1_SQRT_2;
    if x > EDGE_FLAT_SIGMAS * std::f64::consts::FRAC_1_SQRT_2 {
        return if z > 0.0 { 1.0 } else { 0.0 };
    }
    let t = 1.0 / (1.0 + P * x);
    let poly = A.iter().rev().fold(0.0, |acc, a| acc * t + a) * t;
    let erf = 1.0 - poly * (-x * x).exp();
    0.5 * (1.0 + erf.copysign(z))
}

/// The sampled aperture: `D = P - a` (row = y up, column = x), with the sums that normalise
/// its far field.
pub(super) struct Aperture {
    /// `D` at `(2 half + 1)^2` samples, row-major.
    pub d: Vec<f64>,
    /// `sum a^2` over the samples.
    pub a2: f64,
    /// `sum P^2`.
    pub p2: f64,
    /// `sum D^2`.
    pub d2: f64,
}

impl Aperture {
    /// `D` for `structure` in a pupil of `radius_mm`, samples `dx_mm` apart from `-half` to
    /// `half` on each axis.
    pub fn sample(structure: &LensStructure, radius_mm: f64, half: usize, dx_mm: f64) -> Aperture {
        let side = 2 * half + 1;
        let coord = |i: usize| (i as f64 - half as f64) * dx_mm;
        let extent = half as f64 * dx_mm;
        let edge_sigma = MARGIN_EDGE_SIGMA_UM * 1e-3;
        let band = structure.margin_reach_um() * 1e-3 + EDGE_FLAT_SIGMAS * edge_sigma;
        // Inside the band both edges are exactly 1, beyond it 0: compared as r^2, so only the
        // band's samples pay for a square root, an angle and two edge profiles.
        let inner2 = (radius_mm - band).max(0.0).powi(2);
        let outer2 = (radius_mm + band).powi(2);
        let mut d = vec![0.0; side * side];
        let sums = d
            .par_chunks_mut(side)
            .enumerate()
            .map(|(iy, row)| {
                let y = coord(iy);
                let mut a = vec![0.0; side];
                let mut p = vec![0.0; side];
                for ix in 0..side {
                    let x = coord(ix);
                    let r2 = x * x + y * y;
                    if r2 < inner2 {
                        (p[ix], a[ix]) = (1.0, 1.0);
                    } else if r2 < outer2 {
                        let r = r2.sqrt();
                        let edge = radius_mm + structure.margin_offset_um(y.atan2(x)) * 1e-3;
                        p[ix] = normal_cdf((radius_mm - r) / edge_sigma);
                        a[ix] = normal_cdf((edge - r) / edge_sigma);
                    }
                }
                for line in &structure.lines {
                    apply_line(line, y, extent, half, dx_mm, &mut a);
                }
                let mut s = (0.0, 0.0, 0.0);
                for ix in 0..side {
                    row[ix] = p[ix] - a[ix];
                    s.0 += a[ix] * a[ix];
                    s.1 += p[ix] * p[ix];
                    s.2 += row[ix] * row[ix];
                }
                s
            })
            .collect::<Vec<_>>()
            // Summed in row order, not by rayon's adaptive tree, so that the kernel's bits do
            // not depend on the thread count.
            .iter()
            .fold((0.0, 0.0, 0.0), |u, v| (u.0 + v.0, u.1 + v.1, u.2 + v.2));
        Aperture {
            d,
            a2: sums.0,
            p2: sums.1,
            d2: sums.2,
        }
    }
}

/// Multiplies the row at height `y` (mm) by the line's transmission, only over the samples
/// within `PROFILE_CUTOFF_SIGMAS` of it.
fn apply_line(line: &Line, y: f64, extent: f64, half: usize, dx: f64, row: &mut [f64]) {
    let (sin, cos) = line.angle_rad.sin_cos();
    let sigma = line.sigma_um * 1e-3;
    let cut = PROFILE_CUTOFF_SIGMAS * sigma;
    // Across: d = -x sin + y cos; along: t = x cos + y sin.
    let (mut lo, mut hi) = (-extent, extent);
    let mut clip = |a: f64, b: f64| {
        lo = lo.max(a.min(b));
        hi = hi.min(a.max(b));
    };
    if sin.abs() > f64::EPSILON {
        clip((y * cos - cut) / sin, (y * cos + cut) / sin);
    } else if (y * cos).abs() > cut {
        return;
    }
    let (t0, t1) = (line.start_mm - cut, line.end_mm + cut);
    if cos.abs() > f64::EPSILON {
        clip((t0 - y * sin) / cos, (t1 - y * sin) / cos);
    } else if !(t0..=t1).contains(&(y * sin)) {
        return;
    }
    if lo > hi {
        return;
    }
    let first = ((lo / dx).floor() as i64 + half as i64).max(0);
    let last = ((hi / dx).ceil() as i64 + half as i64).min(2 * half as i64);
    if last < first {
        return;
    }
    let first = first as usize;
    for (k, v) in row[first..=last as usize].iter_mut().enumerate() {
        let x = ((first + k) as f64 - half as f64) * dx;
        let across = -x * sin + y * cos;
        let along = x * cos + y * sin;
        let ends =
            normal_cdf((along - line.start_mm) / sigma) * normal_cdf((line.end_mm - along) / sigma);
        let s = line.opacity * (-0.5 * (across / sigma).powi(2)).exp() * ends;
        *v *= 1.0 - s;
    }
}
