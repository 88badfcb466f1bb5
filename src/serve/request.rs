//! What the page asks for, in JSON, turned into the command lines of `vsi render`, `vsi chart`,
//! `vsi scene` and `vsi acuity` that would do the same; those are parsed by the CLI's own
//! argument types, so a setting means and is checked exactly as its flag is, and its error
//! names the flag.
//!
//! Two command lines come out of each side of a request: the one the server runs (its
//! uploads under the server's own names) and the one it hands back with the settings, for a
//! user to run on their own files (the uploads under the names they had).

use anyhow::{bail, Result};
use raster::AngularSize;
use serde::{Deserialize, Serialize};
use serde_json::Value;

/// Bundled scenes the page offers, by the name of their file in `scenes/`.
pub const SCENES: &[(&str, &str)] = &[
    ("street", include_str!("../../scenes/street.toml")),
    (
        "night-street",
        include_str!("../../scenes/night-street.toml"),
    ),
    (
        "occluding-bar",
        include_str!("../../scenes/occluding-bar.toml"),
    ),
    (
        "tilted-plane",
        include_str!("../../scenes/tilted-plane.toml"),
    ),
    (
        "chart-6m-near-card",
        include_str!("../../scenes/chart-6m-near-card.toml"),
    ),
];

/// Chart kinds the page offers (`vsi chart --kind`).
pub const CHARTS: &[&str] = &["etdrs", "snellen", "landolt", "tumbling-e"];

/// Longest side of the bundled scenes' pictures and of a photo's preview is divided down to
/// at most this many pixels when the page asks for a preview.
pub const DEFAULT_PREVIEW_PX: usize = 320;
/// Smallest preview side a request may ask for (pixels).
pub const MIN_PREVIEW_PX: usize = 64;

/// A render: one scene seen by one eye, or by two side by side.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RenderRequest {
    /// What is looked at.
    pub scene: SceneRequest,
    /// One side, or two shown side by side.
    pub sides: Vec<SideRequest>,
    /// A preview: the picture shrunk so that its longest side is about this many pixels
    /// (true: [`DEFAULT_PREVIEW_PX`]); absent or false: full size.
    #[serde(default)]
    pub preview: Option<Value>,
    /// How the PNG shows linear light (`--tonemap`).
    #[serde(default)]
    pub tonemap: Option<String>,
    /// Exposure in stops (`--exposure`).
    #[serde(default)]
    pub exposure: Option<f64>,
}

/// The scene of a render.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum SceneRequest {
    /// An eye chart at a distance (`vsi chart`).
    Chart {
        /// etdrs, snellen, landolt or tumbling-e.
        #[serde(default = "default_chart")]
        chart: String,
        /// Distance in metres.
        #[serde(default = "default_chart_distance")]
        distance_m: f64,
        /// Arcmin per pixel.
        #[serde(default)]
        arcmin_per_px: Option<f64>,
        /// Lines as logMAR (`--lines`).
        #[serde(default)]
        lines: Option<String>,
    },
    /// A bundled scene (`vsi scene scenes/NAME.toml`).
    Scene {
        /// Its name, one of [`SCENES`].
        name: String,
    },
    /// An uploaded photo with its uploaded depth, or flat at a distance (`vsi render`).
    Photo {
        /// The image's upload id.
        image: String,
        /// The depth map's upload id.
        #[serde(default)]
        depth: Option<String>,
        /// Or every pixel at this distance (m).
        #[serde(default)]
        distance_m: Option<f64>,
        /// Horizontal field of view (`--fov-deg`).
        #[serde(default)]
        fov_deg: Option<f64>,
        /// Or arcmin per pixel (`--arcmin-per-px`).
        #[serde(default)]
        arcmin_per_px: Option<f64>,
        /// Unit of the depth map's values: m, mm or diopters (`--depth-unit`, default m).
        #[serde(default)]
        depth_unit: Option<String>,
        /// Fill the depth map's holes from the nearest depths (`--fill-holes`).
        #[serde(default)]
        fill_holes: bool,
    },
}

impl SceneRequest {
    /// A photo's depth-reading flags (`--depth-unit`, `--fill-holes`), none for other scenes.
    pub fn depth_flags(&self) -> Vec<String> {
        let mut out = Vec::new();
        if let SceneRequest::Photo {
            depth_unit,
            fill_holes,
            ..
        } = self
        {
            if let Some(u) = depth_unit {
                out.extend(["--depth-unit".to_string(), u.clone()]);
            }
            if *fill_holes {
                out.push("--fill-holes".to_string());
            }
        }
        out
    }
}

fn default_chart() -> String {
    "etdrs".into()
}

