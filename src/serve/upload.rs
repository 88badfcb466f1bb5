//! Uploads: each file is kept only after the reader the CLI would use has read it, under the
//! server's own name; slopes are fitted to an eye at once, as `vsi eye fit` fits them.

use std::path::Path;

use anyhow::{anyhow, bail, Result};
use serde_json::{json, Value};

use super::jobs::{cmd_failure, parse, renamed, words, AcuityLine, FitLine};
use super::request::shell_line;
use super::state::{State, Upload, UploadKind};
use crate::cmd;

/// Extensions each kind of upload may have: what the CLI's readers take.
pub fn allowed_extensions(kind: UploadKind) -> &'static [&'static str] {
    match kind {
        UploadKind::Eye => &["json", "toml", "csv"],
        UploadKind::Image => &["png", "jpg", "jpeg", "tif", "tiff", "exr", "npy"],
        UploadKind::Depth => &["exr", "pfm", "npy", "png"],
    }
}

/// How an upload is to be read: its kind, and the CLI flags for a CSV eye or for slopes.
#[derive(Debug, Default, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct UploadQuery {
    /// eye, slopes, image or depth.
    pub kind: String,
    /// The file's name (only its extension is used, and the name shown).
    pub name: String,
    /// A CSV eye's pupil (mm), or the pupil of slopes to fit.
    pub pupil_mm: Option<f64>,
    /// A CSV eye's measurement wavelength (nm), or the one recorded with a fit.
    pub wavelength_nm: Option<f64>,
    /// A CSV eye's ordering.
    pub ordering: Option<String>,
    /// A CSV eye's units (c_um, c_waves).
    pub units: Option<String>,
    /// Which eye (OD, OS).
    pub side: Option<String>,
    /// Highest radial order to fit slopes to.
    pub order: Option<u32>,
    /// Lenslet side (mm) of the slopes.
    pub lenslet_mm: Option<f64>,
}

/// Keeps `bytes` as an upload after checking them with the reader the CLI would use; slopes
/// are fitted to an eye (`vsi eye fit`) at once.
pub fn upload(state: &State, q: &UploadQuery, bytes: &[u8]) -> Result<Value> {
    let (kind, slopes) = match q.kind.as_str() {
        "eye" => (UploadKind::Eye, false),
        "slopes" => (UploadKind::Eye, true),
        "image" => (UploadKind::Image, false),
        "depth" => (UploadKind::Depth, false),
        other => bail!("kind {other:?}: give eye, slopes, image or depth"),
    };
    let ext = Path::new(&q.name)
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .unwrap_or_default();
    let allowed: &[&str] = if slopes {
        &["csv"]
    } else {
        allowed_extensions(kind)
    };
    if !allowed.contains(&ext.as_str()) {
        bail!(
            "name {:?}: a {} upload must end in .{}",
            q.name,
            q.kind,
            allowed.join(", .")
        );
    }
    // Only the extension and a printable name survive from what the client sent.
    let name: String = Path::new(&q.name)
        .file_name()
        .map(|n| {
            n.to_string_lossy()
                .chars()
                .filter(|c| !c.is_control())
                .collect()
        })
        .unwrap_or_default();
    let id = state.new_id("u");
    let path = state.upload_path(&id, &ext);
    std::fs::write(&path, bytes)
        .map_err(|e| anyhow!(cmd_failure(format!("cannot keep the upload: {e}"))))?;
    let checked = check_upload(state, q, kind, slopes, &id, &path, &name);
    match checked {
        Ok((upload, summary)) => {
            if upload.path != path {
                let _ = std::fs::remove_file(&path);
            }
            state.add_upload(upload);
            Ok(summary)
        }
        Err(e) => {
            let _ = std::fs::remove_file(&path);
            let shown = [(path.display().to_string(), name.clone())];
            Err(renamed(e, &shown).context(format!("upload {name:?}")))
        }
    }
}

