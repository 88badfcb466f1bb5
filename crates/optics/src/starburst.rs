//! Starbursts: the radial streaks a point of light shows at night, from diffraction at thin
//! structures in the eye's aperture (Ritschel, Ihrke, Frisvad, Coppens, Myszkowski & Seidel,
//! "Temporal glare: real-time dynamic simulation of the scattering in the human eye",
//! Computer Graphics Forum (Eurographics) 2009). Off by default in vsi; a clinician shows it
//! when a patient reports starbursts.
//!
//! # Model
//!
//! The light entering the eye passes the pupil disc `P` and then the crystalline lens, whose
//! structure is not perfectly clear. The real aperture is `a = P M`, with `M` a transmission
//! pattern of thin attenuating features, each drawn as a line with a Gaussian opacity profile
//! across it:
//!
//! - the lens's Y-shaped suture: three arms from the centre, 120 degrees apart
//!   ([`SUTURE_ARM_ANGLES_DEG`]), where the fibres of the lens meet;
//! - the lens fibres: [`FIBRE_COUNT`] thin radial lines at random angles, each starting at a
//!   random radius and running out past the pupil margin;
//! - the pupil margin: the iris edge is not a perfect circle; its radius departs from the
//!   nominal one by a few micrometres, a random, zero-mean function of the angle.
//!
//! Babinet's principle splits the far field of the structured aperture: with `D = P - a` (the
//! light the structures take away, signed where the margin bulges past the circle),
//! `FT(a) = FT(P) - FT(D)`. `|FT(P)|^2` is the ordinary PSF, which vsi already computes from
//! the wavefront, and `|FT(D)|^2` is the starburst. A long thin line diffracts into a streak
//! perpendicular to itself, as long as `lambda` over the line's width and as thin as `lambda`
//! over its length, so radial lines give radial streaks at right angles to them. The cross
//! term `-2 Re(FT(P) FT(D)*)` lives where `FT(P)` does, in the Airy core, and dims it; this
//! module leaves it (and the structures' own light inside [`CORE_AIRY_RADII`] Airy radii) to
//! the core, so that the kernel adds streaks, not a second core.
//!
//! By Parseval the structures scatter `sum D^2` of the light, a few percent here. The kernel
//! is normalised to the light the structured aperture passes (`sum a^2`), so that a renderer
//! that adds it to the core PSF as `(1 - fraction) core + kernel` conserves energy.
//!
//! The kernel is diffraction-limited: the wavefront is not applied to `D`, so an aberrated
//! eye's streaks are as sharp as an ideal eye's (a renderer may blur them with the core PSF).
//!
//! # Physical scaling
//!
//! The structures are fixed in millimetres on the lens and at the iris edge (they belong to
//! the eye, not to the pupil): a larger pupil uncovers more of the same lens. Streak length is
//! set by the line width over the wavelength, so it does not change with the pupil and grows
//! in proportion to the wavelength. The streaks' share of the light changes little with the
//! pupil: radial lines cover a smaller share of a larger disc, but a larger disc uncovers more
//! fibre starts (2.2 % of the light at 3 and 4 mm, 2.1 % at 6 mm, 1.8 % at 8 mm, seed 0).
//! Scaling the widths with the pupil instead would shorten the streaks as the pupil dilates,
//! which no optics of a fixed lens does.
//!
//! # Sampling
//!
//! The Gaussian profiles have no sharp edges, so their spectrum falls off quickly: pupil
//! samples at most [`MAX_DX_PER_SIGMA`] profile widths apart alias 4e-4 of the streak light.
//! The far field is sampled at an odd fraction `1 / q` of the output pixel, at most a third of
//! it and at most the intensity Nyquist step `lambda / (2 p)` (`p` the sampled extent, the
//! pupil plus the margin's reach), so that each output pixel is the sum of the `q x q` fine
//! samples centred on it. The FFT length is capped at [`MAX_FFT`]; requests that need more are
//! refused before any allocation. Only the pupil's rows and half the window's columns are
//! transformed (the intensity of a real aperture is centro-symmetric).
//!
//! The model's numbers (counts, widths, opacities) are modelling choices, picked to give
//! streaks a few degrees long at 6 mm and a few percent of the light; Ritschel et al. describe
//! the structures only qualitatively. See `docs/starburst.md`.

