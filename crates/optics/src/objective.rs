//! Objective refraction: the sphero-cylinder a wavefront asks for, by five methods (Thibos,
//! Hong, Bradley & Applegate, J Vis 2004 4(4):9).
//!
//! - `minimum_rms`: the second-order Zernike terms (the least-squares sphero-cylinder,
//!   [`RefractionMethod::Zernike`]);
//! - `paraxial`: the wavefront's curvature at the pupil centre, all orders
//!   ([`RefractionMethod::HigherOrder`]);
//! - `vsotf`, `vsx`, `ns`: the lens that maximises that visual metric
//!   ([`crate::psf::visual`]) of the eye looking through it.
//!
//! Conventions: the result is the prescription that corrects the eye, in the sign convention of
//! [`crate::refraction`] (a myope gets a negative sphere; minus cylinder, axis in `[0, 180)`).
//! Applying a lens of power vector `P` removes its wavefront, `P`'s second-order Zernike terms
//! ([`PowerVector::to_zernike_um`]), from the eye's. The wavefront is taken over its own pupil
//! (rescale it first for a smaller one) with tilt removed. `wavelength_nm` is the wavelength
//! at which the eye is refracted: the wavefront, measured at its own wavelength, is moved there
//! by the chromatic eye's refraction change ([`refraction_shift_d`]), which adds to the
//! spherical equivalent of every method; the metrics are computed at `wavelength_nm`. So an
//! eye measured at 555 nm and refracted at 555 nm gets its own prescription back.
//!
//! The search (metric methods): a box in `(M, J0, J45)` around the midpoint of the
//! minimum-RMS and paraxial refractions, [`BOX_MARGIN_D`] wider than both (at most
//! [`MAX_BOX_HALF_D`] from the centre in `M`); a scan of `M` in steps of
//! [`COARSE_STEP_D`] through the centre, then a 3 x 3 grid of `(J0, J45)` at the best `M`;
//! then a Nelder-Mead simplex (steps of half the coarse step) kept inside a box of
//! [`REFINE_HALF_D`] about that best point, stopped when every vertex lies within
//! [`SEARCH_TOLERANCE_D`] of the best in each component or after [`MAX_EVALUATIONS`] PSFs
//! in all. Each stage samples the pupil once, for the steepest wavefront its box holds
//! (the small box needs far fewer samples), so within a stage the metric is one smooth
//! function of the lens.

use crate::psf::chromatic::refraction_shift_d;
use crate::psf::fourier::max_slope_mrad;
use crate::psf::options::WAVELENGTH_RANGE_NM;
use crate::psf::visual::{MetricEngine, Quadratic, Sampling, VisualError, VisualMetrics};
use crate::refraction::{PowerVector, RefractionMethod, SpheroCylinder};
use crate::wavefront::{Wavefront, WavefrontError};

/// Step of the coarse scan (diopters): a quarter diopter, the clinical step.
pub const COARSE_STEP_D: f64 = 0.25;
/// The search box reaches this far beyond the minimum-RMS and paraxial refractions (D).
pub const BOX_MARGIN_D: f64 = 0.5;
/// Half-width of the box the simplex refines in, about the coarse stage's best (D): a
/// coarse step and a half, so that it holds the optimum the coarse grid brackets.
pub const REFINE_HALF_D: f64 = 0.375;
/// Largest half-width of the search box in `M` (D): bounds the sampling the box needs.
pub const MAX_BOX_HALF_D: f64 = 3.0;
/// The simplex stops when all its vertices lie this close to the best one in each of `M`,
/// `J0`, `J45` (D), which keeps sphere and cylinder within 0.01 D of the optimum found.
pub const SEARCH_TOLERANCE_D: f64 = 0.002;
/// Most PSF evaluations one search may use.
pub const MAX_EVALUATIONS: usize = 300;

/// How the refraction is found.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ObjectiveMethod {
    /// Second-order Zernike terms ("minimum_rms").
    MinimumRms,
    /// Paraxial curvature, all orders ("paraxial").
    Paraxial,
    /// Maximum visual Strehl ratio in the frequency domain ("vsotf").
    Vsotf,
    /// Maximum visual Strehl ratio in the spatial domain ("vsx").
    Vsx,
    /// Maximum neural sharpness ("ns").
    NeuralSharpness,
}

