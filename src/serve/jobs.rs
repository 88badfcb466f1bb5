//! The work behind each API call, run off the async runtime on a blocking thread: uploads
//! checked by the CLI's readers, renders by `vsi render`'s own plan and simulator, the eye's
//! numbers by `vsi acuity`'s, reports by `vsi report`.

use std::path::Path;
use std::sync::atomic::AtomicBool;
use std::sync::Arc;

use anyhow::{anyhow, bail, Context, Result};
use clap::Parser;
use serde_json::{json, Value};

use super::request::{shell_line, RenderRequest, SceneRequest, SideRequest};
use super::state::{Rendered, State, Upload, UploadKind};
use crate::cmd;
use crate::cmd::render::{Inputs, RenderArgs};

/// `vsi render`'s arguments, parsed from a command line the server makes.
#[derive(Parser)]
#[command(name = "vsi render")]
struct RenderLine {
    #[command(flatten)]
    args: RenderArgs,
}

/// `vsi chart`'s.
#[derive(Parser)]
#[command(name = "vsi chart")]
pub(super) struct ChartLine {
    #[command(flatten)]
    pub(super) args: cmd::chart::ChartArgs,
}

/// `vsi acuity`'s.
#[derive(Parser)]
#[command(name = "vsi acuity")]
pub(super) struct AcuityLine {
    #[command(flatten)]
    pub(super) args: cmd::acuity::AcuityArgs,
}

/// `vsi eye fit`'s.
#[derive(Parser)]
#[command(name = "vsi eye fit")]
pub(super) struct FitLine {
    #[command(flatten)]
    pub(super) args: cmd::eye::FitArgs,
}

/// `vsi report`'s.
#[derive(Parser)]
#[command(name = "vsi report")]
struct ReportLine {
    #[command(flatten)]
    args: cmd::clinic::ReportArgs,
}

/// Parses `line` (its first word the command's name) as `P`, with clap's error as one line.
pub(super) fn parse<P: Parser>(line: &[String]) -> Result<P> {
    P::try_parse_from(line).map_err(|e| {
        let text = e.to_string();
        let first = text
            .lines()
            .find(|l| !l.trim().is_empty())
            .unwrap_or("bad arguments")
            .trim_start_matches("error: ")
            .to_string();
        anyhow!(first)
    })
}

pub(super) fn words(items: &[&str]) -> Vec<String> {
    items.iter().map(|s| s.to_string()).collect()
}

/// `e` with the server's names of files replaced by the names the user knows them by, as
/// bad input or a failure as it was.
pub(super) fn renamed(e: anyhow::Error, names: &[(String, String)]) -> anyhow::Error {
    let mut text = crate::exit::one_line(&e);
    for (server, user) in names {
        text = text.replace(server.as_str(), user);
    }
    if crate::exit::code(&e) == crate::exit::BAD_INPUT {
        anyhow!(text)
    } else {
        anyhow!(cmd_failure(text))
    }
}

pub(super) fn cmd_failure(text: String) -> crate::exit::Failure {
    crate::exit::Failure(text)
}

/// The eye a side names, as the server's command line spells it (a preset, or an upload's
/// path and flags), and as the user's would (the upload's own name).
pub(super) fn eye_words(
    state: &State,
    eye: &str,
) -> Result<(Vec<String>, Vec<String>, Vec<String>)> {
    if optics::presets::preset(eye).is_some() {
        return Ok((vec![eye.to_string()], vec![eye.to_string()], Vec::new()));
    }
    let Some(u) = state.upload(eye).filter(|u| u.kind == UploadKind::Eye) else {
        bail!("eye {eye:?}: neither a preset (GET /api/catalog lists them) nor the id of an uploaded eye");
    };
    let mut server = vec![u.path.display().to_string()];
    server.extend(u.flags.iter().cloned());
    let shown_name = if u.made_by.is_empty() {
        u.name.clone()
    } else {
        format!(
            "{}.json",
            Path::new(&u.name)
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default()
        )
    };
    let mut shown = vec![shown_name];
    shown.extend(u.flags.iter().cloned());
    Ok((server, shown, u.made_by.clone()))
}

