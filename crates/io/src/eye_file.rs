//! Eye files: JSON and TOML readers, a JSON writer, and preset lookup (CSV files are read
//! by [`crate::eye_csv`]).
//!
//! An eye file (JSON or TOML) holds
//! - `pupil_diameter_mm` (0.5 to 10) and `wavelength_nm` (380 to 1100), required (the
//!   ranges of [`optics::limits`]);
//! - `zernike_um`, required: an array `[c0, c1, ...]` or an object keyed by the index,
//!   `{"4": 1.2}`;
//! - `ordering`, optional: `"ansi"` (default; arrays start at j = 0, piston), `"noll"`,
//!   `"fringe"` or `"malacara"` (arrays start at j = 1, piston; keys are indices of that
//!   ordering). Fringe and Malacara coefficients are converted with their own normalisation
//!   and angle convention (see [`optics::ordering`]), so everything downstream sees ANSI
//!   unit-RMS terms;
//! - `units`, optional: `"um"` (default) or `"waves"` (at `wavelength_nm`);
//! - `eye` (`"OD"` or `"OS"`), `name`, `source` and `notes` (strings), optional.
//!
//! Any other field is refused, so that a misspelt key is not silently ignored. Every error
//! names the file, the field and the value.

use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};

use optics::limits::{check_measured, Quantity};
use optics::presets::{self, PRESETS};
use optics::zernike::{Ordering, MAX_RADIAL_ORDER};
use optics::{Eye, Side, Wavefront};

use crate::atomic::{write_atomic, WriteError};
pub use crate::eye_csv::{parse_eye_csv, read_eye_csv, CsvEyeParams};
use crate::suggest::nearest;
use crate::zernike_terms::{collect, first_index, index_term, Term};
pub use crate::zernike_terms::{parse_ordering, Units};

/// Fields an eye file may hold.
const FIELDS: &[&str] = &[
    "pupil_diameter_mm",
    "wavelength_nm",
    "zernike_um",
    "ordering",
    "units",
    "eye",
    "name",
    "source",
    "notes",
];

/// An eye that cannot be read, found or written.
#[derive(Debug, thiserror::Error)]
pub enum EyeFileError {
    /// The file cannot be opened or read.
    #[error("{}: cannot read: {source}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// The file is not valid JSON or TOML.
    #[error("{}: not valid {format}: {message}", path.display())]
    Syntax {
        /// The file.
        path: PathBuf,
        /// "JSON" or "TOML".
        format: &'static str,
        /// The parser's message (with line and column).
        message: String,
    },
    /// A field is missing, of the wrong type, or out of range.
    #[error("{}: field `{field}`: {problem}", path.display())]
    Field {
        /// The file.
        path: PathBuf,
        /// The field, e.g. `pupil_diameter_mm` or `zernike_um.4`.
        field: String,
        /// What is wrong, quoting the value.
        problem: String,
    },
    /// A CSV line that cannot be used.
    #[error("{}: line {line}, column `{column}`: {problem}", path.display())]
    Csv {
        /// The file.
        path: PathBuf,
        /// 1-based line number.
        line: usize,
        /// Column name.
        column: String,
        /// What is wrong, quoting the value.
        problem: String,
    },
    /// A CSV file without any data rows.
    #[error("{}: no data rows", path.display())]
    EmptyCsv {
        /// The file.
        path: PathBuf,
    },
    /// A file larger than a reader accepts.
    #[error("{}: {what}", path.display())]
    TooLarge {
        /// The file.
        path: PathBuf,
        /// What is too large, with the limit.
        what: String,
    },
    /// A CSV eye file was given where no pupil and wavelength are known.
    #[error("{}: a CSV eye file needs the pupil diameter and wavelength given with it", path.display())]
    CsvNeedsPupil {
        /// The file.
        path: PathBuf,
    },
    /// A file whose extension is not .json, .toml or .csv.
    #[error("{}: unknown eye file type (expected .json, .toml or .csv)", path.display())]
    UnknownFormat {
        /// The file.
        path: PathBuf,
    },
    /// A path that does not exist.
    #[error("{}: no such eye file (and not a preset name; presets: {})", path.display(), preset_list())]
    NotFound {
        /// The path.
        path: PathBuf,
    },
    /// A name that is neither a preset nor a file.
    #[error(
        "unknown eye preset `{name}` (did you mean `{suggestion}`? presets: {})",
        preset_list()
    )]
    UnknownPreset {
        /// What was asked for.
        name: String,
        /// The nearest preset name.
        suggestion: &'static str,
    },
    /// Writing an eye file failed.
    #[error(transparent)]
    Write(#[from] WriteError),
}

