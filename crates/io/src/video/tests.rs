//! Frame patterns, output parsing and frame-rate fractions.

use std::fs;
use std::path::{Path, PathBuf};

use super::yuv::rate_fraction;
use super::*;

fn touch(dir: &Path, names: &[&str]) {
    for n in names {
        fs::write(dir.join(n), b"x").unwrap();
    }
}

fn pattern_in(dir: &Path, tail: &str) -> FramePattern {
    FramePattern::parse(&format!("{}/{tail}", dir.display())).unwrap()
}

fn indices(frames: &[(u64, PathBuf)]) -> Vec<u64> {
    frames.iter().map(|(i, _)| *i).collect()
}

#[test]
fn a_zero_padded_pattern_names_and_lists_its_frames_only() {
    let dir = tempfile::tempdir().unwrap();
    touch(
        dir.path(),
        &[
            "0002.png",
            "0001.png",
            "0003.png",
            "12.png",
            "0004.jpg",
            "notes.txt",
        ],
    );
    let p = pattern_in(dir.path(), "%04d.png");
    assert!(!p.is_folder());
    assert_eq!(p.extension().as_deref(), Some("png"));
    assert_eq!(p.path(12), dir.path().join("0012.png"));
    let frames = p.list().unwrap();
    assert_eq!(indices(&frames), [1, 2, 3]);
    assert_eq!(frames[0].1, dir.path().join("0001.png"));
}

#[test]
fn a_plain_percent_d_takes_unpadded_numbers_and_a_width_pads_with_spaces() {
    let dir = tempfile::tempdir().unwrap();
    touch(dir.path(), &["f9.PNG", "f10.PNG", "f007.PNG"]);
    let p = pattern_in(dir.path(), "f%d.PNG");
    assert_eq!(p.extension().as_deref(), Some("png"));
    assert_eq!(p.path(7), dir.path().join("f7.PNG"));
    // f007 is not what %d writes for 7, so it is not frame 7.
    assert_eq!(indices(&p.list().unwrap()), [9, 10]);
    let spaced = FramePattern::parse("out/%5d.exr").unwrap();
    assert_eq!(spaced.path(3), PathBuf::from("out/    3.exr"));
}

#[test]
fn a_double_percent_is_a_literal_percent() {
    let dir = tempfile::tempdir().unwrap();
    touch(dir.path(), &["50%_1.png", "50%_2.png"]);
    let p = pattern_in(dir.path(), "50%%_%d.png");
    assert_eq!(p.path(1), dir.path().join("50%_1.png"));
    assert_eq!(indices(&p.list().unwrap()), [1, 2]);
}

#[test]
fn bad_patterns_are_refused_naming_the_pattern() {
    for (text, says) in [
        ("a%04d_%d.png", "two frame numbers"),
        ("a%s.png", "not a frame number"),
        ("no_number_here.png", "neither a folder nor a frame pattern"),
        ("f%03d/x.png", "in the file name"),
    ] {
        let msg = FramePattern::parse(text).unwrap_err().to_string();
        assert!(msg.contains(text) && msg.contains(says), "{msg}");
    }
}

#[test]
fn a_gap_names_the_missing_frame_its_file_and_its_neighbours() {
    let dir = tempfile::tempdir().unwrap();
    touch(dir.path(), &["0010.png", "0011.png", "0013.png"]);
    let p = pattern_in(dir.path(), "%04d.png");
    let msg = p.list().unwrap_err().to_string();
    let want = format!(
        "file number 12 ({}) is missing between numbers 11 and 13: a sequence must have no gaps",
        dir.path().join("0012.png").display()
    );
    assert_eq!(msg, want);
}

#[test]
fn no_frames_found_names_the_pattern() {
    let dir = tempfile::tempdir().unwrap();
    let text = format!("{}/%04d.png", dir.path().display());
    let msg = FramePattern::parse(&text)
        .unwrap()
        .list()
        .unwrap_err()
        .to_string();
    assert_eq!(msg, format!("no frames found for {text}"));
    let missing_dir = format!("{}/nowhere/%d.png", dir.path().display());
    let err = FramePattern::parse(&missing_dir)
        .unwrap()
        .list()
        .unwrap_err();
    assert!(matches!(err, VideoError::NoFrames { .. }), "{err}");
}

