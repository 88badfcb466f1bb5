//! The through-focus curve: Strehl ratio and the visual metrics against added defocus.

use std::path::Path;

use optics::psf::visual::VisualMetrics;
use plotters::prelude::*;

use crate::psf_plot::{draw_err, register_font, PlotError, FAMILY};

/// One curve: its legend, its colour and the metric it draws.
type Curve = (&'static str, RGBColor, fn(&VisualMetrics) -> f64);

/// Image size (pixels).
const WIDTH: u32 = 900;
const HEIGHT: u32 = 600;

/// Draws each metric of `points` (added defocus in diopters, metrics there) as one curve into
/// a PNG at `path` (written atomically), with `title` on top.
pub fn plot_through_focus(
    path: &Path,
    title: &str,
    points: &[(f64, VisualMetrics)],
) -> Result<(), PlotError> {
    register_font();
    let err = draw_err(path);
    let mut buf = vec![0u8; (WIDTH * HEIGHT * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (WIDTH, HEIGHT)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(e.to_string()))?;
        let lo = points.first().map_or(-1.0, |p| p.0);
        let hi = points.last().map_or(1.0, |p| p.0);
        // One point still gets an axis of some width.
        let (lo, hi) = if hi > lo {
            (lo, hi)
        } else {
            (lo - 0.5, hi + 0.5)
        };
        let mut chart = ChartBuilder::on(&root)
            .caption(title, (FAMILY, 20))
            .margin(15)
            .x_label_area_size(45)
            .y_label_area_size(55)
            .build_cartesian_2d(lo..hi, 0.0..1.05)
            .map_err(|e| err(e.to_string()))?;
        chart
            .configure_mesh()
            .x_desc("added defocus (D)")
            .y_desc("relative to the diffraction limit")
            .label_style((FAMILY, 14))
            .axis_desc_style((FAMILY, 16))
            .draw()
            .map_err(|e| err(e.to_string()))?;
        let curves: [Curve; 4] = [
            ("Strehl", BLACK, |m| m.strehl),
            ("VSOTF", BLUE, |m| m.vsotf),
            ("VSX", RED, |m| m.vsx),
            ("NS", RGBColor(0, 140, 0), |m| m.ns),
        ];
        for (name, color, get) in curves {
            let line: Vec<(f64, f64)> = points
                .iter()
                .map(|(d, m)| (*d, get(m).clamp(0.0, 1.05)))
                .collect();
            chart
                .draw_series(std::iter::once(PathElement::new(
                    line,
                    color.stroke_width(2),
                )))
                .map_err(|e| err(e.to_string()))?
                .label(name)
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
                });
        }
        chart
            .configure_series_labels()
            .label_font((FAMILY, 14))
            .border_style(BLACK)
            .background_style(WHITE)
            .draw()
            .map_err(|e| err(e.to_string()))?;
        root.present().map_err(|e| err(e.to_string()))?;
    }
    let png = crate::psf_plot::encode_png(WIDTH, HEIGHT, buf).map_err(err)?;
    Ok(vsi_io::write_bytes_atomic(path, &png)?)
}
