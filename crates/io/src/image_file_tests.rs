//! Tests of image_file: pixels and metadata through every format.
use super::*;
use raster::AngularSize;

fn ramp(w: usize, h: usize) -> [Vec<f32>; 3] {
    std::array::from_fn(|c| {
        (0..w * h)
            .map(|i| (i as f32 / (w * h) as f32) * (c as f32 + 1.0) / 3.0)
            .collect()
    })
}

#[test]
fn png_round_trips_through_srgb_at_8_and_16_bits() {
    let dir = tempfile::tempdir().unwrap();
    let (w, h) = (7, 5);
    let ch = ramp(w, h);
    for (depth, tol) in [(PngDepth::Eight, 6e-3), (PngDepth::Sixteen, 3e-5)] {
        let p = dir.path().join("a.png");
        let text = vec![("vsi:eye".to_string(), "normal".to_string())];
        write_image(&p, w, h, &ch, depth, &text).unwrap();
        let back = read_image(&p).unwrap();
        assert_eq!(back.encoding, Encoding::Srgb);
        assert_eq!((back.width, back.height), (w, h));
        for (bc, c) in back.channels.iter().zip(&ch) {
            for (a, b) in bc.iter().zip(c) {
                assert!((a - b).abs() < tol, "{depth:?} {a} {b}");
            }
        }
        let bytes = std::fs::read(&p).unwrap();
        assert!(bytes.windows(7).any(|s| s == b"vsi:eye"));
    }
}

#[test]
fn exr_and_npy_are_linear_and_exact() {
    let dir = tempfile::tempdir().unwrap();
    let (w, h) = (6, 4);
    let mut ch = ramp(w, h);
    ch[0][3] = 7.5; // HDR survives
    for name in ["a.exr", "a.npy"] {
        let p = dir.path().join(name);
        write_image(&p, w, h, &ch, PngDepth::Eight, &[]).unwrap();
        let back = read_image(&p).unwrap();
        assert_eq!(back.encoding, Encoding::Linear, "{name}");
        assert_eq!(back.channels, ch, "{name}");
    }
}

#[test]
fn a_bad_extension_and_a_non_image_are_errors_naming_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("out.bmpx");
    let err = write_image(&p, 1, 1, &ramp(1, 1), PngDepth::Eight, &[]).unwrap_err();
    assert!(err.to_string().contains("out.bmpx"));
    assert!(!p.exists());
    let q = dir.path().join("junk.png");
    std::fs::write(&q, b"not a png").unwrap();
    assert!(read_image(&q).unwrap_err().to_string().contains("junk.png"));
}

/// An awkward value (no short decimal form) so that any rounding would show.
const ARCMIN: f64 = 0.123_456_789_012_345_68 / 3.0;

fn with_arcmin(a: f64) -> ImageMeta {
    ImageMeta {
        arcmin_per_px: Some(a),
        text: vec![("vsi:eye".into(), "normal".into())],
        ..ImageMeta::default()
    }
}

#[test]
fn png_and_exr_round_trip_the_arcmin_exactly_and_npy_has_none() {
    let dir = tempfile::tempdir().unwrap();
    let (w, h) = (5, 3);
    let ch = ramp(w, h);
    for (name, depth) in [
        ("a.png", PngDepth::Eight),
        ("b.png", PngDepth::Sixteen),
        ("a.exr", PngDepth::Eight),
    ] {
        let p = dir.path().join(name);
        write_image_with(&p, w, h, &ch, depth, &with_arcmin(ARCMIN)).unwrap();
        let back = read_image(&p).unwrap();
        match back.angular {
            Some(AngularSize::ArcminPerPx(a)) => {
                assert_eq!(a.to_bits(), ARCMIN.to_bits(), "{name}")
            }
            other => panic!("{name}: {other:?}"),
        }
        // Without the field nothing is claimed.
        write_image(&p, w, h, &ch, depth, &[]).unwrap();
        assert_eq!(read_image(&p).unwrap().angular, None, "{name}");
    }
    let p = dir.path().join("a.npy");
    write_image_with(&p, w, h, &ch, PngDepth::Eight, &with_arcmin(ARCMIN)).unwrap();
    assert_eq!(read_image(&p).unwrap().angular, None);
}

