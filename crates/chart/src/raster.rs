//! Exact area coverage of polygons on a pixel grid.
//!
//! Conventions: pixel `(row, col)` is the unit square `[col, col+1) x [row, row+1)` in pixel
//! coordinates (x to the right, y down). Coverage is the exact area of the filled region inside
//! that square, in `0..=1`.
//!
//! Method: every edge adds, to each pixel of each row it crosses, the signed area between the
//! edge and the pixel's right side, and its full height to every pixel further right (stored as
//! a difference, so a prefix sum along the row restores it). The sum over all edges is the
//! integral of the winding number over the pixel, which is the exact covered area when the
//! winding number is 0 or 1 everywhere: pieces must not overlap, outer contours run one way and
//! holes the other (see [`Canvas::fill`]). The only approximation is upstream, where arcs are
//! flattened to chords (see `outline`).

/// A polygon contour in pixel coordinates; closed implicitly (last vertex joins the first).
pub type Polygon = Vec<[f64; 2]>;

/// Accumulates exact coverage of non-overlapping filled regions.
#[derive(Debug, Clone)]
pub struct Canvas {
    width: usize,
    height: usize,
    /// Per row, `width + 1` differences; the extra cell absorbs what spills past the right edge.
    diff: Vec<f64>,
}

impl Canvas {
    /// An empty canvas of `width x height` pixels.
    pub fn new(width: usize, height: usize) -> Canvas {
        Canvas {
            width,
            height,
            diff: vec![0.0; (width + 1) * height],
        }
    }

    /// Width in pixels.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Height in pixels.
    pub fn height(&self) -> usize {
        self.height
    }

    /// Adds one region given by its contours (outer boundaries and holes). Orientation is
    /// normalised by each contour's signed area, so callers need not care which way a contour
    /// runs: contours flagged `true` in `holes` are cut out, all others filled (missing flags
    /// mean filled). Regions added to one canvas must not overlap.
    pub fn fill(&mut self, contours: &[Polygon], holes: &[bool]) {
        for (k, contour) in contours.iter().enumerate() {
            let area = signed_area(contour);
            if area == 0.0 {
                continue;
            }
            let hole = holes.get(k).copied().unwrap_or(false);
            // Filled contours are accumulated with positive area, holes with negative.
            let flip = (area < 0.0) != hole;
            let n = contour.len();
            for i in 0..n {
                let (a, b) = (contour[i], contour[(i + 1) % n]);
                if flip {
                    self.edge(b, a);
                } else {
                    self.edge(a, b);
                }
            }
        }
    }

    /// Coverage per pixel, row-major, each in `0..=1`.
    pub fn coverage(&self) -> Vec<f64> {
        let mut out = Vec::with_capacity(self.width * self.height);
        for row in self.diff.chunks(self.width + 1) {
            let mut acc = 0.0;
            for d in &row[..self.width] {
                acc += d;
                out.push(acc.clamp(0.0, 1.0));
            }
        }
        out
    }

    /// One directed edge. A filled contour runs counter-clockwise on screen: down its left
    /// side, up its right side, so that the winding to the right of a downward edge is +1.
    fn edge(&mut self, a: [f64; 2], b: [f64; 2]) {
        let w = self.width as f64;
        // Split at x = 0 and x = width, then clamp: an edge left of the canvas still winds
        // every pixel of its rows, one right of it winds none.
        let mut cuts = vec![0.0, 1.0];
        for xc in [0.0, w] {
            if (a[0] - xc) * (b[0] - xc) < 0.0 {
                cuts.push((xc - a[0]) / (b[0] - a[0]));
            }
        }
        cuts.sort_by(f64::total_cmp);
        for pair in cuts.windows(2) {
            let p = lerp(a, b, pair[0]);
            let q = lerp(a, b, pair[1]);
            let p = [p[0].clamp(0.0, w), p[1]];
            let q = [q[0].clamp(0.0, w), q[1]];
            self.clipped_edge(p, q);
        }
    }

    /// An edge with both ends in `0..=width` horizontally.
    fn clipped_edge(&mut self, a: [f64; 2], b: [f64; 2]) {
        if a[1] == b[1] {
            return;
        }
        let h = self.height as f64;
        let (y_lo, y_hi) = (a[1].min(b[1]).max(0.0), a[1].max(b[1]).min(h));
        if y_lo >= y_hi {
            return;
        }
        let x_at = |y: f64| a[0] + (b[0] - a[0]) * (y - a[1]) / (b[1] - a[1]);
        let sign = if b[1] > a[1] { 1.0 } else { -1.0 };
        let mut row = y_lo.floor() as usize;
        let mut y0 = y_lo;
        while y0 < y_hi && row < self.height {
            let y1 = ((row + 1) as f64).min(y_hi);
            self.row_piece(row, x_at(y0), x_at(y1), sign * (y1 - y0));
            y0 = y1;
            row += 1;
        }
    }

