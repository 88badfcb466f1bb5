//! The one simulator: an eye and viewing settings in, what that eye sees of a picture out.
//!
//! [`Simulator::new`] checks every setting against the eye and resolves the optics once
//! (pupil, wavelengths and their chromatic focus shifts, accommodation, plane spacing, PSF
//! method); [`Simulator::render`] plans depth planes for a picture, takes each plane's PSF
//! from its cache or computes it on the picture's sampling (its `psfs` module has the window policy),
//! and runs the layered render ([`crate::pipeline`]). Pictures with the same sampling share
//! planes, so the frames of a clip seen by one eye cost their PSFs once.

pub mod options;
mod psfs;

use std::sync::{Arc, Mutex};
use std::time::Instant;

use optics::psf::options::{MethodUsed, MAX_ARCMIN_PER_PX, MAX_VERGENCE_D};
use optics::psf::ComputeError;
use optics::starburst::StarburstPsf;
use optics::Eye;

pub use options::{
    Accommodation, AppliedCorrection, ChannelOptics, Optics, SimulateOptions, Spectrum,
    StraylightChoice,
};
pub use psfs::{HALO_FLOOR, PSF_WINDOW_LOSS};

use crate::pipeline::render_cancellable;
use crate::{plan_planes, DepthMap, LinearImage, RenderError, RenderSettings};
use options::{Resolution, MAX_PLANES};

/// A simulation that cannot be made: the setting or input at fault, with its value.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SimulateError {
    /// A setting out of its range.
    #[error("{field} = {value} is out of range: {expected}")]
    Setting {
        /// The setting, as named in [`SimulateOptions`] (`pupil_mm`, `accommodation_D`,
        /// `fixate_m`, `age`, `wavelength_nm`, `spacing_D`, `rays`, `arcmin_per_px`).
        field: &'static str,
        /// Its value.
        value: f64,
        /// What it must be.
        expected: String,
    },
    /// A pupil larger than the one over which the eye was measured.
    #[error("pupil_mm = {requested_mm} is larger than the {measured_mm} mm pupil over which eye {eye:?} was measured: the wavefront outside it is unknown")]
    PupilTooLarge {
        /// The eye's name.
        eye: String,
        /// Pupil asked for (mm).
        requested_mm: f64,
        /// Pupil measured (mm).
        measured_mm: f64,
    },
    /// More depth planes than [`options::MAX_PLANES`].
    #[error("the depths span {far_d:.3} to {near_d:.3} D: {planes} planes at spacing_D = {spacing_d:.4}, more than the {MAX_PLANES} a render may use; give a larger spacing")]
    TooManyPlanes {
        /// Farthest depth (diopters).
        far_d: f64,
        /// Nearest depth (diopters).
        near_d: f64,
        /// Planes needed.
        planes: usize,
        /// Spacing (diopters).
        spacing_d: f64,
    },
    /// A depth nearer than the PSFs can be computed for.
    #[error("depth at row {row}, column {col} is {diopters} D ({:.4} m), nearer than the {} m vsi simulates", 1.0 / diopters, 1.0 / MAX_VERGENCE_D)]
    TooNear {
        /// Row from the top.
        row: usize,
        /// Column from the left.
        col: usize,
        /// The depth (diopters).
        diopters: f64,
    },
    /// The PSFs cannot be computed.
    #[error(transparent)]
    Psf(#[from] ComputeError),
    /// The renderer refused its input.
    #[error(transparent)]
    Render(RenderError),
    /// The starburst kernel cannot be computed for this picture's sampling.
    #[error("starburst: {0}")]
    Starburst(#[from] optics::starburst::StarburstError),
    /// The correction cannot be applied to this eye.
    #[error("correction: {0}")]
    Correction(#[from] optics::correction::CorrectionError),
    /// The caller asked the simulation to stop.
    #[error("cancelled")]
    Cancelled,
}

impl From<RenderError> for SimulateError {
    fn from(e: RenderError) -> SimulateError {
        match e {
            RenderError::Cancelled => SimulateError::Cancelled,
            other => SimulateError::Render(other),
        }
    }
}

/// The phase of a simulation that a progress report is about.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Phase {
    /// Computing depth planes' PSFs (counted in planes).
    Psfs,
    /// Blurring and compositing layers (counted in layers).
    Layers,
}

/// Receives progress and may ask a simulation to stop. Every method has a default, so
/// `impl Progress for MyBar {}` is a silent, uncancellable progress; closures
/// `Fn(Phase, usize, usize)` are progress too, and [`Silent`] is none.
pub trait Progress: Sync {
    /// `done` of `total` steps of `phase` are finished.
    fn update(&self, _phase: Phase, _done: usize, _total: usize) {}
    /// Whether to stop (asked between groups of planes and of layers).
    fn cancelled(&self) -> bool {
        false
    }
}

/// No progress reports.
#[derive(Debug, Clone, Copy, Default)]
pub struct Silent;

impl Progress for Silent {}

impl<F: Fn(Phase, usize, usize) + Sync> Progress for F {
    fn update(&self, phase: Phase, done: usize, total: usize) {
        self(phase, done, total)
    }
}

/// A progress that stops the simulation once `flag` is set (from another thread, a signal
/// handler, a web request's drop), passing updates to `inner`.
#[derive(Debug)]
pub struct Cancel<'a, P> {
    /// Where updates go.
    pub inner: P,
    /// Set to stop.
    pub flag: &'a std::sync::atomic::AtomicBool,
}

