//! Reading H.264 MP4 files frame by frame, to linear light.
//!
//! The `mp4` crate parses the container. It indexes and unwraps on some malformed tables, so
//! the tables are checked here first (sizes against the file, chunk and time entries), and
//! every call into it is guarded so that a panic left in it becomes an error naming the file.

use std::collections::VecDeque;
use std::fs::File;
use std::io::BufReader;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};

use openh264::decoder::{Decoder, DecoderConfig};
use openh264::formats::YUVSource;
use openh264::OpenH264API;

use super::mp4_write::{NAL_IDR, NAL_TYPE_MASK};
use super::sps::Signal;
use super::yuv::{yuv420_to_rgb, YuvPlanes};
use super::{VideoError, MAX_FRAMES};
use crate::image_file::{srgb_decode_table, DecodedImage, Encoding, MAX_PIXELS};

/// Widest or tallest video read, pixels (H.264 level 6.2 allows 8192 x 4320; this leaves room
/// for a tall or wide one up to the pixel limit).
pub const MAX_VIDEO_SIDE: u64 = 16384;

/// Empty calls at the end of the stream after which the decoder is taken to hold no more
/// pictures for reordering (H.264 reorders at most 16).
const DRAIN_TRIES: usize = 16;

/// The Annex-B start code put before each NAL unit for the decoder.
const START_CODE: [u8; 4] = [0, 0, 0, 1];

/// Reads the first video track of an H.264 MP4 file.
pub struct Mp4Reader {
    path: PathBuf,
    mp4: mp4::Mp4Reader<BufReader<File>>,
    track_id: u32,
    width: usize,
    height: usize,
    fps: f64,
    frame_count: usize,
    /// Bytes of each NAL unit's length in a sample.
    length_size: usize,
    /// SPS and PPS units from `avcC`, Annex-B, put before every keyframe.
    parameter_sets: Vec<u8>,
    decoder: Decoder,
    /// The next sample to read, from 1 as the `mp4` crate counts.
    next_sample: u32,
    /// Frames decoded, from 0, for messages.
    decoded: u64,
    flushed: bool,
    pending: VecDeque<[Vec<f32>; 3]>,
    lut: Vec<f32>,
    /// The Y'CbCr matrix and range the stream declares.
    signal: Signal,
}

fn format_err(path: &Path, what: impl Into<String>) -> VideoError {
    VideoError::Format {
        path: path.to_path_buf(),
        what: what.into(),
    }
}

/// Runs `f`, turning a panic inside the `mp4` crate into an error (as text).
fn guarded<T>(f: impl FnOnce() -> Result<T, mp4::Error>) -> Result<T, String> {
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(Ok(v)) => Ok(v),
        Ok(Err(e)) => Err(e.to_string()),
        Err(_) => Err("malformed sample tables".to_string()),
    }
}

/// Checks the tables `read_sample` walks, so that it neither indexes out of range nor
/// allocates a sample larger than the file.
fn check_tables(path: &Path, track: &mp4::Mp4Track, file_size: u64) -> Result<(), VideoError> {
    let stbl = &track.trak.mdia.minf.stbl;
    let count = stbl.stsz.sample_count as u64;
    let too_big = |size: u32| u64::from(size) > file_size;
    if too_big(stbl.stsz.sample_size) || stbl.stsz.sample_sizes.iter().any(|&s| too_big(s)) {
        return Err(format_err(path, "a sample is larger than the file"));
    }
    if stbl.stsz.sample_size == 0 && (stbl.stsz.sample_sizes.len() as u64) < count {
        return Err(format_err(
            path,
            "the sample size table is shorter than the sample count",
        ));
    }
    if stbl
        .stsc
        .entries
        .first()
        .is_none_or(|e| e.first_sample != 1)
        || stbl
            .stsc
            .entries
            .iter()
            .any(|e| e.samples_per_chunk == 0 || e.first_chunk == 0)
    {
        return Err(format_err(path, "the sample-to-chunk table is malformed"));
    }
    let timed = stbl
        .stts
        .entries
        .iter()
        .fold(0u64, |n, e| n.saturating_add(u64::from(e.sample_count)));
    if timed < count {
        return Err(format_err(
            path,
            "the time table covers fewer samples than the track has",
        ));
    }
    Ok(())
}

