//! The occluding zone: where a layer hides what is behind it.
//!
//! Only an occluding edge hides one layer behind another. A continuous surface that crosses
//! many depth planes (a ground plane, a wall seen at an angle) does not hide its own parts: its
//! layers are thin bands whose blurred light adds to the neighbours' (putting each band "over"
//! the next, with the hidden part behind it filled, draws a faint line at every plane
//! boundary). The zone holds the pixels near an occluding edge, none of a continuous surface;
//! the compositor puts a layer "over" the ones behind it, and the hidden-part fill is opaque,
//! only in the zone.
//!
//! An edge here is the matting's edge test (a jump of at least the edge threshold and
//! [`EDGE_RATIO`] times the steps beside it) applied to pairs of pixels several spans apart,
//! so that an edge graded over a few pixels, as in a depth map from stereo or a depth
//! estimator, still counts, while a slope, however steep, has alike steps and does not.

use rayon::prelude::*;

use crate::matte::EDGE_RATIO;

/// The distances (pixels) between the two pixels of a pair that [`occluding_zone`] tests for
/// an occluding edge: a jump graded over up to 128 pixels (the soft edge of a depth map from
/// stereo or a depth estimator; measured up to a Gaussian of sigma 24 pixels) still occludes.
const ZONE_SPANS: [usize; 14] = [1, 2, 3, 4, 6, 8, 12, 16, 24, 32, 48, 64, 96, 128];

/// Spans up to this are tested at every pixel; a wider span `s` only at every `s / 8`-th
/// pixel along the pair (a jump graded over `s` pixels is still caught within `s / 16` of its
/// middle), and only where the steps on both sides of the pair are in the frame (a convex
/// slope's last pair before the frame's edge would otherwise pass for an edge).
const DENSE_SPANS: usize = 16;

/// How many positions a wide span's pair takes along its own length.
const POSITIONS_PER_SPAN: usize = 8;

/// Whether each pixel's layer may hide what is behind it: true near an occluding edge, false
/// on continuous surfaces.
///
/// Seeds are the pairs of pixels [`ZONE_SPANS`] apart along a row or a column whose depths
/// jump by at least `min_jump_d` and by [`EDGE_RATIO`] times the steps of that length beside
/// the pair (a continuous slope, however steep, has alike steps, so it is not an edge; a soft
/// occluding edge is a jump between flatter surfaces at some span). A pair up to three pixels
/// apart seeds its near pixel and those between; a wider one the pixels of the steps that
/// carry its jump (at least half the mean step), so that a sharp edge found again at a wide
/// span seeds no more than at a narrow one. The seeds are dilated (a square) by half as much
/// again as `reach`, the farthest a hidden part is filled, plus 2 pixels.
pub(crate) fn occluding_zone(
    w: usize,
    h: usize,
    d: &[f32],
    min_jump_d: f32,
    reach: usize,
) -> Vec<bool> {
    occluding_zone_spans(w, h, d, min_jump_d, reach, &ZONE_SPANS, true)
}

