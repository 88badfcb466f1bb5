//! Animations for the page: the scene drawn to files as `vsi chart` and `vsi scene` draw it,
//! then `vsi animate` on them, so the clip is the one that command makes.

use anyhow::{anyhow, bail, Context, Result};
use clap::Parser;
use serde::Deserialize;
use serde_json::Value;

use super::jobs::{chart_line, cmd_failure, eye_words, parse, photo_words, words, ChartLine};
use super::request::{value_text, RenderRequest, SceneRequest, SideRequest};
use super::state::State;
use crate::cmd;

/// `vsi animate`'s arguments.
#[derive(Parser)]
#[command(name = "vsi animate")]
struct AnimateLine {
    #[command(subcommand)]
    command: cmd::animate::AnimateCommand,
}

/// Frames per second of an animation the request does not time: smooth enough for a slow
/// change of pupil or focus, few enough frames to be made while the patient waits.
const ANIMATION_FPS: f64 = 12.0;
/// Length of the movement of an animation the request does not time (s).
const ANIMATION_SECONDS: f64 = 3.0;

/// An animation of a scene: a pupil opening, a focus pull, or one eye becoming another.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AnimateRequest {
    /// What is looked at.
    pub scene: SceneRequest,
    /// The eye (and for a morph, the eye it becomes).
    pub sides: Vec<SideRequest>,
    /// pupil, focus-pull or morph.
    pub animation: String,
    /// Start: a pupil (mm) or a distance (m, or "inf").
    #[serde(default)]
    pub from: Option<Value>,
    /// End: a pupil (mm) or a distance (m, or "inf").
    #[serde(default)]
    pub to: Option<Value>,
    /// Length of the movement (s).
    #[serde(default)]
    pub seconds: Option<f64>,
    /// Frames per second.
    #[serde(default)]
    pub fps: Option<f64>,
    /// mp4 or apng.
    #[serde(default)]
    pub format: Option<String>,
    /// `--tonemap`.
    #[serde(default)]
    pub tonemap: Option<String>,
    /// `--exposure`.
    #[serde(default)]
    pub exposure: Option<f64>,
}

/// The picture and depth of `scene` as files (`--image ... --depth ...` or `--distance-m`),
/// written into the server's folder for a chart or a bundled scene; and the files to delete.
fn scene_files(
    state: &State,
    scene: &SceneRequest,
    side: &SideRequest,
) -> Result<(Vec<String>, Vec<std::path::PathBuf>)> {
    let id = state.new_id("scene");
    let picture = state.dir.join(format!("{id}.exr"));
    let depth = state.dir.join(format!("{id}-depth.exr"));
    let made = vec![picture.clone(), depth.clone()];
    let files = |made: Vec<std::path::PathBuf>| {
        (
            words(&[
                "--image",
                &picture.display().to_string(),
                "--depth",
                &depth.display().to_string(),
            ]),
            made,
        )
    };
    match scene {
        SceneRequest::Chart {
            chart,
            distance_m,
            arcmin_per_px,
            lines,
        } => {
            let line = chart_line(
                chart,
                *distance_m,
                *arcmin_per_px,
                lines,
                &picture.display().to_string(),
            );
            cmd::chart::run(&parse::<ChartLine>(&line)?.args)?;
            Ok(files(made))
        }
        SceneRequest::Scene { name } => {
            let toml = state.dir.join(format!("{id}.toml"));
            std::fs::write(
                &toml,
                super::request::scene_toml(name).expect("checked: a bundled scene"),
            )
            .map_err(|e| anyhow!(cmd_failure(format!("cannot write the scene: {e}"))))?;
            let mut line = words(&["vsi scene", &toml.display().to_string()]);
            if let Some(l) = side.luminance {
                line.extend(["--luminance".into(), l.to_string()]);
            }
            line.extend(words(&["--quiet", "-o", &picture.display().to_string()]));
            let done = cmd::scene::run(&parse::<SceneLine>(&line)?.args);
            let _ = std::fs::remove_file(&toml);
            done?;
            Ok(files(made))
        }
        SceneRequest::Photo { .. } => {
            let (w, _) = photo_words(state, scene)?;
            Ok((w, Vec::new()))
        }
    }
}

