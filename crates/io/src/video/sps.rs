//! The colour signal an H.264 stream declares: the matrix and range in its sequence parameter
//! set's video usability information (ITU-T H.264 sections 7.3.2.1.1 and E.1.1; the code
//! points are ITU-T H.273's).
//!
//! Only the fields before the colour description are read, each bounded by the NAL unit's
//! length: a stream that says nothing, or whose header cannot be read, gets the default of
//! [`Signal::unspecified`].

/// How Y'CbCr codes map to R'G'B': the luma weights of red and blue, and the code range.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Signal {
    /// Luma weight of red.
    pub(crate) kr: f32,
    /// Luma weight of blue.
    pub(crate) kb: f32,
    /// Full range (Y' 0-255) instead of limited (16-235).
    pub(crate) full_range: bool,
}

/// BT.709's weights (H.273 matrix 1), which vsi writes.
const BT709: (f32, f32) = (0.2126, 0.0722);
/// BT.601's weights (H.273 matrices 5 and 6: BT.470 BG and SMPTE 170M).
const BT601: (f32, f32) = (0.299, 0.114);
/// FCC's (H.273 matrix 4).
const FCC: (f32, f32) = (0.30, 0.11);
/// SMPTE 240M's (H.273 matrix 7).
const SMPTE240: (f32, f32) = (0.212, 0.087);
/// BT.2020's, non-constant luminance (H.273 matrix 9).
const BT2020: (f32, f32) = (0.2627, 0.0593);
/// Frame height from which an untagged stream is taken to be HD video (BT.709), as players
/// do; below it, standard definition (BT.601).
const HD_HEIGHT: usize = 720;

impl Signal {
    /// BT.709, limited range: what vsi writes.
    #[cfg(test)]
    pub(crate) const BT709_LIMITED: Signal = Signal {
        kr: BT709.0,
        kb: BT709.1,
        full_range: false,
    };

    /// The signal of a stream that does not say: BT.709 for HD heights, BT.601 below, as
    /// players assume; limited range.
    pub(crate) fn unspecified(height: usize) -> Signal {
        let (kr, kb) = if height >= HD_HEIGHT { BT709 } else { BT601 };
        Signal {
            kr,
            kb,
            full_range: false,
        }
    }

    /// The signal the SPS NAL unit `nal` (header byte included) declares, for a picture
    /// `height` pixels high.
    pub(crate) fn of_sps(nal: &[u8], height: usize) -> Signal {
        let fallback = Signal::unspecified(height);
        let Some((full_range, matrix)) = colour_description(nal) else {
            return fallback;
        };
        let (kr, kb) = match matrix {
            Some(1) => BT709,
            Some(4) => FCC,
            Some(5 | 6) => BT601,
            Some(7) => SMPTE240,
            Some(9) => BT2020,
            // Unspecified, reserved, or matrices of other kinds (RGB, YCgCo, constant
            // luminance): the default weights.
            _ => (fallback.kr, fallback.kb),
        };
        Signal { kr, kb, full_range }
    }
}

/// Bits of an RBSP, most significant first.
struct Bits {
    bytes: Vec<u8>,
    pos: usize,
}

impl Bits {
    fn bit(&mut self) -> Option<u32> {
        let byte = *self.bytes.get(self.pos / 8)?;
        let b = (byte >> (7 - self.pos % 8)) & 1;
        self.pos += 1;
        Some(u32::from(b))
    }

    fn bits(&mut self, n: u32) -> Option<u32> {
        (0..n).try_fold(0u32, |v, _| Some((v << 1) | self.bit()?))
    }

    /// Unsigned Exp-Golomb (`ue(v)`).
    fn ue(&mut self) -> Option<u32> {
        // A 32-bit value has at most 31 leading zeros.
        const MAX_ZEROS: u32 = 31;
        let mut zeros = 0;
        while self.bit()? == 0 {
            zeros += 1;
            if zeros > MAX_ZEROS {
                return None;
            }
        }
        Some(((1u64 << zeros) - 1 + u64::from(self.bits(zeros)?)) as u32)
    }

    /// Signed Exp-Golomb (`se(v)`); only its length matters here.
    fn se(&mut self) -> Option<()> {
        self.ue().map(|_| ())
    }
}

