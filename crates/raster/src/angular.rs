//! The angle one pixel subtends, from what a user knows about a picture.
//!
//! Every way of giving a picture's angular size comes down to a pinhole camera (a rectilinear
//! lens, or a flat display seen from a distance) with a focal length `f` in pixels: pixel
//! columns are equal steps of `1 / f` in the tangent of the angle from the centre. vsi
//! samples PSFs at the angle of the centre pixel, `atan(1 / f)`, as `vsi scene` rasterizes
//! its images, so that a photo, a chart and a scene of the same field give the same sampling.
//! (Over a 40 degree field this is 4 % more than the mean `fov / width`.)
//!
//! - field of view `H` over `W` pixels: `f = (W / 2) / tan(H / 2)`;
//! - focal length `F` mm on a sensor `S` mm wide: `f = F W / S`;
//! - a 35 mm-equivalent focal length `F35` (as EXIF records it, defined on the diagonal of the
//!   36 x 24 mm frame): `f = F35 sqrt(W^2 + H^2) / 43.27`;
//! - a display of `P` pixels per inch seen from `V` metres: `f = V / (0.0254 / P)`.

/// Diagonal of the 36 x 24 mm frame that 35 mm-equivalent focal lengths refer to (mm).
pub const FULL_FRAME_DIAGONAL_MM: f64 = 43.266_615_305_567_87;
/// Metres in an inch, for display pixel densities.
const M_PER_INCH: f64 = 0.0254;
/// Arcmin in one radian.
const ARCMIN_PER_RAD: f64 = 180.0 * 60.0 / std::f64::consts::PI;

/// How a picture's angular size is known.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum AngularSize {
    /// The angle of one pixel, arcmin.
    ArcminPerPx(f64),
    /// Horizontal field of view of a rectilinear picture, degrees (0 to 180).
    FovDeg(f64),
    /// Focal length in pixels.
    FocalPx(f64),
    /// Focal length and sensor width, both in mm.
    FocalMm {
        /// Focal length (mm).
        focal_mm: f64,
        /// Width of the sensor's image area (mm), across the picture's columns.
        sensor_mm: f64,
    },
    /// Focal length in mm equivalent to a 36 x 24 mm frame (by the diagonal).
    Focal35mm(f64),
    /// A display: its pixel density and the viewer's distance from it.
    Display {
        /// Pixels per inch.
        ppi: f64,
        /// Distance from the eye to the screen (m).
        viewing_distance_m: f64,
    },
}

/// An angular size that cannot be used: the field, its value and what it must be.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{field} = {value} is out of range: {expected}")]
pub struct AngularError {
    /// The setting (`fov_deg`, `focal_px`, `focal_mm`, `sensor_mm`, `focal_35mm`,
    /// `display_ppi`, `viewing_distance_m`, `arcmin_per_px`).
    pub field: &'static str,
    /// Its value.
    pub value: f64,
    /// What it must be.
    pub expected: &'static str,
}

fn positive(field: &'static str, value: f64) -> Result<f64, AngularError> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(AngularError {
            field,
            value,
            expected: "must be a positive finite number",
        })
    }
}

impl AngularSize {
    /// Checks the values alone (before the picture's size is known).
    pub fn check(&self) -> Result<(), AngularError> {
        match *self {
            AngularSize::ArcminPerPx(a) => positive("arcmin_per_px", a).map(drop),
            AngularSize::FovDeg(fov) => {
                if fov.is_finite() && fov > 0.0 && fov < 180.0 {
                    Ok(())
                } else {
                    Err(AngularError {
                        field: "fov_deg",
                        value: fov,
                        expected: "must be more than 0 and less than 180 degrees",
                    })
                }
            }
            AngularSize::FocalPx(f) => positive("focal_px", f).map(drop),
            AngularSize::FocalMm {
                focal_mm,
                sensor_mm,
            } => {
                positive("focal_mm", focal_mm)?;
                positive("sensor_mm", sensor_mm).map(drop)
            }
            AngularSize::Focal35mm(f) => positive("focal_35mm", f).map(drop),
            AngularSize::Display {
                ppi,
                viewing_distance_m,
            } => {
                positive("display_ppi", ppi)?;
                positive("viewing_distance_m", viewing_distance_m).map(drop)
            }
        }
    }

