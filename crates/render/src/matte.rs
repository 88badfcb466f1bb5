//! Boundary matting: splitting the pixels of an occluding edge between its two surfaces.
//!
//! A camera (or an antialiased render) sees a pixel on an occluding edge partly through the
//! near surface and partly past it: its colour is `c = a c_near + (1 - a) c_far`, while the
//! depth map gives it one depth. Put whole into one layer, the pixel either leaves part of the
//! near object's colour at the far depth, where it is blurred too little (a dark or bright
//! line along the edge), or the reverse; and its mixed colour leaks into the fill of the far
//! surface hidden behind the near one.
//!
//! Here each pixel on either side of a depth edge is split, in the spirit of the boundary
//! matting of layered depth images (Zitnick et al. 2004):
//! 1. Edges: 4-neighbours `i`, `j` whose dioptric distances jump by at least `min_jump_d` and
//!    by [`EDGE_RATIO`] times the step on either side of the pair (a steep but continuous
//!    slope is not an edge: its steps are alike).
//! 2. The two surface colours: the mean colour of the pixels within [`WINDOW_PX`] at the near
//!    side's depth and at the far side's (within `1 / EDGE_RATIO` of the jump, so a third
//!    surface counts for neither), leaving out edge pixels, which may be mixed themselves. An
//!    object so thin that all of it is edge (a wire two or three pixels wide) takes its
//!    purest pixel, the one farthest in colour from the other side.
//! 3. The mix: `a` is the projection of `c - c_far` onto `c_near - c_far`, clamped to
//!    `[0, 1]`; pixels whose two colours differ by less than [`MIN_CONTRAST`] are left whole
//!    (their mix cannot be told, nor does it matter).
//! 4. The split, conserving the pixel's colour exactly (`a c_near' + (1 - a) c_far' = c`): the
//!    far part (opacity 1, at the far depth) keeps the pixel's place in the far layer; the near
//!    part (opacity `a`, at the near depth) joins the near layer, composited over it. The side
//!    with the larger share takes the remainder of the colour, the other its estimate, so no
//!    colour is divided by a small share. A pixel that is all one surface (`a` within
//!    [`WHOLE_EPS`] of 0 or 1) moves whole to that surface's depth: a depth map off by a pixel
//!    from the colours is so put right. Parts that would fall in one layer are not split.
//!
//! Limits: only the pixels touching a depth edge are looked at, so a depth map off by two or
//! more pixels from the colours is not corrected, and a jump graded over several pixels (an
//! upsampled depth map) is not an edge; such pixels go whole to their depth, as without
//! matting. Where a photo's edge is soft over several pixels, the pixels beside the edge that
//! the estimates use are partly mixed too, so the estimated contrast is low and more pixels
//! move whole (leaving out the ring next to the edge pixel measured 0.2 to 1.3 dB worse on the
//! sharp `occluding-bar` scene, so it is not done). Pixels with negative or non-finite colours
//! are left whole.

use rayon::prelude::*;

use crate::layers::{locate, Assignment, Rect};
use raster::{DepthMap, LinearImage};

/// How much larger a jump must be than the steps beside it to count as an edge; also how
/// close (as a fraction of the jump) a neighbour's depth must be to a side's to stand for it.
pub const EDGE_RATIO: f32 = 4.0;
/// Half-width in pixels of the window from which the two surface colours are estimated.
pub const WINDOW_PX: usize = 2;
/// Smallest difference (linear RGB distance) between the two surface colours for a split.
pub const MIN_CONTRAST: f32 = 0.02;
/// A share within this of 0 or 1 moves the pixel whole.
pub const WHOLE_EPS: f32 = 1e-3;

/// Where a part of a pixel goes: a plane and the share of the next plane's PSF.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Place {
    /// Row-major pixel index.
    pub index: usize,
    /// The layer (index of the far plane of the part's depth).
    pub plane: usize,
    /// Weight on plane `plane + 1` (0 to 1), as in [`Assignment`].
    pub near_t: f32,
}

