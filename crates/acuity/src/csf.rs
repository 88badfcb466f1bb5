//! The neural filter: the contrast sensitivity of the visual system behind the optics.
//!
//! Mannos & Sakrison (IEEE Trans Inf Theory 1974, 20:525) fitted
//! `A(f) = 2.6 (0.0192 + 0.114 f) exp(-(0.114 f)^1.1)` (f in cycles per degree, peak about 1 near
//! 8 c/deg) to threshold data; it is used here as the neural modulation transfer that the
//! retinal image passes before the noise, and is taken as 0 above [`NEURAL_CUTOFF_CPD`]. Its
//! absolute scale does not matter: the noise constant is calibrated after it.

/// Frequency above which the neural filter passes nothing (c/deg): about the foveal cone
/// Nyquist limit, where the fitted function is already below 0.5 % of its peak.
pub(crate) const NEURAL_CUTOFF_CPD: f64 = 60.0;
/// Overall gain of the Mannos & Sakrison fit.
const GAIN: f64 = 2.6;
/// Constant term of the fit's linear factor.
const OFFSET: f64 = 0.0192;
/// Frequency scale of the fit (deg per cycle).
const SCALE_DEG: f64 = 0.114;
/// Exponent of the fit's high-frequency fall-off.
const EXPONENT: f64 = 1.1;

/// The neural contrast sensitivity (Mannos & Sakrison 1974) at `f_cpd` cycles per degree,
/// 0 above [`NEURAL_CUTOFF_CPD`] and for a negative or non-finite frequency.
///
/// The coordinator switches this to `optics`' shared copy of the same formula at merge.
pub(crate) fn neural_csf(f_cpd: f64) -> f64 {
    if !(0.0..=NEURAL_CUTOFF_CPD).contains(&f_cpd) {
        return 0.0;
    }
    let x = SCALE_DEG * f_cpd;
    GAIN * (OFFSET + x) * (-x.powf(EXPONENT)).exp()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn peaks_near_eight_cycles_per_degree_at_about_one() {
        let (f_peak, a_peak) = (0..=600)
            .map(|i| {
                let f = i as f64 * 0.1;
                (f, neural_csf(f))
            })
            .fold((0.0, 0.0), |best, p| if p.1 > best.1 { p } else { best });
        assert!((7.0..9.0).contains(&f_peak), "peak at {f_peak}");
        assert!((0.95..1.05).contains(&a_peak), "peak value {a_peak}");
        assert!((neural_csf(0.0) - GAIN * OFFSET).abs() < 1e-12);
        assert!(neural_csf(NEURAL_CUTOFF_CPD) < 0.005 * a_peak);
        assert_eq!(neural_csf(60.01), 0.0);
        assert_eq!(neural_csf(-1.0), 0.0);
        assert_eq!(neural_csf(f64::NAN), 0.0);
    }
}
