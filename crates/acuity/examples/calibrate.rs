//! Recomputes the noise constant `acuity::NOISE_PSD_DEG2`: the spectral density at which the
//! `normal` preset's higher-order aberrations alone (c3..c5 zeroed), at a 4 mm pupil, 555 nm
//! and 6 m, read logMAR -0.10 (crate documentation, calibration).
//!
//! `cargo run --release -p vsi-acuity --example calibrate`

use acuity::{predict, AcuityOptions};

/// The calibration target (logMAR): young normal best-corrected acuity.
const TARGET_LOGMAR: f64 = -0.10;

fn main() {
    let eye = acuity::calibration_eye();
    let opts = |n0: f64| AcuityOptions {
        pupil_mm: Some(4.0),
        noise_psd_deg2: n0,
        ..AcuityOptions::default()
    };
    let read = |log_n0: f64| {
        let a = predict(&eye, &opts(10f64.powf(log_n0))).expect("calibration eye predicts");
        println!("log10 N0 = {log_n0:.5}: logMAR {:.4}", a.logmar);
        a.logmar
    };
    // More noise, worse acuity: bisect log10 N0 between bounds that straddle the target.
    let (mut lo, mut hi) = (-7.0, -2.0);
    assert!(read(lo) < TARGET_LOGMAR && read(hi) > TARGET_LOGMAR);
    for _ in 0..30 {
        let mid = 0.5 * (lo + hi);
        if read(mid) < TARGET_LOGMAR {
            lo = mid;
        } else {
            hi = mid;
        }
        if hi - lo < 1e-4 {
            break;
        }
    }
    println!("NOISE_PSD_DEG2 = {:.4e}", 10f64.powf(0.5 * (lo + hi)));
}