use rayon::prelude::*;
use realfft::RealFftPlanner;
use rustfft::num_complex::Complex64;
use rustfft::FftPlanner;

use crate::psf::chromatic::RGB_WAVELENGTHS_NM;
use crate::psf::options::MRAD_PER_ARCMIN;
use crate::psf::smooth::length_for;

pub mod structure;
use structure::Aperture;
pub use structure::{LensStructure, Line};

/// Lens fibres drawn. Modelling choice: Ritschel et al. draw "many" radial fibres without a
/// number; 120 gives a dense star of distinct thin spokes and, with [`FIBRE_OPACITY`], about
/// 2 % of the light at a 6 mm pupil.
pub const FIBRE_COUNT: usize = 120;
/// Standard deviation of a fibre's Gaussian opacity profile across it (um): a full width at
/// half maximum of 11.8 um, about the width of a lens fibre (modelling choice). It sets the
/// streak length: intensity `exp(-(2 pi sigma theta / lambda)^2)`, down to 1 % at 2.2 degrees
/// at 555 nm.
pub const FIBRE_SIGMA_UM: f64 = 5.0;
/// Peak opacity (one minus the amplitude transmission) on a fibre's axis (modelling choice).
pub const FIBRE_OPACITY: f64 = 0.5;
/// Range of the radius (mm) where a fibre starts, drawn uniformly; it then runs outward past
/// any pupil. Modelling choice: fibres fan out from the suture region.
pub const FIBRE_START_RANGE_MM: (f64, f64) = (0.3, 2.5);
/// Directions of the suture's arms (degrees, ANSI: counterclockwise from the examiner's
/// right): the erect Y of the anterior lens suture.
pub const SUTURE_ARM_ANGLES_DEG: [f64; 3] = [30.0, 150.0, 270.0];
/// Length of each suture arm from the centre (mm; modelling choice).
pub const SUTURE_ARM_MM: f64 = 2.5;
/// Standard deviation of the suture's opacity profile (um): wider than a fibre, so its three
/// (six-pointed) streaks are shorter (modelling choice).
pub const SUTURE_SIGMA_UM: f64 = 8.0;
/// Peak opacity on the suture's axis (modelling choice).
pub const SUTURE_OPACITY: f64 = 0.8;
/// RMS departure of the iris edge from the circle (um; modelling choice).
pub const MARGIN_RMS_UM: f64 = 8.0;
/// Angular harmonics of the margin's departure, lowest and highest; amplitude `1 / m`, random
/// phases (modelling choice: ripples 0.3 to 3 mm long along the edge of a 6 mm pupil).
pub const MARGIN_HARMONICS: (usize, usize) = (6, 60);
/// Standard deviation of the blur of the iris edge (um), for the nominal and the real edge
/// alike, so that their difference has no hard edge to alias.
pub const MARGIN_EDGE_SIGMA_UM: f64 = 5.0;

/// Largest FFT length (a `MAX_FFT`-point row and column transform): at 4096 the run stays
/// near a second on two cores (`docs/starburst.md`).
pub const MAX_FFT: usize = 4096;
/// Pupil samples are at most this many of the narrowest profile's sigma apart: the Gaussian
/// spectrum beyond the sampling's Nyquist frequency then holds 4e-4 of the light.
pub const MAX_DX_PER_SIGMA: f64 = 1.25;
/// Fewest fine far-field samples per output pixel and axis.
pub const MIN_FINE_PER_PX: f64 = 3.0;
/// Radius, in Airy radii `1.22 lambda / p`, inside which the kernel's light is left to the
/// core.
pub const CORE_AIRY_RADII: f64 = 3.0;
/// Pupils accepted (mm): above 0, at most 10.
pub const PUPIL_RANGE_MM: (f64, f64) = (0.0, 10.0);
/// Wavelengths accepted (nm).
pub const WAVELENGTH_RANGE_NM: (f64, f64) = (350.0, 800.0);
/// Widest line profile accepted in a custom structure (um, sigma): a millimetre-wide line is
/// no thin structure, and its streak would sit inside the core.
pub const MAX_SIGMA_UM: f64 = 1000.0;
/// Largest output pixel accepted (arcmin).
pub const MAX_ARCMIN_PER_PX: f64 = 60.0;
/// A profile is evaluated out to this many sigma; beyond, its opacity (below 4e-6 of the
/// peak) is dropped.
const PROFILE_CUTOFF_SIGMAS: f64 = 5.0;
/// Beyond this many edge sigmas from the margin, a soft edge is flat: the normal distribution
/// function used for it returns exactly 0 or 1 there.
const EDGE_FLAT_SIGMAS: f64 = 8.5;
/// Entries of the margin's departure table (one turn), interpolated linearly.
const MARGIN_TABLE: usize = 4096;
/// Airy radius in units of `lambda / p`.
const AIRY_FIRST_ZERO: f64 = 1.22;

