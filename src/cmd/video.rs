//! `vsi video`: what an eye sees of a clip with depth, frame by frame; `vsi video join`: the
//! frames of a sharded run as one clip.
//!
//! Frames are numbered from 0 in clip order (a sequence's sorted files, an MP4's samples);
//! `--frames-range` and `--shard` select by that number and a sequence output names each
//! frame by it, so the parts of a sharded run join into the clip an unsharded run writes.
//! Every eye is one simulator for the whole clip: frames with the same optics and sampling
//! share its PSFs. With a depth map per frame, the simulators first compute the PSFs of every
//! plane any frame of the clip uses ([`render::Simulator::prepare`]), so that a frame's pixels
//! do not depend on which frames were rendered before it: a shard's frames are byte for byte
//! those of the whole run.

use std::collections::HashSet;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{bail, Context, Result};
use clap::{Args, Subcommand};
use raster::AngularSize;
use render::simulator::Silent;
use render::{DepthMap, LinearImage};
use vsi_io::image_file::{read_image, DecodedImage};
use vsi_io::video::{FramePattern, Mp4Reader, VideoOutput};

use super::clip::{self, ClipOutput, ClipOutputArgs, FrameBar};
use super::report::EyeReport;
use super::sim_args::{flag_error, SimArgs};
use super::view::{self, AngularArgs, CompareArgs, DepthReading, Eyes};

/// Arguments of `vsi video`.
#[derive(Debug, Args)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
pub struct VideoArgs {
    #[command(subcommand)]
    pub command: Option<VideoCommand>,
    /// Eye: a preset name or an eye file (.json, .toml, or a .csv coefficient table).
    #[arg(required = true)]
    pub eye: Option<String>,
    /// Colour frames: a numbered sequence, 'in/%04d.png' (printf-style) or a folder, of any
    /// image format vsi render reads.
    #[arg(long, value_name = "PATTERN", conflicts_with = "input")]
    pub frames: Option<String>,
    /// Colour frames: an H.264 MP4 clip.
    #[arg(long, value_name = "CLIP")]
    pub input: Option<PathBuf>,
    /// One depth map per frame: a numbered sequence ('depth/%04d.exr' or a folder) of any
    /// depth format vsi render reads.
    #[arg(long, value_name = "PATTERN", conflicts_with_all = ["depth", "distance_m"])]
    pub depth_frames: Option<String>,
    /// One depth map for every frame (a fixed camera).
    #[arg(long, conflicts_with = "distance_m")]
    pub depth: Option<PathBuf>,
    #[command(flatten)]
    pub depth_flags: super::view::DepthFlags,
    #[command(flatten)]
    pub angular: AngularArgs,
    #[command(flatten)]
    pub sim: SimArgs,
    #[command(flatten)]
    pub eye_source: super::eye_source::EyeSourceArgs,
    #[command(flatten)]
    pub compare: CompareArgs,
    #[command(flatten)]
    pub display: super::display::DisplayArgs,
    /// Frame rate of the output [default: the input clip's; 30 for a sequence].
    #[arg(long, allow_negative_numbers = true)]
    pub fps: Option<f64>,
    /// Only frames A to B-1, counted from 0 ("A:" or ":B" for the rest).
    #[arg(long, value_name = "A:B")]
    pub frames_range: Option<String>,
    /// Only the frames whose number modulo N is I (one task of a job array); writes a
    /// sequence, which vsi video join encodes with the other shards'.
    #[arg(long, value_name = "I/N")]
    pub shard: Option<String>,
    /// No progress bar and no summary line.
    #[arg(long)]
    pub quiet: bool,
    #[command(flatten)]
    pub out: ClipOutputArgs,
}

/// Subcommands of `vsi video`.
#[derive(Debug, Subcommand)]
pub enum VideoCommand {
    /// Encode the frames of several sequences (the shards of one run) as one clip.
    Join(super::video_join::JoinArgs),
}

/// Where the colour frames come from.
enum Colour {
    /// A numbered sequence: (number, file).
    Frames(Vec<(u64, PathBuf)>),
    /// An MP4 clip.
    Mp4 {
        reader: Box<Mp4Reader>,
        path: PathBuf,
    },
}

impl Colour {
    fn len(&self) -> usize {
        match self {
            Colour::Frames(f) => f.len(),
            Colour::Mp4 { reader, .. } => reader.frame_count(),
        }
    }

