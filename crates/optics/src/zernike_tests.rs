//! Tests of the Zernike polynomials: orthonormality, index conversions, gradients.

use super::*;

#[test]
fn ansi_table_matches_the_standard() {
    let table = [
        (0, 0, 0),
        (1, 1, -1),
        (2, 1, 1),
        (3, 2, -2),
        (4, 2, 0),
        (5, 2, 2),
        (6, 3, -3),
        (7, 3, -1),
        (8, 3, 1),
        (9, 3, 3),
        (10, 4, -4),
        (12, 4, 0),
        (14, 4, 4),
        (20, 5, 5),
    ];
    for (j, n, m) in table {
        let mode = Mode::from_ansi(j).unwrap();
        assert_eq!((mode.n, mode.m), (n, m), "ANSI {j}");
        assert_eq!(mode.ansi(), j);
    }
}

#[test]
fn noll_matches_published_pairs() {
    for (ansi, noll) in [
        (0, 1),
        (1, 3),
        (2, 2),
        (3, 5),
        (4, 4),
        (5, 6),
        (6, 9),
        (7, 7),
        (8, 8),
        (9, 10),
        (12, 11),
    ] {
        let mode = Mode::from_ansi(ansi).unwrap();
        assert_eq!(mode.noll(), noll, "ANSI {ansi}");
        assert_eq!(Mode::from_noll(noll).unwrap(), mode, "Noll {noll}");
    }
}

#[test]
fn fringe_matches_published_pairs() {
    // Fringe 1..=9: piston, x tilt, y tilt, defocus, astig 0, astig 45, coma x, coma y,
    // spherical; 10, 11 trefoil; 16, 25, 36, 37 the secondary to quinary sphericals.
    let table = [
        (1, 0, 0),
        (2, 1, 1),
        (3, 1, -1),
        (4, 2, 0),
        (5, 2, 2),
        (6, 2, -2),
        (7, 3, 1),
        (8, 3, -1),
        (9, 4, 0),
        (10, 3, 3),
        (11, 3, -3),
        (16, 6, 0),
        (25, 8, 0),
        (36, 10, 0),
        (37, 12, 0),
    ];
    for (f, n, m) in table {
        let mode = Mode::from_fringe(f).unwrap();
        assert_eq!((mode.n, mode.m), (n, m), "Fringe {f}");
        assert_eq!(mode.fringe(), Some(f));
    }
}

#[test]
fn all_orderings_round_trip_to_order_twenty() {
    for j in 0..term_count(20) {
        let mode = Mode::from_ansi(j).unwrap();
        assert_eq!(Mode::from_noll(mode.noll()).unwrap(), mode);
        if let Some(f) = mode.fringe() {
            assert_eq!(Mode::from_fringe(f).unwrap(), mode);
        }
    }
    // The 37 Fringe indices name 37 distinct modes.
    let fringe: std::collections::HashSet<_> =
        (1..=37).map(|f| Mode::from_fringe(f).unwrap()).collect();
    assert_eq!(fringe.len(), 37);
    assert!(Mode::from_fringe(38).is_err());
    // Each ordering is a bijection on an order-complete set.
    let count = term_count(20);
    let mut nolls: Vec<_> = (0..count)
        .map(|j| Mode::from_ansi(j).unwrap().noll())
        .collect();
    nolls.sort_unstable();
    assert_eq!(nolls, (1..=count).collect::<Vec<_>>());
}

#[test]
fn invalid_modes_are_refused() {
    assert!(Mode::new(2, 1).is_err());
    assert!(Mode::new(1, 3).is_err());
    assert!(Mode::from_noll(0).is_err());
    assert!(Mode::from_fringe(0).is_err());
    assert!(Mode::from_ansi(term_count(MAX_RADIAL_ORDER)).is_err());
}