/// The far part of an edge pixel: opaque, in the layer of the far surface, with this colour.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FarPart {
    /// Where it goes.
    pub place: Place,
    /// Its colour (linear RGB).
    pub colour: [f32; 3],
}

/// The near part of an edge pixel: in the layer of the near surface, partly opaque.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NearPart {
    /// Where it goes.
    pub place: Place,
    /// Opacity of the near surface in the pixel (0 to 1).
    pub alpha: f32,
    /// Its colour (linear RGB, not premultiplied).
    pub colour: [f32; 3],
}

/// The split pixels of an image's occluding edges, grouped by the layer each part joins.
#[derive(Debug, Clone, Default)]
pub struct EdgeSplit {
    far: Vec<Vec<FarPart>>,
    near: Vec<Vec<NearPart>>,
}

/// Which side of an edge a pixel lies on, and the other side's depth.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Side {
    None,
    /// The pixel is the far surface; the nearest neighbour across an edge is at this depth.
    Far(f32),
    /// The pixel is the near surface; the farthest neighbour across an edge is at this depth.
    Near(f32),
    /// Both (a sliver between three depths): left whole.
    Both,
}

impl Side {
    fn and(self, other: Side) -> Side {
        match (self, other) {
            (Side::None, s) | (s, Side::None) => s,
            (Side::Far(a), Side::Far(b)) => Side::Far(a.max(b)),
            (Side::Near(a), Side::Near(b)) => Side::Near(a.min(b)),
            _ => Side::Both,
        }
    }
}

/// The outcome for one edge pixel.
type PixelSplit = (Option<FarPart>, Option<NearPart>);

impl EdgeSplit {
    /// Finds the edges of `depth` (jumps of at least `min_jump_d` diopters) and splits their
    /// pixels between the layers of `planes` (dioptric distances, sorted ascending, not
    /// empty). Parts that would fall in one layer are not split: shares of one layer add,
    /// they do not occlude each other.
    pub fn new(image: &LinearImage, depth: &DepthMap, planes: &[f64], min_jump_d: f32) -> Self {
        let (w, h) = (image.width(), image.height());
        let d = depth.diopters();
        let sides = edge_sides(w, h, d, min_jump_d);
        let mut split = EdgeSplit {
            far: vec![Vec::new(); planes.len()],
            near: vec![Vec::new(); planes.len()],
        };
        if sides.is_empty() {
            return split;
        }
        let mut edge = vec![false; w * h];
        for &(i, _) in &sides {
            edge[i] = true;
        }
        let ctx = Window {
            w,
            h,
            d,
            edge: &edge,
            image,
        };
        let parts: Vec<PixelSplit> = sides
            .par_iter()
            .filter_map(|&(i, side)| split_pixel(&ctx, i, side, planes))
            .collect();
        for (far, near) in parts {
            if let Some(f) = far {
                split.far[f.place.plane].push(f);
            }
            if let Some(n) = near {
                split.near[n.place.plane].push(n);
            }
        }
        split
    }

    #[cfg(test)]
    /// Whether no pixel is split or moved.
    pub fn is_empty(&self) -> bool {
        self.far.iter().all(Vec::is_empty) && self.near.iter().all(Vec::is_empty)
    }

    /// The far parts that go to layer `k`.
    pub fn far(&self, k: usize) -> &[FarPart] {
        self.far.get(k).map_or(&[], Vec::as_slice)
    }

    /// The near parts that go to layer `k`.
    pub fn near(&self, k: usize) -> &[NearPart] {
        self.near.get(k).map_or(&[], Vec::as_slice)
    }

    /// Puts each far part's pixel in its layer.
    pub fn patch(&self, assign: &mut Assignment) {
        for f in self.far.iter().flatten() {
            assign.plane[f.place.index] = f.place.plane as u32;
            assign.near_alpha[f.place.index] = f.place.near_t;
        }
    }

