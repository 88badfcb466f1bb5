//! `vsi video join`: the frame sequences of a sharded `vsi video` run (or any frame
//! sequences) encoded as one clip.
//!
//! The parts' sidecars (`vsi-video*.json`, which `vsi video` writes beside a sequence) say
//! which frames each run wrote, of how many, at what rate and with which eyes. Where the parts
//! have them, the join checks that they come from one clip (same length, rate, size and eyes),
//! that every frame of the clip is there once, and that no frame file is one the sidecars do not
//! record (a frame left in the folder by an earlier run); the rate is theirs unless `--fps`
//! says otherwise. Frames without sidecars are joined as found, checked only for gaps and
//! doubles.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use clap::Args;
use raster::AngularSize;
use vsi_io::image_file::read_image;
use vsi_io::video::{FramePattern, VideoOutput};

use super::clip::{self, ClipOutputArgs};
use super::video::no_frame_overwritten;

/// Arguments of `vsi video join`.
#[derive(Debug, Args)]
pub struct JoinArgs {
    /// The parts' frames: a pattern whose folder may hold `*`, 'part-*/%04d.png'.
    pub pattern: String,
    /// Frame rate [default: the parts' sidecars', else 30].
    #[arg(long, allow_negative_numbers = true)]
    pub fps: Option<f64>,
    /// No summary line.
    #[arg(long)]
    pub quiet: bool,
    #[command(flatten)]
    pub out: ClipOutputArgs,
}

/// The folders a pattern's folder part names, `*` matching any run of characters within one
/// component.
fn folders(pattern_dir: &Path) -> Vec<PathBuf> {
    let mut found = vec![PathBuf::new()];
    for comp in pattern_dir.components() {
        let text = comp.as_os_str().to_string_lossy().into_owned();
        if !text.contains('*') {
            found.iter_mut().for_each(|f| f.push(&text));
            continue;
        }
        let mut next = Vec::new();
        for f in &found {
            let dir = if f.as_os_str().is_empty() {
                Path::new(".")
            } else {
                f.as_path()
            };
            let Ok(entries) = std::fs::read_dir(dir) else {
                continue;
            };
            for e in entries.flatten() {
                let name = e.file_name().to_string_lossy().into_owned();
                if e.path().is_dir() && glob_match(&text, &name) {
                    next.push(f.join(&name));
                }
            }
        }
        next.sort();
        found = next;
    }
    found
}

/// Whether `name` matches `pattern`, whose `*` match any run of characters.
fn glob_match(pattern: &str, name: &str) -> bool {
    let parts: Vec<&str> = pattern.split('*').collect();
    let (first, last) = (parts[0], parts[parts.len() - 1]);
    if !name.starts_with(first) || name.len() < first.len() + last.len() {
        return false;
    }
    let mut rest = &name[first.len()..];
    for p in &parts[1..parts.len() - 1] {
        match rest.find(p) {
            Some(i) => rest = &rest[i + p.len()..],
            None => return false,
        }
    }
    rest.ends_with(last)
}

/// What the parts' sidecars say.
#[derive(Default)]
struct Recorded {
    /// Sidecar files read.
    files: Vec<PathBuf>,
    /// The clip each describes: length, rate, size, eyes; must agree.
    clip: Option<(serde_json::Value, PathBuf)>,
    /// Every frame a sidecar records, with its record and the sidecar.
    frames: BTreeMap<u64, (serde_json::Value, PathBuf)>,
    fps: Option<f64>,
    frames_in_clip: Option<u64>,
    /// The first sidecar's eyes and angular size, for the joined clip's sidecar.
    described: Option<serde_json::Value>,
    /// Part folders with frames but no sidecar.
    unrecorded: Vec<PathBuf>,
    /// Whether every run was of the whole clip (no --frames-range).
    whole: bool,
}

/// What [`clip_identity`] lists, in its order, for messages.
const IDENTITY_FIELDS: [&str; 7] = [
    "clip lengths",
    "frame rates",
    "widths",
    "heights",
    "angular sizes",
    "eyes (or their pupil, accommodation, colour or method)",
    "tone maps (--tonemap, --exposure)",
];

/// The settings of a run that must agree between the parts of one clip.
fn clip_identity(v: &serde_json::Value) -> serde_json::Value {
    let eyes: Vec<serde_json::Value> = v["eyes"]
        .as_array()
        .map(|a| {
            a.iter()
                .map(|e| {
                    serde_json::json!([
                        e["eye"],
                        e["pupil_mm"],
                        e["accommodation_d"],
                        e["colour"],
                        e["method_requested"],
                        e["label"]
                    ])
                })
                .collect()
        })
        .unwrap_or_default();
    serde_json::json!([
        v["frames_in_clip"],
        v["fps"],
        v["width"],
        v["height"],
        v["arcmin_per_px"],
        eyes,
        v["display"]
    ])
}