/// Profiles beyond 8-bit 4:2:0 (`profile_idc` of High 10, High 4:2:2, High 4:4:4
/// Predictive and CAVLC 4:4:4 Intra), which OpenH264 does not decode.
const UNDECODABLE_PROFILES: [(u8, &str); 4] = [
    (110, "High 10"),
    (122, "High 4:2:2"),
    (244, "High 4:4:4"),
    (44, "CAVLC 4:4:4 Intra"),
];

/// How to turn any clip into one vsi reads, for the messages below.
const REENCODE_HINT: &str = "re-encode it as 8-bit 4:2:0 (ffmpeg -i IN -c:v libx264 -pix_fmt yuv420p OUT.mp4), or give its frames as an image sequence (ffmpeg -i IN 'in/%04d.png', then --frames 'in/%04d.png')";

/// Refuses, before any frame, what the built-in decoder cannot read: profiles beyond 8-bit
/// 4:2:0.
fn check_decodable(path: &Path, track: &mp4::Mp4Track) -> Result<(), VideoError> {
    let stbl = &track.trak.mdia.minf.stbl;
    let profile = stbl
        .stsd
        .avc1
        .as_ref()
        .map_or(0, |a| a.avcc.avc_profile_indication);
    if let Some((_, name)) = UNDECODABLE_PROFILES.iter().find(|(p, _)| *p == profile) {
        return Err(format_err(
            path,
            format!("is H.264 {name}, which the built-in decoder cannot read: {REENCODE_HINT}"),
        ));
    }
    Ok(())
}

