//! `vsi animate`: animations of one picture with depth, for a patient to watch: a focus pull
//! (the eye's fixation moving from one distance to another, accommodation following as far as
//! the eye's age lets it), a pupil dilating, and one eye becoming another (before and after
//! surgery).
//!
//! Each animation moves one setting along an eased path over `--seconds`, with `--hold-s` of
//! still frames at both ends (the end pictures, rendered once). Every frame's setting goes to
//! the sidecar. A frame's optics differ from the last frame's, so each computes its PSFs.

use std::time::Instant;

use anyhow::{bail, Context, Result};
use clap::{Args, Subcommand, ValueEnum};
use optics::morph::Morph;
use optics::psf::Method;
use optics::straylight::Straylight;
use optics::Eye;
use raster::AngularSize;
use render::simulator::{Cancel, Silent};
use render::{Accommodation, DepthMap, LinearImage, SimulateOptions, Simulator};
use std::sync::atomic::AtomicBool;
use vsi_io::image_file::read_image;

use super::clip::{self, ClipOutputArgs, FrameBar};
use super::eye_source::EyeSourceArgs;
use super::sim_args::{flag_error, PupilArg, SimArgs};
use super::view::{self, AngularArgs};

/// Longest animation accepted, holds excluded (seconds).
const MAX_SECONDS: f64 = 600.0;

/// The animations.
#[derive(Debug, Subcommand)]
pub enum AnimateCommand {
    /// The eye's fixation moves from one distance to another and accommodation follows, up
    /// to the amplitude its --age allows (a presbyope's near card stays blurred).
    FocusPull(FocusPullArgs),
    /// The pupil changes diameter (exact rescaling; larger than measured is refused).
    Pupil(PupilArgs),
    /// One eye's aberrations pass linearly into another's (before and after surgery), over
    /// the smaller of their pupils and at the first's wavelength.
    Morph(MorphArgs),
}

/// The picture, its depth and its angular size.
#[derive(Debug, Args)]
pub struct PictureArgs {
    /// Image: any format vsi render reads.
    #[arg(long)]
    pub image: std::path::PathBuf,
    /// Depth map of the image's size: .exr, .pfm, .npy (float) or 16-bit .png.
    #[arg(
        long,
        conflicts_with = "distance_m",
        required_unless_present = "distance_m"
    )]
    pub depth: Option<std::path::PathBuf>,
    #[command(flatten)]
    pub depth_flags: super::view::DepthFlags,
    #[command(flatten)]
    pub angular: AngularArgs,
}

/// How an animation moves.
#[derive(Debug, Args)]
pub struct TimingArgs {
    /// Frames per second.
    #[arg(long, default_value_t = clip::DEFAULT_FPS, allow_negative_numbers = true)]
    pub fps: f64,
    /// Length of the movement in seconds (the holds come on top).
    #[arg(long, default_value_t = 4.0, allow_negative_numbers = true)]
    pub seconds: f64,
    /// Still frames at each end, in seconds.
    #[arg(long, default_value_t = 0.5, allow_negative_numbers = true)]
    pub hold_s: f64,
    /// How the setting moves: smoothly starting and stopping, or at one rate.
    #[arg(long, value_enum, default_value_t = Ease::Smooth)]
    pub ease: Ease,
}

/// Easing of an animation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Ease {
    /// Half a cosine: slow at both ends.
    Smooth,
    /// Constant rate.
    Linear,
}

impl Ease {
    /// Eased position of linear position `u` (0 to 1).
    pub fn at(self, u: f64) -> f64 {
        match self {
            Ease::Linear => u,
            Ease::Smooth => 0.5 - 0.5 * (std::f64::consts::PI * u).cos(),
        }
    }
}