/// Reads the `vsi-video*.json` sidecars of `folder` into `rec`.
fn read_sidecars(folder: &Path, rec: &mut Recorded) -> Result<usize> {
    let dir = if folder.as_os_str().is_empty() {
        Path::new(".")
    } else {
        folder
    };
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Ok(0);
    };
    let mut paths: Vec<PathBuf> = entries
        .flatten()
        .map(|e| e.path())
        .filter(|p| {
            p.file_name()
                .and_then(|n| n.to_str())
                .is_some_and(|n| n.starts_with("vsi-video") && n.ends_with(".json"))
        })
        .collect();
    paths.sort();
    let paths_read = paths.len();
    for path in paths {
        let text = std::fs::read_to_string(&path).with_context(|| format!("{}", path.display()))?;
        let v: serde_json::Value = serde_json::from_str(&text)
            .with_context(|| format!("{}: not a vsi video sidecar", path.display()))?;
        let id = clip_identity(&v);
        match &rec.clip {
            None => rec.clip = Some((id, path.clone())),
            Some((first, first_path)) if *first != id => {
                let what = IDENTITY_FIELDS
                    .iter()
                    .enumerate()
                    .find(|(i, _)| first[*i] != id[*i])
                    .map_or("settings", |(_, name)| name);
                bail!(
                    "{} and {} describe different runs (their {what} differ): they are not parts of one clip",
                    first_path.display(),
                    path.display()
                )
            }
            Some(_) => {}
        }
        rec.fps = v["fps"].as_f64();
        rec.described.get_or_insert_with(|| {
            serde_json::json!({
                "eyes": v["eyes"],
                "arcmin_per_px": v["arcmin_per_px"],
                "fov_deg": v["fov_deg"],
                "depth": v["depth"],
                // The parts' frames were mapped to the display already; the join keeps them.
                "display": v["display"],
            })
        });
        rec.frames_in_clip = v["frames_in_clip"].as_u64();
        rec.whole &= v["frames_range"].is_null();
        for f in v["frames"].as_array().into_iter().flatten() {
            let Some(i) = f["frame"].as_u64() else {
                continue;
            };
            if let Some((_, other)) = rec.frames.insert(i, (f.clone(), path.clone())) {
                bail!(
                    "frame {i} is recorded by two sidecars, {} and {}",
                    other.display(),
                    path.display()
                );
            }
        }
        rec.files.push(path);
    }
    Ok(paths_read)
}

/// Checks the frames found against what the sidecars record.
fn check_recorded(rec: &Recorded, frames: &[(u64, PathBuf)]) -> Result<()> {
    if let Some(part) = rec.unrecorded.first() {
        bail!(
            "{} has frames but no vsi-video sidecar, which the other parts have: its run did not finish (a sidecar is written last); render that shard again",
            part.display()
        );
    }
    for (i, path) in frames {
        if !rec.frames.contains_key(i) {
            bail!(
                "{} is not a frame any sidecar records ({}): a frame left by another run? Remove it, or render it again",
                path.display(),
                rec.files
                    .iter()
                    .map(|p| p.display().to_string())
                    .collect::<Vec<_>>()
                    .join(", ")
            );
        }
    }
    let found: std::collections::HashSet<u64> = frames.iter().map(|(i, _)| *i).collect();
    if let Some((i, (_, sidecar))) = rec.frames.iter().find(|(i, _)| !found.contains(i)) {
        bail!(
            "frame {i} is missing: {} records it, but no part has its file",
            sidecar.display()
        );
    }
    if let (true, Some(n)) = (rec.whole, rec.frames_in_clip) {
        if let Some(i) = (0..n).find(|i| !rec.frames.contains_key(i)) {
            bail!("frame {i} of the clip's {n} is missing: is a shard's part not here?");
        }
    }
    Ok(())
}

