//! 2-D convolution of image fields with PSF kernels: FFT for wide kernels, direct for small.
//!
//! Conventions: a field is `w x h` row-major `f32` holding the *extended* input (the caller
//! has already extended the scene beyond the region of interest by the kernel radius `r` on
//! every side). [`Convolver::convolve_valid`] returns the "valid" part, `(w - 2r) x (h - 2r)`:
//! output pixel `(y, x)` is `sum_{u,v} K[r+u][r+v] * in[y + r - u][x + r - v]`, the kernel in
//! image orientation (a PSF: the perceived image of a point). Nothing wraps and nothing is
//! assumed beyond the field, so both methods give the same numbers up to rounding.
//!
//! The FFT method ([`crate::fft`]) pads to 7-smooth lengths, keeps its plans in cached planners, and computes
//! each field's spectrum once however many kernels it is convolved with (three RGB PSFs).
//! [`Convolver::convolve_fields`] adds several convolutions into one output; the FFT method adds
//! their products in the frequency domain, so each output costs one inverse transform however
//! many terms it has (a depth layer blurred by two planes' PSFs).

use std::sync::Mutex;

use rayon::prelude::*;
use realfft::RealFftPlanner;
use rustfft::FftPlanner;

use crate::fft::Plans;

/// Writes row `y` of a field into a buffer, given a scratch buffer it may resize.
pub(crate) type RowFn<'a> = dyn Fn(usize, &mut [f32], &mut Vec<f32>) + Sync + 'a;

/// A field to convolve, `w x h`: its samples, row-major, or a function that writes its row
/// `y` (`w` values) into a buffer, given a scratch buffer it may resize. The FFT method reads
/// a field row by row, so a field given by rows is never held whole.
#[derive(Clone, Copy)]
pub(crate) enum Field<'a> {
    /// The samples, `w x h` row-major (empty for a field no term uses).
    Samples(&'a [f32]),
    /// Row `y` written on demand.
    Rows(&'a RowFn<'a>),
}

impl Field<'_> {
    /// Writes row `y` (`w` values) into `out[..w]`.
    pub(crate) fn row_into(&self, w: usize, y: usize, out: &mut [f32], scratch: &mut Vec<f32>) {
        match self {
            Field::Samples(s) => out[..w].copy_from_slice(&s[y * w..][..w]),
            Field::Rows(f) => f(y, &mut out[..w], scratch),
        }
    }
}

/// A convolution kernel: `(2r+1) x (2r+1)` row-major samples in image orientation, centred on
/// `(r, r)`. Not renormalised: it is used as given.
#[derive(Debug, Clone, PartialEq)]
pub struct Kernel {
    radius: usize,
    data: Vec<f32>,
}

impl Kernel {
    /// A kernel of side `2 * radius + 1` from row-major samples.
    ///
    /// # Panics
    /// If `data` does not hold `(2r+1)^2` samples (a programming error, not input).
    pub fn new(radius: usize, data: Vec<f32>) -> Kernel {
        let s = 2 * radius + 1;
        assert_eq!(
            data.len(),
            s * s,
            "kernel of radius {radius} needs {} samples",
            s * s
        );
        Kernel { radius, data }
    }

    #[cfg(test)]
    /// The identity kernel.
    pub fn delta() -> Kernel {
        Kernel::new(0, vec![1.0])
    }

    /// Radius `r` (the side is `2r + 1`).
    pub fn radius(&self) -> usize {
        self.radius
    }

    /// Side length `2r + 1`.
    pub fn size(&self) -> usize {
        2 * self.radius + 1
    }

    /// Row-major samples.
    pub fn data(&self) -> &[f32] {
        &self.data
    }

    #[cfg(test)]
    /// Sum of the samples.
    pub fn sum(&self) -> f64 {
        self.data.iter().map(|&v| v as f64).sum()
    }

    /// The same kernel zero-padded to a larger radius (or itself when `radius` is not larger).
    pub fn padded(&self, radius: usize) -> Kernel {
        if radius <= self.radius {
            return self.clone();
        }
        let (s, n) = (self.size(), 2 * radius + 1);
        let off = radius - self.radius;
        let mut data = vec![0.0; n * n];
        for row in 0..s {
            data[(row + off) * n + off..][..s].copy_from_slice(&self.data[row * s..][..s]);
        }
        Kernel { radius, data }
    }
}

/// Relative cost of one direct multiply-add against one FFT "sample times log2 length" unit,
/// measured on x86-64 (AVX2) with rustfft 6: direct loops vectorise well, so they win up to
/// kernels of about 11 x 11 for a single job.
const FFT_COST_PER_SAMPLE_LOG2: f64 = 2.0;

