//! Refraction from a wavefront: power vectors, sphero-cylinders, and the way back.
//!
//! Conventions (`docs/optics.md` section 3; Thibos, Wheeler & Horner 1997; Thibos et al.
//! 2004): `r` is the pupil radius in mm, coefficients are in um, powers in diopters, so
//! `um / mm^2 = 1/m`. The power vector `(M, J0, J45)` is the refraction that corrects the eye,
//! so a myope (positive `c(2,0)`) has negative `M`. Sphero-cylinders are written in minus
//! cylinder form, `C <= 0`, with the axis in degrees in `[0, 180)`, measured counter-clockwise
//! from `+x` as the examiner sees it (the usual TABO axis for either eye).
//!
//! Two variants: the Zernike ("least squares") refraction uses only the second-order terms;
//! the paraxial ("Seidel", higher-order) refraction uses the curvature of the wavefront at the
//! pupil centre, to which every rotationally symmetric term `(n, 0)` and every `(n, +-2)` term
//! contributes through its `rho^2` coefficient.

use crate::wavefront::{Wavefront, WavefrontError};
use crate::zernike::Mode;

const DEFOCUS: Mode = Mode { n: 2, m: 0 };
const ASTIG_0: Mode = Mode { n: 2, m: 2 };
const ASTIG_45: Mode = Mode { n: 2, m: -2 };

/// Cylinder magnitudes below this (diopters) count as no cylinder: the axis is then reported
/// as 0 instead of the direction of rounding noise.
pub const CYLINDER_ZERO_D: f64 = 1e-12;

/// Which terms a refraction is computed from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum RefractionMethod {
    /// Second-order Zernike terms only (the least-squares sphero-cylinder over the pupil).
    #[default]
    Zernike,
    /// Paraxial curvature at the pupil centre: all `(n, 0)` and `(n, +-2)` terms, even `n`.
    HigherOrder,
}

/// A refraction as a power vector, in diopters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PowerVector {
    /// Spherical equivalent `M` in D.
    pub m_d: f64,
    /// Cross-cylinder at 0/90 degrees, `J0`, in D.
    pub j0_d: f64,
    /// Cross-cylinder at 45/135 degrees, `J45`, in D.
    pub j45_d: f64,
}

/// A sphero-cylindrical prescription (spectacle plane at the pupil; no vertex correction).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpheroCylinder {
    /// Sphere in D.
    pub sphere_d: f64,
    /// Cylinder in D (minus cylinder form when produced by [`PowerVector::to_sphero_cylinder`]).
    pub cylinder_d: f64,
    /// Cylinder axis in degrees.
    pub axis_deg: f64,
}

/// The `rho^2` coefficient of the radial polynomial `R_n^m` for `m` in `{0, 2}` and even `n >= 2`:
/// `(-1)^s (s+1)(s+2)` for `m = 0` and `(-1)^s (s+1)(s+2)/2` for `m = 2`, with `s = (n-2)/2`
/// (from the explicit sum for `R_n^m` at its `rho^2` term).
fn rho2_coefficient(n: u32, m: u32) -> f64 {
    let s = ((n - 2) / 2) as f64;
    let sign = if ((n - 2) / 2).is_multiple_of(2) {
        1.0
    } else {
        -1.0
    };
    let base = sign * (s + 1.0) * (s + 2.0);
    if m == 0 {
        base
    } else {
        base / 2.0
    }
}

impl PowerVector {
    /// The refraction of a wavefront over its own pupil.
    pub fn from_wavefront(wavefront: &Wavefront, method: RefractionMethod) -> PowerVector {
        let r2 = wavefront.pupil_radius_mm().powi(2);
        match method {
            RefractionMethod::Zernike => {
                let c20 = wavefront.coefficient_of(DEFOCUS);
                let c22 = wavefront.coefficient_of(ASTIG_0);
                let c2m2 = wavefront.coefficient_of(ASTIG_45);
                PowerVector {
                    m_d: -4.0 * 3f64.sqrt() * c20 / r2,
                    j0_d: -2.0 * 6f64.sqrt() * c22 / r2,
                    j45_d: -2.0 * 6f64.sqrt() * c2m2 / r2,
                }
            }
            RefractionMethod::HigherOrder => {
                // W near the centre = a rho^2 + b rho^2 cos 2t + d rho^2 sin 2t with
                // rho = r_mm / R; W = -M r^2 / 2 - J0 (x^2 - y^2) / 2 - J45 x y gives
                // M = -2a / R^2, J0 = -2b / R^2, J45 = -2d / R^2.
                let (mut a, mut b, mut d) = (0.0, 0.0, 0.0);
                for n in (2..=wavefront.max_order()).step_by(2) {
                    for (m, acc) in [(0, &mut a), (2, &mut b), (-2, &mut d)] {
                        let mode = Mode { n, m };
                        let c = wavefront.coefficient_of(mode);
                        *acc += c * mode.normalization() * rho2_coefficient(n, m.unsigned_abs());
                    }
                }
                PowerVector {
                    m_d: -2.0 * a / r2,
                    j0_d: -2.0 * b / r2,
                    j45_d: -2.0 * d / r2,
                }
            }
        }
    }

