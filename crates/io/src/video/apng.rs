//! Animated PNG output, with the `png` crate's animation support: sRGB 8- or 16-bit frames
//! exactly as [`crate::image_file::encode_png`] writes a picture (with the frame's display
//! map).

use std::io::{self, Write};
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

use super::yuv::rate_fraction;
use super::VideoError;
use crate::atomic::write_bytes_atomic;
use crate::image_file::{png_encoder, png_text, srgb_samples, ImageMeta, PngDepth};
use crate::image_meta::check_arcmin;

/// Loop forever (the APNG `num_plays` of 0).
const LOOP_FOREVER: u32 = 0;

/// The growing file in memory. The `png` writer owns its output and gives it no way back, so
/// it writes into a buffer this sink shares.
#[derive(Clone, Default)]
struct Shared(Arc<Mutex<Vec<u8>>>);

impl Shared {
    fn take(&self) -> Vec<u8> {
        // A panic while holding the lock could only have left a partial frame behind, which
        // the caller's error already reports.
        std::mem::take(&mut self.0.lock().unwrap_or_else(|e| e.into_inner()))
    }
}

impl Write for Shared {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        self.0
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .extend_from_slice(buf);
        Ok(buf.len())
    }
    fn flush(&mut self) -> io::Result<()> {
        Ok(())
    }
}

/// An APNG being encoded. The header is written with the first frame, so that its text chunks
/// (and the arcmin per pixel) are that frame's.
pub(crate) struct ApngSink {
    path: PathBuf,
    width: usize,
    height: usize,
    frames: u32,
    depth: PngDepth,
    /// The delay of every frame, seconds as numerator and denominator.
    delay: (u16, u16),
    buffer: Shared,
    writer: Option<png::Writer<Shared>>,
}

impl ApngSink {
    pub(crate) fn create(
        path: &Path,
        width: usize,
        height: usize,
        frames: usize,
        fps: f64,
        depth: PngDepth,
    ) -> Result<ApngSink, VideoError> {
        // One frame per 1/fps s: the rate's fraction upside down, both terms within u16.
        let (num_frames, seconds) = rate_fraction(fps);
        let term = |v: u32| u16::try_from(v).unwrap_or(u16::MAX);
        Ok(ApngSink {
            path: path.to_path_buf(),
            width,
            height,
            // MAX_FRAMES bounds `frames` (checked by the caller), so it fits.
            frames: u32::try_from(frames).unwrap_or(u32::MAX),
            depth,
            delay: (term(seconds), term(num_frames)),
            buffer: Shared::default(),
            writer: None,
        })
    }

    fn png_err(&self, frame: u64, e: impl std::fmt::Display) -> VideoError {
        VideoError::Frame {
            path: self.path.clone(),
            frame,
            what: format!("cannot encode the APNG frame: {e}"),
        }
    }

    /// Adds frame `frame` (push order, from 0), checked for size by the caller.
    pub(crate) fn push(
        &mut self,
        frame: u64,
        channels: &[Vec<f32>; 3],
        meta: &ImageMeta,
    ) -> Result<(), VideoError> {
        if self.writer.is_none() {
            if let Some(a) = meta.arcmin_per_px {
                check_arcmin(&self.path, a)?;
            }
            let text = png_text(meta);
            let mut enc = png_encoder(
                self.buffer.clone(),
                self.width,
                self.height,
                self.depth,
                &text,
            )
            .map_err(|e| self.png_err(frame, e))?;
            enc.set_animated(self.frames, LOOP_FOREVER)
                .and_then(|()| enc.set_frame_delay(self.delay.0, self.delay.1))
                .map_err(|e| self.png_err(frame, e))?;
            let writer = enc.write_header().map_err(|e| self.png_err(frame, e))?;
            self.writer = Some(writer);
        }
        let data = srgb_samples(self.width, channels, self.depth, &meta.display);
        let result = match self.writer.as_mut() {
            Some(writer) => writer.write_image_data(&data),
            None => Ok(()),
        };
        result.map_err(|e| self.png_err(frame, e))
    }

    /// Writes the APNG (atomically); returns its size in bytes.
    pub(crate) fn finish(self) -> Result<u64, VideoError> {
        let last = u64::from(self.frames.saturating_sub(1));
        if let Some(writer) = self.writer {
            writer.finish().map_err(|e| VideoError::Frame {
                path: self.path.clone(),
                frame: last,
                what: format!("cannot finish the APNG: {e}"),
            })?;
        }
        let bytes = self.buffer.take();
        write_bytes_atomic(&self.path, &bytes)?;
        Ok(bytes.len() as u64)
    }
}