impl Mp4Reader {
    /// Opens `path` and its first video track. Errors naming the file: not an MP4, no video
    /// track, a track that is not H.264 (`avc1`), a fragmented file, a frame wider or taller
    /// than [`MAX_VIDEO_SIDE`] or of more than [`MAX_PIXELS`] pixels, more than
    /// [`MAX_FRAMES`] frames.
    pub fn open(path: &Path) -> Result<Mp4Reader, VideoError> {
        let io_err = |source| VideoError::Io {
            path: path.to_path_buf(),
            source,
        };
        let file = File::open(path).map_err(io_err)?;
        let size = file.metadata().map_err(io_err)?.len();
        let mp4 = guarded(|| mp4::Mp4Reader::read_header(BufReader::new(file), size))
            .map_err(|e| {
                format_err(
                    path,
                    format!("cannot be read as an MP4 file ({e}); if it is a .mov with sound, drop the sound (ffmpeg -i IN -an -c copy OUT.mp4); if it is another kind of clip, give its frames as an image sequence (ffmpeg -i IN 'in/%04d.png')"),
                )
            })?;
        if mp4.is_fragmented() {
            return Err(format_err(
                path,
                "is a fragmented MP4, which vsi does not read: rewrite it whole (ffmpeg -i IN -c copy OUT.mp4)",
            ));
        }
        let mut ids: Vec<u32> = mp4.tracks().keys().copied().collect();
        ids.sort_unstable();
        let track = ids
            .iter()
            .filter_map(|id| mp4.tracks().get(id))
            .find(|t| matches!(t.track_type(), Ok(mp4::TrackType::Video)))
            .ok_or_else(|| format_err(path, "has no video track"))?;
        let Some(avc1) = track.trak.mdia.minf.stbl.stsd.avc1.as_ref() else {
            let kind = track
                .box_type()
                .map_or_else(|_| "of an unknown kind".to_string(), |b| format!("'{b}'"));
            return Err(format_err(
                path,
                format!(
                    "video track {} is {kind}, not H.264 (avc1): {REENCODE_HINT}",
                    track.track_id()
                ),
            ));
        };
        let (width, height) = (u64::from(avc1.width), u64::from(avc1.height));
        if width == 0 || height == 0 {
            return Err(format_err(path, format!("video is {width} x {height}")));
        }
        if width > MAX_VIDEO_SIDE || height > MAX_VIDEO_SIDE || width * height > MAX_PIXELS {
            return Err(VideoError::TooLarge {
                path: path.to_path_buf(),
                width,
                height,
                limit: format!(
                    "{MAX_VIDEO_SIDE} pixels a side and {MAX_PIXELS} pixels, which vsi reads"
                ),
            });
        }
        let frame_count = track.sample_count() as usize;
        if frame_count > MAX_FRAMES {
            return Err(VideoError::TooManyFrames {
                name: path.to_path_buf(),
                count: frame_count,
            });
        }
        check_tables(path, track, size)?;
        check_decodable(path, track)?;
        let length_size = usize::from(avc1.avcc.length_size_minus_one & 0x3) + 1;
        let avcc = &avc1.avcc;
        if avcc.sequence_parameter_sets.is_empty() || avcc.picture_parameter_sets.is_empty() {
            return Err(format_err(path, "the avcC box has no SPS or no PPS"));
        }
        let mut parameter_sets = Vec::new();
        for nal in avcc
            .sequence_parameter_sets
            .iter()
            .chain(&avcc.picture_parameter_sets)
        {
            parameter_sets.extend_from_slice(&START_CODE);
            parameter_sets.extend_from_slice(&nal.bytes);
        }
        let fps = track_fps(track);
        let signal = Signal::of_sps(&avcc.sequence_parameter_sets[0].bytes, height as usize);
        let track_id = track.track_id();
        let decoder = Decoder::with_api_config(OpenH264API::from_source(), DecoderConfig::new())
            .map_err(|e| format_err(path, format!("cannot start the H.264 decoder: {e}")))?;
        Ok(Mp4Reader {
            path: path.to_path_buf(),
            mp4,
            track_id,
            width: width as usize,
            height: height as usize,
            fps,
            frame_count,
            length_size,
            parameter_sets,
            decoder,
            next_sample: 1,
            decoded: 0,
            flushed: false,
            pending: VecDeque::new(),
            lut: srgb_decode_table(u8::MAX as u32),
            signal,
        })
    }

    /// Frame width in pixels (the track's display size).
    pub fn width(&self) -> usize {
        self.width
    }

    /// Frame height in pixels.
    pub fn height(&self) -> usize {
        self.height
    }

    /// Frames per second: the track's timescale over its mean sample duration (0 when the
    /// file gives no time).
    pub fn fps(&self) -> f64 {
        self.fps
    }

    /// Number of video samples (frames).
    pub fn frame_count(&self) -> usize {
        self.frame_count
    }