#[test]
fn the_exr_written_with_the_exr_crate_still_reads_through_the_image_crate() {
    let dir = tempfile::tempdir().unwrap();
    let (w, h) = (4, 3);
    let mut ch = ramp(w, h);
    ch[2][5] = 12.25;
    let p = dir.path().join("a.exr");
    write_image_with(&p, w, h, &ch, PngDepth::Eight, &with_arcmin(1.5)).unwrap();
    let img = image::open(&p).unwrap();
    assert!(
        matches!(img, image::DynamicImage::ImageRgb32F(_)),
        "{img:?}"
    );
    let rgb = img.to_rgb32f();
    for (i, px) in rgb.pixels().enumerate() {
        assert_eq!(px.0, [ch[0][i], ch[1][i], ch[2][i]], "pixel {i}");
    }
}

#[test]
fn the_arcmin_field_replaces_a_text_chunk_of_the_same_keyword() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("a.png");
    let meta = ImageMeta {
        arcmin_per_px: Some(2.0),
        text: vec![(ARCMIN_PER_PX_KEY.into(), "9".into())],
        ..ImageMeta::default()
    };
    write_image_with(&p, 2, 2, &ramp(2, 2), PngDepth::Eight, &meta).unwrap();
    let bytes = std::fs::read(&p).unwrap();
    let key = ARCMIN_PER_PX_KEY.as_bytes();
    assert_eq!(bytes.windows(key.len()).filter(|s| *s == key).count(), 1);
    assert_eq!(
        read_image(&p).unwrap().angular,
        Some(AngularSize::ArcminPerPx(2.0))
    );
}

#[test]
fn a_display_map_shapes_png_only_and_is_recorded_in_its_text() {
    use crate::tonemap::{DisplayMap, Tonemap, EXPOSURE_KEY, TONEMAP_KEY};
    let dir = tempfile::tempdir().unwrap();
    let (w, h) = (5, 3);
    let mut ch = ramp(w, h);
    ch[1][4] = 40.0; // far above white
    let display = DisplayMap::new(Tonemap::Filmic, 1.5).unwrap();
    let meta = ImageMeta {
        display,
        ..ImageMeta::default()
    };
    let p = dir.path().join("a.png");
    write_image_with(&p, w, h, &ch, PngDepth::Sixteen, &meta).unwrap();
    let png = image::open(&p).unwrap().to_rgb16();
    let curve = display.curve();
    for (i, px) in png.pixels().enumerate() {
        let want = [0, 1, 2].map(|c| (curve.srgb(ch[c][i]) * u16::MAX as f32).round() as u16);
        assert_eq!(px.0, want, "pixel {i}");
    }
    let reader = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(&p).unwrap()))
        .read_info()
        .unwrap();
    let text: Vec<(String, String)> = reader
        .info()
        .uncompressed_latin1_text
        .iter()
        .map(|t| (t.keyword.clone(), t.text.clone()))
        .collect();
    assert!(
        text.contains(&(TONEMAP_KEY.into(), "filmic".into())),
        "{text:?}"
    );
    assert!(
        text.contains(&(EXPOSURE_KEY.into(), "1.5".into())),
        "{text:?}"
    );
    // EXR and NPY stay linear: the map neither changes nor is recorded with them.
    for name in ["a.exr", "a.npy"] {
        let p = dir.path().join(name);
        write_image_with(&p, w, h, &ch, PngDepth::Eight, &meta).unwrap();
        assert_eq!(read_image(&p).unwrap().channels, ch, "{name}");
    }
    // The default map writes the bytes it always did: no text, values clipped.
    let plain = dir.path().join("plain.png");
    write_image(&plain, w, h, &ch, PngDepth::Eight, &[]).unwrap();
    let bytes = std::fs::read(&plain).unwrap();
    assert!(!bytes
        .windows(TONEMAP_KEY.len())
        .any(|s| s == TONEMAP_KEY.as_bytes()));
    assert_eq!(
        image::open(&plain).unwrap().to_rgb8().get_pixel(4, 0).0[1],
        255
    );
}

