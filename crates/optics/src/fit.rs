//! Zernike wavefronts from Shack-Hartmann slopes, by linear least squares.
//!
//! Each lenslet gives the mean wavefront slope over its aperture, in um/mm = mrad, in ANSI
//! axes with slope = `+dW/dx` (and `+dW/dy`). The unknowns are the coefficients `j = 1 ..
//! term_count(order)` (piston is invisible to slopes and is set to 0). Two measurement models:
//! - [`SlopeModel::Centre`]: the gradient at the lenslet centre;
//! - [`SlopeModel::Averaged`]: the gradient averaged over the square lenslet of side `a`,
//!   which is exact for a real sensor: `mean dW/dx = (1/a^2) int_{y-a/2}^{y+a/2}
//!   [W(x+a/2, y') - W(x-a/2, y')] dy'`, integrated by Gauss-Legendre with enough nodes to be
//!   exact for the polynomial degree.
//!
//! The system is solved through a singular value decomposition (nalgebra), which also gives
//! the condition number. Lenslets whose centre lies outside the pupil are dropped; those that
//! straddle the edge are kept and modelled by the polynomial continued past the edge.

use nalgebra::{DMatrix, DVector};

use crate::wavefront::{Wavefront, WavefrontError};
use crate::zernike::{term_count, Evaluator, MAX_RADIAL_ORDER};

/// Default radial order of a fit: 20 unknowns, `j = 1 ..= 20`.
pub const DEFAULT_ORDER: u32 = 5;
/// Smallest singular value, relative to the largest, below which the system counts as
/// rank-deficient (numerically singular).
pub const RANK_TOLERANCE: f64 = 1e-10;
/// A lenslet centre this far (mm) beyond the pupil edge still counts as inside, so that a
/// centre written exactly on the edge is not dropped by rounding.
const EDGE_TOLERANCE_MM: f64 = 1e-9;

/// One lenslet's measurement.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lenslet {
    /// Lenslet centre in the pupil, mm (ANSI `+x` to the examiner's right).
    pub x_mm: f64,
    /// Lenslet centre in the pupil, mm (ANSI `+y` up).
    pub y_mm: f64,
    /// Mean `dW/dx` over the lenslet, um/mm = mrad.
    pub slope_x_mrad: f64,
    /// Mean `dW/dy` over the lenslet, um/mm = mrad.
    pub slope_y_mrad: f64,
}

/// What a measured slope is taken to be.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SlopeModel {
    /// The wavefront gradient at the lenslet centre.
    Centre,
    /// The gradient averaged over a square lenslet of side `pitch_mm`.
    Averaged {
        /// Lenslet side in mm.
        pitch_mm: f64,
    },
}

/// What to fit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FitOptions {
    /// Pupil diameter in mm over which the coefficients are defined.
    pub pupil_diameter_mm: f64,
    /// Highest radial order fitted (>= 1).
    pub max_order: u32,
    /// Wavelength label in nm for the result (slopes are geometric and do not depend on it).
    pub wavelength_nm: f64,
    /// Measurement model.
    pub model: SlopeModel,
}

/// A fitted wavefront and how well it fits.
#[derive(Debug, Clone, PartialEq)]
pub struct Fit {
    /// The fitted wavefront, `j = 0 .. term_count(max_order)`, piston 0.
    pub wavefront: Wavefront,
    /// RMS over all slope components of measured minus modelled slope, mrad.
    pub residual_rms_mrad: f64,
    /// Lenslets used.
    pub lenslets_used: usize,
    /// Lenslets dropped because their centre lies outside the pupil.
    pub lenslets_dropped: usize,
    /// Largest over smallest singular value of the design matrix.
    pub condition_number: f64,
}

/// A fit that cannot be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FitError {
    /// The pupil is not a positive finite number.
    #[error("pupil diameter must be a positive finite number of mm, got {0}")]
    BadPupil(f64),
    /// The lenslet pitch is not a positive finite number.
    #[error("lenslet pitch must be a positive finite number of mm, got {0}")]
    BadPitch(f64),
    /// The order is 0 (nothing to fit) or above the supported maximum.
    #[error("fit order must be 1 to {MAX_RADIAL_ORDER}, got {0}")]
    BadOrder(u32),
    /// A lenslet with a non-finite position or slope.
    #[error("lenslet {index} has a non-finite position or slope")]
    NonFinite {
        /// 0-based index in the input.
        index: usize,
    },
    /// Fewer equations than unknowns.
    #[error(
        "{lenslets} lenslets inside the pupil give {} slopes, fewer than the {unknowns} unknowns \
         of order {order}: use a lower --order or more lenslets", 2 * lenslets
    )]
    TooFewLenslets {
        /// Lenslets inside the pupil.
        lenslets: usize,
        /// Coefficients to fit.
        unknowns: usize,
        /// The order asked for.
        order: u32,
    },
    /// The lenslet layout cannot tell some terms apart.
    #[error(
        "the slopes cannot determine all {unknowns} terms of order {order} (rank-deficient, \
         condition number {condition:.3e}): use a lower --order or lenslets spread over the pupil"
    )]
    RankDeficient {
        /// Coefficients to fit.
        unknowns: usize,
        /// The order asked for.
        order: u32,
        /// Largest over smallest singular value (may be infinite).
        condition: f64,
    },
    /// The result is not a valid wavefront (a bad wavelength).
    #[error(transparent)]
    Wavefront(#[from] WavefrontError),
}