fn default_chart_distance() -> f64 {
    6.0
}

/// One side: an eye and how it looks.
#[derive(Debug, Clone, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct SideRequest {
    /// A preset name, or the id of an uploaded eye.
    pub eye: String,
    /// The label above this side when there are two.
    #[serde(default)]
    pub label: Option<String>,
    /// `--pupil-mm` (a number or "auto").
    #[serde(default)]
    pub pupil_mm: Option<Value>,
    /// `--fixate-m` (a number or "inf").
    #[serde(default)]
    pub fixate_m: Option<Value>,
    /// `--accommodation-D`.
    #[serde(default)]
    pub accommodation_d: Option<f64>,
    /// `--age`.
    #[serde(default)]
    pub age: Option<f64>,
    /// `--correct`: none, sphcyl or rx.
    #[serde(default)]
    pub correct: Option<String>,
    /// `--rx "S C x A"`.
    #[serde(default)]
    pub rx: Option<String>,
    /// `--vertex-mm`.
    #[serde(default)]
    pub vertex_mm: Option<f64>,
    /// `--add`.
    #[serde(default)]
    pub add: Option<f64>,
    /// `--luminance` (cd/m2 of a linear 1.0).
    #[serde(default)]
    pub luminance: Option<f64>,
    /// `--straylight` (none, cie, or log10 s).
    #[serde(default)]
    pub straylight: Option<Value>,
    /// `--starburst`.
    #[serde(default)]
    pub starburst: bool,
    /// `--mono`.
    #[serde(default)]
    pub mono: bool,
}

/// A JSON number or word as a flag's text: `4.5` -> "4.5", "auto" -> "auto".
pub fn value_text(field: &str, v: &Value) -> Result<String> {
    match v {
        Value::Number(n) => Ok(n.to_string()),
        Value::String(s) => Ok(s.clone()),
        other => bail!("{field}: give a number or a word, got {other}"),
    }
}

impl SideRequest {
    /// This side's flags, as `vsi render` spells them (the eye itself not included).
    pub fn flags(&self) -> Result<Vec<String>> {
        let mut out: Vec<String> = Vec::new();
        let mut push = |flag: &str, v: String| {
            out.push(flag.to_string());
            out.push(v);
        };
        if let Some(v) = &self.pupil_mm {
            push("--pupil-mm", value_text("pupil_mm", v)?);
        }
        if let Some(v) = &self.fixate_m {
            push("--fixate-m", value_text("fixate_m", v)?);
        }
        if let Some(v) = self.accommodation_d {
            push("--accommodation-D", v.to_string());
        }
        if let Some(v) = self.age {
            push("--age", v.to_string());
        }
        if let Some(v) = &self.correct {
            push("--correct", v.clone());
        }
        if let Some(v) = &self.rx {
            push("--rx", v.clone());
        }
        if let Some(v) = self.vertex_mm {
            push("--vertex-mm", v.to_string());
        }
        if let Some(v) = self.add {
            push("--add", v.to_string());
        }
        if let Some(v) = self.luminance {
            push("--luminance", v.to_string());
        }
        if let Some(v) = &self.straylight {
            push("--straylight", value_text("straylight", v)?);
        }
        if self.starburst {
            out.push("--starburst".into());
        }
        if self.mono {
            out.push("--mono".into());
        }
        Ok(out)
    }

    /// The flags `vsi acuity` shares with a render: pupil, age and correction.
    pub fn acuity_flags(&self) -> Result<Vec<String>> {
        let mut out = Vec::new();
        if let Some(v) = &self.pupil_mm {
            let text = value_text("pupil_mm", v)?;
            // The picture's light sets an auto pupil; the acuity is given at the measured one.
            if !text.eq_ignore_ascii_case("auto") {
                out.extend(["--pupil-mm".to_string(), text]);
            }
        }
        if let Some(v) = self.age {
            out.extend(["--age".to_string(), v.to_string()]);
        }
        for (flag, v) in [("--correct", &self.correct), ("--rx", &self.rx)] {
            if let Some(v) = v {
                out.extend([flag.to_string(), v.clone()]);
            }
        }
        for (flag, v) in [("--vertex-mm", self.vertex_mm), ("--add", self.add)] {
            if let Some(v) = v {
                out.extend([flag.to_string(), v.to_string()]);
            }
        }
        Ok(out)
    }
}

impl RenderRequest {
    /// The display flags of the picture.
    pub fn display_flags(&self) -> Vec<String> {
        let mut out = Vec::new();
        if let Some(t) = &self.tonemap {
            out.extend(["--tonemap".to_string(), t.clone()]);
        }
        if let Some(e) = self.exposure {
            out.extend(["--exposure".to_string(), e.to_string()]);
        }
        out
    }