#[test]
fn a_bad_arcmin_is_refused_on_writing_and_on_reading() {
    let dir = tempfile::tempdir().unwrap();
    for name in ["a.png", "a.exr"] {
        let p = dir.path().join(name);
        for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            let err = write_image_with(&p, 1, 1, &ramp(1, 1), PngDepth::Eight, &with_arcmin(bad))
                .unwrap_err();
            assert!(matches!(err, ImageFileError::BadArcmin { .. }), "{err}");
            assert!(!p.exists());
        }
    }
    let p = dir.path().join("c.png");
    let text = vec![(ARCMIN_PER_PX_KEY.to_string(), "wide".to_string())];
    write_image(&p, 1, 1, &ramp(1, 1), PngDepth::Eight, &text).unwrap();
    let err = read_image(&p).unwrap_err().to_string();
    assert!(err.contains("c.png") && err.contains("'wide'"), "{err}");
}

/// A small JPEG from the `image` encoder with `app1` (a whole segment body) spliced in right
/// after the start-of-image marker, where cameras put it.
fn jpeg_with_app1(app1: &[u8]) -> Vec<u8> {
    let img = image::RgbImage::from_fn(8, 8, |x, y| image::Rgb([x as u8 * 30, y as u8 * 30, 90]));
    let mut jpeg = Vec::new();
    image::DynamicImage::ImageRgb8(img)
        .write_to(&mut Cursor::new(&mut jpeg), image::ImageFormat::Jpeg)
        .unwrap();
    let mut out = jpeg[..2].to_vec();
    out.extend_from_slice(&[0xFF, 0xE1]);
    out.extend_from_slice(&((app1.len() + 2) as u16).to_be_bytes());
    out.extend_from_slice(app1);
    out.extend_from_slice(&jpeg[2..]);
    out
}

fn exif_app1(tiff: &[u8]) -> Vec<u8> {
    let mut app1 = crate::exif::EXIF_PREFIX.to_vec();
    app1.extend_from_slice(tiff);
    app1
}

#[test]
fn a_jpeg_gives_its_exif_35mm_focal_length_in_both_byte_orders() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("photo.jpg");
    for big in [false, true] {
        let tiff = crate::exif::tests::exif_with_focal(big, 28);
        std::fs::write(&p, jpeg_with_app1(&exif_app1(&tiff))).unwrap();
        let img = read_image(&p).unwrap();
        assert_eq!(img.encoding, Encoding::Srgb);
        assert_eq!(
            img.angular,
            Some(AngularSize::Focal35mm(28.0)),
            "big-endian {big}"
        );
    }
    std::fs::write(&p, jpeg_with_app1(b"XMP but not EXIF")).unwrap();
    assert_eq!(read_image(&p).unwrap().angular, None);
}

#[test]
fn malformed_exif_in_a_jpeg_gives_none_and_the_pixels_still() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("photo.jpg");
    let tiff = crate::exif::tests::exif_with_focal(true, 28);
    // Every truncation of the EXIF body that cuts what the parser reads, each in a segment
    // whose length is right for it.
    for n in 0..tiff.len() - crate::exif::tests::NEXT_IFD_BYTES {
        std::fs::write(&p, jpeg_with_app1(&exif_app1(&tiff[..n]))).unwrap();
        let img = read_image(&p).unwrap();
        assert_eq!((img.width, img.angular), (8, None), "{n} bytes");
    }
    // Every single-byte corruption: no panic and no error; a focal length may survive (or
    // change, when the corruption hits its value), since that is data, not structure.
    for i in 0..tiff.len() {
        let mut bad = tiff.clone();
        bad[i] ^= 0xA5;
        std::fs::write(&p, jpeg_with_app1(&exif_app1(&bad))).unwrap();
        let angular = read_image(&p).unwrap().angular;
        assert!(
            matches!(angular, None | Some(AngularSize::Focal35mm(_))),
            "byte {i}: {angular:?}"
        );
    }
}

