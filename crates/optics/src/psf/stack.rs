//! Computing PSFs: one, a depth stack, or an RGB triple, with the method chosen once.
//!
//! A [`PsfEngine`] is built for an eye, the options, an output grid and the depths it will
//! be asked for. Building it does the work every depth shares: the rescaled wavefront, the
//! pupil samples and FFT plan (wave) or the ray slopes (geometric). Each depth is then one
//! FFT pass or one splat. The method is chosen once for the whole engine so that every
//! plane of a stack (and every channel of an RGB triple) is computed the same way.
//!
//! `auto` rule: the wave method is used when the fine-grid FFT length
//! ([`crate::psf::fourier::Layout`], 1.5 x the Nyquist rate: the rule predates the Nyquist
//! engine and keeps its choices) for the most defocused depth of the stack and the shortest
//! wavelength is at most [`AUTO_MAX_FFT`]; beyond that
//! the PSF is dominated by geometric blur (the rays spread over more than `AUTO_MAX_FFT / 2.5`
//! fine samples, i.e. hundreds of diffraction widths) and the geometric method is used.
//!
//! Depth order: [`depth_planes`] returns dioptric distances from the farthest (smallest `D`)
//! to the nearest, the order in which layers are composited.

use std::sync::Arc;

use crate::eye::Eye;
use crate::psf::chromatic::RGB_WAVELENGTHS_NM;
use crate::psf::fourier::{
    max_slope_mrad, FourierEngine, Layout, WaveOutput, AUTO_MAX_FFT, MAX_FFT,
};
use crate::psf::geometric::RaySet;
use crate::psf::nyquist::NyquistEngine;
use crate::psf::options::{
    check_range, ComputeError, Grid, Method, MethodUsed, PsfOptions, Resolved, WaveEngine,
    MAX_VERGENCE_D,
};
use crate::psf::Psf;
use crate::zernike::Mode;

/// The seed's depth resolution: two pupil-edge rays may diverge by this angle between planes
/// (1 arcmin, in rad).
pub const DEPTH_THETA_RAD: f64 = std::f64::consts::PI / (180.0 * 60.0);
/// Most planes a depth stack may hold.
pub const MAX_PLANES: usize = 10_000;

/// Default plane spacing `dD = Theta / p` (diopters) for a pupil of `pupil_mm`.
pub fn default_spacing_d(pupil_mm: f64) -> f64 {
    DEPTH_THETA_RAD / (pupil_mm * 1e-3)
}

/// Dioptric distances from `far_d` to `near_d` (diopters, `far_d <= near_d`) at constant
/// spacing `spacing_d` (default [`default_spacing_d`] of `pupil_mm`), farthest first. The
/// planes start at `far_d`; the last is the first that reaches `near_d`.
pub fn depth_planes(
    far_d: f64,
    near_d: f64,
    spacing_d: Option<f64>,
    pupil_mm: f64,
) -> Result<Vec<f64>, ComputeError> {
    check_range("far_D", far_d, -MAX_VERGENCE_D, MAX_VERGENCE_D, false)?;
    check_range("near_D", near_d, far_d, MAX_VERGENCE_D, false)?;
    let step = match spacing_d {
        Some(s) => check_range("spacing_D", s, 0.0, MAX_VERGENCE_D, true)?,
        None => default_spacing_d(check_range("pupil_mm", pupil_mm, 0.0, 10.0, true)?),
    };
    // A span that is a whole number of steps up to rounding gets exactly that many.
    let steps = ((near_d - far_d) / step - 1e-9).ceil().max(0.0) as usize;
    if steps + 1 > MAX_PLANES {
        return Err(ComputeError::OutOfRange {
            field: "planes",
            value: (steps + 1) as f64,
            range: format!("[1, {MAX_PLANES}]"),
        });
    }
    Ok((0..=steps).map(|i| far_d + i as f64 * step).collect())
}

/// A computed PSF with how it was made and the figures that need its internals.
#[derive(Debug, Clone, PartialEq)]
pub struct ComputedPsf {
    /// The PSF.
    pub psf: Psf,
    /// Method used.
    pub method: MethodUsed,
    /// Object distance (diopters).
    pub object_diopters: f64,
    /// Accommodation (diopters).
    pub accommodation_diopters: f64,
    /// Defocus vergence `V = D - A + dRx(lambda)` applied (diopters).
    pub vergence_d: f64,
    /// Wavelength (nm).
    pub wavelength_nm: f64,
    /// Pupil diameter used (mm).
    pub pupil_mm: f64,
    /// Vision-science Strehl: PSF peak over the diffraction-limited peak, on a grid that
    /// resolves the peak (wave). For geometric PSFs it is the ray density of the brightest
    /// output pixel over the diffraction-limited peak, capped at 1 (no diffraction: only
    /// meaningful for strongly aberrated eyes). `None` when not asked for.
    pub strehl: Option<f64>,
    /// Centre intensity over the diffraction-limited centre, from the pupil function.
    pub strehl_center: f64,
    /// RMS of the effective wavefront (um): the wavefront used, depth and chromatic
    /// defocus included, piston excluded, tilt excluded unless kept.
    pub rms_um: f64,
    /// FFT length (wave).
    pub fft_len: Option<usize>,
    /// Fine samples per output pixel side (wave).
    pub fine_per_px: Option<usize>,
    /// Rays traced (geometric).
    pub rays: Option<usize>,
    /// Largest pupil phase step between neighbouring samples (rad, wave; below pi by
    /// construction, refused above).
    pub max_phase_step_rad: Option<f64>,
}

