//! Writing and reading MP4, APNG and sequences.

use std::path::Path;
use std::process::Command;

use raster::{linear_to_srgb, srgb_to_linear};

use super::*;
use crate::image_file::{read_image, ImageMeta, PngDepth};

/// Gradients with a disc moving across them, in linear light: smooth as a natural picture is,
/// the disc's edge blurred over a quarter of the height (a sharp edge of saturated colour is
/// beyond 4:2:0 chroma, whatever the encoder: 33 to 35 dB was the ceiling of the conversion
/// alone with a 2-pixel edge at 33 x 17).
fn synthetic(w: usize, h: usize, t: usize) -> [Vec<f32>; 3] {
    let (cx, cy) = (w as f32 * (0.25 + 0.05 * t as f32), h as f32 * 0.5);
    let radius = h as f32 * 0.3;
    let edge = (h as f32 / 4.0).max(2.0);
    let mut out: [Vec<f32>; 3] = std::array::from_fn(|_| Vec::with_capacity(w * h));
    for y in 0..h {
        for x in 0..w {
            let (fx, fy) = (x as f32 / w as f32, y as f32 / h as f32);
            let d = ((x as f32 - cx).powi(2) + (y as f32 - cy).powi(2)).sqrt();
            // A soft edge, as an optical render has.
            let disc = ((radius - d) / edge + 0.5).clamp(0.0, 1.0);
            let e = [0.2 + 0.6 * fx, 0.3 + 0.4 * fy, 0.7 - 0.4 * fx * fy];
            let tint = [0.9, 0.5, 0.2];
            for c in 0..3 {
                out[c].push(srgb_to_linear(e[c] * (1.0 - disc) + tint[c] * disc));
            }
        }
    }
    out
}

fn settings(fps: f64) -> EncodeSettings {
    EncodeSettings {
        fps,
        bitrate_bps: None,
        png_depth: PngDepth::Eight,
        display: Default::default(),
    }
}

fn code8(v: f32) -> f64 {
    (linear_to_srgb(v) * 255.0).round() as f64
}

/// PSNR in dB of two linear pictures, compared as 8-bit sRGB codes.
fn psnr(a: &[Vec<f32>; 3], b: &[Vec<f32>; 3]) -> f64 {
    let (mut sum, mut n) = (0.0, 0usize);
    for c in 0..3 {
        for (x, y) in a[c].iter().zip(&b[c]) {
            sum += (code8(*x) - code8(*y)).powi(2);
            n += 1;
        }
    }
    let mse = sum / n as f64;
    if mse == 0.0 {
        return f64::INFINITY;
    }
    10.0 * (255.0f64 * 255.0 / mse).log10()
}

fn write_mp4(path: &Path, w: usize, h: usize, frames: usize, fps: f64) -> VideoSummary {
    let out = VideoOutput::Mp4(path.to_path_buf());
    let mut writer = VideoWriter::create(&out, w, h, frames, &settings(fps)).unwrap();
    for t in 0..frames {
        writer
            .push(t as u64, &synthetic(w, h, t), &ImageMeta::default())
            .unwrap();
    }
    writer.finish().unwrap()
}

/// Writes, reads back and checks size, count, rate and per-frame PSNR; returns the worst.
fn round_trip(w: usize, h: usize, fps: f64) -> f64 {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("v.mp4");
    let frames = 12;
    let summary = write_mp4(&path, w, h, frames, fps);
    assert_eq!(summary.frames, frames);
    assert_eq!(summary.bytes, std::fs::metadata(&path).unwrap().len());
    let odd = w % 2 == 1 || h % 2 == 1;
    assert_eq!(summary.padded, odd.then_some((w + w % 2, h + h % 2)));
    let mut reader = Mp4Reader::open(&path).unwrap();
    assert_eq!((reader.width(), reader.height()), (w, h));
    assert_eq!(reader.frame_count(), frames);
    let (p, q) = super::yuv::rate_fraction(fps);
    assert!(
        (reader.fps() - p as f64 / q as f64).abs() < 1e-9,
        "{}",
        reader.fps()
    );
    let mut worst = f64::INFINITY;
    let mut t = 0;
    while let Some(img) = reader.next_frame().unwrap() {
        assert_eq!((img.width, img.height), (w, h));
        let db = psnr(&img.channels, &synthetic(w, h, t));
        assert!(db >= 35.0, "{w} x {h} frame {t}: {db:.1} dB");
        worst = worst.min(db);
        t += 1;
    }
    assert_eq!(t, frames);
    worst
}

