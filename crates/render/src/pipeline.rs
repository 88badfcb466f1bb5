//! The render: layers from depth, hidden parts filled, each blurred by its plane's PSF,
//! composited far to near.
//!
//! First the pixels of occluding edges are split between their two surfaces (the `matte` module):
//! the far part stays in the image at the far depth, the near part joins the near layer with
//! its share of opacity.
//!
//! Per layer `k` (the `layers` module does the split):
//! 1. The layer's visible pixels and their bounding box; the region worked on is that box grown
//!    by the fill radius `R_k = r_k + max_{j nearer} r_j` (`r` a kernel radius in pixels): a
//!    nearer layer's blurred edge is transparent up to `r_j` inside it, and this layer's own
//!    blur reaches `r_k` further, so that much of the hidden part can show.
//! 2. Hidden pixels (a nearer surface in front) within `R_k` of visible ones, in the occluding
//!    zone (the `occlusion` module), are given opacity 1 and colours from pull-push of the
//!    visible ones (the `fill` module): behind a near object the far layer continues, so its
//!    blur pulls in plausible colour, not black. Outside the zone (a continuous surface) they
//!    stay empty.
//! 3. Colour (premultiplied) and opacity are convolved over that region grown by `r_k`, the
//!    share `1 - t` of each pixel with this plane's kernel and the share `t` with the next
//!    plane's (the `layers` module), and added; the scene is extended beyond the frame by edge
//!    replication (so the frame does not darken at its edges). Hidden pixels take `t` from
//!    their own depth, within one plane of the nearest visible pixel's.
//! 4. The result is put "over" the layers behind it in the occluding zone and added to them
//!    elsewhere; at the end colour is divided by coverage.
//!
//! Reduced resolution: when a render has more than one plane and a kernel is wide and smooth,
//! the layer is box-averaged by an integer factor `f`, convolved with the kernel resampled to
//! the coarse grid and upsampled bilinearly. `f` is the largest factor (at most
//! `MAX_REDUCE`, 8) whose extra blur changes a sharp edge's blurred profile by at
//! most [`RenderSettings::reduce_tolerance`] and that keeps at least
//! [`RenderSettings::min_coarse_px`] coarse pixels across the kernel
//! (`kernel::reduce_factor`). A single-plane (flat) render always runs at full
//! resolution, so it equals the image convolved with that plane's PSF.

use std::borrow::Borrow;

use rayon::prelude::*;

use crate::composite::Accumulator;
use crate::convolve::{Convolver, Field, Kernel, Method};
use crate::kernel::{coarse_kernel, kernel_for, reduce_factor, upsample};
use crate::layers::{Assignment, Rect};
use crate::matte::EdgeSplit;
use crate::resample::LayerFields;
use crate::RenderError;
use raster::{DepthMap, LinearImage};

mod fields;

/// Default smallest depth jump for an occluding edge (D): about two of the seed's plane
/// spacings at a 6 mm pupil, below which a pixel's blur barely depends on its layer.
const DEFAULT_EDGE_JUMP_D: f64 = 0.1;

/// The PSF of one depth plane: one for all channels, or one per channel (R, G, B).
#[derive(Debug, Clone, PartialEq)]
pub enum PlanePsf {
    /// One PSF for all three channels.
    Mono(optics::Psf),
    /// One PSF per channel, R G B.
    Rgb(Box<[optics::Psf; 3]>),
}

/// A depth plane: its dioptric distance (1/m; 0 is infinity) and its object-space PSF.
#[derive(Debug, Clone, PartialEq)]
pub struct DepthPlane {
    /// Dioptric distance of the plane in 1/m.
    pub diopters: f64,
    /// The PSF at that distance (any sampling; resampled to the image's).
    pub psf: PlanePsf,
}