/// One wavelength of an engine.
#[derive(Debug)]
struct Channel {
    resolved: Resolved,
    wave: Option<Wave>,
}

/// A channel's Fourier engine.
#[derive(Debug)]
enum Wave {
    Nyquist(NyquistEngine),
    FineGrid(FourierEngine),
}

impl Wave {
    fn compute(&self, v_d: f64, strehl: bool) -> Result<WaveOutput, ComputeError> {
        match self {
            Wave::Nyquist(e) => e.compute(v_d, strehl),
            Wave::FineGrid(e) => e.compute(v_d, strehl),
        }
    }

    /// FFT length and samples a pixel.
    fn sampling(&self) -> (usize, usize) {
        match self {
            Wave::Nyquist(e) => (e.layout().n, e.layout().q),
            Wave::FineGrid(e) => (e.layout().n, e.layout().q),
        }
    }
}

/// PSFs of one eye on one grid for a set of depths and wavelengths, with the shared work done
/// once.
#[derive(Debug)]
pub struct PsfEngine {
    grid: Grid,
    method: MethodUsed,
    channels: Vec<Channel>,
    rays: Option<Arc<RaySet>>,
}

impl PsfEngine {
    /// An engine at the options' wavelength for objects at `depths_d` (diopters; the options'
    /// own `object_diopters` is added to the list when it is empty).
    pub fn new(
        eye: &Eye,
        opts: &PsfOptions,
        grid: Grid,
        depths_d: &[f64],
    ) -> Result<PsfEngine, ComputeError> {
        Self::sharing_rays(eye, opts, grid, depths_d, false, None)
    }

    /// An engine with three channels at the display primaries [`RGB_WAVELENGTHS_NM`]
    /// (red, green, blue); the options' wavelength is not used.
    pub fn rgb(
        eye: &Eye,
        opts: &PsfOptions,
        grid: Grid,
        depths_d: &[f64],
    ) -> Result<PsfEngine, ComputeError> {
        Self::sharing_rays(eye, opts, grid, depths_d, true, None)
    }

    /// [`PsfEngine::new`], or [`PsfEngine::rgb`] when `rgb`, taking the traced rays of
    /// `previous` when both engines are geometric for the same resolved wavefront and ray
    /// count: tracing is most of the cost of a geometric engine, and a caller with PSF
    /// windows of several sizes builds one engine per size.
    pub fn sharing_rays(
        eye: &Eye,
        opts: &PsfOptions,
        grid: Grid,
        depths_d: &[f64],
        rgb: bool,
        previous: Option<&PsfEngine>,
    ) -> Result<PsfEngine, ComputeError> {
        let wavelengths = Self::wavelengths(opts, rgb);
        Self::build(eye, opts, grid, depths_d, &wavelengths, previous)
    }

    /// The method [`PsfEngine::sharing_rays`] would choose for these arguments, found without
    /// sampling a pupil or tracing a ray: a caller can skip a window whose engine would be
    /// geometric when it only wants a wave PSF.
    pub fn method_for(
        eye: &Eye,
        opts: &PsfOptions,
        grid: Grid,
        depths_d: &[f64],
        rgb: bool,
    ) -> Result<MethodUsed, ComputeError> {
        let wavelengths = Self::wavelengths(opts, rgb);
        Ok(Self::plan(eye, opts, grid, depths_d, &wavelengths)?.1)
    }

    fn wavelengths(opts: &PsfOptions, rgb: bool) -> Vec<Option<f64>> {
        if rgb {
            RGB_WAVELENGTHS_NM.map(Some).to_vec()
        } else {
            vec![opts.wavelength_nm]
        }
    }

