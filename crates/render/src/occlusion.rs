//! The occluding zone: where a layer hides what is behind it.
//!
//! Only an occluding edge hides one layer behind another. A continuous surface that crosses
//! many depth planes (a ground plane, a wall seen at an angle) does not hide its own parts: its
//! layers are thin bands whose blurred light adds to the neighbours' (putting each band "over"
//! the next, with the hidden part behind it filled, draws a faint line at every plane
//! boundary). The zone is 1 near the near side of an occluding edge, 0 on continuous surfaces
//! and soft in between; the compositor and the hidden-part fill weight "over" by it.
//!
//! An edge here is the matting's edge test (a jump of at least the edge threshold and
//! [`EDGE_RATIO`] times the steps beside it) applied to pairs of pixels several spans apart,
//! so that an edge graded over a few pixels, as in a depth map from stereo or a depth
//! estimator, still counts, while a slope, however steep, has alike steps and does not.

use rayon::prelude::*;

use crate::matte::EDGE_RATIO;

/// The distances (pixels) between the two pixels of a pair that [`occluding_zone`] tests for
/// an occluding edge: a jump graded over up to 16 pixels (the soft edge of a depth map from
/// stereo or a depth estimator, a Gaussian of sigma up to about 6 pixels) still occludes.
const ZONE_SPANS: [usize; 8] = [1, 2, 3, 4, 6, 8, 12, 16];

/// How much of each pixel's light may be hidden behind it: 1 near the near side of an
/// occluding edge, 0 on continuous surfaces, soft in between.
///
/// Seeds are the pairs of pixels [`ZONE_SPANS`] apart along a row or a column whose depths
/// jump by at least `min_jump_d` and by [`EDGE_RATIO`] times the steps of that length beside
/// the pair (a continuous slope, however steep, has alike steps, so it is not an edge; a soft
/// occluding edge is a jump between flatter surfaces at some span). A pair up to three pixels
/// apart seeds its near pixel and those between; a wider one the pixels of the steps that
/// carry its jump (at least half the mean step), so that a sharp edge found again at a wide
/// span seeds no more than at a narrow one. The seeds are dilated by `reach` (the farthest a
/// hidden part is filled) and the border smoothed over `reach / 2`, so the weight falls from
/// 1 to 0 between `reach + 2` and `2 reach + 2` pixels from the nearest seed.
pub(crate) fn occluding_zone(
    w: usize,
    h: usize,
    d: &[f32],
    min_jump_d: f32,
    reach: usize,
) -> Vec<f32> {
    occluding_zone_spans(w, h, d, min_jump_d, reach, &ZONE_SPANS)
}

/// [`occluding_zone`] with pairs `s` pixels apart for each `s` of `spans`.
fn occluding_zone_spans(
    w: usize,
    h: usize,
    d: &[f32],
    min_jump_d: f32,
    reach: usize,
    spans: &[usize],
) -> Vec<f32> {
    let mut seed = vec![false; w * h];
    // The pair (i, j = i + s along a row or a column) is an edge's if it jumps by `min_jump_d`
    // and by EDGE_RATIO times the steps of length s before i and after j (where they exist).
    let test = |i: usize, j: usize, before: Option<usize>, after: Option<usize>| -> bool {
        let jump = (d[j] - d[i]).abs();
        jump >= min_jump_d
            && !before.is_some_and(|b| (d[i] - d[b]).abs() * EDGE_RATIO >= jump)
            && !after.is_some_and(|a| (d[a] - d[j]).abs() * EDGE_RATIO >= jump)
    };
    // Seeds of an edge's pair (i, j = i + s stride): up to three pixels apart, the near one and
    // those between; farther apart, the pixels of the steps that carry the jump (at least half
    // the mean step), so that a sharp edge does not also seed the flat pixels beside it.
    let mark = |seed: &mut [bool], i: usize, j: usize, stride: usize, s: usize| {
        if s <= 3 {
            seed[if d[j] > d[i] { j } else { i }] = true;
            for m in 1..s {
                seed[i + m * stride] = true;
            }
        } else {
            let jump = (d[j] - d[i]).abs();
            for m in 0..s {
                let (a, b) = (i + m * stride, i + (m + 1) * stride);
                if (d[b] - d[a]).abs() * (2 * s) as f32 >= jump {
                    seed[a] = true;
                    seed[b] = true;
                }
            }
        }
    };
    for &s in spans {
        // The pairs found in parallel (rows of their first pixel), marked in order.
        if s < w {
            let found: Vec<usize> = (0..h)
                .into_par_iter()
                .flat_map_iter(|y| {
                    (y * w..y * w + w - s).filter(move |&i| {
                        let x = i - y * w;
                        test(
                            i,
                            i + s,
                            (x >= s).then(|| i - s),
                            (x + 2 * s < w).then(|| i + 2 * s),
                        )
                    })
                })
                .collect();
            for i in found {
                mark(&mut seed, i, i + s, 1, s);
            }
        }
        if s < h {
            let sw = s * w;
            let found: Vec<usize> = (0..h - s)
                .into_par_iter()
                .flat_map_iter(|y| {
                    (y * w..y * w + w).filter(move |&i| {
                        test(
                            i,
                            i + sw,
                            (y >= s).then(|| i - sw),
                            (y + 2 * s < h).then(|| i + 2 * sw),
                        )
                    })
                })
                .collect();
            for i in found {
                mark(&mut seed, i, i + sw, w, s);
            }
        }
    }
    if !seed.iter().any(|&v| v) {
        return vec![0.0; w * h];
    }
    // Weight 1 within `reach + 2` of a seed (the split pixels of an edge among them, whose
    // two parts must composite "over" to keep their colour), 0 beyond `reach + 2 + 2 soft`.
    let soft = (reach / 2).max(1);
    let zone = crate::fill::dilate(w, h, &seed, reach + 2 + soft);
    let mut m: Vec<f32> = zone.iter().map(|&v| f32::from(u8::from(v))).collect();
    box_blur(w, h, &mut m, soft);
    m
}