#[test]
fn an_mp4_round_trips_above_35_db_at_even_and_odd_sizes() {
    let even = round_trip(64, 48, 30.0);
    let odd = round_trip(33, 17, 24.0);
    let ntsc = round_trip(48, 32, 29.97);
    println!("worst PSNR: 64x48 {even:.1} dB, 33x17 {odd:.1} dB, 48x32 @29.97 {ntsc:.1} dB");
}

/// `ffprobe`'s view of the first video stream, or `None` when it is not installed.
fn ffprobe(path: &Path) -> Option<serde_json::Value> {
    let out = Command::new("ffprobe")
        .args([
            "-v",
            "error",
            "-select_streams",
            "v:0",
            "-count_frames",
            "-show_entries",
        ])
        .arg("stream=codec_name,width,height,r_frame_rate,nb_read_frames,pix_fmt")
        .args(["-of", "json"])
        .arg(path)
        .output()
        .ok()?;
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    Some(json["streams"][0].clone())
}

#[test]
fn ffprobe_reads_the_mp4_as_h264_yuv420p_of_the_right_size_count_and_rate() {
    let dir = tempfile::tempdir().unwrap();
    for (w, h, fps, rate) in [(64, 48, 30.0, "30/1"), (48, 32, 29.97, "30000/1001")] {
        let path = dir.path().join(format!("{w}.mp4"));
        write_mp4(&path, w, h, 7, fps);
        let Some(s) = ffprobe(&path) else {
            println!("note: ffprobe is not on PATH; the MP4 was not checked by ffmpeg");
            return;
        };
        assert_eq!(s["codec_name"], "h264", "{s}");
        assert_eq!(s["pix_fmt"], "yuv420p", "{s}");
        assert_eq!(
            (s["width"].as_u64(), s["height"].as_u64()),
            (Some(w as u64), Some(h as u64)),
            "{s}"
        );
        assert_eq!(s["r_frame_rate"], rate, "{s}");
        assert_eq!(s["nb_read_frames"], "7", "{s}");
    }
    let odd = dir.path().join("odd.mp4");
    write_mp4(&odd, 33, 17, 3, 30.0);
    if let Some(s) = ffprobe(&odd) {
        // The track says 33 x 17; H.264 cannot crop one pixel of 4:2:0, so a player may
        // show the coded 34 x 18.
        let size = (s["width"].as_u64(), s["height"].as_u64());
        assert!(
            [(Some(33), Some(17)), (Some(34), Some(18))].contains(&size),
            "{s}"
        );
        assert_eq!(s["nb_read_frames"], "3", "{s}");
    }
}