fn preset_list() -> String {
    presets::preset_names().collect::<Vec<_>>().join(", ")
}

/// An eye from a preset name or a `.json` / `.toml` file path. An exact preset name wins
/// over a file of the same name (write `./normal` for the file). A CSV path is refused with
/// [`EyeFileError::CsvNeedsPupil`]: use [`resolve_eye_with`] for those.
pub fn resolve_eye(spec: &str) -> Result<Eye, EyeFileError> {
    resolve_eye_with(spec, None)
}

/// [`resolve_eye`], reading a `.csv` path with `csv` (pupil, wavelength, ordering) when given.
pub fn resolve_eye_with(spec: &str, csv: Option<CsvEyeParams>) -> Result<Eye, EyeFileError> {
    if let Some(p) = presets::preset(spec) {
        return Ok(p.eye());
    }
    let path = Path::new(spec);
    if path.is_file() {
        return if extension(path).as_deref() == Some("csv") {
            match csv {
                Some(params) => read_eye_csv(path, params),
                None => Err(EyeFileError::CsvNeedsPupil {
                    path: path.to_path_buf(),
                }),
            }
        } else {
            read_eye_file(path)
        };
    }
    if path.is_dir() {
        return Err(EyeFileError::Read {
            path: path.to_path_buf(),
            source: std::io::Error::other("is a directory, not an eye file"),
        });
    }
    let looks_like_path = spec.contains(['/', '\\', '.']);
    if looks_like_path || path.exists() {
        return Err(EyeFileError::NotFound {
            path: path.to_path_buf(),
        });
    }
    Err(EyeFileError::UnknownPreset {
        name: spec.to_string(),
        suggestion: nearest_preset(spec),
    })
}

/// The preset name closest to `name` (edit distance, case-insensitive).
pub fn nearest_preset(name: &str) -> &'static str {
    let names: Vec<&'static str> = PRESETS.iter().map(|p| p.name).collect();
    nearest(name, &names)
}

fn extension(path: &Path) -> Option<String> {
    path.extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase())
}

/// A JSON (`.json`) or TOML (`.toml`) eye file.
pub fn read_eye_file(path: &Path) -> Result<Eye, EyeFileError> {
    let format = match extension(path).as_deref() {
        Some("json") => "JSON",
        Some("toml") => "TOML",
        _ => {
            return Err(EyeFileError::UnknownFormat {
                path: path.to_path_buf(),
            })
        }
    };
    let text = std::fs::read_to_string(path).map_err(|source| EyeFileError::Read {
        path: path.to_path_buf(),
        source,
    })?;
    if format == "JSON" {
        parse_eye_json(crate::slopes::strip_bom(&text), path)
    } else {
        parse_eye_toml(crate::slopes::strip_bom(&text), path)
    }
}

/// An eye from JSON text; `path` names the source in errors.
pub fn parse_eye_json(text: &str, path: &Path) -> Result<Eye, EyeFileError> {
    // Parsed straight into `Raw` (not `serde_json::Value`, which keeps the last of two equal
    // keys) so that a repeated field is refused instead of silently overriding the first.
    let value: Raw = serde_json::from_str(text).map_err(|e| EyeFileError::Syntax {
        path: path.to_path_buf(),
        format: "JSON",
        message: e.to_string(),
    })?;
    Reader { path }.eye(&value)
}

