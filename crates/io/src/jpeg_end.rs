//! Whether a JPEG file reaches its end-of-image marker.
//!
//! The JPEG decoder fills the part of a picture missing from a truncated file with grey, and
//! says nothing; a photo cut short by a failed copy or download then renders, wrongly, with
//! exit 0. So before decoding, the file's markers are walked from its start: each segment is
//! skipped by its length (an EXIF thumbnail, a JPEG of its own with its own end marker, lies
//! inside one), and each scan's entropy-coded data runs to the next marker that is not a
//! stuffed `FF 00`, a restart marker or a fill byte. A file whose walk runs off its end
//! before the end-of-image marker is truncated.

/// Marker prefix.
const MARKER: u8 = 0xFF;
/// Start of image.
const SOI: u8 = 0xD8;
/// End of image.
const EOI: u8 = 0xD9;
/// Start of scan: entropy-coded data follows its header.
const SOS: u8 = 0xDA;
/// Restart markers `RST0..=RST7`, which stand alone inside entropy-coded data.
const RST: std::ops::RangeInclusive<u8> = 0xD0..=0xD7;
/// The temporary marker, which stands alone.
const TEM: u8 = 0x01;
/// A stuffed zero: `FF 00` in entropy-coded data is a data byte `FF`.
const STUFFED: u8 = 0x00;

/// `None` if `bytes` (a file that starts with a JPEG's start-of-image marker) reaches its
/// end-of-image marker; otherwise where the walk ran off the end.
pub(crate) fn jpeg_truncated(bytes: &[u8]) -> Option<&'static str> {
    if bytes.get(..2) != Some(&[MARKER, SOI]) {
        return None; // not a JPEG: for the decoder to refuse
    }
    let mut i = 2;
    loop {
        // A marker, after any fill bytes.
        if bytes.get(i) != Some(&MARKER) {
            return Some(if i >= bytes.len() {
                "ends between segments"
            } else {
                "has a segment that does not start with a marker"
            });
        }
        while bytes.get(i + 1) == Some(&MARKER) {
            i += 1;
        }
        let Some(&m) = bytes.get(i + 1) else {
            return Some("ends inside a marker");
        };
        if m == EOI {
            return None;
        }
        if RST.contains(&m) || m == TEM {
            i += 2;
            continue;
        }
        let Some(len) = bytes.get(i + 2..i + 4) else {
            return Some("ends inside a segment's length");
        };
        let end = i + 2 + u16::from_be_bytes([len[0], len[1]]) as usize;
        if end > bytes.len() {
            return Some("ends inside a segment");
        }
        i = end;
        if m == SOS {
            i = match scan_end(bytes, i) {
                Some(j) => j,
                None => return Some("ends inside the picture's data"),
            };
        }
    }
}

/// The position of the marker that ends the entropy-coded data starting at `from`.
fn scan_end(bytes: &[u8], mut from: usize) -> Option<usize> {
    loop {
        let j = from + bytes.get(from..)?.iter().position(|&b| b == MARKER)?;
        match *bytes.get(j + 1)? {
            STUFFED => from = j + 2,
            m if RST.contains(&m) => from = j + 2,
            MARKER => from = j + 1,
            _ => return Some(j),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn jpeg(w: u32, h: u32) -> Vec<u8> {
        let img = image::RgbImage::from_fn(w, h, |x, y| {
            image::Rgb([(x * 7) as u8, (y * 5) as u8, ((x ^ y) * 3) as u8])
        });
        let mut out = Vec::new();
        image::DynamicImage::ImageRgb8(img)
            .write_to(
                &mut std::io::Cursor::new(&mut out),
                image::ImageFormat::Jpeg,
            )
            .unwrap();
        out
    }

    #[test]
    fn a_whole_jpeg_passes_and_every_cut_of_it_is_truncated() {
        let whole = jpeg(48, 40);
        assert_eq!(jpeg_truncated(&whole), None);
        for cut in 2..whole.len() {
            assert!(jpeg_truncated(&whole[..cut]).is_some(), "cut at {cut}");
        }
        // Bytes after the end marker (some cameras append data) do not matter.
        let mut padded = whole.clone();
        padded.extend([0u8; 16]);
        assert_eq!(jpeg_truncated(&padded), None);
    }

    #[test]
    fn a_thumbnails_end_marker_does_not_end_the_photo() {
        // An APP1 segment holding a whole JPEG (as an EXIF thumbnail is), after the start
        // marker of a photo that is then cut short.
        let thumb = jpeg(8, 8);
        let photo = jpeg(64, 48);
        let mut file = vec![MARKER, SOI, MARKER, 0xE1];
        file.extend(((thumb.len() + 2) as u16).to_be_bytes());
        file.extend(&thumb);
        file.extend(&photo[2..]);
        assert_eq!(jpeg_truncated(&file), None);
        let cut = &file[..file.len() - photo.len() / 2];
        assert_eq!(jpeg_truncated(cut), Some("ends inside the picture's data"));
    }

    #[test]
    fn stuffed_bytes_restarts_and_fill_bytes_stay_inside_the_data() {
        let mut file = vec![MARKER, SOI, MARKER, SOS, 0, 2];
        file.extend([1, MARKER, STUFFED, 2, MARKER, 0xD3, 3, MARKER, MARKER, EOI]);
        assert_eq!(jpeg_truncated(&file), None);
        assert!(jpeg_truncated(&file[..file.len() - 1]).is_some());
    }

    #[test]
    fn what_is_not_a_jpeg_is_left_to_the_decoder() {
        assert_eq!(jpeg_truncated(b"\x89PNG\r\n"), None);
        assert_eq!(jpeg_truncated(b""), None);
    }
}
