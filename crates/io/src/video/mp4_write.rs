//! H.264 MP4 output: openh264's encoder, its Annex-B stream cut into length-prefixed samples,
//! muxed with the `mp4` crate when the video is finished.

use std::cell::Cell;
use std::io::{self, Seek};
use std::path::{Path, PathBuf};

use openh264::encoder::{
    BitRate, Complexity, Encoder, EncoderConfig, FrameRate, FrameType, IntraFramePeriod, QpRange,
    RateControlMode, TransferCharacteristics, UsageType, VuiConfig,
};
use openh264::{OpenH264API, Timestamp};

use super::yuv::{rate_fraction, rgb_to_yuv420};
use super::{default_bitrate, EncodeSettings, VideoError, DEFAULT_MAX_QP, KEYFRAME_SECONDS};
use crate::atomic::write_atomic;
use crate::tonemap::DisplayMap;

/// openh264 encodes at most 3840 pixels along the long side ...
const ENCODER_MAX_LONG: usize = 3840;
/// ... and 2160 along the short one.
const ENCODER_MAX_SHORT: usize = 2160;

/// Highest bit rate accepted, bits/s (openh264 takes an `i32`; 1 Gbit/s is beyond any level).
pub(crate) const MAX_BITRATE: u32 = 1_000_000_000;

/// Lowest quantiser of the capped range: openh264 takes a floor of 0 as "choose the range
/// yourself" and replaces the cap too.
const QP_FLOOR: u8 = 1;

/// Track timescale the frame duration is scaled up towards (the MPEG clock, 90 kHz), so that
/// the track's times are fine-grained whatever the rate.
const TIMESCALE_TARGET: u32 = 90_000;

/// NAL unit types (ITU-T H.264 table 7-1).
pub(crate) const NAL_IDR: u8 = 5;
/// Sequence parameter set.
pub(crate) const NAL_SPS: u8 = 7;
/// Picture parameter set.
pub(crate) const NAL_PPS: u8 = 8;
/// The type bits of a NAL header byte.
pub(crate) const NAL_TYPE_MASK: u8 = 0x1f;

/// Bytes of an SPS the `avcC` box reads (NAL header, profile, constraints, level).
const SPS_MIN_LEN: usize = 4;

/// One encoded frame: length-prefixed NAL units.
struct Sample {
    bytes: Vec<u8>,
    keyframe: bool,
}

/// An MP4 being encoded.
pub(crate) struct Mp4Sink {
    path: PathBuf,
    encoder: Encoder,
    width: usize,
    height: usize,
    coded: (usize, usize),
    fps: f64,
    sps: Option<Vec<u8>>,
    pps: Option<Vec<u8>>,
    samples: Vec<Sample>,
    timescale: u32,
    sample_duration: u32,
}

/// The even size an odd `width` x `height` is padded to.
pub(crate) fn coded_size(width: usize, height: usize) -> (usize, usize) {
    (width + width % 2, height + height % 2)
}

/// A NAL unit without its Annex-B start code (`00 00 01` or `00 00 00 01`).
fn strip_start_code(nal: &[u8]) -> &[u8] {
    let zeros = nal.iter().take_while(|&&b| b == 0).count();
    if zeros >= 2 && nal.get(zeros) == Some(&1) {
        &nal[zeros + 1..]
    } else {
        nal
    }
}