    /// The next frame in linear light (each channel an 8-bit sRGB code decoded as
    /// [`read_image`](crate::image_file::read_image) decodes an 8-bit PNG), `encoding` Srgb
    /// and `angular` None; `None` after the last. Errors name the file and the frame.
    pub fn next_frame(&mut self) -> Result<Option<DecodedImage>, VideoError> {
        loop {
            if let Some(channels) = self.pending.pop_front() {
                self.decoded += 1;
                return Ok(Some(DecodedImage {
                    width: self.width,
                    height: self.height,
                    channels,
                    encoding: Encoding::Srgb,
                    angular: None,
                }));
            }
            if self.next_sample as usize > self.frame_count {
                if self.flushed {
                    return Ok(None);
                }
                // The end of the stream: the pictures still held for reordering come out,
                // one per call once the decoder knows the stream has ended; what it still
                // holds after that, it flushes.
                self.flushed = true;
                let mut end_of_stream: i32 = 1;
                // SAFETY: END_OF_STREAM takes a pointer to a 32-bit flag.
                unsafe {
                    self.decoder.raw_api().set_option(
                        openh264_sys2::DECODER_OPTION_END_OF_STREAM,
                        (&mut end_of_stream as *mut i32).cast(),
                    );
                }
                let mut tries = 0;
                while (self.decoded as usize + self.pending.len()) < self.frame_count
                    && tries < DRAIN_TRIES
                {
                    match self.decode_delayed(None, self.decoded + self.pending.len() as u64)? {
                        Some(rgb) => self.pending.push_back(rgb),
                        None => tries += 1,
                    }
                }
                let frame = self.decoded + self.pending.len() as u64;
                let remaining = self.decoder.flush_remaining().map_err(|e| {
                    frame_err(&self.path, frame, format!("H.264 decoding failed: {e}"))
                })?;
                for yuv in &remaining {
                    let (coded_w, coded_h) = yuv.dimensions();
                    let (y_stride, c_stride, _) = yuv.strides();
                    let planes = YuvPlanes {
                        y: yuv.y(),
                        u: yuv.u(),
                        v: yuv.v(),
                        y_stride,
                        c_stride,
                        width: coded_w,
                        height: coded_h,
                    };
                    let rgb =
                        yuv420_to_rgb(&planes, self.width, self.height, &self.lut, &self.signal)
                            .map_err(|what| frame_err(&self.path, frame, what))?;
                    self.pending.push_back(rgb);
                }
                continue;
            }
            let frame = u64::from(self.next_sample - 1);
            let packet = self.read_packet()?;
            if let Some(rgb) = self.decode_delayed(Some(&packet), frame)? {
                self.pending.push_back(rgb);
            }
        }
    }

    /// Decodes one access unit (or, with `None`, drains one held picture at the end) by
    /// OpenH264's `DecodeFrame2`, which returns pictures in display order after the delay
    /// that B-frames need; `DecodeFrameNoDelay` (the crate's `decode`) fails part way through
    /// streams with B-frames. The picture is converted at once: the decoder may reuse its
    /// buffer at the next call.
    fn decode_delayed(
        &mut self,
        packet: Option<&[u8]>,
        frame: u64,
    ) -> Result<Option<[Vec<f32>; 3]>, VideoError> {
        let mut dst = [std::ptr::null_mut::<u8>(); 3];
        let mut info = openh264_sys2::SBufferInfo {
            iBufferStatus: 0,
            uiInBsTimeStamp: 0,
            uiOutYuvTimeStamp: 0,
            UsrData: Default::default(),
            pDst: [std::ptr::null_mut(); 3],
        };
        let (ptr, len) = match packet {
            Some(p) => (p.as_ptr(), i32::try_from(p.len()).unwrap_or(i32::MAX)),
            None => (std::ptr::null(), 0),
        };
        // SAFETY: `ptr` is `len` readable bytes (or null with 0 at the end of the stream);
        // `dst` and `info` are valid out pointers for the call.
        let state = unsafe {
            self.decoder
                .raw_api()
                .decode_frame2(ptr, len, dst.as_mut_ptr(), &mut info)
        };
        if state != openh264_sys2::dsErrorFree as openh264_sys2::DECODING_STATE {
            return Err(frame_err(
                &self.path,
                frame,
                format!("H.264 decoding failed (OpenH264 decoding state {state:#x})"),
            ));
        }
        if info.iBufferStatus != 1 {
            return Ok(None);
        }
        // SAFETY: with a picture ready, the union holds the system buffer's description.
        let sb = unsafe { info.UsrData.sSystemBuffer };
        let dims = [sb.iWidth, sb.iHeight, sb.iStride[0], sb.iStride[1]];
        if dims.iter().any(|&d| d <= 0) || dst.iter().any(|p| p.is_null()) {
            return Err(frame_err(
                &self.path,
                frame,
                "the decoder returned an empty picture".into(),
            ));
        }
        let [w, h, y_stride, c_stride] = dims.map(|d| d as usize);
        let ch = h.div_ceil(2);
        // SAFETY: OpenH264 hands out planes of `stride x rows` bytes (chroma at half height)
        // that stay valid until its next call; they are copied out before that.
        let (y, u, v) = unsafe {
            (
                std::slice::from_raw_parts(dst[0], y_stride * h),
                std::slice::from_raw_parts(dst[1], c_stride * ch),
                std::slice::from_raw_parts(dst[2], c_stride * ch),
            )
        };
        let planes = YuvPlanes {
            y,
            u,
            v,
            y_stride,
            c_stride,
            width: w,
            height: h,
        };
        yuv420_to_rgb(&planes, self.width, self.height, &self.lut, &self.signal)
            .map(Some)
            .map_err(|what| frame_err(&self.path, frame, what))
    }

