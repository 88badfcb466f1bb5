//! Vector outlines in glyph units and their flattening to pixel polygons.
//!
//! Conventions: glyph units with x to the right and y down; an optotype fills the square
//! `0..5 x 0..5` (one unit is one stroke width). Arc angles are measured in these y-down axes,
//! so a point on an arc is `center + radius (cos a, sin a)` and increasing `a` turns clockwise on
//! screen. Arcs are flattened to chords whose sagitta stays below a tolerance given in pixels,
//! which bounds the coverage error of any pixel by that tolerance.

use crate::raster::Polygon;

/// A point in glyph units.
pub type Point = [f64; 2];

/// Default chord tolerance in pixels when flattening arcs: far below 8-bit resolution.
pub const FLATTEN_TOLERANCE_PX: f64 = 1e-4;

/// One step along a contour.
#[derive(Debug, Clone, PartialEq)]
pub enum Step {
    /// A vertex; consecutive vertices are joined by straight edges.
    To(Point),
    /// A circular arc from angle `from_rad` to `to_rad` (either direction), its end points
    /// included as vertices.
    Arc {
        center: Point,
        radius: f64,
        from_rad: f64,
        to_rad: f64,
    },
}

/// A closed contour (the last vertex joins the first).
#[derive(Debug, Clone, PartialEq)]
pub struct Contour {
    /// The steps in order.
    pub steps: Vec<Step>,
    /// True when the contour is cut out of the filled contours of its outline.
    pub hole: bool,
}

impl Contour {
    /// A filled polygon.
    pub fn polygon(points: &[Point]) -> Contour {
        Contour {
            steps: points.iter().map(|p| Step::To(*p)).collect(),
            hole: false,
        }
    }

    /// A filled axis-aligned rectangle `[x0, x1] x [y0, y1]`.
    pub fn rect(x0: f64, y0: f64, x1: f64, y1: f64) -> Contour {
        Contour::polygon(&[[x0, y0], [x1, y0], [x1, y1], [x0, y1]])
    }

    /// A filled contour from steps.
    pub fn filled(steps: Vec<Step>) -> Contour {
        Contour { steps, hole: false }
    }

    /// A hole from steps.
    pub fn hole(steps: Vec<Step>) -> Contour {
        Contour { steps, hole: true }
    }
}

/// A shape: filled contours that do not overlap each other, minus holes inside them.
#[derive(Debug, Clone, PartialEq)]
pub struct Outline {
    /// Advance width in glyph units.
    pub width: f64,
    /// Height in glyph units (5 for optotypes).
    pub height: f64,
    /// The contours.
    pub contours: Vec<Contour>,
}

/// Where an outline goes on the pixel grid.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Placement {
    /// Pixel position of the outline's top-left corner `(0, 0)` (before rotation).
    pub origin_px: [f64; 2],
    /// Pixels per glyph unit.
    pub px_per_unit: f64,
    /// Rotation about the outline's centre, radians, clockwise on screen.
    pub turn_rad: f64,
}

impl Outline {
    /// The contours as pixel polygons with their hole flags, arcs flattened so that no chord
    /// strays more than `tolerance_px` from its arc.
    pub fn flatten(&self, place: &Placement, tolerance_px: f64) -> (Vec<Polygon>, Vec<bool>) {
        let centre = [0.5 * self.width, 0.5 * self.height];
        let (sin, cos) = place.turn_rad.sin_cos();
        let to_px = |p: Point| -> [f64; 2] {
            let (dx, dy) = (p[0] - centre[0], p[1] - centre[1]);
            let (rx, ry) = (cos * dx - sin * dy, sin * dx + cos * dy);
            [
                place.origin_px[0] + place.px_per_unit * (centre[0] + rx),
                place.origin_px[1] + place.px_per_unit * (centre[1] + ry),
            ]
        };
        let mut polys = Vec::with_capacity(self.contours.len());
        let mut holes = Vec::with_capacity(self.contours.len());
        for contour in &self.contours {
            let mut poly = Vec::new();
            for step in &contour.steps {
                match *step {
                    Step::To(p) => poly.push(to_px(p)),
                    Step::Arc {
                        center,
                        radius,
                        from_rad,
                        to_rad,
                    } => {
                        let n = chord_count(
                            radius * place.px_per_unit,
                            to_rad - from_rad,
                            tolerance_px,
                        );
                        for k in 0..=n {
                            let a = from_rad + (to_rad - from_rad) * k as f64 / n as f64;
                            poly.push(to_px([
                                center[0] + radius * a.cos(),
                                center[1] + radius * a.sin(),
                            ]));
                        }
                    }
                }
            }
            polys.push(poly);
            holes.push(contour.hole);
        }
        (polys, holes)
    }

    /// Filled area in square glyph units (holes subtracted), from a very fine flattening.
    pub fn area_units(&self) -> f64 {
        let place = Placement {
            origin_px: [0.0, 0.0],
            px_per_unit: 1.0,
            turn_rad: 0.0,
        };
        let (polys, holes) = self.flatten(&place, 1e-9);
        polys
            .iter()
            .zip(&holes)
            .map(|(p, &hole)| {
                let a = crate::raster::signed_area(p).abs();
                if hole {
                    -a
                } else {
                    a
                }
            })
            .sum()
    }
}

/// Number of chords for an arc of `radius_px` turning through `sweep_rad` so that the sagitta
/// `r (1 - cos(step / 2))` stays below `tolerance_px`.
fn chord_count(radius_px: f64, sweep_rad: f64, tolerance_px: f64) -> usize {
    let sweep = sweep_rad.abs();
    if radius_px <= tolerance_px || sweep == 0.0 {
        return 1;
    }
    let max_step = 2.0 * (1.0 - tolerance_px / radius_px).acos();
    ((sweep / max_step).ceil() as usize).clamp(1, 1 << 20)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_ring_has_the_area_of_its_annulus() {
        let c = [2.5, 2.5];
        let circle = |r: f64| {
            vec![Step::Arc {
                center: c,
                radius: r,
                from_rad: 0.0,
                to_rad: std::f64::consts::TAU,
            }]
        };
        let ring = Outline {
            width: 5.0,
            height: 5.0,
            contours: vec![Contour::filled(circle(2.5)), Contour::hole(circle(1.5))],
        };
        let want = std::f64::consts::PI * (2.5f64.powi(2) - 1.5f64.powi(2));
        assert!((ring.area_units() - want).abs() < 1e-7);
    }

    #[test]
    fn chords_stay_within_tolerance() {
        let r = 37.0;
        let n = chord_count(r, std::f64::consts::TAU, 1e-4);
        let step = std::f64::consts::TAU / n as f64;
        assert!(r * (1.0 - (0.5 * step).cos()) <= 1e-4);
    }
}