#[test]
fn bad_mp4_files_are_errors_naming_the_file_never_panics() {
    let dir = tempfile::tempdir().unwrap();
    let good = dir.path().join("good.mp4");
    write_mp4(&good, 32, 16, 4, 30.0);
    let bytes = std::fs::read(&good).unwrap();
    let mut cases: Vec<(String, Vec<u8>)> = vec![
        ("empty".into(), Vec::new()),
        (
            "garbage".into(),
            (0..4000u32).map(|i| (i * 7919 % 251) as u8).collect(),
        ),
        ("png".into(), b"\x89PNG\r\n\x1a\n0000".to_vec()),
    ];
    for cut in [8, 40, bytes.len() / 3, bytes.len() / 2, bytes.len() - 1] {
        cases.push((format!("cut{cut}"), bytes[..cut].to_vec()));
    }
    // Damaged picture data: the container reads, the decoder meets nonsense.
    let mut flipped = bytes.clone();
    for b in flipped.iter_mut().skip(60).step_by(3).take(bytes.len() / 4) {
        *b ^= 0x5a;
    }
    cases.push(("flipped".into(), flipped));
    for (name, data) in cases {
        let path = dir.path().join(format!("{name}.mp4"));
        std::fs::write(&path, &data).unwrap();
        let result = Mp4Reader::open(&path).and_then(|mut r| {
            let mut frames = 0;
            while r.next_frame()?.is_some() {
                frames += 1;
            }
            Ok(frames)
        });
        match result {
            Err(e) => assert!(
                e.to_string().contains(&*path.to_string_lossy()),
                "{name}: {e}"
            ),
            Ok(frames) => assert_eq!(name, "flipped", "{name} read {frames} frames"),
        }
    }
}

#[test]
fn an_mp4_without_a_video_track_is_refused_naming_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("audio.mp4");
    let config = mp4::Mp4Config {
        major_brand: mp4::FourCC::from(*b"isom"),
        minor_version: 512,
        compatible_brands: vec![mp4::FourCC::from(*b"isom")],
        timescale: 1000,
    };
    let mut buf = std::io::Cursor::new(Vec::new());
    let mut w = mp4::Mp4Writer::write_start(&mut buf, &config).unwrap();
    w.add_track(&mp4::TrackConfig::from(mp4::MediaConfig::AacConfig(
        mp4::AacConfig::default(),
    )))
    .unwrap();
    w.write_end().unwrap();
    std::fs::write(&path, buf.into_inner()).unwrap();
    let msg = Mp4Reader::open(&path).err().unwrap().to_string();
    assert!(
        msg.contains("audio.mp4") && msg.contains("no video track"),
        "{msg}"
    );
}

#[test]
fn an_unfinished_or_short_video_leaves_nothing_behind() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("v.mp4");
    let out = VideoOutput::Mp4(path.clone());
    let mut writer = VideoWriter::create(&out, 16, 16, 3, &settings(30.0)).unwrap();
    writer
        .push(0, &synthetic(16, 16, 0), &ImageMeta::default())
        .unwrap();
    drop(writer);
    let mut writer = VideoWriter::create(&out, 16, 16, 3, &settings(30.0)).unwrap();
    writer
        .push(0, &synthetic(16, 16, 0), &ImageMeta::default())
        .unwrap();
    let msg = writer.finish().unwrap_err().to_string();
    assert!(
        msg.contains("1 frames written, but 3 were announced"),
        "{msg}"
    );
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
}

#[test]
fn a_frame_of_another_size_is_refused_naming_the_frame_and_both_sizes() {
    let dir = tempfile::tempdir().unwrap();
    let out = VideoOutput::Apng(dir.path().join("a.png"));
    let mut writer = VideoWriter::create(&out, 8, 6, 2, &settings(10.0)).unwrap();
    let msg = writer
        .push_frame(4, 8, 5, &synthetic(8, 5, 0), &ImageMeta::default())
        .unwrap_err()
        .to_string();
    assert!(
        msg.contains("frame 4 is 8 x 5, but the video is 8 x 6"),
        "{msg}"
    );
    let msg = writer
        .push(5, &synthetic(8, 5, 0), &ImageMeta::default())
        .unwrap_err()
        .to_string();
    assert!(
        msg.contains("frame 5 is 40 pixels, but the video is 8 x 6"),
        "{msg}"
    );
}

