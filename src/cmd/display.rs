//! `--tonemap` and `--exposure`: how a command that writes pictures shows linear light above
//! the display's white (or too dark to see) in PNG, MP4 and APNG output, one spelling for
//! every command (`vsi_io::tonemap` has the formulas). EXR and NPY stay linear: the flags are
//! refused with such an output, as `--bit-depth` is, rather than silently doing nothing.

use anyhow::{anyhow, bail, Result};
use clap::{Args, ValueEnum};
use vsi_io::image_file::OutputKind;
use vsi_io::tonemap::{DisplayMap, Tonemap, MAX_EXPOSURE_EV};
use vsi_io::video::VideoOutput;

/// The `--tonemap` curves.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum TonemapArg {
    /// Clip at white: min(x, 1).
    Clip,
    /// The photographic exposure curve 1 - exp(-x).
    Exposure,
    /// Hable's filmic curve, white at 11.2 x the display's white.
    Filmic,
}

impl From<TonemapArg> for Tonemap {
    fn from(t: TonemapArg) -> Tonemap {
        match t {
            TonemapArg::Clip => Tonemap::Clip,
            TonemapArg::Exposure => Tonemap::Exposure,
            TonemapArg::Filmic => Tonemap::Filmic,
        }
    }
}

/// How PNG, MP4 and APNG output shows linear light (a value of 1 is the display's white).
#[derive(Debug, Clone, Default, Args)]
pub struct DisplayArgs {
    /// How light above the display's white is shown in PNG, MP4 and APNG output, after
    /// --exposure [default: clip]: clip at white, the exposure curve 1 - exp(-x), or Hable's
    /// filmic curve (white at 11.2), per channel. EXR and NPY output stays linear (refused
    /// there).
    #[arg(long, value_enum, value_name = "CURVE")]
    pub tonemap: Option<TonemapArg>,
    /// Exposure in stops for PNG, MP4 and APNG output, -40 to 40 [default: 0]: linear light
    /// is multiplied by 2^EV before --tonemap (+13 brings a night scene at 1e-4 to white). EXR
    /// and NPY output stays linear (refused there).
    #[arg(long, value_name = "EV", allow_negative_numbers = true)]
    pub exposure: Option<f64>,
}

impl DisplayArgs {
    /// The map these flags give, checked: the exposure finite and within its bound.
    pub fn map(&self) -> Result<DisplayMap> {
        let ev = self.exposure.unwrap_or(0.0);
        let tonemap = self.tonemap.map_or(Tonemap::Clip, Into::into);
        DisplayMap::new(tonemap, ev).map_err(|_| {
            anyhow!("--exposure {ev}: must be a number of stops from -{MAX_EXPOSURE_EV} to {MAX_EXPOSURE_EV}")
        })
    }

    /// Whether either flag was given.
    fn given(&self) -> bool {
        self.tonemap.is_some() || self.exposure.is_some()
    }

    /// The map for a picture written to `output` of `kind`: refused with the flags for an EXR
    /// or NPY file, which is written linear (`None` then).
    pub fn for_picture(
        &self,
        output: &std::path::Path,
        kind: OutputKind,
    ) -> Result<Option<DisplayMap>> {
        let map = self.map()?;
        if kind == OutputKind::Png {
            return Ok(Some(map));
        }
        if self.given() {
            bail!(
                "{}: --tonemap and --exposure are for PNG output; EXR and NPY are written as linear float",
                output.display()
            );
        }
        Ok(None)
    }

    /// The map for the frames of `output`: refused with the flags for an EXR or NPY frame
    /// sequence, which is written linear (`None` then).
    pub fn for_video(&self, output: &VideoOutput) -> Result<Option<DisplayMap>> {
        let map = self.map()?;
        match output {
            VideoOutput::Sequence { kind, .. } if *kind != OutputKind::Png => {
                if self.given() {
                    bail!(
                        "{}: --tonemap and --exposure are for MP4, APNG and PNG frames; EXR and NPY frames are written as linear float",
                        output.name().display()
                    );
                }
                Ok(None)
            }
            _ => Ok(Some(map)),
        }
    }
}

/// A sidecar's record of the map: `{"tonemap": ..., "exposure_ev": ...}`, or `null` for a
/// linear output, which has none.
pub fn record(map: Option<DisplayMap>) -> serde_json::Value {
    map.map_or(serde_json::Value::Null, |m| {
        serde_json::to_value(m).unwrap_or(serde_json::Value::Null)
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    fn args(tonemap: Option<TonemapArg>, exposure: Option<f64>) -> DisplayArgs {
        DisplayArgs { tonemap, exposure }
    }

    #[test]
    fn exposures_that_are_not_stops_are_refused_naming_the_flag_and_value() {
        for bad in [f64::NAN, 1e9, -41.0, f64::INFINITY] {
            let err = args(None, Some(bad)).map().unwrap_err().to_string();
            assert!(err.starts_with(&format!("--exposure {bad}:")), "{err}");
        }
        let m = args(Some(TonemapArg::Filmic), Some(-2.0)).map().unwrap();
        assert_eq!((m.tonemap, m.exposure_ev), (Tonemap::Filmic, -2.0));
        assert!(args(None, None).map().unwrap().is_default());
    }

    #[test]
    fn linear_outputs_take_no_map_and_refuse_the_flags() {
        let exr = Path::new("a.exr");
        assert_eq!(
            args(None, None).for_picture(exr, OutputKind::Exr).unwrap(),
            None
        );
        let err = args(None, Some(1.0))
            .for_picture(exr, OutputKind::Exr)
            .unwrap_err()
            .to_string();
        assert!(err.contains("a.exr") && err.contains("linear"), "{err}");
        let png = args(Some(TonemapArg::Exposure), None)
            .for_picture(Path::new("a.png"), OutputKind::Png)
            .unwrap();
        assert_eq!(png.map(|m| m.tonemap), Some(Tonemap::Exposure));
        let npy_frames = VideoOutput::parse("f/%d.npy", false).unwrap();
        assert!(args(Some(TonemapArg::Clip), None)
            .for_video(&npy_frames)
            .is_err());
        assert_eq!(args(None, None).for_video(&npy_frames).unwrap(), None);
        let mp4 = VideoOutput::parse("a.mp4", false).unwrap();
        assert!(args(None, Some(3.0)).for_video(&mp4).unwrap().is_some());
        assert_eq!(record(None), serde_json::Value::Null);
    }
}
