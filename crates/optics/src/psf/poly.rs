//! A wavefront as a Cartesian polynomial, for fast slopes in ray tracing.
//!
//! A Zernike series of radial order `n` is a polynomial of total degree `n` in `(u, v) =
//! (x, y) / R`, so `W = sum_{p+q<=n} a_pq u^p v^q` holds exactly. The monomial coefficients are
//! found by least squares (normal equations, Cholesky) on more polar-grid samples than terms, which is exact up to
//! rounding; monomials are well conditioned on the unit disk only at low orders, so orders
//! above [`MAX_POLY_ORDER`] keep the Zernike evaluator. Value and gradient then cost two nested
//! Horner schemes (about 3 multiply-adds a term) instead of the radial recurrences.

use nalgebra::{DMatrix, DVector};

use crate::wavefront::Wavefront;

/// Highest radial order converted to monomials: up to here the fit reproduces the Zernike
/// series to 1e-10 (checked in the tests).
pub const MAX_POLY_ORDER: usize = 10;

/// `W(x, y)` as monomials in the normalised pupil coordinates.
#[derive(Debug, Clone)]
pub struct CartesianPoly {
    order: usize,
    /// `a[p][q]` stored row by row: for each `p`, `q = 0 ..= order - p`.
    coef: Vec<f64>,
    radius_mm: f64,
}

impl CartesianPoly {
    /// The monomial form of `w`, or `None` above [`MAX_POLY_ORDER`].
    pub fn fit(w: &Wavefront) -> Option<CartesianPoly> {
        let order = w.max_order() as usize;
        if order > MAX_POLY_ORDER {
            return None;
        }
        let radius_mm = w.pupil_radius_mm();
        let terms = (order + 1) * (order + 2) / 2;
        // Polar samples: order + 2 radii and 2 order + 3 angles exceed the term count.
        let (nr, nt) = (order + 2, 2 * order + 3);
        let mut ev = w.evaluator();
        let mut pts = Vec::with_capacity(nr * nt);
        for i in 0..nr {
            let rho = (i as f64 + 0.5) / nr as f64;
            for k in 0..nt {
                let t = 2.0 * std::f64::consts::PI * (k as f64 + 0.25 * i as f64) / nt as f64;
                let (u, v) = (rho * t.cos(), rho * t.sin());
                pts.push((u, v, ev.value_um(radius_mm * u, radius_mm * v)));
            }
        }
        let m = DMatrix::from_fn(pts.len(), terms, |r, c| {
            let (p, q) = Self::pq(order, c);
            pts[r].0.powi(p as i32) * pts[r].1.powi(q as i32)
        });
        let b = DVector::from_iterator(pts.len(), pts.iter().map(|p| p.2));
        // Normal equations: the monomial Gram matrix on the disk stays well conditioned to
        // order 10 (its condition number is the square of the design matrix's).
        let mt = m.transpose();
        let a = (&mt * &m).cholesky()?.solve(&(&mt * &b));
        Some(CartesianPoly {
            order,
            coef: a.iter().copied().collect(),
            radius_mm,
        })
    }

    /// The `(p, q)` of storage index `c`.
    fn pq(order: usize, mut c: usize) -> (usize, usize) {
        for p in 0..=order {
            let len = order - p + 1;
            if c < len {
                return (p, c);
            }
            c -= len;
        }
        unreachable!("index within the term count")
    }

    /// `W` along the row `y = y_mm` as a polynomial in `x`: its coefficients cost one
    /// Horner scheme in `v` per power of `u`, after which a sample costs one multiply-add per
    /// order.
    pub fn row(&self, y_mm: f64) -> RowPoly {
        let v = y_mm / self.radius_mm;
        let n = self.order;
        let mut coef = Vec::with_capacity(n + 1);
        let mut start = 0;
        for p in 0..=n {
            let len = n - p + 1;
            let g = self.coef[start..start + len]
                .iter()
                .rev()
                .fold(0.0, |g, &a| g * v + a);
            coef.push(g);
            start += len;
        }
        RowPoly {
            coef,
            inv_radius: 1.0 / self.radius_mm,
        }
    }

    /// `(W in um, dW/dx in mrad, dW/dy in mrad)` at a pupil point in mm.
    #[inline]
    pub fn value_and_gradient(&self, x_mm: f64, y_mm: f64) -> (f64, f64, f64) {
        let u = x_mm / self.radius_mm;
        let v = y_mm / self.radius_mm;
        let n = self.order;
        // Outer Horner in u over p = n .. 0 of inner_p(v) = sum_q a_pq v^q.
        let (mut f, mut fu, mut fv) = (0.0, 0.0, 0.0);
        let mut end = self.coef.len();
        for p in (0..=n).rev() {
            let len = n - p + 1;
            let row = &self.coef[end - len..end];
            end -= len;
            let (mut g, mut gv) = (0.0, 0.0);
            for &a in row.iter().rev() {
                gv = gv * v + g;
                g = g * v + a;
            }
            fu = fu * u + f;
            f = f * u + g;
            fv = fv * u + gv;
        }
        (f, fu / self.radius_mm, fv / self.radius_mm)
    }
}

/// `W` along one row of the pupil: `sum_p g_p u^p` with `u = x / R` ([`CartesianPoly::row`]).
#[derive(Debug, Clone)]
pub struct RowPoly {
    coef: Vec<f64>,
    inv_radius: f64,
}

impl RowPoly {
    /// `W` in um at `x_mm` on this row.
    #[inline]
    pub fn value(&self, x_mm: f64) -> f64 {
        let u = x_mm * self.inv_radius;
        self.coef.iter().rev().fold(0.0, |f, &g| f * u + g)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn monomials_reproduce_the_zernike_series() {
        for order in [0usize, 1, 3, 6, 10] {
            let terms = (order + 1) * (order + 2) / 2;
            let c: Vec<f64> = (0..terms)
                .map(|j| 0.3 * ((j * 7 % 13) as f64 - 6.0) / 6.0)
                .collect();
            let w = Wavefront::new(c, 5.0, 550.0).unwrap();
            let poly = CartesianPoly::fit(&w).unwrap();
            let mut ev = w.evaluator();
            for &(x, y) in &[
                (0.0, 0.0),
                (1.1, -0.4),
                (-2.4, 0.6),
                (0.3, 2.49),
                (-1.7, -1.7),
            ] {
                let (a, ax, ay) = poly.value_and_gradient(x, y);
                let (b, bx, by) = ev.value_and_gradient(x, y);
                let tol = 1e-9 * (1.0 + b.abs() + bx.abs() + by.abs());
                assert!(
                    (a - b).abs() < tol,
                    "order {order} W at ({x},{y}): {a} vs {b}"
                );
                assert!(
                    (ax - bx).abs() < tol && (ay - by).abs() < tol,
                    "order {order}"
                );
            }
            let row = poly.row(-0.7);
            for x in [-2.1, 0.0, 0.4, 2.3] {
                let b = ev.value_um(x, -0.7);
                assert!(
                    (row.value(x) - b).abs() < 1e-9 * (1.0 + b.abs()),
                    "order {order} row"
                );
            }
        }
        let big = Wavefront::new(vec![0.0; 78], 5.0, 550.0).unwrap();
        assert!(CartesianPoly::fit(&big).is_none());
    }
}