#[test]
fn a_png_gives_exif_from_its_exif_chunk_and_prefers_the_vsi_key() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("a.png");
    let write = |text: Option<&str>| {
        let mut info = png::Info::with_size(1, 1);
        info.color_type = png::ColorType::Rgb;
        info.bit_depth = png::BitDepth::Eight;
        info.exif_metadata = Some(crate::exif::tests::exif_with_focal(false, 50).into());
        let mut bytes = Vec::new();
        let mut enc = png::Encoder::with_info(&mut bytes, info).unwrap();
        if let Some(t) = text {
            enc.add_text_chunk(ARCMIN_PER_PX_KEY.into(), t.into())
                .unwrap();
        }
        let mut w = enc.write_header().unwrap();
        w.write_image_data(&[10, 20, 30]).unwrap();
        w.finish().unwrap();
        std::fs::write(&p, bytes).unwrap();
    };
    write(None);
    assert_eq!(
        read_image(&p).unwrap().angular,
        Some(AngularSize::Focal35mm(50.0))
    );
    write(Some("0.75"));
    assert_eq!(
        read_image(&p).unwrap().angular,
        Some(AngularSize::ArcminPerPx(0.75))
    );
}

/// A 1 x 1 RGB TIFF by hand, its IFD0 pointing to an Exif IFD with the focal length.
fn tiff_with_focal(focal: u16) -> Vec<u8> {
    const ENTRIES: u16 = 10;
    let ifd0_len = 2 + ENTRIES as u32 * 12 + 4;
    let bits_at = 8 + ifd0_len;
    let pixel_at = bits_at + 6;
    let exif_at = pixel_at + 4; // 3 pixel bytes, padded to an even offset
    let mut t = b"II".to_vec();
    t.extend_from_slice(&42u16.to_le_bytes());
    t.extend_from_slice(&8u32.to_le_bytes());
    t.extend_from_slice(&ENTRIES.to_le_bytes());
    let mut entry = |tag: u16, kind: u16, count: u32, value: u32| {
        t.extend_from_slice(&tag.to_le_bytes());
        t.extend_from_slice(&kind.to_le_bytes());
        t.extend_from_slice(&count.to_le_bytes());
        t.extend_from_slice(&value.to_le_bytes());
    };
    const SHORT: u16 = 3;
    const LONG: u16 = 4;
    entry(256, SHORT, 1, 1); // ImageWidth
    entry(257, SHORT, 1, 1); // ImageLength
    entry(258, SHORT, 3, bits_at); // BitsPerSample 8, 8, 8
    entry(259, SHORT, 1, 1); // no compression
    entry(262, SHORT, 1, 2); // RGB
    entry(273, LONG, 1, pixel_at); // StripOffsets
    entry(277, SHORT, 1, 3); // SamplesPerPixel
    entry(278, SHORT, 1, 1); // RowsPerStrip
    entry(279, LONG, 1, 3); // StripByteCounts
    entry(crate::exif::TAG_EXIF_IFD, LONG, 1, exif_at);
    t.extend_from_slice(&0u32.to_le_bytes());
    for _ in 0..3 {
        t.extend_from_slice(&8u16.to_le_bytes());
    }
    t.extend_from_slice(&[200, 100, 50, 0]);
    t.extend_from_slice(&1u16.to_le_bytes());
    t.extend_from_slice(&crate::exif::TAG_FOCAL_35MM.to_le_bytes());
    t.extend_from_slice(&SHORT.to_le_bytes());
    t.extend_from_slice(&1u32.to_le_bytes());
    t.extend_from_slice(&u32::from(focal).to_le_bytes());
    t.extend_from_slice(&0u32.to_le_bytes());
    t
}