    /// Grows each layer's bounding box (`None`: empty) over its near parts in a `width`-wide
    /// image, and marks the layers whose near parts use the next plane's PSF.
    pub fn grow(&self, boxes: &mut [Option<Rect>], uses_next: &mut [bool], width: usize) {
        for (k, parts) in self.near.iter().enumerate() {
            for p in parts {
                Rect::include(&mut boxes[k], p.place.index % width, p.place.index / width);
                uses_next[k] |= p.place.near_t > 0.0;
            }
        }
    }
}

/// What the colour estimates read.
struct Window<'a> {
    w: usize,
    h: usize,
    d: &'a [f32],
    edge: &'a [bool],
    image: &'a LinearImage,
}

/// The split of edge pixel `i` (module documentation, steps 2 to 4); `None` leaves it whole.
fn split_pixel(ctx: &Window, i: usize, side: Side, planes: &[f64]) -> Option<PixelSplit> {
    let d = ctx.d;
    let (d_near, d_far) = match side {
        Side::Far(other) => (other, d[i]),
        Side::Near(other) => (d[i], other),
        Side::None | Side::Both => return None,
    };
    let place = |depth: f32| {
        let (plane, near_t) = locate(planes, depth as f64);
        Place {
            index: i,
            plane,
            near_t,
        }
    };
    let (near_place, far_place) = (place(d_near), place(d_far));
    if near_place.plane == far_place.plane {
        return None;
    }
    let c = [0, 1, 2].map(|k| ctx.image.channel(k)[i]);
    if c.iter().any(|v| !(v.is_finite() && *v >= 0.0)) {
        return None;
    }
    let (c_near, c_far) = side_colours(ctx, i, d_near, d_far)?;
    let diff = sub(c_near, c_far);
    let contrast2 = dot(diff, diff);
    if contrast2.is_nan() || contrast2 < MIN_CONTRAST * MIN_CONTRAST {
        return None;
    }
    let a = (dot(sub(c, c_far), diff) / contrast2).clamp(0.0, 1.0);
    // The share is narrowed where the remainder would need negative light; the side with the
    // larger share takes the remainder, so no colour is divided by a small share.
    let (a, cn, cf) = if a >= 0.5 {
        let a = a.max(1.0 - fits(c, c_far));
        let rest = [0, 1, 2].map(|k| ((c[k] - (1.0 - a) * c_far[k]) / a).max(0.0));
        (a, rest, c_far)
    } else {
        let a = a.min(fits(c, c_near));
        let rest = [0, 1, 2].map(|k| ((c[k] - a * c_near[k]) / (1.0 - a)).max(0.0));
        (a, c_near, rest)
    };
    let on_far_side = matches!(side, Side::Far(_));
    let far = |colour| FarPart {
        place: far_place,
        colour,
    };
    let near = |alpha, colour| NearPart {
        place: near_place,
        alpha,
        colour,
    };
    Some(if a <= WHOLE_EPS {
        // All far surface: a near-side pixel moves whole to the far depth.
        if on_far_side {
            return None;
        }
        (Some(far(c)), None)
    } else if a >= 1.0 - WHOLE_EPS {
        // All near surface: a far-side pixel moves whole to the near layer, over an opaque
        // far pixel of the colour the far surface would show there.
        if !on_far_side {
            return None;
        }
        (Some(far(c_far)), Some(near(1.0, c)))
    } else {
        (Some(far(cf)), Some(near(a, cn)))
    })
}

