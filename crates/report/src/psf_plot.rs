//! A PSF, its wavefront map and its MTF side by side, as a PNG.
//!
//! Panels: (1) the PSF in image orientation (x = arcmin toward the subject's right, y =
//! arcmin up), brightness linear and normalised to the peak; (2) the effective wavefront
//! `W - V r^2 / 2` (um) over the pupil in ANSI coordinates as the examiner faces the eye
//! (x = mm to the examiner's right, y = mm up), blue negative, red positive; (3) the
//! radially averaged MTF against cycles per degree, with the diffraction-limited MTF of the
//! same pupil and wavelength for reference.

use std::io::Cursor;
use std::path::{Path, PathBuf};
use std::sync::Once;

use optics::psf::metrics::MtfPoint;
use optics::{Psf, Wavefront};
use plotters::prelude::*;

/// The bundled font (DejaVu Sans, Bitstream Vera licence).
pub(crate) static FONT: &[u8] = include_bytes!("../fonts/DejaVuSans.ttf");
pub(crate) const FAMILY: &str = "sans-serif";
/// Picture size in pixels.
const WIDTH: u32 = 1800;
const HEIGHT: u32 = 600;
/// Samples across the pupil in the wavefront map.
const PUPIL_SAMPLES: usize = 121;
/// Largest number of PSF cells drawn per side (larger PSFs are drawn from their centre).
const MAX_CELLS: usize = 255;

/// A chart that could not be drawn or written.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// Drawing failed.
    #[error("{}: cannot draw the plot: {message}", path.display())]
    Draw { path: PathBuf, message: String },
    /// Writing failed.
    #[error(transparent)]
    Write(#[from] vsi_io::WriteError),
}

static REGISTER: Once = Once::new();

pub(crate) fn register_font() {
    REGISTER.call_once(|| {
        // The bytes are a valid TrueType font checked into the repository.
        let _ = plotters::style::register_font(FAMILY, FontStyle::Normal, FONT);
    });
}

/// Viridis-like colour for `t` in `[0, 1]` (piecewise linear through five anchors).
fn sequential(t: f64) -> RGBColor {
    const ANCHORS: [(f64, f64, f64); 5] = [
        (68.0, 1.0, 84.0),
        (59.0, 82.0, 139.0),
        (33.0, 145.0, 140.0),
        (94.0, 201.0, 98.0),
        (253.0, 231.0, 37.0),
    ];
    let t = t.clamp(0.0, 1.0) * (ANCHORS.len() - 1) as f64;
    let i = (t.floor() as usize).min(ANCHORS.len() - 2);
    let f = t - i as f64;
    let (a, b) = (ANCHORS[i], ANCHORS[i + 1]);
    let mix = |x: f64, y: f64| (x + (y - x) * f).round() as u8;
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// Blue-white-red colour for `t` in `[-1, 1]`.
fn diverging(t: f64) -> RGBColor {
    let t = t.clamp(-1.0, 1.0);
    let (hi, lo) = (255.0, 255.0 * (1.0 - t.abs()));
    let c = |v: f64| v.round() as u8;
    if t >= 0.0 {
        RGBColor(c(hi), c(lo), c(lo))
    } else {
        RGBColor(c(lo), c(lo), c(hi))
    }
}

/// Diffraction-limited MTF of a circular pupil at `nu / cutoff`.
fn diffraction_mtf(v: f64) -> f64 {
    if v >= 1.0 {
        0.0
    } else {
        2.0 / std::f64::consts::PI * (v.acos() - v * (1.0 - v * v).sqrt())
    }
}

pub(crate) fn draw_err(path: &Path) -> impl Fn(String) -> PlotError + '_ {
    move |message| PlotError::Draw {
        path: path.to_path_buf(),
        message,
    }
}

/// Draws `psf`, the wavefront `w` at defocus vergence `vergence_d` (diopters) and `mtf` at
/// `wavelength_nm` into a PNG at `path` (written atomically), with `title` on top.
pub fn plot_psf(
    path: &Path,
    title: &str,
    psf: &Psf,
    w: &Wavefront,
    vergence_d: f64,
    wavelength_nm: f64,
    mtf: &[MtfPoint],
) -> Result<(), PlotError> {
    write_figure(path, psf_png(title, psf, w, vergence_d, wavelength_nm, mtf))
}

