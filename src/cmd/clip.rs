//! What `vsi video` and `vsi animate` share: where the frames go (an H.264 MP4, an animated
//! PNG, or a numbered sequence), the sidecar that records every frame's settings, and a
//! progress bar counted in frames.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{anyhow, bail, Result};
use clap::Args;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use vsi_io::image_file::{ImageMeta, PngDepth};
use vsi_io::video::{EncodeSettings, VideoOutput, VideoSummary, VideoWriter};

use super::display::DisplayArgs;
use crate::exit::Failure;

/// Highest frame rate accepted (frames per second).
pub const MAX_FPS: f64 = 240.0;
/// Frame rate of a numbered sequence when --fps is not given.
pub const DEFAULT_FPS: f64 = 30.0;
/// Lowest and highest H.264 bit rates accepted (bits per second).
const BITRATE_RANGE_BPS: (f64, f64) = (1e4, 1e9);
/// Name of a frame sequence's sidecar, in its folder.
const SEQUENCE_SIDECAR: &str = "vsi-video";

/// The output flags of a clip.
#[derive(Debug, Clone, Args)]
pub struct ClipOutputArgs {
    /// Output: .mp4 (H.264), .apng (or .png with --apng), or a numbered frame sequence such
    /// as 'out/%04d.png' (.png, .exr or .npy; the folder is created). The settings of every
    /// frame go to OUT.json (a sequence's to vsi-video.json in its folder).
    #[arg(short = 'o', long = "output", value_name = "OUT", required = true)]
    pub output: Option<String>,
    /// Write an animated PNG to a .png output.
    #[arg(long)]
    pub apng: bool,
    /// H.264 bit rate in bits per second, e.g. 8M or 2500k [default: about 0.2 bits per
    /// pixel per frame, visually transparent].
    #[arg(long, value_name = "RATE")]
    pub bitrate: Option<String>,
    /// PNG bits per channel (frame sequences and animated PNG).
    #[arg(long, default_value_t = 8, value_parser = clap::value_parser!(u8).range(8..=16))]
    pub bit_depth: u8,
}

/// A checked output: where, how, and the sidecar's path.
#[derive(Debug, Clone)]
pub struct ClipOutput {
    /// Where the frames go.
    pub output: VideoOutput,
    /// How they are encoded.
    pub settings: EncodeSettings,
    /// The sidecar JSON.
    pub sidecar: PathBuf,
}

/// `8M`, `2500k`, `1.5e6` as bits per second.
fn parse_bitrate(text: &str) -> Result<u32> {
    let t = text.trim();
    let (num, scale) = match t.chars().last().map(|c| c.to_ascii_lowercase()) {
        Some('k') => (&t[..t.len() - 1], 1e3),
        Some('m') => (&t[..t.len() - 1], 1e6),
        Some('g') => (&t[..t.len() - 1], 1e9),
        _ => (t, 1.0),
    };
    let v: f64 = num
        .trim()
        .parse()
        .map_err(|_| anyhow!("--bitrate {text:?}: give bits per second such as 8M or 2500k"))?;
    let bps = v * scale;
    let (lo, hi) = BITRATE_RANGE_BPS;
    if !(lo..=hi).contains(&bps) {
        bail!("--bitrate {text:?}: must be {lo} to {hi} bits per second, got {bps}");
    }
    Ok(bps as u32)
}

/// A frame rate, checked.
pub fn check_fps(fps: f64) -> Result<f64> {
    if !(fps.is_finite() && fps > 0.0 && fps <= MAX_FPS) {
        bail!("--fps must be above 0 and at most {MAX_FPS}, got {fps}");
    }
    Ok(fps)
}

impl ClipOutputArgs {
    /// `-o` as given.
    pub fn text(&self) -> &str {
        self.output.as_deref().expect("clap requires -o")
    }

