//! `vsi.Simulator`: one eye and its viewing settings, resolved once, rendering any number of
//! pictures with the PSFs it has computed kept between them.

use std::sync::Arc;

use pyo3::prelude::*;
use pyo3::types::PyDict;

use optics::correction::{Correction, Lens, SPECTACLE_VERTEX_MM};
use optics::psf::options::MAX_RAYS;
use optics::refraction::SpheroCylinder;
use optics::straylight::{Straylight, DEFAULT_PIGMENTATION};
use render::simulator::Silent;
use render::{Accommodation, LinearImage, SimulateOptions, Simulator, Spectrum, StraylightChoice};

use crate::arrays::{arcmin_per_px, depth_map, image_array, image_planes};
use crate::errors::value_error;
use crate::eye::{count, method, PyEye};

/// What an eye sees: `Simulator(eye, ...)` resolves the viewing settings once (the CLI's
/// defaults for every one not given), and `render` turns pictures with depth into what
/// the eye sees, computing each depth plane's PSFs once for all the pictures it renders.
#[pyclass(name = "Simulator", module = "vsi", frozen)]
pub struct PySimulator {
    sim: Arc<Simulator>,
}

/// `correct` and `rx` as a correction.
fn correction(
    correct: Option<&str>,
    rx: Option<Vec<f64>>,
    vertex_mm: Option<f64>,
    add_d: Option<f64>,
) -> PyResult<Correction> {
    let how = correct.unwrap_or("none").to_ascii_lowercase();
    if how != "rx" && (rx.is_some() || vertex_mm.is_some() || add_d.is_some()) {
        return Err(value_error(format!(
            "rx, vertex_mm and add_D are for correct=\"rx\", not correct={how:?}"
        )));
    }
    match how.as_str() {
        "none" => Ok(Correction::None),
        "sphcyl" => Ok(Correction::SphCyl),
        "rx" => {
            let Some(&[sphere_d, cylinder_d, axis_deg]) = rx.as_deref() else {
                return Err(value_error(format!(
                    "correct=\"rx\" needs rx=(sphere_D, cylinder_D, axis_deg), the lenses worn, got {rx:?}"
                )));
            };
            let rx = SpheroCylinder {
                sphere_d,
                cylinder_d,
                axis_deg,
            };
            Lens::new(
                rx,
                vertex_mm.unwrap_or(SPECTACLE_VERTEX_MM),
                add_d.unwrap_or(0.0),
            )
            .map(Correction::Lens)
            .map_err(|e| value_error(format!("rx: {e}")))
        }
        other => Err(value_error(format!(
            "correct {other:?}: give \"none\", \"sphcyl\" or \"rx\""
        ))),
    }
}

/// `straylight` as the simulator's choice: the eye's own (`None`), `"none"`, `"cie"` (needs
/// `age`) or a number, log10 of the straylight parameter s.
fn straylight(v: Option<&Bound<'_, PyAny>>, age: Option<f64>) -> PyResult<StraylightChoice> {
    let Some(v) = v else {
        return Ok(StraylightChoice::Eye);
    };
    if let Ok(log_s) = v.extract::<f64>() {
        return Straylight::log_s(log_s)
            .map(StraylightChoice::Model)
            .map_err(|e| value_error(format!("straylight: {e}")));
    }
    let text: String = v.extract().map_err(|_| {
        value_error(
            "straylight: give \"none\", \"cie\" or a number, log10 of the straylight parameter s",
        )
    })?;
    match text.to_ascii_lowercase().as_str() {
        "none" => Ok(StraylightChoice::Off),
        "cie" => {
            let Some(age) = age else {
                return Err(value_error(
                    "straylight=\"cie\" needs age (the CIE equation grows with age)",
                ));
            };
            Straylight::cie(age, DEFAULT_PIGMENTATION)
                .map(StraylightChoice::Model)
                .map_err(|e| value_error(format!("straylight \"cie\": {e}")))
        }
        _ => Err(value_error(format!(
            "straylight {text:?}: give \"none\", \"cie\" or a number, log10 of the straylight parameter s"
        ))),
    }
}

