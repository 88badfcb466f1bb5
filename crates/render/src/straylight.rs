//! The eye's straylight added to a rendered picture.
//!
//! Scatter spreads each point of the scene over tens of degrees ([`optics::straylight`]).
//! It does not depend on focus, so it is one convolution of the scene as it enters the eye
//! (the input picture), the same for every depth plane, added to the layered render of the
//! wavefront PSFs scaled by `1 - f` (`f` the scattered fraction): the eye's PSF is
//! `(1 - f) W + P`. The wide part is smooth outside its flat inner cap, so it is convolved on
//! a coarser grid, [`CAP_SAMPLES`] cells across the cap's radius, and interpolated back; the
//! kernel reaches across the whole frame, and the picture is dark beyond its edges: light
//! from outside the frame is unknown, and inventing it would light a night sky.
//!
//! A cell of the kernel at angle `theta` holds `P(theta)` times its solid angle,
//! `a^2 sin(theta) / theta` for a cell of side `a` (rad) at that angle from the source in a
//! picture of equal angles per pixel, averaged over sub-cells near the cap where `P` is
//! steep; the kernel so holds the light of `P` over the sphere, to 100 degrees, less what
//! falls outside the frame.

use optics::straylight::{Straylight, OUTER_DEG};
use rayon::prelude::*;

use crate::wide_fft::{convolve, WideKernel};
use crate::LinearImage;

/// Cells of the coarse grid across the radius of the wide part's flat cap: the cap's edge,
/// where the CIE profile is steepest (`theta^-3`), is then interpolated to about 2 %.
pub(crate) const CAP_SAMPLES: f64 = 8.0;
/// Sub-cells per axis where a cell lies within [`FINE_ZONE_CAPS`] cap radii of the source.
const SUBSAMPLES: usize = 8;
/// How far from the source (in cap radii) the kernel's cells are averaged over sub-cells.
const FINE_ZONE_CAPS: f64 = 3.0;

/// How many input pixels make one cell of the coarse grid at `arcmin_per_px`.
pub(crate) fn reduction(model: &Straylight, arcmin_per_px: f64) -> usize {
    let cap_arcmin = model.inner_deg() * 60.0;
    ((cap_arcmin / (CAP_SAMPLES * arcmin_per_px)).floor() as usize).max(1)
}

/// The wide part's kernel on cells of `cell_arcmin`, `(2 rx + 1) x (2 ry + 1)`.
fn kernel(model: &Straylight, cell_arcmin: f64, rx: usize, ry: usize) -> Vec<f64> {
    let cell_deg = cell_arcmin / 60.0;
    let cell_rad = cell_deg.to_radians();
    let fine_deg = FINE_ZONE_CAPS * model.inner_deg();
    let weight = |t_deg: f64| {
        let t = t_deg.to_radians();
        // sin(t) / t is the solid angle of an equal-angle cell against its flat area.
        let area = if t > 0.0 { t.sin() / t } else { 1.0 };
        model.psf_sr(t_deg) * area
    };
    let kw = 2 * rx + 1;
    let mut data = vec![0.0; kw * (2 * ry + 1)];
    data.par_chunks_mut(kw).enumerate().for_each(|(j, row)| {
        let dy = j as f64 - ry as f64;
        for (i, v) in row.iter_mut().enumerate() {
            let dx = i as f64 - rx as f64;
            let t = dx.hypot(dy) * cell_deg;
            if t - cell_deg > OUTER_DEG {
                continue;
            }
            let mean = if t < fine_deg + cell_deg {
                let n = SUBSAMPLES as f64;
                let mut acc = 0.0;
                for sy in 0..SUBSAMPLES {
                    for sx in 0..SUBSAMPLES {
                        let ox = dx + (sx as f64 + 0.5) / n - 0.5;
                        let oy = dy + (sy as f64 + 0.5) / n - 0.5;
                        acc += weight(ox.hypot(oy) * cell_deg);
                    }
                }
                acc / (n * n)
            } else {
                weight(t)
            };
            *v = mean * cell_rad * cell_rad;
        }
    });
    data
}

/// Sums of `f x f` blocks of a `w x h` channel, divided by `f^2`: the coarse grid's mean
/// light per input pixel, the picture dark beyond its edges.
fn reduce(channel: &[f32], (w, h): (usize, usize), f: usize) -> Vec<f64> {
    let (cw, ch) = (w.div_ceil(f), h.div_ceil(f));
    let mut out = vec![0.0; cw * ch];
    let scale = 1.0 / (f * f) as f64;
    out.par_chunks_mut(cw).enumerate().for_each(|(j, row)| {
        for y in j * f..((j + 1) * f).min(h) {
            for (x, &v) in channel[y * w..][..w].iter().enumerate() {
                row[x / f] += v as f64 * scale;
            }
        }
    });
    out
}