    /// The part of an edge inside one row: from `x0` to `x1`, covering `dy` (signed) of the row.
    fn row_piece(&mut self, row: usize, x0: f64, x1: f64, dy: f64) {
        let base = row * (self.width + 1);
        let (lo, hi) = (x0.min(x1), x0.max(x1));
        let first = lo.floor() as usize;
        let last = (hi.ceil() as usize).max(first + 1);
        let span = hi - lo;
        for col in first..last.min(self.width + 1) {
            let (c0, c1) = (col as f64, col as f64 + 1.0);
            let (s0, s1) = (lo.max(c0), hi.min(c1));
            // The share of dy in this column, in proportion to the x extent (the edge is
            // straight), or all of it for a vertical piece.
            let share = if span > 0.0 { (s1 - s0) / span } else { 1.0 };
            if share <= 0.0 && span > 0.0 {
                continue;
            }
            let part = dy * share;
            let inside = part * (c1 - 0.5 * (s0 + s1));
            self.diff[base + col] += inside;
            if col < self.width {
                self.diff[base + col + 1] += part - inside;
            }
        }
    }
}

fn lerp(a: [f64; 2], b: [f64; 2], t: f64) -> [f64; 2] {
    [a[0] + (b[0] - a[0]) * t, a[1] + (b[1] - a[1]) * t]
}

/// Signed area of a closed polygon in pixel coordinates (y down), positive when the vertices
/// run counter-clockwise on screen, the orientation that [`Canvas`] fills.
pub fn signed_area(p: &[[f64; 2]]) -> f64 {
    let n = p.len();
    if n < 3 {
        return 0.0;
    }
    let mut s = 0.0;
    for i in 0..n {
        let (a, b) = (p[i], p[(i + 1) % n]);
        s += a[0] * b[1] - b[0] * a[1];
    }
    // The shoelace sum is positive for counter-clockwise in y-up axes; with y down that is
    // clockwise on screen, so negate.
    -0.5 * s
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Fraction of `n x n` sample points of pixel (row, col) inside the polygon (even-odd rule).
    fn supersampled(p: &[[f64; 2]], row: usize, col: usize, n: usize) -> f64 {
        let mut inside = 0;
        for i in 0..n {
            for j in 0..n {
                let x = col as f64 + (j as f64 + 0.5) / n as f64;
                let y = row as f64 + (i as f64 + 0.5) / n as f64;
                if point_in_polygon(p, x, y) {
                    inside += 1;
                }
            }
        }
        inside as f64 / (n * n) as f64
    }

    fn point_in_polygon(p: &[[f64; 2]], x: f64, y: f64) -> bool {
        let mut inside = false;
        let n = p.len();
        for i in 0..n {
            let (a, b) = (p[i], p[(i + 1) % n]);
            if (a[1] > y) != (b[1] > y) && x < a[0] + (b[0] - a[0]) * (y - a[1]) / (b[1] - a[1]) {
                inside = !inside;
            }
        }
        inside
    }

    #[test]
    fn a_pixel_aligned_square_covers_whole_pixels() {
        let mut c = Canvas::new(4, 4);
        c.fill(&[vec![[1.0, 1.0], [3.0, 1.0], [3.0, 3.0], [1.0, 3.0]]], &[]);
        let cov = c.coverage();
        for r in 0..4 {
            for k in 0..4 {
                let want = if (1..3).contains(&r) && (1..3).contains(&k) {
                    1.0
                } else {
                    0.0
                };
                assert!((cov[r * 4 + k] - want).abs() < 1e-12, "{r} {k}");
            }
        }
    }

    #[test]
    fn coverage_matches_supersampling_for_a_concave_polygon() {
        // A concave, slanted polygon with edges at many angles, partly off the canvas.
        let p = vec![
            [-1.3, 0.7],
            [6.4, 1.2],
            [3.1, 3.3],
            [7.9, 7.6],
            [0.6, 5.2],
            [2.2, 3.4],
        ];
        let mut c = Canvas::new(7, 7);
        c.fill(std::slice::from_ref(&p), &[]);
        let cov = c.coverage();
        for r in 0..7 {
            for k in 0..7 {
                let s = supersampled(&p, r, k, 200);
                assert!(
                    (cov[r * 7 + k] - s).abs() < 0.01,
                    "pixel {r},{k}: {} vs {s}",
                    cov[r * 7 + k]
                );
            }
        }
    }

    #[test]
    fn total_coverage_is_the_polygon_area_exactly() {
        let p = vec![[0.3, 0.2], [9.7, 1.1], [5.5, 8.9], [4.0, 3.0]];
        let mut c = Canvas::new(10, 10);
        c.fill(std::slice::from_ref(&p), &[]);
        let total: f64 = c.coverage().iter().sum();
        assert!((total - signed_area(&p).abs()).abs() < 1e-12);
    }

    #[test]
    fn a_hole_is_subtracted_whatever_the_winding_given() {
        let outer = vec![[0.5, 0.5], [5.5, 0.5], [5.5, 5.5], [0.5, 5.5]];
        // Same orientation as the outer contour: the flag decides.
        let inner = vec![[1.5, 1.5], [4.5, 1.5], [4.5, 4.5], [1.5, 4.5]];
        let mut c = Canvas::new(6, 6);
        c.fill(&[outer, inner], &[false, true]);
        let total: f64 = c.coverage().iter().sum();
        assert!((total - (25.0 - 9.0)).abs() < 1e-12);
        assert!(c.coverage()[2 * 6 + 2].abs() < 1e-12);
    }
}
