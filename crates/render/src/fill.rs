//! Filling unknown pixels: pull-push for the hidden parts of layers, nearest-valid for depth
//! holes, and the distance band within which a hidden part is filled.
//!
//! Pull-push (Gortler et al. 1996): average known pixels 2x2 up a pyramid with weights capped
//! at 1, then push back down, blending each pixel's own value with the bilinearly upsampled
//! coarser one by its weight. Known pixels (weight 1) keep their values exactly.
//!
//! All three run once per depth layer over its working region, so they are written for speed
//! (no full-resolution copy in pull-push, row-order passes, a flat queue); the tests check them
//! against the straightforward versions: dilation and nearest fill bit for bit, pull-push
//! to rounding (it upsamples one direction at a time).

/// Fills the pixels whose `weight` is 0 in each of `fields` (`w x h`, row-major) from the
/// known pixels around them; `weight` is 1 where known, 0 where unknown. With no known pixel
/// at all the fields are left as they are.
pub fn pull_push(w: usize, h: usize, fields: &mut [&mut [f32]], weight: &[f32]) {
    if !weight.iter().any(|&v| v > 0.0) || !weight.iter().any(|&v| v <= 0.0) {
        return;
    }
    let nf = fields.len();
    // Pull: level 1 straight from the fields premultiplied by their weights (level 0), then
    // 2x2 sums up to one pixel, each level's weights capped at 1 (values stay premultiplied).
    let mut levels: Vec<Level> = {
        let fs: Vec<&[f32]> = fields.iter().map(|f| &**f).collect();
        vec![Level::pull(w, h, weight, &fs, true)]
    };
    while levels.last().is_some_and(|l| l.w > 1 || l.h > 1) {
        let fine = levels.last().expect("at least level 1");
        let vals: Vec<&[f32]> = fine.vals.iter().map(Vec::as_slice).collect();
        let next = Level::pull(fine.w, fine.h, &fine.weight, &vals, false);
        levels.push(next);
    }
    // Push: colour (not premultiplied) of each level from coarse to fine; a pixel of weight a
    // keeps its own value and takes (1 - a) of the bilinearly upsampled coarser colour.
    let top = levels.last().expect("top level");
    let mut colour: Vec<Vec<f32>> = top
        .vals
        .iter()
        .map(|v| vec![v[0] / top.weight[0].max(f32::MIN_POSITIVE)])
        .collect();
    for li in (0..levels.len() - 1).rev() {
        let (lv, cw, ch) = (&levels[li], levels[li + 1].w, levels[li + 1].h);
        let mut fine = vec![vec![0.0f32; lv.w * lv.h]; nf];
        let skip_none = |_| false;
        push_rows(lv.w, lv.h, &colour, cw, ch, skip_none, |y, down, xt| {
            let wrow = &lv.weight[y * lv.w..][..lv.w];
            for ((out, own), d) in fine.iter_mut().zip(&lv.vals).zip(down) {
                let out = &mut out[y * lv.w..][..lv.w];
                let own = &own[y * lv.w..][..lv.w];
                for x in 0..lv.w {
                    out[x] = own[x] + (1.0 - wrow[x]) * across(d, xt[x]);
                }
            }
        });
        colour = fine;
    }
    // Level 0: only the unknown pixels change, so only they are computed.
    let (cw, ch) = (levels[0].w, levels[0].h);
    let known_row = |y: usize| weight[y * w..][..w].iter().all(|&a| a > 0.0);
    push_rows(w, h, &colour, cw, ch, known_row, |y, down, xt| {
        let wrow = &weight[y * w..][..w];
        for (field, d) in fields.iter_mut().zip(down) {
            let row = &mut field[y * w..][..w];
            for x in 0..w {
                let a = wrow[x];
                if a <= 0.0 {
                    row[x] = row[x] * a + (1.0 - a) * across(d, xt[x]);
                }
            }
        }
    });
}

/// One level of the pull-push pyramid.
struct Level {
    w: usize,
    h: usize,
    vals: Vec<Vec<f32>>,
    weight: Vec<f32>,
}