    /// Frame `pos` (the next one asked for, in order), decoded when `wanted`; `None` for a
    /// frame passed over (an MP4's must still be decoded, a file's need not be read).
    fn frame(&mut self, pos: usize, wanted: bool) -> Result<Option<(DecodedImage, String)>> {
        match self {
            Colour::Frames(files) => {
                if !wanted {
                    return Ok(None);
                }
                let path = &files[pos].1;
                Ok(Some((read_image(path)?, path.display().to_string())))
            }
            Colour::Mp4 { reader, path } => {
                let frame = reader.next_frame()?.with_context(|| {
                    format!("{}: frame {pos} is missing at the end", path.display())
                })?;
                Ok(wanted.then(|| (frame, format!("{} frame {pos}", path.display()))))
            }
        }
    }
}

/// Where the depth comes from.
enum Depths {
    /// One map per frame: (number, file).
    Frames(Vec<(u64, PathBuf)>),
    /// One map for every frame.
    One(PathBuf),
    /// A flat scene this many metres away.
    Flat(f64),
}

/// Lists a sequence, named by its flag in errors.
fn list(flag: &str, text: &str) -> Result<(FramePattern, Vec<(u64, PathBuf)>)> {
    let pattern = FramePattern::parse(text).with_context(|| format!("{flag} {text:?}"))?;
    let files = pattern.list().with_context(|| format!("{flag} {text:?}"))?;
    Ok((pattern, files))
}

/// Everything `vsi video` will do, checked before a frame is decoded.
struct Plan {
    eyes: Eyes,
    out: ClipOutput,
    colour: Colour,
    depths: Depths,
    reading: DepthReading,
    selected: Vec<usize>,
    angular: Option<AngularSize>,
    shard: Option<(u64, u64)>,
}

impl Plan {
    fn new(args: &VideoArgs) -> Result<Plan> {
        let eye = args.eye.as_deref().expect("clap requires the eye");
        let mut files = super::outputs::Files::new();
        files.input("eye", Path::new(eye));
        if let Some(c) = &args.compare.compare {
            files.input("--compare", Path::new(c));
        }
        let colour = match (&args.frames, &args.input) {
            (Some(text), _) => Colour::Frames(list("--frames", text)?.1),
            (None, Some(path)) => {
                files.input("--input", path);
                Colour::Mp4 {
                    reader: Box::new(Mp4Reader::open(path)?),
                    path: path.clone(),
                }
            }
            (None, None) => {
                bail!("give the clip's colour frames: --frames 'in/%04d.png' or --input clip.mp4")
            }
        };
        let n = colour.len();
        let depths = match (&args.depth_frames, &args.depth, args.depth_flags.distance_m) {
            (Some(text), ..) => {
                let (_, d) = list("--depth-frames", text)?;
                if d.len() != n {
                    bail!(
                        "--depth-frames {text:?} has {} frames, the clip {n}: give one depth map per frame (or one --depth for all)",
                        d.len()
                    );
                }
                Depths::Frames(d)
            }
            (None, Some(path), _) => {
                files.input("--depth", path);
                Depths::One(path.clone())
            }
            (None, None, Some(m)) => Depths::Flat(m),
            (None, None, None) => bail!(
                "give the clip's depth: --depth-frames 'depth/%04d.exr' (one per frame), --depth MAP (one for all) or --distance-m M"
            ),
        };
        let shard = args.shard.as_deref().map(clip::shard).transpose()?;
        let range = match &args.frames_range {
            Some(t) => clip::frames_range(t, n)?,
            None => 0..n,
        };
        let selected: Vec<usize> = range
            .filter(|&i| shard.is_none_or(|(s, k)| i as u64 % k == s))
            .collect();
        let fps = match (args.fps, &colour) {
            (Some(f), _) => f,
            (None, Colour::Mp4 { reader, .. }) => reader.fps(),
            (None, Colour::Frames(_)) => clip::DEFAULT_FPS,
        };
        let out = args.out.plan(fps, shard)?.with_display(&args.display)?;
        if let VideoOutput::Sequence { pattern, .. } = &out.output {
            let mut inputs: Vec<&[(u64, PathBuf)]> = Vec::new();
            if let Colour::Frames(f) = &colour {
                inputs.push(f);
            }
            if let Depths::Frames(f) = &depths {
                inputs.push(f);
            }
            no_frame_overwritten(pattern, &selected, &inputs)?;
        }
        let reading = args.depth_flags.reading(args.quiet)?;
        let angular = args.angular.angular()?;
        if angular.is_none() && matches!(colour, Colour::Mp4 { .. }) {
            bail!("an MP4 does not say its angular size: give --fov-deg, --arcmin-per-px, --focal-px, --focal-mm with --sensor-mm, or --display-ppi with --viewing-distance-m");
        }
        let eyes = Eyes::resolve(eye, &args.eye_source, &args.compare, &args.sim)?;
        Ok(Plan {
            eyes,
            out,
            colour,
            depths,
            reading,
            selected,
            angular,
            shard,
        })
    }
}

