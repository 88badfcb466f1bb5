//! Each depth plane's PSF on the picture's sampling, in a window that holds its light, and the
//! cache that computes it once per optical state.
//!
//! Window policy. A plane's window starts from the widest ray fan among its channels: the
//! defocus blur disk `p |V|` (pupil `p` mm, vergence `V = D - A + dRx(lambda)` diopters, in
//! mrad) plus twice the largest wavefront slope, with a margin of 20 % and a few pixels for
//! diffraction and ringing. A window that loses more than [`PSF_WINDOW_LOSS`] of the light at
//! its border is doubled, except that a wave PSF may also lose its Airy tail beyond the window,
//! `2 lambda / (pi^2 p theta)` at half-width `theta` (times [`DIFFRACTION_TAIL_MARGIN`]):
//! that tail falls only as `1 / theta`, so doubling for it would never end. Windows stop at
//! [`MAX_SIZE`]; what such a window loses is reported, not hidden. A wave PSF brighter than
//! [`HALO_FLOOR`] of its peak anywhere on its border is doubled once more, so that the rings
//! and halo a lamp shows at night are not cut off (once: Airy rings fall as `theta^-3`, and a
//! defocused disc's edge ringing, which falls slower, would otherwise grow windows past what
//! the wave method affords). A doubling that would turn the plane geometric keeps the wave
//! window; whether it would is asked of [`PsfEngine::method_for`] before anything is computed.
//!
//! The cache is keyed by the plane's dioptric distance and the picture's arcmin per pixel;
//! everything else that shapes a PSF (eye, pupil, wavelengths, accommodation, method, rays) is
//! fixed for one simulator, so a key names one optical state.

use std::collections::HashMap;
use std::sync::Arc;

use optics::psf::options::{Grid, MethodUsed, MAX_SIZE, MRAD_PER_ARCMIN};
use optics::psf::stack::PsfEngine;
use optics::{Eye, Psf};
use rayon::prelude::*;

use super::options::Resolution;
use super::SimulateError;
use crate::{DepthPlane, PlanePsf};

/// Light a PSF window may lose at its border before the window is enlarged.
pub const PSF_WINDOW_LOSS: f64 = 1e-3;
/// Brightest a wave PSF may be at its window's border, against its peak: a lamp's halo at
/// night is seen down to about this far below the lamp, so no window may cut it brighter.
pub const HALO_FLOOR: f64 = 1e-4;
/// Factor on the Airy tail that a wave PSF may lose beyond its window on top of
/// [`PSF_WINDOW_LOSS`] (the asymptote is approached from below and above by the rings).
const DIFFRACTION_TAIL_MARGIN: f64 = 1.5;
/// Relative margin on the ray fan for diffraction and Fourier ringing.
const WINDOW_SPREAD_MARGIN: f64 = 1.2;
/// Pixels added to each side of the ray fan.
const WINDOW_MARGIN_PX: usize = 4;
/// Cached PSF samples kept before the cache is emptied (bytes): enough for the planes of a
/// strongly aberrated eye in colour at two samplings.
const CACHE_BUDGET_BYTES: usize = 512 << 20;

/// One cached plane.
#[derive(Debug, Clone)]
pub(crate) struct CachedPlane {
    pub plane: Arc<DepthPlane>,
    pub method: MethodUsed,
    pub size: usize,
    pub energy_lost: f64,
}

/// Planes already computed, and the last geometric engine (its traced rays serve every
/// window size and every later render).
#[derive(Debug, Default)]
pub(crate) struct PsfCache {
    planes: HashMap<(u64, u64), CachedPlane>,
    bytes: usize,
    traced: Option<PsfEngine>,
    /// PSFs computed over the simulator's life (planes x channels).
    pub computed: usize,
}

/// What the planes of one render cost.
pub(crate) struct PlanesFound {
    pub planes: Vec<CachedPlane>,
    pub computed: usize,
    pub reused: usize,
}

/// Energy a wave PSF of a pupil `pupil_mm` wide at `lambda_nm` has outside a window of
/// `size` pixels of `arcmin` by diffraction alone, with a margin (module docs).
fn diffraction_tail(lambda_nm: f64, pupil_mm: f64, size: usize, arcmin: f64) -> f64 {
    let theta_rad = 0.5 * size as f64 * arcmin * MRAD_PER_ARCMIN * 1e-3;
    let lambda_mm = lambda_nm * 1e-6;
    DIFFRACTION_TAIL_MARGIN * 2.0 * lambda_mm
        / (std::f64::consts::PI.powi(2) * pupil_mm * theta_rad)
}