/// `from_ansi(usize::MAX)` overflowed `(n+1)(n+2)` in its search (a panic in debug
/// builds, a near-endless loop in release), and `from_noll` truncated `j` to `u32`; an
/// eye file key of 18446744073709551615 crashed `vsi eye info`.
#[test]
fn huge_indices_are_refused_without_overflow() {
    for j in [
        usize::MAX,
        usize::MAX / 2,
        1 << 40,
        (1 << 32) + 5,
        u32::MAX as usize,
    ] {
        for ordering in [Ordering::Ansi, Ordering::Noll, Ordering::Fringe] {
            assert!(Mode::from_index(j, ordering).is_err(), "{ordering} {j}");
        }
    }
    assert_eq!(
        Mode::from_ansi(term_count(MAX_RADIAL_ORDER)),
        Err(IndexError::OrderTooHigh {
            n: MAX_RADIAL_ORDER + 1
        })
    );
    assert_eq!(
        Mode::from_noll(term_count(MAX_RADIAL_ORDER) + 1),
        Err(IndexError::OrderTooHigh {
            n: MAX_RADIAL_ORDER + 1
        })
    );
    // The last index of the supported set is still a mode in both orderings.
    let last = term_count(MAX_RADIAL_ORDER);
    assert_eq!(Mode::from_ansi(last - 1).unwrap().n, MAX_RADIAL_ORDER);
    assert_eq!(Mode::from_noll(last).unwrap().n, MAX_RADIAL_ORDER);
    assert_eq!(
        Mode::from_ansi(1 << 40),
        Err(IndexError::OrderTooHigh { n: 1_482_909 })
    );
}

#[test]
fn low_orders_have_their_closed_forms() {
    let (x, y) = (0.3, -0.5);
    let r2: f64 = x * x + y * y;
    let s3 = 3f64.sqrt();
    let s6 = 6f64.sqrt();
    let s8 = 8f64.sqrt();
    let expected = [
        1.0,
        2.0 * y,
        2.0 * x,
        s6 * 2.0 * x * y,
        s3 * (2.0 * r2 - 1.0),
        s6 * (x * x - y * y),
        s8 * (3.0 * x * x * y - y * y * y),
        s8 * (3.0 * r2 - 2.0) * y,
        s8 * (3.0 * r2 - 2.0) * x,
        s8 * (x * x * x - 3.0 * x * y * y),
        0.0,
        0.0,
        5f64.sqrt() * (6.0 * r2 * r2 - 6.0 * r2 + 1.0),
    ];
    for (j, e) in expected.iter().enumerate() {
        if j == 10 || j == 11 {
            continue;
        }
        let v = zernike(j, x, y).unwrap();
        assert!((v - e).abs() < 1e-13, "j={j}: {v} vs {e}");
    }
}

