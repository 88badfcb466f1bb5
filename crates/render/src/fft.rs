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
use rustfft::num_complex::{Complex, Complex32};
use rustfft::Fft;

use crate::convolve::{Field, Kernel};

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

/// Rows transformed together by one task, whose spectra are stored as one group.
const ROW_GROUP: usize = 8;

/// Row spectra of an array: `at.len()` transformed rows of `cols` complex values, and the
/// row of the `hf`-long column each one stands at (the others are zero).
///
/// They are stored by groups of [`ROW_GROUP`] rows, and within a group by blocks of
/// [`COLUMN_BLOCK`] columns: the block's values of the group's rows, row-major. Gathering one
/// block of columns for the column pass then reads one contiguous tile per group. Stored row
/// by row, it read one cache line per row, each a row's length away from the last and so on
/// a page of its own: TLB misses that made the gather a tenth of the layer phase.
struct RowSpectra {
    groups: Vec<Vec<Complex32>>,
    at: Vec<usize>,
    /// Whether the rows are `0, 1, 2, ...`: a column then needs zeroing only below them.
    dense: bool,
}

/// Transforms real rows, each zero-padded to `wf`: row `i` stands at column position
/// `at[i]`, and `fill(i, out, scratch)` writes its first `width` values into `out`.
fn row_spectra(
    p: &Plans,
    at: Vec<usize>,
    width: usize,
    fill: impl Fn(usize, &mut [f32], &mut Vec<f32>) + Sync,
) -> RowSpectra {
    let c = p.cols();
    let index: Vec<usize> = (0..at.len()).collect();
    let groups = index
        .par_chunks(ROW_GROUP)
        .map_init(
            || {
                (
                    vec![0.0f32; p.wf],
                    vec![Complex32::default(); ROW_GROUP * c],
                    p.r2c.make_scratch_vec(),
                    Vec::new(),
                )
            },
            |(buf, lines, scratch, sampled), group| {
                for (line, &i) in lines.chunks_exact_mut(c).zip(group) {
                    fill(i, &mut buf[..width], sampled);
                    buf[width..].fill(0.0);
                    p.r2c
                        .process_with_scratch(buf, line, scratch)
                        .expect("buffer sizes match the plan");
                }
                let mut tiles = Vec::with_capacity(group.len() * c);
                for j0 in (0..c).step_by(COLUMN_BLOCK) {
                    let n = COLUMN_BLOCK.min(c - j0);
                    for line in lines.chunks_exact(c).take(group.len()) {
                        tiles.extend_from_slice(&line[j0..j0 + n]);
                    }
                }
                tiles
            },
        )
        .collect();
    let dense = at.iter().enumerate().all(|(i, &y)| i == y);
    RowSpectra { groups, at, dense }
}

/// Zeroes the imaginary parts of a real signal's half spectrum (`n / 2 + 1` bins of an
/// `n`-point transform) at DC and, for even `n`, at Nyquist: those bins are real, and the
/// tiny imaginary part rounding leaves there is refused by the inverse real transform.
pub(crate) fn clear_real_ends<T: rustfft::num_traits::Zero>(half: &mut [Complex<T>], n: usize) {
    half[0].im = T::zero();
    if n.is_multiple_of(2) {
        half[n / 2].im = T::zero();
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
    let hf = p.hf;
    if spec.dense {
        for col in out.chunks_exact_mut(hf) {
            col[spec.at.len()..].fill(Complex32::default());
        }
    } else {
        out.fill(Complex32::default());
    }
    for (g, tiles) in spec.groups.iter().enumerate() {
        let rows = &spec.at[g * ROW_GROUP..][..tiles.len() / p.cols()];
        // Every block before this one is COLUMN_BLOCK columns wide.
        let tile = &tiles[j0 * rows.len()..][..n * rows.len()];
        // Column by column, so that the writes run along each column (the tile is in cache).
        for (b, col) in out.chunks_exact_mut(hf).enumerate() {
            for (&y, v) in rows.iter().zip(tile[b..].iter().step_by(n)) {
                col[y] = *v;
            }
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
    fields: &[Field],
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
                row_spectra(p, (0..h).collect(), w, |y, out, scratch| {
                    f.row_into(w, y, out, scratch)
                })
            })
        })
        .collect();
    let kernel_rows: Vec<Option<RowSpectra>> = kernels
        .iter()
        .zip(kernels_used)
        .map(|(k, &used)| {
            used.then(|| {
                let lines = kernel_rows(p, k);
                let at = lines.iter().map(|(y, _)| *y).collect();
                row_spectra(p, at, p.wf, |i, out, _| out.copy_from_slice(&lines[i].1))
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
/// Rows are taken [`ROW_GROUP`] at a time, so that each block's part of them is one
/// contiguous read.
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
    out.par_chunks_mut((ow * ROW_GROUP).max(1))
        .enumerate()
        .for_each_init(
            || {
                (
                    vec![Complex32::default(); ROW_GROUP * c],
                    vec![0.0f32; p.wf],
                    p.c2r.make_scratch_vec(),
                )
            },
            |(lines, real, scratch), (g, dst)| {
                let (y0, count) = (g * ROW_GROUP, dst.len() / ow.max(1));
                for (bi, block) in blocks.iter().enumerate() {
                    let j0 = bi * COLUMN_BLOCK;
                    let n = COLUMN_BLOCK.min(c - j0);
                    let src = &block[o][y0 * n..][..count * n];
                    for (line, values) in lines.chunks_exact_mut(c).zip(src.chunks_exact(n)) {
                        line[j0..j0 + n].copy_from_slice(values);
                    }
                }
                for (line, dst) in lines.chunks_exact_mut(c).zip(dst.chunks_exact_mut(ow)) {
                    clear_real_ends(line, p.wf);
                    p.c2r
                        .process_with_scratch(line, real, scratch)
                        .expect("buffer sizes match the plan");
                    dst.copy_from_slice(&real[cols.clone()]);
                }
            },
        );
    out
}
