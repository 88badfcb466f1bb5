//! Tests of the fills, and the straightforward versions the fast ones are checked against.

use super::*;
use crate::test_support::pseudo_random;
use std::collections::VecDeque;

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

fn reference_fill_nearest(w: usize, h: usize, values: &mut [f32], valid: &[bool]) -> Option<usize> {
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
