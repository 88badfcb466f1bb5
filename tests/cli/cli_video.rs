//! `vsi video` and `vsi animate` end to end, on clips this test makes: a 96 x 64 sequence
//! whose near box moves across a floor, with a depth map per frame.

use std::path::{Path, PathBuf};

use assert_cmd::Command;

use crate::shared_files::save_png_whole;

const W: u32 = 96;
const H: u32 = 64;
const FRAMES: u32 = 6;

fn vsi() -> Command {
    Command::cargo_bin("vsi").unwrap()
}

/// Depth in mm of pixel (x, y) of frame `f`: a box at 0.5 m moving right over a wall at 4 m.
fn depth_mm(f: u32, x: u32, y: u32) -> u16 {
    let x0 = 10 + 8 * f;
    if (x0..x0 + 24).contains(&x) && (20..44).contains(&y) {
        500
    } else {
        4000
    }
}

/// Writes the clip (`in/%04d.png`, `depth/%04d.png`, frames numbered from 1 as Blender does)
/// into `dir`.
fn make_clip(dir: &Path) -> (String, String) {
    std::fs::create_dir_all(dir.join("in")).unwrap();
    std::fs::create_dir_all(dir.join("depth")).unwrap();
    for f in 0..FRAMES {
        // A grey checkerboard under smooth colour: 4:2:0 video halves the chroma's
        // resolution, so sharp colour edges are the codec's loss, not the renderer's.
        let photo = image::RgbImage::from_fn(W, H, |x, y| {
            let check = (((x + 2 * f) / 6 + y / 6) % 2) as u8;
            let v = 40 + 150 * check;
            image::Rgb([v + (x * 60 / W) as u8, v + 20, v + (y * 60 / H) as u8])
        });
        let depth = image::ImageBuffer::<image::Luma<u16>, Vec<u16>>::from_fn(W, H, |x, y| {
            image::Luma([depth_mm(f, x, y)])
        });
        save_png_whole(photo, &dir.join(format!("in/{:04}.png", f + 1)));
        save_png_whole(depth, &dir.join(format!("depth/{:04}.png", f + 1)));
    }
    (
        dir.join("in/%04d.png").display().to_string(),
        dir.join("depth/%04d.png").display().to_string(),
    )
}

/// The shared clip, written once per test process (nextest gives each test its own), each
/// file whole ([`save_png_whole`]).
fn clip() -> (String, String) {
    static CLIP: std::sync::OnceLock<(String, String)> = std::sync::OnceLock::new();
    CLIP.get_or_init(|| make_clip(&Path::new(env!("CARGO_TARGET_TMPDIR")).join("video-clip")))
        .clone()
}

/// `vsi video normal` on the clip with `extra` flags; asserts success.
fn video(extra: &[&str]) {
    let (frames, depth) = clip();
    vsi()
        .args(["video", "normal", "--mono", "--frames", &frames])
        .args(["--depth-frames", &depth, "--depth-unit", "mm"])
        .args(["--fov-deg", "30", "--quiet"])
        .args(extra)
        .assert()
        .success();
}

fn rgb8(path: &Path) -> Vec<u8> {
    image::open(path).unwrap().to_rgb8().into_raw()
}

/// PSNR (dB) between two 8-bit pictures of one size.
fn psnr(a: &[u8], b: &[u8]) -> f64 {
    assert_eq!(a.len(), b.len());
    let mse: f64 = a
        .iter()
        .zip(b)
        .map(|(&x, &y)| (x as f64 - y as f64).powi(2))
        .sum::<f64>()
        / a.len() as f64;
    10.0 * (255.0f64 * 255.0 / mse.max(1e-12)).log10()
}

fn ffprobe(path: &Path) -> Option<serde_json::Value> {
    let out = std::process::Command::new("ffprobe")
        .args(["-v", "error", "-select_streams", "v:0", "-count_frames"])
        .args([
            "-show_entries",
            "stream=codec_name,width,height,r_frame_rate,nb_read_frames,pix_fmt",
        ])
        .args(["-of", "json"])
        .arg(path)
        .output()
        .ok()?;
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    Some(v["streams"][0].clone())
}