/// The upload `id` of `kind`, for a photo.
pub(super) fn photo_file(
    state: &State,
    field: &str,
    id: &str,
    kind: UploadKind,
) -> Result<Arc<Upload>> {
    state
        .upload(id)
        .filter(|u| u.kind == kind)
        .ok_or_else(|| anyhow!("scene.{field} {id:?}: not the id of an uploaded {field}"))
}

/// A render's result: the picture's id and what the page shows beside it.
pub fn render(state: &State, req: &RenderRequest, cancel: &AtomicBool) -> Result<Value> {
    req.check()?;
    let preview = req.preview_px()?;
    let started = std::time::Instant::now();
    let mut pictures = Vec::new();
    let mut labels = Vec::new();
    let mut plans = Vec::new();
    let mut reports = Vec::new();
    let mut sides = Vec::new();
    let mut factor = 1;
    for (i, side) in req.sides.iter().enumerate() {
        let one = render_side(state, req, side, preview, cancel)
            .map_err(|e| renamed(e, &state.upload_names()))
            .with_context(|| format!("sides[{i}]"))?;
        factor = one.factor;
        labels.push(match &side.label {
            Some(l) if !l.trim().is_empty() => l.trim().to_string(),
            _ => one.plan.eyes.labels[0].clone(),
        });
        pictures.push(one.picture);
        sides.push(json!({
            "command": one.commands,
            "settings": serde_json::to_value(&one.report)?,
        }));
        plans.push(one.plan);
        reports.push(one.report);
    }
    let picture = cmd::view::join_sides(pictures, &labels)?;
    let mut first = reports.remove(0);
    for r in reports {
        first.eyes.extend(r.eyes);
    }
    first.width = picture.width();
    first.height = picture.height();
    let png = cmd::render::encode(Path::new("picture.png"), &plans[0], &picture, &first)?;
    let summaries: Vec<Value> = first
        .eyes
        .iter()
        .zip(&labels)
        .map(|(e, label)| {
            json!({
                "label": label,
                "eye": e.eye,
                "pupil_mm": e.pupil_mm,
                "accommodation_D": e.accommodation_d,
                "correction": e.correction_text,
                "planes": e.planes_d.len(),
                "psfs_computed": e.psfs_computed,
                "straylight": e.straylight,
            })
        })
        .collect();
    let settings = json!({
        "vsi_version": env!("CARGO_PKG_VERSION"),
        "note": "each side's command makes this picture's side from your own files; \
                 settings is what vsi render writes beside its picture",
        "preview_shrink": factor,
        "request": serde_json::to_value(req)?,
        "sides": sides,
    });
    let (w, h) = (picture.width(), picture.height());
    let id = state.add_result(Rendered {
        image: picture,
        png,
        settings,
    });
    Ok(json!({
        "id": id,
        "width": w,
        "height": h,
        "preview": factor > 1,
        "shrink": factor,
        "png": format!("/api/results/{id}/picture.png"),
        "exr": format!("/api/results/{id}/picture.exr"),
        "settings": format!("/api/results/{id}/settings.json"),
        "sides": summaries,
        "seconds": started.elapsed().as_secs_f64(),
        "simulators_made": state.simulators.made(),
    }))
}

/// One side rendered.
struct Side {
    picture: render::LinearImage,
    report: cmd::report::Report,
    plan: cmd::render::Plan,
    commands: Vec<String>,
    factor: usize,
}

