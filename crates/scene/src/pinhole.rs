//! The scene as seen from the pupil centre: colour (antialiased) and exact depth.
//!
//! Each pixel is the mean of its colour over its area (a box filter), estimated from
//! `supersample x supersample` rays through the centres of equal sub-cells; its depth is that
//! of the ray through the pixel centre (an average of depths across an occlusion edge would be
//! a depth where nothing is), infinite where no object is.
//!
//! Objects with a luminance in cd/m2 (lamps, headlights) can be thousands of times the white
//! and only a pixel or two across, where a handful of sub-cell rays would count their area,
//! and so their light, by whole sub-cells, or miss a lamp between them. So the pixels such an
//! object may cover are sampled more finely, with [`SAMPLES_ACROSS_EMITTER`] rays across its
//! smallest side (at most [`MAX_EMITTER_SUPERSAMPLE`] per pixel side): summed over the image,
//! pixel value times pixel solid angle is then the lamp's luminance times its solid angle
//! within about 1% down to a quarter of a pixel across. And where such an object gives more
//! than half of a pixel's light, the pixel's depth is that object's (at its sample nearest the
//! centre), so that a lamp smaller than a pixel is blurred as a lamp at its own distance, not
//! as the sky behind it. Scenes without such objects render as before, ray for ray.

use crate::geometry::{Shape, Vec3, View};
use crate::luminance::rec709_y;
use crate::{Object, Scene};
use rayon::prelude::*;

/// Rays across the smallest side of a small object given in cd/m2: about 800 on a disc, whose
/// area a square grid of rays then counts to about 1% wherever the disc falls on the grid
/// (16 across left 3.5% where the disc's centre is on a grid line).
pub const SAMPLES_ACROSS_EMITTER: f64 = 32.0;
/// Most rays per pixel side near a small emitter (16384 a pixel, paid only in the pixels it
/// may cover): [`SAMPLES_ACROSS_EMITTER`] across down to a quarter of a pixel.
pub const MAX_EMITTER_SUPERSAMPLE: usize = 128;
/// Share of a pixel's light (Rec.709 `Y`) above which an emitter's depth becomes the pixel's.
const EMITTER_DEPTH_SHARE: f64 = 0.5;

/// A rendered scene: linear RGB and depth, with its angular sampling.
#[derive(Debug, Clone, PartialEq)]
pub struct SceneImage {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// Angle of one pixel at the centre, arcmin.
    pub arcmin_per_px: f64,
    /// Linear RGB, row-major, interleaved.
    pub rgb: Vec<f32>,
    /// Depth (`Z`) in metres per pixel; `f32::INFINITY` for the background.
    pub depth_m: Vec<f32>,
}

/// The pixels a small emitter may cover (a box in continuous pixel coordinates, holding its
/// whole projection) and the rays per pixel side it needs there.
#[derive(Debug, Clone, Copy)]
struct Footprint {
    cols: [f64; 2],
    rows: [f64; 2],
    n: usize,
}

/// Continuous pixel coordinates of a point in front of the eye (`Z > 0`).
fn project(view: &View, p: Vec3) -> [f64; 2] {
    let t = view.tan_per_px();
    [
        p[0] / p[2] / t + 0.5 * view.width as f64,
        0.5 * view.height as f64 - p[1] / p[2] / t,
    ]
}

/// Where a small object given in cd/m2 needs more rays than `base` per pixel side, and how
/// many; `None` for other objects, planes, and objects that reach behind the eye (not small).
fn footprint(object: &Object, view: &View, base: usize) -> Option<Footprint> {
    object.luminance_cd_m2?;
    let s = &object.surface;
    let half = match s.shape {
        Shape::Rect { width_m, height_m } => [0.5 * width_m, 0.5 * height_m],
        Shape::Disc { diameter_m } => [0.5 * diameter_m; 2],
        Shape::Plane => return None,
    };
    let at = |a: f64, b: f64| -> Vec3 {
        [0, 1, 2].map(|k| s.center_m[k] + a * half[0] * s.u[k] + b * half[1] * s.v[k])
    };
    // The corners of the bounding rectangle: the projection of a flat object wholly in front
    // of the eye lies within the hull of its corners' projections.
    let corners = [at(-1.0, -1.0), at(1.0, -1.0), at(1.0, 1.0), at(-1.0, 1.0)];
    if corners.iter().any(|c| c[2] <= 0.0) {
        return None;
    }
    let px = corners.map(|c| project(view, c));
    let span = |a: Vec3, b: Vec3| {
        let (pa, pb) = (project(view, a), project(view, b));
        (pa[0] - pb[0]).hypot(pa[1] - pb[1])
    };
    // Smallest projected side, through the centre: an object seen edge-on gets the most rays.
    let side_px = span(at(-1.0, 0.0), at(1.0, 0.0)).min(span(at(0.0, -1.0), at(0.0, 1.0)));
    let wanted = (SAMPLES_ACROSS_EMITTER / side_px).ceil();
    let n = if wanted.is_finite() {
        (wanted as usize).min(MAX_EMITTER_SUPERSAMPLE)
    } else {
        MAX_EMITTER_SUPERSAMPLE
    };
    if n <= base {
        return None;
    }
    let range = |k: usize| {
        let v = px.map(|p| p[k]);
        [
            v.iter().cloned().fold(f64::INFINITY, f64::min),
            v.iter().cloned().fold(f64::NEG_INFINITY, f64::max),
        ]
    };
    Some(Footprint {
        cols: range(0),
        rows: range(1),
        n,
    })
}