/// A starburst kernel: the streaks only, the core's light left to the ordinary PSF.
#[derive(Debug, Clone, PartialEq)]
pub struct StarburstPsf {
    /// Side in pixels (odd), `2 round(max_radius / arcmin_per_px) + 1`.
    pub size: usize,
    /// Angular size of one pixel (arcmin).
    pub arcmin_per_px: f64,
    /// Pupil diameter (mm).
    pub pupil_mm: f64,
    /// Wavelength (nm).
    pub wavelength_nm: f64,
    /// `size x size` samples, row-major in image orientation (row 0 at the top, columns to
    /// the subject's right, centred on `(size / 2, size / 2)`), summing to `fraction`.
    pub values: Vec<f64>,
    /// Light in the kernel, as a fraction of the light the structured aperture passes.
    pub fraction: f64,
    /// All light the structures diffract (Parseval, `sum D^2 / sum a^2`): `fraction` plus
    /// [`StarburstPsf::in_core`] plus what falls outside the window.
    pub scattered: f64,
    /// Of `scattered`, the part inside [`StarburstPsf::core_radius_arcmin`], left to the core.
    pub in_core: f64,
    /// Radius of the region left to the core (arcmin), [`CORE_AIRY_RADII`] Airy radii.
    pub core_radius_arcmin: f64,
    /// Light the structured aperture passes over that of the clean disc, `sum a^2 / sum P^2`.
    pub transmission: f64,
    /// FFT length used.
    pub fft_len: usize,
}

impl StarburstPsf {
    /// Index of the centre row and column.
    pub fn center(&self) -> usize {
        self.size / 2
    }

    /// Sample at `(row, col)`.
    pub fn at(&self, row: usize, col: usize) -> f64 {
        self.values[row * self.size + col]
    }

    /// Of `scattered`, the part beyond the window.
    pub fn outside_window(&self) -> f64 {
        (self.scattered - self.fraction - self.in_core).max(0.0)
    }
}

/// A starburst that cannot be computed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StarburstError {
    /// An argument outside its range (the argument, its value and the range).
    #[error("{field} = {value} is out of range ({range})")]
    OutOfRange {
        /// The argument.
        field: &'static str,
        /// Its value.
        value: f64,
        /// The range it must be in.
        range: String,
    },
    /// The FFT the request needs is longer than [`MAX_FFT`].
    #[error("{field} = {value} needs an FFT of {needed} x {needed} (limit {limit}): use a smaller radius or coarser pixels")]
    TooLarge {
        /// The argument that drove the length up.
        field: &'static str,
        /// Its value.
        value: f64,
        /// The length needed (`usize::MAX` when beyond counting).
        needed: usize,
        /// The largest allowed.
        limit: usize,
    },
}

/// The starburst of the model eye for `seed` at one wavelength: pupil `pupil_mm`, output
/// pixels of `arcmin_per_px`, a window reaching `max_radius_arcmin` from the axis.
pub fn starburst_psf(
    pupil_mm: f64,
    wavelength_nm: f64,
    arcmin_per_px: f64,
    max_radius_arcmin: f64,
    seed: u64,
) -> Result<StarburstPsf, StarburstError> {
    starburst_psf_of(
        &LensStructure::eye(seed),
        pupil_mm,
        wavelength_nm,
        arcmin_per_px,
        max_radius_arcmin,
    )
}

