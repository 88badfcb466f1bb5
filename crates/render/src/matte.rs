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
//! 2. The two surface colours: the mean colour of the pixels within [`WINDOW_PX`] that lie on
//!    the near side (dioptric distance above the midpoint of the jump) and on the far side,
//!    leaving out edge pixels, which may be mixed themselves.
//! 3. The mix: `a` is the projection of `c - c_far` onto `c_near - c_far`, clamped to
//!    `[0, 1]`; pixels whose two colours differ by less than [`MIN_CONTRAST`] are left whole
//!    (their mix cannot be told, nor does it matter).
//! 4. The split, conserving the pixel's colour exactly (`a c_near' + (1 - a) c_far' = c`): the
//!    far part (opacity 1, at the far depth) keeps the pixel's place in the far layer; the near
//!    part (opacity `a`, at the near depth) joins the near layer, composited over it. The side
//!    with the larger share takes the remainder of the colour, the other its estimate, so no
//!    colour is divided by a small share. A pixel that is all one surface (`a` within
//!    [`WHOLE_EPS`] of 0 or 1) moves whole to that surface's depth: a depth map off by a pixel
//!    from the colours is so put right.

use crate::image::{DepthMap, LinearImage};
use crate::RenderError;

/// How much larger a jump must be than the steps beside it to count as an edge.
pub const EDGE_RATIO: f32 = 4.0;
/// Half-width in pixels of the window from which the two surface colours are estimated.
pub const WINDOW_PX: usize = 2;
/// Smallest difference (linear RGB distance) between the two surface colours for a split.
pub const MIN_CONTRAST: f32 = 0.02;
/// A share within this of 0 or 1 moves the pixel whole.
pub const WHOLE_EPS: f32 = 1e-3;

/// The near part of a split pixel.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NearPart {
    /// Row-major pixel index.
    pub index: usize,
    /// Dioptric distance of the near surface (1/m).
    pub diopters: f32,
    /// Opacity of the near surface in the pixel.
    pub alpha: f32,
    /// Its colour (linear RGB, not premultiplied).
    pub colour: [f32; 3],
}