/// Rays per pixel side at pixel `(col, row)`: `base`, or more where a small emitter may be.
fn rays_per_side(footprints: &[Footprint], col: usize, row: usize, base: usize) -> usize {
    let (x, y) = (col as f64, row as f64);
    footprints
        .iter()
        .filter(|f| f.cols[0] < x + 1.0 && f.cols[1] > x && f.rows[0] < y + 1.0 && f.rows[1] > y)
        .map(|f| f.n)
        .fold(base, usize::max)
}

/// Light an emitter gives one pixel: its index, the summed `Y` of its rays, and the depth of its
/// ray nearest the pixel centre with that ray's squared distance from the centre.
struct EmitterLight {
    object: usize,
    y: f64,
    depth_m: f64,
    distance2: f64,
}

/// Renders the scene from the pupil centre.
pub fn rasterize(scene: &Scene) -> SceneImage {
    let view = scene.view;
    let (w, h) = (view.width, view.height);
    let base = scene.supersample.max(1);
    let footprints: Vec<Footprint> = scene
        .objects
        .iter()
        .filter_map(|o| footprint(o, &view, base))
        .collect();
    let mut rgb = vec![0.0f32; w * h * 3];
    let mut depth_m = vec![f32::INFINITY; w * h];
    rgb.par_chunks_mut(w * 3)
        .zip(depth_m.par_chunks_mut(w))
        .enumerate()
        .for_each(|(row, (rgb_row, depth_row))| {
            let mut emitters: Vec<EmitterLight> = Vec::new();
            for col in 0..w {
                let n = rays_per_side(&footprints, col, row, base);
                emitters.clear();
                let mut sum = [0.0f32; 3];
                for i in 0..n {
                    for j in 0..n {
                        let dx = (j as f64 + 0.5) / n as f64;
                        let dy = (i as f64 + 0.5) / n as f64;
                        let d = view.direction(col as f64 + dx, row as f64 + dy);
                        let c = match scene.trace_index([0.0; 3], [d[0], d[1], 1.0]) {
                            Some((k, hit)) => {
                                let object = &scene.objects[k];
                                let c = object.color_at(&hit);
                                if object.luminance_cd_m2.is_some() {
                                    let r2 = (dx - 0.5).powi(2) + (dy - 0.5).powi(2);
                                    add_light(&mut emitters, k, rec709_y(c), hit.depth_m, r2);
                                }
                                c
                            }
                            None => scene.background,
                        };
                        for k in 0..3 {
                            sum[k] += c[k];
                        }
                    }
                }
                let inv = 1.0 / (n * n) as f32;
                for k in 0..3 {
                    rgb_row[3 * col + k] = sum[k] * inv;
                }
                let d = view.direction(col as f64 + 0.5, row as f64 + 0.5);
                let centre = scene.trace_index([0.0; 3], [d[0], d[1], 1.0]);
                if let Some((_, hit)) = centre {
                    depth_row[col] = hit.depth_m as f32;
                }
                let total_y = rec709_y(sum);
                let brightest = emitters.iter().max_by(|a, b| a.y.total_cmp(&b.y));
                if let Some(e) = brightest {
                    let on_it = centre.is_some_and(|(k, _)| k == e.object);
                    if !on_it && e.y > EMITTER_DEPTH_SHARE * total_y {
                        depth_row[col] = e.depth_m as f32;
                    }
                }
            }
        });
    SceneImage {
        width: w,
        height: h,
        arcmin_per_px: view.arcmin_per_px(),
        rgb,
        depth_m,
    }
}

/// Adds one ray's light `y` on emitter `object` (at `depth_m`, `distance2` from the centre).
fn add_light(
    emitters: &mut Vec<EmitterLight>,
    object: usize,
    y: f64,
    depth_m: f64,
    distance2: f64,
) {
    match emitters.iter_mut().find(|e| e.object == object) {
        Some(e) => {
            e.y += y;
            if distance2 < e.distance2 {
                e.depth_m = depth_m;
                e.distance2 = distance2;
            }
        }
        None => emitters.push(EmitterLight {
            object,
            y,
            depth_m,
            distance2,
        }),
    }
}

impl SceneImage {
    /// The colour image and its depth in dioptric distance (`1 / z`, 0 for the background),
    /// as the simulator takes them. Depth is divided in `f64` and rounded once to `f32`, as a
    /// depth file in metres is read, so the two give the same planes.
    pub fn pictures(&self) -> Result<(raster::LinearImage, raster::DepthMap), raster::ImageError> {
        let image = raster::LinearImage::from_interleaved(
            self.width,
            self.height,
            self.arcmin_per_px,
            &self.rgb,
        )?;
        let diopters = self
            .depth_m
            .iter()
            .map(|&z| (1.0 / z as f64) as f32)
            .collect();
        let depth = raster::DepthMap::from_diopters(self.width, self.height, diopters)?;
        Ok((image, depth))
    }
}