/// [`starburst_psf`] at the three display primaries, [`RGB_WAVELENGTHS_NM`] (red, green,
/// blue), on one structure and one window.
pub fn starburst_rgb(
    pupil_mm: f64,
    arcmin_per_px: f64,
    max_radius_arcmin: f64,
    seed: u64,
) -> Result<[StarburstPsf; 3], StarburstError> {
    let structure = LensStructure::eye(seed);
    let one = |nm| starburst_psf_of(&structure, pupil_mm, nm, arcmin_per_px, max_radius_arcmin);
    let [r, g, b] = RGB_WAVELENGTHS_NM;
    Ok([one(r)?, one(g)?, one(b)?])
}

/// The starburst of a given structure (see [`starburst_psf`]); its lines are checked first:
/// finite angle, `start_mm <= end_mm`, sigma in `(0, MAX_SIGMA_UM]`, opacity in `[0, 1]`.
pub fn starburst_psf_of(
    structure: &LensStructure,
    pupil_mm: f64,
    wavelength_nm: f64,
    arcmin_per_px: f64,
    max_radius_arcmin: f64,
) -> Result<StarburstPsf, StarburstError> {
    for line in &structure.lines {
        let bad = |field, value, range: &str| {
            Err(StarburstError::OutOfRange {
                field,
                value,
                range: range.to_string(),
            })
        };
        if !line.angle_rad.is_finite() {
            return bad("line.angle_rad", line.angle_rad, "finite");
        }
        if line.start_mm.is_nan() || line.end_mm.is_nan() || line.start_mm > line.end_mm {
            return bad("line.start_mm", line.start_mm, "at most line.end_mm");
        }
        check("line.sigma_um", line.sigma_um, 0.0, MAX_SIGMA_UM)?;
        if !(0.0..=1.0).contains(&line.opacity) {
            return bad("line.opacity", line.opacity, "[0, 1]");
        }
    }
    compute(
        structure,
        pupil_mm,
        wavelength_nm,
        arcmin_per_px,
        max_radius_arcmin,
        CORE_AIRY_RADII,
    )
}

/// `value` if finite and in `(lo, hi]`, else the argument named with its range.
fn check(field: &'static str, value: f64, lo: f64, hi: f64) -> Result<f64, StarburstError> {
    if value.is_finite() && value > lo && value <= hi {
        Ok(value)
    } else {
        Err(StarburstError::OutOfRange {
            field,
            value,
            range: format!("({lo}, {hi}]"),
        })
    }
}

/// Where the samples lie: FFT length `n`, `q` fine samples per output pixel and axis, fine
/// far-field step (mrad), pupil spacing (mm), pupil samples from `-half` to `half`.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Layout {
    n: usize,
    q: usize,
    size: usize,
    fine_mrad: f64,
    dx_mm: f64,
    half: usize,
}

fn layout(
    structure: &LensStructure,
    pupil_mm: f64,
    lambda_nm: f64,
    arcmin_per_px: f64,
    max_radius_arcmin: f64,
) -> Result<Layout, StarburstError> {
    let too_large = |field, value, needed| StarburstError::TooLarge {
        field,
        value,
        needed,
        limit: MAX_FFT,
    };
    let radius_px = length_for(max_radius_arcmin / arcmin_per_px - 0.5);
    if radius_px == 0 {
        return Err(StarburstError::OutOfRange {
            field: "max_radius_arcmin",
            value: max_radius_arcmin,
            range: format!("above half a pixel, {}", 0.5 * arcmin_per_px),
        });
    }
    let size = radius_px.saturating_mul(2).saturating_add(1);
    let s = arcmin_per_px * MRAD_PER_ARCMIN;
    // The samples reach past the pupil by the margin's departure and its soft edge.
    let reach_mm = 0.5 * pupil_mm
        + (structure.margin_reach_um() + EDGE_FLAT_SIGMAS * MARGIN_EDGE_SIGMA_UM) * 1e-3;
    // The intensity's Nyquist step for that extent, lambda / (4 reach), in mrad (nm / mm =
    // 1e-6 rad); it also makes the FFT period twice the extent, so the samples never wrap.
    let nyquist = 0.25 * lambda_nm / reach_mm * 1e-3;
    let fine_max = nyquist.min(s / MIN_FINE_PER_PX);
    let mut q = length_for(s / fine_max).max(1);
    if q.is_multiple_of(2) {
        q += 1;
    }
    let fine = s / q as f64;
    let dx_max_mm = MAX_DX_PER_SIGMA * structure.min_sigma_um() * 1e-3;
    // n dx = lambda / fine: nm / mrad = 1e-3 mm.
    let for_sampling = length_for(lambda_nm * 1e-3 / (fine * dx_max_mm));
    let for_window = size.saturating_add(2).saturating_mul(q);
    let needed = next_fast_len(for_sampling.max(for_window)).unwrap_or(usize::MAX);
    if needed > MAX_FFT {
        let sigma = structure.min_sigma_um();
        return Err(if for_window >= for_sampling {
            too_large("max_radius_arcmin", max_radius_arcmin, needed)
        } else if sigma < MARGIN_EDGE_SIGMA_UM {
            // A custom line narrower than the model's asked for the fine pupil samples.
            too_large("line.sigma_um", sigma, needed)
        } else {
            too_large("arcmin_per_px", arcmin_per_px, needed)
        });
    }
    let dx_mm = lambda_nm * 1e-3 / (needed as f64 * fine);
    let half = (reach_mm / dx_mm).ceil() as usize;
    debug_assert!(2 * half < needed);
    Ok(Layout {
        n: needed,
        q,
        size,
        fine_mrad: fine,
        dx_mm,
        half,
    })
}