    /// The power vector of a sphero-cylinder (either cylinder sign).
    pub fn from_sphero_cylinder(rx: SpheroCylinder) -> PowerVector {
        let two_a = 2.0 * rx.axis_deg.to_radians();
        PowerVector {
            m_d: rx.sphere_d + rx.cylinder_d / 2.0,
            j0_d: -rx.cylinder_d / 2.0 * two_a.cos(),
            j45_d: -rx.cylinder_d / 2.0 * two_a.sin(),
        }
    }

    /// Minus-cylinder sphero-cylinder: `C = -2 sqrt(J0^2 + J45^2)`, `S = M - C/2`,
    /// `axis = atan2(J45, J0) / 2` in `[0, 180)` degrees (0 when there is no cylinder).
    pub fn to_sphero_cylinder(self) -> SpheroCylinder {
        let cylinder_d = -2.0 * self.j0_d.hypot(self.j45_d);
        let axis_deg = if cylinder_d.abs() < CYLINDER_ZERO_D {
            0.0
        } else {
            let a = (self.j45_d.atan2(self.j0_d) / 2.0)
                .to_degrees()
                .rem_euclid(180.0);
            // rem_euclid can round up to exactly 180.
            if a >= 180.0 {
                0.0
            } else {
                a
            }
        };
        SpheroCylinder {
            sphere_d: self.m_d - cylinder_d / 2.0,
            cylinder_d,
            axis_deg,
        }
    }

    /// The second-order Zernike coefficients `(c(2,-2), c(2,0), c(2,2))` in um that carry this
    /// refraction over a pupil of radius `radius_mm` (inverse of the Zernike method).
    pub fn to_zernike_um(self, radius_mm: f64) -> (f64, f64, f64) {
        let r2 = radius_mm * radius_mm;
        (
            -self.j45_d * r2 / (2.0 * 6f64.sqrt()),
            -self.m_d * r2 / (4.0 * 3f64.sqrt()),
            -self.j0_d * r2 / (2.0 * 6f64.sqrt()),
        )
    }
}

impl SpheroCylinder {
    /// The same lens in minus-cylinder form (transposed if the cylinder is positive).
    pub fn to_minus_cylinder(self) -> SpheroCylinder {
        PowerVector::from_sphero_cylinder(self).to_sphero_cylinder()
    }
}

/// Wavelength at which a refraction is also given (nm): the peak of the photopic luminous
/// efficiency V(lambda), where a refraction in white light is about judged.
pub const PHOTOPIC_PEAK_NM: f64 = 555.0;

/// A refraction measured at one wavelength as it is at another.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ShiftedRefraction {
    /// The chromatic eye's refraction change between the two wavelengths (diopters).
    pub shift_d: f64,
    /// The spherical equivalent at the new wavelength (diopters).
    pub m_d: f64,
    /// The sphero-cylinder at the new wavelength.
    pub rx: SpheroCylinder,
}

/// The refraction `pv` (as `rx`) measured at `measured_nm`, at [`PHOTOPIC_PEAK_NM`]: the
/// chromatic eye's shift changes the spherical equivalent and so the sphere; cylinder and
/// axis do not depend on wavelength in that model.
pub fn at_photopic_peak(
    pv: PowerVector,
    rx: SpheroCylinder,
    measured_nm: f64,
) -> ShiftedRefraction {
    let shift_d = crate::psf::chromatic::refraction_shift_d(PHOTOPIC_PEAK_NM, measured_nm);
    ShiftedRefraction {
        shift_d,
        m_d: pv.m_d + shift_d,
        rx: SpheroCylinder {
            sphere_d: rx.sphere_d + shift_d,
            ..rx
        },
    }
}

