//! The ten Sloan letters' spectra, computed once per letter resolution and kept.
//!
//! A letter `P` pixels tall is rasterized by exact area coverage (`chart::raster`) at the
//! centre of an `N x N` field ([`FIELD_PX`]), ink 1 on 0, and transformed by a 2-D real FFT.
//! Exact coverage is the letter convolved with one pixel's box, sampled, so each spectrum is
//! divided by the box's transfer `sinc(kx / N) sinc(ky / N)` to give the letter's own spectrum
//! (up to aliasing, which falls where the neural filter passes nearly nothing).
//!
//! Resolutions form the ladder [`LETTER_PX_LADDER`]; a letter of any angular size uses the
//! coarsest rung whose pixel is at most [`MAX_PIXEL_ARCMIN`] (the finest rung beyond), so the
//! spectra are computed for at most five resolutions in a process and reused by every
//! prediction.

use std::sync::OnceLock;

use chart::outline::{Placement, FLATTEN_TOLERANCE_PX};
use chart::raster::Canvas;
use chart::Sloan;
use realfft::RealFftPlanner;
use rustfft::num_complex::{Complex32, Complex64};
use rustfft::FftPlanner;

/// Side of the square field each letter is drawn in (pixels). With a letter of at most
/// 128 pixels the field holds four letter heights, room for the letter blurred by a PSF as
/// wide as itself without the periodic transform wrapping one template onto another.
pub(crate) const FIELD_PX: usize = 512;
/// Columns of the half spectrum a real FFT keeps.
pub(crate) const HALF_COLS: usize = FIELD_PX / 2 + 1;
/// Letter heights (pixels) for which spectra are computed.
pub(crate) const LETTER_PX_LADDER: [usize; 5] = [8, 16, 32, 64, 128];
/// Largest pixel (arcmin) a letter is drawn with while the ladder allows: 0.25 arcmin puts
/// the field's Nyquist frequency at 120 c/deg, twice the neural filter's cut-off.
pub(crate) const MAX_PIXEL_ARCMIN: f64 = 0.25;
/// Number of letters.
pub(crate) const LETTERS: usize = 10;

/// The spectra of the ten letters at one resolution: for every half-spectrum frequency
/// (row-major, `FIELD_PX` rows of [`HALF_COLS`]) the ten letters' values side by side.
#[derive(Debug)]
pub(crate) struct LetterBank {
    /// Letter height in pixels.
    pub(crate) letter_px: usize,
    /// `FIELD_PX * HALF_COLS * LETTERS` values.
    pub(crate) spectra: Vec<Complex32>,
}

static BANKS: [OnceLock<LetterBank>; LETTER_PX_LADDER.len()] =
    [const { OnceLock::new() }; LETTER_PX_LADDER.len()];

/// The bank to use for a letter `letter_arcmin` tall, and the pixel size (arcmin) it implies.
pub(crate) fn bank_for(letter_arcmin: f64) -> (&'static LetterBank, f64) {
    let rung = LETTER_PX_LADDER
        .iter()
        .position(|&p| letter_arcmin / p as f64 <= MAX_PIXEL_ARCMIN)
        .unwrap_or(LETTER_PX_LADDER.len() - 1);
    let bank = BANKS[rung].get_or_init(|| LetterBank::new(LETTER_PX_LADDER[rung]));
    (bank, letter_arcmin / bank.letter_px as f64)
}

/// `sin(pi x) / (pi x)`.
pub(crate) fn sinc(x: f64) -> f64 {
    if x.abs() < 1e-12 {
        1.0
    } else {
        let px = std::f64::consts::PI * x;
        px.sin() / px
    }
}

/// Signed frequency index of FFT bin `k` of an `n`-point transform.
pub(crate) fn signed(k: usize, n: usize) -> f64 {
    if k <= n / 2 {
        k as f64
    } else {
        k as f64 - n as f64
    }
}

impl LetterBank {
    fn new(letter_px: usize) -> LetterBank {
        let n = FIELD_PX;
        let mut spectra = vec![Complex32::new(0.0, 0.0); n * HALF_COLS * LETTERS];
        let r2c = RealFftPlanner::<f64>::new().plan_fft_forward(n);
        let col_fft = FftPlanner::<f64>::new().plan_fft_forward(n);
        for (l, letter) in Sloan::ALL.iter().enumerate() {
            let image = rasterize(*letter, letter_px, n);
            // Rows first (real to half complex), then every kept column.
            let mut half = vec![Complex64::new(0.0, 0.0); n * HALF_COLS];
            let mut row_in = vec![0.0; n];
            for (r, row) in image.chunks(n).enumerate() {
                row_in.copy_from_slice(row);
                r2c.process(&mut row_in, &mut half[r * HALF_COLS..(r + 1) * HALF_COLS])
                    .expect("buffer lengths match the plan");
            }
            let mut col = vec![Complex64::new(0.0, 0.0); n];
            for c in 0..HALF_COLS {
                for r in 0..n {
                    col[r] = half[r * HALF_COLS + c];
                }
                col_fft.process(&mut col);
                let box_x = sinc(c as f64 / n as f64);
                for (r, v) in col.iter().enumerate() {
                    let v = v / (box_x * sinc(signed(r, n) / n as f64));
                    spectra[(r * HALF_COLS + c) * LETTERS + l] =
                        Complex32::new(v.re as f32, v.im as f32);
                }
            }
        }
        LetterBank { letter_px, spectra }
    }
}

/// Coverage of `letter`, `letter_px` tall, centred in an `n x n` field (row-major).
pub(crate) fn rasterize(letter: Sloan, letter_px: usize, n: usize) -> Vec<f64> {
    let outline = letter.outline();
    let px_per_unit = letter_px as f64 / outline.height;
    let width_px = outline.width * px_per_unit;
    let place = Placement {
        origin_px: [
            0.5 * (n as f64 - width_px),
            0.5 * (n as f64 - letter_px as f64),
        ],
        px_per_unit,
        turn_rad: 0.0,
    };
    let (polys, holes) = outline.flatten(&place, FLATTEN_TOLERANCE_PX);
    let mut canvas = Canvas::new(n, n);
    canvas.fill(&polys, &holes);
    canvas.coverage()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dc_of_each_spectrum_is_the_letters_ink_area() {
        let (bank, px) = bank_for(5.0);
        assert_eq!(bank.letter_px, 32);
        assert!((px - 5.0 / 32.0).abs() < 1e-12);
        for (l, letter) in Sloan::ALL.iter().enumerate() {
            let ink_units = letter.outline().area_units();
            let ink_px = ink_units * (32.0 / 5.0f64).powi(2);
            let dc = bank.spectra[l].re as f64;
            assert!(
                (dc - ink_px).abs() < 1e-3 * ink_px,
                "{letter:?}: {dc} vs {ink_px}"
            );
        }
    }

    #[test]
    fn the_ladder_keeps_pixels_at_most_a_quarter_arcmin_until_its_top() {
        for &s in &[1.58, 2.0, 2.01, 4.0, 8.0, 16.0, 32.0] {
            let (_, px) = bank_for(s);
            assert!(
                px <= MAX_PIXEL_ARCMIN + 1e-12 && px > MAX_PIXEL_ARCMIN / 2.0 - 1e-12,
                "{s}: {px}"
            );
        }
        let (bank, px) = bank_for(250.0);
        assert_eq!(bank.letter_px, 128);
        assert!((px - 250.0 / 128.0).abs() < 1e-12);
    }
}
