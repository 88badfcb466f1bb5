//! numpy arrays to the renderer's pictures and depth maps and back, read as the CLI reads a
//! `.npy` file: float arrays are linear light, `uint8` / `uint16` arrays sRGB code values; a
//! depth array holds metres (NaN a hole, as in a float depth file).

use std::path::Path;

use numpy::ndarray::{ArrayView2, ArrayView3, Ix2, Ix3};
use numpy::{IntoPyArray, PyArray3, PyReadonlyArrayDyn};
use pyo3::prelude::*;
use render::{DepthMap, LinearImage};
use vsi_io::depth_file::{depth_from_values, DepthOptions, DepthUnit};
use vsi_io::image_file::{planes_of_array, ArrayLayout};

use crate::errors::value_error;

/// The name an image array goes by in error messages.
const IMAGE: &str = "image";
/// The name a depth array goes by in error messages.
const DEPTH: &str = "depth_m";

/// `image`'s linear R, G, B planes and its size (width, height).
pub fn image_planes(image: &Bound<'_, PyAny>) -> PyResult<([Vec<f32>; 3], usize, usize)> {
    fn planes<T: numpy::Element + Copy + Into<f64> + Sync>(
        a: &PyReadonlyArrayDyn<'_, T>,
        code_max: Option<u32>,
    ) -> PyResult<([Vec<f32>; 3], usize, usize)> {
        let view = a.as_array();
        let shape = view.shape().to_vec();
        let (h, w, nc) = match shape.as_slice() {
            [h, w] => (*h, *w, 1),
            [h, w, 3] => (*h, *w, 3),
            s => {
                return Err(value_error(format!(
                    "{IMAGE}: array has shape {s:?}, expected (H, W, 3) or (H, W)"
                )))
            }
        };
        let layout = ArrayLayout {
            height: h,
            width: w,
            channels: nc,
            fortran: false,
        };
        // Element i in C order, whatever the array's strides.
        let planes = if nc == 3 {
            let v: ArrayView3<'_, T> = view.into_dimensionality::<Ix3>().expect("3-D");
            let get = |i: usize| v[[i / (w * 3), (i / 3) % w, i % 3]].into();
            planes_of_array(Path::new(IMAGE), layout, code_max, get)
        } else {
            let v: ArrayView2<'_, T> = view.into_dimensionality::<Ix2>().expect("2-D");
            let get = |i: usize| v[[i / w, i % w]].into();
            planes_of_array(Path::new(IMAGE), layout, code_max, get)
        };
        let (channels, _) = planes.map_err(value_error)?;
        Ok((channels, w, h))
    }
    if let Ok(a) = image.extract::<PyReadonlyArrayDyn<'_, f32>>() {
        return planes(&a, None);
    }
    if let Ok(a) = image.extract::<PyReadonlyArrayDyn<'_, f64>>() {
        return planes(&a, None);
    }
    if let Ok(a) = image.extract::<PyReadonlyArrayDyn<'_, u8>>() {
        return planes(&a, Some(u8::MAX as u32));
    }
    if let Ok(a) = image.extract::<PyReadonlyArrayDyn<'_, u16>>() {
        return planes(&a, Some(u16::MAX as u32));
    }
    Err(value_error(format!(
        "{IMAGE}: give a numpy array of float32 or float64 (linear light) or uint8 or uint16 (sRGB), got {}",
        describe(image)
    )))
}

/// The type (and dtype) of `v`, for an error message.
fn describe(v: &Bound<'_, PyAny>) -> String {
    match v.extract::<numpy::PyReadonlyArrayDyn<'_, bool>>() {
        Ok(_) => "a bool array".to_string(),
        Err(_) => match v.getattr("dtype") {
            Ok(d) => format!("an array of {d}"),
            Err(_) => v
                .get_type()
                .name()
                .map(|n| n.to_string())
                .unwrap_or_else(|_| "an object".to_string()),
        },
    }
}