impl Level {
    /// The coarser level of a `w x h` level with weights `weight` and values `vals`
    /// (premultiplied by the weights, or multiplied here when `premultiply`): 2x2 sums
    /// ([`sum2x2`]), then weights above 1 scaled to 1.
    fn pull(w: usize, h: usize, weight: &[f32], vals: &[&[f32]], premultiply: bool) -> Level {
        let (cw, ch) = (w.div_ceil(2), h.div_ceil(2));
        let mut cwt = sum2x2(w, h, weight, None);
        let by = premultiply.then_some(weight);
        let mut cvals: Vec<Vec<f32>> = vals.iter().map(|v| sum2x2(w, h, v, by)).collect();
        for (c, wt) in cwt.iter_mut().enumerate() {
            if *wt > 1.0 {
                let keep = 1.0 / *wt;
                for cv in cvals.iter_mut() {
                    cv[c] *= keep;
                }
                *wt = 1.0;
            }
        }
        Level {
            w: cw,
            h: ch,
            vals: cvals,
            weight: cwt,
        }
    }
}

/// 2x2 sums of a `w x h` level `src` (times `by`, when given), each added in the level's row
/// order: `((a00 + a01) + a10) + a11`.
fn sum2x2(w: usize, h: usize, src: &[f32], by: Option<&[f32]>) -> Vec<f32> {
    let (cw, ch) = (w.div_ceil(2), h.div_ceil(2));
    let (pairs, odd) = (w / 2, w % 2 == 1);
    let mut out = vec![0.0f32; cw * ch];
    let mut scratch = vec![0.0f32; if by.is_some() { w } else { 0 }];
    for (cy, o) in out.chunks_mut(cw.max(1)).enumerate() {
        for y in (2 * cy..(2 * cy + 2).min(h)).take(2) {
            let mut line = &src[y * w..][..w];
            if let Some(by) = by {
                let m = &by[y * w..][..w];
                scratch
                    .iter_mut()
                    .zip(line)
                    .zip(m)
                    .for_each(|((s, v), a)| *s = v * a);
                line = &scratch;
            }
            let first = y == 2 * cy;
            for (c, p) in o.iter_mut().zip(line.chunks_exact(2)) {
                *c = if first { p[0] } else { *c + p[0] } + p[1];
            }
            if odd {
                o[pairs] = if first {
                    line[w - 1]
                } else {
                    o[pairs] + line[w - 1]
                };
            }
        }
    }
    out
}

/// For each row `y` of a `w x h` level not skipped: `row(y, down, xt)`, where `down[f]` is
/// `coarse[f]` (`cw x ch`, the next coarser level) interpolated down to the row and `xt` the
/// taps across (see [`across`]): bilinear upsampling, one direction at a time.
fn push_rows(
    w: usize,
    h: usize,
    coarse: &[Vec<f32>],
    cw: usize,
    ch: usize,
    skip: impl Fn(usize) -> bool,
    mut row: impl FnMut(usize, &[Vec<f32>], &[(usize, usize, f32)]),
) {
    let xt: Vec<(usize, usize, f32)> = (0..w)
        .map(|x| bilinear_taps((x as f32 + 0.5) / 2.0 - 0.5, cw))
        .collect();
    let mut down = vec![vec![0.0f32; cw]; coarse.len()];
    for y in (0..h).filter(|&y| !skip(y)) {
        let (y0, y1, fy) = bilinear_taps((y as f32 + 0.5) / 2.0 - 0.5, ch);
        for (d, c) in down.iter_mut().zip(coarse) {
            let (r0, r1) = (&c[y0 * cw..][..cw], &c[y1 * cw..][..cw]);
            for ((o, a), b) in d.iter_mut().zip(r0).zip(r1) {
                *o = a + fy * (b - a);
            }
        }
        row(y, &down, &xt);
    }
}

/// A row interpolated at taps `(x0, x1, fx)`.
#[inline]
fn across(line: &[f32], (x0, x1, fx): (usize, usize, f32)) -> f32 {
    line[x0] + fx * (line[x1] - line[x0])
}