/// How the render trades speed for exactness. Defaults are documented on each field.
#[derive(Debug, Clone, PartialEq)]
pub struct RenderSettings {
    /// Fill each layer's hidden part before blurring (default true). Off only to show what it
    /// prevents.
    pub fill_hidden: bool,
    /// Largest change in a sharp edge's blurred profile (fraction of its contrast) allowed by
    /// reduced-resolution convolution (default 0.01); 0 keeps every layer at full resolution.
    pub reduce_tolerance: f64,
    /// Fewest coarse pixels across a kernel when reduced (default 8).
    pub min_coarse_px: usize,
    /// Give each colour channel its own reduction factor by the same rule (default false:
    /// the smallest of the channels' factors serves all three). Per channel, the thin near
    /// wire of `crates/scene/tests/layered.rs` measured 44.49 dB against the reference instead
    /// of 45.13 dB (the rule bounds an edge's profile, not where a thin object lands on the
    /// coarse grid), beyond the 0.2 dB a speed-up may cost; it reduces 31 instead of 10 of
    /// the 69 layers of the normal eye on the ground-plane scene.
    pub reduce_per_channel: bool,
    /// Convolution algorithm (default [`Method::Auto`]: direct for small kernels, else FFT).
    pub method: Method,
    /// Layers blurred at once, each on its own thread (default 0: twice the rayon threads).
    pub layers_in_flight: usize,
    /// Split the pixels of occluding edges between their two surfaces before layering
    /// (default true; the `matte` module). Off, each edge pixel goes whole to its depth.
    pub matte_edges: bool,
    /// Smallest jump in dioptric distance between neighbouring pixels that can be an
    /// occluding edge for matting (default 0.1 D, two plane spacings at a 6 mm pupil).
    pub edge_jump_d: f64,
    /// Convolve each layer only over its bounding box plus the kernel's reach (default true).
    /// Off, every layer is convolved over the whole frame: the straightforward method that
    /// benchmarks compare against.
    pub crop: bool,
    /// Let the layers of a continuous surface add instead of hiding each other (default
    /// true): a layer hides what is behind it, and the hidden part behind it is filled, only
    /// near an occluding edge (a jump of at least [`RenderSettings::edge_jump_d`], sharp or
    /// graded over up to 128 pixels as in a depth map from stereo or a depth estimator, between
    /// flatter surfaces; `occlusion::occluding_zone`). Off, every layer is put "over" the ones
    /// behind it everywhere, and a sloping surface shows a line at each plane boundary.
    pub slopes_add: bool,
}

impl RenderSettings {
    /// The straightforward method: whole-frame FFT convolution of every layer at full
    /// resolution, same steps otherwise. For benchmarks and as a reference.
    pub fn naive() -> RenderSettings {
        RenderSettings {
            reduce_tolerance: 0.0,
            method: Method::Fft,
            crop: false,
            ..RenderSettings::default()
        }
    }
}

impl Default for RenderSettings {
    fn default() -> Self {
        RenderSettings {
            fill_hidden: true,
            reduce_tolerance: 0.01,
            min_coarse_px: 8,
            reduce_per_channel: false,
            method: Method::Auto,
            layers_in_flight: 0,
            matte_edges: true,
            edge_jump_d: DEFAULT_EDGE_JUMP_D,
            crop: true,
            slopes_add: true,
        }
    }
}

/// What the render did with one layer.
#[derive(Debug, Clone, PartialEq)]
pub struct LayerStats {
    /// Dioptric distance of the plane.
    pub diopters: f64,
    /// Output region written (full-resolution pixels).
    pub region: Rect,
    /// Kernel radius in full-resolution pixels.
    pub kernel_radius: usize,
    /// Reduction factor used for each channel, R G B (1 = full resolution; one value thrice
    /// when the layer's PSFs are one for all channels).
    pub reduce: [usize; 3],
}

/// A finished render.
#[derive(Debug, Clone)]
pub struct Rendered {
    /// The simulated image, linear light, same size and sampling as the input.
    pub image: LinearImage,
    /// Coverage per channel before normalisation (1 means no light was lost or gained).
    pub coverage: [Vec<f32>; 3],
    /// One entry per non-empty layer, far to near.
    pub layers: Vec<LayerStats>,
}