/// The coarse grid's values at each of the `w x h` pixels, bilinear between cell centres.
fn expand(coarse: &[f64], (cw, ch): (usize, usize), (w, h): (usize, usize), f: usize) -> Vec<f64> {
    let at = |p: usize, n: usize| {
        let u = ((p as f64 + 0.5) / f as f64 - 0.5).clamp(0.0, (n - 1) as f64);
        let i = (u.floor() as usize).min(n.saturating_sub(2));
        (i, (u - i as f64).min(1.0))
    };
    let cols: Vec<(usize, f64)> = (0..w).map(|x| at(x, cw)).collect();
    let mut out = vec![0.0; w * h];
    out.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
        let (j, ty) = at(y, ch);
        let j1 = (j + 1).min(ch - 1);
        for (v, &(i, tx)) in row.iter_mut().zip(&cols) {
            let i1 = (i + 1).min(cw - 1);
            let top = coarse[j * cw + i] * (1.0 - tx) + coarse[j * cw + i1] * tx;
            let bottom = coarse[j1 * cw + i] * (1.0 - tx) + coarse[j1 * cw + i1] * tx;
            *v = top * (1.0 - ty) + bottom * ty;
        }
    });
    out
}

/// `seen` (the layered render of `scene`, same size) with the straylight of `model` added:
/// `(1 - f) seen + P * scene`.
pub(crate) fn add_straylight(seen: &mut LinearImage, scene: &LinearImage, model: &Straylight) {
    let (w, h) = (scene.width(), scene.height());
    let f = reduction(model, scene.arcmin_per_px());
    let (cw, ch) = (w.div_ceil(f), h.div_ceil(f));
    let data = kernel(model, f as f64 * scene.arcmin_per_px(), cw - 1, ch - 1);
    let k = WideKernel {
        rx: cw - 1,
        ry: ch - 1,
        data: &data,
    };
    let coarse: Vec<Vec<f64>> = (0..3)
        .map(|c| reduce(scene.channel(c), (w, h), f))
        .collect();
    let fields: Vec<&[f64]> = coarse.iter().map(|c| c.as_slice()).collect();
    let spread = convolve((cw, ch), &fields, &k);
    let keep = (1.0 - model.scattered_fraction()) as f32;
    for (c, spread) in spread.iter().enumerate() {
        let full = expand(spread, (cw, ch), (w, h), f);
        for (o, s) in seen.channel_mut(c).iter_mut().zip(&full) {
            // The sum of light is never negative; rounding in the transform can be.
            *o = *o * keep + s.max(0.0) as f32;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_kernel_holds_the_scattered_light_when_it_reaches_past_100_degrees() {
        let model = Straylight::cie(25.0, 0.5).unwrap();
        // 10 arcmin cells, radius 620 cells = 103 degrees.
        let data = kernel(&model, 10.0, 620, 620);
        let sum: f64 = data.iter().sum();
        let want = model.scattered_fraction();
        assert!((sum / want - 1.0).abs() < 0.01, "{sum} vs {want}");
    }

    #[test]
    fn a_uniform_field_keeps_its_light_away_from_the_edges() {
        // A 20 degree field of 1.0: the centre keeps (1 - f) and gains what scatter brings
        // from within the frame, less than f.
        let model = Straylight::LogS(1.0);
        let (w, h) = (120, 80);
        let scene = LinearImage::uniform(w, h, 10.0, [1.0, 1.0, 1.0]).unwrap();
        let mut seen = scene.clone();
        add_straylight(&mut seen, &scene, &model);
        let f = model.scattered_fraction() as f32;
        let centre = seen.channel(0)[h / 2 * w + w / 2];
        assert!(centre < 1.0 && centre > 1.0 - f, "{centre}");
        let corner = seen.channel(0)[0];
        assert!(corner < centre);
    }

    #[test]
    fn the_coarse_grid_keeps_light() {
        let (w, h, f) = (23, 17, 4);
        let channel: Vec<f32> = (0..w * h).map(|i| ((i * 7) % 5) as f32).collect();
        let coarse = reduce(&channel, (w, h), f);
        let total: f64 = channel.iter().map(|&v| v as f64).sum();
        let coarse_total: f64 = coarse.iter().sum::<f64>() * (f * f) as f64;
        assert!((total - coarse_total).abs() < 1e-9);
        let flat = expand(&vec![2.0; coarse.len()], (6, 5), (w, h), f);
        assert!(flat.iter().all(|&v| (v - 2.0).abs() < 1e-12));
    }
}