/// An eye from TOML text; `path` names the source in errors.
pub fn parse_eye_toml(text: &str, path: &Path) -> Result<Eye, EyeFileError> {
    let value: toml::Table = toml::from_str(text).map_err(|e| EyeFileError::Syntax {
        path: path.to_path_buf(),
        format: "TOML",
        message: toml_message(&e, text),
    })?;
    Reader { path }.eye(&Raw::from_toml(&toml::Value::Table(value)))
}

/// The TOML parser's message on one line, or, where it gives none (a control character in a
/// comment), the character it stopped at. For every TOML file vsi reads (eyes, scenes).
pub fn toml_message(e: &toml::de::Error, text: &str) -> String {
    let message = e.message().trim();
    if !message.is_empty() {
        return message.replace('\n', " ");
    }
    match e
        .span()
        .and_then(|s| text.get(s.start..))
        .and_then(|rest| rest.chars().next())
    {
        Some(c) => format!("character {c:?} is not allowed here"),
        None => "not valid TOML".into(),
    }
}

/// A parsed JSON or TOML value, reduced to what an eye file can hold.
#[derive(Debug, Clone)]
enum Raw {
    Number(f64),
    Text(String),
    List(Vec<Raw>),
    Table(BTreeMap<String, Raw>),
    Other(&'static str),
}

impl Raw {
    fn from_toml(v: &toml::Value) -> Raw {
        use toml::Value as V;
        match v {
            V::Integer(i) => Raw::Number(*i as f64),
            V::Float(f) => Raw::Number(*f),
            V::String(s) => Raw::Text(s.clone()),
            V::Array(a) => Raw::List(a.iter().map(Raw::from_toml).collect()),
            V::Table(t) => Raw::Table(
                t.iter()
                    .map(|(k, v)| (k.clone(), Raw::from_toml(v)))
                    .collect(),
            ),
            V::Boolean(_) => Raw::Other("a boolean"),
            V::Datetime(_) => Raw::Other("a date"),
        }
    }

    fn describe(&self) -> String {
        match self {
            Raw::Number(x) => format!("{x}"),
            Raw::Text(s) => format!("the text {s:?}"),
            Raw::List(_) => "an array".into(),
            Raw::Table(_) => "an object".into(),
            Raw::Other(what) => (*what).into(),
        }
    }
}

impl<'de> serde::Deserialize<'de> for Raw {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Raw, D::Error> {
        deserializer.deserialize_any(RawVisitor)
    }
}

/// Builds a [`Raw`] from JSON, refusing an object that repeats a key.
struct RawVisitor;

impl<'de> serde::de::Visitor<'de> for RawVisitor {
    type Value = Raw;

    fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("a JSON value")
    }

    fn visit_bool<E>(self, _: bool) -> Result<Raw, E> {
        Ok(Raw::Other("a boolean"))
    }

    fn visit_i64<E>(self, v: i64) -> Result<Raw, E> {
        Ok(Raw::Number(v as f64))
    }

    fn visit_u64<E>(self, v: u64) -> Result<Raw, E> {
        Ok(Raw::Number(v as f64))
    }

    fn visit_f64<E>(self, v: f64) -> Result<Raw, E> {
        Ok(Raw::Number(v))
    }

    fn visit_str<E>(self, v: &str) -> Result<Raw, E> {
        Ok(Raw::Text(v.to_string()))
    }

    fn visit_unit<E>(self) -> Result<Raw, E> {
        Ok(Raw::Other("null"))
    }