#[test]
fn a_clip_with_depth_per_frame_becomes_h264_matching_vsi_render_frame_by_frame() {
    let (frames, depth) = clip();
    let dir = tempfile::tempdir().unwrap();
    let mp4 = dir.path().join("seen.mp4");
    video(&["--fps", "24", "-o", mp4.to_str().unwrap()]);
    let sidecar: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("seen.json")).unwrap()).unwrap();
    assert_eq!(sidecar["frames"].as_array().unwrap().len(), FRAMES as usize);
    match ffprobe(&mp4) {
        Some(s) => {
            assert_eq!(s["codec_name"], "h264", "{s}");
            assert_eq!(s["pix_fmt"], "yuv420p", "{s}");
            assert_eq!(s["r_frame_rate"], "24/1", "{s}");
            assert_eq!(s["nb_read_frames"], FRAMES.to_string(), "{s}");
            assert_eq!(
                (s["width"].as_u64(), s["height"].as_u64()),
                (Some(96), Some(64))
            );
        }
        None => eprintln!("note: no ffprobe on PATH; the MP4 is checked by vsi's own reader only"),
    }
    let mut reader = vsi_io::video::Mp4Reader::open(&mp4).unwrap();
    assert_eq!(reader.frame_count(), FRAMES as usize);
    assert!((reader.fps() - 24.0).abs() < 1e-6);
    for f in 0..FRAMES {
        let decoded = reader.next_frame().unwrap().unwrap();
        let frame_png = dir.path().join(format!("render-{f}.png"));
        vsi()
            .args(["render", "normal", "--mono", "--image"])
            .arg(frames.replace("%04d", &format!("{:04}", f + 1)))
            .arg("--depth")
            .arg(depth.replace("%04d", &format!("{:04}", f + 1)))
            .args(["--depth-unit", "mm", "--fov-deg", "30", "--quiet", "-o"])
            .arg(&frame_png)
            .assert()
            .success();
        let mut srgb = Vec::new();
        for i in 0..(W * H) as usize {
            for c in &decoded.channels {
                srgb.push((raster::linear_to_srgb(c[i]) * 255.0).round() as u8);
            }
        }
        let p = psnr(&srgb, &rgb8(&frame_png));
        assert!(p >= 35.0, "frame {f}: {p:.1} dB against vsi render");
    }
}

#[test]
fn sharded_runs_write_the_frames_of_the_unsharded_run_byte_for_byte() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    video(&["-o", d.join("all/%04d.png").to_str().unwrap()]);
    for i in 0..2 {
        video(&[
            "--shard",
            &format!("{i}/2"),
            "-o",
            d.join(format!("part-{i}/%04d.png")).to_str().unwrap(),
        ]);
    }
    for f in 0..FRAMES {
        let name = format!("{f:04}.png");
        let part = d.join(format!("part-{}", f % 2)).join(&name);
        assert_eq!(
            std::fs::read(d.join("all").join(&name)).unwrap(),
            std::fs::read(&part).unwrap(),
            "frame {f}"
        );
        assert!(!d.join(format!("part-{}", (f + 1) % 2)).join(&name).exists());
    }
    // The union of the parts is the clip.
    let joined = d.join("joined.mp4");
    vsi()
        .args(["video", "join"])
        .arg(d.join("part-*/%04d.png"))
        .args(["--fps", "12", "--quiet", "-o"])
        .arg(&joined)
        .assert()
        .success();
    let reader = vsi_io::video::Mp4Reader::open(&joined).unwrap();
    assert_eq!(reader.frame_count(), FRAMES as usize);
    // A range renders only its frames, named by their place in the clip.
    video(&[
        "--frames-range",
        "2:4",
        "-o",
        d.join("range/%04d.png").to_str().unwrap(),
    ]);
    let mut names: Vec<String> = std::fs::read_dir(d.join("range"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".png"))
        .collect();
    names.sort();
    assert_eq!(names, ["0002.png", "0003.png"]);
    assert_eq!(
        std::fs::read(d.join("range/0002.png")).unwrap(),
        std::fs::read(d.join("all/0002.png")).unwrap()
    );
}