fn render_side(
    state: &State,
    req: &RenderRequest,
    side: &SideRequest,
    preview: Option<usize>,
    cancel: &AtomicBool,
) -> Result<Side> {
    let (eye_server, eye_shown, mut commands) = eye_words(state, &side.eye)?;
    let flags = side.flags()?;
    let display = req.display_flags();
    let out = state.dir.join("picture.png");
    // The scene's part of the server's `vsi render` line, the user's command for the scene,
    // and how the full-size inputs are found or made.
    let (scene_words, shown, key): (Vec<String>, Vec<String>, String) = match &req.scene {
        SceneRequest::Chart {
            chart,
            distance_m,
            arcmin_per_px,
            lines,
        } => {
            let mut c = words(&["--kind", chart, "--distance-m", &distance_m.to_string()]);
            c.extend([
                "--arcmin-per-px".into(),
                arcmin_per_px.unwrap_or(CHART_ARCMIN_PER_PX).to_string(),
            ]);
            if let Some(l) = lines {
                c.extend(["--lines".into(), l.clone()]);
            }
            let mut shown = words(&["vsi", "chart"]);
            shown.extend(c.iter().cloned());
            shown.push("--eye".into());
            shown.extend(eye_shown.iter().cloned());
            let mut server = words(&["--image", "chart", "--distance-m", &distance_m.to_string()]);
            server.push("--quiet".into());
            (server, shown, format!("chart {}", c.join(" ")))
        }
        SceneRequest::Scene { name } => {
            let mut shown = words(&["vsi", "scene", &format!("scenes/{name}.toml")]);
            shown.push("--eye".into());
            shown.extend(eye_shown.iter().cloned());
            let server = words(&[
                "--image",
                &format!("scenes/{name}.toml"),
                "--distance-m",
                "1",
                "--quiet",
            ]);
            (server, shown, format!("scene {name} {:?}", side.luminance))
        }
        SceneRequest::Photo { .. } => {
            let (mut server, shown_scene) = photo_words(state, &req.scene)?;
            server.push("--quiet".into());
            let mut shown = words(&["vsi", "render"]);
            shown.extend(eye_shown.iter().cloned());
            shown.extend(shown_scene);
            let key = format!("photo {}", server.join(" "));
            (server, shown, key)
        }
    };
    let mut line = vec!["vsi render".to_string()];
    line.extend(eye_server);
    line.extend(scene_words);
    line.extend(flags.iter().cloned());
    line.extend(display.iter().cloned());
    line.extend(["-o".into(), out.display().to_string()]);
    let args = parse::<RenderLine>(&line)?.args;
    let mut plan = cmd::render::Plan::new(&args, Some(&state.simulators))?;
    let full = state.inputs(&key, || scene_inputs(req, side, &args, &plan))?;
    args.sim
        .check_memory(full.image.width(), full.image.height(), 1)?;
    let factor = match preview {
        Some(px) => full
            .image
            .width()
            .max(full.image.height())
            .div_ceil(px)
            .max(1),
        None => 1,
    };
    let shrunk;
    let inputs: &Inputs = if factor > 1 {
        let (image, depth) = raster::shrink(&full.image, &full.depth, factor)?;
        shrunk = Inputs {
            image,
            depth,
            seconds_read_image: 0.0,
            seconds_read_depth: 0.0,
        };
        &shrunk
    } else {
        &full
    };
    let (picture, mut report) = cmd::render::see(&args, &mut plan, inputs, cancel)?;
    if let Some(i) = shown.iter().position(|w| w == "--image") {
        report.image = shown[i + 1].clone();
    } else {
        report.image = shown[..3.min(shown.len())].join(" ");
    }
    if let Some(i) = shown.iter().position(|w| w == "--depth") {
        report.depth = shown[i + 1].clone();
    }
    let mut full_line = shown;
    full_line.extend(flags);
    full_line.extend(display);
    full_line.extend(["-o".into(), "picture.png".into()]);
    commands.push(shell_line(&full_line));
    Ok(Side {
        picture,
        report,
        plan,
        commands,
        factor,
    })
}

/// Angular size of a chart's pixels when the request gives none (arcmin): fine enough that
/// the 6/6 line's 1-arcmin strokes span two pixels.
pub const CHART_ARCMIN_PER_PX: f64 = 0.5;