    fn visit_seq<A: serde::de::SeqAccess<'de>>(self, mut seq: A) -> Result<Raw, A::Error> {
        let mut items = Vec::new();
        while let Some(item) = seq.next_element()? {
            items.push(item);
        }
        Ok(Raw::List(items))
    }

    fn visit_map<A: serde::de::MapAccess<'de>>(self, mut map: A) -> Result<Raw, A::Error> {
        let mut table = BTreeMap::new();
        while let Some(key) = map.next_key::<String>()? {
            if table.contains_key(&key) {
                return Err(serde::de::Error::custom(format!(
                    "key `{key}` appears twice"
                )));
            }
            let value = map.next_value()?;
            table.insert(key, value);
        }
        Ok(Raw::Table(table))
    }
}

struct Reader<'a> {
    path: &'a Path,
}

impl Reader<'_> {
    fn field(&self, field: impl Into<String>, problem: impl Into<String>) -> EyeFileError {
        EyeFileError::Field {
            path: self.path.to_path_buf(),
            field: field.into(),
            problem: problem.into(),
        }
    }

    /// A required number within the plausible range of `what` ([`optics::limits`]).
    fn measured(
        &self,
        table: &BTreeMap<String, Raw>,
        key: &str,
        what: Quantity,
    ) -> Result<f64, EyeFileError> {
        match table.get(key) {
            None => Err(self.field(key, "missing (required)")),
            Some(Raw::Number(x)) => check_measured(what, *x).map_err(|p| self.field(key, p)),
            Some(v) => {
                let unit = match what {
                    Quantity::PupilMm => "mm",
                    Quantity::WavelengthNm => "nm",
                };
                Err(self.field(
                    key,
                    format!("must be a number of {unit}, got {}", v.describe()),
                ))
            }
        }
    }

    fn text(
        &self,
        table: &BTreeMap<String, Raw>,
        key: &str,
    ) -> Result<Option<String>, EyeFileError> {
        match table.get(key) {
            None => Ok(None),
            Some(Raw::Text(s)) => Ok(Some(s.clone())),
            Some(v) => Err(self.field(key, format!("must be text, got {}", v.describe()))),
        }
    }

    fn coefficient(&self, field: String, v: &Raw) -> Result<f64, EyeFileError> {
        match v {
            Raw::Number(x) if x.is_finite() => Ok(*x),
            v => Err(self.field(
                field,
                format!("must be a finite number of um, got {}", v.describe()),
            )),
        }
    }

    fn eye(&self, root: &Raw) -> Result<Eye, EyeFileError> {
        let Raw::Table(table) = root else {
            return Err(self.field(
                "(top level)",
                format!("must be an object, got {}", root.describe()),
            ));
        };
        if let Some(unknown) = table.keys().find(|k| !FIELDS.contains(&k.as_str())) {
            let near = nearest(unknown, FIELDS);
            return Err(self.field(
                unknown.clone(),
                format!(
                    "unknown field (did you mean `{near}`? fields: {})",
                    FIELDS.join(", ")
                ),
            ));
        }
        let pupil = self.measured(table, "pupil_diameter_mm", Quantity::PupilMm)?;
        let wavelength = self.measured(table, "wavelength_nm", Quantity::WavelengthNm)?;
        let ordering = match self.text(table, "ordering")? {
            None => Ordering::Ansi,
            Some(s) => parse_ordering(&s).ok_or_else(|| {
                self.field(
                    "ordering",
                    format!(
                        "unknown ordering {s:?} (expected \"ansi\", \"noll\", \"fringe\" or \"malacara\")"
                    ),
                )
            })?,
        };
        let units = match self.text(table, "units")? {
            None => Units::Micrometres,
            Some(s) => Units::parse(&s).ok_or_else(|| {
                self.field(
                    "units",
                    format!("unknown units {s:?} (expected \"um\" or \"waves\")"),
                )
            })?,
        };
        let side = match self.text(table, "eye")? {
            None => None,
            Some(s) => match s.to_ascii_uppercase().as_str() {
                "OD" => Some(Side::OD),
                "OS" => Some(Side::OS),
                _ => return Err(self.field("eye", format!("must be \"OD\" or \"OS\", got {s:?}"))),
            },
        };
        let name = self.text(table, "name")?;
        let source = self.text(table, "source")?;
        self.text(table, "notes")?;
        let terms = self
            .zernike_pairs(table, ordering)?
            .into_iter()
            .map(|(j, c, field)| {
                let (native, t) = index_term(j, ordering, MAX_RADIAL_ORDER)
                    .map_err(|problem| self.field(field.clone(), problem))?;
                Ok(Term {
                    mode: t.mode,
                    value_um: t.scale * units.to_um(c, wavelength),
                    what: format!("index j = {j} ({native})"),
                    place: field,
                })
            })
            .collect::<Result<Vec<_>, EyeFileError>>()?;
        let coefficients =
            collect(&terms).map_err(|(k, problem)| self.field(terms[k].place.clone(), problem))?;
        let wavefront = Wavefront::new(coefficients, pupil, wavelength)
            .map_err(|e| self.field("zernike_um", e.to_string()))?;
        Ok(Eye {
            name: name.unwrap_or_else(|| default_name(self.path)),
            source: source.or_else(|| Some(self.path.display().to_string())),
            side,
            wavefront,
            straylight: None,
        })
    }

    /// `(index in the file's ordering, coefficient, field name)` triples.
    fn zernike_pairs(
        &self,
        table: &BTreeMap<String, Raw>,
        ordering: Ordering,
    ) -> Result<Vec<(usize, f64, String)>, EyeFileError> {
        let first = first_index(ordering);
        match table.get("zernike_um") {
            None => Err(self.field("zernike_um", "missing (required)")),
            Some(Raw::List(items)) => items
                .iter()
                .enumerate()
                .map(|(k, v)| {
                    let field = format!("zernike_um[{k}]");
                    Ok((k + first, self.coefficient(field.clone(), v)?, field))
                })
                .collect(),
            Some(Raw::Table(map)) => map
                .iter()
                .map(|(key, v)| {
                    let field = format!("zernike_um.{key}");
                    let j: usize = key.trim().parse().map_err(|_| {
                        self.field(
                            field.clone(),
                            format!("key {key:?} is not a whole-number index j"),
                        )
                    })?;
                    Ok((j, self.coefficient(field.clone(), v)?, field))
                })
                .collect(),
            Some(v) => Err(self.field(
                "zernike_um",
                format!(
                    "must be an array or an object keyed by j, got {}",
                    v.describe()
                ),
            )),
        }
    }
}

