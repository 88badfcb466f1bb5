//! What `vsi render` used, for the sidecar `OUT.json`, the PNG's text and the summary line.

use std::path::Path;

use render::adapting::AdaptedPupil;
use render::{Simulation, Simulator};

/// One wavelength channel: its wavelength and its focus shift from the measurement's.
#[derive(Debug, serde::Serialize)]
pub struct ChannelReport {
    /// Wavelength (nm).
    pub wavelength_nm: f64,
    /// Chromatic refraction change from the measurement wavelength (D, negative = myopic).
    pub focus_shift_d: f64,
}

/// What one eye's render used.
#[derive(Debug, serde::Serialize)]
pub struct EyeReport {
    pub eye: String,
    /// "OD", "OS", or absent when not known.
    pub side: Option<&'static str>,
    /// Where the eye came from (the file's `source`, and any mirroring on reading).
    pub eye_source: Option<String>,
    pub label: String,
    pub pupil_mm: f64,
    pub measured_pupil_mm: f64,
    pub measured_wavelength_nm: f64,
    pub accommodation_d: f64,
    pub accommodation_from: String,
    /// "rgb" or "mono".
    pub colour: &'static str,
    pub channels: Vec<ChannelReport>,
    pub method: String,
    pub method_requested: String,
    pub plane_spacing_d: f64,
    pub planes_d: Vec<f64>,
    pub psf_sizes_px: Vec<usize>,
    pub psf_energy_lost: f64,
    pub reduced_layers: usize,
    pub exact: bool,
    pub edge_matting: bool,
    pub psfs_computed: usize,
    /// The straylight added, in words (absent: none).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub straylight: Option<String>,
    /// The light the straylight takes from the wavefront PSF (0 without).
    pub scattered_fraction: f64,
    /// Starburst streaks added.
    pub starburst: bool,
    /// The correction applied (`--correct`): method, power at the cornea, lens.
    pub correction: serde_json::Value,
    /// The correction in words for the summary (absent: uncorrected).
    #[serde(skip)]
    pub correction_text: Option<String>,
    /// How the picture's light set the pupil (`--pupil-mm auto` only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub pupil_from_light: Option<serde_json::Value>,
    pub seconds_psf: f64,
    pub seconds_render: f64,
}

impl EyeReport {
    /// The report of `sim`'s render `r`, labelled `label`.
    pub fn new(
        sim: &Simulator,
        r: &Simulation,
        label: &str,
        adapted: Option<&AdaptedPupil>,
    ) -> EyeReport {
        let o = sim.optics();
        EyeReport {
            eye: o.eye.clone(),
            side: sim.eye().side.map(|s| match s {
                optics::Side::OD => "OD",
                optics::Side::OS => "OS",
            }),
            eye_source: sim.eye().source.clone(),
            label: label.to_string(),
            pupil_mm: o.pupil_mm,
            measured_pupil_mm: o.measured_pupil_mm,
            measured_wavelength_nm: o.measured_wavelength_nm,
            accommodation_d: o.accommodation_d,
            accommodation_from: o.accommodation_from.clone(),
            colour: if o.channels.len() == 3 { "rgb" } else { "mono" },
            channels: o
                .channels
                .iter()
                .map(|c| ChannelReport {
                    wavelength_nm: c.wavelength_nm,
                    focus_shift_d: c.focus_shift_d,
                })
                .collect(),
            method: r.method_summary(),
            method_requested: format!("{:?}", o.method).to_lowercase(),
            plane_spacing_d: o.spacing_d,
            planes_d: r.planes_d.clone(),
            psf_sizes_px: r.psf_sizes.clone(),
            psf_energy_lost: r.psf_energy_lost,
            reduced_layers: r.reduced_layers,
            exact: o.exact,
            edge_matting: o.edge_matting,
            psfs_computed: r.psfs_computed,
            straylight: o.straylight.as_ref().map(|s| s.describe()),
            scattered_fraction: o.scattered_fraction,
            starburst: o.starburst,
            correction: super::correct_args::json(&o.correction),
            correction_text: super::correct_args::summary(&o.correction),
            pupil_from_light: adapted.map(super::light::pupil_json),
            seconds_psf: r.seconds_psf,
            seconds_render: r.seconds_layers,
        }
    }

    /// One clause: `keratoconus (5.00 mm, colour 611/549/464 nm, relaxed; 23 planes, wave)`.
    fn clause(&self) -> String {
        let nm: Vec<String> = self
            .channels
            .iter()
            .map(|c| format!("{:.0}", c.wavelength_nm))
            .collect();
        let colour = if self.channels.len() == 3 {
            format!("colour {} nm", nm.join("/"))
        } else {
            format!("mono {} nm", nm.join(""))
        };
        let focus = if self.accommodation_d == 0.0 {
            "relaxed".to_string()
        } else {
            format!("accommodating {:.2} D", self.accommodation_d)
        };
        let corrected = self
            .correction_text
            .as_ref()
            .map_or(String::new(), |t| format!(", {t}"));
        format!(
            "{} ({:.2} mm pupil, {colour}, {focus}{corrected}; {} planes, {} PSFs)",
            self.eye,
            self.pupil_mm,
            self.planes_d.len(),
            self.method
        )
    }
}

/// The sidecar.
#[derive(Debug, serde::Serialize)]
pub struct Report {
    pub vsi_version: &'static str,
    pub image: String,
    pub depth: String,
    pub width: usize,
    pub height: usize,
    pub arcmin_per_px: f64,
    pub fov_deg: f64,
    /// What a linear 1.0 of the picture means (cd/m^2).
    pub luminance_cd_m2: f64,
    /// How the PNG shows linear light (`--tonemap`, `--exposure`); `null` for EXR and NPY,
    /// which are linear.
    pub display: Option<vsi_io::tonemap::DisplayMap>,
    pub eyes: Vec<EyeReport>,
    /// Seconds spent reading and decoding the picture.
    pub seconds_read_image: f64,
    /// Seconds spent reading the depth map and turning it into diopters (or making a flat
    /// one).
    pub seconds_read_depth: f64,
    /// Seconds spent encoding the output picture; absent from the copy of these settings
    /// inside a PNG, which is made before the encoding.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub seconds_encode: Option<f64>,
}

impl Report {
    /// The line `vsi render` prints on success.
    pub fn summary(&self, output: &Path) -> String {
        let eyes: Vec<String> = self.eyes.iter().map(EyeReport::clause).collect();
        let seconds: f64 = self
            .eyes
            .iter()
            .map(|e| e.seconds_psf + e.seconds_render)
            .sum();
        format!(
            "render: {} ({} x {} px, {:.3} arcmin/px, {:.1} deg wide) seen by {}, {seconds:.1} s -> {}",
            self.image,
            self.width,
            self.height,
            self.arcmin_per_px,
            self.fov_deg,
            eyes.join(" beside "),
            output.display()
        )
    }
}
