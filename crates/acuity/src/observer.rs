//! The ideal observer: its templates' inner products and its proportion correct.
//!
//! With white Gaussian noise of spectral density `N0` added to the filtered image `t_k` of the
//! letter shown, and equal priors, the ideal decision is `argmax_i (x . t_i - |t_i|^2 / 2)`.
//! Its ten decision variables are `G_ki - G_ii / 2 + z_i` with `G_ij = t_i . t_j / N0` (the
//! signal-to-noise Gram matrix) and `z ~ N(0, G)`: the observer's performance depends on the
//! images only through `G`, which Parseval's theorem gives from the letters' spectra,
//! `G_ij = c^2 / N0 * integral of L_i(f) conj(L_j(f)) |MTF(f)|^2 CSF(f)^2 df`. Trials then draw
//! `z = chol(G) u` from fixed standard normal vectors `u`, the same at every letter size
//! (common random numbers), so that the proportion correct is a smooth function of size.

use rayon::prelude::*;

use crate::letters::{signed, LetterBank, FIELD_PX, HALF_COLS, LETTERS};
use crate::rng::Rng;

/// A 10 x 10 symmetric matrix.
pub(crate) type Gram = [[f64; LETTERS]; LETTERS];

/// The signal-to-noise Gram matrix of the ten letters drawn from `bank` with pixels of
/// `pixel_arcmin`, filtered by `h2(fx, fy)` (the squared transfer of optics and neural filter
/// at frequencies in c/deg, zero beyond `cutoff_cpd`), scaled by `contrast^2 / noise_psd_deg2`.
pub(crate) fn gram(
    bank: &LetterBank,
    pixel_arcmin: f64,
    cutoff_cpd: f64,
    contrast: f64,
    noise_psd_deg2: f64,
    h2: impl Fn(f64, f64) -> f64 + Sync,
) -> Gram {
    let n = FIELD_PX;
    let pixel_deg = pixel_arcmin / 60.0;
    let cpd_per_bin = 1.0 / (n as f64 * pixel_deg);
    let k_max = cutoff_cpd / cpd_per_bin;
    let cols = (k_max.floor() as usize + 1).min(HALF_COLS);
    let partial = (0..n)
        .into_par_iter()
        .filter(|&r| signed(r, n).abs() <= k_max)
        .map(|r| {
            let fy = signed(r, n) * cpd_per_bin;
            let mut g = [[0.0; LETTERS]; LETTERS];
            for c in 0..cols {
                let fx = c as f64 * cpd_per_bin;
                // Half spectrum: every column but the first and the Nyquist one stands for
                // itself and its mirror.
                let w = if c == 0 || c == n / 2 { 1.0 } else { 2.0 };
                let h = w * h2(fx, fy);
                if h <= 0.0 {
                    continue;
                }
                let s = h.sqrt();
                let base = (r * HALF_COLS + c) * LETTERS;
                let mut re = [0.0; LETTERS];
                let mut im = [0.0; LETTERS];
                for l in 0..LETTERS {
                    let v = bank.spectra[base + l];
                    re[l] = v.re as f64 * s;
                    im[l] = v.im as f64 * s;
                }
                for i in 0..LETTERS {
                    for j in i..LETTERS {
                        g[i][j] += re[i] * re[j] + im[i] * im[j];
                    }
                }
            }
            g
        })
        .reduce(
            || [[0.0; LETTERS]; LETTERS],
            |mut a, b| {
                for i in 0..LETTERS {
                    for j in i..LETTERS {
                        a[i][j] += b[i][j];
                    }
                }
                a
            },
        );
    // Parseval: a sum over pixels of area a^2 is a^2 / N^2 times the sum over frequencies.
    let scale = contrast * contrast * pixel_deg * pixel_deg / ((n * n) as f64 * noise_psd_deg2);
    let mut g = [[0.0; LETTERS]; LETTERS];
    for i in 0..LETTERS {
        for j in i..LETTERS {
            g[i][j] = partial[i][j] * scale;
            g[j][i] = g[i][j];
        }
    }
    g
}

/// The observer's fixed noise draws: one vector of ten standard normals per trial.
#[derive(Debug, Clone)]
pub(crate) struct Trials {
    u: Vec<[f64; LETTERS]>,
}

impl Trials {
    /// `count` trials from `seed`.
    pub(crate) fn new(seed: u64, count: usize) -> Trials {
        let mut rng = Rng::new(seed);
        let u = (0..count)
            .map(|_| std::array::from_fn(|_| rng.normal()))
            .collect();
        Trials { u }
    }