/// Smallest 7-smooth number (factors 2, 3, 5, 7 only) that is `>= n`; even when `even` (a
/// real FFT's length).
///
/// `n` comes from image and kernel sides, which the image readers' pixel limit and the PSF
/// size limit keep far below `2^60`; past a length with no 7-smooth successor it saturates at
/// `usize::MAX`, which no allocation then satisfies.
pub fn smooth_len(n: usize, even: bool) -> usize {
    let next = |k: usize| optics::psf::fourier::next_smooth(k).unwrap_or(usize::MAX);
    let mut m = next(n);
    while even && !m.is_multiple_of(2) && m != usize::MAX {
        m = next(m + 1);
    }
    m
}

/// Which convolution algorithm the layered render uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Method {
    /// Pick by a cost model.
    Auto,
    /// Direct summation.
    Direct,
    /// FFT.
    Fft,
}

/// Convolves fields with kernels, keeping FFT plans between calls. Safe to share across
/// threads.
pub struct Convolver {
    real: Mutex<RealFftPlanner<f32>>,
    complex: Mutex<FftPlanner<f32>>,
    method: Method,
}

impl Default for Convolver {
    fn default() -> Self {
        Convolver::new(Method::Auto)
    }
}

impl std::fmt::Debug for Convolver {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Convolver")
            .field("method", &self.method)
            .finish()
    }
}

impl Convolver {
    /// A convolver that uses `method` (normally [`Method::Auto`]).
    pub fn new(method: Method) -> Convolver {
        Convolver {
            real: Mutex::new(RealFftPlanner::new()),
            complex: Mutex::new(FftPlanner::new()),
            method,
        }
    }
    #[cfg(test)]
    /// Convolves `fields` (each `w x h`) with `kernels` (all of one radius `r`) for each
    /// `(field, kernel)` pair in `jobs`, returning one `(w - 2r) x (h - 2r)` output per job.
    ///
    /// # Panics
    /// If the fields are smaller than a kernel, of the wrong length, or the kernels differ in
    /// radius (programming errors).
    pub fn convolve_valid(
        &self,
        w: usize,
        h: usize,
        fields: &[&[f32]],
        kernels: &[&Kernel],
        jobs: &[(usize, usize)],
    ) -> Vec<Vec<f32>> {
        let outputs: Vec<Vec<(usize, usize)>> = jobs.iter().map(|&j| vec![j]).collect();
        self.convolve_sum(w, h, fields, kernels, &outputs)
    }

    #[cfg(test)]
    /// [`Convolver::convolve_fields`] of fields given as samples.
    pub fn convolve_sum(
        &self,
        w: usize,
        h: usize,
        fields: &[&[f32]],
        kernels: &[&Kernel],
        outputs: &[Vec<(usize, usize)>],
    ) -> Vec<Vec<f32>> {
        let fields: Vec<Field> = fields.iter().map(|f| Field::Samples(f)).collect();
        self.convolve_fields(w, h, &fields, kernels, outputs)
    }

    /// Like [`Convolver::convolve_valid`], but each output is the sum of the convolutions of
    /// its terms, `(field, kernel)` pairs: `out[i]` is the sum over `(f, k)` in `outputs[i]`
    /// of `fields[f]` convolved with `kernels[k]`. An output with no terms is zero; a field no
    /// term names may be empty samples. Fields may be given row by row ([`Field::Rows`]).
    ///
    /// # Panics
    /// If the fields are smaller than a kernel, a field of samples has the wrong length, the
    /// kernels differ in radius, or a term names a field or kernel not given (programming
    /// errors).
    pub(crate) fn convolve_fields(
        &self,
        w: usize,
        h: usize,
        fields: &[Field],
        kernels: &[&Kernel],
        outputs: &[Vec<(usize, usize)>],
    ) -> Vec<Vec<f32>> {
        let r = kernels.first().map_or(0, |k| k.radius());
        assert!(
            kernels.iter().all(|k| k.radius() == r),
            "kernel radii differ"
        );

        assert!(
            w > 2 * r && h > 2 * r,
            "field {w}x{h} smaller than kernel radius {r}"
        );
        let usage = Usage::of(fields.len(), kernels.len(), outputs);
        // Fields no term names may be left empty.
        assert!(
            fields.iter().zip(&usage.fields).all(|(f, &used)| match f {
                Field::Samples(s) => !used || s.len() == w * h,
                Field::Rows(_) => true,
            }),
            "field length"
        );
        let method = match self.method {
            Method::Auto => choose(w, h, r, &usage),
            m => m,
        };
        match method {
            Method::Direct => {
                // Direct summation reads the whole field: fields given by rows are sampled.
                let whole: Vec<Vec<f32>> = fields
                    .iter()
                    .zip(&usage.fields)
                    .map(|(f, &used)| match f {
                        Field::Rows(_) if used => {
                            let mut v = vec![0.0f32; w * h];
                            v.par_chunks_mut(w)
                                .enumerate()
                                .for_each_init(Vec::new, |scratch, (y, line)| {
                                    f.row_into(w, y, line, scratch)
                                });
                            v
                        }
                        _ => Vec::new(),
                    })
                    .collect();
                let slice = |i: usize| match fields[i] {
                    Field::Samples(s) => s,
                    Field::Rows(_) => whole[i].as_slice(),
                };
                outputs
                    .iter()
                    .map(|terms| {
                        let mut out = zeroed((w - 2 * r) * (h - 2 * r));
                        for &(f, k) in terms {
                            direct_add(w, h, slice(f), kernels[k], &mut out);
                        }
                        out
                    })
                    .collect()
            }
            _ => self.fft_valid(w, h, fields, kernels, outputs, &usage),
        }
    }