/// Refuses an output sequence whose frames `selected` would overwrite one of the input
/// sequences' files.
pub fn no_frame_overwritten(
    pattern: &FramePattern,
    selected: &[usize],
    input_sequences: &[&[(u64, PathBuf)]],
) -> Result<()> {
    let canonical = |p: &Path| p.canonicalize().ok();
    let inputs: HashSet<PathBuf> = input_sequences
        .iter()
        .flat_map(|seq| seq.iter().filter_map(|(_, p)| canonical(p)))
        .collect();
    for &i in selected {
        let out = pattern.path(i as u64);
        if let Some(c) = canonical(&out) {
            if inputs.contains(&c) {
                bail!(
                    "-o: frame {i} would be written to {}, one of the clip's input frames",
                    out.display()
                );
            }
        }
    }
    Ok(())
}

/// The depth planes each simulator uses over every depth frame of the clip.
fn clip_planes(
    files: &[(u64, PathBuf)],
    reading: &DepthReading,
    (w, h): (usize, usize),
    sims: &[std::sync::Arc<render::Simulator>],
    bar: &FrameBar,
) -> Result<Vec<Vec<f64>>> {
    let mut planes = vec![Vec::new(); sims.len()];
    for (i, (_, path)) in files.iter().enumerate() {
        bar.message(&format!("depth planes, frame {i}"));
        let depth = reading.read(path, w, h)?;
        for (p, sim) in planes.iter_mut().zip(sims) {
            let used = sim
                .plan(&depth)
                .map_err(flag_error)
                .with_context(|| format!("{}", path.display()))?;
            p.extend(used);
            // Kept sorted and unique as it grows, so its size stays that of the clip's planes.
            p.sort_by(f64::total_cmp);
            p.dedup();
        }
    }
    Ok(planes)
}