    /// Each channel's resolved options with the vergences of the depths, and the method.
    #[allow(clippy::type_complexity)]
    fn plan(
        eye: &Eye,
        opts: &PsfOptions,
        grid: Grid,
        depths_d: &[f64],
        wavelengths: &[Option<f64>],
    ) -> Result<(Vec<(Resolved, Vec<f64>)>, MethodUsed), ComputeError> {
        let own = [opts.object_diopters];
        let depths = if depths_d.is_empty() {
            &own[..]
        } else {
            depths_d
        };
        for &d in depths {
            check_range("object_D", d, -MAX_VERGENCE_D, MAX_VERGENCE_D, false)?;
        }
        let resolved: Vec<(Resolved, Vec<f64>)> = wavelengths
            .iter()
            .map(|&l| {
                let r = PsfOptions {
                    wavelength_nm: l,
                    ..opts.clone()
                }
                .resolve(eye)?;
                let v = depths.iter().map(|&d| r.vergence(d)).collect();
                Ok((r, v))
            })
            .collect::<Result<_, ComputeError>>()?;
        let pupil_mm = resolved[0].0.wavefront.pupil_diameter_mm();
        let method = match opts.method {
            Method::Wave => MethodUsed::Wave,
            Method::Geometric => MethodUsed::Geometric,
            Method::Auto => auto_rule(
                resolved
                    .iter()
                    .map(|(r, v)| {
                        let slope = max_slope_mrad(&r.wavefront, v);
                        Layout::new(&grid, pupil_mm, r.wavelength_nm, slope).n
                    })
                    .max()
                    .unwrap_or(0),
            ),
        };
        Ok((resolved, method))
    }

    fn build(
        eye: &Eye,
        opts: &PsfOptions,
        grid: Grid,
        depths_d: &[f64],
        wavelengths: &[Option<f64>],
        previous: Option<&PsfEngine>,
    ) -> Result<PsfEngine, ComputeError> {
        let (resolved, method) = Self::plan(eye, opts, grid, depths_d, wavelengths)?;
        let mut channels = Vec::with_capacity(resolved.len());
        for (r, v) in resolved {
            let wave = match method {
                MethodUsed::Wave => {
                    let (w, l, rho) = (&r.wavefront, r.wavelength_nm, r.stiles_crawford);
                    Some(match opts.wave_engine {
                        WaveEngine::Nyquist => {
                            Wave::Nyquist(NyquistEngine::new(w, l, rho, grid, &v, MAX_FFT)?)
                        }
                        WaveEngine::FineGrid => Wave::FineGrid(FourierEngine::new(
                            w,
                            l,
                            rho,
                            grid,
                            &v,
                            MAX_FFT,
                            &mut rustfft::FftPlanner::new(),
                        )?),
                    })
                }
                MethodUsed::Geometric => None,
            };
            channels.push(Channel { resolved: r, wave });
        }
        let rays = (method == MethodUsed::Geometric).then(|| {
            let r = &channels[0].resolved;
            previous
                .filter(|p| p.channels[0].resolved == *r)
                .and_then(|p| p.rays.clone())
                .unwrap_or_else(|| Arc::new(RaySet::new(&r.wavefront, r.rays, r.stiles_crawford)))
        });
        Ok(PsfEngine {
            grid,
            method,
            channels,
            rays,
        })
    }

    /// The method this engine uses.
    pub fn method(&self) -> MethodUsed {
        self.method
    }

    /// The output grid.
    pub fn grid(&self) -> Grid {
        self.grid
    }

    /// Number of wavelength channels (1, or 3 for RGB: red, green, blue).
    pub fn channels(&self) -> usize {
        self.channels.len()
    }

    /// Wavelength of channel `c` (nm).
    pub fn wavelength_nm(&self, c: usize) -> f64 {
        self.channels[c].resolved.wavelength_nm
    }

    /// The PSF of channel `c` for an object at `object_d` (diopters); `strehl` asks for the
    /// resolved-peak Strehl (costs a few dozen direct transforms on the wave path).
    pub fn compute(
        &self,
        c: usize,
        object_d: f64,
        strehl: bool,
    ) -> Result<ComputedPsf, ComputeError> {
        self.compute_with(c, object_d, strehl, true)
    }

    /// The PSF of channel `c` for an object at `object_d` (diopters) and nothing else: what a
    /// renderer needs. A geometric PSF then skips its centre-intensity Strehl, a `sincos` per
    /// ray that costs more than the splat itself.
    pub fn psf(&self, c: usize, object_d: f64) -> Result<Psf, ComputeError> {
        Ok(self.compute_with(c, object_d, false, false)?.psf)
    }