/// A photo scene's flags (`--image`, `--depth` or `--distance-m`, the angular and depth-reading
/// flags) as the server's command line spells them and as the user's would (the uploads' own
/// names); empty for other scenes.
pub(super) fn photo_words(
    state: &State,
    scene: &SceneRequest,
) -> Result<(Vec<String>, Vec<String>)> {
    let SceneRequest::Photo {
        image,
        depth,
        distance_m,
        fov_deg,
        arcmin_per_px,
        ..
    } = scene
    else {
        return Ok((Vec::new(), Vec::new()));
    };
    let img = photo_file(state, "image", image, UploadKind::Image)?;
    let mut server = words(&["--image", &img.path.display().to_string()]);
    let mut shown_scene = words(&["--image", &img.name]);
    match (depth, distance_m) {
        (Some(d), _) => {
            let d = photo_file(state, "depth", d, UploadKind::Depth)?;
            server.extend(["--depth".into(), d.path.display().to_string()]);
            shown_scene.extend(["--depth".into(), d.name.clone()]);
        }
        (None, Some(m)) => {
            for v in [&mut server, &mut shown_scene] {
                v.extend(["--distance-m".into(), m.to_string()]);
            }
        }
        (None, None) => unreachable!("checked: a photo has a depth or a distance"),
    }
    for (flag, v) in [("--fov-deg", fov_deg), ("--arcmin-per-px", arcmin_per_px)] {
        if let Some(v) = v {
            for w in [&mut server, &mut shown_scene] {
                w.extend([flag.to_string(), v.to_string()]);
            }
        }
    }
    for w in [&mut server, &mut shown_scene] {
        w.extend(scene.depth_flags());
    }
    Ok((server, shown_scene))
}

/// `vsi chart`'s command line for a chart scene, writing to `output`.
pub(super) fn chart_line(
    chart: &str,
    distance_m: f64,
    arcmin_per_px: Option<f64>,
    lines: &Option<String>,
    output: &str,
) -> Vec<String> {
    let mut line = words(&[
        "vsi chart",
        "--kind",
        chart,
        "--distance-m",
        &distance_m.to_string(),
        "--arcmin-per-px",
        &arcmin_per_px.unwrap_or(CHART_ARCMIN_PER_PX).to_string(),
        "--quiet",
        "-o",
        output,
    ]);
    if let Some(l) = lines {
        line.extend(["--lines".into(), l.clone()]);
    }
    line
}

/// The full-size picture and depth of the request's scene.
fn scene_inputs(
    req: &RenderRequest,
    side: &SideRequest,
    args: &RenderArgs,
    plan: &cmd::render::Plan,
) -> Result<Inputs> {
    let started = std::time::Instant::now();
    let (image, depth) = match &req.scene {
        SceneRequest::Chart {
            chart,
            distance_m,
            arcmin_per_px,
            lines,
        } => {
            let line = chart_line(chart, *distance_m, *arcmin_per_px, lines, "chart.png");
            let c: ChartLine = parse(&line)?;
            let spec = cmd::chart::spec(&c.args)?;
            let drawn = chart::draw(&spec)?;
            cmd::chart::chart_image(&drawn)?
        }
        SceneRequest::Scene { name } => {
            let toml = super::request::scene_toml(name).expect("checked: a bundled scene");
            let white = side
                .luminance
                .unwrap_or(cmd::light::DEFAULT_LUMINANCE_CD_M2);
            let file = format!("scenes/{name}.toml");
            let scene = scene::parse(toml, &file, name, Path::new("scenes"), white)?;
            scene::rasterize(&scene).pictures()?
        }
        SceneRequest::Photo { .. } => {
            return cmd::render::read_inputs(args, plan);
        }
    };
    Ok(Inputs {
        image,
        depth,
        seconds_read_image: started.elapsed().as_secs_f64(),
        seconds_read_depth: 0.0,
    })
}

