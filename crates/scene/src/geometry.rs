//! Scene geometry: the view's pixel grid and ray intersection with planes and rectangles.
//!
//! Conventions: view coordinates in metres with the pupil centre at the origin, `X` to the
//! subject's right (ANSI `-x`), `Y` up, `Z` ahead along the line of sight. A direction is given
//! by its tangent-plane coordinates `(X/Z, Y/Z)`, the small-angle "angular position" of
//! `docs/optics.md` section 2, exact here at any angle: the image is a pinhole projection
//! with equal steps in these coordinates, so one pixel spans the same tangent step everywhere
//! and its angle at the centre is the image's arcmin per pixel. Depth is `Z`, the distance along
//! the line of sight (not along each ray), so `1 / depth` is the dioptric distance `D` of
//! section 2 in these coordinates.

/// A 3-vector in metres (view coordinates).
pub type Vec3 = [f64; 3];

/// Radians to arcmin.
pub const ARCMIN_PER_RAD: f64 = 10800.0 / std::f64::consts::PI;
/// Rays closer than this (metres) to their origin do not hit: avoids self-hits at the pupil.
const MIN_HIT_DISTANCE_M: f64 = 1e-9;

pub(crate) fn dot(a: Vec3, b: Vec3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

pub(crate) fn sub(a: Vec3, b: Vec3) -> Vec3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn cross(a: Vec3, b: Vec3) -> Vec3 {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// The output image's pixel grid.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct View {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// Horizontal field of view in degrees (edge to edge of the image).
    pub fov_deg: f64,
}

impl View {
    /// Tangent-plane step per pixel (the same horizontally and vertically).
    pub fn tan_per_px(&self) -> f64 {
        2.0 * (0.5 * self.fov_deg.to_radians()).tan() / self.width as f64
    }

    /// Angle of one pixel at the image centre in arcmin (what the PSFs are sampled in).
    pub fn arcmin_per_px(&self) -> f64 {
        self.tan_per_px().atan() * ARCMIN_PER_RAD
    }

    /// Tangent direction `(X/Z, Y/Z)` of the image point at continuous pixel coordinates
    /// (`col + 0.5, row + 0.5` is a pixel's centre).
    pub fn direction(&self, col: f64, row: f64) -> [f64; 2] {
        let p = self.tan_per_px();
        [
            (col - 0.5 * self.width as f64) * p,
            (0.5 * self.height as f64 - row) * p,
        ]
    }
}

/// The extent of a flat object.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Shape {
    /// A rectangle of the given width and height in metres.
    Rect { width_m: f64, height_m: f64 },
    /// A round disc of the given diameter in metres (a lamp head, a headlight).
    Disc { diameter_m: f64 },
    /// An unbounded plane.
    Plane,
}

/// A flat surface: its centre, its in-plane axes and its extent.
#[derive(Debug, Clone, PartialEq)]
pub struct Surface {
    /// Centre in metres.
    pub center_m: Vec3,
    /// Unit vector along the surface's width (to the right when untilted).
    pub u: Vec3,
    /// Unit vector along the surface's height (up when untilted).
    pub v: Vec3,
    /// Unit normal (`u x v`).
    pub normal: Vec3,
    /// Bounded or not.
    pub shape: Shape,
}

/// Where a ray meets a surface.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hit {
    /// Ray parameter: the hit is at `origin + t * direction`.
    pub t: f64,
    /// Depth of the hit point (its `Z`) in metres.
    pub depth_m: f64,
    /// In-plane coordinates from the centre in metres, along `u` and `v`.
    pub local_m: [f64; 2],
}

impl Surface {
    /// A surface facing the viewer, turned by `yaw_deg` about the vertical axis (positive turns
    /// the right edge away) after `pitch_deg` about its horizontal axis (positive tilts the top
    /// away).
    pub fn new(center_m: Vec3, yaw_deg: f64, pitch_deg: f64, shape: Shape) -> Surface {
        let (sy, cy) = yaw_deg.to_radians().sin_cos();
        let (sp, cp) = pitch_deg.to_radians().sin_cos();
        let u = [cy, 0.0, sy];
        let v = [-sy * sp, cp, cy * sp];
        Surface {
            center_m,
            u,
            v,
            normal: cross(u, v),
            shape,
        }
    }

