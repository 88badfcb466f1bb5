//! Convolution tests: both methods against the definition (summed in f64 with explicit indices),
//! summed outputs against sums of separate convolutions, and the cost model's transform count.

use super::*;
use crate::test_support::pseudo_random;

/// The definition, summed in f64 with explicit indices.
fn reference(w: usize, h: usize, field: &[f32], k: &Kernel) -> Vec<f64> {
    let (r, s) = (k.radius() as isize, k.size() as isize);
    let (ow, oh) = (w as isize - 2 * r, h as isize - 2 * r);
    let mut out = Vec::new();
    for y in 0..oh {
        for x in 0..ow {
            let mut acc = 0.0;
            for u in -r..=r {
                for v in -r..=r {
                    let kv = k.data()[((r + u) * s + r + v) as usize] as f64;
                    let iy = y + r - u;
                    let ix = x + r - v;
                    acc += kv * field[(iy * w as isize + ix) as usize] as f64;
                }
            }
            out.push(acc);
        }
    }
    out
}

/// Largest `|got - want|` over two equally long sequences.
fn max_abs_error(got: &[f32], want: &[f64]) -> f64 {
    assert_eq!(got.len(), want.len());
    got.iter()
        .zip(want)
        .map(|(a, b)| (*a as f64 - b).abs())
        .fold(0.0, f64::max)
}

#[test]
fn smooth_lengths() {
    assert_eq!(smooth_len(97, false), 98);
    assert_eq!(smooth_len(121, true), 126);
    assert_eq!(smooth_len(1, true), 2);
    assert_eq!(smooth_len(1080, false), 1080);
}

#[test]
fn direct_and_fft_match_the_definition_for_an_asymmetric_kernel() {
    let (w, h) = (37, 29);
    let field = pseudo_random(w * h, 7);
    let mut kd = pseudo_random(49, 3);
    kd[0] = 5.0; // a strong off-centre tap pins the orientation
    let k = Kernel::new(3, kd);
    let want = reference(w, h, &field, &k);
    for method in [Method::Direct, Method::Fft] {
        let got = Convolver::new(method).convolve_valid(w, h, &[&field], &[&k], &[(0, 0)]);
        assert_eq!(got[0].len(), want.len());
        let err = max_abs_error(&got[0], &want);
        assert!(err < 1e-4, "{method:?}: {err}");
    }
}

#[test]
fn one_field_spectrum_serves_several_kernels() {
    let (w, h) = (40, 21);
    let fields = [pseudo_random(w * h, 1), pseudo_random(w * h, 2)];
    let k1 = Kernel::new(2, pseudo_random(25, 4));
    let k2 = Kernel::new(2, pseudo_random(25, 5));
    let refs: Vec<&[f32]> = fields.iter().map(|f| f.as_slice()).collect();
    let jobs = [(0, 0), (0, 1), (1, 1)];
    let got = Convolver::new(Method::Fft).convolve_valid(w, h, &refs, &[&k1, &k2], &jobs);
    for (out, &(f, k)) in got.iter().zip(&jobs) {
        let want = reference(w, h, &fields[f], [&k1, &k2][k]);
        let err = max_abs_error(out, &want);
        assert!(err < 1e-4, "job {f},{k}: {err}");
    }
}

#[test]
fn summed_outputs_match_the_sum_of_separate_convolutions() {
    // Two fields split between two asymmetric kernels, as a depth layer's shares are.
    let (w, h) = (41, 23);
    let fields: Vec<Vec<f32>> = (0..3).map(|s| pseudo_random(w * h, 11 + s)).collect();
    let mut k1 = pseudo_random(49, 8);
    k1[1] = 4.0;
    let mut k2 = pseudo_random(49, 9);
    k2[47] = -3.0;
    let ks = [Kernel::new(3, k1), Kernel::new(3, k2)];
    let refs: Vec<&[f32]> = fields.iter().map(|f| f.as_slice()).collect();
    let outputs = vec![
        vec![(0, 0), (1, 1)],
        vec![(2, 1)],
        vec![(0, 1), (1, 0), (2, 0)],
        vec![],
    ];
    for method in [Method::Direct, Method::Fft, Method::Auto] {
        let got = Convolver::new(method).convolve_sum(w, h, &refs, &[&ks[0], &ks[1]], &outputs);
        assert_eq!(got.len(), outputs.len());
        for (out, terms) in got.iter().zip(&outputs) {
            let mut want = vec![0.0; (w - 6) * (h - 6)];
            for &(f, k) in terms {
                let one = reference(w, h, &fields[f], &ks[k]);
                want.iter_mut().zip(one).for_each(|(a, b)| *a += b);
            }
            let err = max_abs_error(out, &want);
            assert!(err < 1e-4, "{method:?} {terms:?}: {err}");
        }
    }
}

