//! `vsi.Eye`: one eye's measured wavefront, from a preset, an eye file, Zernike
//! coefficients or Shack-Hartmann slopes; its refraction, RMS and PSF.

use std::path::PathBuf;

use numpy::ndarray::{Array2, Array3};
use numpy::{IntoPyArray, PyArray1};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use optics::fit::{fit_slopes, FitOptions, Lenslet, SlopeModel};
use optics::psf::options::{DEFAULT_RAYS, MAX_RAYS, MAX_SIZE};
use optics::psf::{compute_psf, compute_rgb, Grid, Method, PsfOptions};
use optics::pupil::{rescale, Extrapolation};
use optics::refraction::{at_photopic_peak, PowerVector, RefractionMethod, PHOTOPIC_PEAK_NM};
use optics::zernike::MAX_RADIAL_ORDER;
use optics::{Eye, Wavefront};

use crate::errors::{eye_file_error, value_error};

/// Radial order of a slope fit when none is asked for: 27 terms, what clinical
/// aberrometers report.
const DEFAULT_FIT_ORDER: u32 = 6;
// Signatures spell their defaults as literals (Python shows them in help and inspect); these
// keep the literals equal to the constants they stand for.
const _: () = assert!(DEFAULT_FIT_ORDER == 6);
// fit_slopes' wavelength is the one `vsi eye fit` records by default.
const _: () = assert!(optics::presets::DEFAULT_WAVELENGTH_NM == 555.0);
// The refraction's key `at_555nm` names the photopic peak.
const _: () = assert!(PHOTOPIC_PEAK_NM == 555.0);
const _: () = assert!(DEFAULT_RAYS == 2097152);

/// One eye's optics: its wave aberration (Zernike coefficients, ANSI order, um) over the
/// pupil and at the wavelength of the measurement.
#[pyclass(name = "Eye", module = "vsi", frozen)]
#[derive(Clone)]
pub struct PyEye {
    pub eye: Eye,
}

/// `method` as the PSF method it names.
pub fn method(text: &str) -> PyResult<Method> {
    match text.to_ascii_lowercase().as_str() {
        "auto" => Ok(Method::Auto),
        "wave" => Ok(Method::Wave),
        "geometric" => Ok(Method::Geometric),
        _ => Err(value_error(format!(
            "method {text:?}: give auto, wave or geometric"
        ))),
    }
}

/// A count from 1 to `max`.
pub fn count(name: &str, value: i64, max: usize) -> PyResult<usize> {
    match usize::try_from(value) {
        Ok(n) if (1..=max).contains(&n) => Ok(n),
        _ => Err(value_error(format!(
            "{name}: must be 1 to {max}, got {value}"
        ))),
    }
}

/// `w`'s Zernike refraction at its own wavelength and at 555 nm, as a dict.
fn refraction_dict<'py>(py: Python<'py>, w: &Wavefront) -> PyResult<Bound<'py, PyDict>> {
    let pv = PowerVector::from_wavefront(w, RefractionMethod::Zernike);
    let rx = pv.to_sphero_cylinder();
    let at_peak = at_photopic_peak(pv, rx, w.wavelength_nm());
    let d = PyDict::new(py);
    d.set_item("wavelength_nm", w.wavelength_nm())?;
    d.set_item("pupil_mm", w.pupil_diameter_mm())?;
    d.set_item("M_D", pv.m_d + 0.0)?;
    d.set_item("J0_D", pv.j0_d + 0.0)?;
    d.set_item("J45_D", pv.j45_d + 0.0)?;
    d.set_item("sphere_D", rx.sphere_d + 0.0)?;
    d.set_item("cylinder_D", rx.cylinder_d + 0.0)?;
    d.set_item("axis_deg", rx.axis_deg + 0.0)?;
    let at = PyDict::new(py);
    at.set_item("wavelength_nm", PHOTOPIC_PEAK_NM)?;
    at.set_item("chromatic_shift_D", at_peak.shift_d + 0.0)?;
    at.set_item("M_D", at_peak.m_d + 0.0)?;
    at.set_item("sphere_D", at_peak.rx.sphere_d + 0.0)?;
    at.set_item("cylinder_D", at_peak.rx.cylinder_d + 0.0)?;
    at.set_item("axis_deg", at_peak.rx.axis_deg + 0.0)?;
    d.set_item("at_555nm", at)?;
    Ok(d)
}

