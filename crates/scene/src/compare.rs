//! Image comparison: PSNR, SSIM and a difference image.
//!
//! Conventions: images are linear-light values, interleaved channels, peak value 1. SSIM follows
//! Wang, Bovik, Sheikh and Simoncelli (2004): an 11 x 11 Gaussian window with sigma 1.5,
//! `K1 = 0.01`, `K2 = 0.03`, computed per channel over the window positions that fit inside the
//! image and averaged.

/// Peak signal value of linear-light images.
const PEAK: f64 = 1.0;
const SSIM_RADIUS: usize = 5;
const SSIM_SIGMA: f64 = 1.5;
const SSIM_K1: f64 = 0.01;
const SSIM_K2: f64 = 0.03;

/// Peak signal-to-noise ratio in dB (infinite for identical images).
pub fn psnr_db(a: &[f32], b: &[f32]) -> f64 {
    assert_eq!(a.len(), b.len(), "images differ in size");
    let mse = a
        .iter()
        .zip(b)
        .map(|(x, y)| (*x as f64 - *y as f64).powi(2))
        .sum::<f64>()
        / a.len().max(1) as f64;
    10.0 * (PEAK * PEAK / mse).log10()
}

/// Mean SSIM over all channels (1 for identical images). Images smaller than the window give
/// the global statistics of the whole image instead.
pub fn ssim(a: &[f32], b: &[f32], width: usize, height: usize, channels: usize) -> f64 {
    assert_eq!(a.len(), b.len(), "images differ in size");
    assert_eq!(
        a.len(),
        width * height * channels,
        "image size and data disagree"
    );
    let size = 2 * SSIM_RADIUS + 1;
    let mut weights = Vec::with_capacity(size * size);
    for i in 0..size {
        for j in 0..size {
            let (di, dj) = (i as f64 - SSIM_RADIUS as f64, j as f64 - SSIM_RADIUS as f64);
            weights.push((-(di * di + dj * dj) / (2.0 * SSIM_SIGMA * SSIM_SIGMA)).exp());
        }
    }
    let total: f64 = weights.iter().sum();
    weights.iter_mut().for_each(|w| *w /= total);
    let (c1, c2) = ((SSIM_K1 * PEAK).powi(2), (SSIM_K2 * PEAK).powi(2));
    let index = |x: &[f32], r: usize, c: usize, k: usize| x[(r * width + c) * channels + k] as f64;
    let window = |r0: usize, c0: usize, rows: usize, cols: usize, k: usize, uniform: bool| -> f64 {
        let (mut ma, mut mb, mut aa, mut bb, mut ab, mut wsum) = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
        for i in 0..rows {
            for j in 0..cols {
                let w = if uniform { 1.0 } else { weights[i * size + j] };
                let (x, y) = (index(a, r0 + i, c0 + j, k), index(b, r0 + i, c0 + j, k));
                ma += w * x;
                mb += w * y;
                aa += w * x * x;
                bb += w * y * y;
                ab += w * x * y;
                wsum += w;
            }
        }
        let (ma, mb) = (ma / wsum, mb / wsum);
        let (va, vb, cov) = (
            aa / wsum - ma * ma,
            bb / wsum - mb * mb,
            ab / wsum - ma * mb,
        );
        ((2.0 * ma * mb + c1) * (2.0 * cov + c2)) / ((ma * ma + mb * mb + c1) * (va + vb + c2))
    };
    let mut sum = 0.0;
    let mut count = 0usize;
    for k in 0..channels {
        if width < size || height < size {
            sum += window(0, 0, height, width, k, true);
            count += 1;
            continue;
        }
        for r in 0..=height - size {
            for c in 0..=width - size {
                sum += window(r, c, size, size, k, false);
                count += 1;
            }
        }
    }
    sum / count.max(1) as f64
}

/// `|a - b| * gain`, clamped to 1: a picture of where two renders differ.
pub fn difference(a: &[f32], b: &[f32], gain: f32) -> Vec<f32> {
    a.iter()
        .zip(b)
        .map(|(x, y)| ((x - y).abs() * gain).min(1.0))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn psnr_of_a_known_error() {
        let a = vec![0.5f32; 100];
        let b = vec![0.51f32; 100];
        assert!((psnr_db(&a, &b) - 40.0).abs() < 1e-3);
    }

    #[test]
    fn ssim_is_one_for_equal_images_and_drops_with_noise() {
        let (w, h) = (24, 20);
        let a: Vec<f32> = (0..w * h)
            .map(|i| ((i * 7919) % 101) as f32 / 100.0)
            .collect();
        assert!((ssim(&a, &a, w, h, 1) - 1.0).abs() < 1e-12);
        let b: Vec<f32> = a
            .iter()
            .enumerate()
            .map(|(i, v)| v + if i % 2 == 0 { 0.2 } else { -0.2 })
            .collect();
        let s = ssim(&a, &b, w, h, 1);
        assert!(s < 0.9 && s > 0.0, "{s}");
    }
}