/// The brightest sample on a PSF window's border over its peak.
fn border_ratio(psf: &optics::Psf) -> f64 {
    let n = psf.size();
    let peak = psf.data().iter().cloned().fold(0.0, f64::max);
    let border = (0..n)
        .flat_map(|i| {
            [
                psf.at(0, i),
                psf.at(n - 1, i),
                psf.at(i, 0),
                psf.at(i, n - 1),
            ]
        })
        .fold(0.0, f64::max);
    if peak > 0.0 {
        border / peak
    } else {
        0.0
    }
}

/// The starting window side (odd) for a ray fan of half-width `spread_mrad`.
fn window_size(spread_mrad: f64, arcmin: f64) -> usize {
    let half_px = (WINDOW_SPREAD_MARGIN * spread_mrad / (arcmin * MRAD_PER_ARCMIN)).ceil();
    let half_px = (half_px.min(MAX_SIZE as f64) as usize) + WINDOW_MARGIN_PX;
    (2 * half_px + 1).min(MAX_SIZE)
}

impl PsfCache {
    /// The PSFs of `planes_d` at `arcmin` per pixel, from the cache or computed.
    /// `progress(done)` counts planes ready; `cancelled()` is asked between window groups.
    pub fn planes(
        &mut self,
        eye: &Eye,
        res: &Resolution,
        planes_d: &[f64],
        arcmin: f64,
        progress: &dyn Fn(usize),
        cancelled: &dyn Fn() -> bool,
    ) -> Result<PlanesFound, SimulateError> {
        let key = |d: f64| (arcmin.to_bits(), d.to_bits());
        let mut result: Vec<Option<CachedPlane>> = planes_d
            .iter()
            .map(|&d| self.planes.get(&key(d)).cloned())
            .collect();
        let reused = result.iter().filter(|r| r.is_some()).count();
        let channels = res.channels.len();
        let rgb = channels == 3;
        let pupil_mm = res.optics.pupil_mm;
        // The widest ray fan of any channel: defocus disk plus the aberrations' slopes.
        let slope = res
            .channels
            .iter()
            .map(|r| optics::psf::fourier::max_slope_mrad(&r.wavefront, &[0.0]))
            .fold(0.0, f64::max);
        let mut sizes: Vec<usize> = planes_d
            .iter()
            .map(|&d| {
                let v = res
                    .channels
                    .iter()
                    .map(|r| r.vergence(d).abs())
                    .fold(0.0, f64::max);
                window_size(0.5 * pupil_mm * v + slope, arcmin)
            })
            .collect();
        let mut halo_grown = vec![false; planes_d.len()];
        let mut halo_fallback: Vec<Option<CachedPlane>> = vec![None; planes_d.len()];
        let mut computed = 0;
        loop {
            let mut todo: Vec<usize> = (0..planes_d.len())
                .filter(|&i| result[i].is_none())
                .collect();
            if todo.is_empty() {
                break;
            }
            if cancelled() {
                return Err(SimulateError::Cancelled);
            }
            todo.sort_by_key(|&i| sizes[i]);
            let size = sizes[todo[0]];
            let mut group: Vec<usize> = todo.into_iter().filter(|&i| sizes[i] == size).collect();
            let grid = Grid::new(size, arcmin)?;
            // A plane doubled for its halo keeps its wave window when the doubled one would
            // be geometric; finding that out first spares tracing and splatting rays whose
            // PSF would be thrown away (two thirds of the normal eye's PSF time in colour).
            // The engine is still built for the whole group's depths, so that the planes
            // left get the method and sampling they always had.
            let depths: Vec<f64> = group.iter().map(|&i| planes_d[i]).collect();
            if group.iter().any(|&i| halo_fallback[i].is_some())
                && PsfEngine::method_for(eye, &res.psf_options, grid, &depths, rgb)?
                    == MethodUsed::Geometric
            {
                group.retain(|&i| match halo_fallback[i].take() {
                    Some(kept) => {
                        result[i] = Some(kept);
                        false
                    }
                    None => true,
                });
                if group.is_empty() {
                    progress(result.iter().filter(|r| r.is_some()).count());
                    continue;
                }
            }
            let engine = PsfEngine::sharing_rays(
                eye,
                &res.psf_options,
                grid,
                &depths,
                rgb,
                self.traced.as_ref(),
            )?;
            let used = engine.method();
            let psfs: Vec<Vec<Psf>> = group
                .par_iter()
                .map(|&i| {
                    (0..channels)
                        .map(|c| engine.psf(c, planes_d[i]))
                        .collect::<Result<Vec<_>, _>>()
                })
                .collect::<Result<_, _>>()
                .map_err(|e| match e {
                    // The window is already the largest: the picture's pixels are too fine.
                    optics::psf::ComputeError::EmptyWindow { .. } => SimulateError::Setting {
                        field: "arcmin_per_px",
                        value: arcmin,
                        expected: format!(
                            "no light falls inside the largest PSF window ({MAX_SIZE} px): the blur is wider than that at this sampling; give the picture more arcmin per pixel"
                        ),
                    },
                    other => other.into(),
                })?;
            computed += group.len() * channels;
            // The longest wavelength has the widest diffraction tail.
            let tail = match used {
                MethodUsed::Wave => {
                    let lambda = (0..channels)
                        .map(|c| engine.wavelength_nm(c))
                        .fold(0.0, f64::max);
                    diffraction_tail(lambda, pupil_mm, size, arcmin)
                }
                MethodUsed::Geometric => 0.0,
            };
            for (&i, psfs) in group.iter().zip(psfs) {
                let lost = psfs
                    .iter()
                    .map(|p| p.energy_outside_window())
                    .fold(0.0, f64::max);
                // A halo brighter than HALO_FLOOR of the peak must not be cut at the border
                // (a lamp at night shows it); a ray histogram's border is only its noise.
                // One doubling lowers an Airy ring's border by 8x (rings fall as theta^-3);
                // more would only chase a defocused disc's slow edge ringing. A doubling that
                // would turn the plane geometric (no diffraction at all) keeps the smaller
                // wave window instead: settled before the engine was built, above.
                debug_assert!(
                    used == MethodUsed::Wave || halo_fallback[i].is_none(),
                    "a plane with a wave fallback is never computed geometric"
                );
                let halo_cut = used == MethodUsed::Wave
                    && halo_fallback[i].is_none()
                    && !halo_grown[i]
                    && psfs.iter().any(|p| border_ratio(p) > HALO_FLOOR);
                let energy_cut = lost > PSF_WINDOW_LOSS + tail;
                let grow = (energy_cut || halo_cut) && size < MAX_SIZE;
                let mut it = psfs.into_iter();
                let psf = if rgb {
                    PlanePsf::Rgb(Box::new(std::array::from_fn(|_| {
                        it.next().expect("three channels")
                    })))
                } else {
                    PlanePsf::Mono(it.next().expect("one channel"))
                };
                let plane = CachedPlane {
                    plane: Arc::new(DepthPlane {
                        diopters: planes_d[i],
                        psf,
                    }),
                    method: used,
                    size,
                    energy_lost: lost,
                };
                if grow {
                    if halo_cut && !energy_cut {
                        halo_grown[i] = true;
                        halo_fallback[i] = Some(plane);
                    }
                    sizes[i] = (2 * size + 1).min(MAX_SIZE);
                    continue;
                }
                halo_fallback[i] = None;
                result[i] = Some(plane);
            }
            progress(result.iter().filter(|r| r.is_some()).count());
            if used == MethodUsed::Geometric {
                self.traced = Some(engine);
            }
        }
        let planes: Vec<CachedPlane> = result
            .into_iter()
            .map(|p| p.expect("every plane computed"))
            .collect();
        self.computed += computed;
        self.keep(&planes, arcmin);
        Ok(PlanesFound {
            planes,
            computed,
            reused,
        })
    }