/// What every animation takes besides its own settings.
#[derive(Debug, Args)]
pub struct CommonArgs {
    #[command(flatten)]
    pub picture: PictureArgs,
    #[command(flatten)]
    pub timing: TimingArgs,
    #[command(flatten)]
    pub sim: SimArgs,
    #[command(flatten)]
    pub eye_source: EyeSourceArgs,
    #[command(flatten)]
    pub display: super::display::DisplayArgs,
    /// No progress bar and no summary line.
    #[arg(long)]
    pub quiet: bool,
    #[command(flatten)]
    pub out: ClipOutputArgs,
}

/// Arguments of `vsi animate focus-pull`.
#[derive(Debug, Args)]
pub struct FocusPullArgs {
    /// Eye: a preset name or an eye file.
    pub eye: String,
    /// Fixation distance at the start (m; `inf` for infinity).
    #[arg(long, allow_negative_numbers = true)]
    pub from_m: f64,
    /// Fixation distance at the end (m; `inf` for infinity).
    #[arg(long, allow_negative_numbers = true)]
    pub to_m: f64,
    #[command(flatten)]
    pub common: CommonArgs,
}

/// Arguments of `vsi animate pupil`.
#[derive(Debug, Args)]
pub struct PupilArgs {
    /// Eye: a preset name or an eye file.
    pub eye: String,
    /// Pupil diameter at the start (mm).
    #[arg(long, allow_negative_numbers = true)]
    pub from_mm: f64,
    /// Pupil diameter at the end (mm).
    #[arg(long, allow_negative_numbers = true)]
    pub to_mm: f64,
    #[command(flatten)]
    pub common: CommonArgs,
}

/// Arguments of `vsi animate morph`.
#[derive(Debug, Args)]
pub struct MorphArgs {
    /// The eye at the start (before): a preset name or an eye file.
    pub eye: String,
    /// The eye at the end (after).
    pub after: String,
    #[command(flatten)]
    pub common: CommonArgs,
}

/// One distinct frame: its eased position and the simulator that renders it.
pub struct Step {
    position: f64,
    setting: serde_json::Value,
    simulator: Simulator,
    /// The optics are the previous step's (a presbyope's accommodation at its limit): the
    /// previous picture is shown again, not rendered again.
    repeat: bool,
}

/// Renders `steps` of `image` with `depth` into `writer`, the first and last `hold` more
/// times (rendered once), calling `frame` after each frame; returns each frame's record.
/// Each step is dropped once its frame is written: its simulator holds that frame's PSFs,
/// which no later frame uses.
pub fn play(
    steps: Vec<Step>,
    image: &LinearImage,
    depth: &DepthMap,
    hold: usize,
    writer: &mut vsi_io::video::VideoWriter,
    frame: &dyn Fn(),
    cancel: &AtomicBool,
) -> Result<Vec<serde_json::Value>> {
    let progress = Cancel {
        inner: Silent,
        flag: cancel,
    };
    let mut frames_json = Vec::new();
    let mut index = 0u64;
    let last = steps.len() - 1;
    let mut previous: Option<render::Simulation> = None;
    for (k, step) in steps.into_iter().enumerate() {
        let rendered = match previous.take() {
            Some(p) if step.repeat => p,
            _ => step
                .simulator
                .render(image, depth, &progress)
                .map_err(flag_error)
                .with_context(|| format!("frame {index}"))?,
        };
        let r = previous.insert(rendered);
        // The end pictures stand still for the holds.
        let copies = if k == 0 || k == last { hold + 1 } else { 1 };
        for c in 0..copies {
            let meta = clip::frame_meta(index, image.arcmin_per_px());
            writer.push(index, r.image.channels(), &meta)?;
            frames_json.push(serde_json::json!({
                "frame": index,
                "position": step.position,
                "setting": step.setting,
                "hold": copies > 1 && !(k == 0 && c == hold || k == last && c == 0),
                "planes": r.planes_d.len(),
                "repeats_previous": c > 0 || step.repeat,
                "seconds_psf": if c == 0 && !step.repeat { r.seconds_psf } else { 0.0 },
                "seconds_layers": if c == 0 && !step.repeat { r.seconds_layers } else { 0.0 },
            }));
            index += 1;
            frame();
        }
    }
    Ok(frames_json)
}