#[test]
fn an_apng_holds_every_frame_with_its_delay_and_exact_pixels() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("anim.png");
    let (w, h) = (9, 7);
    let out = VideoOutput::parse(path.to_str().unwrap(), true).unwrap();
    let meta = ImageMeta {
        arcmin_per_px: Some(0.5),
        text: vec![],
        ..ImageMeta::default()
    };
    let mut writer = VideoWriter::create(&out, w, h, 3, &settings(12.5)).unwrap();
    for t in 0..3 {
        writer.push(t, &synthetic(w, h, t as usize), &meta).unwrap();
    }
    let summary = writer.finish().unwrap();
    assert_eq!(summary.frames, 3);
    let file = std::fs::File::open(&path).unwrap();
    let mut reader = png::Decoder::new(std::io::BufReader::new(file))
        .read_info()
        .unwrap();
    let info = reader.info();
    assert_eq!(info.animation_control.map(|a| a.num_frames), Some(3));
    assert!(info
        .uncompressed_latin1_text
        .iter()
        .any(|t| t.text == "0.5"));
    let mut buf = vec![0u8; reader.output_buffer_size().unwrap()];
    for t in 0..3 {
        reader.next_frame(&mut buf).unwrap();
        let fc = reader.info().frame_control.unwrap();
        // 12.5 frames/s is 2/25 s a frame.
        assert_eq!((fc.delay_num, fc.delay_den), (2, 25));
        let want = crate::image_file::srgb_samples(
            w,
            &synthetic(w, h, t),
            PngDepth::Eight,
            &Default::default(),
        );
        assert_eq!(&buf[..want.len()], &want[..], "frame {t}");
    }
    // read_image takes the first frame, as of any PNG.
    assert_eq!(read_image(&path).unwrap().width, w);
}

#[test]
fn a_sequence_writes_one_file_per_frame_by_its_number_creating_the_folder() {
    let dir = tempfile::tempdir().unwrap();
    let text = format!("{}/new/sub/f%03d.png", dir.path().display());
    let out = VideoOutput::parse(&text, false).unwrap();
    let (w, h) = (5, 4);
    let mut writer = VideoWriter::create(&out, w, h, 3, &settings(30.0)).unwrap();
    for t in 5..8u64 {
        writer
            .push(t, &synthetic(w, h, t as usize), &ImageMeta::default())
            .unwrap();
    }
    let summary = writer.finish().unwrap();
    let pattern = FramePattern::parse(&text).unwrap();
    let files = pattern.list().unwrap();
    assert_eq!(files.iter().map(|f| f.0).collect::<Vec<_>>(), [5, 6, 7]);
    let total: u64 = files
        .iter()
        .map(|f| std::fs::metadata(&f.1).unwrap().len())
        .sum();
    assert_eq!(summary.bytes, total);
    let back = read_image(&files[0].1).unwrap();
    assert!(psnr(&back.channels, &synthetic(w, h, 5)).is_infinite());
}

#[test]
fn every_frame_takes_the_settings_display_map_and_exr_frames_stay_linear() {
    use crate::tonemap::{DisplayMap, Tonemap, TONEMAP_KEY};
    let dir = tempfile::tempdir().unwrap();
    // The encoder's smallest frame is 16 x 16.
    let (w, h) = (16, 16);
    // Ten times white in one corner: clip would show it white, exposure below it.
    let mut frame = synthetic(w, h, 0);
    frame[0][0] = 10.0;
    let display = DisplayMap::new(Tonemap::Exposure, -1.0).unwrap();
    let settings = EncodeSettings {
        display,
        ..settings(30.0)
    };
    for ext in ["png", "exr"] {
        let text = format!("{}/{ext}/%d.{ext}", dir.path().display());
        let out = VideoOutput::parse(&text, false).unwrap();
        let mut writer = VideoWriter::create(&out, w, h, 1, &settings).unwrap();
        // The frame's own map is replaced by the video's.
        writer.push(0, &frame, &ImageMeta::default()).unwrap();
        writer.finish().unwrap();
        let path = FramePattern::parse(&text).unwrap().path(0);
        let back = read_image(&path).unwrap();
        if ext == "exr" {
            assert_eq!(back.channels, frame);
            continue;
        }
        let curve = display.curve();
        let want = |v: f32| (curve.srgb(v) * 255.0).round();
        for (c, (got, given)) in back.channels.iter().zip(&frame).enumerate() {
            for (i, (v, g)) in got.iter().zip(given).enumerate() {
                assert_eq!(code8(*v), want(*g) as f64, "channel {c} pixel {i}");
            }
        }
        assert!(code8(back.channels[0][0]) < 255.0);
        let bytes = std::fs::read(&path).unwrap();
        assert!(bytes
            .windows(TONEMAP_KEY.len())
            .any(|s| s == TONEMAP_KEY.as_bytes()));
    }
    // An MP4 is encoded from the mapped values: the bright corner is not white.
    let out = VideoOutput::Mp4(dir.path().join("a.mp4"));
    let mut writer = VideoWriter::create(&out, w, h, 1, &settings).unwrap();
    let flat: [Vec<f32>; 3] = std::array::from_fn(|_| vec![10.0; w * h]);
    writer.push(0, &flat, &ImageMeta::default()).unwrap();
    writer.finish().unwrap();
    let mut reader = Mp4Reader::open(&dir.path().join("a.mp4")).unwrap();
    let back = reader.next_frame().unwrap().unwrap();
    // 1 - exp(-5) is 0.9933 linear, code 254 of 255; H.264 may move it by a code or two.
    let code = code8(back.channels[1][w + 1]);
    assert!((250.0..255.0).contains(&code), "{code}");
}