/// [`occluding_zone`] with pairs `s` pixels apart for each `s` of `spans`; `skip_flat` skips
/// the tiles that cannot hold an edge (off: every pixel is tested, the slow reference).
fn occluding_zone_spans(
    w: usize,
    h: usize,
    d: &[f32],
    min_jump_d: f32,
    reach: usize,
    spans: &[usize],
    skip_flat: bool,
) -> Vec<bool> {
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
    // Only a tile whose depths, with the pixels up to the widest span right of and below it,
    // differ by `min_jump_d` can hold a pair's first pixel: most of a picture is skipped.
    // Tiles for the dense spans and, larger, for the wide ones.
    let dense_reach = spans
        .iter()
        .copied()
        .filter(|&s| s <= DENSE_SPANS)
        .max()
        .unwrap_or(0);
    let wide_reach = spans.iter().copied().max().unwrap_or(0);
    let jump = if skip_flat { min_jump_d } else { 0.0 };
    let dense = ActiveTiles::new(w, h, d, jump, TILE_PX, dense_reach);
    let wide = ActiveTiles::new(w, h, d, jump, wide_reach.max(TILE_PX), wide_reach);
    for &s in spans {
        let (tiles, every, both_sides) = if s <= DENSE_SPANS {
            (&dense, 1, false)
        } else {
            (&wide, (s / POSITIONS_PER_SPAN).max(1), true)
        };
        // The pairs found in parallel (rows of their first pixel), marked in order.
        if s < w {
            let found: Vec<usize> = (0..h)
                .into_par_iter()
                .flat_map_iter(|y| {
                    tiles.columns(y, w - s, every).filter_map(move |x| {
                        let i = y * w + x;
                        let before = (x >= s).then(|| i - s);
                        let after = (x + 2 * s < w).then(|| i + 2 * s);
                        let sides = !both_sides || (before.is_some() && after.is_some());
                        (sides && test(i, i + s, before, after)).then_some(i)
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
                .filter(|y| y % every == 0)
                .flat_map_iter(|y| {
                    tiles.columns(y, w, 1).filter_map(move |x| {
                        let i = y * w + x;
                        let before = (y >= s).then(|| i - sw);
                        let after = (y + 2 * s < h).then(|| i + 2 * sw);
                        let sides = !both_sides || (before.is_some() && after.is_some());
                        (sides && test(i, i + sw, before, after)).then_some(i)
                    })
                })
                .collect();
            for i in found {
                mark(&mut seed, i, i + sw, w, s);
            }
        }
    }
    if !seed.iter().any(|&v| v) {
        return seed;
    }
    // True within `radius` of a seed (the split pixels of an edge among them,
    // whose two parts must composite "over" to keep their colour), false beyond. The border is
    // sharp: a weight between 0 and 1 would let a near layer hide only part of the far
    // layer's fill while that fill is itself only partly opaque, so the fill showed through
    // near surfaces by up to a quarter of its weight (the audit's sphere: a street light
    // dimmed by a third, darker than either way of compositing).
    let radius = reach + reach / ZONE_MARGIN_DIVISOR + 2;
    crate::fill::dilate(w, h, &seed, radius)
}

/// The zone reaches `reach + reach / ZONE_MARGIN_DIVISOR + 2` pixels from an edge's seeds:
/// beyond the farthest a hidden part is filled, so that a fill never ends inside the zone.
const ZONE_MARGIN_DIVISOR: usize = 2;

/// Side of the square tiles of [`ActiveTiles`] for the dense spans, in pixels.
const TILE_PX: usize = 32;

/// Which tiles of a depth map can hold the first pixel of an edge's pair: those whose depths,
/// over the tile and the `reach` pixels right of and below it, span at least the jump.
struct ActiveTiles {
    /// Side of a tile in pixels.
    tile: usize,
    /// Tiles across.
    across: usize,
    /// Row-major, one per tile.
    active: Vec<bool>,
}

impl ActiveTiles {
    fn new(w: usize, h: usize, d: &[f32], min_jump_d: f32, tile: usize, reach: usize) -> Self {
        let across = w.div_ceil(tile);
        let down = h.div_ceil(tile);
        let active = (0..across * down)
            .into_par_iter()
            .map(|t| {
                let (x0, y0) = ((t % across) * tile, (t / across) * tile);
                let (x1, y1) = ((x0 + tile + reach).min(w), (y0 + tile + reach).min(h));
                let (mut lo, mut hi) = (f32::INFINITY, f32::NEG_INFINITY);
                for y in y0..y1 {
                    for &v in &d[y * w + x0..y * w + x1] {
                        (lo, hi) = (lo.min(v), hi.max(v));
                    }
                }
                hi - lo >= min_jump_d
            })
            .collect();
        ActiveTiles {
            tile,
            across,
            active,
        }
    }

    /// The columns below `x_end` of row `y` that lie in active tiles and are multiples of
    /// `every`, in order.
    fn columns(&self, y: usize, x_end: usize, every: usize) -> impl Iterator<Item = usize> + '_ {
        let tile = self.tile;
        let row = &self.active[(y / tile) * self.across..][..self.across];
        row.iter()
            .enumerate()
            .filter(|&(_, &on)| on)
            .flat_map(move |(t, _)| {
                let start = (t * tile).div_ceil(every) * every;
                (start..((t + 1) * tile).min(x_end)).step_by(every)
            })
    }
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
        // Softer than a depth estimator's edges at the picture's resolution (sigma 10 to 30 px
        // is what blurring a mask gives; the acceptance audit's sigma 10 and 15 made a near
        // object see-through when only spans up to 16 were tested).
        let (w, h) = (640, 8);
        for sigma in [0.3, 1.0, 2.0, 4.0, 6.0, 10.0, 15.0, 20.0, 30.0] {
            let z = occluding_zone(w, h, &soft_edge(w, h, sigma), 0.1, 10);
            for x in w / 2 - 8..w / 2 + 8 {
                assert!(z[3 * w + x], "sigma {sigma}, column {x}");
            }
            // and only near it: the flat sides far from the edge are not
            assert!(!z[3 * w], "sigma {sigma}");
            assert!(!z[3 * w + w - 1], "sigma {sigma}");
        }
    }

    #[test]
    fn a_sharp_edge_seeds_no_wider_zone_than_its_narrow_spans_do() {
        let (w, h) = (120, 6);
        let d: Vec<f32> = (0..w * h)
            .map(|i| if i % w >= 60 { 2.0 } else { 0.5 })
            .collect();
        let narrow = occluding_zone_spans(w, h, &d, 0.1, 4, &[1, 2, 3], true);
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
        assert!(occluding_zone(w, h, &ground, 0.1, 10).iter().all(|&v| !v));
        let tilted: Vec<f32> = (0..w * h).map(|i| 0.5 + 0.05 * (i % w) as f32).collect();
        assert!(occluding_zone(w, h, &tilted, 0.1, 10).iter().all(|&v| !v));
    }

    #[test]
    fn skipping_flat_tiles_finds_the_zone_of_testing_every_pixel() {
        // Edges of every kind across tile borders: a sharp disc, a soft-edged bar, a slope and
        // a step just under the threshold, at a size no whole number of tiles fits.
        let (w, h) = (203, 141);
        let d: Vec<f32> = (0..w * h)
            .map(|i| {
                let (x, y) = ((i % w) as f32, (i / w) as f32);
                let disc = if (x - 60.0).hypot(y - 70.0) < 25.0 {
                    2.5
                } else {
                    0.0
                };
                let bar = 1.5 / (1.0 + ((x - 150.0).abs() - 12.0).exp());
                let slope = 0.004 * y;
                let step = if x > 100.0 && y > 100.0 { 0.09 } else { 0.0 };
                (0.3 + slope + step).max(disc).max(bar)
            })
            .collect();
        for reach in [0, 5, 20] {
            let fast = occluding_zone_spans(w, h, &d, 0.1, reach, &ZONE_SPANS, true);
            let slow = occluding_zone_spans(w, h, &d, 0.1, reach, &ZONE_SPANS, false);
            assert_eq!(fast, slow, "reach {reach}");
            assert!(fast.contains(&true) && fast.contains(&false));
        }
    }
}