    /// Proportion of trials the ideal observer names correctly, the letter shown in trial `t`
    /// being letter `t mod 10` (each letter equally often when the count is a multiple of 10).
    pub(crate) fn proportion_correct(&self, g: &Gram) -> f64 {
        let l = cholesky(g);
        let bias: [f64; LETTERS] = std::array::from_fn(|i| -0.5 * g[i][i]);
        let correct = self
            .u
            .par_iter()
            .enumerate()
            .filter(|(t, u)| {
                let k = t % LETTERS;
                let mut best = (f64::NEG_INFINITY, 0);
                for i in 0..LETTERS {
                    let z: f64 = (0..=i).map(|j| l[i][j] * u[j]).sum();
                    let score = g[k][i] + bias[i] + z;
                    if score > best.0 {
                        best = (score, i);
                    }
                }
                best.1 == k
            })
            .count();
        correct as f64 / self.u.len() as f64
    }
}

/// Lower Cholesky factor of the positive semi-definite `g`: a pivot that rounding leaves at or
/// below a tiny fraction of the largest diagonal (letters nearly indistinguishable in that
/// direction) gets a zero column, so the factor always exists.
pub(crate) fn cholesky(g: &Gram) -> Gram {
    let max_diag = (0..LETTERS).map(|i| g[i][i]).fold(0.0, f64::max);
    let floor = max_diag * 1e-12;
    let mut l = [[0.0; LETTERS]; LETTERS];
    for j in 0..LETTERS {
        let d = g[j][j] - (0..j).map(|k| l[j][k] * l[j][k]).sum::<f64>();
        if d <= floor {
            continue;
        }
        let djj = d.sqrt();
        l[j][j] = djj;
        for i in j + 1..LETTERS {
            let s = g[i][j] - (0..j).map(|k| l[i][k] * l[j][k]).sum::<f64>();
            l[i][j] = s / djj;
        }
    }
    l
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cholesky_rebuilds_a_positive_definite_matrix() {
        let g: Gram = std::array::from_fn(|i| {
            std::array::from_fn(|j| {
                1.0 / (1.0 + (i as f64 - j as f64).abs()) + if i == j { 1.0 } else { 0.0 }
            })
        });
        let l = cholesky(&g);
        for i in 0..LETTERS {
            for j in 0..LETTERS {
                let v: f64 = (0..LETTERS).map(|k| l[i][k] * l[j][k]).sum();
                assert!((v - g[i][j]).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn orthogonal_templates_match_the_m_afc_integral() {
        // Ten orthogonal templates of equal energy E: proportion correct of the classic
        // M-alternative task, PC = integral phi(x - d') Phi(x)^9 dx with d' = sqrt(E).
        let d: f64 = 1.5;
        let mut g = [[0.0; LETTERS]; LETTERS];
        for (i, row) in g.iter_mut().enumerate() {
            row[i] = d * d;
        }
        let pc = Trials::new(7, 200_000).proportion_correct(&g);
        let step = 1e-3;
        let reference: f64 = (-8000..8000)
            .map(|i| {
                let x = i as f64 * step;
                let phi = (-(x - d).powi(2) / 2.0).exp() / (2.0 * std::f64::consts::PI).sqrt();
                phi * normal_cdf(x).powi(9) * step
            })
            .sum();
        assert!((pc - reference).abs() < 0.005, "{pc} vs {reference}");
        // No signal: chance.
        let zero = [[0.0; LETTERS]; LETTERS];
        assert!((Trials::new(7, 1000).proportion_correct(&zero) - 0.1).abs() < 1e-12);
    }

    /// Standard normal CDF by the Abramowitz & Stegun 7.1.26 erf approximation (error 1.5e-7).
    fn normal_cdf(x: f64) -> f64 {
        let z = x.abs() / std::f64::consts::SQRT_2;
        let t = 1.0 / (1.0 + 0.327_591_1 * z);
        let poly = t
            * (0.254_829_592
                + t * (-0.284_496_736
                    + t * (1.421_413_741 + t * (-1.453_152_027 + t * 1.061_405_429))));
        let erf = 1.0 - poly * (-z * z).exp();
        if x >= 0.0 {
            0.5 * (1.0 + erf)
        } else {
            0.5 * (1.0 - erf)
        }
    }
}