#[test]
fn a_folder_lists_its_images_by_the_number_in_their_names() {
    let dir = tempfile::tempdir().unwrap();
    touch(
        dir.path(),
        &["shot_10.png", "shot_9.png", "shot_11.png", "readme.txt"],
    );
    let p = FramePattern::parse(dir.path().to_str().unwrap()).unwrap();
    assert!(p.is_folder());
    assert_eq!(p.extension().as_deref(), Some("png"));
    let frames = p.list().unwrap();
    assert_eq!(indices(&frames), [9, 10, 11]);
    assert_eq!(frames[0].1, dir.path().join("shot_9.png"));
    assert_eq!(p.path(3), dir.path().join("0003.png"));
}

#[test]
fn a_folder_of_mixed_kinds_duplicates_or_unnumbered_images_is_refused() {
    let mixed = tempfile::tempdir().unwrap();
    touch(mixed.path(), &["1.png", "2.jpg"]);
    let msg = FramePattern::parse(mixed.path().to_str().unwrap())
        .unwrap()
        .list()
        .unwrap_err()
        .to_string();
    assert!(msg.contains(".jpg, .png"), "{msg}");

    let dup = tempfile::tempdir().unwrap();
    touch(dup.path(), &["a_1.png", "b_1.png"]);
    let msg = FramePattern::parse(dup.path().to_str().unwrap())
        .unwrap()
        .list()
        .unwrap_err()
        .to_string();
    assert!(msg.contains("both have frame number 1"), "{msg}");

    let unnumbered = tempfile::tempdir().unwrap();
    touch(unnumbered.path(), &["1.png", "cover.png"]);
    let msg = FramePattern::parse(unnumbered.path().to_str().unwrap())
        .unwrap()
        .list()
        .unwrap_err()
        .to_string();
    assert!(msg.contains("cover.png has no frame number"), "{msg}");
}

#[test]
fn a_gap_in_a_folder_guesses_the_missing_name_from_its_neighbour() {
    let dir = tempfile::tempdir().unwrap();
    touch(dir.path(), &["f_008.exr", "f_010.exr"]);
    let msg = FramePattern::parse(dir.path().to_str().unwrap())
        .unwrap()
        .list()
        .unwrap_err()
        .to_string();
    assert!(
        msg.contains("file number 9 (")
            && msg.contains("f_009.exr) is missing between numbers 8 and 10"),
        "{msg}"
    );
}

#[test]
fn outputs_parse_by_extension_and_flag() {
    assert_eq!(
        VideoOutput::parse("a/x.MP4", false).unwrap(),
        VideoOutput::Mp4("a/x.MP4".into())
    );
    assert_eq!(
        VideoOutput::parse("x.apng", false).unwrap(),
        VideoOutput::Apng("x.apng".into())
    );
    assert_eq!(
        VideoOutput::parse("x.png", true).unwrap(),
        VideoOutput::Apng("x.png".into())
    );
    match VideoOutput::parse("out/%04d.exr", false).unwrap() {
        VideoOutput::Sequence { pattern, kind } => {
            assert_eq!(kind, crate::image_file::OutputKind::Exr);
            assert_eq!(pattern.path(1), PathBuf::from("out/0001.exr"));
        }
        other => panic!("{other:?}"),
    }
    let png = VideoOutput::parse("x.png", false).unwrap_err().to_string();
    assert!(
        png.contains("x.png") && png.contains("--apng") && png.contains("%04d"),
        "{png}"
    );
    for bad in ["x.gif", "out/%04d.jpg", "x.mp4%d"] {
        let msg = VideoOutput::parse(bad, false).unwrap_err().to_string();
        assert!(msg.contains(bad) && msg.contains(".png"), "{msg}");
    }
    assert!(VideoOutput::parse("x.mp4", true).is_err());
    assert!(VideoOutput::parse("out/%04d.png", true).is_err());
}

#[test]
fn frame_rates_become_exact_fractions() {
    assert_eq!(rate_fraction(30.0), (30, 1));
    assert_eq!(rate_fraction(29.97), (30000, 1001));
    assert_eq!(rate_fraction(23.976), (24000, 1001));
    assert_eq!(rate_fraction(59.94), (60000, 1001));
    assert_eq!(rate_fraction(12.5), (25, 2));
    assert_eq!(rate_fraction(0.01), (1, 100));
    let (p, q) = rate_fraction(std::f64::consts::PI);
    assert!(
        (p as f64 / q as f64 - std::f64::consts::PI).abs() < 1e-6,
        "{p}/{q}"
    );
}

#[test]
fn the_default_bit_rate_scales_with_the_frame_and_has_a_floor() {
    assert_eq!(default_bitrate(1920, 1080, 30.0), 12_441_600);
    assert_eq!(default_bitrate(64, 48, 30.0), MIN_DEFAULT_BITRATE);
}
