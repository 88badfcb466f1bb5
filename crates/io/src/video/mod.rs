//! Videos in and out: H.264 MP4, animated PNG, and numbered image sequences.
//!
//! # Colour
//! Frames are planar linear RGB, as everywhere in vsi. An MP4 holds them sRGB-encoded as 8-bit
//! Y'CbCr 4:2:0 with the **BT.709 matrix in limited range** (Y' 16–235, Cb/Cr 16–240): the
//! sRGB primaries are BT.709's, and limited range is what players assume (a full-range stream
//! shows as `yuvj420p` and some players ignore its flag). The stream's VUI says so (BT.709
//! primaries and matrix, sRGB transfer, limited range). Chroma is the mean of each 2 x 2 block
//! and is read back by bilinear interpolation. [`Mp4Reader`] uses the matrix and range the
//! stream's SPS declares (BT.709 for vsi's own files; an undeclared one is BT.709 from 720
//! lines up and BT.601 below, as players assume) and then decodes each channel as an 8-bit
//! sRGB code, exactly as [`read_image`](crate::image_file::read_image) decodes an 8-bit PNG.
//!
//! Every MP4, APNG and PNG-sequence frame is first brought into the display's range by
//! [`EncodeSettings::display`] ([`crate::tonemap`]: clip at 1 by default), the same map for
//! every frame; EXR and NPY sequences stay linear.
//!
//! # Size
//! 4:2:0 needs an even width and height. An odd size is padded by repeating the last column
//! and/or row; the MP4's track (`tkhd`, `avc1`) records the true size, [`Mp4Reader`] crops to
//! it, and [`VideoSummary::padded`] reports the coded size. The H.264 encoder takes at most
//! 3840 x 2160 (or 2160 x 3840); [`Mp4Reader`] refuses tracks wider or taller than
//! [`MAX_VIDEO_SIDE`] or of more than [`MAX_PIXELS`](crate::image_file::MAX_PIXELS) pixels
//! before decoding anything.
//!
//! # Bit rate
//! Without [`EncodeSettings::bitrate_bps`] the target is [`default_bitrate`]:
//! [`DEFAULT_BITS_PER_PIXEL`] bits per pixel per frame at the frame rate (about 12 Mbit/s for
//! 1080p at 30 frames/s), at least [`MIN_DEFAULT_BITRATE`], and the quantiser is capped at
//! [`DEFAULT_MAX_QP`], which aims at visually transparent video: a busy picture takes more
//! bits than the target rather than lose quality. A bit rate given is kept to by openh264's
//! rate control without that cap. Frames are never skipped to meet the rate, and a
//! keyframe comes every [`KEYFRAME_SECONDS`] seconds for seeking.
//!
//! # Memory and atomicity
//! Nothing appears at an MP4 or APNG destination until [`VideoWriter::finish`] succeeds: the
//! encoded frames are kept in memory (an MP4 about bit rate / 8 bytes per second of video, so
//! 1.5 MB/s at the 1080p default; an APNG its compressed PNG frames) and written through
//! [`crate::atomic::write_atomic`] at the end. Everything derived from input is bounded by
//! [`MAX_FRAMES`]. A sequence writes each frame file atomically as it comes.
//!
//! Frames are numbered from 0 in errors about MP4 and APNG frames; a sequence's frames are
//! named by their own numbers.

use std::path::{Path, PathBuf};

use crate::atomic::WriteError;
use crate::image_file::{ImageFileError, OutputKind, PngDepth};
use crate::tonemap::DisplayMap;

mod apng;
mod mp4_read;
mod mp4_write;
mod pattern;
mod sps;
mod writer;
mod yuv;

pub use mp4_read::{Mp4Reader, MAX_VIDEO_SIDE};
pub use pattern::FramePattern;
pub use writer::{VideoSummary, VideoWriter};

/// The most frames any sequence, video or output may have: a bound on all work and memory
/// derived from input (an hour at 25 frames/s is 90 000).
pub const MAX_FRAMES: usize = 100_000;

/// Bits per pixel per frame of the default bit rate ([`default_bitrate`]).
pub const DEFAULT_BITS_PER_PIXEL: f64 = 0.2;