/// Runs `vsi` with `args`, expecting exit 2, and returns stderr.
fn refused(args: &[&str]) -> String {
    let out = vsi().args(args).output().unwrap();
    assert_eq!(out.status.code(), Some(2), "{args:?}: {out:?}");
    String::from_utf8_lossy(&out.stderr).into_owned()
}

#[test]
fn bad_clips_and_flags_exit_2_naming_the_frame_or_flag() {
    let (frames, depth) = clip();
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let out = d.join("x.mp4");
    let out = out.to_str().unwrap();
    // `vsi video normal --mono --fov-deg 30` with `args`, refused.
    let refused_video = |args: &[&str]| {
        refused(&[&["video", "normal", "--mono", "--fov-deg", "30"][..], args].concat())
    };
    // A missing frame in the middle.
    let gap = d.join("gap");
    std::fs::create_dir_all(&gap).unwrap();
    for f in [1, 2, 4] {
        std::fs::copy(
            frames.replace("%04d", &format!("{f:04}")),
            gap.join(format!("{f:04}.png")),
        )
        .unwrap();
    }
    let gap = gap.join("%04d.png");
    let gap = gap.to_str().unwrap();
    let e = refused_video(&["--frames", gap, "--distance-m", "2", "-o", out]);
    assert!(e.contains("0003"), "{e}");
    // Depth frames that do not match the clip's count.
    let e = refused_video(&["--frames", &frames, "--depth-frames", gap, "-o", out]);
    assert!(e.contains("--depth-frames"), "{e}");
    // No depth at all; a shard to an MP4; a .png without --apng.
    let e = refused_video(&["--frames", &frames, "-o", out]);
    assert!(e.contains("--depth-frames"), "{e}");
    let per_frame = ["--frames", &frames, "--depth-frames", &depth];
    let e = refused_video(&[&per_frame[..], &["--shard", "0/2", "-o", out]].concat());
    assert!(e.contains("--shard"), "{e}");
    let png = d.join("x.png");
    let e = refused_video(&[&per_frame[..], &["-o", png.to_str().unwrap()]].concat());
    assert!(e.contains("--apng"), "{e}");
    let flat = ["--frames", &frames, "--distance-m", "2"];
    let e = refused_video(&[&flat[..], &["--fps", "0", "-o", out]].concat());
    assert!(e.contains("--fps"), "{e}");
    // A frame of another size.
    let sizes = d.join("sizes");
    std::fs::create_dir_all(&sizes).unwrap();
    std::fs::copy(frames.replace("%04d", "0001"), sizes.join("0001.png")).unwrap();
    image::RgbImage::new(W + 2, H)
        .save(sizes.join("0002.png"))
        .unwrap();
    let sizes = sizes.join("%04d.png");
    let e = refused_video(&[
        "--frames",
        sizes.to_str().unwrap(),
        "--distance-m",
        "2",
        "-o",
        out,
    ]);
    assert!(e.contains("0002.png") && e.contains("98 x 64"), "{e}");
    // Writing into the clip's own frames.
    let e = refused_video(&[&flat[..], &["-o", &frames]].concat());
    assert!(e.contains("input frames"), "{e}");
    assert!(!Path::new(out).exists() && !d.join("x.json").exists());
}

/// A card at 0.4 m on the left and a chart at 6 m on the right, both of stripes 4 arcmin
/// wide (at 1 arcmin per pixel).
fn card_and_chart(dir: &Path) -> (PathBuf, PathBuf) {
    let (w, h) = (120u32, 48u32);
    let photo = image::RgbImage::from_fn(w, h, |x, _| {
        let v = if (x / 4) % 2 == 0 { 230 } else { 20 };
        image::Rgb([v, v, v])
    });
    let depth = image::ImageBuffer::<image::Luma<u16>, Vec<u16>>::from_fn(w, h, |x, _| {
        image::Luma([if x < w / 2 { 400 } else { 6000 }])
    });
    let (p, d) = (dir.join("card.png"), dir.join("card-depth.png"));
    photo.save(&p).unwrap();
    depth.save(&d).unwrap();
    (p, d)
}