/// Gauss-Legendre nodes and weights on `[-1, 1]`, exact for polynomials of degree `2n - 1`.
pub fn gauss_legendre(n: usize) -> Vec<(f64, f64)> {
    (0..n)
        .map(|i| {
            // Chebyshev-like first guess, then Newton on P_n.
            let mut x = (std::f64::consts::PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
            for _ in 0..100 {
                let (p, dp) = legendre(n, x);
                let dx = p / dp;
                x -= dx;
                if dx.abs() < 1e-16 {
                    break;
                }
            }
            let (_, dp) = legendre(n, x);
            (x, 2.0 / ((1.0 - x * x) * dp * dp))
        })
        .collect()
}

/// `(P_n(x), P_n'(x))` by the three-term recurrence.
fn legendre(n: usize, x: f64) -> (f64, f64) {
    let (mut p0, mut p1) = (1.0, x);
    if n == 0 {
        return (1.0, 0.0);
    }
    for k in 2..=n {
        let p2 = ((2 * k - 1) as f64 * x * p1 - (k - 1) as f64 * p0) / k as f64;
        p0 = p1;
        p1 = p2;
    }
    (p1, n as f64 * (x * p1 - p0) / (x * x - 1.0))
}

/// Builds the rows of the design matrix: for one lenslet, the modelled `(slope_x, slope_y)`
/// of every term `j = 0 .. count` (mrad per um of coefficient).
struct Model {
    basis: Evaluator,
    radius_mm: f64,
    model: SlopeModel,
    nodes: Vec<(f64, f64)>,
    value: Vec<f64>,
    lo: Vec<f64>,
}

impl Model {
    fn new(count: usize, radius_mm: f64, model: SlopeModel) -> Model {
        let order = crate::zernike::order_for_terms(count) as usize;
        // The integrand is a polynomial of degree <= order in the integration variable.
        let nodes = gauss_legendre(order / 2 + 1);
        Model {
            basis: Evaluator::new(count).expect("order checked"),
            radius_mm,
            model,
            nodes,
            value: vec![0.0; count],
            lo: vec![0.0; count],
        }
    }

    /// Writes the per-term slopes at lenslet `(x, y)` (mm) into `sx` and `sy`.
    fn slopes(&mut self, x: f64, y: f64, sx: &mut [f64], sy: &mut [f64]) {
        let r = self.radius_mm;
        match self.model {
            SlopeModel::Centre => {
                self.basis
                    .values_and_gradients(x / r, y / r, &mut self.value, sx, sy);
                for v in sx.iter_mut().chain(sy.iter_mut()) {
                    *v /= r;
                }
            }
            SlopeModel::Averaged { pitch_mm: a } => {
                sx.fill(0.0);
                sy.fill(0.0);
                let h = a / 2.0;
                for &(t, w) in &self.nodes {
                    // Integral over [-h, h] of f(s) ds = h sum w f(h t).
                    let s = h * t;
                    let weight = w * h / (a * a);
                    self.basis.values((x + h) / r, (y + s) / r, &mut self.value);
                    self.basis.values((x - h) / r, (y + s) / r, &mut self.lo);
                    for (o, (hi, lo)) in sx.iter_mut().zip(self.value.iter().zip(&self.lo)) {
                        *o += weight * (hi - lo);
                    }
                    self.basis.values((x + s) / r, (y + h) / r, &mut self.value);
                    self.basis.values((x + s) / r, (y - h) / r, &mut self.lo);
                    for (o, (hi, lo)) in sy.iter_mut().zip(self.value.iter().zip(&self.lo)) {
                        *o += weight * (hi - lo);
                    }
                }
            }
        }
    }
}

/// The slopes a sensor would report for `wavefront` at each `(x_mm, y_mm)` lenslet centre
/// under `model`, in mrad (the forward model of [`fit_slopes`]).
pub fn model_slopes(
    wavefront: &Wavefront,
    centres_mm: &[(f64, f64)],
    model: SlopeModel,
) -> Vec<Lenslet> {
    let c = wavefront.coefficients_um();
    let count = c.len();
    let mut m = Model::new(count, wavefront.pupil_radius_mm(), model);
    let (mut sx, mut sy) = (vec![0.0; count], vec![0.0; count]);
    centres_mm
        .iter()
        .map(|&(x, y)| {
            m.slopes(x, y, &mut sx, &mut sy);
            Lenslet {
                x_mm: x,
                y_mm: y,
                slope_x_mrad: sx.iter().zip(c).map(|(a, b)| a * b).sum(),
                slope_y_mrad: sy.iter().zip(c).map(|(a, b)| a * b).sum(),
            }
        })
        .collect()
}

/// Lenslet centres on a square grid of `pitch_mm` centred on the pupil, keeping those whose
/// centre lies inside a pupil of `pupil_diameter_mm`.
pub fn square_grid(pupil_diameter_mm: f64, pitch_mm: f64) -> Vec<(f64, f64)> {
    let r = pupil_diameter_mm / 2.0;
    let half = (r / pitch_mm).ceil() as i64;
    let mut out = Vec::new();
    for iy in -half..=half {
        for ix in -half..=half {
            // Lenslet centres at half-pitch offsets, as on a sensor whose grid straddles the axis.
            let x = (ix as f64 + 0.5) * pitch_mm;
            let y = (iy as f64 + 0.5) * pitch_mm;
            if x.hypot(y) <= r {
                out.push((x, y));
            }
        }
    }
    out
}

/// Least-squares Zernike coefficients from lenslet slopes.
pub fn fit_slopes(lenslets: &[Lenslet], options: &FitOptions) -> Result<Fit, FitError> {
    let d = options.pupil_diameter_mm;
    if !(d.is_finite() && d > 0.0) {
        return Err(FitError::BadPupil(d));
    }
    if let SlopeModel::Averaged { pitch_mm } = options.model {
        if !(pitch_mm.is_finite() && pitch_mm > 0.0) {
            return Err(FitError::BadPitch(pitch_mm));
        }
    }
    let order = options.max_order;
    if order == 0 || order > MAX_RADIAL_ORDER {
        return Err(FitError::BadOrder(order));
    }
    if let Some(index) = lenslets.iter().position(|l| {
        ![l.x_mm, l.y_mm, l.slope_x_mrad, l.slope_y_mrad]
            .iter()
            .all(|v| v.is_finite())
    }) {
        return Err(FitError::NonFinite { index });
    }
    let radius = d / 2.0;
    let inside: Vec<&Lenslet> = lenslets
        .iter()
        .filter(|l| l.x_mm.hypot(l.y_mm) <= radius + EDGE_TOLERANCE_MM)
        .collect();
    let count = term_count(order);
    let unknowns = count - 1;
    if 2 * inside.len() < unknowns {
        return Err(FitError::TooFewLenslets {
            lenslets: inside.len(),
            unknowns,
            order,
        });
    }
    let rows = 2 * inside.len();
    let mut a = DMatrix::<f64>::zeros(rows, unknowns);
    let mut b = DVector::<f64>::zeros(rows);
    let mut model = Model::new(count, radius, options.model);
    let (mut sx, mut sy) = (vec![0.0; count], vec![0.0; count]);
    for (i, l) in inside.iter().enumerate() {
        model.slopes(l.x_mm, l.y_mm, &mut sx, &mut sy);
        for k in 0..unknowns {
            a[(2 * i, k)] = sx[k + 1];
            a[(2 * i + 1, k)] = sy[k + 1];
        }
        b[2 * i] = l.slope_x_mrad;
        b[2 * i + 1] = l.slope_y_mrad;
    }
    let svd = a.clone().svd(true, true);
    let s_max = svd.singular_values.max();
    let s_min = svd.singular_values.min();
    let condition = if s_min > 0.0 {
        s_max / s_min
    } else {
        f64::INFINITY
    };
    if s_min.is_nan() || s_min <= RANK_TOLERANCE * s_max {
        return Err(FitError::RankDeficient {
            unknowns,
            order,
            condition,
        });
    }
    let x = svd
        .solve(&b, 0.0)
        .expect("U and V were computed by the decomposition");
    let residual = &a * &x - &b;
    let residual_rms_mrad = (residual.norm_squared() / rows as f64).sqrt();
    let mut coefficients = vec![0.0; count];
    coefficients[1..].copy_from_slice(x.as_slice());
    Ok(Fit {
        wavefront: Wavefront::new(coefficients, d, options.wavelength_nm)?,
        residual_rms_mrad,
        lenslets_used: inside.len(),
        lenslets_dropped: lenslets.len() - inside.len(),
        condition_number: condition,
    })
}

#[cfg(test)]
#[path = "fit_tests.rs"]
mod tests;