/// The lowest default bit rate, bits/s: small frames need more bits per pixel to stay clean.
pub const MIN_DEFAULT_BITRATE: u32 = 500_000;

/// Highest H.264 quantiser at the default bit rate (the rate may be exceeded rather than
/// quality lost): 18 is about where coding loss becomes invisible, and gave 36 dB or more
/// round trip on the 33 x 17 test frames, 41 dB at 64 x 48.
pub const DEFAULT_MAX_QP: u8 = 18;

/// Seconds between keyframes in an MP4.
pub const KEYFRAME_SECONDS: f64 = 2.0;

/// Slowest frame rate accepted, frames/s (one frame every 100 s).
pub const MIN_FPS: f64 = 0.01;

/// Fastest frame rate accepted, frames/s.
pub const MAX_FPS: f64 = 1000.0;

/// A video, frame sequence or frame that cannot be read or written. Every message names the
/// file or pattern, and the frame where there is one.
#[derive(Debug, thiserror::Error)]
pub enum VideoError {
    /// A frame pattern that cannot be used.
    #[error("frame pattern {pattern}: {what}")]
    Pattern {
        /// The pattern as given.
        pattern: String,
        /// What is wrong.
        what: String,
    },
    /// No frame of a pattern is on disk.
    #[error("no frames found for {pattern}")]
    NoFrames {
        /// The pattern as given.
        pattern: String,
    },
    /// A frame missing in the middle of a sequence.
    #[error("file number {frame} ({}) is missing between numbers {before} and {after}: a sequence must have no gaps", path.display())]
    MissingFrame {
        /// The missing frame's number.
        frame: u64,
        /// The file it would be.
        path: PathBuf,
        /// The frame before the gap.
        before: u64,
        /// The frame after the gap.
        after: u64,
    },
    /// More frames than [`MAX_FRAMES`].
    #[error("{}: {count} frames, more than the {MAX_FRAMES} vsi accepts", name.display())]
    TooManyFrames {
        /// The pattern, video or output.
        name: PathBuf,
        /// How many frames (at least).
        count: usize,
    },
    /// A file or folder that could not be read or created.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// An output that is not a video or frame pattern vsi writes.
    #[error("output {value}: {what}")]
    Output {
        /// The output as given.
        value: String,
        /// What is accepted instead.
        what: String,
    },
    /// A file that is not a video vsi reads, or settings it cannot write.
    #[error("{}: {what}", path.display())]
    Format {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        what: String,
    },
    /// A frame that cannot be encoded or decoded.
    #[error("{}: frame {frame}: {what}", path.display())]
    Frame {
        /// The file.
        path: PathBuf,
        /// The frame's number.
        frame: u64,
        /// What went wrong.
        what: String,
    },
    /// A frame whose size differs from the video's.
    #[error("{}: frame {frame} is {got}, but the video is {width} x {height}", path.display())]
    FrameSize {
        /// The output.
        path: PathBuf,
        /// The frame's number.
        frame: u64,
        /// The video's width.
        width: usize,
        /// The video's height.
        height: usize,
        /// The frame's size as known (`W x H`, or a pixel count).
        got: String,
    },
    /// A video larger than vsi reads or writes.
    #[error("{}: video is {width} x {height}, more than {limit}", path.display())]
    TooLarge {
        /// The file.
        path: PathBuf,
        /// Width in pixels.
        width: u64,
        /// Height in pixels.
        height: u64,
        /// The limit, in words.
        limit: String,
    },
    /// More or fewer frames pushed than announced to [`VideoWriter::create`].
    #[error("{}: {pushed} frames written, but {announced} were announced", path.display())]
    FrameCount {
        /// The output.
        path: PathBuf,
        /// Frames announced.
        announced: usize,
        /// Frames pushed (so far).
        pushed: usize,
    },
    /// An image that could not be read or encoded.
    #[error(transparent)]
    Image(#[from] ImageFileError),
    /// A write that did not complete.
    #[error(transparent)]
    Write(#[from] WriteError),
}

/// Where frames go.
#[derive(Debug, Clone, PartialEq)]
pub enum VideoOutput {
    /// An H.264 MP4 file.
    Mp4(PathBuf),
    /// An animated PNG.
    Apng(PathBuf),
    /// One image file per frame.
    Sequence {
        /// The files' names.
        pattern: FramePattern,
        /// Their format, from the pattern's extension.
        kind: OutputKind,
    },
}

impl VideoOutput {
    /// From the `-o` text and the `--apng` flag: `x.mp4` is an MP4; `x.apng`, or `x.png` with
    /// `apng`, an animated PNG; a pattern with `%d` and extension png, exr or npy a sequence.
    /// Anything else is an error saying what is accepted.
    pub fn parse(text: &str, apng: bool) -> Result<VideoOutput, VideoError> {
        let out_err = |what: &str| VideoError::Output {
            value: text.to_string(),
            what: what.to_string(),
        };
        let ext = Path::new(text)
            .extension()
            .and_then(|e| e.to_str())
            .map(|e| e.to_ascii_lowercase());
        let has_number = text.replace("%%", "").contains('%');
        match ext.as_deref() {
            Some("mp4") if !apng && !has_number => return Ok(VideoOutput::Mp4(text.into())),
            Some("mp4") if apng => {
                return Err(out_err("--apng writes a .png or .apng file, not .mp4"))
            }
            Some("apng") if !has_number => return Ok(VideoOutput::Apng(text.into())),
            Some("png") if apng && !has_number => return Ok(VideoOutput::Apng(text.into())),
            _ => {}
        }
        if has_number {
            if apng {
                return Err(out_err(
                    "--apng writes one animated file; a %d pattern writes one file per frame, so give one or the other",
                ));
            }
            let pattern = FramePattern::parse(text)?;
            if let Some(kind) = OutputKind::from_path(&pattern.path(0)) {
                return Ok(VideoOutput::Sequence { pattern, kind });
            }
            return Err(out_err(
                "a frame pattern must end in .png, .exr or .npy (like out/%04d.png)",
            ));
        }
        if ext.as_deref() == Some("png") {
            return Err(out_err(
                "one .png file holds one picture: add --apng for an animated PNG, or give a pattern like out/%04d.png for one file per frame",
            ));
        }
        Err(out_err(
            "a video output must be a .mp4 file, an .apng file (or .png with --apng), or a frame pattern with %d ending in .png, .exr or .npy (like out/%04d.png)",
        ))
    }

    /// The file or pattern, for messages.
    pub fn name(&self) -> PathBuf {
        match self {
            VideoOutput::Mp4(p) | VideoOutput::Apng(p) => p.clone(),
            VideoOutput::Sequence { pattern, .. } => PathBuf::from(pattern.as_str()),
        }
    }
}

/// Encoder settings.
#[derive(Debug, Clone, Copy)]
pub struct EncodeSettings {
    /// Frames per second, [`MIN_FPS`] to [`MAX_FPS`]. Whole rates are stored exactly, rates
    /// within 0.005 of `k * 1000/1001` (29.97, 23.976, 59.94) as that NTSC fraction, others as
    /// the closest fraction of terms up to 65535.
    pub fps: f64,
    /// MP4 target bit rate, bits/s; `None` for [`default_bitrate`].
    pub bitrate_bps: Option<u32>,
    /// Sample depth of APNG and PNG-sequence frames.
    pub png_depth: PngDepth,
    /// How MP4, APNG and PNG-sequence frames map linear light to the display (it replaces the
    /// `display` of the frames' [`ImageMeta`](crate::image_file::ImageMeta)); EXR and NPY
    /// frames stay linear.
    pub display: DisplayMap,
}

/// The default MP4 bit rate for frames of `width` x `height` at `fps`:
/// [`DEFAULT_BITS_PER_PIXEL`] per pixel per frame, at least [`MIN_DEFAULT_BITRATE`].
pub fn default_bitrate(width: usize, height: usize, fps: f64) -> u32 {
    let bits = DEFAULT_BITS_PER_PIXEL * width as f64 * height as f64 * fps;
    // `as` saturates: a rate beyond u32 (not reachable within the encoder's size) stays u32::MAX.
    (bits.round() as u32).max(MIN_DEFAULT_BITRATE)
}

#[cfg(test)]
mod tests;
#[cfg(test)]
mod tests_media;