impl<P: Progress> Progress for Cancel<'_, P> {
    fn update(&self, phase: Phase, done: usize, total: usize) {
        self.inner.update(phase, done, total)
    }
    fn cancelled(&self) -> bool {
        self.flag.load(std::sync::atomic::Ordering::Relaxed)
    }
}

/// What the eye sees of one picture, and what it took.
#[derive(Debug, Clone)]
pub struct Simulation {
    /// The picture as the eye sees it: linear light, same size and sampling as the input.
    pub image: LinearImage,
    /// Dioptric distances of the depth planes used, far to near.
    pub planes_d: Vec<f64>,
    /// The PSF method of each plane.
    pub methods: Vec<MethodUsed>,
    /// The PSF window side of each plane (pixels).
    pub psf_sizes: Vec<usize>,
    /// Largest fraction of a PSF's light outside its window (beyond the diffraction tail
    /// allowed, only where a window reached its size limit).
    pub psf_energy_lost: f64,
    /// Layers convolved at reduced resolution in at least one channel.
    pub reduced_layers: usize,
    /// PSFs computed for this picture (planes x channels); the rest came from the cache.
    pub psfs_computed: usize,
    /// Planes whose PSFs came from the cache.
    pub planes_reused: usize,
    /// Seconds spent on PSFs.
    pub seconds_psf: f64,
    /// Seconds spent on layers.
    pub seconds_layers: f64,
    /// Seconds spent adding straylight (0 without).
    pub seconds_straylight: f64,
    /// Seconds spent adding starbursts, their kernels included (0 without).
    pub seconds_starburst: f64,
}

impl Simulation {
    /// The PSF methods used, in words: `wave`, `geometric`, or both by distance from focus.
    pub fn method_summary(&self) -> String {
        let wave = self.methods.contains(&MethodUsed::Wave);
        let geometric = self.methods.contains(&MethodUsed::Geometric);
        match (wave, geometric) {
            (true, true) => "wave near focus, geometric beyond".into(),
            (false, true) => MethodUsed::Geometric.to_string(),
            _ => MethodUsed::Wave.to_string(),
        }
    }
}

/// Peak memory of one render per pixel of the picture (bytes), with margin: measured
/// 95 to 115 bytes per pixel from 2 to 12 megapixels, mono and colour (docs/benchmarks.md):
/// the image, its depth, the layer fields and their spectra in flight, the composite.
pub const PEAK_BYTES_PER_PIXEL: u64 = 128;
/// Peak memory of a render that does not grow with the picture (bytes): PSFs, FFT plans,
/// traced rays, the program itself.
pub const PEAK_BYTES_FIXED: u64 = 256 << 20;

/// The most memory a render of a `width x height` picture is expected to take (bytes).
pub fn peak_bytes(width: usize, height: usize) -> u64 {
    (width as u64)
        .saturating_mul(height as u64)
        .saturating_mul(PEAK_BYTES_PER_PIXEL)
        .saturating_add(PEAK_BYTES_FIXED)
}

/// One eye and its viewing settings, resolved, with the PSFs it has computed.
#[derive(Debug)]
pub struct Simulator {
    eye: Eye,
    resolution: Resolution,
    settings: RenderSettings,
    cache: Mutex<psfs::PsfCache>,
    /// The starburst kernels (one per channel) of the last sampling, by its arcmin per pixel.
    starbursts: Mutex<Option<(u64, Arc<Vec<StarburstPsf>>)>>,
}

impl std::fmt::Debug for Resolution {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        self.optics.fmt(f)
    }
}

