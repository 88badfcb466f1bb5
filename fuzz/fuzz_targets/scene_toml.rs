//! Scene files (`vsi scene street.toml`). Image textures are looked up under a folder that
//! does not exist, so the fuzzer reads no file of this machine's.
#![no_main]

use std::path::Path;

use libfuzzer_sys::fuzz_target;
use vsi_fuzz::{text, NAME};

fuzz_target!(|data: &[u8]| {
    let Some(text) = text(data) else {
        return;
    };
    let parsed = scene::file::parse(
        text,
        NAME,
        "fuzz",
        Path::new("/nonexistent-vsi-fuzz-base"),
        scene::DEFAULT_WHITE_CD_M2,
    );
    if let Err(e) = parsed {
        // A scene error always names its file and field; the message is what must not be
        // empty.
        assert!(
            !e.message.trim().is_empty(),
            "an error with no message: {e}"
        );
    }
});