/// Mean over the `(2 r + 1)^2` box around each pixel (clamped at the frame).
fn box_blur(w: usize, h: usize, v: &mut [f32], r: usize) {
    let pass = |v: &mut [f32], n: usize, lines: usize, at: &dyn Fn(usize, usize) -> usize| {
        let mut line = vec![0.0f64; n + 1];
        for l in 0..lines {
            for k in 0..n {
                line[k + 1] = line[k] + v[at(l, k)] as f64;
            }
            for k in 0..n {
                let (a, b) = (k.saturating_sub(r), (k + r + 1).min(n));
                v[at(l, k)] = ((line[b] - line[a]) / (b - a) as f64) as f32;
            }
        }
    };
    pass(v, w, h, &|l, k| l * w + k);
    pass(v, h, w, &|l, k| k * w + l);
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Diopters of a `w x h` map whose columns run from 0.5 D to 2 D, graded by a Gaussian of
    /// `sigma` pixels about column `w / 2` (a depth map's soft occluding edge).
    fn soft_edge(w: usize, h: usize, sigma: f64) -> Vec<f32> {
        let erf = |x: f64| {
            // Abramowitz & Stegun 7.1.26
            let t = 1.0 / (1.0 + 0.3275911 * x.abs());
            let y = 1.0
                - (((((1.061405429 * t - 1.453152027) * t) + 1.421413741) * t - 0.284496736) * t
                    + 0.254829592)
                    * t
                    * (-x * x).exp();
            y.copysign(x)
        };
        (0..w * h)
            .map(|i| {
                let x = (i % w) as f64 + 0.5 - (w / 2) as f64;
                (0.5 + 1.5 * 0.5 * (1.0 + erf(x / (sigma * 2f64.sqrt())))) as f32
            })
            .collect()
    }

    #[test]
    fn a_soft_occluding_edge_is_in_the_occluding_zone() {
        let (w, h) = (160, 8);
        for sigma in [0.3, 1.0, 2.0, 4.0, 6.0] {
            let z = occluding_zone(w, h, &soft_edge(w, h, sigma), 0.1, 10);
            for x in w / 2 - 8..w / 2 + 8 {
                assert_eq!(z[3 * w + x], 1.0, "sigma {sigma}, column {x}");
            }
            // and only near it: the flat sides far from the edge are not
            assert_eq!(z[3 * w], 0.0, "sigma {sigma}");
            assert_eq!(z[3 * w + w - 1], 0.0, "sigma {sigma}");
        }
    }

    #[test]
    fn a_sharp_edge_seeds_no_wider_zone_than_its_narrow_spans_do() {
        let (w, h) = (120, 6);
        let d: Vec<f32> = (0..w * h)
            .map(|i| if i % w >= 60 { 2.0 } else { 0.5 })
            .collect();
        let narrow = occluding_zone_spans(w, h, &d, 0.1, 4, &[1, 2, 3]);
        assert_eq!(occluding_zone(w, h, &d, 0.1, 4), narrow);
    }

    #[test]
    fn a_sloping_surface_has_no_occluding_zone() {
        // A ground plane: depth linear in metres by row, 10 m to 0.5 m (1/z grows ever faster),
        // and a plane linear in diopters along the columns, at every span.
        let (w, h) = (64, 512);
        let ground: Vec<f32> = (0..w * h)
            .map(|i| 1.0 / (10.0 - 9.5 * (i / w) as f32 / (h - 1) as f32))
            .collect();
        assert!(occluding_zone(w, h, &ground, 0.1, 10)
            .iter()
            .all(|&v| v == 0.0));
        let tilted: Vec<f32> = (0..w * h).map(|i| 0.5 + 0.05 * (i % w) as f32).collect();
        assert!(occluding_zone(w, h, &tilted, 0.1, 10)
            .iter()
            .all(|&v| v == 0.0));
    }
}