/// Gauss-Legendre nodes and weights on [-1, 1] by Newton iteration on P_n.
fn gauss_legendre(n: usize) -> Vec<(f64, f64)> {
    (0..n)
        .map(|i| {
            let mut x = (std::f64::consts::PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
            loop {
                let (mut p0, mut p1) = (1.0, x);
                for k in 2..=n {
                    let p2 = ((2 * k - 1) as f64 * x * p1 - (k - 1) as f64 * p0) / k as f64;
                    p0 = p1;
                    p1 = p2;
                }
                let dp = n as f64 * (x * p1 - p0) / (x * x - 1.0);
                let dx = p1 / dp;
                x -= dx;
                if dx.abs() < 1e-15 {
                    let w = 2.0 / ((1.0 - x * x) * dp * dp);
                    return (x, w);
                }
            }
        })
        .collect()
}

#[test]
fn gram_matrix_is_identity_to_order_ten() {
    // Products of order-10 terms are polynomials of degree 20 in x, y. In polar form the
    // radial integrand rho * R R' has degree <= 21 (Gauss-Legendre with 12 nodes on
    // rho in [0,1] is exact to degree 23) and the angular part is a trigonometric
    // polynomial of degree <= 20 (the trapezoid rule with 32 > 20 nodes is exact).
    let count = term_count(10);
    let mut ev = Evaluator::new(count).unwrap();
    let radial_nodes = gauss_legendre(12);
    let n_theta = 32;
    let mut gram = vec![0.0; count * count];
    let mut z = vec![0.0; count];
    for &(t, w) in &radial_nodes {
        let rho = 0.5 * (t + 1.0);
        let wr = 0.5 * w * rho;
        for k in 0..n_theta {
            let th = 2.0 * std::f64::consts::PI * k as f64 / n_theta as f64;
            let wt = wr * 2.0 * std::f64::consts::PI / n_theta as f64;
            ev.values(rho * th.cos(), rho * th.sin(), &mut z);
            for a in 0..count {
                for b in 0..count {
                    gram[a * count + b] += wt * z[a] * z[b];
                }
            }
        }
    }
    let area = std::f64::consts::PI;
    for a in 0..count {
        for b in 0..count {
            let g = gram[a * count + b] / area;
            let want = if a == b { 1.0 } else { 0.0 };
            assert!((g - want).abs() < 1e-9, "G[{a},{b}] = {g}");
        }
    }
}

#[test]
fn gradient_matches_finite_differences() {
    let count = term_count(10);
    let mut ev = Evaluator::new(count).unwrap();
    let (mut v, mut gx, mut gy) = (vec![0.0; count], vec![0.0; count], vec![0.0; count]);
    let (mut vp, mut vm) = (vec![0.0; count], vec![0.0; count]);
    let h = 1e-6;
    for &(x, y) in &[
        (0.1, 0.2),
        (-0.7, 0.3),
        (0.0, -0.9),
        (0.5, 0.5),
        (1e-9, 0.0),
    ] {
        ev.values_and_gradients(x, y, &mut v, &mut gx, &mut gy);
        ev.values(x + h, y, &mut vp);
        ev.values(x - h, y, &mut vm);
        for j in 0..count {
            let fd = (vp[j] - vm[j]) / (2.0 * h);
            assert!((fd - gx[j]).abs() < 1e-6, "d/dx j={j} at ({x},{y})");
        }
        ev.values(x, y + h, &mut vp);
        ev.values(x, y - h, &mut vm);
        for j in 0..count {
            let fd = (vp[j] - vm[j]) / (2.0 * h);
            assert!((fd - gy[j]).abs() < 1e-6, "d/dy j={j} at ({x},{y})");
        }
    }
}

#[test]
fn gradient_at_the_centre_is_the_limit() {
    let count = term_count(6);
    let mut ev = Evaluator::new(count).unwrap();
    let (mut v, mut gx, mut gy) = (vec![0.0; count], vec![0.0; count], vec![0.0; count]);
    let (mut v2, mut gx2, mut gy2) = (vec![0.0; count], vec![0.0; count], vec![0.0; count]);
    ev.values_and_gradients(0.0, 0.0, &mut v, &mut gx, &mut gy);
    ev.values_and_gradients(1e-10, -1e-10, &mut v2, &mut gx2, &mut gy2);
    for j in 0..count {
        assert!(gx[j].is_finite() && gy[j].is_finite());
        assert!((gx[j] - gx2[j]).abs() < 1e-8, "j={j}");
        assert!((gy[j] - gy2[j]).abs() < 1e-8, "j={j}");
    }
    // Tilt terms: Z1 = 2y, Z2 = 2x.
    assert!((gy[1] - 2.0).abs() < 1e-15 && gx[1].abs() < 1e-15);
    assert!((gx[2] - 2.0).abs() < 1e-15 && gy[2].abs() < 1e-15);
}

#[test]
fn high_orders_stay_bounded_on_the_disk() {
    // |Z_j| <= N on the unit disk; factorial formulas lose this at high order.
    let count = term_count(MAX_RADIAL_ORDER);
    let mut ev = Evaluator::new(count).unwrap();
    let mut z = vec![0.0; count];
    for &(x, y) in &[(1.0, 0.0), (0.6, 0.8), (0.3, -0.2), (0.0, 0.999)] {
        ev.values(x, y, &mut z);
        for (j, v) in z.iter().enumerate() {
            let nrm = Mode::from_ansi(j).unwrap().normalization();
            assert!(v.abs() <= nrm * (1.0 + 1e-9), "j={j}: {v} > {nrm}");
        }
    }
}