impl Mp4Sink {
    /// Sets up the encoder; checks the size, rate and bit rate before any frame is encoded.
    pub(crate) fn create(
        path: &Path,
        width: usize,
        height: usize,
        settings: &EncodeSettings,
    ) -> Result<Mp4Sink, VideoError> {
        let coded = coded_size(width, height);
        let (long, short) = (coded.0.max(coded.1), coded.0.min(coded.1));
        if long > ENCODER_MAX_LONG || short > ENCODER_MAX_SHORT {
            return Err(VideoError::TooLarge {
                path: path.to_path_buf(),
                width: width as u64,
                height: height as u64,
                limit: format!(
                    "the {ENCODER_MAX_LONG} x {ENCODER_MAX_SHORT} (or {ENCODER_MAX_SHORT} x {ENCODER_MAX_LONG}) the H.264 encoder takes"
                ),
            });
        }
        let bitrate = settings
            .bitrate_bps
            .unwrap_or_else(|| default_bitrate(coded.0, coded.1, settings.fps));
        if bitrate == 0 || bitrate > MAX_BITRATE {
            return Err(VideoError::Format {
                path: path.to_path_buf(),
                what: format!("a bit rate of {bitrate} bits/s is not between 1 and {MAX_BITRATE}"),
            });
        }
        let (frames, seconds) = rate_fraction(settings.fps);
        // Scale the fraction up towards 90 kHz; frames <= 65535 so the product fits.
        let scale = (TIMESCALE_TARGET / frames).max(1);
        let (timescale, sample_duration) = (frames * scale, seconds * scale);
        let keyframe_every = (settings.fps * KEYFRAME_SECONDS).round().max(1.0) as u32;
        let config = EncoderConfig::new()
            .bitrate(BitRate::from_bps(bitrate))
            .max_frame_rate(FrameRate::from_hz(settings.fps as f32))
            .rate_control_mode(RateControlMode::Bitrate)
            // Background detection skips what it takes for a still background, a
            // video-call saving: on rendered pictures it cost about 4 dB round trip.
            .background_detection(false)
            // Every frame pushed is a frame of the video: none dropped to meet the rate.
            .skip_frames(false)
            // Camera content (natural pictures); the non-real-time usage is refused by openh264.
            .usage_type(UsageType::CameraVideoRealTime)
            .complexity(Complexity::High)
            .intra_frame_period(IntraFramePeriod::from_num_frames(keyframe_every))
            .vui(VuiConfig::bt709().transfer_characteristics(TransferCharacteristics::Srgb));
        let config = match settings.bitrate_bps {
            // The default rate is a target; the quantiser cap keeps quality where it aims
            // (openh264 otherwise settles at about 20-22 whatever the rate allows).
            None => config.qp(QpRange::new(QP_FLOOR, DEFAULT_MAX_QP)),
            Some(_) => config,
        };
        let mut encoder =
            Encoder::with_api_config(OpenH264API::from_source(), config).map_err(|e| {
                VideoError::Format {
                    path: path.to_path_buf(),
                    what: format!("cannot start the H.264 encoder: {e}"),
                }
            })?;
        // OpenH264 checks its settings at the first frame and warns on stderr that a bit rate
        // cannot be held without skipping frames (they are never skipped, on purpose); the
        // crate quiets its log only after that check, so it is quieted here, before it.
        let mut quiet = openh264_sys2::WELS_LOG_QUIET as u32;
        // SAFETY: the encoder is alive; TRACE_LEVEL takes a pointer to a 32-bit level and is
        // accepted before initialisation.
        unsafe {
            encoder.raw_api().set_option(
                openh264_sys2::ENCODER_OPTION_TRACE_LEVEL,
                (&mut quiet as *mut u32).cast(),
            );
        }
        Ok(Mp4Sink {
            path: path.to_path_buf(),
            encoder,
            width,
            height,
            coded,
            fps: settings.fps,
            sps: None,
            pps: None,
            samples: Vec::new(),
            timescale,
            sample_duration,
        })
    }

    /// The coded size, when padding made it differ from the frames'.
    pub(crate) fn padded(&self) -> Option<(usize, usize)> {
        (self.coded != (self.width, self.height)).then_some(self.coded)
    }