/// Smallest `2^a 3^b >= n` with `a >= 1`, or `None` when none fits in a `usize`. The
/// odd 7-smooth lengths `next_smooth` may pick run twice as slowly in rustfft (2205 points:
/// 52 to 70 us, 2304: 34 us), and an even length halves the real row transforms; these
/// lengths lie at most 12.5 % apart above 2048.
fn next_fast_len(n: usize) -> Option<usize> {
    let mut best: Option<usize> = None;
    let mut p3: usize = 1;
    loop {
        let Some(mut k) = p3.checked_mul(2) else {
            return best;
        };
        while k < n {
            match k.checked_mul(2) {
                Some(next) => k = next,
                None => break,
            }
        }
        if k >= n && best.is_none_or(|b| k < b) {
            best = Some(k);
        }
        match p3.checked_mul(3) {
            Some(next) if next / 3 < n => p3 = next,
            _ => return best,
        }
    }
}

/// The starburst with the light inside `core_airy_radii` Airy radii left to the core (0 keeps
/// it all).
pub(crate) fn compute(
    structure: &LensStructure,
    pupil_mm: f64,
    wavelength_nm: f64,
    arcmin_per_px: f64,
    max_radius_arcmin: f64,
    core_airy_radii: f64,
) -> Result<StarburstPsf, StarburstError> {
    check("pupil_mm", pupil_mm, PUPIL_RANGE_MM.0, PUPIL_RANGE_MM.1)?;
    let (lo, hi) = WAVELENGTH_RANGE_NM;
    if !(wavelength_nm.is_finite() && (lo..=hi).contains(&wavelength_nm)) {
        return Err(StarburstError::OutOfRange {
            field: "wavelength_nm",
            value: wavelength_nm,
            range: format!("[{lo}, {hi}]"),
        });
    }
    check("arcmin_per_px", arcmin_per_px, 0.0, MAX_ARCMIN_PER_PX)?;
    check("max_radius_arcmin", max_radius_arcmin, 0.0, f64::INFINITY)?;
    let lay = layout(
        structure,
        pupil_mm,
        wavelength_nm,
        arcmin_per_px,
        max_radius_arcmin,
    )?;
    let field = Aperture::sample(structure, 0.5 * pupil_mm, lay.half, lay.dx_mm);
    let kernel = far_field(&field.d, &lay);
    let norm = (lay.n as f64).powi(2) * field.a2;
    let core_mrad = core_airy_radii * AIRY_FIRST_ZERO * wavelength_nm / pupil_mm * 1e-3;
    let (values, in_core) = bin(&kernel, &lay, core_mrad, norm);
    Ok(StarburstPsf {
        size: lay.size,
        arcmin_per_px,
        pupil_mm,
        wavelength_nm,
        fraction: values.iter().sum(),
        values,
        scattered: field.d2 / field.a2,
        in_core,
        core_radius_arcmin: core_mrad / MRAD_PER_ARCMIN,
        transmission: field.a2 / field.p2,
        fft_len: lay.n,
    })
}