#[test]
fn a_tiff_gives_the_focal_length_from_its_own_directories() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("photo.tif");
    std::fs::write(&p, tiff_with_focal(24)).unwrap();
    let img = read_image(&p).unwrap();
    assert_eq!((img.width, img.height), (1, 1));
    assert_eq!(img.angular, Some(AngularSize::Focal35mm(24.0)));
    std::fs::write(&p, tiff_with_focal(0)).unwrap();
    assert_eq!(read_image(&p).unwrap().angular, None);
}

fn npy_u(descr: &str, shape: &str, data: &[u8]) -> Vec<u8> {
    let header = format!("{{'descr': '{descr}', 'fortran_order': False, 'shape': {shape}, }}");
    let mut bytes = b"\x93NUMPY\x01\x00".to_vec();
    bytes.extend_from_slice(&(header.len() as u16).to_le_bytes());
    bytes.extend_from_slice(header.as_bytes());
    bytes.extend_from_slice(data);
    bytes
}

#[test]
fn integer_npy_images_are_srgb_like_the_png_of_the_same_codes() {
    let dir = tempfile::tempdir().unwrap();
    let (w, h) = (4u32, 2u32);
    let codes8: Vec<u8> = (0..w * h * 3).map(|i| (i * 11 % 256) as u8).collect();
    let png8 = dir.path().join("a8.png");
    image::RgbImage::from_raw(w, h, codes8.clone())
        .unwrap()
        .save(&png8)
        .unwrap();
    let npy8 = dir.path().join("a8.npy");
    std::fs::write(&npy8, npy_u("|u1", "(2, 4, 3)", &codes8)).unwrap();

    let codes16: Vec<u16> = (0..w * h * 3).map(|i| (i * 2731 % 65536) as u16).collect();
    let png16 = dir.path().join("a16.png");
    image::ImageBuffer::<image::Rgb<u16>, _>::from_raw(w, h, codes16.clone())
        .unwrap()
        .save(&png16)
        .unwrap();
    let npy16 = dir.path().join("a16.npy");
    let be: Vec<u8> = codes16.iter().flat_map(|c| c.to_be_bytes()).collect();
    std::fs::write(&npy16, npy_u(">u2", "(2, 4, 3)", &be)).unwrap();

    for (png, npy) in [(png8, npy8), (png16, npy16)] {
        let (a, b) = (read_image(&png).unwrap(), read_image(&npy).unwrap());
        assert_eq!(b.encoding, Encoding::Srgb);
        assert_eq!((b.width, b.height), (a.width, a.height));
        assert_eq!(b.channels, a.channels, "{}", npy.display());
    }
    // Grey: one code for all three channels.
    let grey = dir.path().join("g.npy");
    std::fs::write(&grey, npy_u("|u1", "(1, 2)", &[0, 255])).unwrap();
    let g = read_image(&grey).unwrap();
    assert_eq!(g.channels, [vec![0.0, 1.0], vec![0.0, 1.0], vec![0.0, 1.0]]);
}

#[test]
fn other_integer_npy_types_are_refused_naming_the_file_and_the_type() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("counts.npy");
    std::fs::write(&p, npy_u("<i2", "(1, 1)", &[1, 0])).unwrap();
    let err = read_image(&p).unwrap_err().to_string();
    assert!(err.contains("counts.npy") && err.contains("<i2"), "{err}");
}

