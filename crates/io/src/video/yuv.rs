//! Linear RGB to and from 8-bit Y'CbCr 4:2:0 (written with the BT.709 matrix in limited
//! ("TV") range; read with the matrix and range the stream declares), and the frame rate as a
//! fraction.
//!
//! The encoder and [`super::Mp4Reader`] both go through here, so that a video vsi writes
//! reads back with the colours it was given. The chroma of each 2 x 2 block is the mean of its
//! four pixels (centre-sited); reading interpolates it bilinearly from the same centres.

use rayon::prelude::*;

use crate::tonemap::DisplayMap;

/// BT.709 luma weight of red.
const KR: f32 = 0.2126;
/// BT.709 luma weight of blue.
const KB: f32 = 0.0722;
/// BT.709 luma weight of green.
const KG: f32 = 1.0 - KR - KB;
/// Limited range: Y' = 0 is code 16 ...
const Y_BLACK: f32 = 16.0;
/// ... and Y' = 1 is code 235, 219 codes above.
const Y_SPAN: f32 = 219.0;
/// Cb = Cr = 0 is code 128 ...
const C_ZERO: f32 = 128.0;
/// ... and Pb, Pr of +-0.5 are 128 +- 112.
const C_SPAN: f32 = 224.0;
/// Largest 8-bit code.
const CODE_MAX: f32 = u8::MAX as f32;

/// An I420 picture: full-size Y, quarter-size U (Cb) and V (Cr), rows without padding.
pub(crate) struct Yuv420 {
    /// Coded width and height (even).
    pub width: usize,
    pub height: usize,
    pub y: Vec<u8>,
    pub u: Vec<u8>,
    pub v: Vec<u8>,
}

impl openh264::formats::YUVSource for Yuv420 {
    fn dimensions(&self) -> (usize, usize) {
        (self.width, self.height)
    }
    fn strides(&self) -> (usize, usize, usize) {
        (self.width, self.width / 2, self.width / 2)
    }
    fn y(&self) -> &[u8] {
        &self.y
    }
    fn u(&self) -> &[u8] {
        &self.u
    }
    fn v(&self) -> &[u8] {
        &self.v
    }
}

fn code(v: f32) -> u8 {
    // `as` saturates, and a NaN (not possible from the clamped inputs) would give 0.
    v.round().clamp(0.0, CODE_MAX) as u8
}

/// Converts planar linear RGB (`width` x `height`) to I420 of the even size `padded`,
/// repeating the last column and row into the padding; each value is mapped to the display by
/// `display` before it is sRGB-encoded.
pub(crate) fn rgb_to_yuv420(
    width: usize,
    height: usize,
    channels: &[Vec<f32>; 3],
    padded: (usize, usize),
    display: &DisplayMap,
) -> Yuv420 {
    let (pw, ph) = padded;
    let curve = display.curve();
    // sRGB-encoded R'G'B' of the padded picture, one row at a time in parallel: the transfer
    // function's powf is most of the cost.
    let mut encoded = vec![[0.0f32; 3]; pw * ph];
    encoded
        .par_chunks_mut(pw)
        .enumerate()
        .for_each(|(row, out)| {
            let src_row = row.min(height - 1) * width;
            for (col, px) in out.iter_mut().enumerate() {
                let i = src_row + col.min(width - 1);
                *px = [0, 1, 2].map(|c| curve.srgb(channels[c][i]));
            }
        });
    let mut y = vec![0u8; pw * ph];
    y.par_chunks_mut(pw).enumerate().for_each(|(row, out)| {
        for (col, luma) in out.iter_mut().enumerate() {
            let [r, g, b] = encoded[row * pw + col];
            *luma = code(Y_BLACK + Y_SPAN * (KR * r + KG * g + KB * b));
        }
    });
    let (cw, ch) = (pw / 2, ph / 2);
    let mut u = vec![0u8; cw * ch];
    let mut v = vec![0u8; cw * ch];
    u.par_chunks_mut(cw)
        .zip(v.par_chunks_mut(cw))
        .enumerate()
        .for_each(|(crow, (u_out, v_out))| {
            for ccol in 0..cw {
                let mut sum = [0.0f32; 3];
                for (dy, dx) in [(0, 0), (0, 1), (1, 0), (1, 1)] {
                    let px = encoded[(2 * crow + dy) * pw + 2 * ccol + dx];
                    for c in 0..3 {
                        sum[c] += px[c];
                    }
                }
                let [r, g, b] = sum.map(|s| s / 4.0);
                let luma = KR * r + KG * g + KB * b;
                u_out[ccol] = code(C_ZERO + C_SPAN * (b - luma) / (2.0 * (1.0 - KB)));
                v_out[ccol] = code(C_ZERO + C_SPAN * (r - luma) / (2.0 * (1.0 - KR)));
            }
        });
    Yuv420 {
        width: pw,
        height: ph,
        y,
        u,
        v,
    }
}