#[pymethods]
impl PySimulator {
    /// `eye` seen with these settings, each as `vsi render`'s flag of the same name:
    /// `pupil_mm` (default: the measured pupil; smaller is rescaled exactly), the focus by
    /// `accommodation_D` (relative to the measured state) or by `fixate_m` (the distance
    /// fixated, `float("inf")` for far) with `age` (the amplitude of accommodation), colour
    /// (one PSF per display primary) unless `mono` or `wavelength_nm`, `correct` (`"none"`,
    /// `"sphcyl"`, `"rx"` with `rx=(sphere_D, cylinder_D, axis_deg)`, `vertex_mm`, `add_D`),
    /// `straylight`, `starburst`, the PSF `method`, the depth plane spacing `spacing_D`,
    /// `exact` (every layer at full resolution) and `edge_matting`.
    #[new]
    #[pyo3(signature = (eye, *, pupil_mm=None, accommodation_D=None, fixate_m=None, age=None, mono=false, wavelength_nm=None, correct=None, rx=None, vertex_mm=None, add_D=None, straylight=None, starburst=false, method="auto", rays=2097152, spacing_D=None, exact=false, edge_matting=true, keep_tilt=false))]
    #[allow(non_snake_case, clippy::too_many_arguments)]
    fn new(
        eye: &PyEye,
        pupil_mm: Option<f64>,
        accommodation_D: Option<f64>,
        fixate_m: Option<f64>,
        age: Option<f64>,
        mono: bool,
        wavelength_nm: Option<f64>,
        correct: Option<&str>,
        rx: Option<Vec<f64>>,
        vertex_mm: Option<f64>,
        add_D: Option<f64>,
        straylight: Option<&Bound<'_, PyAny>>,
        starburst: bool,
        method: &str,
        rays: i64,
        spacing_D: Option<f64>,
        exact: bool,
        edge_matting: bool,
        keep_tilt: bool,
    ) -> PyResult<PySimulator> {
        if accommodation_D.is_some() && fixate_m.is_some() {
            return Err(value_error(
                "give accommodation_D or fixate_m, not both: fixating sets the accommodation",
            ));
        }
        let accommodation = Accommodation::from_settings(accommodation_D, fixate_m, age);
        let spectrum = Spectrum::from_settings(mono, wavelength_nm);
        let options = SimulateOptions {
            pupil_mm,
            accommodation,
            spectrum,
            method: self::method(method)?,
            rays: count("rays", rays, MAX_RAYS)?,
            spacing_d: spacing_D,
            exact,
            edge_matting,
            keep_tilt,
            straylight: self::straylight(straylight, age)?,
            starburst,
            correction: correction(correct, rx, vertex_mm, add_D)?,
            ..SimulateOptions::default()
        };
        let sim = Simulator::new(&eye.eye, &options).map_err(value_error)?;
        Ok(PySimulator { sim: Arc::new(sim) })
    }