impl ObjectiveMethod {
    /// Every method, closed forms first.
    pub const ALL: [ObjectiveMethod; 5] = [
        ObjectiveMethod::MinimumRms,
        ObjectiveMethod::Paraxial,
        ObjectiveMethod::Vsotf,
        ObjectiveMethod::Vsx,
        ObjectiveMethod::NeuralSharpness,
    ];

    /// The method's name in docs and JSON.
    pub fn name(self) -> &'static str {
        match self {
            ObjectiveMethod::MinimumRms => "minimum_rms",
            ObjectiveMethod::Paraxial => "paraxial",
            ObjectiveMethod::Vsotf => "vsotf",
            ObjectiveMethod::Vsx => "vsx",
            ObjectiveMethod::NeuralSharpness => "ns",
        }
    }

    /// The method of a name given by [`ObjectiveMethod::name`].
    pub fn from_name(name: &str) -> Option<ObjectiveMethod> {
        ObjectiveMethod::ALL.into_iter().find(|m| m.name() == name)
    }

    /// The metric this method maximises, `None` for the closed forms.
    fn metric(self, m: &VisualMetrics) -> Option<f64> {
        match self {
            ObjectiveMethod::MinimumRms | ObjectiveMethod::Paraxial => None,
            ObjectiveMethod::Vsotf => Some(m.vsotf),
            ObjectiveMethod::Vsx => Some(m.vsx),
            ObjectiveMethod::NeuralSharpness => Some(m.ns),
        }
    }
}

/// One method's refraction.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ObjectiveRefraction {
    /// The method.
    pub method: ObjectiveMethod,
    /// The correcting power vector (D).
    pub power: PowerVector,
    /// The same as a minus-cylinder prescription.
    pub rx: SpheroCylinder,
    /// The maximised metric at the refraction (metric methods only).
    pub metric: Option<f64>,
    /// PSFs the search computed (0 for the closed forms).
    pub evaluations: usize,
}