/// Encode speed at 1280 x 720 (run with `--ignored --nocapture`).
#[test]
#[ignore]
fn encode_speed_at_720p() {
    let dir = tempfile::tempdir().unwrap();
    let (w, h, n) = (1280, 720, 60);
    let frames: Vec<_> = (0..n).map(|t| synthetic(w, h, t)).collect();
    let out = VideoOutput::Mp4(dir.path().join("hd.mp4"));
    let start = std::time::Instant::now();
    let mut writer = VideoWriter::create(&out, w, h, n, &settings(30.0)).unwrap();
    for (t, f) in frames.iter().enumerate() {
        writer.push(t as u64, f, &ImageMeta::default()).unwrap();
    }
    let summary = writer.finish().unwrap();
    let secs = start.elapsed().as_secs_f64();
    let mut reader = Mp4Reader::open(&dir.path().join("hd.mp4")).unwrap();
    let start = std::time::Instant::now();
    let mut decoded = Vec::new();
    while let Some(img) = reader.next_frame().unwrap() {
        decoded.push(img);
    }
    let read_secs = start.elapsed().as_secs_f64();
    let worst = decoded
        .iter()
        .zip(&frames)
        .map(|(img, f)| psnr(&img.channels, f))
        .fold(f64::INFINITY, f64::min);
    // The colour conversions alone, to tell them from the codec.
    let start = std::time::Instant::now();
    let yuv = super::yuv::rgb_to_yuv420(w, h, &frames[0], (w, h), &Default::default());
    let to_yuv = start.elapsed().as_secs_f64();
    let planes = super::yuv::YuvPlanes {
        y: &yuv.y,
        u: &yuv.u,
        v: &yuv.v,
        y_stride: w,
        c_stride: w / 2,
        width: w,
        height: h,
    };
    let lut = crate::image_file::srgb_decode_table(u8::MAX as u32);
    let start = std::time::Instant::now();
    super::yuv::yuv420_to_rgb(&planes, w, h, &lut, &super::sps::Signal::BT709_LIMITED).unwrap();
    let to_rgb = start.elapsed().as_secs_f64();
    println!(
        "720p conversion: to YUV {:.1} ms, to RGB {:.1} ms",
        to_yuv * 1e3,
        to_rgb * 1e3
    );
    println!(
        "720p: encode {:.1} frames/s, decode {:.1} frames/s, {} bytes ({:.2} Mbit/s), worst {worst:.1} dB",
        n as f64 / secs,
        n as f64 / read_secs,
        summary.bytes,
        summary.bytes as f64 * 8.0 / (n as f64 / 30.0) / 1e6
    );
}