    /// Stores `planes`, emptying the cache first when they would overflow its budget.
    fn keep(&mut self, planes: &[CachedPlane], arcmin: f64) {
        let bytes_of = |p: &CachedPlane| {
            let channels = match p.plane.psf {
                PlanePsf::Mono(_) => 1,
                PlanePsf::Rgb(_) => 3,
            };
            channels * p.size * p.size * std::mem::size_of::<f64>()
        };
        let new: usize = planes
            .iter()
            .filter(|p| {
                !self
                    .planes
                    .contains_key(&(arcmin.to_bits(), p.plane.diopters.to_bits()))
            })
            .map(bytes_of)
            .sum();
        if self.bytes + new > CACHE_BUDGET_BYTES {
            self.planes.clear();
            self.bytes = 0;
        }
        for p in planes {
            let key = (arcmin.to_bits(), p.plane.diopters.to_bits());
            if let std::collections::hash_map::Entry::Vacant(e) = self.planes.entry(key) {
                self.bytes += bytes_of(p);
                e.insert(p.clone());
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn windows_grow_with_the_blur_and_stop_at_the_limit() {
        // 1 D over 6 mm: a 6 mrad disk, 3 mrad half-width = 10.3 arcmin.
        let s = window_size(3.0, 1.0);
        assert_eq!(s % 2, 1);
        let half = (s - 1) / 2;
        assert_eq!(half, (1.2 * 3.0 / MRAD_PER_ARCMIN).ceil() as usize + 4);
        assert_eq!(window_size(1e9, 0.01), MAX_SIZE);
    }

    #[test]
    fn the_airy_tail_falls_as_one_over_the_window() {
        let a = diffraction_tail(555.0, 6.0, 101, 1.0);
        let b = diffraction_tail(555.0, 6.0, 202, 1.0);
        assert!((a / b - 2.0).abs() < 1e-12);
    }
}