/// Planes of a decoded I420 picture, as the decoder hands them over (rows `stride` apart).
pub(crate) struct YuvPlanes<'a> {
    pub y: &'a [u8],
    pub u: &'a [u8],
    pub v: &'a [u8],
    pub y_stride: usize,
    pub c_stride: usize,
    /// Coded size.
    pub width: usize,
    pub height: usize,
}

/// Converts the top-left `width` x `height` of a decoded picture to planar linear RGB, each
/// channel rounded to its 8-bit sRGB code and decoded by `lut` (as `read_image` decodes an
/// 8-bit PNG). Errors (as text) if the planes are shorter than their size says.
pub(crate) fn yuv420_to_rgb(
    p: &YuvPlanes,
    width: usize,
    height: usize,
    lut: &[f32],
    signal: &super::sps::Signal,
) -> Result<[Vec<f32>; 3], String> {
    let (kr, kb) = (signal.kr, signal.kb);
    let kg = 1.0 - kr - kb;
    // Full range spans every code (H.273): Y' = code / 255, Pb = (code - 128) / 255.
    let (y_black, y_span, c_span) = if signal.full_range {
        (0.0, CODE_MAX, CODE_MAX)
    } else {
        (Y_BLACK, Y_SPAN, C_SPAN)
    };
    let (cw, ch) = (p.width.div_ceil(2), p.height.div_ceil(2));
    let plane_ok = |len: usize, stride: usize, w: usize, h: usize| {
        stride >= w && h.checked_sub(1).is_none_or(|rows| rows * stride + w <= len)
    };
    if width > p.width
        || height > p.height
        || !plane_ok(p.y.len(), p.y_stride, p.width, p.height)
        || !plane_ok(p.u.len(), p.c_stride, cw, ch)
        || !plane_ok(p.v.len(), p.c_stride, cw, ch)
    {
        return Err(format!(
            "the decoder gave a {} x {} picture whose planes do not hold a {width} x {height} frame",
            p.width, p.height
        ));
    }
    let n = width * height;
    let mut rgb = vec![[0.0f32; 3]; n];
    rgb.par_chunks_mut(width)
        .enumerate()
        .for_each(|(row, out)| {
            // Chroma centres sit between pixel rows/columns 2k and 2k+1: position k + 0.5 in
            // pixels is k in chroma samples, so pixel x is chroma (x - 0.5) / 2.
            let (r0, r1, fr) = chroma_taps(row, ch);
            for (col, px) in out.iter_mut().enumerate() {
                let (c0, c1, fc) = chroma_taps(col, cw);
                let bilinear = |plane: &[u8]| {
                    let at = |r: usize, c: usize| plane[r * p.c_stride + c] as f32;
                    let top = at(r0, c0) * (1.0 - fc) + at(r0, c1) * fc;
                    let bottom = at(r1, c0) * (1.0 - fc) + at(r1, c1) * fc;
                    top * (1.0 - fr) + bottom * fr
                };
                let luma = (p.y[row * p.y_stride + col] as f32 - y_black) / y_span;
                let pb = (bilinear(p.u) - C_ZERO) / c_span;
                let pr = (bilinear(p.v) - C_ZERO) / c_span;
                let r = luma + 2.0 * (1.0 - kr) * pr;
                let b = luma + 2.0 * (1.0 - kb) * pb;
                let g = (luma - kr * r - kb * b) / kg;
                *px = [r, g, b].map(|e| lut[code(e.clamp(0.0, 1.0) * CODE_MAX) as usize]);
            }
        });
    Ok(std::array::from_fn(|c| {
        let mut plane = Vec::with_capacity(n);
        rgb.par_iter().map(|px| px[c]).collect_into_vec(&mut plane);
        plane
    }))
}