    /// The next sample as Annex-B, with the parameter sets before a keyframe (and the first).
    fn read_packet(&mut self) -> Result<Vec<u8>, VideoError> {
        let sample_id = self.next_sample;
        let frame = u64::from(sample_id - 1);
        self.next_sample += 1;
        let (mp4, track_id) = (&mut self.mp4, self.track_id);
        let sample = guarded(|| mp4.read_sample(track_id, sample_id))
            .map_err(|e| frame_err(&self.path, frame, format!("cannot read the sample: {e}")))?
            .ok_or_else(|| {
                frame_err(&self.path, frame, "the sample tables have no entry".into())
            })?;
        let data: &[u8] = &sample.bytes;
        let mut out = Vec::with_capacity(data.len() + self.parameter_sets.len());
        let mut rest = data;
        let mut units = Vec::new();
        while !rest.is_empty() {
            let Some((len, tail)) = rest.split_at_checked(self.length_size) else {
                return Err(frame_err(
                    &self.path,
                    frame,
                    "the sample ends inside a NAL length".into(),
                ));
            };
            let len = len.iter().fold(0usize, |n, &b| (n << 8) | usize::from(b));
            let Some((nal, tail)) = tail.split_at_checked(len) else {
                return Err(frame_err(
                    &self.path,
                    frame,
                    format!(
                        "a NAL unit of {len} bytes runs past the sample's {} bytes",
                        data.len()
                    ),
                ));
            };
            units.push(nal);
            rest = tail;
        }
        let keyframe = sample.is_sync
            || units
                .iter()
                .any(|u| u.first().is_some_and(|h| h & NAL_TYPE_MASK == NAL_IDR));
        if keyframe || sample_id == 1 {
            out.extend_from_slice(&self.parameter_sets);
        }
        for nal in units {
            out.extend_from_slice(&START_CODE);
            out.extend_from_slice(nal);
        }
        Ok(out)
    }
}

fn frame_err(path: &Path, frame: u64, what: String) -> VideoError {
    VideoError::Frame {
        path: path.to_path_buf(),
        frame,
        what,
    }
}

/// Frames per second from the time table (samples over their total duration), else from the
/// media header's duration.
fn track_fps(track: &mp4::Mp4Track) -> f64 {
    let timescale = f64::from(track.trak.mdia.mdhd.timescale);
    let stts = &track.trak.mdia.minf.stbl.stts.entries;
    // Saturating: the counts and deltas come from the file.
    let samples = stts
        .iter()
        .fold(0u64, |n, e| n.saturating_add(u64::from(e.sample_count)));
    let ticks = stts.iter().fold(0u64, |n, e| {
        n.saturating_add(u64::from(e.sample_count) * u64::from(e.sample_delta))
    });
    let (samples, ticks) = if ticks > 0 {
        (samples, ticks)
    } else {
        (
            u64::from(track.sample_count()),
            track.trak.mdia.mdhd.duration,
        )
    };
    if ticks == 0 || timescale == 0.0 {
        return 0.0;
    }
    samples as f64 * timescale / ticks as f64
}
