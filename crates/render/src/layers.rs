//! Depth planes and the split of each pixel between its two nearest planes.
//!
//! Planes are sorted by dioptric distance, farthest (smallest D) first. A pixel at depth `D`
//! between planes `k` and `k+1` is split linearly in diopters: weight `1 - t` on plane `k` and
//! `t = (D - D_k) / (D_{k+1} - D_k)` on plane `k+1`; depths outside the planes go wholly to the
//! end plane. The two shares must add, not occlude each other, so they stay in one layer: layer
//! `k` holds the pixels whose far plane is `k` (opacity 1), and the renderer blurs their
//! `1 - t` share with plane `k`'s PSF and their `t` share with plane `k+1`'s, then adds the
//! two. Each pixel is so blurred by the PSF interpolated linearly in diopters between its two
//! planes, and its coverage is blurred once: no seams between planes, and no silhouette made
//! more opaque by compositing two partial copies of one surface.
//!
//! A pixel whose far plane is nearer than `k` hides layer `k` there (the layer is occluded,
//! not absent): [`Role::Hidden`].

use raster::DepthMap;
use rayon::prelude::*;

/// Pixels per task when a pass over every pixel runs in parallel: large enough that the task
/// overhead vanishes, small enough that two cores share a 1080p frame evenly.
const PIXELS_PER_TASK: usize = 1 << 16;

/// The seed's plane spacing in diopters for a pupil of `pupil_mm`: `dD = Theta / p` with
/// `Theta` = 1 arcmin (0.0485 D at 6 mm), so neighbouring planes' blur disks differ by 1
/// arcmin. The same rule as the PSF stack's ([`optics::psf::stack::default_spacing_d`]).
pub fn default_spacing_d(pupil_mm: f64) -> f64 {
    optics::psf::stack::default_spacing_d(pupil_mm)
}

/// Planes at the multiples of `spacing_d` (`0, dD, 2 dD, ...` diopters) that bracket the
/// depths present, keeping only those that some pixel uses. A flat scene gives one plane at
/// exactly its depth.
///
/// Anchoring the grid at infinity (0 D) rather than at the farthest depth present means two
/// pictures with different depth ranges (the frames of a clip, a chart and a street seen by
/// one eye) share their planes wherever their depths overlap, so a PSF cache keyed by plane
/// serves both.
pub fn plan_planes(depth: &DepthMap, spacing_d: f64) -> Vec<f64> {
    let (lo, hi) = depth.range();
    let (lo, hi) = (lo as f64, hi as f64);
    if lo == hi {
        return vec![lo];
    }
    let grid = grid_planes(lo, hi, spacing_d);
    let n = grid.len();
    let used = depth
        .diopters()
        .par_chunks(PIXELS_PER_TASK)
        .map(|chunk| {
            let mut used = vec![false; n];
            for &d in chunk {
                let (k, t) = locate(&grid, d as f64);
                used[k] = true;
                if t > 0.0 {
                    used[k + 1] = true;
                }
            }
            used
        })
        .reduce(
            || vec![false; n],
            |a, b| a.iter().zip(&b).map(|(&x, &y)| x || y).collect(),
        );
    grid.into_iter()
        .zip(used)
        .filter_map(|(d, u)| u.then_some(d))
        .collect()
}

/// Every plane of the grid `k * spacing_d` from the one at or before `far_d` to the one at
/// or after `near_d` (diopters, far to near). Each plane is `k * spacing_d` for a whole `k`
/// whatever the range, so that pictures with different depth ranges share planes exactly.
fn grid_planes(far_d: f64, near_d: f64, spacing_d: f64) -> Vec<f64> {
    // A depth within this fraction of a spacing of a grid plane is on it: rounding in the
    // f32 depth map must not add a plane that holds nothing.
    const ON_PLANE: f64 = 1e-6;
    let k0 = (far_d / spacing_d + ON_PLANE).floor();
    let k1 = (near_d / spacing_d - ON_PLANE).ceil().max(k0);
    let n = (k1 - k0) as usize + 1;
    (0..n).map(|k| (k0 + k as f64) * spacing_d).collect()
}

/// The far plane `k` of dioptric distance `d` among `planes` (sorted ascending, not empty)
/// and its weight `t` on plane `k + 1` (0 on a plane, or beyond either end).
pub fn locate(planes: &[f64], d: f64) -> (usize, f32) {
    // Index of the last plane at or before d (farther or equal).
    let k = planes.partition_point(|&p| p <= d).saturating_sub(1);
    let t = if k + 1 < planes.len() && d > planes[k] {
        ((d - planes[k]) / (planes[k + 1] - planes[k])) as f32
    } else {
        0.0
    };
    (k, t)
}