/// The two chroma samples pixel `x` interpolates between, and the weight of the second,
/// clamped at the edges of `len` samples.
fn chroma_taps(x: usize, len: usize) -> (usize, usize, f32) {
    let pos = (x as f32 - 0.5) / 2.0;
    if pos <= 0.0 {
        return (0, 0, 0.0);
    }
    let first = (pos.floor() as usize).min(len - 1);
    let second = (first + 1).min(len - 1);
    (first, second, pos - pos.floor())
}

/// Largest numerator and denominator of a frame rate: APNG stores its frame delay as two
/// `u16`s.
pub(crate) const RATE_TERM_MAX: u32 = u16::MAX as u32;

/// How close a rate must be to an NTSC rate `k * 1000 / 1001` (29.97, 23.976, 59.94 as typed)
/// to be taken as that exact fraction rather than as the decimal written.
const NTSC_TOLERANCE: f64 = 0.005;

/// The NTSC rates are whole rates times this.
const NTSC_NUM: u64 = 1000;
/// See [`NTSC_NUM`].
const NTSC_DEN: u64 = 1001;

/// A frame rate as `(frames, seconds)`, both at most [`RATE_TERM_MAX`]: whole rates exactly,
/// rates near `k * 1000/1001` as that (so `29.97` is NTSC's 30000/1001), others the closest
/// fraction (continued fractions). `fps` must be positive and finite.
pub(crate) fn rate_fraction(fps: f64) -> (u32, u32) {
    let whole = fps.round();
    if (fps - whole).abs() < 1e-9 && whole >= 1.0 && whole <= RATE_TERM_MAX as f64 {
        return (whole as u32, 1);
    }
    let k = (fps * NTSC_DEN as f64 / NTSC_NUM as f64).round();
    let ntsc = k * NTSC_NUM as f64 / NTSC_DEN as f64;
    if k >= 1.0
        && (fps - ntsc).abs() < NTSC_TOLERANCE
        && k * (NTSC_NUM as f64) <= RATE_TERM_MAX as f64
    {
        return ((k as u64 * NTSC_NUM) as u32, NTSC_DEN as u32);
    }
    // Continued fraction convergents p/q of fps, the last with both terms in range.
    let (mut p0, mut q0, mut p1, mut q1) = (0u64, 1u64, 1u64, 0u64);
    let mut x = fps;
    let mut best = (1u64, 1u64);
    for _ in 0..64 {
        let a = x.floor();
        if a > RATE_TERM_MAX as f64 {
            break;
        }
        let a = a as u64;
        let (p2, q2) = (a * p1 + p0, a * q1 + q0);
        if p2 > RATE_TERM_MAX as u64 || q2 > RATE_TERM_MAX as u64 {
            break;
        }
        if p2 > 0 {
            best = (p2, q2);
        }
        (p0, q0, p1, q1) = (p1, q1, p2, q2);
        let frac = x - a as f64;
        if frac < 1e-12 {
            break;
        }
        x = 1.0 / frac;
    }
    (best.0 as u32, best.1 as u32)
}