/// Reads the upload at `path` as the CLI would; returns it as kept, and what to answer.
fn check_upload(
    state: &State,
    q: &UploadQuery,
    kind: UploadKind,
    slopes: bool,
    id: &str,
    path: &Path,
    name: &str,
) -> Result<(Upload, Value)> {
    let mut flags = Vec::new();
    let mut made_by = Vec::new();
    let mut kept = path.to_path_buf();
    let summary = match kind {
        UploadKind::Eye if slopes => {
            let pupil = q
                .pupil_mm
                .ok_or_else(|| anyhow!("slopes need pupil_mm, the pupil to fit over"))?;
            let fitted = state.upload_path(id, "json");
            let mut line = words(&["vsi eye fit", &path.display().to_string()]);
            let mut opts = vec!["--pupil-mm".to_string(), pupil.to_string()];
            if let Some(o) = q.order {
                opts.extend(["--order".into(), o.to_string()]);
            }
            if let Some(w) = q.wavelength_nm {
                opts.extend(["--wavelength-nm".into(), w.to_string()]);
            }
            if let Some(l) = q.lenslet_mm {
                opts.extend(["--lenslet-mm".into(), l.to_string()]);
            }
            if let Some(s) = &q.side {
                opts.extend(["--side".into(), s.clone()]);
            }
            let stem = Path::new(name)
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_else(|| "fit".into());
            opts.extend(["--name".into(), stem.clone()]);
            line.extend(opts.iter().cloned());
            line.extend(["-o".into(), fitted.display().to_string()]);
            let fit: FitLine = parse(&line)?;
            cmd::eye::run(cmd::eye::EyeCommand::Fit(fit.args))?;
            let mut shown = words(&["vsi", "eye", "fit", name]);
            shown.extend(opts);
            shown.extend(["-o".into(), format!("{stem}.json")]);
            made_by.push(shell_line(&shown));
            kept = fitted;
            eye_summary(&kept, &[])?
        }
        UploadKind::Eye => {
            if ext_of(path) == "csv" {
                for (flag, v) in [
                    ("--csv-pupil-mm", q.pupil_mm.map(|v| v.to_string())),
                    (
                        "--csv-wavelength-nm",
                        q.wavelength_nm.map(|v| v.to_string()),
                    ),
                    ("--csv-ordering", q.ordering.clone()),
                    ("--csv-units", q.units.clone()),
                ] {
                    if let Some(v) = v {
                        flags.extend([flag.to_string(), v]);
                    }
                }
            }
            if let Some(s) = &q.side {
                flags.extend(["--side".into(), s.clone()]);
            }
            eye_summary(path, &flags)?
        }
        UploadKind::Image => {
            let d = vsi_io::image_file::read_image(path)?;
            json!({"width": d.width, "height": d.height})
        }
        UploadKind::Depth => {
            let opts = vsi_io::depth_file::DepthOptions {
                fill_holes: true,
                ..Default::default()
            };
            let d = vsi_io::depth_file::read_depth(path, &opts)?;
            json!({"width": d.depth.width(), "height": d.depth.height()})
        }
    };
    let mut answer = json!({"id": id, "kind": kind, "name": name});
    if let (Some(a), Value::Object(more)) = (answer.as_object_mut(), summary) {
        a.extend(more);
    }
    Ok((
        Upload {
            id: id.to_string(),
            kind,
            path: kept,
            name: name.to_string(),
            flags,
            made_by,
        },
        answer,
    ))
}

fn ext_of(path: &Path) -> String {
    path.extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .unwrap_or_default()
}

/// An eye file's name, pupil and wavelength, read as `vsi render` would with `flags`.
fn eye_summary(path: &Path, flags: &[String]) -> Result<Value> {
    let mut line = words(&["vsi acuity", &path.display().to_string()]);
    line.extend(flags.iter().cloned());
    let a: AcuityLine = parse(&line)?;
    let eye = a.args.eye.resolve()?;
    Ok(json!({
        "eye": eye.name,
        "pupil_mm": eye.wavefront.pupil_diameter_mm(),
        "wavelength_nm": eye.wavefront.wavelength_nm(),
    }))
}