/// `vsi scene`'s arguments.
#[derive(Parser)]
#[command(name = "vsi scene")]
struct SceneLine {
    #[command(flatten)]
    args: cmd::scene::SceneArgs,
}

/// `flags` without the flags named in `drop` (and their values).
fn without(flags: &[String], drop: &[&str]) -> Vec<String> {
    let mut out = Vec::new();
    let mut i = 0;
    while i < flags.len() {
        let takes_value = flags.get(i + 1).is_some_and(|v| !v.starts_with("--"));
        if drop.contains(&flags[i].as_str()) {
            i += if takes_value { 2 } else { 1 };
            continue;
        }
        out.push(flags[i].clone());
        i += 1;
    }
    out
}

/// `vsi animate` of the request: the clip's bytes and its file extension.
pub fn animate(
    state: &State,
    req: &AnimateRequest,
    cancel: &std::sync::atomic::AtomicBool,
) -> Result<(Vec<u8>, &'static str)> {
    let check = RenderRequest {
        scene: req.scene.clone(),
        sides: req.sides.clone(),
        preview: None,
        tonemap: req.tonemap.clone(),
        exposure: req.exposure,
    };
    check.check()?;
    let side = &req.sides[0];
    let (eye, _, _) = eye_words(state, &side.eye)?;
    let flags = side.flags()?;
    let value = |field: &str, v: &Option<Value>| -> Result<String> {
        match v {
            Some(v) => value_text(field, v),
            None => bail!("{field}: give where the animation starts and ends (from, to)"),
        }
    };
    let mut line = words(&["vsi animate", &req.animation]);
    line.extend(eye);
    match req.animation.as_str() {
        "pupil" => {
            line.extend(["--from-mm".into(), value("from", &req.from)?]);
            line.extend(["--to-mm".into(), value("to", &req.to)?]);
            line.extend(without(&flags, &["--pupil-mm"]));
        }
        "focus-pull" => {
            line.extend(["--from-m".into(), value("from", &req.from)?]);
            line.extend(["--to-m".into(), value("to", &req.to)?]);
            line.extend(without(&flags, &["--fixate-m", "--accommodation-D"]));
        }
        "morph" => {
            let Some(after) = req.sides.get(1) else {
                bail!("animation morph: give two sides, the eye before and the eye after");
            };
            let (after, _, _) = eye_words(state, &after.eye)?;
            if after.len() > 1 {
                bail!("sides[1].eye: the eye a morph becomes must be a preset or an eye file, not a CSV table");
            }
            line.push(after[0].clone());
            line.extend(flags);
        }
        other => bail!("animation {other:?}: give pupil, focus-pull or morph"),
    }
    let ext = match req.format.as_deref().unwrap_or("mp4") {
        "mp4" => "mp4",
        "apng" => "apng",
        other => bail!("format {other:?}: give mp4 or apng"),
    };
    let fps = req.fps.unwrap_or(ANIMATION_FPS);
    let seconds = req.seconds.unwrap_or(ANIMATION_SECONDS);
    line.extend(["--fps".into(), fps.to_string()]);
    line.extend(["--seconds".into(), seconds.to_string()]);
    line.extend(check.display_flags());
    let (scene_words, made) = scene_files(state, &req.scene, side)?;
    line.extend(scene_words);
    let out = state.dir.join(format!("{}.{ext}", state.new_id("clip")));
    line.extend(words(&["--quiet", "-o", &out.display().to_string()]));
    let done =
        parse::<AnimateLine>(&line).and_then(|a| cmd::animate::run_cancellable(&a.command, cancel));
    let bytes = done.and_then(|_| std::fs::read(&out).context("the animation"));
    for f in made.iter().chain([&out, &out.with_extension("json")]) {
        let _ = std::fs::remove_file(f);
    }
    Ok((bytes?, ext))
}