/// Contrast of the stripes in columns `x0..x1` (mean squared difference of neighbours).
fn stripes(img: &image::RgbImage, x0: u32, x1: u32) -> f64 {
    let mut s = 0.0;
    let mut n = 0.0;
    for y in 8..img.height() - 8 {
        for x in x0..x1 - 1 {
            let a = img.get_pixel(x, y)[1] as f64;
            let b = img.get_pixel(x + 1, y)[1] as f64;
            s += (a - b).powi(2);
            n += 1.0;
        }
    }
    s / n
}

#[test]
fn a_focus_pull_sharpens_the_near_card_and_blurs_the_far_chart_frame_by_frame() {
    let dir = tempfile::tempdir().unwrap();
    let (photo, depth) = card_and_chart(dir.path());
    let out = dir.path().join("pull/%04d.png");
    vsi()
        .args(["animate", "focus-pull", "normal", "--mono", "--image"])
        .arg(&photo)
        .arg("--depth")
        .arg(&depth)
        .args(["--depth-unit", "mm", "--arcmin-per-px", "1"])
        .args([
            "--from-m",
            "6",
            "--to-m",
            "0.4",
            "--seconds",
            "1",
            "--fps",
            "5",
        ])
        .args(["--hold-s", "0.2", "--quiet", "-o"])
        .arg(&out)
        .assert()
        .success();
    // One hold frame at each end (0.2 s at 5 fps) around the five moving frames.
    let frames: Vec<image::RgbImage> = (0..7)
        .map(|f| {
            image::open(dir.path().join(format!("pull/{f:04}.png")))
                .unwrap()
                .to_rgb8()
        })
        .collect();
    assert!(!dir.path().join("pull/0007.png").exists());
    assert_eq!(
        frames[0], frames[1],
        "the first hold repeats the first frame"
    );
    assert_eq!(frames[5], frames[6], "the last hold repeats the last frame");
    let near: Vec<f64> = frames.iter().map(|f| stripes(f, 8, 52)).collect();
    let far: Vec<f64> = frames.iter().map(|f| stripes(f, 68, 112)).collect();
    // Stripes blurred away leave only 8-bit rounding, which need not fall further.
    const FLAT: f64 = 4.0;
    for k in 1..5 {
        assert!(
            near[k + 1] > near[k] || near[k + 1] < FLAT,
            "near card sharpens: {near:?}"
        );
        assert!(
            far[k + 1] < far[k] || far[k] < FLAT,
            "far chart blurs: {far:?}"
        );
    }
    assert!(
        near[6] > 100.0 * FLAT && far[0] > 100.0 * FLAT,
        "{near:?} {far:?}"
    );
    assert!(
        near[0] < near[6] / 10.0 && far[6] < far[0] / 10.0,
        "{near:?} {far:?}"
    );
    let sidecar: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("pull/vsi-video.json")).unwrap())
            .unwrap();
    let last = &sidecar["frames"][6]["setting"];
    assert!(
        (last["fixate_D"].as_f64().unwrap() - 2.5).abs() < 1e-9,
        "{last}"
    );
}

