//! Predicted acuity through focus, as a PNG: logMAR against added defocus (higher is worse),
//! with the Snellen 20/20 line (logMAR 0) for reference.

use std::path::Path;

use plotters::prelude::*;

use crate::psf_plot::{draw_err, register_font, PlotError, FAMILY};

/// Picture size in pixels.
const WIDTH: u32 = 900;
const HEIGHT: u32 = 600;
/// Margin added around the logMAR range of the points (logMAR).
const LOGMAR_MARGIN: f64 = 0.1;

/// One point of a through-focus curve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FocusPoint {
    /// Added defocus (diopters; negative = myopic blur).
    pub defocus_d: f64,
    /// Predicted acuity (logMAR).
    pub logmar: f64,
}

/// Draws `points` (at least one, sorted by defocus) into a PNG at `path` (written
/// atomically), with `title` on top.
pub fn plot_acuity_through_focus(
    path: &Path,
    title: &str,
    points: &[FocusPoint],
) -> Result<(), PlotError> {
    crate::psf_plot::write_figure(path, acuity_through_focus_png(title, points))
}

/// The curve of [`plot_acuity_through_focus`] as PNG bytes (for a page that embeds it).
pub fn acuity_through_focus_png(title: &str, points: &[FocusPoint]) -> Result<Vec<u8>, PlotError> {
    register_font();
    let in_memory = std::path::PathBuf::from("(acuity curve)");
    let err = draw_err(&in_memory);
    if points.is_empty() {
        return Err(err("no points to draw".to_string()));
    }
    let (mut x0, mut x1) = (points[0].defocus_d, points[points.len() - 1].defocus_d);
    if x1 - x0 < 1e-9 {
        x0 -= 0.5;
        x1 += 0.5;
    }
    let lo = points.iter().map(|p| p.logmar).fold(0.0, f64::min) - LOGMAR_MARGIN;
    let hi = points.iter().map(|p| p.logmar).fold(0.0, f64::max) + LOGMAR_MARGIN;
    let mut buf = vec![0u8; (WIDTH * HEIGHT * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (WIDTH, HEIGHT)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(e.to_string()))?;
        let draw = || -> Result<(), Box<dyn std::error::Error>> {
            let root = root.titled(title, (FAMILY, 20))?;
            let mut chart = ChartBuilder::on(&root)
                .margin(20)
                .x_label_area_size(45)
                .y_label_area_size(60)
                .build_cartesian_2d(x0..x1, lo..hi)?;
            chart
                .configure_mesh()
                .x_desc("added defocus (D; negative = myopic blur)")
                .y_desc("predicted logMAR (higher is worse)")
                .label_style((FAMILY, 14))
                .axis_desc_style((FAMILY, 16))
                .draw()?;
            chart
                .draw_series(std::iter::once(PathElement::new(
                    vec![(x0, 0.0), (x1, 0.0)],
                    BLACK.mix(0.5).stroke_width(1),
                )))?
                .label("logMAR 0 (20/20)")
                .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK.mix(0.5)));
            let line: Vec<(f64, f64)> = points.iter().map(|p| (p.defocus_d, p.logmar)).collect();
            chart
                .draw_series(std::iter::once(PathElement::new(
                    line.clone(),
                    BLUE.stroke_width(2),
                )))?
                .label("predicted acuity")
                .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLUE.stroke_width(2)));
            chart.draw_series(line.iter().map(|&p| Circle::new(p, 3, BLUE.filled())))?;
            chart
                .configure_series_labels()
                .position(SeriesLabelPosition::UpperMiddle)
                .label_font((FAMILY, 14))
                .border_style(BLACK)
                .background_style(WHITE)
                .draw()?;
            root.present()?;
            Ok(())
        };
        draw().map_err(|e| err(e.to_string()))?;
    }
    crate::psf_plot::encode_png(WIDTH, HEIGHT, buf).map_err(err)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn draws_a_png() {
        let points: Vec<FocusPoint> = (-4..=4)
            .map(|i| FocusPoint {
                defocus_d: i as f64 * 0.5,
                logmar: 0.1 * (i as f64).abs() - 0.1,
            })
            .collect();
        let dir = std::env::temp_dir().join(format!("vsi-acuity-plot-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("a.png");
        plot_acuity_through_focus(&path, "test", &points).unwrap();
        let img = image::open(&path).unwrap();
        assert_eq!((img.width(), img.height()), (WIDTH, HEIGHT));
        assert!(plot_acuity_through_focus(&path, "empty", &[]).is_err());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