/// How a pixel relates to one layer.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Role {
    /// The pixel belongs to the layer (opacity 1); the value is its weight `t` on the next
    /// nearer plane, whose PSF blurs that share of it.
    Visible(f32),
    /// The pixel is nearer than the layer: the layer is behind it.
    Hidden,
    /// The pixel is farther than the layer: the layer is empty there.
    Empty,
}

/// Each pixel's far plane and its opacity on the next nearer plane.
#[derive(Debug, Clone, PartialEq)]
pub struct Assignment {
    /// Index of the pixel's far plane (opacity 1 there).
    pub plane: Vec<u32>,
    /// Weight `t` on plane `plane + 1` (0 when the pixel lies on its far plane).
    pub near_alpha: Vec<f32>,
    /// Number of planes.
    pub planes: usize,
}

impl Assignment {
    /// The split of every pixel of `depth` between `planes` (sorted ascending, not empty).
    ///
    /// # Panics
    /// If `planes` is empty (checked by the pipeline).
    pub fn new(depth: &DepthMap, planes: &[f64]) -> Assignment {
        assert!(!planes.is_empty(), "no planes");
        let n = planes.len();
        let (plane, near_alpha) = depth
            .diopters()
            .par_iter()
            .with_min_len(PIXELS_PER_TASK)
            .map(|&d| {
                let (k, t) = locate(planes, d as f64);
                (k as u32, t)
            })
            .unzip();
        Assignment {
            plane,
            near_alpha,
            planes: n,
        }
    }

    /// Pixel `i`'s role in layer `k` (the layer of the pixels whose far plane is `k`).
    pub fn role(&self, i: usize, k: usize) -> Role {
        let p = self.plane[i] as usize;
        if p == k {
            Role::Visible(self.near_alpha[i])
        } else if p > k {
            Role::Hidden
        } else {
            Role::Empty
        }
    }

    /// Bounding box `[x0, x1) x [y0, y1)` of each layer's visible pixels in a `width`-wide
    /// image; `None` for an empty layer.
    pub fn bounding_boxes(&self, width: usize) -> Vec<Option<Rect>> {
        // Whole rows per task, each task's boxes merged (a union: the order does not matter).
        let rows_per_task = PIXELS_PER_TASK.div_ceil(width.max(1));
        self.plane
            .par_chunks(rows_per_task * width.max(1))
            .enumerate()
            .map(|(task, chunk)| {
                let mut boxes: Vec<Option<Rect>> = vec![None; self.planes];
                let y0 = task * rows_per_task;
                for (row, line) in chunk.chunks(width.max(1)).enumerate() {
                    for (x, &p) in line.iter().enumerate() {
                        Rect::include(&mut boxes[p as usize], x, y0 + row);
                    }
                }
                boxes
            })
            .reduce(
                || vec![None; self.planes],
                |a, b| {
                    a.into_iter()
                        .zip(b)
                        .map(|(a, b)| Rect::union(a, b))
                        .collect()
                },
            )
    }
}

/// A pixel rectangle `[x0, x1) x [y0, y1)`; coordinates may lie outside the frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Rect {
    /// First column.
    pub x0: usize,
    /// One past the last column.
    pub x1: usize,
    /// First row.
    pub y0: usize,
    /// One past the last row.
    pub y1: usize,
}

impl Rect {
    /// Width in pixels.
    pub fn width(&self) -> usize {
        self.x1 - self.x0
    }

    /// Height in pixels.
    pub fn height(&self) -> usize {
        self.y1 - self.y0
    }

    /// Grows the box `b` (`None`: empty) to hold pixel `(x, y)`.
    pub fn include(b: &mut Option<Rect>, x: usize, y: usize) {
        let r = b.get_or_insert(Rect {
            x0: x,
            x1: x + 1,
            y0: y,
            y1: y + 1,
        });
        (r.x0, r.x1) = (r.x0.min(x), r.x1.max(x + 1));
        (r.y0, r.y1) = (r.y0.min(y), r.y1.max(y + 1));
    }

    /// The smallest box holding both (`None`: empty).
    pub fn union(a: Option<Rect>, b: Option<Rect>) -> Option<Rect> {
        match (a, b) {
            (Some(a), Some(b)) => Some(Rect {
                x0: a.x0.min(b.x0),
                x1: a.x1.max(b.x1),
                y0: a.y0.min(b.y0),
                y1: a.y1.max(b.y1),
            }),
            (a, None) => a,
            (None, b) => b,
        }
    }