/// A blurred layer ready for compositing.
struct Blurred {
    region: Rect,
    colour: [Vec<f32>; 3],
    coverage: [Vec<f32>; 3],
    stats: LayerStats,
}

/// Everything the layers share.
struct Context<'a> {
    image: &'a LinearImage,
    assign: Assignment,
    boxes: Vec<Option<Rect>>,
    kernels: Vec<[Kernel; 3]>,
    mono: Vec<bool>,
    fill_radius: Vec<usize>,
    /// Reduction factor of each plane's kernel in each channel.
    reduce: Vec<[usize; 3]>,
    reduce_per_channel: bool,
    convolver: Convolver,
    diopters: Vec<f64>,
    crop: bool,
    uses_next: Vec<bool>,
    depth: &'a [f32],
    /// The split pixels of occluding edges.
    edges: EdgeSplit,
    /// Whether each pixel's layers hide what is behind them (full frame, the occluding zone;
    /// `None`: everywhere).
    occludes: Option<Vec<bool>>,
}

/// Renders `image` as seen by an eye whose depth PSFs are `planes` (sorted far to near, i.e.
/// increasing diopters), with depths from `depth` (same size). Depths outside the planes go to
/// the nearest end plane. `progress(done, total)` is called after each layer.
///
/// This is the layer machinery on PSFs the caller supplies (synthetic kernels, a PSF from
/// elsewhere); [`crate::Simulator`] computes an eye's PSFs and calls it.
pub fn render<P: Borrow<DepthPlane> + Sync>(
    image: &LinearImage,
    depth: &DepthMap,
    planes: &[P],
    settings: &RenderSettings,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<Rendered, RenderError> {
    render_cancellable(image, depth, planes, settings, progress, &|| false)
}

/// [`render`] that stops with [`RenderError::Cancelled`] once `cancelled()` says so (checked
/// before each group of layers).
pub(crate) fn render_cancellable<P: Borrow<DepthPlane> + Sync>(
    image: &LinearImage,
    depth: &DepthMap,
    planes: &[P],
    settings: &RenderSettings,
    progress: &(dyn Fn(usize, usize) + Sync),
    cancelled: &(dyn Fn() -> bool + Sync),
) -> Result<Rendered, RenderError> {
    let planes: Vec<&DepthPlane> = planes.iter().map(Borrow::borrow).collect();
    let (w, h) = (image.width(), image.height());
    if (depth.width(), depth.height()) != (w, h) {
        return Err(raster::ImageError::SizeMismatch {
            what: "depth map",
            expected: (w, h),
            got: (depth.width(), depth.height()),
        }
        .into());
    }
    if planes.is_empty() {
        return Err(RenderError::NoPlanes);
    }
    for (i, p) in planes.iter().enumerate() {
        if !p.diopters.is_finite() || (i > 0 && p.diopters <= planes[i - 1].diopters) {
            return Err(RenderError::PlanesNotSorted {
                index: i,
                diopters: p.diopters,
            });
        }
    }
    if settings.edge_jump_d.is_nan() || settings.edge_jump_d < 0.0 {
        return Err(RenderError::BadSetting {
            name: "edge_jump_d",
            value: settings.edge_jump_d,
            expected: "not negative (diopters)",
        });
    }
    let diopters: Vec<f64> = planes.iter().map(|p| p.diopters).collect();
    let edges = if settings.matte_edges && planes.len() > 1 {
        EdgeSplit::new(image, depth, &diopters, settings.edge_jump_d as f32)
    } else {
        EdgeSplit::default()
    };
    let mut assign = Assignment::new(depth, &diopters);
    edges.patch(&mut assign);
    let mut boxes = assign.bounding_boxes(w);
    let ap = image.arcmin_per_px();
    let kernels: Vec<[Kernel; 3]> = planes
        .par_iter()
        .map(|p| {
            let ks: [Kernel; 3] = match &p.psf {
                PlanePsf::Mono(psf) => {
                    let k = kernel_for(psf, ap);
                    [k.clone(), k.clone(), k]
                }
                PlanePsf::Rgb(psfs) => std::array::from_fn(|c| kernel_for(&psfs[c], ap)),
            };
            let r = ks.iter().map(Kernel::radius).max().unwrap_or(0);
            ks.map(|k| k.padded(r))
        })
        .collect();
    let mono = planes
        .iter()
        .map(|p| matches!(p.psf, PlanePsf::Mono(_)))
        .collect();
    // Layer k holds the pixels whose far plane is k; those between planes k and k+1 are
    // blurred partly with plane k+1's PSF too.
    let mut uses_next = vec![false; planes.len()];
    for (&p, &t) in assign.plane.iter().zip(&assign.near_alpha) {
        if t > 0.0 {
            uses_next[p as usize] = true;
        }
    }
    edges.grow(&mut boxes, &mut uses_next, w);
    let radius: Vec<usize> = (0..planes.len())
        .map(|k| {
            let r = kernels[k][0].radius();
            if uses_next[k] {
                r.max(kernels[k + 1][0].radius())
            } else {
                r
            }
        })
        .collect();
    // Fill radius: this plane's kernel radius plus the largest radius of the nearer planes
    // whose layers come within reach of this one (a near object elsewhere in the frame cannot
    // uncover this layer).
    let fill_radius: Vec<usize> = (0..planes.len())
        .map(|k| {
            let Some(bk) = boxes[k].filter(|_| settings.fill_hidden) else {
                return 0;
            };
            let nearer = (k + 1..planes.len())
                .filter(|&j| {
                    boxes[j].is_some_and(|bj| {
                        let m = radius[k] + radius[j];
                        bj.x0 < bk.x1 + m
                            && bk.x0 < bj.x1 + m
                            && bj.y0 < bk.y1 + m
                            && bk.y0 < bj.y1 + m
                    })
                })
                .map(|j| radius[j])
                .max()
                .unwrap_or(0);
            radius[k] + nearer
        })
        .collect();
    let occludes = (settings.slopes_add && planes.len() > 1).then(|| {
        let reach: usize = fill_radius.iter().copied().max().unwrap_or(0);
        crate::occlusion::occluding_zone(w, h, depth.diopters(), settings.edge_jump_d as f32, reach)
    });
    let reducible = planes.len() > 1 && settings.reduce_tolerance > 0.0;
    // Each channel on its own: a colour PSF's channels differ in focus (the chromatic eye), so
    // the channel far from focus may be reduced while the sharp one is not (used only with
    // `reduce_per_channel`).
    let reduce = kernels
        .iter()
        .map(|ks| {
            ks.each_ref().map(|k| {
                if reducible {
                    reduce_factor(k, settings.reduce_tolerance, settings.min_coarse_px)
                } else {
                    1
                }
            })
        })
        .collect();
    let ctx = Context {
        image,
        assign,
        boxes,
        kernels,
        mono,
        fill_radius,
        reduce,
        reduce_per_channel: settings.reduce_per_channel,
        convolver: Convolver::new(settings.method),
        diopters,
        crop: settings.crop,
        uses_next,
        depth: depth.diopters(),
        edges,
        occludes,
    };

    let todo: Vec<usize> = (0..planes.len())
        .filter(|&k| ctx.boxes[k].is_some())
        .collect();
    let in_flight = match settings.layers_in_flight {
        0 => 2 * rayon::current_num_threads(),
        n => n,
    };
    let mut acc = Accumulator::new(w, h);
    let mut stats = Vec::with_capacity(todo.len());
    let mut done = 0;
    for chunk in todo.chunks(in_flight.max(1)) {
        if cancelled() {
            return Err(RenderError::Cancelled);
        }
        let blurred: Vec<Blurred> = chunk.par_iter().map(|&k| ctx.blur_layer(k)).collect();
        for b in blurred {
            acc.over_where(
                b.region,
                [&b.colour[0], &b.colour[1], &b.colour[2]],
                [&b.coverage[0], &b.coverage[1], &b.coverage[2]],
                ctx.occludes.as_deref(),
            );
            stats.push(b.stats);
            done += 1;
            progress(done, todo.len());
        }
    }
    Ok(Rendered {
        image: acc.finish(ap),
        coverage: std::array::from_fn(|c| acc.coverage(c).to_vec()),
        layers: stats,
    })
}

impl Context<'_> {
    /// Whether layer `k` needs one kernel for all channels.
    fn mono_layer(&self, k: usize) -> bool {
        self.mono[k] && (!self.uses_next[k] || self.mono[k + 1])
    }

    /// The kernels of layer `k` (this plane's, then the next plane's when used), padded to
    /// one radius.
    fn layer_kernels(&self, k: usize) -> Vec<Kernel> {
        let nk = if self.mono_layer(k) { 1 } else { 3 };
        let mut ks: Vec<Kernel> = self.kernels[k][..nk].to_vec();
        if self.uses_next[k] {
            ks.extend(self.kernels[k + 1][..nk].iter().cloned());
        }
        let r = ks.iter().map(Kernel::radius).max().unwrap_or(0);
        ks.iter().map(|kk| kk.padded(r)).collect()
    }

    /// The convolution outputs of a layer, each a sum of `(field, kernel)` terms: colour R G
    /// B, then coverage R (G B); with a next plane, each adds the same convolution of the
    /// part blurred by its kernels (fields 4 to 7).
    fn jobs(&self, k: usize) -> Vec<Vec<(usize, usize)>> {
        let base: Vec<(usize, usize)> = if self.mono_layer(k) {
            vec![(0, 0), (1, 0), (2, 0), (3, 0)]
        } else {
            vec![(0, 0), (1, 1), (2, 2), (3, 0), (3, 1), (3, 2)]
        };
        let nk = if self.mono_layer(k) { 1 } else { 3 };
        base.iter()
            .map(|&(f, kk)| {
                let mut terms = vec![(f, kk)];
                if self.uses_next[k] {
                    terms.push((f + 4, kk + nk));
                }
                terms
            })
            .collect()
    }

    /// The reduction factor of layer `k` in each channel: the smaller of its plane's and,
    /// when used, the next plane's; the smallest of the three unless
    /// [`RenderSettings::reduce_per_channel`].
    fn layer_factors(&self, k: usize) -> [usize; 3] {
        let each: [usize; 3] = std::array::from_fn(|c| {
            let f = self.reduce[k][c];
            if self.uses_next[k] {
                f.min(self.reduce[k + 1][c])
            } else {
                f
            }
        });
        if self.reduce_per_channel {
            each
        } else {
            [each.into_iter().min().unwrap_or(1); 3]
        }
    }

    fn blur_layer(&self, k: usize) -> Blurred {
        let (w, h) = (self.image.width(), self.image.height());
        let lf = self.layer_fields(k);
        let kernels = self.layer_kernels(k);
        let r = kernels[0].radius();
        let out = lf.region.grown_clipped(r, w, h);
        let mono = self.mono_layer(k);
        let factors = if mono {
            [self.layer_factors(k)[0]; 3]
        } else {
            self.layer_factors(k)
        };
        let jobs = self.jobs(k);
        // Outputs are colour R G B then coverage (R G B, or one for all): the channels that
        // share a factor are convolved together, so their coverage shares its spectra.
        let channel = |o: usize| if mono { 0 } else { o % 3 };
        let mut distinct = factors.to_vec();
        distinct.sort_unstable();
        distinct.dedup();
        let mut results: Vec<Option<Vec<f32>>> = vec![None; jobs.len()];
        for f in distinct {
            let picked: Vec<usize> = (0..jobs.len())
                .filter(|&o| factors[channel(o)] == f)
                .collect();
            let group: Vec<Vec<(usize, usize)>> = picked.iter().map(|&o| jobs[o].clone()).collect();
            let got = self.convolve_at(&lf, &kernels, &group, f, out);
            for (o, v) in picked.into_iter().zip(got) {
                results[o] = Some(v);
            }
        }
        let mut it = results
            .into_iter()
            .map(|v| v.expect("every output convolved"));
        let colour: [Vec<f32>; 3] = std::array::from_fn(|_| it.next().expect("three colours"));
        let coverage: [Vec<f32>; 3] = if mono {
            let a = it.next().expect("coverage");
            [a.clone(), a.clone(), a]
        } else {
            std::array::from_fn(|_| it.next().expect("three coverages"))
        };
        Blurred {
            region: out,
            colour,
            coverage,
            stats: LayerStats {
                diopters: self.diopters[k],
                region: out,
                kernel_radius: r,
                reduce: factors,
            },
        }
    }

    /// The outputs `jobs` of a layer's fields `lf` and `kernels` (all of one radius) over the
    /// region `out`, convolved at resolution reduced by `f` (1: full resolution).
    fn convolve_at(
        &self,
        lf: &LayerFields,
        kernels: &[Kernel],
        jobs: &[Vec<(usize, usize)>],
        f: usize,
        out: Rect,
    ) -> Vec<Vec<f32>> {
        let r = kernels[0].radius();
        let mut used = vec![false; lf.fields.len()];
        jobs.iter().flatten().for_each(|&(fi, _)| used[fi] = true);
        // The fields are sampled row by row as the convolution reads them (never held whole
        // on the convolution's grid: that was eight allocations, each zeroed and faulted in,
        // per layer).
        let convolve = |x0: isize, y0: isize, iw: usize, ih: usize, ks: &[Kernel]| {
            let sampler = &lf.sampler(x0, y0, iw, ih, f);
            let rows: Vec<_> = (0..lf.fields.len())
                .map(|fi| {
                    move |y: usize, out: &mut [f32], s: &mut Vec<f32>| sampler.row(fi, y, out, s)
                })
                .collect();
            let fields: Vec<Field> = (0..lf.fields.len())
                .map(|fi| {
                    if used[fi] {
                        Field::Rows(&rows[fi])
                    } else {
                        Field::Samples(&[])
                    }
                })
                .collect();
            let ks: Vec<&Kernel> = ks.iter().collect();
            self.convolver.convolve_fields(iw, ih, &fields, &ks, jobs)
        };
        if f == 1 {
            let (iw, ih) = (out.width() + 2 * r, out.height() + 2 * r);
            let (x0, y0) = (out.x0 as isize - r as isize, out.y0 as isize - r as isize);
            return convolve(x0, y0, iw, ih, kernels);
        }
        let coarse: Vec<Kernel> = kernels.iter().map(|kk| coarse_kernel(kk, f)).collect();
        let rc = coarse.iter().map(Kernel::radius).max().unwrap_or(0);
        let coarse: Vec<Kernel> = coarse.iter().map(|kk| kk.padded(rc)).collect();
        // Coarse output cells covering the output region with one cell to spare for
        // interpolation; cell m covers frame pixels [m f, m f + f).
        let fi = f as isize;
        let cx0 = (out.x0 as isize).div_euclid(fi) - 1;
        let cy0 = (out.y0 as isize).div_euclid(fi) - 1;
        let cx1 = (out.x1 as isize + fi - 1).div_euclid(fi) + 1;
        let cy1 = (out.y1 as isize + fi - 1).div_euclid(fi) + 1;
        let (cw, ch) = ((cx1 - cx0) as usize, (cy1 - cy0) as usize);
        let (iw, ih) = (cw + 2 * rc, ch + 2 * rc);
        let small = convolve(cx0 - rc as isize, cy0 - rc as isize, iw, ih, &coarse);
        small
            .iter()
            .map(|s| upsample(s, cw, ch, cx0, cy0, f, out))
            .collect()
    }
}