/// The wavefront (ANSI j = 0..=5, um) of an eye that this prescription corrects, over a
/// pupil of `pupil_diameter_mm`: `c(2,0) = -r^2 (S + C/2) / (4 sqrt 3)`,
/// `c(2,2) = r^2 C cos 2A / (4 sqrt 6)`, `c(2,-2) = r^2 C sin 2A / (4 sqrt 6)`.
pub fn wavefront_from_rx(
    rx: SpheroCylinder,
    pupil_diameter_mm: f64,
    wavelength_nm: f64,
) -> Result<Wavefront, WavefrontError> {
    let mut c = vec![0.0; 6];
    let (c2m2, c20, c22) =
        PowerVector::from_sphero_cylinder(rx).to_zernike_um(pupil_diameter_mm / 2.0);
    c[ASTIG_45.ansi()] = c2m2;
    c[DEFOCUS.ansi()] = c20;
    c[ASTIG_0.ansi()] = c22;
    Wavefront::new(c, pupil_diameter_mm, wavelength_nm)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() <= tol
    }

    #[test]
    fn published_round_trip_at_5_mm() {
        let rx = SpheroCylinder {
            sphere_d: -6.0,
            cylinder_d: -3.0,
            axis_deg: 102.0,
        };
        let w = wavefront_from_rx(rx, 5.0, 555.0).unwrap();
        assert!(
            close(w.coefficient_um(4), 6.76582, 5e-6),
            "{}",
            w.coefficient_um(4)
        );
        assert!(
            close(w.coefficient_um(5), 1.74822, 5e-6),
            "{}",
            w.coefficient_um(5)
        );
        assert!(
            close(w.coefficient_um(3), 0.77836, 5e-6),
            "{}",
            w.coefficient_um(3)
        );
        let back = PowerVector::from_wavefront(&w, RefractionMethod::Zernike).to_sphero_cylinder();
        assert!(close(back.sphere_d, -6.0, 1e-12));
        assert!(close(back.cylinder_d, -3.0, 1e-12));
        assert!(close(back.axis_deg, 102.0, 1e-10));
    }

    #[test]
    fn minus_6_d_at_5_mm_matches_the_published_defocus() {
        let rx = SpheroCylinder {
            sphere_d: -6.0,
            cylinder_d: 0.0,
            axis_deg: 0.0,
        };
        let w = wavefront_from_rx(rx, 5.0, 555.0).unwrap();
        assert!(close(w.coefficient_um(4), 5.4127, 5e-5));
        // Positive c(2,0) is myopia.
        assert!(w.coefficient_um(4) > 0.0);
    }

    #[test]
    fn plus_cylinder_transposes() {
        let plus = SpheroCylinder {
            sphere_d: -2.0,
            cylinder_d: 1.0,
            axis_deg: 30.0,
        };
        let minus = plus.to_minus_cylinder();
        assert!(close(minus.sphere_d, -1.0, 1e-12));
        assert!(close(minus.cylinder_d, -1.0, 1e-12));
        assert!(close(minus.axis_deg, 120.0, 1e-10));
    }

    #[test]
    fn axis_stays_in_range_and_round_trips() {
        for axis in [0.0, 1.0, 45.0, 89.5, 90.0, 135.0, 179.0] {
            let rx = SpheroCylinder {
                sphere_d: 0.5,
                cylinder_d: -1.25,
                axis_deg: axis,
            };
            let back = PowerVector::from_sphero_cylinder(rx).to_sphero_cylinder();
            assert!((0.0..180.0).contains(&back.axis_deg));
            assert!(
                close(back.axis_deg, axis, 1e-9),
                "{axis} -> {}",
                back.axis_deg
            );
            assert!(close(back.sphere_d, 0.5, 1e-12));
        }
        let none = PowerVector {
            m_d: -1.0,
            j0_d: 0.0,
            j45_d: 0.0,
        }
        .to_sphero_cylinder();
        assert_eq!((none.cylinder_d, none.axis_deg), (0.0, 0.0));
    }

    /// Slow reference: the paraxial power vector from second derivatives of W at the centre
    /// by central differences of the analytic gradient (um/mm^2 = D).
    fn paraxial_by_differences(w: &Wavefront) -> PowerVector {
        let h = 1e-4;
        let (gxp, gyp) = w.gradient_mrad(h, 0.0);
        let (gxm, gym) = w.gradient_mrad(-h, 0.0);
        let (_, gyyp) = w.gradient_mrad(0.0, h);
        let (_, gyym) = w.gradient_mrad(0.0, -h);
        let wxx = (gxp - gxm) / (2.0 * h);
        let wyy = (gyyp - gyym) / (2.0 * h);
        let wxy = (gyp - gym) / (2.0 * h);
        // W = -M r^2/2 - J0 (x^2 - y^2)/2 - J45 x y.
        PowerVector {
            m_d: -(wxx + wyy) / 2.0,
            j0_d: -(wxx - wyy) / 2.0,
            j45_d: -wxy,
        }
    }

    #[test]
    fn higher_order_refraction_is_the_central_curvature() {
        let c: Vec<f64> = (0..28).map(|j| 0.1 * ((j as f64) * 0.77).sin()).collect();
        let w = Wavefront::new(c, 6.0, 555.0).unwrap();
        let fast = PowerVector::from_wavefront(&w, RefractionMethod::HigherOrder);
        let slow = paraxial_by_differences(&w);
        assert!(close(fast.m_d, slow.m_d, 1e-6), "{fast:?} {slow:?}");
        assert!(close(fast.j0_d, slow.j0_d, 1e-6), "{fast:?} {slow:?}");
        assert!(close(fast.j45_d, slow.j45_d, 1e-6), "{fast:?} {slow:?}");
    }

    #[test]
    fn higher_order_refraction_matches_the_published_series() {
        // M = (-4 sqrt3 c20 + 12 sqrt5 c40 - 24 sqrt7 c60)/r^2,
        // J0 = (-2 sqrt6 c22 + 6 sqrt10 c42 - 12 sqrt14 c62)/r^2.
        let mut c = vec![0.0; 28];
        let (c20, c40, c60, c22, c42, c62) = (0.3, -0.2, 0.05, 0.4, 0.1, -0.07);
        c[4] = c20;
        c[12] = c40;
        c[24] = c60;
        c[5] = c22;
        c[13] = c42;
        c[25] = c62;
        let w = Wavefront::new(c, 5.0, 555.0).unwrap();
        let r2 = 6.25;
        let pv = PowerVector::from_wavefront(&w, RefractionMethod::HigherOrder);
        let m =
            (-4.0 * 3f64.sqrt() * c20 + 12.0 * 5f64.sqrt() * c40 - 24.0 * 7f64.sqrt() * c60) / r2;
        let j0 =
            (-2.0 * 6f64.sqrt() * c22 + 6.0 * 10f64.sqrt() * c42 - 12.0 * 14f64.sqrt() * c62) / r2;
        assert!(close(pv.m_d, m, 1e-12));
        assert!(close(pv.j0_d, j0, 1e-12));
        assert!(close(pv.j45_d, 0.0, 1e-15));
        // With only second-order terms both methods agree.
        let rx = SpheroCylinder {
            sphere_d: -1.0,
            cylinder_d: -0.5,
            axis_deg: 20.0,
        };
        let w2 = wavefront_from_rx(rx, 6.0, 555.0).unwrap();
        let a = PowerVector::from_wavefront(&w2, RefractionMethod::Zernike);
        let b = PowerVector::from_wavefront(&w2, RefractionMethod::HigherOrder);
        assert!(close(a.m_d, b.m_d, 1e-12) && close(a.j0_d, b.j0_d, 1e-12));
    }

    proptest::proptest! {
        #[test]
        fn any_prescription_round_trips(
            sphere in -20.0f64..20.0,
            cyl in -8.0f64..8.0,
            axis in 0.0f64..180.0,
            pupil in 1.0f64..9.0,
        ) {
            let rx = SpheroCylinder { sphere_d: sphere, cylinder_d: cyl, axis_deg: axis };
            let w = wavefront_from_rx(rx, pupil, 555.0).unwrap();
            let back = PowerVector::from_wavefront(&w, RefractionMethod::Zernike).to_sphero_cylinder();
            let want = rx.to_minus_cylinder();
            proptest::prop_assert!(close(back.sphere_d, want.sphere_d, 1e-10));
            proptest::prop_assert!(close(back.cylinder_d, want.cylinder_d, 1e-10));
            proptest::prop_assert!(back.cylinder_d <= 0.0);
            if cyl.abs() > 1e-3 {
                // Axes 0 and 180 are the same meridian.
                let d = (back.axis_deg - want.axis_deg).rem_euclid(180.0);
                proptest::prop_assert!(d.min(180.0 - d) < 1e-6, "{} vs {}", back.axis_deg, want.axis_deg);
            }
        }
    }
}