    /// Encodes frame number `frame` (push order, from 0), checked for size by the caller, its
    /// values mapped to the display by `display`.
    pub(crate) fn push(
        &mut self,
        frame: u64,
        channels: &[Vec<f32>; 3],
        display: &DisplayMap,
    ) -> Result<(), VideoError> {
        let frame_err = |what: String| VideoError::Frame {
            path: self.path.clone(),
            frame,
            what,
        };
        let yuv = rgb_to_yuv420(self.width, self.height, channels, self.coded, display);
        let millis = (frame as f64 * 1000.0 / self.fps).round() as u64;
        let stream = self
            .encoder
            .encode_at(&yuv, Timestamp::from_millis(millis))
            .map_err(|e| frame_err(format!("H.264 encoding failed: {e}")))?;
        if stream.frame_type() == FrameType::Skip || stream.frame_type() == FrameType::Invalid {
            return Err(frame_err(format!(
                "the H.264 encoder gave no picture (frame type {:?})",
                stream.frame_type()
            )));
        }
        let mut sample = Sample {
            bytes: Vec::new(),
            keyframe: false,
        };
        for l in 0..stream.num_layers() {
            let Some(layer) = stream.layer(l) else {
                continue;
            };
            for n in 0..layer.nal_count() {
                let Some(nal) = layer.nal_unit(n).map(strip_start_code) else {
                    continue;
                };
                let Some(&header) = nal.first() else {
                    continue;
                };
                let slot = match header & NAL_TYPE_MASK {
                    NAL_SPS => Some(&mut self.sps),
                    NAL_PPS => Some(&mut self.pps),
                    _ => None,
                };
                if let Some(slot) = slot {
                    // Parameter sets live in the avcC box; one that changed (not expected:
                    // the size is fixed) stays in-band too, so that decoding stays right.
                    match slot {
                        None => {
                            *slot = Some(nal.to_vec());
                            continue;
                        }
                        Some(first) if first == nal => continue,
                        Some(_) => {}
                    }
                }
                sample.keyframe |= header & NAL_TYPE_MASK == NAL_IDR;
                // A 4-byte length: `avcC` says lengthSizeMinusOne = 3, the only size the `mp4`
                // crate writes.
                let len = u32::try_from(nal.len())
                    .map_err(|_| frame_err(format!("a NAL unit of {} bytes", nal.len())))?;
                sample.bytes.extend_from_slice(&len.to_be_bytes());
                sample.bytes.extend_from_slice(nal);
            }
        }
        if sample.bytes.is_empty() {
            return Err(frame_err("the H.264 encoder gave no picture data".into()));
        }
        self.samples.push(sample);
        Ok(())
    }

    /// Writes the MP4 (atomically); returns its size in bytes.
    pub(crate) fn finish(self) -> Result<u64, VideoError> {
        let format_err = |what: &str| VideoError::Format {
            path: self.path.clone(),
            what: what.to_string(),
        };
        let sps = self
            .sps
            .filter(|s| s.len() >= SPS_MIN_LEN)
            .ok_or_else(|| format_err("the H.264 encoder gave no sequence parameter set"))?;
        let pps = self
            .pps
            .ok_or_else(|| format_err("the H.264 encoder gave no picture parameter set"))?;
        let config = mp4::Mp4Config {
            major_brand: mp4::FourCC::from(*b"isom"),
            minor_version: 512,
            compatible_brands: [b"isom", b"iso2", b"avc1", b"mp41"]
                .map(|b| mp4::FourCC::from(*b))
                .to_vec(),
            // The movie's clock is the track's, so durations convert without rounding.
            timescale: self.timescale,
        };
        let track = mp4::TrackConfig {
            track_type: mp4::TrackType::Video,
            timescale: self.timescale,
            language: "und".to_string(),
            media_conf: mp4::MediaConfig::AvcConfig(mp4::AvcConfig {
                // The display size: a padded column or row is cropped by readers.
                width: self.width as u16,
                height: self.height as u16,
                seq_param_set: sps,
                pic_param_set: pps,
            }),
        };
        let to_io = |e: mp4::Error| io::Error::other(e.to_string());
        let size = Cell::new(0u64);
        let duration = self.sample_duration;
        write_atomic(&self.path, |w| {
            let mut mp4 = mp4::Mp4Writer::write_start(w, &config).map_err(to_io)?;
            mp4.add_track(&track).map_err(to_io)?;
            for (i, s) in self.samples.into_iter().enumerate() {
                let sample = mp4::Mp4Sample {
                    start_time: i as u64 * duration as u64,
                    duration,
                    rendering_offset: 0,
                    is_sync: s.keyframe,
                    bytes: mp4::Bytes::from(s.bytes),
                };
                mp4.write_sample(1, &sample).map_err(to_io)?;
            }
            mp4.write_end().map_err(to_io)?;
            let w = mp4.into_writer();
            size.set(w.stream_position()?);
            Ok(())
        })?;
        Ok(size.get())
    }
}