#[test]
fn pupil_and_morph_animations_write_every_frame_and_refuse_a_larger_pupil() {
    let dir = tempfile::tempdir().unwrap();
    let (photo, depth) = card_and_chart(dir.path());
    let apng = dir.path().join("dilate.apng");
    let common = |cmd: &mut Command| {
        cmd.arg("--image")
            .arg(&photo)
            .arg("--depth")
            .arg(&depth)
            .args(["--depth-unit", "mm", "--arcmin-per-px", "1", "--mono"])
            .args(["--seconds", "0.5", "--fps", "6", "--hold-s", "0", "--quiet"]);
    };
    let mut cmd = vsi();
    cmd.args([
        "animate",
        "pupil",
        "normal",
        "--from-mm",
        "3",
        "--to-mm",
        "5",
    ]);
    common(&mut cmd);
    cmd.arg("-o").arg(&apng).assert().success();
    let decoder = image::codecs::png::PngDecoder::new(std::io::BufReader::new(
        std::fs::File::open(&apng).unwrap(),
    ))
    .unwrap();
    assert!(decoder.is_apng().unwrap());
    use image::AnimationDecoder;
    assert_eq!(decoder.apng().unwrap().into_frames().count(), 3);

    let mp4 = dir.path().join("surgery.mp4");
    let mut cmd = vsi();
    cmd.args(["animate", "morph", "keratoconus", "ideal"]);
    common(&mut cmd);
    cmd.arg("-o").arg(&mp4).assert().success();
    let sidecar: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("surgery.json")).unwrap()).unwrap();
    let rms: Vec<f64> = sidecar["frames"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f["setting"]["rms_um"].as_f64().unwrap())
        .collect();
    assert_eq!(rms.len(), 3);
    assert!(rms[0] > rms[1] && rms[1] > rms[2], "{rms:?}");

    let mut cmd = vsi();
    cmd.args([
        "animate",
        "pupil",
        "normal",
        "--from-mm",
        "3",
        "--to-mm",
        "9",
    ]);
    common(&mut cmd);
    let out = cmd
        .arg("-o")
        .arg(dir.path().join("no.mp4"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let e = String::from_utf8_lossy(&out.stderr);
    assert!(e.contains("--to-mm 9"), "{e}");
    assert!(!dir.path().join("no.mp4").exists());
}

#[test]
fn the_cluster_examples_in_docs_are_well_formed() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/cluster");
    let bash = std::process::Command::new("bash")
        .arg("-n")
        .arg(root.join("slurm-array.sh"))
        .output()
        .unwrap();
    assert!(
        bash.status.success(),
        "{}",
        String::from_utf8_lossy(&bash.stderr)
    );
    // PyYAML, where the machine has it, checks the manifest's syntax.
    let yaml = std::process::Command::new("python3")
        .args(["-c", "import sys, yaml; docs = list(yaml.safe_load_all(open(sys.argv[1]))); assert [d['kind'] for d in docs] == ['Job', 'Job']"])
        .arg(root.join("k8s-indexed-job.yaml"))
        .output();
    match yaml {
        Ok(o) if String::from_utf8_lossy(&o.stderr).contains("No module named") => {
            eprintln!("note: no PyYAML; the manifest's syntax is not checked")
        }
        Ok(o) => assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr)),
        Err(_) => eprintln!("note: no python3; the manifest's syntax is not checked"),
    }
}

#[test]
fn join_takes_the_rate_from_the_sidecars_and_refuses_stale_or_missing_frames() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    for i in 0..2 {
        video(&[
            "--fps",
            "25",
            "--shard",
            &format!("{i}/2"),
            "-o",
            d.join(format!("part-{i}/%04d.png")).to_str().unwrap(),
        ]);
    }
    let join = |out: &Path| {
        vsi()
            .args(["video", "join"])
            .arg(d.join("part-*/%04d.png"))
            .args(["--quiet", "-o"])
            .arg(out)
            .output()
            .unwrap()
    };
    let ok = d.join("ok.mp4");
    assert!(join(&ok).status.success());
    let reader = vsi_io::video::Mp4Reader::open(&ok).unwrap();
    assert!((reader.fps() - 25.0).abs() < 1e-9, "the parts' 25 frames/s");
    // A frame file no sidecar records: left over from another run.
    std::fs::copy(d.join("part-0/0000.png"), d.join("part-0/0006.png")).unwrap();
    let out = join(&d.join("stale.mp4"));
    assert_eq!(out.status.code(), Some(2));
    let e = String::from_utf8_lossy(&out.stderr);
    assert!(e.contains("0006.png") && e.contains("sidecar"), "{e}");
    std::fs::remove_file(d.join("part-0/0006.png")).unwrap();
    // The clip's last frame gone.
    std::fs::remove_file(d.join("part-1/0005.png")).unwrap();
    let out = join(&d.join("short.mp4"));
    assert_eq!(out.status.code(), Some(2));
    let e = String::from_utf8_lossy(&out.stderr);
    assert!(e.contains("frame 5"), "{e}");
    // A shard whose run did not finish has no sidecar.
    std::fs::remove_file(d.join("part-1/vsi-video-shard-1-of-2.json")).unwrap();
    let out = join(&d.join("unfinished.mp4"));
    assert_eq!(out.status.code(), Some(2));
    let e = String::from_utf8_lossy(&out.stderr);
    assert!(
        e.contains("part-1") && e.contains("no vsi-video sidecar"),
        "{e}"
    );
    for name in ["stale.mp4", "short.mp4", "unfinished.mp4"] {
        assert!(!d.join(name).exists(), "{name}");
    }
}