/// A scaling list's syntax (7.3.2.1.1.1), read past.
fn skip_scaling_list(b: &mut Bits, size: usize) -> Option<()> {
    let (mut last, mut next) = (8i32, 8i32);
    for _ in 0..size {
        if next != 0 {
            let code = b.ue()?;
            // se(v): odd codes are positive.
            let delta = if code % 2 == 1 {
                code.div_ceil(2) as i32
            } else {
                -((code / 2) as i32)
            };
            next = (last + delta).rem_euclid(256);
        }
        if next != 0 {
            last = next;
        }
    }
    Some(())
}

/// Profiles whose SPS carries chroma format, bit depths and scaling matrices.
const HIGH_PROFILES: [u32; 13] = [100, 110, 122, 244, 44, 83, 86, 118, 128, 138, 139, 134, 135];

/// `(video_full_range_flag, matrix_coefficients if given)` of an SPS NAL unit, or `None` when
/// it has no video signal type or cannot be read.
fn colour_description(nal: &[u8]) -> Option<(bool, Option<u32>)> {
    // The RBSP: the header byte dropped, and each emulation-prevention 0x03 after 00 00.
    let mut bytes = Vec::with_capacity(nal.len());
    let mut zeros = 0;
    for &x in nal.get(1..)? {
        if zeros >= 2 && x == 3 {
            zeros = 0;
            continue;
        }
        zeros = if x == 0 { zeros + 1 } else { 0 };
        bytes.push(x);
    }
    let b = &mut Bits { bytes, pos: 0 };
    let profile = b.bits(8)?;
    b.bits(16)?; // constraint flags, level
    b.ue()?; // seq_parameter_set_id
    if HIGH_PROFILES.contains(&profile) {
        let chroma_format = b.ue()?;
        if chroma_format == 3 {
            b.bit()?;
        }
        b.ue()?;
        b.ue()?;
        b.bit()?;
        if b.bit()? == 1 {
            let lists = if chroma_format == 3 { 12 } else { 8 };
            for i in 0..lists {
                if b.bit()? == 1 {
                    skip_scaling_list(b, if i < 6 { 16 } else { 64 })?;
                }
            }
        }
    }
    b.ue()?; // log2_max_frame_num_minus4
    match b.ue()? {
        0 => {
            b.ue()?;
        }
        1 => {
            b.bit()?;
            b.se()?;
            b.se()?;
            let cycle = b.ue()?;
            // Bounded by the NAL unit's bits: each entry takes at least one.
            for _ in 0..cycle.min(b.bytes.len() as u32 * 8) {
                b.se()?;
            }
        }
        _ => {}
    }
    b.ue()?; // max_num_ref_frames
    b.bit()?;
    b.ue()?; // width in macroblocks
    b.ue()?; // height in map units
    if b.bit()? == 0 {
        b.bit()?; // mb_adaptive_frame_field_flag
    }
    b.bit()?; // direct_8x8_inference_flag
    if b.bit()? == 1 {
        for _ in 0..4 {
            b.ue()?; // frame cropping offsets
        }
    }
    if b.bit()? == 0 {
        return None; // no VUI
    }
    if b.bit()? == 1 {
        // aspect_ratio_idc; 255 is an explicit sample aspect ratio.
        const EXTENDED_SAR: u32 = 255;
        if b.bits(8)? == EXTENDED_SAR {
            b.bits(32)?;
        }
    }
    if b.bit()? == 1 {
        b.bit()?; // overscan_appropriate_flag
    }
    if b.bit()? == 0 {
        return None; // no video signal type
    }
    b.bits(3)?; // video_format
    let full_range = b.bit()? == 1;
    let matrix = if b.bit()? == 1 {
        b.bits(16)?; // colour primaries, transfer characteristics
        Some(b.bits(8)?)
    } else {
        None
    };
    Some((full_range, matrix))
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        // The SPS comes from the file: any bytes give a signal, never a panic.
        #[test]
        fn any_sps_bytes_give_a_signal(bytes in proptest::collection::vec(any::<u8>(), 0..256)) {
            let s = Signal::of_sps(&bytes, 1080);
            prop_assert!(s.kr > 0.0 && s.kb > 0.0 && s.kr + s.kb < 1.0);
        }
    }

    #[test]
    fn garbage_and_truncated_sps_fall_back_to_the_default() {
        assert_eq!(Signal::of_sps(&[], 1080), Signal::BT709_LIMITED);
        assert_eq!(Signal::of_sps(&[0x67, 0x64], 480), Signal::unspecified(480));
        assert!(!Signal::of_sps(&[0x67; 40], 1080).full_range);
        assert_eq!(Signal::unspecified(480).kr, BT601.0);
    }
}