    /// The first point where the ray `origin + t * direction` (`t > 0`) meets the surface.
    pub fn intersect(&self, origin: Vec3, direction: Vec3) -> Option<Hit> {
        let denom = dot(self.normal, direction);
        if denom == 0.0 {
            return None;
        }
        let t = dot(self.normal, sub(self.center_m, origin)) / denom;
        if t.is_nan() || t <= MIN_HIT_DISTANCE_M || !t.is_finite() {
            return None;
        }
        let p = [
            origin[0] + t * direction[0],
            origin[1] + t * direction[1],
            origin[2] + t * direction[2],
        ];
        if p[2] <= 0.0 {
            return None;
        }
        let d = sub(p, self.center_m);
        let local_m = [dot(d, self.u), dot(d, self.v)];
        let inside = match self.shape {
            Shape::Rect { width_m, height_m } => {
                local_m[0].abs() <= 0.5 * width_m && local_m[1].abs() <= 0.5 * height_m
            }
            Shape::Disc { diameter_m } => {
                let r = 0.5 * diameter_m;
                local_m[0] * local_m[0] + local_m[1] * local_m[1] <= r * r
            }
            Shape::Plane => true,
        };
        if !inside {
            return None;
        }
        Some(Hit {
            t,
            depth_m: p[2],
            local_m,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_frontal_rect_is_hit_at_its_distance() {
        let s = Surface::new(
            [0.0, 0.0, 2.0],
            0.0,
            0.0,
            Shape::Rect {
                width_m: 1.0,
                height_m: 1.0,
            },
        );
        let hit = s.intersect([0.0; 3], [0.1, -0.2, 1.0]).unwrap();
        assert!((hit.depth_m - 2.0).abs() < 1e-12);
        assert!((hit.local_m[0] - 0.2).abs() < 1e-12 && (hit.local_m[1] + 0.4).abs() < 1e-12);
        assert!(s.intersect([0.0; 3], [0.3, 0.0, 1.0]).is_none());
        assert!(s.intersect([0.0; 3], [0.0, 0.0, -1.0]).is_none());
    }

    #[test]
    fn a_disc_is_hit_within_its_radius_only() {
        let s = Surface::new([0.0, 0.0, 2.0], 0.0, 0.0, Shape::Disc { diameter_m: 1.0 });
        // Radius 0.5 m at 2 m: tangent 0.25 along an axis, 0.25 / sqrt 2 on the diagonal.
        assert!(s.intersect([0.0; 3], [0.24, 0.0, 1.0]).is_some());
        assert!(s.intersect([0.0; 3], [0.0, -0.24, 1.0]).is_some());
        assert!(s.intersect([0.0; 3], [0.17, 0.17, 1.0]).is_some());
        // Inside the bounding square, outside the circle.
        assert!(s.intersect([0.0; 3], [0.2, 0.2, 1.0]).is_none());
    }

    #[test]
    fn yaw_turns_the_right_edge_away_and_pitch_the_top() {
        let s = Surface::new([0.0, 0.0, 2.0], 30.0, 0.0, Shape::Plane);
        let right = s.intersect([0.0; 3], [0.1, 0.0, 1.0]).unwrap();
        let left = s.intersect([0.0; 3], [-0.1, 0.0, 1.0]).unwrap();
        assert!(right.depth_m > 2.0 && left.depth_m < 2.0);
        let s = Surface::new([0.0, -1.0, 3.0], 0.0, 90.0, Shape::Plane);
        // A ground plane 1 m below: the ray 0.1 down meets it 10 m ahead.
        let hit = s.intersect([0.0; 3], [0.0, -0.1, 1.0]).unwrap();
        assert!((hit.depth_m - 10.0).abs() < 1e-9);
        assert!(s.intersect([0.0; 3], [0.0, 0.1, 1.0]).is_none());
    }

    #[test]
    fn pixel_directions_are_centred_and_equally_spaced() {
        let v = View {
            width: 100,
            height: 50,
            fov_deg: 10.0,
        };
        let p = v.tan_per_px();
        assert!(((50.0 * p).atan().to_degrees() - 5.0).abs() < 1e-12);
        let d = v.direction(50.0, 25.0);
        assert!(d[0].abs() < 1e-15 && d[1].abs() < 1e-15);
        let d = v.direction(51.0, 24.0);
        assert!((d[0] - p).abs() < 1e-15 && (d[1] - p).abs() < 1e-15);
    }
}