    fn plans(&self, wf: usize, hf: usize) -> Plans {
        let (r2c, c2r) = {
            let mut p = self.real.lock().unwrap_or_else(|e| e.into_inner());
            (p.plan_fft_forward(wf), p.plan_fft_inverse(wf))
        };
        let (fwd, inv) = {
            let mut p = self.complex.lock().unwrap_or_else(|e| e.into_inner());
            (p.plan_fft_forward(hf), p.plan_fft_inverse(hf))
        };
        Plans {
            wf,
            hf,
            r2c,
            c2r,
            fwd,
            inv,
        }
    }

    fn fft_valid(
        &self,
        w: usize,
        h: usize,
        fields: &[Field],
        kernels: &[&Kernel],
        outputs: &[Vec<(usize, usize)>],
        usage: &Usage,
    ) -> Vec<Vec<f32>> {
        let p = self.plans(smooth_len(w, true), smooth_len(h, false));
        crate::fft::convolve_sum(
            &p,
            (w, h),
            fields,
            kernels,
            outputs,
            (&usage.fields, &usage.kernels),
        )
    }
}

/// Which fields and kernels a set of summed outputs uses, and how many terms it has.
struct Usage {
    fields: Vec<bool>,
    kernels: Vec<bool>,
    outputs: usize,
    terms: usize,
}

impl Usage {
    /// # Panics
    /// If a term names a field or kernel beyond those given (a programming error).
    fn of(fields: usize, kernels: usize, outputs: &[Vec<(usize, usize)>]) -> Usage {
        let mut u = Usage {
            fields: vec![false; fields],
            kernels: vec![false; kernels],
            outputs: outputs.len(),
            terms: 0,
        };
        for &(f, k) in outputs.iter().flatten() {
            assert!(f < fields && k < kernels, "term ({f}, {k}) out of range");
            u.fields[f] = true;
            u.kernels[k] = true;
            u.terms += 1;
        }
        u
    }

    /// Transforms the FFT method needs: one forward per field and per kernel used, one
    /// inverse per output.
    fn transforms(&self) -> usize {
        let used = |v: &[bool]| v.iter().filter(|&&b| b).count();
        used(&self.fields) + used(&self.kernels) + self.outputs
    }
}

/// The algorithm the cost model picks: direct costs one multiply-add per kernel tap, output
/// pixel and term; FFT costs its transforms.
fn choose(w: usize, h: usize, r: usize, usage: &Usage) -> Method {
    let s = (2 * r + 1) as f64;
    let out = ((w - 2 * r) * (h - 2 * r)) as f64;
    let direct = usage.terms as f64 * out * s * s;
    let (wf, hf) = (smooth_len(w, true) as f64, smooth_len(h, false) as f64);
    let fft =
        usage.transforms() as f64 * wf * hf * (wf * hf).log2() * FFT_COST_PER_SAMPLE_LOG2 / 2.0;
    if direct <= fft {
        Method::Direct
    } else {
        Method::Fft
    }
}

/// A zeroed buffer whose pages have been written, not just mapped. Reading a fresh `calloc`
/// buffer before writing it (`+=`) maps the shared zero page, and the write that follows
/// faults again and flushes the TLB of every core running the process: an inter-processor
/// interrupt per page, which cost a fifth of a depth render's time.
pub(crate) fn zeroed(n: usize) -> Vec<f32> {
    let mut v = Vec::with_capacity(n);
    v.resize(n, 0.0);
    v
}

/// Adds the valid part of `field` convolved with `k` to `acc` (`(w - 2r) x (h - 2r)`),
/// parallel over rows.
fn direct_add(w: usize, h: usize, field: &[f32], k: &Kernel, acc: &mut [f32]) {
    let (r, s) = (k.radius(), k.size());
    let (ow, oh) = (w - 2 * r, h - 2 * r);
    assert_eq!(acc.len(), ow * oh, "accumulator size");
    // Flipped so that the inner loop walks the input forwards.
    let flipped: Vec<f32> = k.data().iter().rev().copied().collect();
    acc.par_chunks_mut(ow).enumerate().for_each(|(oy, acc)| {
        for a in 0..s {
            let line = &field[(oy + a) * w..][..w];
            for b in 0..s {
                let kv = flipped[a * s + b];
                if kv == 0.0 {
                    continue;
                }
                for (o, v) in acc.iter_mut().zip(&line[b..b + ow]) {
                    *o += kv * v;
                }
            }
        }
    });
}

#[cfg(test)]
#[path = "convolve_tests.rs"]
mod tests;