impl PyEye {
    /// The wavefront over `pupil_mm` (the measured pupil when `None`; larger is refused).
    fn wavefront_at(&self, pupil_mm: Option<f64>) -> PyResult<Wavefront> {
        let w = &self.eye.wavefront;
        match pupil_mm {
            None => Ok(w.clone()),
            Some(p) => rescale(w, p, Extrapolation::Refuse)
                .map_err(|e| value_error(format!("pupil_mm {p}: {e} (eye {:?})", self.eye.name))),
        }
    }
}

#[pymethods]
impl PyEye {
    /// A built-in eye by name (`vsi.presets()` lists them).
    #[staticmethod]
    fn preset(name: &str) -> PyResult<PyEye> {
        match optics::presets::preset(name) {
            Some(p) => Ok(PyEye { eye: p.eye() }),
            None => Err(value_error(format!(
                "unknown preset {name:?} (did you mean {:?}?); presets: {}",
                vsi_io::eye_file::nearest_preset(name),
                optics::presets::preset_names()
                    .collect::<Vec<_>>()
                    .join(", ")
            ))),
        }
    }

    /// An eye file: JSON or TOML as `vsi` writes and reads them, or a CSV table of
    /// coefficients with its `pupil_mm`, `wavelength_nm` and `ordering`.
    #[staticmethod]
    #[pyo3(signature = (path, *, pupil_mm=None, wavelength_nm=None, ordering="ansi"))]
    fn load(
        path: PathBuf,
        pupil_mm: Option<f64>,
        wavelength_nm: Option<f64>,
        ordering: &str,
    ) -> PyResult<PyEye> {
        let is_csv = path
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("csv"));
        if !path.is_file() {
            return Err(pyo3::exceptions::PyFileNotFoundError::new_err(format!(
                "{}: no such eye file",
                path.display()
            )));
        }
        let eye = if is_csv {
            let (Some(p), Some(nm)) = (pupil_mm, wavelength_nm) else {
                return Err(value_error(format!(
                    "{}: a CSV table does not say its pupil and wavelength: give pupil_mm and wavelength_nm",
                    path.display()
                )));
            };
            let mut params = vsi_io::eye_csv::CsvEyeParams::new(p, nm);
            params.ordering = ordering_of(ordering)?;
            vsi_io::eye_csv::read_eye_csv(&path, params).map_err(eye_file_error)?
        } else {
            if pupil_mm.is_some() || wavelength_nm.is_some() {
                return Err(value_error(format!(
                    "{}: an eye file says its own pupil and wavelength; pupil_mm and wavelength_nm are for CSV tables",
                    path.display()
                )));
            }
            vsi_io::eye_file::read_eye_file(&path).map_err(eye_file_error)?
        };
        Ok(PyEye { eye })
    }

    /// An eye from Zernike coefficients in micrometres, listed in `ordering` (`ansi` from
    /// piston j = 0; `noll`, `fringe`, `malacara` from their index 1), over `pupil_mm` at
    /// `wavelength_nm`.
    #[staticmethod]
    #[pyo3(signature = (coeffs_um, pupil_mm, wavelength_nm, ordering="ansi", *, name="zernike"))]
    fn from_zernike(
        coeffs_um: Vec<f64>,
        pupil_mm: f64,
        wavelength_nm: f64,
        ordering: &str,
        name: &str,
    ) -> PyResult<PyEye> {
        let ordering = ordering_of(ordering)?;
        let ansi = vsi_io::ansi_from_ordered(&coeffs_um, ordering, MAX_RADIAL_ORDER)
            .map_err(|why| value_error(format!("coeffs_um: {why}")))?;
        let wavefront = Wavefront::new(ansi, pupil_mm, wavelength_nm).map_err(value_error)?;
        Ok(PyEye {
            eye: Eye {
                name: name.to_string(),
                source: Some(format!(
                    "{} Zernike coefficients ({ordering} ordering) given in Python",
                    coeffs_um.len()
                )),
                side: None,
                wavefront,
                straylight: None,
            },
        })
    }

    /// The eye a Shack-Hartmann aberrometer measured: lenslet centres `x_mm`, `y_mm` and the
    /// wavefront slopes `sx`, `sy` there (mrad), fitted with Zernike terms up to radial
    /// `order` over `pupil_mm`, as `vsi eye fit` fits them. `lenslet_mm`: the lenslet pitch,
    /// to fit slopes averaged over each lenslet rather than taken at its centre.
    #[staticmethod]
    #[pyo3(signature = (x_mm, y_mm, sx, sy, pupil_mm, order=6, *, wavelength_nm=555.0, lenslet_mm=None, name="fit"))]
    #[allow(clippy::too_many_arguments)]
    fn fit_slopes(
        py: Python<'_>,
        x_mm: Vec<f64>,
        y_mm: Vec<f64>,
        sx: Vec<f64>,
        sy: Vec<f64>,
        pupil_mm: f64,
        order: i64,
        wavelength_nm: f64,
        lenslet_mm: Option<f64>,
        name: &str,
    ) -> PyResult<PyEye> {
        let cols = [x_mm, y_mm, sx, sy];
        let n = cols[0].len();
        for (label, c) in ["y_mm", "sx", "sy"].iter().zip(&cols[1..]) {
            if c.len() != n {
                return Err(value_error(format!(
                    "{label} has {} values, x_mm {n}: give one of each per lenslet",
                    c.len()
                )));
            }
        }
        let order = count("order", order, MAX_RADIAL_ORDER as usize)? as u32;
        let model = match lenslet_mm {
            Some(p) if p.is_finite() && p > 0.0 => SlopeModel::Averaged { pitch_mm: p },
            Some(p) => return Err(value_error(format!("lenslet_mm {p}: must be above 0"))),
            None => SlopeModel::Centre,
        };
        let lenslets: Vec<Lenslet> = (0..n)
            .map(|i| Lenslet {
                x_mm: cols[0][i],
                y_mm: cols[1][i],
                slope_x_mrad: cols[2][i],
                slope_y_mrad: cols[3][i],
            })
            .collect();
        let options = FitOptions {
            pupil_diameter_mm: pupil_mm,
            max_order: order,
            wavelength_nm,
            model,
        };
        let fit = py
            .detach(|| fit_slopes(&lenslets, &options))
            .map_err(value_error)?;
        Ok(PyEye {
            eye: Eye {
                name: name.to_string(),
                source: Some(format!(
                    "Shack-Hartmann fit in Python ({} lenslets, order {order}, residual RMS {:.3e} mrad, condition number {:.3})",
                    fit.lenslets_used, fit.residual_rms_mrad, fit.condition_number
                )),
                side: None,
                wavefront: fit.wavefront,
                straylight: None,
            },
        })
    }

    /// The eye's name.
    #[getter]
    fn name(&self) -> &str {
        &self.eye.name
    }

    /// Pupil diameter of the measurement (mm).
    #[getter]
    fn pupil_mm(&self) -> f64 {
        self.eye.wavefront.pupil_diameter_mm()
    }

    /// Wavelength of the measurement (nm).
    #[getter]
    fn wavelength_nm(&self) -> f64 {
        self.eye.wavefront.wavelength_nm()
    }

    /// Zernike coefficients, ANSI order from piston (j = 0), micrometres.
    #[getter]
    fn coeffs_um<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.eye
            .wavefront
            .coefficients_um()
            .to_vec()
            .into_pyarray(py)
    }

    /// The eye over a smaller pupil (exact: the same wavefront inside it).
    fn rescaled(&self, pupil_mm: f64) -> PyResult<PyEye> {
        let mut eye = self.eye.clone();
        eye.wavefront = self.wavefront_at(Some(pupil_mm))?;
        Ok(PyEye { eye })
    }

    /// The sphero-cylindrical refraction from the second-order Zernike terms, over
    /// `pupil_mm` (the measured pupil by default), at the measurement's wavelength and at
    /// 555 nm (`at_555nm`): a dict of `M_D`, `J0_D`, `J45_D`, `sphere_D`, `cylinder_D`
    /// (minus form), `axis_deg`.
    #[pyo3(signature = (pupil_mm=None))]
    fn refraction<'py>(
        &self,
        py: Python<'py>,
        pupil_mm: Option<f64>,
    ) -> PyResult<Bound<'py, PyDict>> {
        refraction_dict(py, &self.wavefront_at(pupil_mm)?)
    }

    /// RMS wavefront error (um) over `pupil_mm` (the measured pupil by default), piston and
    /// tilt excluded; of the terms of radial order 3 and above with `higher_order=True`.
    #[pyo3(signature = (pupil_mm=None, *, higher_order=false))]
    fn rms(&self, pupil_mm: Option<f64>, higher_order: bool) -> PyResult<f64> {
        let w = self.wavefront_at(pupil_mm)?;
        Ok(if higher_order {
            w.rms_higher_order_um()
        } else {
            w.rms_um()
        })
    }

    /// The PSF as `vsi psf` computes it: a `size x size` float64 array (odd size, the peak
    /// near the centre, row 0 at the top) of the light at `arcmin_per_px` sampling, summing
    /// to 1 less what falls outside; `(size, size, 3)` with `rgb=True` (red, green, blue at
    /// the display primaries, each with its chromatic focus). `object_D`: the object's
    /// vergence (0 = infinity, 2.5 = 40 cm); `accommodation_D` relative to the measured
    /// state.
    #[pyo3(signature = (arcmin_per_px, size, object_D=0.0, *, accommodation_D=0.0, pupil_mm=None, wavelength_nm=None, method="auto", rgb=false, keep_tilt=false, stiles_crawford=None, rays=2097152))]
    #[allow(non_snake_case, clippy::too_many_arguments)]
    fn psf<'py>(
        &self,
        py: Python<'py>,
        arcmin_per_px: f64,
        size: i64,
        object_D: f64,
        accommodation_D: f64,
        pupil_mm: Option<f64>,
        wavelength_nm: Option<f64>,
        method: &str,
        rgb: bool,
        keep_tilt: bool,
        stiles_crawford: Option<f64>,
        rays: i64,
    ) -> PyResult<Bound<'py, PyAny>> {
        let size = count("size", size, MAX_SIZE)?;
        let rays = count("rays", rays, MAX_RAYS)?;
        let grid = Grid::new(size, arcmin_per_px).map_err(value_error)?;
        let opts = PsfOptions {
            method: self::method(method)?,
            object_diopters: object_D,
            accommodation_diopters: accommodation_D,
            pupil_mm,
            wavelength_nm,
            keep_tilt,
            stiles_crawford,
            rays,
            ..PsfOptions::default()
        };
        let eye = &self.eye;
        let psfs = py
            .detach(|| {
                if rgb {
                    compute_rgb(eye, &opts, grid).map(|c| c.map(|c| c.psf).to_vec())
                } else {
                    compute_psf(eye, &opts, grid).map(|c| vec![c.psf])
                }
            })
            .map_err(value_error)?;
        let n = size;
        if rgb {
            let mut a = Array3::<f64>::zeros((n, n, 3));
            for (k, p) in psfs.iter().enumerate() {
                for (i, &v) in p.data().iter().enumerate() {
                    a[[i / n, i % n, k]] = v;
                }
            }
            Ok(a.into_pyarray(py).into_any())
        } else {
            let a = Array2::from_shape_vec((n, n), psfs[0].data().to_vec())
                .expect("a PSF holds size x size values");
            Ok(a.into_pyarray(py).into_any())
        }
    }

    /// Writes the eye as a JSON eye file (the format `vsi` and `Eye.load` read).
    fn save(&self, path: PathBuf) -> PyResult<()> {
        if !path
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("json"))
        {
            return Err(value_error(format!(
                "{}: an eye is saved as a JSON eye file: give a name ending in .json",
                path.display()
            )));
        }
        vsi_io::eye_file::write_eye_json(&path, &self.eye).map_err(eye_file_error)
    }

    fn __repr__(&self) -> String {
        let w = &self.eye.wavefront;
        format!(
            "vsi.Eye({:?}: {} mm pupil, {} nm, RMS {:.3} um)",
            self.eye.name,
            w.pupil_diameter_mm(),
            w.wavelength_nm(),
            w.rms_um()
        )
    }
}

/// The Zernike ordering named `text`.
fn ordering_of(text: &str) -> PyResult<optics::zernike::Ordering> {
    vsi_io::parse_ordering(text).ok_or_else(|| {
        value_error(format!(
            "ordering {text:?}: give ansi, noll, fringe or malacara"
        ))
    })
}