/// The straylight of a morph at `s` (0 before, 1 after): two measured values blend in
/// log10(s), as the meter reports them; otherwise the nearer end's.
fn morph_straylight(
    before: Option<Straylight>,
    after: Option<Straylight>,
    s: f64,
) -> Option<Straylight> {
    match (before, after) {
        (Some(Straylight::LogS(a)), Some(Straylight::LogS(b))) => {
            Some(Straylight::LogS(a + s * (b - a)))
        }
        _ if s < 0.5 => before,
        _ => after,
    }
}

/// The steps of a focus pull of `eye` from vergence `from_d` to `to_d` (diopters) at the
/// eased `positions`, with `base`'s options and `age_years` for the amplitude.
pub fn focus_pull(
    eye: &Eye,
    base: &SimulateOptions,
    (from_d, to_d): (f64, f64),
    age_years: Option<f64>,
    positions: &[f64],
) -> Result<Vec<Step>> {
    let mut last_accommodation = None;
    positions
        .iter()
        .map(|&s| {
            let v = from_d + s * (to_d - from_d);
            let distance_m = if v == 0.0 { f64::INFINITY } else { 1.0 / v };
            let opts = SimulateOptions {
                accommodation: Accommodation::Fixate {
                    distance_m,
                    age_years,
                },
                ..base.clone()
            };
            let simulator = Simulator::new(eye, &opts)
                .map_err(flag_error)
                .with_context(|| format!("eye {:?}", eye.name))?;
            let a = simulator.optics().accommodation_d;
            Ok(Step {
                position: s,
                setting: serde_json::json!({
                    "fixate_m": if v == 0.0 { None } else { Some(distance_m) },
                    "fixate_D": v,
                    "accommodation_D": a,
                }),
                simulator,
                repeat: last_accommodation.replace(a) == Some(a),
            })
        })
        .collect()
}

/// The eased positions of `moving` frames (0 to 1).
pub fn positions(ease: Ease, moving: usize) -> Vec<f64> {
    (0..moving)
        .map(|k| ease.at(k as f64 / (moving - 1) as f64))
        .collect()
}

/// Runs `vsi animate`.
pub fn run(cmd: &AnimateCommand) -> Result<()> {
    run_cancellable(cmd, &AtomicBool::new(false))
}