#[test]
fn fields_given_row_by_row_convolve_to_the_same_bits_as_their_samples() {
    // The renderer hands the convolver its fields as row samplers; both methods must see
    // exactly the samples, including a field no term uses (left out) and one sampled twice.
    let (w, h) = (37, 29);
    let fields: Vec<Vec<f32>> = (0..3).map(|s| pseudo_random(w * h, 21 + s)).collect();
    let ks = [
        Kernel::new(2, pseudo_random(25, 5)),
        Kernel::new(2, pseudo_random(25, 6)),
    ];
    let outputs = vec![vec![(0, 0), (2, 1)], vec![(2, 0)], vec![]];
    let refs: Vec<&[f32]> = fields.iter().map(|f| f.as_slice()).collect();
    let rows: Vec<_> = fields
        .iter()
        .map(|f| {
            move |y: usize, out: &mut [f32], _: &mut Vec<f32>| out.copy_from_slice(&f[y * w..][..w])
        })
        .collect();
    let by_rows = [
        Field::Rows(&rows[0]),
        Field::Samples(&[]),
        Field::Rows(&rows[2]),
    ];
    for method in [Method::Direct, Method::Fft] {
        let c = Convolver::new(method);
        let want = c.convolve_sum(w, h, &refs, &[&ks[0], &ks[1]], &outputs);
        let got = c.convolve_fields(w, h, &by_rows, &[&ks[0], &ks[1]], &outputs);
        assert_eq!(got, want, "{method:?}");
    }
}

#[test]
fn the_cost_model_counts_one_inverse_transform_per_summed_output() {
    // A depth layer: 8 fields (two shares of RGB + opacity), two kernels, 4 outputs.
    let outputs: Vec<Vec<(usize, usize)>> = (0..4).map(|c| vec![(c, 0), (c + 4, 1)]).collect();
    let u = Usage::of(8, 2, &outputs);
    assert_eq!((u.transforms(), u.terms), (14, 8));
    // The same convolutions as separate jobs need 8 inverse transforms.
    let separate: Vec<Vec<(usize, usize)>> = outputs.iter().flatten().map(|&t| vec![t]).collect();
    assert_eq!(Usage::of(8, 2, &separate).transforms(), 18);
    // Fields and kernels no term uses cost nothing.
    assert_eq!(Usage::of(5, 3, &[vec![(4, 2)]]).transforms(), 3);
}

#[test]
fn a_shifted_delta_moves_the_image_down_and_right() {
    // Kernel tap at (r+1, r+2): a point is seen one row lower and two columns right.
    let mut kd = vec![0.0; 25];
    kd[3 * 5 + 4] = 1.0;
    let k = Kernel::new(2, kd);
    let (w, h) = (9, 9);
    let mut field = vec![0.0; w * h];
    field[4 * w + 4] = 1.0;
    for method in [Method::Direct, Method::Fft] {
        let out = Convolver::new(method).convolve_valid(w, h, &[&field], &[&k], &[(0, 0)]);
        // Input (4,4) is output (2,2); seen at (3,4).
        let i = out[0].iter().position(|v| *v > 0.5).unwrap();
        assert_eq!((i / 5, i % 5), (3, 4), "{method:?}");
    }
}

#[test]
fn padding_a_kernel_keeps_it_centred() {
    let k = Kernel::new(1, (0..9).map(|v| v as f32).collect());
    let p = k.padded(2);
    assert_eq!(p.size(), 5);
    assert_eq!(p.data()[2 * 5 + 2], 4.0);
    assert_eq!(p.sum(), k.sum());
}
