//! Inputs that several tests share, written so that no reader ever sees a part of one.
//!
//! nextest runs each test in a process of its own, so a `OnceLock` writes a shared input once
//! per test, not once per run: one test rewrote a clip's PNG while another read it, and the
//! reader failed with "unexpected end of file" (a failure about one run in six with eight
//! tests at once). Each file is now written beside its folder and renamed into place whole.

use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};

/// Writes `img` to `path` as a PNG, whole: readers see the old file or the new one.
pub fn save_png_whole(img: impl Into<image::DynamicImage>, path: &Path) {
    static WRITES: AtomicUsize = AtomicUsize::new(0);
    let mut bytes = Vec::new();
    img.into()
        .write_to(
            &mut std::io::Cursor::new(&mut bytes),
            image::ImageFormat::Png,
        )
        .unwrap();
    // Outside the file's own folder, so no test that lists or globs the folder sees it; on
    // the same file system, so the rename is atomic.
    let folder = path.parent().unwrap();
    let name = path.file_name().unwrap().to_string_lossy();
    let tmp = folder.parent().unwrap().join(format!(
        ".{name}.{}.{}.part",
        std::process::id(),
        WRITES.fetch_add(1, Ordering::Relaxed)
    ));
    std::fs::write(&tmp, bytes).unwrap();
    std::fs::rename(&tmp, path).unwrap();
}