/// [`run`], stopping between the planes of a frame once `cancel` is set (a web client that
/// went away); nothing is written then.
pub fn run_cancellable(cmd: &AnimateCommand, cancel: &AtomicBool) -> Result<()> {
    let (common, kind) = match cmd {
        AnimateCommand::FocusPull(a) => (&a.common, "focus-pull"),
        AnimateCommand::Pupil(a) => (&a.common, "pupil"),
        AnimateCommand::Morph(a) => (&a.common, "morph"),
    };
    let start = Instant::now();
    let t = &common.timing;
    let out = common
        .out
        .plan(t.fps, None)?
        .with_display(&common.display)?;
    let fps = out.settings.fps;
    if !(t.seconds.is_finite() && t.seconds > 0.0 && t.seconds <= MAX_SECONDS) {
        bail!(
            "--seconds must be above 0 and at most {MAX_SECONDS}, got {}",
            t.seconds
        );
    }
    if !(t.hold_s.is_finite() && (0.0..=MAX_SECONDS).contains(&t.hold_s)) {
        bail!("--hold-s must be 0 to {MAX_SECONDS}, got {}", t.hold_s);
    }
    let moving = (t.seconds * fps).round() as usize;
    if moving < 2 {
        bail!(
            "--seconds {} at --fps {fps} is {moving} frame(s): an animation needs at least its two ends; give more --seconds",
            t.seconds
        );
    }
    let hold = (t.hold_s * fps).round() as usize;
    let total = moving + 2 * hold;
    if total > vsi_io::video::MAX_FRAMES {
        bail!(
            "{total} frames at --fps {fps} is more than the {} an animation may have",
            vsi_io::video::MAX_FRAMES
        );
    }
    let p = &common.picture;
    let mut files = super::outputs::Files::new();
    files.input("--image", &p.image);
    if let Some(d) = &p.depth {
        files.input("--depth", d);
    }
    let reading = p.depth_flags.reading(common.quiet)?;
    let angular = p.angular.angular()?;
    let positions = positions(t.ease, moving);
    let checked = steps(cmd, common, &positions, None)?;

    let decoded = read_image(&p.image)?;
    let (w, h) = (decoded.width, decoded.height);
    let arcmin = view::picture_arcmin(angular, decoded.angular, (w, h), &p.image, common.quiet)?;
    common.sim.check_memory(w, h, 1)?;
    let image = LinearImage::new(w, h, arcmin, decoded.channels)?;
    // With --pupil-mm auto the steps were checked at the measured pupil; the picture's light
    // now sets the pupil of every frame.
    let adapted = if common.sim.pupils(1)?[0] == PupilArg::Auto {
        Some(super::light::pupil_from_light(
            checked[0].simulator.eye(),
            &common.sim.light,
            common.sim.ages(1)?[0],
            &image,
            common.quiet,
        )?)
    } else {
        None
    };
    let steps = match &adapted {
        Some(p) => steps(cmd, common, &positions, Some(p.pupil_mm))?,
        None => checked,
    };
    let depth = match (p.depth_flags.distance_m, &p.depth) {
        (Some(m), _) => DepthMap::uniform(w, h, view::flat_diopters(m)? as f32)?,
        (None, Some(path)) => reading.read(path, w, h)?,
        (None, None) => unreachable!("clap requires --depth or --distance-m"),
    };

    out.check_memory(w, h, total, common.sim.memory_limit()?)?;
    let bar = FrameBar::new(common.quiet, total);
    let mut writer = out.create(w, h, total)?;
    let optics = steps[0].simulator.optics();
    let light = serde_json::json!({
        "luminance_cd_m2": common.sim.light.luminance()?,
        "straylight": optics.straylight.as_ref().map(|s| s.describe()),
        "scattered_fraction": optics.scattered_fraction,
        "starburst": optics.starburst,
        "pupil_mm": optics.pupil_mm,
        "correction": super::correct_args::json(&optics.correction),
        "pupil_from_light": adapted.as_ref().map(super::light::pupil_json),
    });
    let (eye, colour) = (
        optics.eye.clone(),
        if optics.channels.len() == 3 {
            "rgb"
        } else {
            "mono"
        },
    );
    let frames_json = play(
        steps,
        &image,
        &depth,
        hold,
        &mut writer,
        &|| bar.frame(),
        cancel,
    )?;
    let fps_run = bar.finish(total);
    let json = serde_json::json!({
        "vsi_version": env!("CARGO_PKG_VERSION"),
        "animation": kind,
        "image": p.image.display().to_string(),
        "depth": p.depth_flags.describe(p.depth.as_ref().map(|d| d.display().to_string()).as_deref()),
        "width": w,
        "height": h,
        "arcmin_per_px": arcmin,
        "fov_deg": AngularSize::fov_deg_of(arcmin, w),
        "fps": fps,
        "display": out.display_record(),
        "light": light,
        "seconds_moving": t.seconds,
        "hold_s": t.hold_s,
        "ease": format!("{:?}", t.ease).to_lowercase(),
        "eye": eye,
        "colour": colour,
        "seconds": start.elapsed().as_secs_f64(),
        "frames": frames_json,
    });
    let summary = out.finish(writer, json)?;
    if !common.quiet {
        println!(
            "animate {kind}: {} frames ({w} x {h} px, {:.1} s at {fps} fps) in {:.1} s ({fps_run:.2} frames/s) -> {}",
            summary.frames,
            total as f64 / fps,
            start.elapsed().as_secs_f64(),
            common.out.text()
        );
    }
    Ok(())
}