    /// What the eye sees of `image` at depth `depth_m`: `image` an (H, W, 3) or (H, W)
    /// array, float32/float64 linear light or uint8/uint16 sRGB; `depth_m` an (H, W) array of
    /// metres (NaN a hole, filled from the nearest depths with `fill_holes=True`) or one
    /// number for a flat picture; its angular size by `arcmin_per_px` or `fov_deg` (the
    /// horizontal field). Returns float32 (H, W, 3) linear light. The GIL is released
    /// while rendering.
    #[pyo3(signature = (image, depth_m, *, arcmin_per_px=None, fov_deg=None, fill_holes=false))]
    fn render<'py>(
        &self,
        py: Python<'py>,
        image: &Bound<'py, PyAny>,
        depth_m: &Bound<'py, PyAny>,
        arcmin_per_px: Option<f64>,
        fov_deg: Option<f64>,
        fill_holes: bool,
    ) -> PyResult<Bound<'py, numpy::PyArray3<f32>>> {
        let (channels, w, h) = image_planes(image)?;
        let arcmin = self::arcmin_per_px(arcmin_per_px, fov_deg, w, h)?;
        let picture = LinearImage::new(w, h, arcmin, channels).map_err(value_error)?;
        let depth = depth_map(depth_m, w, h, fill_holes)?;
        let sim = &self.sim;
        let seen = py
            .detach(|| sim.render(&picture, &depth, &Silent))
            .map_err(|e| match e {
                render::SimulateError::TooNear { .. } => value_error(format!("depth_m: {e}")),
                other => value_error(other),
            })?;
        Ok(image_array(py, &seen.image))
    }

    /// The dioptric distances of the depth planes a render of `depth_m` uses, far to near.
    #[pyo3(signature = (depth_m, *, fill_holes=false))]
    #[allow(non_snake_case)]
    fn planes_D(&self, depth_m: &Bound<'_, PyAny>, fill_holes: bool) -> PyResult<Vec<f64>> {
        let number = depth_m.extract::<bool>().is_err() && depth_m.extract::<f64>().is_ok();
        let (w, h) = if number {
            (1, 1)
        } else {
            let s: Vec<usize> =
                depth_m
                    .getattr("shape")
                    .and_then(|s| s.extract())
                    .map_err(|_| {
                        value_error("depth_m: give an (H, W) array of metres or one number")
                    })?;
            match s.as_slice() {
                [h, w] => (*w, *h),
                _ => {
                    return Err(value_error(format!(
                        "depth_m: array has shape {s:?}, expected (H, W)"
                    )))
                }
            }
        };
        if (w as u64).saturating_mul(h as u64) > vsi_io::image_file::MAX_PIXELS {
            return Err(value_error(format!(
                "depth_m: {w} x {h} px is more than the {} pixels vsi renders",
                vsi_io::image_file::MAX_PIXELS
            )));
        }
        let depth = depth_map(depth_m, w, h, fill_holes)?;
        self.sim.plan(&depth).map_err(value_error)
    }

    /// PSFs computed over this simulator's life (planes x channels): the same eye rendered
    /// again on pictures of the same sampling computes none.
    #[getter]
    fn psfs_computed(&self) -> usize {
        self.sim.psfs_computed()
    }

    /// The resolved optics: pupil, accommodation, wavelengths, plane spacing, correction.
    #[getter]
    fn optics<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let o = self.sim.optics();
        let d = PyDict::new(py);
        d.set_item("eye", &o.eye)?;
        d.set_item("pupil_mm", o.pupil_mm)?;
        d.set_item("measured_pupil_mm", o.measured_pupil_mm)?;
        d.set_item("measured_wavelength_nm", o.measured_wavelength_nm)?;
        d.set_item("accommodation_D", o.accommodation_d)?;
        d.set_item("accommodation_from", &o.accommodation_from)?;
        let nm: Vec<f64> = o.channels.iter().map(|c| c.wavelength_nm).collect();
        let shift: Vec<f64> = o.channels.iter().map(|c| c.focus_shift_d).collect();
        d.set_item("wavelengths_nm", nm)?;
        d.set_item("focus_shifts_D", shift)?;
        d.set_item("spacing_D", o.spacing_d)?;
        d.set_item("correction", o.correction.correction.name())?;
        let c = o.correction.at_cornea;
        d.set_item(
            "correction_at_cornea",
            (c.sphere_d + 0.0, c.cylinder_d + 0.0, c.axis_deg + 0.0),
        )?;
        d.set_item("scattered_fraction", o.scattered_fraction)?;
        d.set_item("starburst", o.starburst)?;
        Ok(d)
    }

    fn __repr__(&self) -> String {
        let o = self.sim.optics();
        format!(
            "vsi.Simulator({:?}: pupil {} mm, accommodation {:.3} D, {} channel(s))",
            o.eye,
            o.pupil_mm,
            o.accommodation_d,
            o.channels.len()
        )
    }
}
