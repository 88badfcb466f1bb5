//! FFT convolution of several fields with several kernels, outputs summed in the frequency
//! domain, without ever holding a whole 2-D spectrum.
//!
//! A 2-D transform is a pass of real row transforms and a pass of column transforms. Here
//! the rows of every field and kernel are transformed first (kernels have few rows); then the
//! half-spectrum's columns are taken a block of [`COLUMN_BLOCK`] at a time: each field's and
//! kernel's columns of the block are transformed, multiplied and summed into each output, and
//! transformed back, and only the output rows that are wanted (the "valid" part) are kept;
//! last, those rows are transformed back to real values. Compared with transforming whole
//! spectra (one `wf/2+1 x hf` array per field, per kernel and per output, with a transpose
//! before and after each column pass), this keeps the column work in cache, needs no
//! transposes, and holds only the row spectra: about half the memory, which is written once
//! instead of being zeroed, transposed and copied.

use std::ops::Range;
use std::sync::Arc;

use rayon::prelude::*;
use realfft::{ComplexToReal, RealToComplex};
use rustfft::num_complex::Complex32;
use rustfft::Fft;

use crate::convolve::Kernel;

/// Columns of the half-spectrum transformed together: eight complex values are one 64-byte
/// cache line of each row, and a block's working set (every field, kernel and one output, a
/// column of a few hundred samples each) stays in the core's cache.
const COLUMN_BLOCK: usize = 8;

/// The plans for one padded size: real transforms along rows (`wf`, even), complex ones along
/// columns (`hf`).
pub(crate) struct Plans {
    pub(crate) wf: usize,
    pub(crate) hf: usize,
    pub(crate) r2c: Arc<dyn RealToComplex<f32>>,
    pub(crate) c2r: Arc<dyn ComplexToReal<f32>>,
    pub(crate) fwd: Arc<dyn Fft<f32>>,
    pub(crate) inv: Arc<dyn Fft<f32>>,
}

impl Plans {
    /// Columns of the half-spectrum of a real row.
    fn cols(&self) -> usize {
        self.wf / 2 + 1
    }
}

/// Row spectra of an array: `rows` transformed rows of `cols` complex values, and the row of
/// the `hf`-long column each one stands at (the others are zero).
struct RowSpectra {
    data: Vec<Complex32>,
    at: Vec<usize>,
}

/// Transforms real rows (each zero-padded to `wf`).
fn row_spectra(p: &Plans, rows: &[(usize, &[f32])]) -> RowSpectra {
    let c = p.cols();
    let mut data = vec![Complex32::default(); rows.len() * c];
    data.par_chunks_mut(c).zip(rows.par_iter()).for_each_init(
        || (vec![0.0f32; p.wf], p.r2c.make_scratch_vec()),
        |(buf, scratch), (out, (_, src))| {
            buf[..src.len()].copy_from_slice(src);
            buf[src.len()..].fill(0.0);
            p.r2c
                .process_with_scratch(buf, out, scratch)
                .expect("buffer sizes match the plan");
        },
    );
    RowSpectra {
        data,
        at: rows.iter().map(|&(y, _)| y).collect(),
    }
}

/// The rows of a kernel wrapped so that its centre sits at index `(0, 0)` of a `wf x hf` array.
fn kernel_rows(p: &Plans, k: &Kernel) -> Vec<(usize, Vec<f32>)> {
    let (r, s) = (k.radius(), k.size());
    (0..s)
        .map(|row| {
            let mut line = vec![0.0f32; p.wf];
            for col in 0..s {
                line[(col + p.wf - r) % p.wf] += k.data()[row * s + col];
            }
            ((row + p.hf - r) % p.hf, line)
        })
        .collect()
}

/// Writes columns `j0..j0 + n` of `spec` into `out` (`n` columns of `hf`, each contiguous) and
/// transforms them.
fn column_block(
    p: &Plans,
    spec: &RowSpectra,
    j0: usize,
    n: usize,
    out: &mut [Complex32],
    scratch: &mut [Complex32],
) {
    let (c, hf) = (p.cols(), p.hf);
    out.fill(Complex32::default());
    for (i, &y) in spec.at.iter().enumerate() {
        let src = &spec.data[i * c + j0..][..n];
        for (b, v) in src.iter().enumerate() {
            out[b * hf + y] = *v;
        }
    }
    p.fwd.process_with_scratch(out, scratch);
}