/// The eye's numbers beside the picture: RMS and refraction over the pupil used, and the
/// predicted acuity at 6 m with the side's correction, as `vsi eye info` and `vsi acuity` give
/// them.
pub fn eye_numbers(state: &State, side: &SideRequest) -> Result<Value> {
    let (eye_server, _, _) = eye_words(state, &side.eye)?;
    let mut line = vec!["vsi acuity".to_string()];
    line.extend(eye_server.iter().cloned());
    line.extend(side.acuity_flags()?);
    let a = parse::<AcuityLine>(&line)?.args;
    let eye = a.eye.resolve()?;
    // Every setting of the side is checked as a render checks it, those the numbers do not
    // use too, so that the numbers are never shown beside settings a render refuses.
    let mut render_line = vec!["vsi render".to_string()];
    render_line.extend(eye_server);
    render_line.extend(words(&["--image", "unused.png", "--distance-m", "1"]));
    render_line.extend(side.flags()?);
    render_line.extend(words(&["-o", "unused.png"]));
    let r = parse::<RenderLine>(&render_line)?.args;
    // Through the server's cache: the render of the same side finds this simulator (its
    // correction refracted once), and the numbers of a side rendered before cost nothing.
    for opts in r.sim.options(1, optics::psf::Method::Auto)? {
        state
            .simulators
            .get(&eye, &opts)
            .map_err(cmd::sim_args::flag_error)?;
    }
    let at_pupil = optics::psf::PsfOptions {
        pupil_mm: a.pupil_mm,
        keep_tilt: true,
        ..optics::psf::PsfOptions::default()
    }
    .resolve(&eye)
    .map_err(|e| anyhow!("pupil_mm: {e}"))?
    .wavefront;
    let rx = cmd::eye::refraction_at_555(&at_pupil);
    let predicted = cmd::acuity::predict_args(&a)?;
    Ok(json!({
        "eye": eye.name,
        "side": eye.side.map(|s| if s == optics::Side::OD { "OD" } else { "OS" }),
        "measured_pupil_mm": eye.wavefront.pupil_diameter_mm(),
        "pupil_mm": at_pupil.pupil_diameter_mm(),
        "rms_um": at_pupil.rms_um() + 0.0,
        "rms_higher_order_um": at_pupil.rms_higher_order_um() + 0.0,
        "refraction_at_555nm": rx,
        "correction": predicted.correction.name(),
        "acuity": cmd::acuity::logmar_json(&predicted.acuity),
        "acuity_distance_m": a.distance_m,
    }))
}

/// `vsi report` of one or two sides' eyes, as HTML.
pub fn report(state: &State, sides: &[SideRequest]) -> Result<Vec<u8>> {
    if !(1..=2).contains(&sides.len()) {
        bail!("sides: give one side or two, got {}", sides.len());
    }
    let (first, _, _) = eye_words(state, &sides[0].eye)?;
    let out = state.dir.join(format!("{}.html", state.new_id("report")));
    let mut line = vec!["vsi report".to_string()];
    line.extend(first);
    if let Some(second) = sides.get(1) {
        let (e, _, _) = eye_words(state, &second.eye)?;
        if e.len() > 1 {
            bail!("sides[1].eye: a report's second eye must be a preset or an eye file, not a CSV table");
        }
        line.extend(["--compare".to_string(), e[0].clone()]);
    }
    // A report shows its eyes at one pupil and one age, each uncorrected and with its best
    // glasses: a second side that asks for another pupil or age is refused, not ignored.
    let s = &sides[0];
    if let Some(b) = sides.get(1) {
        if b.pupil_mm != s.pupil_mm || b.age != s.age {
            bail!(
                "a report shows both eyes at one pupil and one age: sides[0] has pupil {} and age {}, sides[1] pupil {} and age {}; give both the same, or report one eye",
                shown(&s.pupil_mm),
                shown(&s.age.map(Value::from)),
                shown(&b.pupil_mm),
                shown(&b.age.map(Value::from))
            );
        }
    }
    if let Some(Value::Number(n)) = &s.pupil_mm {
        line.extend(["--pupil-mm".into(), n.to_string()]);
    }
    if let Some(a) = s.age {
        line.extend(["--age".into(), a.to_string()]);
    }
    line.extend(["--quiet".into(), "-o".into(), out.display().to_string()]);
    let r = parse::<ReportLine>(&line)?.args;
    let done = cmd::clinic::run(&r);
    let bytes = done.and_then(|_| std::fs::read_to_string(&out).context("the report"));
    let _ = std::fs::remove_file(&out);
    // The page names uploads as the user knows them, not by the server's private paths.
    let mut html = bytes?;
    for (server, user) in state.upload_names() {
        html = html.replace(server.as_str(), &user);
    }
    Ok(html.into_bytes())
}

/// A setting as the user gave it, for a message: its value, or "the default".
fn shown(v: &Option<Value>) -> String {
    match v {
        Some(v) => v.to_string(),
        None => "the default".to_string(),
    }
}
