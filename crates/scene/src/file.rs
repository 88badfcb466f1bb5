//! The scene file (TOML) and its resolution into a [`Scene`].
//!
//! ```toml
//! [view]
//! fov_deg = 12.0              # horizontal field of view, degrees (default 20)
//! width = 480                 # pixels (default 640)
//! height = 320                # pixels (default 480)
//! background = [1, 1, 1]      # linear RGB where nothing is hit (default black)
//! # background_cd_m2 = 0.01   # or its luminance: background then gives only the chromaticity
//! supersample = 4             # colour samples per pixel per axis (default 4)
//!
//! [[object]]
//! name = "chart"
//! shape = "rect"              # "rect" (default), "disc" or "plane" (unbounded)
//! distance_m = 6.0            # short for center_m = [0, 0, 6]
//! # center_m = [0.0, 0.0, 6.0]  x to the subject's right, y up, z ahead; metres
//! size_m = [1.2, 1.0]         # width, height; a chart texture gives its own size when left out
//! # size_m = 0.4              a disc's diameter
//! yaw_deg = 0.0               # turn about the vertical axis, positive: right edge away
//! pitch_deg = 0.0             # tilt about the horizontal axis, positive: top edge away
//! color = [0.8, 0.2, 0.2]     # solid colour when there is no texture (default white)
//! texture = { type = "chart", kind = "etdrs", lines = "1.0:0.0", seed = 1 }
//! # { type = "checker", size_m = 0.05, colors = [[1,1,1],[0,0,0]] }
//! # { type = "noise", scale_m = 0.1, seed = 3, octaves = 3, colors = [[0.2,0.2,0.2],[0.6,0.6,0.6]] }
//! # { type = "image", path = "photo.png" }        relative to the scene file
//! # luminance_cd_m2 = 20000.0  the surface's luminance: color or texture then gives only the
//! #                            chromaticity and pattern
//! ```
//!
//! Chart letters have their true angular size as seen from `distance_m` of the texture (default:
//! the object's own distance from the eye, `Z` of its centre). Colours are linear RGB, each
//! component at least 0, relative to the white (linear 1.0 is a surface of the white
//! luminance the scene is resolved with).
//!
//! With `luminance_cd_m2` the colours are scaled so that the brightest colour the texture
//! shows (a solid colour itself; the brighter of two; a chart's paper or ink; an image's
//! brightest texel) has Rec.709 luminance `luminance_cd_m2`, then divided by the white: the
//! file says how bright the lamp is, the white only how the display shows it.

use crate::geometry::{Shape, Surface, View};
use crate::luminance;
use crate::texture::{Rgb, Texture};
use crate::{Object, Scene};
use serde::Deserialize;
use std::path::Path;
use textures::RawTexture;
use vsi_io::eye_file::toml_message;

mod textures;

/// Largest output side in pixels.
pub const MAX_SIDE_PX: usize = 8192;
/// Largest supersampling factor per axis.
pub const MAX_SUPERSAMPLE: usize = 16;
const DEFAULT_FOV_DEG: f64 = 20.0;
const DEFAULT_WIDTH: usize = 640;
const DEFAULT_HEIGHT: usize = 480;
const DEFAULT_SUPERSAMPLE: usize = 4;
/// Largest field of view; a pinhole image cannot reach 180 degrees.
const MAX_FOV_DEG: f64 = 150.0;

/// A scene file that cannot be used: which file, which field, what is wrong.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{file}: {field}: {message}")]
pub struct SceneError {
    /// The scene file.
    pub file: String,
    /// The field (`object[2] "bar".size_m`), or the line for syntax errors.
    pub field: String,
    /// What is wrong, with the value.
    pub message: String,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawScene {
    view: Option<RawView>,
    #[serde(default, rename = "object")]
    objects: Vec<RawObject>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawView {
    fov_deg: Option<f64>,
    width: Option<i64>,
    height: Option<i64>,
    background: Option<[f64; 3]>,
    background_cd_m2: Option<f64>,
    supersample: Option<i64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawObject {
    name: Option<String>,
    shape: Option<String>,
    center_m: Option<[f64; 3]>,
    distance_m: Option<f64>,
    size_m: Option<RawSize>,
    yaw_deg: Option<f64>,
    pitch_deg: Option<f64>,
    color: Option<[f64; 3]>,
    texture: Option<RawTexture>,
    luminance_cd_m2: Option<f64>,
}

/// `size_m`: one number for a disc's diameter, or `[width, height]`.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(
    untagged,
    expecting = "a number of metres (a disc's diameter) or [width, height] in metres"
)]
enum RawSize {
    Diameter(f64),
    Sides([f64; 2]),
}

/// What `shape` asks for.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Kind {
    Rect,
    Disc,
    Plane,
}