    /// Grown by `m` on every side, clipped to `width x height`.
    pub fn grown_clipped(&self, m: usize, width: usize, height: usize) -> Rect {
        Rect {
            x0: self.x0.saturating_sub(m),
            x1: (self.x1 + m).min(width),
            y0: self.y0.saturating_sub(m),
            y1: (self.y1 + m).min(height),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_parallel_passes_equal_a_serial_pass_over_every_pixel() {
        // Several tasks' worth of pixels, a width that does not divide them, depths spread
        // over the planes unevenly (some planes unused).
        let (w, h) = (333, 700);
        let mut s = 7u64;
        let d: Vec<f32> = (0..w * h)
            .map(|_| {
                s = s
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                let u = (s >> 40) as f32 / (1u64 << 24) as f32;
                0.2 + 2.0 * u * u * u
            })
            .collect();
        let depth = DepthMap::from_diopters(w, h, d.clone()).unwrap();
        let grid = grid_planes(0.2, 2.2, 0.05);
        let a = Assignment::new(&depth, &grid);
        let mut boxes: Vec<Option<Rect>> = vec![None; grid.len()];
        let mut used = vec![false; grid.len()];
        for (i, &v) in d.iter().enumerate() {
            let (k, t) = locate(&grid, v as f64);
            assert_eq!((a.plane[i], a.near_alpha[i]), (k as u32, t));
            Rect::include(&mut boxes[k], i % w, i / w);
            used[k] = true;
            used[k + 1] |= t > 0.0;
        }
        assert_eq!(a.bounding_boxes(w), boxes);
        let (lo, hi) = depth.range();
        let want: Vec<f64> = grid_planes(lo as f64, hi as f64, 0.05)
            .into_iter()
            .filter(|&p| grid.iter().position(|&g| g == p).is_some_and(|k| used[k]))
            .collect();
        assert_eq!(plan_planes(&depth, 0.05), want);
    }

    #[test]
    fn the_seed_spacing_at_6_mm() {
        assert!((default_spacing_d(6.0) - 0.0485).abs() < 1e-4);
        assert!((default_spacing_d(3.0) - 0.097).abs() < 1e-4);
    }

    #[test]
    fn a_flat_scene_gets_one_plane_at_its_depth() {
        let d = DepthMap::uniform(5, 4, 2.5).unwrap();
        assert_eq!(plan_planes(&d, 0.05), vec![2.5f32 as f64]);
    }

    #[test]
    fn empty_planes_are_skipped_and_the_split_is_linear() {
        // Two depths far apart: 0 D and 1 D at 0.1 D spacing: planes 0 and 1 only.
        let d = DepthMap::from_diopters(2, 1, vec![0.0, 1.0]).unwrap();
        let planes = plan_planes(&d, 0.1);
        assert_eq!(planes.len(), 2);
        assert!((planes[1] - 1.0).abs() < 1e-9);
        let d = DepthMap::from_diopters(3, 1, vec![0.0, 0.25, 1.0]).unwrap();
        let a = Assignment::new(&d, &[0.0, 0.5, 1.0]);
        assert_eq!(a.plane, vec![0, 0, 2]);
        assert_eq!(a.near_alpha, vec![0.0, 0.5, 0.0]);
        assert_eq!(a.role(1, 0), Role::Visible(0.5));
        assert_eq!(a.role(1, 1), Role::Empty);
        assert_eq!(a.role(2, 1), Role::Hidden);
        assert_eq!(a.role(0, 1), Role::Empty);
        assert_eq!(a.role(2, 2), Role::Visible(0.0));
    }

    #[test]
    fn a_pixel_between_planes_belongs_to_its_far_plane_with_its_near_weight() {
        let d = DepthMap::from_diopters(1, 1, vec![2.3]).unwrap();
        let a = Assignment::new(&d, &[0.0, 1.0, 2.0, 3.0]);
        let Role::Visible(t) = a.role(0, 2) else {
            panic!("visible in layer 2")
        };
        assert!((t - 0.3).abs() < 1e-6);
        assert_eq!(a.role(0, 3), Role::Empty);
        assert_eq!(a.role(0, 1), Role::Hidden);
        assert_eq!(a.bounding_boxes(1)[2].map(|b| b.width()), Some(1));
        assert!(a.bounding_boxes(1)[3].is_none());
    }
}