    /// The output these flags describe at `fps`; `shard` (I, N) names the sidecar of one
    /// shard of a sequence, so that shards writing into one folder keep their own.
    pub fn plan(&self, fps: f64, shard: Option<(u64, u64)>) -> Result<ClipOutput> {
        let output = VideoOutput::parse(self.text(), self.apng)?;
        if shard.is_some() && !matches!(output, VideoOutput::Sequence { .. }) {
            bail!(
                "--shard writes a frame sequence, not -o {:?}: give -o 'part-I/%04d.png' and join the parts with vsi video join",
                self.text()
            );
        }
        let sidecar = match &output {
            VideoOutput::Mp4(p) | VideoOutput::Apng(p) => p.with_extension("json"),
            VideoOutput::Sequence { pattern, .. } => {
                let folder = pattern.path(0).parent().map(Path::to_path_buf);
                let name = match shard {
                    Some((i, n)) => format!("{SEQUENCE_SIDECAR}-shard-{i}-of-{n}.json"),
                    None => format!("{SEQUENCE_SIDECAR}.json"),
                };
                folder.unwrap_or_default().join(name)
            }
        };
        if let VideoOutput::Mp4(p) | VideoOutput::Apng(p) = &output {
            let mut files = super::outputs::Files::new();
            files.output("-o", p)?;
            files.output("the settings sidecar", &sidecar)?;
        }
        let png_depth = match self.bit_depth {
            8 => PngDepth::Eight,
            16 => PngDepth::Sixteen,
            b => bail!("--bit-depth must be 8 or 16, got {b}"),
        };
        if self.bit_depth != 8 && matches!(output, VideoOutput::Mp4(_)) {
            bail!("--bit-depth is for PNG frames; H.264 MP4 is 8-bit");
        }
        let bitrate_bps = self.bitrate.as_deref().map(parse_bitrate).transpose()?;
        if bitrate_bps.is_some() && !matches!(output, VideoOutput::Mp4(_)) {
            bail!("--bitrate is for .mp4 output, not -o {:?}", self.text());
        }
        Ok(ClipOutput {
            output,
            settings: EncodeSettings {
                fps: check_fps(fps)?,
                bitrate_bps,
                png_depth,
                // Clip at 1, which leaves frames that are display values already (`vsi video
                // join`'s) as they are; `with_display` sets another.
                display: Default::default(),
            },
            sidecar,
        })
    }
}

/// Something that cannot be written: exit 1, not bad input.
fn failure(e: impl std::fmt::Display) -> anyhow::Error {
    anyhow::Error::new(Failure(e.to_string()))
}

/// Bytes an animated PNG may hold per pixel of each frame until it is written: its frames
/// uncompressed at 8 bits, the worst case of PNG compression (16 bits doubles it).
const APNG_BYTES_PER_PIXEL: u64 = 3;

impl ClipOutput {
    /// The output with the map `display` gives for its frames (checked: the flags are
    /// refused for EXR and NPY frames, which stay linear).
    pub fn with_display(mut self, display: &DisplayArgs) -> Result<ClipOutput> {
        self.settings.display = display.for_video(&self.output)?.unwrap_or_default();
        Ok(self)
    }

    /// The sidecar's record of the frames' map: `null` for EXR and NPY frames.
    pub fn display_record(&self) -> serde_json::Value {
        let linear = matches!(
            self.output,
            VideoOutput::Sequence { kind, .. } if kind != vsi_io::image_file::OutputKind::Png
        );
        super::display::record((!linear).then_some(self.settings.display))
    }

    /// Refuses, before any frame, an animated PNG whose frames might not fit in `limit`
    /// bytes of memory (an APNG is kept whole until it is written; an MP4 holds only its
    /// compressed stream, a sequence nothing).
    pub fn check_memory(
        &self,
        width: usize,
        height: usize,
        frames: usize,
        limit: u64,
    ) -> Result<()> {
        if !matches!(self.output, VideoOutput::Apng(_)) {
            return Ok(());
        }
        let depth = match self.settings.png_depth {
            PngDepth::Eight => 1,
            PngDepth::Sixteen => 2,
        };
        let need = (width as u64 * height as u64)
            .saturating_mul(frames as u64)
            .saturating_mul(APNG_BYTES_PER_PIXEL * depth);
        if need > limit {
            bail!(
                "an animated PNG of {frames} frames of {width} x {height} px may need up to {} of memory before it is written, more than the {} allowed (--max-memory): write .mp4 or a frame sequence",
                super::sim_args::bytes_text(need),
                super::sim_args::bytes_text(limit)
            );
        }
        Ok(())
    }

    /// Opens the writer for `frames` frames of `width x height`.
    pub fn create(&self, width: usize, height: usize, frames: usize) -> Result<VideoWriter> {
        Ok(VideoWriter::create(
            &self.output,
            width,
            height,
            frames,
            &self.settings,
        )?)
    }

    /// Finishes the writer, then writes the sidecar `json` (with the summary's figures).
    pub fn finish(&self, writer: VideoWriter, mut json: serde_json::Value) -> Result<VideoSummary> {
        let summary = writer.finish().map_err(failure)?;
        json["frames_written"] = summary.frames.into();
        json["bytes"] = summary.bytes.into();
        if let Some((w, h)) = summary.padded {
            json["encoded_size_padded"] = serde_json::json!([w, h]);
        }
        let text = serde_json::to_string_pretty(&json).map_err(failure)?;
        vsi_io::write_bytes_atomic(&self.sidecar, text.as_bytes()).map_err(failure)?;
        Ok(summary)
    }
}