/// A refraction that cannot be computed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ObjectiveError {
    /// The refraction wavelength is outside the visible range.
    #[error("refraction wavelength {0} nm is outside {lo} to {hi} nm", lo = WAVELENGTH_RANGE_NM.0, hi = WAVELENGTH_RANGE_NM.1)]
    Wavelength(f64),
    /// The metrics cannot be sampled.
    #[error(transparent)]
    Visual(#[from] VisualError),
    /// A corrected wavefront could not be built.
    #[error(transparent)]
    Wavefront(#[from] WavefrontError),
}

/// The refraction of `wavefront_at_pupil` at `wavelength_nm` by `method` (module docs).
pub fn objective_refraction(
    wavefront_at_pupil: &Wavefront,
    wavelength_nm: f64,
    method: ObjectiveMethod,
) -> Result<ObjectiveRefraction, ObjectiveError> {
    let (lo, hi) = WAVELENGTH_RANGE_NM;
    if !(wavelength_nm.is_finite() && (lo..=hi).contains(&wavelength_nm)) {
        return Err(ObjectiveError::Wavelength(wavelength_nm));
    }
    let w = wavefront_at_pupil.without_tilt();
    let shift_d = refraction_shift_d(wavelength_nm, w.wavelength_nm());
    let closed = |m: RefractionMethod| {
        let p = PowerVector::from_wavefront(&w, m);
        PowerVector {
            m_d: p.m_d + shift_d,
            ..p
        }
    };
    let rms = closed(RefractionMethod::Zernike);
    let par = closed(RefractionMethod::HigherOrder);
    let done = |power: PowerVector, metric, evaluations| ObjectiveRefraction {
        method,
        power,
        rx: power.to_sphero_cylinder(),
        metric,
        evaluations,
    };
    match method {
        ObjectiveMethod::MinimumRms => return Ok(done(rms, None, 0)),
        ObjectiveMethod::Paraxial => return Ok(done(par, None, 0)),
        _ => {}
    }
    let mut evaluations = 0;
    let mut run = |bx: &SearchBox, stage: &mut dyn FnMut(&mut Score)| {
        let slope = bx.max_slope_mrad(&w, shift_d)?;
        let engine = MetricEngine::new(&w, wavelength_nm, 0.0, slope, Sampling::default())?;
        let mut score = |p: [f64; 3]| -> f64 {
            evaluations += 1;
            let q = Quadratic::lens_and_vergence(p[0], p[1], p[2], shift_d);
            method
                .metric(&engine.evaluate(q, false))
                .unwrap_or(f64::NAN)
        };
        stage(&mut score);
        Ok::<(), ObjectiveError>(())
    };
    // Coarse over the whole box, then the simplex in a small box sampled for it alone.
    let coarse_box = SearchBox::around(rms, par);
    let mut start = (coarse_box.centre, f64::NEG_INFINITY);
    run(&coarse_box, &mut |score| start = coarse(&coarse_box, score))?;
    let fine_box = SearchBox {
        centre: start.0,
        half: [REFINE_HALF_D; 3],
    };
    let mut found = start;
    run(&fine_box, &mut |score| {
        let budget = MAX_EVALUATIONS.saturating_sub(coarse_box.coarse_count());
        found = nelder_mead(&fine_box, (start.0, score(start.0)), score, budget);
    })?;
    let (best, value) = found;
    let power = PowerVector {
        m_d: best[0],
        j0_d: best[1],
        j45_d: best[2],
    };
    Ok(done(power, Some(value), evaluations))
}

/// A lens's score: the metric the search maximises.
type Score<'a> = dyn FnMut([f64; 3]) -> f64 + 'a;

/// Where the search may look: `centre +- half` in each of `(M, J0, J45)`.
#[derive(Debug, Clone, Copy, PartialEq)]
struct SearchBox {
    centre: [f64; 3],
    half: [f64; 3],
}

impl SearchBox {
    /// The box about the midpoint of two refractions, [`BOX_MARGIN_D`] beyond both, its `M`
    /// half-width a whole number of coarse steps.
    fn around(a: PowerVector, b: PowerVector) -> SearchBox {
        let (pa, pb) = ([a.m_d, a.j0_d, a.j45_d], [b.m_d, b.j0_d, b.j45_d]);
        let mut centre = [0.0; 3];
        let mut half = [0.0; 3];
        for i in 0..3 {
            centre[i] = 0.5 * (pa[i] + pb[i]);
            half[i] = (0.5 * (pa[i] - pb[i]).abs() + BOX_MARGIN_D).min(MAX_BOX_HALF_D);
        }
        half[0] = (half[0] / COARSE_STEP_D).ceil() * COARSE_STEP_D;
        SearchBox { centre, half }
    }

    /// Evaluations of the coarse stage in this box.
    fn coarse_count(&self) -> usize {
        2 * (self.half[0] / COARSE_STEP_D).round() as usize + 9
    }

    fn clamp(&self, p: [f64; 3]) -> [f64; 3] {
        let mut out = p;
        for i in 0..3 {
            out[i] = p[i].clamp(self.centre[i] - self.half[i], self.centre[i] + self.half[i]);
        }
        out
    }

    /// The steepest slope (mrad) of `w` at vergence `shift_d` corrected by any lens in the
    /// box: the slope's norm is convex in the lens, so its largest value lies at a corner.
    fn max_slope_mrad(&self, w: &Wavefront, shift_d: f64) -> Result<f64, WavefrontError> {
        let radius = w.pupil_radius_mm();
        let mut max: f64 = 0.0;
        for corner in 0..8 {
            let sign = |bit: usize| if corner >> bit & 1 == 1 { 1.0 } else { -1.0 };
            let lens = PowerVector {
                m_d: self.centre[0] + sign(0) * self.half[0] - shift_d,
                j0_d: self.centre[1] + sign(1) * self.half[1],
                j45_d: self.centre[2] + sign(2) * self.half[2],
            };
            let (c2m2, c20, c22) = lens.to_zernike_um(radius);
            let corrected = w
                .with_coefficient(3, w.coefficient_um(3) - c2m2)?
                .with_coefficient(4, w.coefficient_um(4) - c20)?
                .with_coefficient(5, w.coefficient_um(5) - c22)?;
            max = max.max(max_slope_mrad(&corrected, &[0.0]));
        }
        Ok(max)
    }
}

/// The best point of the coarse stage in `bx` and its score (module docs: scan, grid).
fn coarse(bx: &SearchBox, score: &mut dyn FnMut([f64; 3]) -> f64) -> ([f64; 3], f64) {
    let c = bx.centre;
    let mut best = (c, f64::NEG_INFINITY);
    let consider =
        |p: [f64; 3], best: &mut ([f64; 3], f64), score: &mut dyn FnMut([f64; 3]) -> f64| {
            let v = score(p);
            if v > best.1 {
                *best = (p, v);
            }
        };
    let steps = (bx.half[0] / COARSE_STEP_D).round() as i64;
    for k in -steps..=steps {
        consider(
            [c[0] + k as f64 * COARSE_STEP_D, c[1], c[2]],
            &mut best,
            score,
        );
    }
    let m = best.0[0];
    for a in -1..=1 {
        for b in -1..=1 {
            if (a, b) != (0, 0) {
                let p = [
                    m,
                    c[1] + a as f64 * COARSE_STEP_D,
                    c[2] + b as f64 * COARSE_STEP_D,
                ];
                consider(bx.clamp(p), &mut best, score);
            }
        }
    }
    best
}

/// Nelder-Mead maximisation from `start` (its score known) with a simplex of half a coarse
/// step, inside `bx`, for at most `budget` evaluations.
fn nelder_mead(
    bx: &SearchBox,
    start: ([f64; 3], f64),
    score: &mut dyn FnMut([f64; 3]) -> f64,
    budget: usize,
) -> ([f64; 3], f64) {
    let mut used = 0;
    let mut eval = |p: [f64; 3], used: &mut usize| {
        *used += 1;
        let p = bx.clamp(p);
        (p, score(p))
    };
    let mut simplex = vec![start];
    for i in 0..3 {
        let mut p = start.0;
        // Step inward where the start sits on the box's upper face.
        let up = p[i] + 0.5 * COARSE_STEP_D <= bx.centre[i] + bx.half[i];
        p[i] += if up { 0.5 } else { -0.5 } * COARSE_STEP_D;
        simplex.push(eval(p, &mut used));
    }
    let lerp = |a: [f64; 3], b: [f64; 3], t: f64| {
        [
            a[0] + t * (b[0] - a[0]),
            a[1] + t * (b[1] - a[1]),
            a[2] + t * (b[2] - a[2]),
        ]
    };
    loop {
        simplex.sort_by(|a, b| b.1.total_cmp(&a.1));
        let top = simplex[0].0;
        let spread = simplex[1..]
            .iter()
            .flat_map(|v| (0..3).map(move |i| (v.0[i] - top[i]).abs()))
            .fold(0.0, f64::max);
        if spread < SEARCH_TOLERANCE_D || used + 3 > budget {
            break;
        }
        let mut centroid = [0.0; 3];
        for v in &simplex[..3] {
            for (c, x) in centroid.iter_mut().zip(v.0) {
                *c += x / 3.0;
            }
        }
        let worst = simplex[3];
        let r = eval(lerp(centroid, worst.0, -1.0), &mut used);
        if r.1 > simplex[0].1 {
            let e = eval(lerp(centroid, worst.0, -2.0), &mut used);
            simplex[3] = if e.1 > r.1 { e } else { r };
        } else if r.1 > simplex[2].1 {
            simplex[3] = r;
        } else {
            let (toward, t) = if r.1 > worst.1 {
                (r.0, 0.5)
            } else {
                (worst.0, 0.5)
            };
            let k = eval(lerp(centroid, toward, t), &mut used);
            if k.1 > r.1.max(worst.1) {
                simplex[3] = k;
            } else {
                let b = simplex[0].0;
                for v in simplex.iter_mut().skip(1) {
                    *v = eval(lerp(b, v.0, 0.5), &mut used);
                }
            }
        }
    }
    simplex.sort_by(|a, b| b.1.total_cmp(&a.1));
    simplex[0]
}

#[cfg(test)]
#[path = "objective_tests.rs"]
mod tests;