/// The edge pixels of `d` (module documentation, step 1) with their side, in pixel order.
fn edge_sides(w: usize, h: usize, d: &[f32], min_jump_d: f32) -> Vec<(usize, Side)> {
    // The pair (i, j) is an edge if it jumps by `min_jump_d` and by EDGE_RATIO times the
    // steps (b, i) and (j, a) beside it, where those exist.
    let is_edge = |i: usize, j: usize, before: Option<usize>, after: Option<usize>| -> bool {
        let jump = (d[j] - d[i]).abs();
        let beside = |a: usize, b: usize| (d[a] - d[b]).abs() * EDGE_RATIO < jump;
        jump >= min_jump_d
            && before.is_none_or(|b| beside(b, i))
            && after.is_none_or(|a| beside(j, a))
    };
    (0..h)
        .into_par_iter()
        .flat_map_iter(|y| {
            (0..w).filter_map(move |x| {
                let i = y * w + x;
                // The four neighbours: (j, the pixel before i, the pixel after j) on each axis.
                let step = |j: Option<usize>, b: Option<usize>, a: Option<usize>| {
                    j.filter(|&j| is_edge(i, j, b, a)).map_or(Side::None, |j| {
                        if d[i] < d[j] {
                            Side::Far(d[j])
                        } else {
                            Side::Near(d[j])
                        }
                    })
                };
                let (l, r) = (x.checked_sub(1).map(|_| i - 1), (x + 1 < w).then(|| i + 1));
                let (u, dn) = (y.checked_sub(1).map(|_| i - w), (y + 1 < h).then(|| i + w));
                let (ll, rr) = (x.checked_sub(2).map(|_| i - 2), (x + 2 < w).then(|| i + 2));
                let (uu, dd) = (
                    y.checked_sub(2).map(|_| i - 2 * w),
                    (y + 2 < h).then(|| i + 2 * w),
                );
                let side = step(r, l, rr)
                    .and(step(l, r, ll))
                    .and(step(dn, u, dd))
                    .and(step(u, dn, uu));
                (side != Side::None).then_some((i, side))
            })
        })
        .collect()
}

/// Mean colours of the non-edge pixels near `i` whose depth is that of the near side and of
/// the far side of the jump from `d_far` to `d_near` (within `1 / EDGE_RATIO` of the jump; a
/// third surface counts for neither). A side with only edge pixels (an object two or three
/// pixels thin, all of it edge) takes its purest one, the farthest in colour from the other
/// side's mean; `None` when a side has no pixel at all, or neither has a non-edge one.
fn side_colours(ctx: &Window, i: usize, d_near: f32, d_far: f32) -> Option<([f32; 3], [f32; 3])> {
    let tol = (d_near - d_far) / EDGE_RATIO;
    let (x, y) = (i % ctx.w, i / ctx.w);
    let (mut sums, mut counts) = ([[0.0f32; 3]; 2], [0usize; 2]);
    let mut edge_pixels: [Vec<usize>; 2] = [Vec::new(), Vec::new()];
    let rgb = |q: usize| [0, 1, 2].map(|k| ctx.image.channel(k)[q]);
    for yy in y.saturating_sub(WINDOW_PX)..(y + WINDOW_PX + 1).min(ctx.h) {
        for xx in x.saturating_sub(WINDOW_PX)..(x + WINDOW_PX + 1).min(ctx.w) {
            let q = yy * ctx.w + xx;
            let s = if (ctx.d[q] - d_near).abs() <= tol {
                0
            } else if (ctx.d[q] - d_far).abs() <= tol {
                1
            } else {
                continue;
            };
            if ctx.edge[q] {
                edge_pixels[s].push(q);
                continue;
            }
            counts[s] += 1;
            for (v, c) in sums[s].iter_mut().zip(rgb(q)) {
                *v += c;
            }
        }
    }
    let mean = |s: usize| sums[s].map(|v| v / counts[s] as f32);
    let purest = |s: usize, other: [f32; 3]| {
        edge_pixels[s]
            .iter()
            .map(|&q| rgb(q))
            .filter(|c| c.iter().all(|v| v.is_finite()))
            .max_by(|a, b| {
                let (da, db) = (sub(*a, other), sub(*b, other));
                dot(da, da).total_cmp(&dot(db, db))
            })
    };
    match counts {
        [0, 0] => None,
        [0, _] => Some((purest(0, mean(1))?, mean(1))),
        [_, 0] => Some((mean(0), purest(1, mean(0))?)),
        _ => Some((mean(0), mean(1))),
    }
}