/// The distinct frames of an animation, each with its simulator; every setting checked
/// before the picture is read.
fn steps(
    cmd: &AnimateCommand,
    common: &CommonArgs,
    positions: &[f64],
    pupil_mm: Option<f64>,
) -> Result<Vec<Step>> {
    let sim = &common.sim;
    let mut base = sim.options(1, Method::Auto)?.remove(0);
    if pupil_mm.is_some() {
        base.pupil_mm = pupil_mm;
    }
    let resolve = |spec: &str| -> Result<Eye> {
        common
            .eye_source
            .resolve(spec)
            .with_context(|| format!("eye {spec:?}"))
    };
    let simulator = |eye: &Eye, opts: &SimulateOptions| {
        Simulator::new(eye, opts)
            .map_err(flag_error)
            .with_context(|| format!("eye {:?}", eye.name))
    };
    match cmd {
        AnimateCommand::FocusPull(a) => {
            if sim.accommodation_d.is_some() || sim.fixate_m.is_some() {
                bail!("focus-pull sets the fixation itself: give --from-m and --to-m, not --fixate-m or --accommodation-D");
            }
            let from = view::distance_d("--from-m", a.from_m)?;
            let to = view::distance_d("--to-m", a.to_m)?;
            let age_years = match base.accommodation {
                Accommodation::Fixate { age_years, .. } => age_years,
                _ => None,
            };
            let eye = resolve(&a.eye)?;
            focus_pull(&eye, &base, (from, to), age_years, positions)
        }
        AnimateCommand::Pupil(a) => {
            if sim.pupil_mm.is_some() {
                bail!("pupil sets the pupil itself: give --from-mm and --to-mm, not --pupil-mm");
            }
            let eye = resolve(&a.eye)?;
            for (flag, mm) in [("--from-mm", a.from_mm), ("--to-mm", a.to_mm)] {
                let opts = SimulateOptions {
                    pupil_mm: Some(mm),
                    ..base.clone()
                };
                Simulator::new(&eye, &opts).map_err(|e| anyhow::anyhow!("{flag} {mm}: {e}"))?;
            }
            positions
                .iter()
                .map(|&s| {
                    let mm = a.from_mm + s * (a.to_mm - a.from_mm);
                    let opts = SimulateOptions {
                        pupil_mm: Some(mm),
                        ..base.clone()
                    };
                    Ok(Step {
                        position: s,
                        setting: serde_json::json!({ "pupil_mm": mm }),
                        simulator: simulator(&eye, &opts)?,
                        repeat: false,
                    })
                })
                .collect()
        }
        AnimateCommand::Morph(a) => {
            let before = resolve(&a.eye)?;
            let after = resolve(&a.after)?;
            let morph = Morph::new(&before.wavefront, &after.wavefront)
                .with_context(|| format!("eyes {:?} and {:?}", before.name, after.name))?;
            positions
                .iter()
                .map(|&s| {
                    let eye = Eye {
                        name: format!("{} to {}", before.name, after.name),
                        source: before.source.clone(),
                        side: before.side,
                        wavefront: morph.at(s)?,
                        straylight: morph_straylight(before.straylight, after.straylight, s),
                    };
                    Ok(Step {
                        position: s,
                        setting: serde_json::json!({
                            "morph": s,
                            "pupil_mm": morph.start().pupil_diameter_mm(),
                            "rms_um": eye.wavefront.rms_um(),
                        }),
                        simulator: simulator(&eye, &base)?,
                        repeat: false,
                    })
                })
                .collect()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::Ease;

    #[test]
    fn easing_starts_and_ends_where_it_should() {
        for e in [Ease::Smooth, Ease::Linear] {
            assert_eq!(e.at(0.0), 0.0);
            assert!((e.at(1.0) - 1.0).abs() < 1e-12);
            assert!((e.at(0.5) - 0.5).abs() < 1e-12);
        }
        // Smooth starts slowly.
        assert!(Ease::Smooth.at(0.1) < 0.1);
    }
}