/// Writes a figure drawn in memory to `path` atomically, a drawing error naming `path`.
pub(crate) fn write_figure(path: &Path, png: Result<Vec<u8>, PlotError>) -> Result<(), PlotError> {
    let png = png.map_err(|e| match e {
        PlotError::Draw { message, .. } => PlotError::Draw {
            path: path.to_path_buf(),
            message,
        },
        other => other,
    })?;
    Ok(vsi_io::write_bytes_atomic(path, &png)?)
}

/// The figure of [`plot_psf`] as PNG bytes (for a page that embeds it).
pub fn psf_png(
    title: &str,
    psf: &Psf,
    w: &Wavefront,
    vergence_d: f64,
    wavelength_nm: f64,
    mtf: &[MtfPoint],
) -> Result<Vec<u8>, PlotError> {
    register_font();
    let in_memory = PathBuf::from("(PSF figure)");
    let err = draw_err(&in_memory);
    let mut buf = vec![0u8; (WIDTH * HEIGHT * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (WIDTH, HEIGHT)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(e.to_string()))?;
        let root = root
            .titled(title, (FAMILY, 24))
            .map_err(|e| err(e.to_string()))?;
        let panels = root.split_evenly((1, 3));
        draw_psf(&panels[0], psf).map_err(|e| err(e.to_string()))?;
        draw_wavefront(&panels[1], w, vergence_d).map_err(|e| err(e.to_string()))?;
        draw_mtf(&panels[2], mtf, w.pupil_diameter_mm(), wavelength_nm)
            .map_err(|e| err(e.to_string()))?;
        root.present().map_err(|e| err(e.to_string()))?;
    }
    encode_png(WIDTH, HEIGHT, buf).map_err(|e| err(e.to_string()))
}

/// An RGB buffer of `width x height` as PNG bytes.
pub(crate) fn encode_png(width: u32, height: u32, rgb: Vec<u8>) -> Result<Vec<u8>, String> {
    let img = image::RgbImage::from_raw(width, height, rgb)
        .ok_or_else(|| "the picture buffer does not match its size".to_string())?;
    let mut out = Cursor::new(Vec::new());
    img.write_to(&mut out, image::ImageFormat::Png)
        .map_err(|e| e.to_string())?;
    Ok(out.into_inner())
}

type Area<'a> = DrawingArea<BitMapBackend<'a>, plotters::coord::Shift>;
type DrawResult = Result<(), Box<dyn std::error::Error>>;

fn draw_psf(area: &Area<'_>, psf: &Psf) -> DrawResult {
    let n = psf.size();
    let c = psf.center();
    let shown = n.min(MAX_CELLS);
    let h = shown / 2;
    let s = psf.arcmin_per_px();
    let extent = (h as f64 + 0.5) * s;
    let peak = psf.data().iter().cloned().fold(0.0, f64::max);
    let mut chart = ChartBuilder::on(area)
        .caption(format!("PSF ({n} x {n}, {s:.3} arcmin/px)"), (FAMILY, 20))
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(55)
        .build_cartesian_2d(-extent..extent, -extent..extent)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc("arcmin (toward the subject's right)")
        .y_desc("arcmin (up)")
        .label_style((FAMILY, 14))
        .axis_desc_style((FAMILY, 16))
        .draw()?;
    let cells = (c - h..=c + h).flat_map(|r| (c - h..=c + h).map(move |col| (r, col)));
    chart.draw_series(cells.map(|(r, col)| {
        let x = (col as f64 - c as f64) * s;
        let y = (c as f64 - r as f64) * s;
        let colour = sequential(psf.at(r, col) / peak);
        Rectangle::new(
            [(x - 0.5 * s, y + 0.5 * s), (x + 0.5 * s, y - 0.5 * s)],
            colour.filled(),
        )
    }))?;
    Ok(())
}