/// The two neighbouring indices and the fraction between them for coordinate `u` on a grid of
/// `n` samples, clamped at the ends.
pub fn bilinear_taps(u: f32, n: usize) -> (usize, usize, f32) {
    let u = u.clamp(0.0, (n - 1) as f32);
    let i0 = u.floor() as usize;
    let i1 = (i0 + 1).min(n - 1);
    (i0, i1, u - i0 as f32)
}

/// Pixels within Chebyshev distance `radius` of a `true` pixel of `mask` (`w x h`).
pub fn dilate(w: usize, h: usize, mask: &[bool], radius: usize) -> Vec<bool> {
    // Within reach along its row, then of such a pixel along its column; the column pass goes
    // row by row (distances from above, then from below) so that it reads memory in order.
    let big = u32::MAX / 2;
    let r = radius.min(big as usize) as u32;
    let mut near = vec![false; w * h];
    let mut dist = vec![big; w];
    for (line, m) in near.chunks_mut(w.max(1)).zip(mask.chunks(w.max(1))) {
        let mut last = big;
        for (d, &on) in dist.iter_mut().zip(m) {
            last = if on { 0 } else { (last + 1).min(big) };
            *d = last;
        }
        let mut last = big;
        for ((d, &on), out) in dist.iter_mut().zip(m).zip(line.iter_mut()).rev() {
            last = if on { 0 } else { (last + 1).min(big) };
            *out = (*d).min(last) <= r;
        }
    }
    let mut out = vec![false; w * h];
    let mut from_above = vec![big; w * h];
    let mut last = vec![big; w];
    for (above, line) in from_above.chunks_mut(w.max(1)).zip(near.chunks(w.max(1))) {
        for ((l, a), &on) in last.iter_mut().zip(above.iter_mut()).zip(line) {
            *l = if on { 0 } else { (*l + 1).min(big) };
            *a = *l;
        }
    }
    last.fill(big);
    for ((o, above), line) in out
        .chunks_mut(w.max(1))
        .zip(from_above.chunks(w.max(1)))
        .zip(near.chunks(w.max(1)))
        .rev()
    {
        for (((o, &a), &on), l) in o.iter_mut().zip(above).zip(line).zip(last.iter_mut()) {
            *l = if on { 0 } else { (*l + 1).min(big) };
            *o = a.min(*l) <= r;
        }
    }
    out
}