/// `|FFT(d)|^2` on the window's fine grid: for FFT column `kx` in `0..=h` (h the window's
/// fine half-width), the values at rows `ky = -h..=h`; the other half is the mirror image.
fn far_field(d: &[f64], lay: &Layout) -> Vec<Vec<f64>> {
    let n = lay.n;
    let side = 2 * lay.half + 1;
    let h = (lay.size * lay.q) / 2;
    let r2c = RealFftPlanner::<f64>::new().plan_fft_forward(n);
    let cols = h + 1;
    let mut rows = vec![Complex64::new(0.0, 0.0); side * cols];
    rows.par_chunks_mut(cols).enumerate().for_each_init(
        || {
            (
                r2c.make_input_vec(),
                r2c.make_output_vec(),
                r2c.make_scratch_vec(),
            )
        },
        |(input, output, scratch), (iy, out)| {
            input.iter_mut().for_each(|v| *v = 0.0);
            for ix in 0..side {
                input[(ix + n - lay.half) % n] = d[iy * side + ix];
            }
            r2c.process_with_scratch(input, output, scratch)
                .expect("buffers made by the plan");
            out.copy_from_slice(&output[..cols]);
        },
    );
    let fft = FftPlanner::<f64>::new().plan_fft_forward(n);
    (0..cols)
        .into_par_iter()
        .map_init(
            || {
                (
                    vec![Complex64::new(0.0, 0.0); n],
                    vec![Complex64::new(0.0, 0.0); fft.get_inplace_scratch_len()],
                )
            },
            |(buf, scratch), kx| {
                buf.iter_mut().for_each(|b| *b = Complex64::new(0.0, 0.0));
                for iy in 0..side {
                    buf[(iy + n - lay.half) % n] = rows[iy * cols + kx];
                }
                fft.process_with_scratch(buf, scratch);
                (0..=2 * h)
                    .map(|k| buf[(k + n - h) % n].norm_sqr())
                    .collect()
            },
        )
        .collect()
}

/// Sums the fine samples into output pixels in image orientation, dividing by `norm`; those
/// within `core_mrad` of the axis are summed apart (returned second) instead.
fn bin(columns: &[Vec<f64>], lay: &Layout, core_mrad: f64, norm: f64) -> (Vec<f64>, f64) {
    let size = lay.size;
    let q = lay.q;
    let h = (size * q) / 2;
    let core2 = (core_mrad / lay.fine_mrad).powi(2);
    // One output column at a time, each fine column read in order (the FFT's columns are the
    // image's columns), in parallel; the partial sums are added in column order so that the
    // bits do not depend on the thread count.
    let parts: Vec<(Vec<f64>, f64)> = (0..size)
        .into_par_iter()
        .map(|pc| {
            let mut out = vec![0.0; size];
            let mut in_core = 0.0;
            for fc in pc * q..(pc + 1) * q {
                // Column offset j is theta_x = -j fine, FFT column kx = -j; row offset i is
                // theta_y = -i fine, FFT row ky = -i (stored at h + ky). For j > 0 the
                // intensity is read at (-kx, -ky), by centro-symmetry.
                let j = fc as i64 - h as i64;
                let col = &columns[j.unsigned_abs() as usize];
                let at = |fr: usize| if j <= 0 { col[2 * h - fr] } else { col[fr] };
                let near_axis = ((j * j) as f64) < core2;
                for fr in 0..size * q {
                    let v = at(fr);
                    let i = fr as i64 - h as i64;
                    if near_axis && ((i * i + j * j) as f64) < core2 {
                        in_core += v;
                    } else {
                        out[fr / q] += v;
                    }
                }
            }
            (out, in_core)
        })
        .collect();
    let mut values = vec![0.0; size * size];
    let mut in_core = 0.0;
    for (pc, (col, core)) in parts.iter().enumerate() {
        for (pr, v) in col.iter().enumerate() {
            values[pr * size + pc] = v / norm;
        }
        in_core += core / norm;
    }
    (values, in_core)
}

#[cfg(test)]
mod tests;