/// `outputs[i]` is the sum over its terms `(f, k)` of `fields[f]` (`w x h`) convolved with
/// `kernels[k]` (all of radius `r`), the valid `(w - 2r) x (h - 2r)` part, for the fields and
/// kernels marked used. See the module docs for the order of the work.
pub(crate) fn convolve_sum(
    p: &Plans,
    (w, h): (usize, usize),
    fields: &[&[f32]],
    kernels: &[&Kernel],
    outputs: &[Vec<(usize, usize)>],
    (fields_used, kernels_used): (&[bool], &[bool]),
) -> Vec<Vec<f32>> {
    let r = kernels.first().map_or(0, |k| k.radius());
    let (rows, cols) = (r..h - r, r..w - r);
    let field_rows: Vec<Option<RowSpectra>> = fields
        .iter()
        .zip(fields_used)
        .map(|(f, &used)| {
            used.then(|| {
                let rows: Vec<(usize, &[f32])> = (0..h).map(|y| (y, &f[y * w..][..w])).collect();
                row_spectra(p, &rows)
            })
        })
        .collect();
    let kernel_rows: Vec<Option<RowSpectra>> = kernels
        .iter()
        .zip(kernels_used)
        .map(|(k, &used)| {
            used.then(|| {
                let lines = kernel_rows(p, k);
                let rows: Vec<(usize, &[f32])> =
                    lines.iter().map(|(y, l)| (*y, l.as_slice())).collect();
                row_spectra(p, &rows)
            })
        })
        .collect();
    let blocks = column_pass(p, &field_rows, &kernel_rows, outputs, rows.clone());
    drop((field_rows, kernel_rows));
    (0..outputs.len())
        .map(|o| inverse_rows(p, &blocks, o, rows.len(), cols.clone()))
        .collect()
}

/// For each block of columns, each output's spectrum over the rows wanted: `rows.len() x n`,
/// row-major, for the block's `n` columns.
fn column_pass(
    p: &Plans,
    field_rows: &[Option<RowSpectra>],
    kernel_rows: &[Option<RowSpectra>],
    outputs: &[Vec<(usize, usize)>],
    rows: Range<usize>,
) -> Vec<Vec<Vec<Complex32>>> {
    let (c, hf) = (p.cols(), p.hf);
    let scale = 1.0 / (p.wf * hf) as f32;
    let starts: Vec<usize> = (0..c).step_by(COLUMN_BLOCK).collect();
    let scratch_len = p
        .fwd
        .get_inplace_scratch_len()
        .max(p.inv.get_inplace_scratch_len());
    let buffers = || {
        let col = || vec![Complex32::default(); COLUMN_BLOCK * hf];
        (
            field_rows.iter().map(|_| col()).collect::<Vec<_>>(),
            kernel_rows.iter().map(|_| col()).collect::<Vec<_>>(),
            col(),
            vec![Complex32::default(); scratch_len],
        )
    };
    starts
        .par_iter()
        .map_init(buffers, |(fcols, kcols, acc, scratch), &j0| {
            let n = COLUMN_BLOCK.min(c - j0);
            let len = n * hf;
            for (spec, buf) in field_rows.iter().zip(fcols.iter_mut()) {
                if let Some(spec) = spec {
                    column_block(p, spec, j0, n, &mut buf[..len], scratch);
                }
            }
            for (spec, buf) in kernel_rows.iter().zip(kcols.iter_mut()) {
                if let Some(spec) = spec {
                    column_block(p, spec, j0, n, &mut buf[..len], scratch);
                }
            }
            outputs
                .iter()
                .map(|terms| {
                    let acc = &mut acc[..len];
                    acc.fill(Complex32::default());
                    for &(f, k) in terms {
                        let (fs, ks) = (&fcols[f][..len], &kcols[k][..len]);
                        for ((o, a), b) in acc.iter_mut().zip(fs).zip(ks) {
                            *o += a * b;
                        }
                    }
                    if !terms.is_empty() {
                        p.inv.process_with_scratch(acc, scratch);
                    }
                    let mut kept = Vec::with_capacity(rows.len() * n);
                    for y in rows.clone() {
                        kept.extend((0..n).map(|b| acc[b * hf + y] * scale));
                    }
                    kept
                })
                .collect()
        })
        .collect()
}

/// Output `o`'s rows transformed back to real values, the columns `cols` of each, row-major.
fn inverse_rows(
    p: &Plans,
    blocks: &[Vec<Vec<Complex32>>],
    o: usize,
    rows: usize,
    cols: Range<usize>,
) -> Vec<f32> {
    let c = p.cols();
    let ow = cols.len();
    let mut out = vec![0.0f32; rows * ow];
    out.par_chunks_mut(ow.max(1)).enumerate().for_each_init(
        || {
            (
                vec![Complex32::default(); c],
                vec![0.0f32; p.wf],
                p.c2r.make_scratch_vec(),
            )
        },
        |(line, real, scratch), (y, dst)| {
            for (bi, block) in blocks.iter().enumerate() {
                let j0 = bi * COLUMN_BLOCK;
                let n = COLUMN_BLOCK.min(c - j0);
                line[j0..j0 + n].copy_from_slice(&block[o][y * n..][..n]);
            }
            // A real signal's DC (and, for even lengths, Nyquist) bins are real; rounding
            // leaves a tiny imaginary part that the inverse must not see.
            line[0].im = 0.0;
            if p.wf.is_multiple_of(2) {
                line[c - 1].im = 0.0;
            }
            p.c2r
                .process_with_scratch(line, real, scratch)
                .expect("buffer sizes match the plan");
            dst.copy_from_slice(&real[cols.clone()]);
        },
    );
    out
}