/// Fills every pixel where `valid` is false with the value of a nearest valid pixel (by
/// breadth-first search over 8-neighbours, so "nearest" in chessboard distance; ties go to the
/// first reached). Returns the number of pixels filled, or `None` when no pixel is valid.
pub fn fill_nearest(w: usize, h: usize, values: &mut [f32], valid: &[bool]) -> Option<usize> {
    // A border of one pixel that counts as done spares the search its bounds checks.
    let pw = w + 2;
    let mut done = vec![true; pw * (h + 2)];
    let mut vals = vec![0.0f32; pw * (h + 2)];
    let mut queue: Vec<usize> = Vec::with_capacity(w * h);
    for y in 0..h {
        let p0 = (y + 1) * pw + 1;
        done[p0..][..w].copy_from_slice(&valid[y * w..][..w]);
        vals[p0..][..w].copy_from_slice(&values[y * w..][..w]);
        queue.extend((p0..p0 + w).filter(|&p| done[p]));
    }
    if queue.is_empty() {
        return None;
    }
    let seeds = queue.len();
    let pwi = pw as isize;
    let steps = [-pwi, pwi, -1, 1, -pwi - 1, -pwi + 1, pwi - 1, pwi + 1];
    let mut head = 0;
    while head < queue.len() {
        let p = queue[head];
        head += 1;
        let v = vals[p];
        for s in steps {
            let q = p.wrapping_add_signed(s);
            if !done[q] {
                done[q] = true;
                vals[q] = v;
                queue.push(q);
            }
        }
    }
    for y in 0..h {
        values[y * w..][..w].copy_from_slice(&vals[(y + 1) * pw + 1..][..w]);
    }
    Some(queue.len() - seeds)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::VecDeque;

    // The straightforward versions the fast ones are checked against.

    struct RefLevel {
        w: usize,
        h: usize,
        vals: Vec<Vec<f32>>,
        weight: Vec<f32>,
    }

    fn reference_pull_push(w: usize, h: usize, fields: &mut [&mut [f32]], weight: &[f32]) {
        if !weight.iter().any(|&v| v > 0.0) {
            return;
        }
        let nf = fields.len();
        // Level 0: premultiplied values (planar, one Vec per field) and weights.
        let mut levels: Vec<RefLevel> = vec![RefLevel {
            w,
            h,
            vals: fields
                .iter()
                .map(|f| f.iter().zip(weight).map(|(v, a)| v * a).collect())
                .collect(),
            weight: weight.to_vec(),
        }];
        // Pull: 2x2 sums, then weight capped at 1 (values stay premultiplied by the weight).
        while levels.last().is_some_and(|l| l.w > 1 || l.h > 1) {
            let fine = levels.last().expect("at least level 0");
            let (cw, ch) = (fine.w.div_ceil(2), fine.h.div_ceil(2));
            let mut cwt = vec![0.0f32; cw * ch];
            let mut cvals = vec![vec![0.0f32; cw * ch]; nf];
            for y in 0..fine.h {
                let (frow, crow) = (y * fine.w, (y / 2) * cw);
                for x in 0..fine.w {
                    cwt[crow + x / 2] += fine.weight[frow + x];
                }
                for (cv, fv) in cvals.iter_mut().zip(&fine.vals) {
                    for x in 0..fine.w {
                        cv[crow + x / 2] += fv[frow + x];
                    }
                }
            }
            for (c, wt) in cwt.iter_mut().enumerate() {
                if *wt > 1.0 {
                    let keep = 1.0 / *wt;
                    for cv in cvals.iter_mut() {
                        cv[c] *= keep;
                    }
                    *wt = 1.0;
                }
            }
            levels.push(RefLevel {
                w: cw,
                h: ch,
                vals: cvals,
                weight: cwt,
            });
        }
        // Push: colour (not premultiplied) of each level from coarse to fine; a pixel of weight a
        // keeps its own value and takes (1 - a) of the bilinearly upsampled coarser colour.
        let top = levels.last().expect("top level");
        let mut colour: Vec<Vec<f32>> = top
            .vals
            .iter()
            .map(|v| vec![v[0] / top.weight[0].max(f32::MIN_POSITIVE)])
            .collect();
        for li in (0..levels.len() - 1).rev() {
            let (lv, cw, ch) = (&levels[li], levels[li + 1].w, levels[li + 1].h);
            let xt: Vec<(usize, usize, f32)> = (0..lv.w)
                .map(|x| bilinear_taps((x as f32 + 0.5) / 2.0 - 0.5, cw))
                .collect();
            let mut fine = vec![vec![0.0f32; lv.w * lv.h]; nf];
            for y in 0..lv.h {
                let (y0, y1, fy) = bilinear_taps((y as f32 + 0.5) / 2.0 - 0.5, ch);
                let wrow = &lv.weight[y * lv.w..][..lv.w];
                for f in 0..nf {
                    let (r0, r1) = (&colour[f][y0 * cw..][..cw], &colour[f][y1 * cw..][..cw]);
                    let own = &lv.vals[f][y * lv.w..][..lv.w];
                    let out = &mut fine[f][y * lv.w..][..lv.w];
                    for x in 0..lv.w {
                        let (x0, x1, fx) = xt[x];
                        let top = r0[x0] + fx * (r0[x1] - r0[x0]);
                        let bot = r1[x0] + fx * (r1[x1] - r1[x0]);
                        out[x] = own[x] + (1.0 - wrow[x]) * (top + fy * (bot - top));
                    }
                }
            }
            colour = fine;
        }
        for (field, filled) in fields.iter_mut().zip(&colour) {
            for ((v, &a), &c) in field.iter_mut().zip(weight).zip(filled) {
                if a <= 0.0 {
                    *v = c;
                }
            }
        }
    }

    fn reference_dilate(w: usize, h: usize, mask: &[bool], radius: usize) -> Vec<bool> {
        // Distance along rows, then the minimum over the rows within reach.
        let big = usize::MAX / 4;
        let mut row_d = vec![big; w * h];
        for y in 0..h {
            let line = &mut row_d[y * w..][..w];
            let mut last = big;
            for x in 0..w {
                last = if mask[y * w + x] {
                    0
                } else {
                    last.saturating_add(1)
                };
                line[x] = last;
            }
            let mut last = big;
            for x in (0..w).rev() {
                last = if mask[y * w + x] {
                    0
                } else {
                    last.saturating_add(1)
                };
                line[x] = line[x].min(last);
            }
        }
        let near: Vec<bool> = row_d.iter().map(|&d| d <= radius).collect();
        let mut col_d = vec![big; w * h];
        for x in 0..w {
            let mut last = big;
            for y in 0..h {
                last = if near[y * w + x] {
                    0
                } else {
                    last.saturating_add(1)
                };
                col_d[y * w + x] = last;
            }
            let mut last = big;
            for y in (0..h).rev() {
                last = if near[y * w + x] {
                    0
                } else {
                    last.saturating_add(1)
                };
                col_d[y * w + x] = col_d[y * w + x].min(last);
            }
        }
        col_d.iter().map(|&d| d <= radius).collect()
    }

    fn reference_fill_nearest(
        w: usize,
        h: usize,
        values: &mut [f32],
        valid: &[bool],
    ) -> Option<usize> {
        let mut queue: VecDeque<usize> = (0..w * h).filter(|&i| valid[i]).collect();
        if queue.is_empty() {
            return None;
        }
        let mut done = valid.to_vec();
        let mut filled = 0;
        while let Some(i) = queue.pop_front() {
            let (y, x) = ((i / w) as isize, (i % w) as isize);
            for (dy, dx) in [
                (-1, 0),
                (1, 0),
                (0, -1),
                (0, 1),
                (-1, -1),
                (-1, 1),
                (1, -1),
                (1, 1),
            ] {
                let (ny, nx) = (y + dy, x + dx);
                if ny < 0 || nx < 0 || ny >= h as isize || nx >= w as isize {
                    continue;
                }
                let j = ny as usize * w + nx as usize;
                if !done[j] {
                    done[j] = true;
                    values[j] = values[i];
                    filled += 1;
                    queue.push_back(j);
                }
            }
        }
        Some(filled)
    }

    fn pseudo_random(n: usize, seed: u64) -> Vec<f32> {
        let mut s = seed;
        (0..n)
            .map(|_| {
                s = s
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                (s >> 40) as f32 / (1u64 << 24) as f32
            })
            .collect()
    }

    /// Known blobs with holes of all sizes, on odd and even sizes (the pyramid's edge cases).
    fn masks() -> Vec<(usize, usize, Vec<bool>)> {
        let mut out = Vec::new();
        for (i, &(w, h)) in [(1, 1), (1, 7), (9, 1), (2, 2), (17, 12), (33, 29), (64, 40)]
            .iter()
            .enumerate()
        {
            let r = pseudo_random(w * h, 100 + i as u64);
            for thresh in [0.1, 0.5, 0.97] {
                let m: Vec<bool> = (0..w * h)
                    .map(|j| {
                        let (y, x) = (j / w, j % w);
                        // Bands plus noise: large unknown areas and scattered pixels.
                        r[j] < thresh && (x * 3 + y) % 11 < 7
                    })
                    .collect();
                out.push((w, h, m));
            }
        }
        out
    }

    #[test]
    fn pull_push_matches_the_straightforward_version() {
        for (w, h, m) in masks() {
            let weight: Vec<f32> = m.iter().map(|&k| f32::from(u8::from(k))).collect();
            let mut fast: Vec<Vec<f32>> = (0..3).map(|s| pseudo_random(w * h, s)).collect();
            let mut slow = fast.clone();
            {
                let [a, b, c] = &mut fast[..] else {
                    unreachable!()
                };
                pull_push(w, h, &mut [a, b, c], &weight);
            }
            {
                let [a, b, c] = &mut slow[..] else {
                    unreachable!()
                };
                reference_pull_push(w, h, &mut [a, b, c], &weight);
            }
            // Known pixels keep their values exactly; filled ones agree to rounding (the
            // fast version upsamples one direction at a time).
            let before: Vec<Vec<f32>> = (0..3).map(|s| pseudo_random(w * h, s)).collect();
            for ((f, s), b) in fast.iter().zip(&slow).zip(&before) {
                for j in 0..w * h {
                    if m[j] {
                        assert_eq!(f[j], b[j], "{w}x{h} known pixel {j}");
                    }
                    assert!((f[j] - s[j]).abs() < 1e-6, "{w}x{h} {j}: {} {}", f[j], s[j]);
                }
            }
        }
    }

    #[test]
    fn dilation_equals_the_straightforward_version() {
        for (w, h, m) in masks() {
            for radius in [0, 1, 3, 20] {
                assert_eq!(
                    dilate(w, h, &m, radius),
                    reference_dilate(w, h, &m, radius),
                    "{w}x{h} r {radius}"
                );
            }
        }
    }

    #[test]
    fn nearest_fill_equals_the_straightforward_version() {
        for (w, h, m) in masks() {
            let mut fast = pseudo_random(w * h, 5);
            let mut slow = fast.clone();
            let n = fill_nearest(w, h, &mut fast, &m);
            assert_eq!(n, reference_fill_nearest(w, h, &mut slow, &m), "{w}x{h}");
            assert_eq!(fast, slow, "{w}x{h}");
        }
    }

    #[test]
    fn pull_push_keeps_known_pixels_and_fills_a_uniform_hole_exactly() {
        let (w, h) = (13, 9);
        let mut f = vec![0.25f32; w * h];
        let mut wt = vec![1.0f32; w * h];
        for y in 3..7 {
            for x in 4..10 {
                f[y * w + x] = 0.0;
                wt[y * w + x] = 0.0;
            }
        }
        pull_push(w, h, &mut [&mut f], &wt);
        assert!(f.iter().all(|v| (v - 0.25).abs() < 1e-6));
    }

    #[test]
    fn pull_push_fills_between_two_colours_with_values_between_them() {
        let (w, h) = (16, 4);
        let mut f = vec![0.0f32; w * h];
        let mut wt = vec![0.0f32; w * h];
        for y in 0..h {
            f[y * w] = 1.0;
            wt[y * w] = 1.0;
            f[y * w + w - 1] = 3.0;
            wt[y * w + w - 1] = 1.0;
        }
        pull_push(w, h, &mut [&mut f], &wt);
        assert_eq!(f[0], 1.0);
        assert_eq!(f[w - 1], 3.0);
        assert!(f.iter().all(|&v| (1.0..=3.0).contains(&v)));
        assert!(f[2] < f[w - 3], "left stays nearer the left colour");
    }

    #[test]
    fn dilation_is_a_square() {
        let (w, h) = (7, 7);
        let mut m = vec![false; w * h];
        m[3 * w + 3] = true;
        let d = dilate(w, h, &m, 2);
        assert_eq!(d.iter().filter(|&&v| v).count(), 25);
        assert!(d[w + 1] && !d[0]);
    }

    #[test]
    fn holes_take_the_nearest_valid_depth() {
        let mut v = vec![1.0, f32::NAN, f32::NAN, f32::NAN, 5.0];
        let valid: Vec<bool> = v.iter().map(|x| !x.is_nan()).collect();
        assert_eq!(fill_nearest(5, 1, &mut v, &valid), Some(3));
        assert_eq!(v[1], 1.0);
        assert_eq!(v[3], 5.0);
        assert!(v[2] == 1.0 || v[2] == 5.0);
        assert_eq!(fill_nearest(1, 1, &mut [0.0], &[false]), None);
    }
}