#[test]
fn a_phone_photo_is_turned_upright_by_its_exif_orientation() {
    // 16 x 8 as stored, with Orientation 6 (turn 90 degrees clockwise to view): 8 x 16.
    let img = image::RgbImage::from_fn(16, 8, |x, _| image::Rgb([(x * 15) as u8, 0, 0]));
    let mut jpeg = Vec::new();
    image::DynamicImage::ImageRgb8(img)
        .write_to(&mut Cursor::new(&mut jpeg), image::ImageFormat::Jpeg)
        .unwrap();
    // Little-endian TIFF, one IFD0 entry: tag 0x0112 (Orientation), SHORT, count 1, value 6.
    let tiff: [u8; 26] = [
        0x49, 0x49, 0x2A, 0x00, 0x08, 0x00, 0x00, 0x00, 0x01, 0x00, 0x12, 0x01, 0x03, 0x00, 0x01,
        0x00, 0x00, 0x00, 0x06, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00,
    ];
    let app1 = exif_app1(&tiff);
    let mut out = jpeg[..2].to_vec();
    out.extend_from_slice(&[0xFF, 0xE1]);
    out.extend_from_slice(&((app1.len() + 2) as u16).to_be_bytes());
    out.extend_from_slice(&app1);
    out.extend_from_slice(&jpeg[2..]);
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("phone.jpg");
    std::fs::write(&p, out).unwrap();
    let back = read_image(&p).unwrap();
    assert_eq!((back.width, back.height), (8, 16));
    // The stored left edge (dark) is now the top.
    let top = back.channels[0][..8].iter().sum::<f32>();
    let bottom = back.channels[0][8 * 15..].iter().sum::<f32>();
    assert!(top < bottom, "{top} {bottom}");
}

#[test]
fn check_size_uses_checked_arithmetic() {
    // 2^32 x 2^32 wraps to 0 in u64 and used to pass the pixel limit.
    let p = Path::new("x.pfm");
    let big = 1u64 << 32;
    assert!(matches!(
        check_size(p, big, big),
        Err(ImageFileError::TooLarge { .. })
    ));
    assert!(matches!(
        check_size(p, u64::MAX, 2),
        Err(ImageFileError::TooLarge { .. })
    ));
    assert!(check_size(p, 8192, 8192).is_ok());
    assert!(check_size(p, 8193, 8192).is_err());
}

#[test]
fn npy_shape_whose_product_overflows_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("big.npy");
    std::fs::write(&p, npy_u("<f4", "(4294967296, 4294967296, 3)", &[0; 12])).unwrap();
    let msg = read_image(&p).unwrap_err().to_string();
    assert!(msg.contains("exceeds the limit"), "{msg}");
}

#[test]
fn an_npy_image_of_12000_squared_is_refused_by_its_header_before_its_data_is_read() {
    // The audit's 12000 x 12000 x 3 float32 file peaked at 1.7 GB before it was refused (see
    // the depth map's test of the same kind): the size is checked before the data is read.
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("big.npy");
    std::fs::write(&path, crate::npy::header_bytes("<f4", &[12000, 12000, 3])).unwrap();
    let e = read_image(&path).unwrap_err().to_string();
    assert!(e.contains("12000 x 12000, more than the"), "{e}");
    std::fs::write(&path, crate::npy::header_bytes("<f4", &[3, 64, 64])).unwrap();
    let e = read_image(&path).unwrap_err().to_string();
    assert!(e.contains("expected (H, W, 3) or (H, W)"), "{e}");
}

#[test]
fn a_truncated_jpeg_is_refused_not_filled_with_grey() {
    // The audit's half of a real photo rendered with exit 0, its lower part flat grey.
    let dir = tempfile::tempdir().unwrap();
    // Large and busy enough that its half ends inside the picture's data, past the tables.
    let img = image::RgbImage::from_fn(256, 192, |x, y| {
        image::Rgb([((x * 7) ^ (y * 3)) as u8, (y * 5) as u8, (x * y) as u8])
    });
    let mut bytes = Vec::new();
    image::DynamicImage::ImageRgb8(img)
        .write_to(&mut Cursor::new(&mut bytes), image::ImageFormat::Jpeg)
        .unwrap();
    let path = dir.path().join("half.jpg");
    std::fs::write(&path, &bytes[..bytes.len() / 2]).unwrap();
    let e = read_image(&path).unwrap_err().to_string();
    assert!(e.contains("half.jpg") && e.contains("truncated"), "{e}");
    std::fs::write(&path, &bytes).unwrap();
    assert!(read_image(&path).is_ok());
}