pub(crate) fn default_name(path: &Path) -> String {
    path.file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "eye".into())
}

/// The eye as JSON text in the eye file format (ANSI ordering, coefficient array from j = 0).
pub fn eye_to_json(eye: &Eye) -> String {
    let mut obj = serde_json::Map::new();
    obj.insert("name".into(), eye.name.clone().into());
    if let Some(s) = &eye.source {
        obj.insert("source".into(), s.clone().into());
    }
    if let Some(side) = eye.side {
        let s = match side {
            Side::OD => "OD",
            Side::OS => "OS",
        };
        obj.insert("eye".into(), s.into());
    }
    let w = &eye.wavefront;
    obj.insert("pupil_diameter_mm".into(), w.pupil_diameter_mm().into());
    obj.insert("wavelength_nm".into(), w.wavelength_nm().into());
    obj.insert("ordering".into(), "ansi".into());
    obj.insert("zernike_um".into(), w.coefficients_um().to_vec().into());
    let mut text = serde_json::to_string_pretty(&serde_json::Value::Object(obj))
        .expect("finite numbers serialise");
    text.push('\n');
    text
}

/// Writes the eye as a JSON eye file, atomically (nothing is left at `path` on failure).
pub fn write_eye_json(path: &Path, eye: &Eye) -> Result<(), EyeFileError> {
    let text = eye_to_json(eye);
    write_atomic(path, |w| w.write_all(text.as_bytes()))?;
    Ok(())
}

#[cfg(test)]
#[path = "eye_file_tests.rs"]
mod tests;