/// What every frame file records: the software and the frame's number, nothing that changes
/// from run to run, so a frame rendered alone is the same file as in a whole run.
pub fn frame_meta(index: u64, arcmin_per_px: f64) -> ImageMeta {
    ImageMeta {
        // The video's map replaces the frame's (`VideoWriter::push`).
        display: Default::default(),
        arcmin_per_px: Some(arcmin_per_px),
        text: vec![
            (
                "Software".to_string(),
                format!("vsi {}", env!("CARGO_PKG_VERSION")),
            ),
            ("vsi:frame".to_string(), index.to_string()),
        ],
    }
}

/// A progress bar counted in frames, with the rate and the time left; hidden when quiet.
pub struct FrameBar {
    bar: ProgressBar,
    start: Instant,
}

impl FrameBar {
    /// A bar for `total` frames.
    pub fn new(quiet: bool, total: usize) -> FrameBar {
        let target = if quiet {
            ProgressDrawTarget::hidden()
        } else {
            ProgressDrawTarget::stderr()
        };
        let bar = ProgressBar::with_draw_target(Some(total as u64), target);
        bar.set_style(
            ProgressStyle::with_template(
                "{msg} {bar:30} {pos}/{len} frames, {per_sec}, {eta} left",
            )
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
        FrameBar {
            bar,
            start: Instant::now(),
        }
    }

    /// Says what the bar is waiting for.
    pub fn message(&self, text: &str) {
        self.bar.set_message(text.to_string());
    }

    /// One more frame done.
    pub fn frame(&self) {
        self.bar.inc(1);
    }

    /// Clears the bar; the frames per second over the run.
    pub fn finish(&self, frames: usize) -> f64 {
        self.bar.finish_and_clear();
        frames as f64 / self.start.elapsed().as_secs_f64().max(f64::MIN_POSITIVE)
    }
}

/// A `--frames-range A:B` (0-based, B excluded, either end may be left out) within `n`
/// frames.
pub fn frames_range(text: &str, n: usize) -> Result<std::ops::Range<usize>> {
    let bad = || {
        anyhow!("--frames-range {text:?}: give A:B, the frames from A to B-1 counted from 0 (A: or :B for the rest)")
    };
    let (a, b) = text.split_once(':').ok_or_else(bad)?;
    let parse = |s: &str, default: usize| -> Result<usize> {
        let s = s.trim();
        if s.is_empty() {
            Ok(default)
        } else {
            s.parse().map_err(|_| bad())
        }
    };
    let (a, b) = (parse(a, 0)?, parse(b, n)?);
    if a >= b {
        bail!("--frames-range {text:?}: the first frame must come before the end");
    }
    if b > n {
        bail!(
            "--frames-range {text:?}: the clip has {n} frames (0 to {})",
            n - 1
        );
    }
    Ok(a..b)
}

/// A `--shard I/N`: the frames whose number modulo N is I.
pub fn shard(text: &str) -> Result<(u64, u64)> {
    let bad = || anyhow!("--shard {text:?}: give I/N, shard I (from 0) of N, e.g. 0/4");
    let (i, n) = text.split_once('/').ok_or_else(bad)?;
    let (i, n): (u64, u64) = (
        i.trim().parse().map_err(|_| bad())?,
        n.trim().parse().map_err(|_| bad())?,
    );
    if n == 0 || i >= n {
        bail!("--shard {text:?}: I must be 0 to N-1 and N at least 1");
    }
    if n > vsi_io::video::MAX_FRAMES as u64 {
        bail!(
            "--shard {text:?}: at most {} shards",
            vsi_io::video::MAX_FRAMES
        );
    }
    Ok((i, n))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges_and_shards_parse_and_refuse_what_they_should() {
        assert_eq!(frames_range("2:5", 10).unwrap(), 2..5);
        assert_eq!(frames_range(":3", 10).unwrap(), 0..3);
        assert_eq!(frames_range("7:", 10).unwrap(), 7..10);
        assert!(frames_range("5:5", 10).is_err());
        assert!(frames_range("0:11", 10).is_err());
        assert!(frames_range("x", 10).is_err());
        assert_eq!(shard("1/4").unwrap(), (1, 4));
        assert!(shard("4/4").is_err());
        assert!(shard("0/0").is_err());
        assert!(shard("a/b").is_err());
        assert_eq!(parse_bitrate("8M").unwrap(), 8_000_000);
        assert_eq!(parse_bitrate("2500k").unwrap(), 2_500_000);
        assert!(parse_bitrate("-1").is_err());
        assert!(parse_bitrate("fast").is_err());
    }
}