/// The largest `s` in `[0, 1]` with `c - s part >= 0` in every channel.
fn fits(c: [f32; 3], part: [f32; 3]) -> f32 {
    (0..3)
        .filter(|&k| part[k] > 0.0)
        .map(|k| (c[k] / part[k]).max(0.0))
        .fold(1.0, f32::min)
}

fn sub(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn dot(a: [f32; 3], b: [f32; 3]) -> f32 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

#[cfg(test)]
mod tests {
    use super::*;

    const NEAR: [f32; 3] = [0.05, 0.1, 0.2];
    const FAR: [f32; 3] = [0.6, 0.5, 0.4];
    const PLANES: [f64; 2] = [0.5, 2.0];

    /// A `w x 5` image: columns `< edge` far (0.5 D), `>= edge` near (2 D); column `mixed`
    /// (if any) mixes `a` of the near colour into the far one and has the depth `mixed_d`.
    fn edge_image(
        w: usize,
        edge: usize,
        mixed: Option<(usize, f32, f32)>,
    ) -> (LinearImage, DepthMap) {
        let h = 5;
        let mut ch: [Vec<f32>; 3] = std::array::from_fn(|_| vec![0.0; w * h]);
        let mut d = vec![0.0f32; w * h];
        for i in 0..w * h {
            let (c, di) = match mixed {
                Some((m, a, md)) if m == i % w => {
                    ([0, 1, 2].map(|k| a * NEAR[k] + (1.0 - a) * FAR[k]), md)
                }
                _ if i % w >= edge => (NEAR, 2.0),
                _ => (FAR, 0.5),
            };
            for k in 0..3 {
                ch[k][i] = c[k];
            }
            d[i] = di;
        }
        (
            LinearImage::new(w, h, 1.0, ch).unwrap(),
            DepthMap::from_diopters(w, h, d).unwrap(),
        )
    }

    fn image(w: usize, h: usize, f: impl Fn(usize, usize) -> f32) -> LinearImage {
        let ch = std::array::from_fn(|k| (0..w * h).map(|i| f(i, k)).collect());
        LinearImage::new(w, h, 1.0, ch).unwrap()
    }

    #[test]
    fn a_mixed_edge_pixel_is_split_into_its_two_surfaces_conserving_its_colour() {
        for (a, depth_of_mixed) in [(0.3, 0.5), (0.7, 0.5), (0.3, 2.0), (0.8, 2.0)] {
            let (img, depth) = edge_image(12, 6, Some((6, a, depth_of_mixed)));
            let s = EdgeSplit::new(&img, &depth, &PLANES, 0.1);
            assert_eq!(s.near(1).len(), 5, "one near part per row");
            assert_eq!(s.far(0).len(), 5, "one far part per row");
            for (n, f) in s.near(1).iter().zip(s.far(0)) {
                assert_eq!(n.place.index, f.place.index);
                assert_eq!(n.place.index % 12, 6);
                assert!((n.alpha - a).abs() < 1e-5, "alpha {} for {a}", n.alpha);
                for k in 0..3 {
                    let mixed = img.channel(k)[n.place.index];
                    assert!(
                        (n.alpha * n.colour[k] + (1.0 - n.alpha) * f.colour[k] - mixed).abs()
                            < 1e-6
                    );
                    assert!((n.colour[k] - NEAR[k]).abs() < 1e-5);
                    assert!((f.colour[k] - FAR[k]).abs() < 1e-5);
                }
            }
            let mut assign = Assignment::new(&depth, &PLANES);
            s.patch(&mut assign);
            assert!(
                (0..5).all(|y| assign.plane[y * 12 + 6] == 0),
                "far part in layer 0"
            );
        }
    }

    #[test]
    fn a_sharp_edge_is_left_as_it_is() {
        let (img, depth) = edge_image(12, 6, None);
        assert!(EdgeSplit::new(&img, &depth, &PLANES, 0.1).is_empty());
    }

    #[test]
    fn a_steep_continuous_slope_is_not_an_edge() {
        // Depth rising 0.3 D per column, colour changing along it: every step is alike.
        let (w, h) = (16, 3);
        let d: Vec<f32> = (0..w * h).map(|i| 0.3 * (i % w) as f32).collect();
        let img = image(w, h, |i, k| {
            (i % w) as f32 / w as f32 * (k as f32 + 1.0) / 3.0
        });
        let depth = DepthMap::from_diopters(w, h, d).unwrap();
        let planes: Vec<f64> = (0..16).map(|k| 0.3 * k as f64).collect();
        assert!(EdgeSplit::new(&img, &depth, &planes, 0.1).is_empty());
    }

    #[test]
    fn an_edge_between_alike_colours_is_left_whole() {
        let (w, h) = (10, 3);
        let d: Vec<f32> = (0..w * h)
            .map(|i| if i % w < 5 { 0.5 } else { 2.0 })
            .collect();
        let img = image(w, h, |i, _| if i % w < 5 { 0.5 } else { 0.505 });
        let depth = DepthMap::from_diopters(w, h, d).unwrap();
        assert!(EdgeSplit::new(&img, &depth, &PLANES, 0.1).is_empty());
    }

    #[test]
    fn a_pixel_of_the_near_colour_at_the_far_depth_moves_to_the_near_surface() {
        // The depth map is one pixel off from the colours: column 6 is near-coloured.
        let (img, depth) = edge_image(12, 7, Some((6, 1.0, 0.5)));
        let s = EdgeSplit::new(&img, &depth, &PLANES, 0.1);
        let p = s
            .near(1)
            .iter()
            .find(|p| p.place.index == 6)
            .expect("row 0, column 6");
        assert_eq!(p.alpha, 1.0);
    }

    #[test]
    fn parts_that_would_share_a_layer_are_not_split() {
        // Regression: with planes wider apart than the jump, the near part landed in the far
        // part's layer and replaced it there, losing the far share of the pixel's colour.
        let (img, depth) = edge_image(12, 6, Some((6, 0.3, 0.5)));
        assert!(EdgeSplit::new(&img, &depth, &[0.0, 3.0], 0.1).is_empty());
    }

    #[test]
    fn a_third_surface_in_the_window_counts_for_neither_side() {
        // Row 0 is a floor at 1.2 D of another colour, beside the bar edge of rows 1 to 4:
        // the estimates come from the bar and the wall only, so the split stays exact.
        let (w, h) = (12, 5);
        let (img0, depth0) = edge_image(w, 6, Some((6, 0.4, 0.5)));
        let floor = [0.9f32, 0.9, 0.1];
        let img = image(
            w,
            h,
            |i, k| if i < w { floor[k] } else { img0.channel(k)[i] },
        );
        let d: Vec<f32> = (0..w * h)
            .map(|i| if i < w { 1.2 } else { depth0.diopters()[i] })
            .collect();
        let depth = DepthMap::from_diopters(w, h, d).unwrap();
        let s = EdgeSplit::new(&img, &depth, &[0.5, 1.2, 2.0], 0.1);
        let p = s
            .near(2)
            .iter()
            .find(|p| p.place.index == 2 * w + 6)
            .expect("row 2, column 6");
        assert!((p.alpha - 0.4).abs() < 1e-5, "{}", p.alpha);
    }

    #[test]
    fn non_finite_and_negative_colours_are_left_whole() {
        let (img, depth) = edge_image(12, 6, Some((6, 0.3, 0.5)));
        let mut ch = img.channels().clone();
        ch[0][6] = f32::NAN;
        ch[1][12 + 6] = -0.1;
        ch[2][2 * 12 + 4] = f32::INFINITY;
        let img = LinearImage::new(12, 5, 1.0, ch).unwrap();
        let s = EdgeSplit::new(&img, &depth, &PLANES, 0.1);
        for p in s.near(1) {
            assert!(p.colour.iter().all(|v| v.is_finite() && *v >= 0.0));
            assert!(p.alpha.is_finite());
            assert!(![6, 18].contains(&p.place.index));
        }
    }
}