/// Runs `vsi video`.
pub fn run(args: &VideoArgs) -> Result<()> {
    if let Some(VideoCommand::Join(j)) = &args.command {
        return super::video_join::run(j);
    }
    let start = Instant::now();
    let mut plan = Plan::new(args)?;
    let n = plan.colour.len();
    let bar = FrameBar::new(args.quiet, plan.selected.len());
    let last = plan.selected.last().copied();
    let wanted: HashSet<usize> = plan.selected.iter().copied().collect();
    let mut writer = None;
    let mut size = None;
    let mut arcmin = 0.0;
    let mut fixed_depth: Option<DepthMap> = None;
    let mut frames_json = Vec::new();
    let mut eye_reports: Vec<EyeReport> = Vec::new();
    // An auto pupil is set by the clip's first frame, whichever frames this run renders, so
    // that the shards of a clip see it with one pupil.
    let needs_light = plan.eyes.needs_light();
    for pos in 0..last.map_or(0, |l| l + 1) {
        let want = wanted.contains(&pos);
        let Some((decoded, source)) = plan.colour.frame(pos, want || (pos == 0 && needs_light))?
        else {
            continue;
        };
        let (w, h) = (decoded.width, decoded.height);
        if pos == 0 && needs_light {
            let a = view::picture_arcmin(
                plan.angular,
                decoded.angular,
                (w, h),
                Path::new(&source),
                true,
            )?;
            let first = LinearImage::new(w, h, a, decoded.channels.clone())?;
            plan.eyes.adapt(&first, &args.sim, args.quiet)?;
            if !want {
                continue;
            }
        }
        let sims = &plan.eyes.simulators;
        match size {
            None => {
                arcmin = view::picture_arcmin(
                    plan.angular,
                    decoded.angular,
                    (w, h),
                    Path::new(&source),
                    args.quiet,
                )?;
                args.sim.check_memory(w, h, sims.len())?;
                match &plan.depths {
                    Depths::Frames(files) => {
                        let planes = clip_planes(files, &plan.reading, (w, h), sims, &bar)?;
                        bar.message("PSFs");
                        for (sim, planes) in sims.iter().zip(&planes) {
                            sim.prepare(planes, arcmin, &Silent).map_err(flag_error)?;
                        }
                    }
                    Depths::One(path) => fixed_depth = Some(plan.reading.read(path, w, h)?),
                    Depths::Flat(m) => {
                        fixed_depth = Some(DepthMap::uniform(
                            w,
                            h,
                            view::flat_diopters(*m)? as f32,
                        )?)
                    }
                }
                bar.message("");
                size = Some((w, h));
            }
            Some(first) if first != (w, h) => bail!(
                "{source} is {w} x {h} px, the clip's first frame {} x {}: every frame must be one size",
                first.0,
                first.1
            ),
            Some(_) => {}
        }
        let depth_file = match &plan.depths {
            Depths::Frames(files) => Some(&files[pos].1),
            _ => None,
        };
        let read_depth;
        let depth = match depth_file {
            Some(path) => {
                read_depth = plan.reading.read(path, w, h)?;
                &read_depth
            }
            None => fixed_depth.as_ref().expect("read with the first frame"),
        };
        let image = LinearImage::new(w, h, arcmin, decoded.channels)?;
        let mut pictures = Vec::new();
        let mut per_eye = Vec::new();
        for (i, sim) in sims.iter().enumerate() {
            let r = sim
                .render(&image, depth, &Silent)
                .map_err(flag_error)
                .with_context(|| format!("{source}: eye {:?}", sim.optics().eye))?;
            per_eye.push(serde_json::json!({
                "planes": r.planes_d.len(),
                "psfs_computed": r.psfs_computed,
                "seconds_psf": r.seconds_psf,
                "seconds_layers": r.seconds_layers,
            }));
            if eye_reports.len() < sims.len() {
                eye_reports.push(EyeReport::new(
                    sim,
                    &r,
                    &plan.eyes.labels[i],
                    plan.eyes.adapted[i].as_ref(),
                ));
            }
            pictures.push(r.image);
        }
        let picture = view::join_sides(pictures, &plan.eyes.labels)?;
        // The writer (and its H.264 encoder) is made once, for the first frame's size.
        let w_out = match &mut writer {
            Some(w) => w,
            None => {
                let (pw, ph, n_out) = (picture.width(), picture.height(), plan.selected.len());
                plan.out
                    .check_memory(pw, ph, n_out, args.sim.memory_limit()?)?;
                writer.insert(plan.out.create(pw, ph, n_out)?)
            }
        };
        w_out.push(
            pos as u64,
            picture.channels(),
            &clip::frame_meta(pos as u64, arcmin),
        )?;
        frames_json.push(serde_json::json!({
            "frame": pos,
            "image": source,
            "depth": depth_file.map(|p| p.display().to_string()),
            "eyes": per_eye,
        }));
        bar.frame();
    }
    // The first frame's report counted only that frame's PSFs; the clip's are these.
    for (report, sim) in eye_reports.iter_mut().zip(&plan.eyes.simulators) {
        report.psfs_computed = sim.psfs_computed();
    }
    let frames = frames_json.len();
    let fps_run = bar.finish(frames);
    let Some(writer) = writer else {
        if !args.quiet {
            println!("video: no frames selected of the clip's {n}; nothing written");
        }
        return Ok(());
    };
    let (w, h) = size.expect("a frame was rendered");
    let json = serde_json::json!({
        "vsi_version": env!("CARGO_PKG_VERSION"),
        "frames_in_clip": n,
        "frames_range": args.frames_range,
        "shard": plan.shard.map(|(i, k)| format!("{i}/{k}")),
        "width": w,
        "height": h,
        "arcmin_per_px": arcmin,
        "fov_deg": AngularSize::fov_deg_of(arcmin, w),
        "fps": plan.out.settings.fps,
        "display": plan.out.display_record(),
        "depth": match &plan.depths {
            Depths::Frames(_) => args.depth_flags.describe(Some("one map per frame")),
            Depths::One(p) => args.depth_flags.describe(Some(&format!("{} for every frame", p.display()))),
            Depths::Flat(m) => format!("flat at {m} m"),
        },
        "eyes": eye_reports,
        "luminance_cd_m2": args.sim.light.luminance()?,
        "psfs_computed": plan.eyes.simulators.iter().map(|s| s.psfs_computed()).sum::<usize>(),
        "seconds": start.elapsed().as_secs_f64(),
        "frames_per_second_rendered": fps_run,
        "frames": frames_json,
    });
    let summary = plan.out.finish(writer, json)?;
    if !args.quiet {
        let seen: Vec<&str> = plan.eyes.labels.iter().map(String::as_str).collect();
        println!(
            "video: {} frames ({w} x {h} px, {arcmin:.3} arcmin/px) seen by {}, {:.1} s ({fps_run:.2} frames/s) -> {}",
            summary.frames,
            seen.join(" beside "),
            start.elapsed().as_secs_f64(),
            args.out.text()
        );
    }
    Ok(())
}
