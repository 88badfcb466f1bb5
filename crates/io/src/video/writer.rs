//! [`VideoWriter`]: frames streamed into an MP4, an APNG or a sequence of image files.

use std::path::PathBuf;

use super::apng::ApngSink;
use super::mp4_write::Mp4Sink;
use super::{EncodeSettings, FramePattern, VideoError, VideoOutput, MAX_FPS, MAX_FRAMES, MIN_FPS};
use crate::atomic::write_bytes_atomic;
use crate::image_file::{check_size, encode_image, ImageMeta, PngDepth};
use crate::tonemap::DisplayMap;

/// What a finished video is.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct VideoSummary {
    /// Frames written.
    pub frames: usize,
    /// Bytes written (all frame files together for a sequence).
    pub bytes: u64,
    /// The encoded size, when an odd width or height had to be padded to even (MP4 only).
    pub padded: Option<(usize, usize)>,
}

enum Sink {
    /// Boxed: the encoder's state is some 7 kB, the other sinks small.
    Mp4(Box<Mp4Sink>),
    Apng(ApngSink),
    Sequence {
        pattern: FramePattern,
        depth: PngDepth,
        /// Whether the pattern's folder exists yet (created with the first frame).
        folder_made: bool,
    },
}

/// Streams frames into a [`VideoOutput`]. Nothing appears at an MP4 or APNG destination until
/// [`finish`](VideoWriter::finish) succeeds (the frames wait in memory and are written
/// through a temporary file), so a failure or Ctrl-C never leaves a half-written video. A
/// sequence writes each frame file atomically as it comes, creating its folder, and `finish`
/// writes nothing more.
pub struct VideoWriter {
    name: PathBuf,
    width: usize,
    height: usize,
    frames: usize,
    pushed: usize,
    bytes: u64,
    /// The map of every frame, from the settings.
    display: DisplayMap,
    sink: Sink,
}

impl VideoWriter {
    /// Starts a video of `frames` frames (the number that will be pushed; APNG needs it up
    /// front), each `width` x `height`. Errors: no frames or more than [`MAX_FRAMES`], an
    /// empty or too large frame, a frame rate outside [`MIN_FPS`]..=[`MAX_FPS`], a bit rate
    /// the encoder cannot take.
    pub fn create(
        output: &VideoOutput,
        width: usize,
        height: usize,
        frames: usize,
        settings: &EncodeSettings,
    ) -> Result<VideoWriter, VideoError> {
        let name = output.name();
        let format_err = |what: String| VideoError::Format {
            path: name.clone(),
            what,
        };
        if frames == 0 {
            return Err(format_err("a video needs at least one frame".into()));
        }
        if frames > MAX_FRAMES {
            return Err(VideoError::TooManyFrames {
                name: name.clone(),
                count: frames,
            });
        }
        if !(MIN_FPS..=MAX_FPS).contains(&settings.fps) {
            return Err(format_err(format!(
                "a frame rate of {} frames/s is not between {MIN_FPS} and {MAX_FPS}",
                settings.fps
            )));
        }
        check_size(&name, width as u64, height as u64)?;
        let sink = match output {
            VideoOutput::Mp4(path) => {
                Sink::Mp4(Box::new(Mp4Sink::create(path, width, height, settings)?))
            }
            VideoOutput::Apng(path) => Sink::Apng(ApngSink::create(
                path,
                width,
                height,
                frames,
                settings.fps,
                settings.png_depth,
            )?),
            VideoOutput::Sequence { pattern, .. } => Sink::Sequence {
                pattern: pattern.clone(),
                depth: settings.png_depth,
                folder_made: false,
            },
        };
        Ok(VideoWriter {
            name,
            width,
            height,
            frames,
            pushed: 0,
            bytes: 0,
            display: settings.display,
            sink,
        })
    }

    /// Adds a frame. `index` is its number (it names a sequence's file; MP4 and APNG take
    /// frames in push order). `channels` are planar linear RGB, `width * height` each, as
    /// created. `meta` goes into a sequence's frame files as
    /// [`encode_image`](crate::image_file::encode_image) takes it, and the first frame's into
    /// an APNG; an MP4 records none. Its `display` is replaced by the settings' one, so that
    /// every frame of a video is shown alike.
    pub fn push(
        &mut self,
        index: u64,
        channels: &[Vec<f32>; 3],
        meta: &ImageMeta,
    ) -> Result<(), VideoError> {
        let n = self.width * self.height;
        if let Some(bad) = channels.iter().find(|c| c.len() != n) {
            return Err(self.size_err(index, format!("{} pixels", bad.len())));
        }
        self.push_checked(index, channels, meta)
    }

    /// [`push`](VideoWriter::push) for a frame whose size is known, so that a frame of
    /// another size is refused naming both sizes.
    pub fn push_frame(
        &mut self,
        index: u64,
        width: usize,
        height: usize,
        channels: &[Vec<f32>; 3],
        meta: &ImageMeta,
    ) -> Result<(), VideoError> {
        if (width, height) != (self.width, self.height) {
            return Err(self.size_err(index, format!("{width} x {height}")));
        }
        self.push(index, channels, meta)
    }

    fn size_err(&self, index: u64, got: String) -> VideoError {
        VideoError::FrameSize {
            path: self.name.clone(),
            frame: index,
            width: self.width,
            height: self.height,
            got,
        }
    }

    fn push_checked(
        &mut self,
        index: u64,
        channels: &[Vec<f32>; 3],
        meta: &ImageMeta,
    ) -> Result<(), VideoError> {
        if self.pushed >= self.frames {
            return Err(VideoError::FrameCount {
                path: self.name.clone(),
                announced: self.frames,
                pushed: self.pushed + 1,
            });
        }
        let order = self.pushed as u64;
        let meta = &ImageMeta {
            display: self.display,
            ..meta.clone()
        };
        match &mut self.sink {
            Sink::Mp4(sink) => sink.push(order, channels, &self.display)?,
            Sink::Apng(sink) => sink.push(order, channels, meta)?,
            Sink::Sequence {
                pattern,
                depth,
                folder_made,
            } => {
                let path = pattern.path(index);
                if !*folder_made {
                    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
                        std::fs::create_dir_all(dir).map_err(|source| VideoError::Io {
                            path: dir.to_path_buf(),
                            source,
                        })?;
                    }
                    *folder_made = true;
                }
                let bytes = encode_image(&path, self.width, self.height, channels, *depth, meta)?;
                write_bytes_atomic(&path, &bytes)?;
                self.bytes += bytes.len() as u64;
            }
        }
        self.pushed += 1;
        Ok(())
    }

    /// Frames pushed so far.
    pub fn pushed(&self) -> usize {
        self.pushed
    }

    /// Finishes the video: an MP4 or APNG is written now. Errors if fewer frames were pushed
    /// than announced (and then nothing is written).
    pub fn finish(self) -> Result<VideoSummary, VideoError> {
        if self.pushed != self.frames {
            return Err(VideoError::FrameCount {
                path: self.name,
                announced: self.frames,
                pushed: self.pushed,
            });
        }
        let (bytes, padded) = match self.sink {
            Sink::Mp4(sink) => {
                let padded = sink.padded();
                (sink.finish()?, padded)
            }
            Sink::Apng(sink) => (sink.finish()?, None),
            Sink::Sequence { .. } => (self.bytes, None),
        };
        Ok(VideoSummary {
            frames: self.pushed,
            bytes,
            padded,
        })
    }
}