/// Runs `vsi video join`.
pub fn run(args: &JoinArgs) -> Result<()> {
    let text = &args.pattern;
    let path = Path::new(text);
    let (dir, file) = (
        path.parent().unwrap_or(Path::new("")),
        path.file_name()
            .with_context(|| format!("{text:?}: give a pattern such as 'part-*/%04d.png'"))?,
    );
    let parts = folders(dir);
    if parts.is_empty() {
        bail!("{text:?}: no folder matches {}", dir.display());
    }
    let mut frames: Vec<(u64, PathBuf)> = Vec::new();
    let mut rec = Recorded {
        whole: true,
        ..Recorded::default()
    };
    for part in &parts {
        let p = part.join(file);
        let pattern =
            FramePattern::parse(&p.to_string_lossy()).with_context(|| format!("{text:?}"))?;
        let found = pattern.list_sparse().with_context(|| format!("{text:?}"))?;
        if read_sidecars(part, &mut rec)? == 0 && !found.is_empty() {
            rec.unrecorded.push(part.clone());
        }
        frames.extend(found);
    }
    frames.sort();
    if frames.is_empty() {
        bail!("{text:?}: no frames found");
    }
    if rec.files.is_empty() {
        if !args.quiet {
            eprintln!("vsi: note: no vsi-video sidecar beside the frames of {text:?}: joined as found, without checking that the clip is whole");
        }
    } else {
        check_recorded(&rec, &frames)?;
    }
    for pair in frames.windows(2) {
        if pair[0].0 == pair[1].0 {
            bail!(
                "{text:?}: frame {} is in two parts: {} and {}",
                pair[0].0,
                pair[0].1.display(),
                pair[1].1.display()
            );
        }
        if pair[1].0 != pair[0].0 + 1 {
            bail!(
                "{text:?}: frame {} is missing (no part has it, between {} and {})",
                pair[0].0 + 1,
                pair[0].1.display(),
                pair[1].1.display()
            );
        }
    }
    let fps = args.fps.or(rec.fps).unwrap_or(clip::DEFAULT_FPS);
    let out = args.out.plan(fps, None)?;
    if let VideoOutput::Sequence { pattern, .. } = &out.output {
        let sources: Vec<usize> = frames.iter().map(|&(i, _)| i as usize).collect();
        no_frame_overwritten(pattern, &sources, &[&frames])?;
    }
    let mut writer = None;
    let mut size = None;
    for (i, path) in &frames {
        let img = read_image(path)?;
        match size {
            None => size = Some((img.width, img.height)),
            Some(s) if s != (img.width, img.height) => bail!(
                "{} is {} x {} px, the first frame {} x {}",
                path.display(),
                img.width,
                img.height,
                s.0,
                s.1
            ),
            Some(_) => {}
        }
        // Made once, for the first frame: `get_or_insert` would start an encoder per frame.
        let w = match &mut writer {
            Some(w) => w,
            None => writer.insert(out.create(img.width, img.height, frames.len())?),
        };
        let meta = match img.angular {
            Some(AngularSize::ArcminPerPx(a)) => clip::frame_meta(*i, a),
            _ => vsi_io::image_file::ImageMeta::default(),
        };
        w.push(*i, &img.channels, &meta)?;
    }
    let writer = writer.expect("at least one frame");
    let (w, h) = size.expect("at least one frame");
    let json = serde_json::json!({
        "vsi_version": env!("CARGO_PKG_VERSION"),
        "joined": text,
        "parts": parts.iter().map(|p| p.display().to_string()).collect::<Vec<_>>(),
        "sidecars": rec.files.iter().map(|p| p.display().to_string()).collect::<Vec<_>>(),
        "width": w,
        "height": h,
        "fps": fps,
        "frames": rec.frames.values().map(|(f, _)| f.clone()).collect::<Vec<_>>(),
    });
    let mut json = json;
    if let Some(serde_json::Value::Object(d)) = &rec.described {
        for (k, v) in d {
            json[k] = v.clone();
        }
    }
    if json["display"].is_null() {
        // Linear parts (or none with a sidecar): the join's own encoding, clip at 1.
        json["display"] = out.display_record();
    }
    let summary = out.finish(writer, json)?;
    if !args.quiet {
        let n = parts.len();
        println!(
            "video join: {} frames from {n} part{} ({w} x {h} px, {fps} frames/s) -> {}",
            summary.frames,
            if n == 1 { "" } else { "s" },
            args.out.text()
        );
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::glob_match;

    #[test]
    fn globs_match_runs_of_characters() {
        assert!(glob_match("part-*", "part-0"));
        assert!(glob_match("part-*", "part-"));
        assert!(!glob_match("part-*", "prt-1"));
        assert!(glob_match("*-x-*", "a-x-b"));
        assert!(!glob_match("a*b", "ab-"));
        assert!(glob_match("*", "anything"));
    }
}
