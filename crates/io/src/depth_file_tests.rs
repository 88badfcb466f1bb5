use super::*;

fn opts(unit: DepthUnit) -> DepthOptions {
    DepthOptions {
        unit,
        scale: 1.0,
        fill_holes: false,
        expected_size: None,
    }
}

#[test]
fn pfm_rows_run_bottom_up_and_metres_become_diopters() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("d.pfm");
    // Top row 0.5 m and infinity, bottom row 2 m and 4 m.
    let vals = [0.5, f32::INFINITY, 2.0, 4.0];
    std::fs::write(&p, encode_pfm(2, 2, &vals)).unwrap();
    let d = read_depth(&p, &opts(DepthUnit::Meters)).unwrap().depth;
    assert_eq!(d.diopters(), &[2.0, 0.0, 0.5, 0.25]);
}

#[test]
fn pfm_with_a_nan_scale_says_so() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("d.pfm");
    for scale in ["nan", "inf", "0"] {
        let mut bytes = format!("Pf\n1 1\n{scale}\n").into_bytes();
        bytes.extend_from_slice(&[0; 4]);
        std::fs::write(&p, bytes).unwrap();
        let msg = read_depth(&p, &opts(DepthUnit::Meters))
            .unwrap_err()
            .to_string();
        assert!(msg.contains(&format!("PFM scale \"{scale}\"")), "{msg}");
    }
}

#[test]
fn pfm_header_of_4294967296_squared_does_not_wrap_to_0() {
    // 2^32 x 2^32 = 2^64 wrapped to 0 and passed the pixel limit.
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("d.pfm");
    std::fs::write(&p, b"Pf\n4294967296 4294967296\n-1\n\0\0\0\0").unwrap();
    let msg = read_depth(&p, &opts(DepthUnit::Meters))
        .unwrap_err()
        .to_string();
    assert!(msg.contains("more than the 67108864 pixels"), "{msg}");
}

#[test]
fn png16_millimetres_with_scale_and_holes() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("d.png");
    let buf =
        image::ImageBuffer::<image::Luma<u16>, _>::from_raw(3, 1, vec![500u16, 0, 1000]).unwrap();
    buf.save(&p).unwrap();
    let err = read_depth(&p, &opts(DepthUnit::Millimeters)).unwrap_err();
    let msg = err.to_string();
    assert!(
        msg.contains("1 pixels") && msg.contains("column 1"),
        "{msg}"
    );
    let o = DepthOptions {
        unit: DepthUnit::Millimeters,
        scale: 2.0,
        fill_holes: true,
        expected_size: None,
    };
    let r = read_depth(&p, &o).unwrap();
    assert_eq!(r.holes_filled, 1);
    assert_eq!(r.depth.diopters()[0], 1.0); // 500 * 2 mm = 1 m
    assert!(r.depth.diopters()[1] == 1.0 || r.depth.diopters()[1] == 0.5);
}

#[test]
fn negative_depth_names_its_pixel() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("d.npy");
    crate::npy::write_npy_f32(&p, &[2, 2], &[1.0, 1.0, 1.0, -3.0]).unwrap();
    let msg = read_depth(&p, &opts(DepthUnit::Meters))
        .unwrap_err()
        .to_string();
    assert!(
        msg.contains("row 1, column 1") && msg.contains("-3"),
        "{msg}"
    );
}

#[test]
fn a_z_channel_exr_is_read_in_metres() {
    use exr::prelude::*;
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("d.exr");
    let z = AnyChannel::new("Z", FlatSamples::F32(vec![2.0, f32::INFINITY, 0.5, 4.0]));
    let layer = Layer::new(
        (2, 2),
        LayerAttributes::named("depth"),
        Encoding::FAST_LOSSLESS,
        AnyChannels::sort(SmallVec::from_vec(vec![z])),
    );
    Image::from_layer(layer).write().to_file(&p).unwrap();
    let d = read_depth(&p, &opts(DepthUnit::Meters)).unwrap().depth;
    assert_eq!(d.diopters(), &[0.5, 0.0, 2.0, 0.25]);
}

/// Regression: a 0 in an integer `.npy` depth was "a distance of 0", not a hole.
#[test]
fn zero_in_a_uint16_npy_is_a_hole() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("d.npy");
    let header = "{'descr': '<u2', 'fortran_order': False, 'shape': (1, 3), }";
    let mut bytes = b"\x93NUMPY\x01\x00".to_vec();
    let pad = 64 - (10 + header.len() + 1) % 64;
    let len = (header.len() + pad + 1) as u16;
    bytes.extend(len.to_le_bytes());
    bytes.extend(header.as_bytes());
    bytes.extend(std::iter::repeat_n(b' ', pad));
    bytes.push(b'\n');
    for v in [2000u16, 0, 500] {
        bytes.extend(v.to_le_bytes());
    }
    std::fs::write(&p, bytes).unwrap();
    let msg = read_depth(&p, &opts(DepthUnit::Millimeters))
        .unwrap_err()
        .to_string();
    assert!(msg.contains("1 pixels have no depth"), "{msg}");
    let filled = DepthOptions {
        fill_holes: true,
        ..opts(DepthUnit::Millimeters)
    };
    let d = read_depth(&p, &filled).unwrap();
    assert_eq!(d.holes_filled, 1);
}