/// Reads and resolves a scene file; texture paths are relative to its folder. Luminances in
/// cd/m2 become linear values relative to `white_cd_m2`, what linear 1.0 stands for
/// ([`crate::DEFAULT_WHITE_CD_M2`] for the display white).
pub fn load(path: &Path, white_cd_m2: f64) -> Result<Scene, SceneError> {
    let file = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| SceneError {
        file: file.clone(),
        field: "(file)".into(),
        message: format!("cannot read: {e}"),
    })?;
    let name = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "scene".into());
    let base = path.parent().map(Path::to_path_buf).unwrap_or_default();
    parse(&text, &file, &name, &base, white_cd_m2)
}

/// Parses and resolves scene text. `file` names it in errors, `name` becomes the scene's name,
/// `base` is the folder that image paths are relative to and `white_cd_m2` the luminance that
/// linear 1.0 stands for (as in [`load`]).
pub fn parse(
    text: &str,
    file: &str,
    name: &str,
    base: &Path,
    white_cd_m2: f64,
) -> Result<Scene, SceneError> {
    let white_cd_m2 = luminance::check_white(white_cd_m2).map_err(|message| SceneError {
        file: file.into(),
        field: "(white luminance)".into(),
        message,
    })?;
    let raw: RawScene = toml::from_str(text).map_err(|e| {
        // `get`, not indexing: a span that does not fall on a character boundary must not
        // panic, only lose its line number.
        let line = e
            .span()
            .and_then(|s| text.get(..s.start.min(text.len())))
            .map(|before| before.matches('\n').count() + 1)
            .map_or_else(|| "(syntax)".to_string(), |l| format!("line {l}"));
        SceneError {
            file: file.into(),
            field: line,
            message: toml_message(&e, text),
        }
    })?;
    let r = Resolver {
        file,
        base,
        white_cd_m2,
    };
    let v = raw.view.unwrap_or_default();
    let fov_deg = v.fov_deg.unwrap_or(DEFAULT_FOV_DEG);
    if !(fov_deg.is_finite() && fov_deg > 0.0 && fov_deg <= MAX_FOV_DEG) {
        return Err(r.err(
            "view.fov_deg",
            format!("must be between 0 and {MAX_FOV_DEG} degrees, got {fov_deg}"),
        ));
    }
    let width = r.count("view.width", v.width, DEFAULT_WIDTH, MAX_SIDE_PX)?;
    let height = r.count("view.height", v.height, DEFAULT_HEIGHT, MAX_SIDE_PX)?;
    let supersample = r.count(
        "view.supersample",
        v.supersample,
        DEFAULT_SUPERSAMPLE,
        MAX_SUPERSAMPLE,
    )?;
    let background = match v.background_cd_m2 {
        None => r.color("view.background", v.background.unwrap_or([0.0; 3]))?,
        // A night sky is given by its luminance; its colour, white unless said, is the tint.
        Some(l) => {
            let tint = r.color("view.background", v.background.unwrap_or([1.0; 3]))?;
            let k = r.to_linear("view.background_cd_m2", l, Texture::Solid(tint).peak())?;
            tint.map(|c| c * k)
        }
    };
    let view = View {
        width,
        height,
        fov_deg,
    };
    if raw.objects.is_empty() {
        return Err(r.err("object", "a scene needs at least one [[object]]".into()));
    }
    let objects = raw
        .objects
        .into_iter()
        .enumerate()
        .map(|(i, o)| r.object(i, o, &view))
        .collect::<Result<Vec<_>, _>>()?;
    Ok(Scene {
        name: name.into(),
        view,
        supersample,
        background,
        white_cd_m2,
        objects,
    })
}

struct Resolver<'a> {
    file: &'a str,
    base: &'a Path,
    white_cd_m2: f64,
}