#[test]
fn mp4_from_ffmpeg_is_read_with_b_frames_and_a_10_bit_clip_is_refused_with_the_way_out() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let make = |name: &str, extra: &[&str]| {
        std::process::Command::new("ffmpeg")
            .args([
                "-v",
                "error",
                "-y",
                "-f",
                "lavfi",
                "-i",
                "testsrc2=size=96x64:rate=10",
            ])
            .args(["-t", "1.2", "-c:v", "libx264"])
            .args(extra)
            .arg(d.join(name))
            .status()
            .is_ok_and(|s| s.success())
    };
    // x264's defaults: High profile with B-frames, frames stored out of display order.
    if !make("bframes.mp4", &["-pix_fmt", "yuv420p", "-bf", "3"]) {
        eprintln!("note: no ffmpeg with libx264 on PATH; MP4 from another encoder not tested");
        return;
    }
    let out = d.join("seen/%04d.png");
    vsi()
        .args(["video", "normal", "--mono", "--input"])
        .arg(d.join("bframes.mp4"))
        .args(["--distance-m", "2", "--fov-deg", "20", "--quiet", "-o"])
        .arg(&out)
        .assert()
        .success();
    let frames = std::fs::read_dir(d.join("seen"))
        .unwrap()
        .filter(|e| {
            e.as_ref()
                .unwrap()
                .path()
                .extension()
                .is_some_and(|x| x == "png")
        })
        .count();
    assert_eq!(
        frames, 12,
        "every frame, the held-back ones at the end included"
    );
    if make("tenbit.mp4", &["-pix_fmt", "yuv420p10le"]) {
        let e = refused(&[
            "video",
            "normal",
            "--input",
            d.join("tenbit.mp4").to_str().unwrap(),
            "--distance-m",
            "2",
            "--fov-deg",
            "20",
            "-o",
            d.join("no.mp4").to_str().unwrap(),
        ]);
        assert!(e.contains("High 10") && e.contains("yuv420p"), "{e}");
    }
}

#[test]
fn a_presbyopes_focus_pull_repeats_the_frames_past_its_amplitude_instead_of_rendering_them() {
    let dir = tempfile::tempdir().unwrap();
    let (photo, depth) = card_and_chart(dir.path());
    vsi()
        .args([
            "animate",
            "focus-pull",
            "normal",
            "--mono",
            "--age",
            "60",
            "--image",
        ])
        .arg(&photo)
        .arg("--depth")
        .arg(&depth)
        .args([
            "--depth-unit",
            "mm",
            "--arcmin-per-px",
            "1",
            "--ease",
            "linear",
        ])
        .args([
            "--from-m",
            "inf",
            "--to-m",
            "0.25",
            "--seconds",
            "1",
            "--fps",
            "5",
        ])
        .args(["--hold-s", "0", "--quiet", "-o"])
        .arg(dir.path().join("old/%04d.png"))
        .assert()
        .success();
    let sidecar: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("old/vsi-video.json")).unwrap())
            .unwrap();
    let frames = sidecar["frames"].as_array().unwrap();
    // Fixation 0, 1, 2, 3, 4 D; at 60 the eye accommodates at most 0.5 D.
    let repeats: Vec<bool> = frames
        .iter()
        .map(|f| f["repeats_previous"].as_bool().unwrap())
        .collect();
    assert_eq!(repeats, [false, false, true, true, true], "{sidecar}");
    let png = |f: usize| rgb8(&dir.path().join(format!("old/{f:04}.png")));
    assert!(png(1) == png(4) && png(0) != png(1));
}