fn draw_wavefront(area: &Area<'_>, w: &Wavefront, vergence_d: f64) -> DrawResult {
    let r = w.pupil_radius_mm();
    let step = 2.0 * r / PUPIL_SAMPLES as f64;
    let mut ev = w.evaluator();
    let mut cells = Vec::new();
    for i in 0..PUPIL_SAMPLES {
        for j in 0..PUPIL_SAMPLES {
            let x = -r + (j as f64 + 0.5) * step;
            let y = -r + (i as f64 + 0.5) * step;
            let r2 = x * x + y * y;
            if r2 <= r * r {
                cells.push((x, y, ev.value_um(x, y) - 0.5 * vergence_d * r2));
            }
        }
    }
    let mean = cells.iter().map(|c| c.2).sum::<f64>() / cells.len().max(1) as f64;
    let span = cells
        .iter()
        .map(|c| (c.2 - mean).abs())
        .fold(0.0, f64::max)
        .max(1e-9);
    let mut chart = ChartBuilder::on(area)
        .caption(
            format!("wavefront error with defocus (um): blue -{span:.2}, red +{span:.2}"),
            (FAMILY, 20),
        )
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(55)
        .build_cartesian_2d(-r..r, -r..r)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc("pupil x (mm, examiner's right)")
        .y_desc("pupil y (mm, up)")
        .label_style((FAMILY, 14))
        .axis_desc_style((FAMILY, 16))
        .draw()?;
    let half = 0.5 * step;
    chart.draw_series(cells.iter().map(|&(x, y, v)| {
        Rectangle::new(
            [(x - half, y + half), (x + half, y - half)],
            diverging((v - mean) / span).filled(),
        )
    }))?;
    Ok(())
}

fn draw_mtf(area: &Area<'_>, mtf: &[MtfPoint], pupil_mm: f64, wavelength_nm: f64) -> DrawResult {
    // Cutoff p / lambda in cycles per radian, converted to cycles per degree.
    let cutoff_cpd = pupil_mm * 1e-3 / (wavelength_nm * 1e-9) * std::f64::consts::PI / 180.0;
    let max_f = mtf
        .last()
        .map(|p| p.cycles_per_degree)
        .unwrap_or(cutoff_cpd)
        .min(cutoff_cpd)
        .max(1.0);
    let mut chart = ChartBuilder::on(area)
        .caption("radially averaged MTF", (FAMILY, 20))
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(55)
        .build_cartesian_2d(0.0..max_f, 0.0..1.05)?;
    chart
        .configure_mesh()
        .x_desc("spatial frequency (cycles/degree)")
        .y_desc("MTF")
        .label_style((FAMILY, 14))
        .axis_desc_style((FAMILY, 16))
        .draw()?;
    let dl: Vec<(f64, f64)> = (0..=200)
        .map(|i| {
            let f = max_f * i as f64 / 200.0;
            (f, diffraction_mtf(f / cutoff_cpd))
        })
        .collect();
    chart
        .draw_series(std::iter::once(PathElement::new(dl, BLACK.stroke_width(1))))?
        .label("diffraction limit")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK));
    chart
        .draw_series(std::iter::once(PathElement::new(
            mtf.iter()
                .filter(|p| p.cycles_per_degree <= max_f)
                .map(|p| (p.cycles_per_degree, p.mtf.min(1.05)))
                .collect::<Vec<_>>(),
            BLUE.stroke_width(2),
        )))?
        .label("this PSF")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLUE.stroke_width(2)));
    chart
        .configure_series_labels()
        .label_font((FAMILY, 14))
        .border_style(BLACK)
        .background_style(WHITE)
        .draw()?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn draws_a_png_with_three_panels() {
        let w = Wavefront::new(vec![0.0, 0.0, 0.0, 0.1, 0.2, 0.0, 0.0, 0.1], 4.0, 550.0).unwrap();
        let mut d = vec![0.0; 25];
        d[12] = 1.0;
        d[7] = 0.5;
        let psf = Psf::from_samples(5, 1.0, d, 0.0).unwrap();
        let mtf = optics::psf::metrics::radial_mtf(&psf);
        let dir = std::env::temp_dir().join(format!("vsi-plot-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("p.png");
        plot_psf(&path, "test", &psf, &w, 0.5, 550.0, &mtf).unwrap();
        let img = image::open(&path).unwrap();
        assert_eq!((img.width(), img.height()), (WIDTH, HEIGHT));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