/// An image and depth map with their edge pixels split.
#[derive(Debug, Clone)]
pub struct Split {
    /// The image with each split pixel's far-part colour (others unchanged).
    pub image: LinearImage,
    /// The depth with each split pixel at its far surface's depth (others unchanged).
    pub depth: DepthMap,
    /// The near parts, in pixel order.
    pub near: Vec<NearPart>,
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

/// Finds the edges of `depth` (jumps of at least `min_jump_d` diopters) and splits their
/// pixels; `None` when no pixel changes.
pub fn split_edges(
    image: &LinearImage,
    depth: &DepthMap,
    min_jump_d: f32,
) -> Result<Option<Split>, RenderError> {
    let (w, h) = (image.width(), image.height());
    let d = depth.diopters();
    let sides = edge_sides(w, h, d, min_jump_d);
    let edge: Vec<bool> = sides.iter().map(|s| *s != Side::None).collect();
    let rgb = |i: usize| [0, 1, 2].map(|c| image.channel(c)[i]);
    let mut far_colour: Vec<(usize, [f32; 3], f32)> = Vec::new();
    let mut near = Vec::new();
    for (i, side) in sides.iter().enumerate() {
        let (d_near, d_far) = match *side {
            Side::Far(other) => (other, d[i]),
            Side::Near(other) => (d[i], other),
            Side::None | Side::Both => continue,
        };
        let Some((c_near, c_far)) = side_colours(w, h, i, d, &edge, d_near, d_far, image) else {
            continue;
        };
        let c = rgb(i);
        let diff = sub(c_near, c_far);
        let contrast2 = dot(diff, diff);
        if contrast2 < MIN_CONTRAST * MIN_CONTRAST {
            continue;
        }
        let a = (dot(sub(c, c_far), diff) / contrast2).clamp(0.0, 1.0);
        if a <= WHOLE_EPS {
            if matches!(side, Side::Near(_)) {
                far_colour.push((i, c, d_far));
            }
        } else if a >= 1.0 - WHOLE_EPS {
            if matches!(side, Side::Far(_)) {
                // The far layer keeps an opaque pixel that the near one covers entirely; its
                // colour is what the far surface would show there.
                far_colour.push((i, c_far, d_far));
                near.push(NearPart {
                    index: i,
                    diopters: d_near,
                    alpha: 1.0,
                    colour: c,
                });
            }
        } else {
            // The share is narrowed where the remainder would need negative light.
            let (a, cn, cf) = if a >= 0.5 {
                let a = a.max(1.0 - fits(c, c_far));
                let rest = [0, 1, 2].map(|k| ((c[k] - (1.0 - a) * c_far[k]) / a).max(0.0));
                (a, rest, c_far)
            } else {
                let a = a.min(fits(c, c_near));
                let rest = [0, 1, 2].map(|k| ((c[k] - a * c_near[k]) / (1.0 - a)).max(0.0));
                (a, c_near, rest)
            };
            if a <= WHOLE_EPS {
                continue;
            }
            far_colour.push((i, cf, d_far));
            near.push(NearPart {
                index: i,
                diopters: d_near,
                alpha: a,
                colour: cn,
            });
        }
    }
    if far_colour.is_empty() && near.is_empty() {
        return Ok(None);
    }
    let mut channels = image.channels().clone();
    let mut diopters = d.to_vec();
    for (i, c, df) in far_colour {
        for k in 0..3 {
            channels[k][i] = c[k];
        }
        diopters[i] = df;
    }
    Ok(Some(Split {
        image: LinearImage::new(w, h, image.arcmin_per_px(), channels)?,
        depth: DepthMap::from_diopters(w, h, diopters)?,
        near,
    }))
}

/// The side of a depth edge each pixel is on (see the module documentation, step 1).
fn edge_sides(w: usize, h: usize, d: &[f32], min_jump_d: f32) -> Vec<Side> {
    let mut sides = vec![Side::None; w * h];
    let mut mark = |i: usize, s: Side| {
        sides[i] = match (sides[i], s) {
            (Side::None, s) => s,
            (Side::Far(a), Side::Far(b)) => Side::Far(a.max(b)),
            (Side::Near(a), Side::Near(b)) => Side::Near(a.min(b)),
            _ => Side::Both,
        };
    };
    // Pairs (i, j = i + step) along rows and columns; `before` is i - step, `after` j + step.
    let pair = |i: usize, j: usize, before: Option<usize>, after: Option<usize>| -> bool {
        let jump = (d[j] - d[i]).abs();
        if jump < min_jump_d {
            return false;
        }
        let beside = |a: usize, b: usize| (d[a] - d[b]).abs() * EDGE_RATIO < jump;
        before.is_none_or(|b| beside(b, i)) && after.is_none_or(|a| beside(j, a))
    };
    for y in 0..h {
        for x in 0..w {
            let i = y * w + x;
            let mut consider = |j: usize, before: Option<usize>, after: Option<usize>| {
                if pair(i, j, before, after) {
                    let (far, near) = if d[i] < d[j] { (i, j) } else { (j, i) };
                    mark(far, Side::Far(d[near]));
                    mark(near, Side::Near(d[far]));
                }
            };
            if x + 1 < w {
                consider(
                    i + 1,
                    x.checked_sub(1).map(|_| i - 1),
                    (x + 2 < w).then(|| i + 2),
                );
            }
            if y + 1 < h {
                consider(
                    i + w,
                    y.checked_sub(1).map(|_| i - w),
                    (y + 2 < h).then(|| i + 2 * w),
                );
            }
        }
    }
    sides
}

/// Mean colours of the non-edge pixels near `i` on the near and the far side of the jump
/// between `d_near` and `d_far`; `None` when a side has none.
#[allow(clippy::too_many_arguments)]
fn side_colours(
    w: usize,
    h: usize,
    i: usize,
    d: &[f32],
    edge: &[bool],
    d_near: f32,
    d_far: f32,
    image: &LinearImage,
) -> Option<([f32; 3], [f32; 3])> {
    let mid = 0.5 * (d_near + d_far);
    let (x, y) = (i % w, i / w);
    let (mut sums, mut counts) = ([[0.0f32; 3]; 2], [0usize; 2]);
    for yy in y.saturating_sub(WINDOW_PX)..(y + WINDOW_PX + 1).min(h) {
        for xx in x.saturating_sub(WINDOW_PX)..(x + WINDOW_PX + 1).min(w) {
            let q = yy * w + xx;
            if edge[q] {
                continue;
            }
            let s = usize::from(d[q] < mid);
            counts[s] += 1;
            for (k, v) in sums[s].iter_mut().enumerate() {
                *v += image.channel(k)[q];
            }
        }
    }
    if counts.contains(&0) {
        return None;
    }
    let mean = |s: usize| sums[s].map(|v| v / counts[s] as f32);
    Some((mean(0), mean(1)))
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

    /// A `w x 5` image: columns `< edge` far (0.5 D), `>= edge` near (2 D); column `mixed`
    /// (if any) mixes `a` of the near colour into the far one and keeps the depth `mixed_d`.
    fn edge_image(
        w: usize,
        edge: usize,
        mixed: Option<(usize, f32, f32)>,
    ) -> (LinearImage, DepthMap) {
        let h = 5;
        let mut ch: [Vec<f32>; 3] = std::array::from_fn(|_| vec![0.0; w * h]);
        let mut d = vec![0.0f32; w * h];
        for y in 0..h {
            for x in 0..w {
                let i = y * w + x;
                let (c, di) = match mixed {
                    Some((m, a, md)) if m == x => {
                        ([0, 1, 2].map(|k| a * NEAR[k] + (1.0 - a) * FAR[k]), md)
                    }
                    _ if x >= edge => (NEAR, 2.0),
                    _ => (FAR, 0.5),
                };
                for k in 0..3 {
                    ch[k][i] = c[k];
                }
                d[i] = di;
            }
        }
        (
            LinearImage::new(w, h, 1.0, ch).unwrap(),
            DepthMap::from_diopters(w, h, d).unwrap(),
        )
    }

    #[test]
    fn a_mixed_edge_pixel_is_split_into_its_two_surfaces_conserving_its_colour() {
        for (a, depth_of_mixed) in [(0.3, 0.5), (0.7, 0.5), (0.3, 2.0), (0.8, 2.0)] {
            let (img, depth) = edge_image(12, 6, Some((6, a, depth_of_mixed)));
            let s = split_edges(&img, &depth, 0.1).unwrap().expect("a split");
            let parts: Vec<&NearPart> = s.near.iter().filter(|p| p.index % 12 == 6).collect();
            assert_eq!(parts.len(), 5, "one near part per row");
            for p in parts {
                assert!((p.alpha - a).abs() < 1e-5, "alpha {} for {a}", p.alpha);
                assert_eq!(p.diopters, 2.0);
                assert_eq!(
                    s.depth.diopters()[p.index],
                    0.5,
                    "far part at the far depth"
                );
                for k in 0..3 {
                    let far = s.image.channel(k)[p.index];
                    let mixed = img.channel(k)[p.index];
                    assert!((p.alpha * p.colour[k] + (1.0 - p.alpha) * far - mixed).abs() < 1e-6);
                    assert!((p.colour[k] - NEAR[k]).abs() < 1e-5 && (far - FAR[k]).abs() < 1e-5);
                }
            }
        }
    }

    #[test]
    fn a_sharp_edge_is_left_as_it_is() {
        let (img, depth) = edge_image(12, 6, None);
        assert!(split_edges(&img, &depth, 0.1).unwrap().is_none());
    }

    #[test]
    fn a_steep_continuous_slope_is_not_an_edge() {
        // Depth rising 0.3 D per column, colour changing along it: every step is alike.
        let (w, h) = (16, 3);
        let d: Vec<f32> = (0..w * h).map(|i| 0.3 * (i % w) as f32).collect();
        let ch = std::array::from_fn(|k| {
            (0..w * h)
                .map(|i| ((i % w) as f32 / w as f32) * (k as f32 + 1.0) / 3.0)
                .collect()
        });
        let img = LinearImage::new(w, h, 1.0, ch).unwrap();
        let depth = DepthMap::from_diopters(w, h, d).unwrap();
        assert!(split_edges(&img, &depth, 0.1).unwrap().is_none());
    }

    #[test]
    fn an_edge_between_alike_colours_is_left_whole() {
        let (w, h) = (10, 3);
        let d: Vec<f32> = (0..w * h)
            .map(|i| if i % w < 5 { 0.5 } else { 2.0 })
            .collect();
        let ch = std::array::from_fn(|_| {
            (0..w * h)
                .map(|i| if i % w < 5 { 0.5 } else { 0.505 })
                .collect()
        });
        let img = LinearImage::new(w, h, 1.0, ch).unwrap();
        let depth = DepthMap::from_diopters(w, h, d).unwrap();
        assert!(split_edges(&img, &depth, 0.1).unwrap().is_none());
    }

    #[test]
    fn a_pixel_of_the_near_colour_at_the_far_depth_moves_to_the_near_surface() {
        // The depth map is one pixel off from the colours: column 6 is near-coloured.
        let (img, depth) = edge_image(12, 7, Some((6, 1.0, 0.5)));
        let s = split_edges(&img, &depth, 0.1).unwrap().expect("a split");
        let p = s
            .near
            .iter()
            .find(|p| p.index == 6)
            .expect("row 0, column 6");
        assert_eq!((p.alpha, p.diopters), (1.0, 2.0));
    }
}