/// A page that plays `src` muted and reports its size, duration and how far it played.
const PLAYER_HTML: &str = r#"<!DOCTYPE html><html><body><video id="v" src="SRC" muted playsinline autoplay></video>
<pre id="out">pending</pre><pre id="meta">-</pre><script>
const v = document.getElementById('v'), out = document.getElementById('out'), meta = document.getElementById('meta');
v.addEventListener('loadedmetadata', () => { meta.textContent = 'meta ' + v.videoWidth + 'x' + v.videoHeight + ' ' + v.duration.toFixed(3); });
v.addEventListener('error', () => { out.textContent = 'error ' + (v.error && v.error.code); });
v.addEventListener('ended', () => { out.textContent = 'ended ' + v.currentTime.toFixed(3); });
</script></body></html>"#;

#[test]
fn the_mp4_plays_to_its_end_in_chromium() {
    if std::process::Command::new("chromium")
        .arg("--version")
        .output()
        .is_err()
    {
        eprintln!("note: no chromium on PATH; browser playback not tested");
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let mp4 = dir.path().join("seen.mp4");
    video(&["--fps", "24", "-o", mp4.to_str().unwrap()]);
    let page = dir.path().join("play.html");
    std::fs::write(&page, PLAYER_HTML.replace("SRC", "seen.mp4")).unwrap();
    let out = std::process::Command::new("chromium")
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
        ])
        .args(["--no-first-run", "--disable-background-networking"])
        .args(["--disable-component-update", "--disable-sync"])
        .arg(format!(
            "--user-data-dir={}",
            dir.path().join("profile").display()
        ))
        .args([
            "--allow-file-access-from-files",
            "--autoplay-policy=no-user-gesture-required",
        ])
        .args(["--virtual-time-budget=20000", "--dump-dom"])
        .arg(format!("file://{}", page.display()))
        .output()
        .unwrap();
    let dom = String::from_utf8_lossy(&out.stdout);
    let duration = FRAMES as f64 / 24.0;
    assert!(
        dom.contains(&format!("meta {W}x{H} {duration:.3}")),
        "size and duration: {dom}"
    );
    assert!(dom.contains("ended"), "played to the end: {dom}");
}

#[test]
fn mp4_colours_are_read_with_the_matrix_and_range_the_stream_declares() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // A flat patch of sRGB 200, 60, 40, encoded by ffmpeg three ways.
    for (name, matrix, tag, range) in [
        ("bt601-tv", "bt601", "smpte170m", "tv"),
        ("bt601-pc", "bt601", "smpte170m", "pc"),
        ("bt709-tv", "bt709", "bt709", "tv"),
    ] {
        let clip = d.join(format!("{name}.mp4"));
        let made = std::process::Command::new("ffmpeg")
            .args([
                "-v",
                "error",
                "-y",
                "-f",
                "lavfi",
                "-i",
                "color=c=0xC83C28:s=64x48:r=10",
            ])
            .args(["-t", "0.3", "-vf"])
            .arg(format!(
                "scale=out_color_matrix={matrix}:out_range={range},format=yuv420p"
            ))
            .args(["-colorspace", tag, "-color_range", range, "-c:v", "libx264"])
            .arg(&clip)
            .status()
            .is_ok_and(|s| s.success());
        if !made {
            eprintln!("note: no ffmpeg with libx264 on PATH; colour signalling not tested");
            return;
        }
        let out = d.join(format!("{name}/%04d.png"));
        vsi()
            .args(["video", "ideal", "--input"])
            .arg(&clip)
            .args([
                "--distance-m",
                "inf",
                "--arcmin-per-px",
                "1",
                "--quiet",
                "-o",
            ])
            .arg(&out)
            .assert()
            .success();
        let img = image::open(d.join(format!("{name}/0000.png")))
            .unwrap()
            .to_rgb8();
        let px = img.get_pixel(32, 24).0;
        for (got, want) in px.iter().zip([200u8, 60, 40]) {
            assert!(got.abs_diff(want) <= 3, "{name}: {px:?}, not 200, 60, 40");
        }
    }
}