impl Resolver<'_> {
    fn err(&self, field: &str, message: String) -> SceneError {
        SceneError {
            file: self.file.into(),
            field: field.into(),
            message,
        }
    }

    fn count(
        &self,
        field: &str,
        value: Option<i64>,
        default: usize,
        max: usize,
    ) -> Result<usize, SceneError> {
        match value {
            None => Ok(default),
            Some(n) if n >= 1 && n as u64 <= max as u64 => Ok(n as usize),
            Some(n) => Err(self.err(
                field,
                format!("must be a whole number from 1 to {max}, got {n}"),
            )),
        }
    }

    fn color(&self, field: &str, c: [f64; 3]) -> Result<Rgb, SceneError> {
        if c.iter().any(|v| !(v.is_finite() && *v >= 0.0)) {
            return Err(self.err(
                field,
                format!("must be three linear RGB values >= 0, got {c:?}"),
            ));
        }
        Ok([c[0] as f32, c[1] as f32, c[2] as f32])
    }

    /// The factor that gives colours whose [`Texture::peak`] is `peak` the luminance `cd_m2`
    /// (the file's value at `field`) at their brightest, in linear values relative to the white.
    fn to_linear(&self, field: &str, cd_m2: f64, peak: (f64, f64)) -> Result<f32, SceneError> {
        let cd_m2 = luminance::check_cd_m2(cd_m2).map_err(|m| self.err(field, m))?;
        luminance::scale_to(cd_m2, self.white_cd_m2, peak.0, peak.1).map_err(|m| self.err(field, m))
    }

    fn positive(&self, field: &str, v: f64, unit: &str) -> Result<f64, SceneError> {
        if v.is_finite() && v > 0.0 {
            Ok(v)
        } else {
            Err(self.err(
                field,
                format!("must be a positive number of {unit}, got {v}"),
            ))
        }
    }

    fn object(&self, i: usize, o: RawObject, view: &View) -> Result<Object, SceneError> {
        let name = o
            .name
            .clone()
            .unwrap_or_else(|| format!("object {}", i + 1));
        let at = |f: &str| format!("object[{i}] {name:?}.{f}");
        let center_m = match (o.center_m, o.distance_m) {
            (Some(_), Some(_)) => {
                return Err(self.err(
                    &at("distance_m"),
                    "give center_m or distance_m, not both".into(),
                ))
            }
            (Some(c), None) => {
                if c.iter().any(|v| !v.is_finite()) {
                    return Err(self.err(
                        &at("center_m"),
                        format!("must be three finite numbers, got {c:?}"),
                    ));
                }
                c
            }
            (None, Some(d)) => [0.0, 0.0, self.positive(&at("distance_m"), d, "metres")?],
            (None, None) => {
                return Err(self.err(
                    &at("distance_m"),
                    "missing: give distance_m or center_m".into(),
                ))
            }
        };
        let angle = |f: &str, v: Option<f64>| -> Result<f64, SceneError> {
            let v = v.unwrap_or(0.0);
            if v.is_finite() && v.abs() < 90.0 + 1e-9 {
                Ok(v)
            } else {
                Err(self.err(
                    &at(f),
                    format!("must be between -90 and 90 degrees, got {v}"),
                ))
            }
        };
        let yaw = angle("yaw_deg", o.yaw_deg)?;
        let pitch = angle("pitch_deg", o.pitch_deg)?;
        let kind = match o.shape.as_deref() {
            None | Some("rect") => Kind::Rect,
            Some("disc") => Kind::Disc,
            Some("plane") => Kind::Plane,
            Some(other) => {
                return Err(self.err(
                    &at("shape"),
                    format!("must be \"rect\", \"disc\" or \"plane\", got {other:?}"),
                ))
            }
        };
        let size = match (o.size_m, kind) {
            (None, _) => None,
            (Some(RawSize::Diameter(d)), Kind::Disc) => {
                let d = self.positive(&at("size_m"), d, "metres")?;
                Some([d, d])
            }
            (Some(RawSize::Sides(s)), Kind::Disc) => {
                return Err(self.err(
                    &at("size_m"),
                    format!("a disc takes its diameter, one number of metres, got {s:?}"),
                ))
            }
            (Some(RawSize::Diameter(d)), _) => {
                return Err(self.err(
                    &at("size_m"),
                    format!("must be [width, height] in metres (a number is a disc's), got {d}"),
                ))
            }
            (Some(RawSize::Sides(s)), _) => {
                for (k, v) in s.iter().enumerate() {
                    self.positive(&at(&format!("size_m[{k}]")), *v, "metres")?;
                }
                Some(s)
            }
        };
        let z = center_m[2].abs().max(f64::MIN_POSITIVE);
        let (texture, natural) = match o.texture {
            None => (
                Texture::Solid(self.color(&at("color"), o.color.unwrap_or([1.0; 3]))?),
                None,
            ),
            Some(t) => {
                if o.color.is_some() {
                    return Err(self.err(&at("color"), "give color or texture, not both".into()));
                }
                self.texture(&at, t, size, z, view)?
            }
        };
        let extent_m = match (size, natural, kind) {
            (Some(s), _, _) => s,
            (None, _, Kind::Disc) => {
                return Err(self.err(
                    &at("size_m"),
                    "missing: a disc needs its diameter in metres".into(),
                ))
            }
            (None, Some(n), _) => n,
            (None, None, Kind::Plane) => [1.0, 1.0],
            (None, None, _) => {
                return Err(self.err(
                    &at("size_m"),
                    "missing: a rect needs [width, height] in metres".into(),
                ))
            }
        };
        let shape = match kind {
            Kind::Plane => Shape::Plane,
            Kind::Disc => Shape::Disc {
                diameter_m: extent_m[0],
            },
            Kind::Rect => Shape::Rect {
                width_m: extent_m[0],
                height_m: extent_m[1],
            },
        };
        let texture = match o.luminance_cd_m2 {
            Some(l) => texture.scaled(self.to_linear(&at("luminance_cd_m2"), l, texture.peak())?),
            None => texture,
        };
        Ok(Object {
            name,
            surface: Surface::new(center_m, yaw, pitch, shape),
            texture,
            luminance_cd_m2: o.luminance_cd_m2,
            extent_m,
        })
    }
}