    /// Focal length in pixels for a picture `width x height` pixels (`None` when the angle
    /// per pixel is given directly).
    pub fn focal_px(&self, width: usize, height: usize) -> Result<Option<f64>, AngularError> {
        self.check()?;
        let (w, h) = (width as f64, height as f64);
        Ok(match *self {
            AngularSize::ArcminPerPx(_) => None,
            AngularSize::FovDeg(fov) => Some(0.5 * w / (0.5 * fov).to_radians().tan()),
            AngularSize::FocalPx(f) => Some(f),
            AngularSize::FocalMm {
                focal_mm,
                sensor_mm,
            } => Some(focal_mm * w / sensor_mm),
            AngularSize::Focal35mm(f) => Some(f * w.hypot(h) / FULL_FRAME_DIAGONAL_MM),
            AngularSize::Display {
                ppi,
                viewing_distance_m,
            } => Some(viewing_distance_m / (M_PER_INCH / ppi)),
        })
    }

    /// The angle of the centre pixel (arcmin) of a picture `width x height` pixels.
    pub fn arcmin_per_px(&self, width: usize, height: usize) -> Result<f64, AngularError> {
        let a = match (self, self.focal_px(width, height)?) {
            (AngularSize::ArcminPerPx(a), _) => *a,
            (_, Some(f)) => (1.0 / f).atan() * ARCMIN_PER_RAD,
            (_, None) => unreachable!("only ArcminPerPx has no focal length"),
        };
        positive("arcmin_per_px", a)
    }

    /// Horizontal field of view (degrees) of a pinhole picture `width` pixels wide sampled at
    /// `arcmin_per_px` at its centre: the inverse of [`AngularSize::FovDeg`].
    pub fn fov_deg_of(arcmin_per_px: f64, width: usize) -> f64 {
        let tan_per_px = (arcmin_per_px / ARCMIN_PER_RAD).tan();
        2.0 * (0.5 * width as f64 * tan_per_px).atan().to_degrees()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_photo_field_of_view_samples_the_centre_pixel() {
        // 640 px over 40 degrees: vsi scene's street at 3.910 arcmin per pixel.
        let a = AngularSize::FovDeg(40.0).arcmin_per_px(640, 480).unwrap();
        let view_tan = 2.0 * 20f64.to_radians().tan() / 640.0;
        assert!((a - view_tan.atan().to_degrees() * 60.0).abs() < 1e-12);
        assert!((a - 3.910).abs() < 1e-3, "{a}");
        // Narrow fields agree with fov / width.
        let narrow = AngularSize::FovDeg(2.0).arcmin_per_px(600, 10).unwrap();
        assert!((narrow - 0.2).abs() < 1e-4);
        assert!((AngularSize::fov_deg_of(a, 640) - 40.0).abs() < 1e-9);
    }

    #[test]
    fn every_way_of_giving_the_same_camera_gives_the_same_sampling() {
        // A 36 mm wide sensor, 50 mm lens, 3600 x 2400 px: f = 5000 px.
        let (w, h) = (3600, 2400);
        let fov = 2.0 * (18.0f64 / 50.0).atan().to_degrees();
        let all = [
            AngularSize::FovDeg(fov),
            AngularSize::FocalPx(5000.0),
            AngularSize::FocalMm {
                focal_mm: 50.0,
                sensor_mm: 36.0,
            },
            AngularSize::Focal35mm(50.0),
            // 5000 px at 0.5 m: a pitch of 0.1 mm, 254 ppi.
            AngularSize::Display {
                ppi: 254.0,
                viewing_distance_m: 0.5,
            },
        ];
        let want = (1.0f64 / 5000.0).atan().to_degrees() * 60.0;
        for a in all {
            let got = a.arcmin_per_px(w, h).unwrap();
            assert!((got - want).abs() < 1e-9 * want, "{a:?}: {got} vs {want}");
        }
    }

    #[test]
    fn bad_values_name_their_field() {
        let e = AngularSize::FovDeg(180.0).check().unwrap_err();
        assert_eq!(e.field, "fov_deg");
        let e = AngularSize::Display {
            ppi: 100.0,
            viewing_distance_m: -1.0,
        }
        .check()
        .unwrap_err();
        assert_eq!((e.field, e.value), ("viewing_distance_m", -1.0));
        assert!(AngularSize::ArcminPerPx(f64::NAN).check().is_err());
    }
}