    /// The preview's longest side, or `None` for full size.
    pub fn preview_px(&self) -> Result<Option<usize>> {
        match &self.preview {
            None | Some(Value::Null) | Some(Value::Bool(false)) => Ok(None),
            Some(Value::Bool(true)) => Ok(Some(DEFAULT_PREVIEW_PX)),
            Some(Value::Number(n)) => match n.as_u64() {
                Some(px) if px as usize >= MIN_PREVIEW_PX => Ok(Some(px as usize)),
                _ => bail!(
                    "preview: give true or a side of at least {MIN_PREVIEW_PX} pixels, got {n}"
                ),
            },
            Some(other) => bail!("preview: give true, false or a side in pixels, got {other}"),
        }
    }

    /// Checks what JSON cannot: one or two sides, a known chart or scene.
    pub fn check(&self) -> Result<()> {
        if !(1..=2).contains(&self.sides.len()) {
            bail!("sides: give one side or two, got {}", self.sides.len());
        }
        match &self.scene {
            SceneRequest::Chart { chart, .. } if !CHARTS.contains(&chart.as_str()) => {
                bail!("scene.chart {chart:?}: give one of {}", CHARTS.join(", "))
            }
            SceneRequest::Scene { name } if scene_toml(name).is_none() => {
                let names: Vec<&str> = SCENES.iter().map(|s| s.0).collect();
                bail!("scene.name {name:?}: give one of {}", names.join(", "))
            }
            SceneRequest::Photo {
                depth, distance_m, ..
            } if depth.is_some() == distance_m.is_some() => {
                bail!("scene: a photo needs its depth (an uploaded depth map) or distance_m, one of them")
            }
            SceneRequest::Photo {
                fov_deg,
                arcmin_per_px,
                ..
            } => {
                // The scene's angular size serves every side, so its error names the scene's
                // field (the command line's own check would name the first side and a flag).
                let given = [
                    fov_deg.map(AngularSize::FovDeg),
                    arcmin_per_px.map(AngularSize::ArcminPerPx),
                ];
                for size in given.into_iter().flatten() {
                    if let Err(e) = size.check() {
                        bail!("scene.{} {}: {}", e.field, e.value, e.expected);
                    }
                }
                Ok(())
            }
            _ => Ok(()),
        }
    }
}

/// The bundled scene `name`'s TOML.
pub fn scene_toml(name: &str) -> Option<&'static str> {
    SCENES.iter().find(|s| s.0 == name).map(|s| s.1)
}

/// Quotes `arg` for a POSIX shell where it needs it.
pub fn shell_word(arg: &str) -> String {
    let plain = !arg.is_empty()
        && arg
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || "-_./:=,+@%".contains(c));
    if plain {
        arg.to_string()
    } else {
        format!("'{}'", arg.replace('\'', r"'\''"))
    }
}

/// A command line as one line a user can paste.
pub fn shell_line(args: &[String]) -> String {
    args.iter()
        .map(|a| shell_word(a))
        .collect::<Vec<_>>()
        .join(" ")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_side_spells_the_flags_of_vsi_render() {
        let side: SideRequest = serde_json::from_value(serde_json::json!({
            "eye": "keratoconus", "pupil_mm": 4, "fixate_m": "inf", "correct": "rx",
            "rx": "-2 -1 x 30", "starburst": true
        }))
        .unwrap();
        assert_eq!(
            side.flags().unwrap(),
            [
                "--pupil-mm",
                "4",
                "--fixate-m",
                "inf",
                "--correct",
                "rx",
                "--rx",
                "-2 -1 x 30",
                "--starburst"
            ]
        );
        assert_eq!(
            shell_line(&side.flags().unwrap()),
            "--pupil-mm 4 --fixate-m inf --correct rx --rx '-2 -1 x 30' --starburst"
        );
    }

    #[test]
    fn unknown_fields_and_scenes_are_refused_by_name() {
        let e = serde_json::from_value::<SideRequest>(serde_json::json!({"eye": "x", "pupil": 3}))
            .unwrap_err()
            .to_string();
        assert!(e.contains("pupil"), "{e}");
        let r: RenderRequest = serde_json::from_value(serde_json::json!({
            "scene": {"kind": "scene", "name": "moon"}, "sides": [{"eye": "normal"}]
        }))
        .unwrap();
        let e = r.check().unwrap_err().to_string();
        assert!(e.contains("\"moon\"") && e.contains("night-street"), "{e}");
    }
}