impl Simulator {
    /// Checks `options` against `eye` and resolves the optics; no picture is needed yet.
    pub fn new(eye: &Eye, options: &SimulateOptions) -> Result<Simulator, SimulateError> {
        let resolution = options.resolve(eye)?;
        let settings = RenderSettings {
            reduce_tolerance: if options.exact {
                0.0
            } else {
                RenderSettings::default().reduce_tolerance
            },
            matte_edges: options.edge_matting,
            ..RenderSettings::default()
        };
        Ok(Simulator {
            eye: eye.clone(),
            resolution,
            settings,
            cache: Mutex::new(psfs::PsfCache::default()),
            starbursts: Mutex::new(None),
        })
    }

    /// The eye, as given (uncorrected, over its measured pupil).
    pub fn eye(&self) -> &Eye {
        &self.eye
    }

    /// The resolved optics.
    pub fn optics(&self) -> &Optics {
        &self.resolution.optics
    }

    /// PSFs computed over this simulator's life (planes x channels).
    pub fn psfs_computed(&self) -> usize {
        self.lock().computed
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, psfs::PsfCache> {
        // A panic while computing leaves at worst a cache without the planes in progress.
        self.cache.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// The depth planes (diopters, far to near) this simulator uses for `depth`.
    pub fn plan(&self, depth: &DepthMap) -> Result<Vec<f64>, SimulateError> {
        let (far, near) = depth.range();
        if near as f64 > MAX_VERGENCE_D {
            let i = depth
                .diopters()
                .iter()
                .position(|&d| d as f64 > MAX_VERGENCE_D)
                .expect("the nearest depth is one of them");
            return Err(SimulateError::TooNear {
                row: i / depth.width(),
                col: i % depth.width(),
                diopters: depth.diopters()[i] as f64,
            });
        }
        self.check_span(far as f64, near as f64)?;
        Ok(plan_planes(depth, self.resolution.optics.spacing_d))
    }

    /// The PSFs of `planes_d` at `arcmin_per_px`, from the cache or computed, with progress
    /// counted in planes.
    fn cached_planes(
        &self,
        planes_d: &[f64],
        arcmin_per_px: f64,
        progress: &dyn Progress,
    ) -> Result<psfs::PlanesFound, SimulateError> {
        let total = planes_d.len();
        progress.update(Phase::Psfs, 0, total);
        self.lock().planes(
            &self.resolution.eye,
            &self.resolution,
            planes_d,
            arcmin_per_px,
            &|done| progress.update(Phase::Psfs, done, total),
            &|| progress.cancelled(),
        )
    }

    /// The starburst kernels for `picture`'s sampling, one per channel, from the cache or
    /// computed.
    fn starburst_kernels(
        &self,
        picture: &LinearImage,
    ) -> Result<Arc<Vec<StarburstPsf>>, SimulateError> {
        let arcmin = picture.arcmin_per_px();
        let mut cache = self.starbursts.lock().unwrap_or_else(|e| e.into_inner());
        if let Some((key, k)) = cache.as_ref() {
            if *key == arcmin.to_bits() {
                return Ok(k.clone());
            }
        }
        let o = &self.resolution.optics;
        // The streaks need not reach beyond the picture's half-diagonal.
        let reach = 0.5 * arcmin * (picture.width() as f64).hypot(picture.height() as f64);
        let kernels = o
            .channels
            .iter()
            .map(|c| crate::starburst::cached_kernel(o.pupil_mm, c.wavelength_nm, arcmin, reach))
            .collect::<Result<Vec<_>, _>>()?;
        let kernels = Arc::new(kernels);
        *cache = Some((arcmin.to_bits(), kernels.clone()));
        Ok(kernels)
    }

    /// Refuses a depth span that needs more than [`MAX_PLANES`] planes.
    fn check_span(&self, far_d: f64, near_d: f64) -> Result<(), SimulateError> {
        let spacing_d = self.resolution.optics.spacing_d;
        let needed = ((near_d - far_d) / spacing_d).ceil() as usize + 1;
        if needed > MAX_PLANES {
            return Err(SimulateError::TooManyPlanes {
                far_d,
                near_d,
                planes: needed,
                spacing_d,
            });
        }
        Ok(())
    }

    /// Computes, before any picture, the PSFs of `planes_d` (diopters, each a plane that
    /// [`Simulator::plan`] gave for some picture, in any order, repeats allowed) at
    /// `arcmin_per_px`, and returns how many planes that is.
    ///
    /// A plane's PSF can depend on which planes it was computed with (they share a Fourier
    /// sampling fine enough for the most defocused of them, and one method). The frames of a
    /// clip whose depths differ would so get PSFs that depend on the order the frames come
    /// in; after `prepare` with the planes of all the clip's frames, every frame takes its
    /// planes from one set, and a frame renders to the same bytes alone or in any run of
    /// frames.
    pub fn prepare(
        &self,
        planes_d: &[f64],
        arcmin_per_px: f64,
        progress: &dyn Progress,
    ) -> Result<usize, SimulateError> {
        let mut planes: Vec<f64> = planes_d.to_vec();
        planes.sort_by(f64::total_cmp);
        planes.dedup();
        let (Some(&far_d), Some(&near_d)) = (planes.first(), planes.last()) else {
            return Ok(0);
        };
        if near_d > MAX_VERGENCE_D || !far_d.is_finite() {
            return Err(SimulateError::Setting {
                field: "depth",
                value: if far_d.is_finite() { near_d } else { far_d },
                expected: format!("planes must be 0 to {MAX_VERGENCE_D} D"),
            });
        }
        if planes.len() > MAX_PLANES {
            return Err(SimulateError::TooManyPlanes {
                far_d,
                near_d,
                planes: planes.len(),
                spacing_d: self.resolution.optics.spacing_d,
            });
        }
        self.cached_planes(&planes, arcmin_per_px, progress)?;
        Ok(planes.len())
    }

    /// The depth planes of `depth` with their PSFs at `arcmin_per_px` (from the cache or
    /// computed), and the settings [`Simulator::render`] renders them with: the layer phase's
    /// input, so that benchmarks and profiles can time that phase alone.
    pub fn depth_planes(
        &self,
        depth: &DepthMap,
        arcmin_per_px: f64,
    ) -> Result<(Vec<crate::DepthPlane>, RenderSettings), SimulateError> {
        let planes_d = self.plan(depth)?;
        let found = self.cached_planes(&planes_d, arcmin_per_px, &Silent)?;
        let planes = found.planes.iter().map(|p| (*p.plane).clone()).collect();
        Ok((planes, self.settings.clone()))
    }

    /// What this eye sees of `image` with its `depth` (same size). `progress` hears of each
    /// plane's PSF and each layer, and can stop the work.
    pub fn render(
        &self,
        image_in: &LinearImage,
        depth: &DepthMap,
        progress: &dyn Progress,
    ) -> Result<Simulation, SimulateError> {
        let image = image_in;
        let arcmin = image.arcmin_per_px();
        if arcmin > MAX_ARCMIN_PER_PX {
            return Err(SimulateError::Setting {
                field: "arcmin_per_px",
                value: arcmin,
                expected: format!("must be at most {MAX_ARCMIN_PER_PX} arcmin"),
            });
        }
        if (depth.width(), depth.height()) != (image.width(), image.height()) {
            return Err(RenderError::from(raster::ImageError::SizeMismatch {
                what: "depth map",
                expected: (image.width(), image.height()),
                got: (depth.width(), depth.height()),
            })
            .into());
        }
        let planes_d = self.plan(depth)?;
        let start = Instant::now();
        let found = self.cached_planes(&planes_d, arcmin, progress)?;
        let seconds_psf = start.elapsed().as_secs_f64();
        let start = Instant::now();
        let planes: Vec<&crate::DepthPlane> = found.planes.iter().map(|p| &*p.plane).collect();
        let rendered = render_cancellable(
            image,
            depth,
            &planes,
            &self.settings,
            &|done, total| progress.update(Phase::Layers, done, total),
            &|| progress.cancelled(),
        )?;
        let seconds_layers = start.elapsed().as_secs_f64();
        let start = Instant::now();
        let mut image = rendered.image;
        if let Some(model) = &self.resolution.optics.straylight {
            crate::straylight::add_straylight(&mut image, image_in, model);
        }
        let seconds_straylight = start.elapsed().as_secs_f64();
        let start = Instant::now();
        if self.resolution.optics.starburst {
            let kernels = self.starburst_kernels(image_in)?;
            crate::starburst::add_starburst(&mut image, &kernels);
        }
        Ok(Simulation {
            image,
            methods: found.planes.iter().map(|p| p.method).collect(),
            psf_sizes: found.planes.iter().map(|p| p.size).collect(),
            psf_energy_lost: found
                .planes
                .iter()
                .map(|p| p.energy_lost)
                .fold(0.0, f64::max),
            reduced_layers: rendered
                .layers
                .iter()
                .filter(|l| l.reduce.iter().any(|&f| f > 1))
                .count(),
            psfs_computed: found.computed,
            planes_reused: found.reused,
            planes_d,
            seconds_psf,
            seconds_layers,
            seconds_straylight,
            seconds_starburst: start.elapsed().as_secs_f64(),
        })
    }
}