/// The depth of a `w x h` picture from `depth_m`: an (H, W) array of metres, or one number
/// for a flat scene (`inf` for infinity), with holes (NaN) filled from the nearest depths
/// when `fill_holes`.
pub fn depth_map(
    depth_m: &Bound<'_, PyAny>,
    w: usize,
    h: usize,
    fill_holes: bool,
) -> PyResult<DepthMap> {
    let opts = DepthOptions {
        unit: DepthUnit::Meters,
        scale: 1.0,
        fill_holes,
        expected_size: Some((w, h)),
    };
    let read = |values: Vec<f64>, width: usize, height: usize| {
        depth_from_values(Path::new(DEPTH), width, height, values, false, &opts)
            .map(|r| r.depth)
            .map_err(value_error)
    };
    if depth_m.extract::<bool>().is_err() {
        if let Ok(m) = depth_m.extract::<f64>() {
            return read(vec![m; w * h], w, h);
        }
    }
    // The shape is checked before any value is copied: a huge map of another picture (or a
    // broadcast view of one number) is refused, not read.
    let shape: Vec<usize> = match depth_m.getattr("shape").and_then(|s| s.extract()) {
        Ok(s) => s,
        Err(_) => {
            return Err(value_error(format!(
                "{DEPTH}: give metres as a float32 or float64 (H, W) array or one number, got {}",
                describe(depth_m)
            )))
        }
    };
    match shape.as_slice() {
        [dh, dw] if (*dw, *dh) == (w, h) => {}
        [dh, dw] => {
            return Err(value_error(format!(
                "{DEPTH}: the depth map is {dw} x {dh} px, the image {w} x {h} px (width x height)"
            )))
        }
        s => {
            return Err(value_error(format!(
                "{DEPTH}: array has shape {s:?}, expected (H, W) metres, or one number"
            )))
        }
    }
    fn values<T: numpy::Element + Copy + Into<f64>>(a: &PyReadonlyArrayDyn<'_, T>) -> Vec<f64> {
        a.as_array().iter().map(|&v| v.into()).collect()
    }
    let v = if let Ok(a) = depth_m.extract::<PyReadonlyArrayDyn<'_, f32>>() {
        values(&a)
    } else if let Ok(a) = depth_m.extract::<PyReadonlyArrayDyn<'_, f64>>() {
        values(&a)
    } else {
        return Err(value_error(format!(
            "{DEPTH}: give metres as a float32 or float64 (H, W) array or one number, got {}",
            describe(depth_m)
        )));
    };
    read(v, w, h)
}

/// A linear picture as a float32 (H, W, 3) array.
pub fn image_array<'py>(py: Python<'py>, image: &LinearImage) -> Bound<'py, PyArray3<f32>> {
    let (w, h) = (image.width(), image.height());
    numpy::ndarray::Array3::from_shape_vec((h, w, 3), image.to_interleaved())
        .expect("a picture holds 3 values a pixel")
        .into_pyarray(py)
}

/// The arcmin per pixel of a `w`-pixel-wide picture from one of `arcmin_per_px` and
/// `fov_deg` (the horizontal field of a rectilinear picture).
pub fn arcmin_per_px(
    arcmin_per_px: Option<f64>,
    fov_deg: Option<f64>,
    w: usize,
    h: usize,
) -> PyResult<f64> {
    let angular = match (arcmin_per_px, fov_deg) {
        (Some(a), None) => raster::AngularSize::ArcminPerPx(a),
        (None, Some(f)) => {
            let a = raster::AngularSize::FovDeg(f)
                .arcmin_per_px(w, h)
                .map_err(|e| value_error(format!("fov_deg {f}: {e}")))?;
            // A field spread over few pixels makes them wider than the renderer takes: the
            // message names the argument given.
            if a > optics::psf::options::MAX_ARCMIN_PER_PX {
                return Err(value_error(format!(
                    "fov_deg {f}: over {w} px a pixel is {a:.3} arcmin wide, more than the {} vsi renders",
                    optics::psf::options::MAX_ARCMIN_PER_PX
                )));
            }
            return Ok(a);
        }
        (None, None) => {
            return Err(value_error(
                "give the picture's angular size: arcmin_per_px or fov_deg",
            ))
        }
        (Some(_), Some(_)) => {
            return Err(value_error(
                "give one of arcmin_per_px and fov_deg, not both",
            ))
        }
    };
    angular.arcmin_per_px(w, h).map_err(value_error)
}