    /// [`PsfEngine::compute`]; without `center`, a geometric PSF's `strehl_center` is NaN
    /// (only [`PsfEngine::psf`] asks for that, and it returns the PSF alone).
    fn compute_with(
        &self,
        c: usize,
        object_d: f64,
        strehl: bool,
        center: bool,
    ) -> Result<ComputedPsf, ComputeError> {
        check_range("object_D", object_d, -MAX_VERGENCE_D, MAX_VERGENCE_D, false)?;
        let ch = &self.channels[c];
        let r = &ch.resolved;
        let v = r.vergence(object_d);
        let w = &r.wavefront;
        let lambda = r.wavelength_nm;
        let mut phase_step = None;
        let (psf, strehl_v, strehl_center, fft_len, fine, rays) = match (&ch.wave, &self.rays) {
            (Some(e), _) => {
                let out = e.compute(v, strehl)?;
                let (n, q) = e.sampling();
                phase_step = Some(out.max_phase_step_rad);
                (
                    out.psf,
                    out.strehl,
                    out.strehl_center,
                    Some(n),
                    Some(q),
                    None,
                )
            }
            (None, Some(set)) => {
                let psf = set.psf(self.grid.size, self.grid.arcmin_per_px, v)?;
                let s = strehl.then(|| {
                    let s_rad = self.grid.mrad_per_px() * 1e-3;
                    let peak = psf.data().iter().cloned().fold(0.0, f64::max)
                        * (1.0 - psf.energy_outside_window());
                    let lambda_mm = lambda * 1e-6;
                    let dl_per_sr = set.aperture_factor_mm2() / (lambda_mm * lambda_mm);
                    (peak / (s_rad * s_rad) / dl_per_sr).min(1.0)
                });
                let sc = if center {
                    set.strehl_center(lambda, v)
                } else {
                    f64::NAN
                };
                (psf, s, sc, None, None, Some(set.len()))
            }
            (None, None) => unreachable!("an engine has a Fourier channel or rays"),
        };
        Ok(ComputedPsf {
            psf,
            method: self.method,
            object_diopters: object_d,
            accommodation_diopters: r.accommodation_diopters,
            vergence_d: v,
            wavelength_nm: lambda,
            pupil_mm: w.pupil_diameter_mm(),
            strehl: strehl_v,
            strehl_center,
            rms_um: effective_rms_um(w, v),
            fft_len,
            fine_per_px: fine,
            rays,
            max_phase_step_rad: phase_step,
        })
    }

    /// PSFs for every depth (outer) and channel (inner), without the resolved-peak Strehl.
    pub fn stack(&self, depths_d: &[f64]) -> Result<Vec<Vec<ComputedPsf>>, ComputeError> {
        if depths_d.is_empty() {
            return Err(ComputeError::NoDepths);
        }
        depths_d
            .iter()
            .map(|&d| {
                (0..self.channels.len())
                    .map(|c| self.compute(c, d, false))
                    .collect()
            })
            .collect()
    }
}

/// The `auto` rule (module documentation) for the FFT length the wave method would need.
fn auto_rule(fft_len: usize) -> MethodUsed {
    if fft_len <= AUTO_MAX_FFT {
        MethodUsed::Wave
    } else {
        MethodUsed::Geometric
    }
}

/// RMS (um) of `w` with the defocus of vergence `v_d` added:
/// `dc(2,0) = -V R^2 / (4 sqrt 3)` (`docs/optics.md` section 2).
pub fn effective_rms_um(w: &crate::wavefront::Wavefront, v_d: f64) -> f64 {
    let j = Mode { n: 2, m: 0 }.ansi();
    let r = w.pupil_radius_mm();
    let c20 = w.coefficient_um(j);
    let c20_eff = c20 - v_d * r * r / (4.0 * 3f64.sqrt());
    let rms = w.rms_um();
    (rms * rms - c20 * c20 + c20_eff * c20_eff).max(0.0).sqrt()
}

/// The PSF of `eye` for the options' object distance, on `grid`, with the resolved Strehl.
pub fn compute_psf(eye: &Eye, opts: &PsfOptions, grid: Grid) -> Result<ComputedPsf, ComputeError> {
    PsfEngine::new(eye, opts, grid, &[opts.object_diopters])?.compute(0, opts.object_diopters, true)
}

/// Red, green and blue PSFs (at [`RGB_WAVELENGTHS_NM`]) for the options' object distance.
pub fn compute_rgb(
    eye: &Eye,
    opts: &PsfOptions,
    grid: Grid,
) -> Result<[ComputedPsf; 3], ComputeError> {
    let e = PsfEngine::rgb(eye, opts, grid, &[opts.object_diopters])?;
    let d = opts.object_diopters;
    Ok([
        e.compute(0, d, true)?,
        e.compute(1, d, true)?,
        e.compute(2, d, true)?,
    ])
}

/// One PSF per depth in `depths_d` (diopters), all by the same method (single channel).
pub fn compute_stack(
    eye: &Eye,
    opts: &PsfOptions,
    grid: Grid,
    depths_d: &[f64],
) -> Result<Vec<ComputedPsf>, ComputeError> {
    if depths_d.is_empty() {
        return Err(ComputeError::NoDepths);
    }
    let e = PsfEngine::new(eye, opts, grid, depths_d)?;
    Ok(e.stack(depths_d)?.into_iter().flatten().collect())
}