/// Regression (issue 10): a PFM header of 2^32 x 2^32 pixels overflowed the pixel count
/// (a panic with overflow checks, a product of 0 that passed the limit without).
#[test]
fn pfm_of_2_32_by_2_32_pixels_is_too_large_not_wrapped() {
    let huge = b"Pf\n4294967296 4294967296\n-1.0\n";
    assert!(matches!(decode_pfm(huge), Err(PfmError::TooLarge { .. })));
    let msg = decode_depth(
        huge,
        DepthFormat::Pfm,
        Path::new("d.pfm"),
        &opts(DepthUnit::Meters),
    )
    .unwrap_err()
    .to_string();
    assert!(msg.contains("more than the"), "{msg}");
}

/// Regression (issue 10, found by the `depth_exr` fuzz target): a tiled EXR with a chunk
/// of a resolution level its header does not have panicked in the exr crate's decoder.
#[test]
fn exr_chunk_of_a_level_the_header_lacks_is_an_error() {
    let bytes = include_bytes!("../testdata/exr_chunk_of_a_level_the_header_lacks.exr");
    let msg = decode_depth(
        bytes,
        DepthFormat::Exr,
        Path::new("d.exr"),
        &opts(DepthUnit::Meters),
    )
    .unwrap_err()
    .to_string();
    assert!(msg.contains("cannot read OpenEXR"), "{msg}");
}

#[test]
fn decoding_bytes_gives_what_reading_the_file_gives() {
    let dir = tempfile::tempdir().unwrap();
    let vals = [0.5, f32::INFINITY, 2.0, 4.0];
    for name in ["d.pfm", "d.npy", "d.exr", "d.png"] {
        let p = dir.path().join(name);
        crate::depth_write::write_depth(&p, 2, 2, &vals).unwrap_or_else(|_| {
            // A 16-bit PNG cannot hold infinity: write it finite.
            crate::depth_write::write_depth(&p, 2, 2, &[0.5, 8.0, 2.0, 4.0]).unwrap()
        });
        let o = opts(DepthUnit::Meters);
        let from_file = read_depth(&p, &o).unwrap();
        let bytes = std::fs::read(&p).unwrap();
        let from_bytes = decode_depth(&bytes, DepthFormat::of_path(&p), &p, &o).unwrap();
        assert_eq!(from_file, from_bytes, "{name}");
    }
}

#[test]
fn an_8_bit_depth_png_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("d8.png");
    image::GrayImage::from_raw(2, 1, vec![1, 2])
        .unwrap()
        .save(&p)
        .unwrap();
    let msg = read_depth(&p, &opts(DepthUnit::Meters))
        .unwrap_err()
        .to_string();
    assert!(msg.contains("16-bit"), "{msg}");
}

#[test]
fn an_npy_depth_of_20000_squared_is_refused_by_its_header_before_its_data_is_read() {
    // The audit's file: a header asking for 20000 x 20000 float32. Its data was read whole
    // first (a sparse 1.6 GB file: 9 s and 4.7 GB of memory) before the size was refused.
    // Without data, the old order said the data was short; the size is now refused first.
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("big.npy");
    std::fs::write(&path, crate::npy::header_bytes("<f4", &[20000, 20000])).unwrap();
    let e = read_depth(&path, &opts(DepthUnit::Meters))
        .unwrap_err()
        .to_string();
    assert!(e.contains("20000 x 20000, more than the"), "{e}");
    assert!(e.contains("big.npy"), "{e}");
    // A shape that is not a depth map is refused from the header too.
    std::fs::write(&path, crate::npy::header_bytes("<f4", &[3, 2000, 2000])).unwrap();
    let e = read_depth(&path, &opts(DepthUnit::Meters))
        .unwrap_err()
        .to_string();
    assert!(e.contains("expected (H, W)"), "{e}");
}

#[test]
fn a_pfm_shorter_than_its_header_asks_is_refused_before_it_is_read() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("short.pfm");
    let mut bytes = encode_pfm(4, 3, &[1.0; 12]);
    bytes.truncate(bytes.len() - 1);
    std::fs::write(&path, &bytes).unwrap();
    let e = read_depth(&path, &opts(DepthUnit::Meters))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("short.pfm: PFM data is 47 bytes, needs 48"),
        "{e}"
    );
}
