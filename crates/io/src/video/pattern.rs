//! Numbered frame sequences: a printf-style pattern or a folder of numbered images.

use std::collections::BTreeMap;
use std::fs;
use std::path::{Path, PathBuf};

use super::{VideoError, MAX_FRAMES};

/// Extensions of the images [`crate::image_file::read_image`] reads, grouped so that `.jpg`
/// and `.jpeg` (or `.tif` and `.tiff`) count as one kind in a folder.
const IMAGE_EXTENSIONS: [(&str, &str); 7] = [
    ("png", "png"),
    ("jpg", "jpg"),
    ("jpeg", "jpg"),
    ("tif", "tif"),
    ("tiff", "tif"),
    ("exr", "exr"),
    ("npy", "npy"),
];

/// Digits a frame number may have: `u64::MAX` has 20, so more cannot be a frame number and
/// would overflow the parse.
const MAX_DIGITS: usize = 19;

/// Zero padding [`FramePattern::path`] gives the frames of a folder (`DIR/0001.png`).
const FOLDER_DIGITS: usize = 4;

/// How the number is written in a printf pattern.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Pad {
    /// `%d`: as many digits as it has.
    None,
    /// `%04d`: zero-padded to this width.
    Zero(usize),
    /// `%4d`: space-padded to this width, as printf does.
    Space(usize),
}

#[derive(Debug, Clone, PartialEq)]
enum Kind {
    /// `prefix`, the number, `suffix`: the `%%` already turned into `%`.
    Printf {
        prefix: String,
        pad: Pad,
        suffix: String,
    },
    /// Every image of one extension in `dir`; `ext` is the group found when parsed.
    Folder { dir: PathBuf, ext: Option<String> },
}

/// A numbered frame sequence: a printf-style pattern (`in/%04d.png`, `%d`, `%5d`; exactly one
/// `%…d`, in the file name; `%%` is a literal `%`) or a folder (all files of one image
/// extension in it, sorted by the number in their names).
#[derive(Debug, Clone, PartialEq)]
pub struct FramePattern {
    text: String,
    kind: Kind,
}

fn pattern_err(text: &str, what: impl Into<String>) -> VideoError {
    VideoError::Pattern {
        pattern: text.to_string(),
        what: what.into(),
    }
}

/// Splits printf text into prefix, padding and suffix; `Ok(None)` when it has no `%…d`.
fn split_printf(text: &str) -> Result<Option<(String, Pad, String)>, VideoError> {
    let mut prefix = String::new();
    let mut suffix = String::new();
    let mut pad = None;
    let mut chars = text.chars().peekable();
    while let Some(c) = chars.next() {
        let out = if pad.is_some() {
            &mut suffix
        } else {
            &mut prefix
        };
        if c != '%' {
            out.push(c);
            continue;
        }
        if chars.peek() == Some(&'%') {
            chars.next();
            out.push('%');
            continue;
        }
        let mut spec = String::new();
        while let Some(&d) = chars.peek() {
            if !d.is_ascii_digit() {
                break;
            }
            spec.push(d);
            chars.next();
        }
        if chars.next() != Some('d') {
            return Err(pattern_err(
                text,
                format!(
                    "'%{spec}' is not a frame number: use %d, %04d or %5d, and %% for a literal %"
                ),
            ));
        }
        if pad.is_some() {
            return Err(pattern_err(
                text,
                "has two frame numbers (%d); a pattern takes exactly one",
            ));
        }
        let width: usize = if spec.is_empty() {
            0
        } else {
            spec.parse()
                .ok()
                .filter(|w| *w <= MAX_DIGITS)
                .ok_or_else(|| {
                    pattern_err(
                        text,
                        format!("a width of {spec} digits is more than {MAX_DIGITS}"),
                    )
                })?
        };
        pad = Some(match (spec.starts_with('0'), width) {
            (_, 0) => Pad::None,
            (true, w) => Pad::Zero(w),
            (false, w) => Pad::Space(w),
        });
    }
    Ok(pad.map(|pad| (prefix, pad, suffix)))
}

/// The image group of a file name's extension, if it is an image vsi reads.
fn image_group(path: &Path) -> Option<&'static str> {
    let ext = path.extension()?.to_str()?.to_ascii_lowercase();
    IMAGE_EXTENSIONS
        .iter()
        .find(|(e, _)| *e == ext)
        .map(|(_, group)| *group)
}

/// The image groups present in `dir`, with one file of each (for the error message).
fn groups_in(dir: &Path) -> Result<BTreeMap<&'static str, PathBuf>, VideoError> {
    let mut groups = BTreeMap::new();
    for path in dir_files(dir)? {
        if let Some(g) = image_group(&path) {
            groups.entry(g).or_insert(path);
        }
    }
    Ok(groups)
}

/// The plain files in `dir` (not sub-folders).
fn dir_files(dir: &Path) -> Result<Vec<PathBuf>, VideoError> {
    let io_err = |source| VideoError::Io {
        path: dir.to_path_buf(),
        source,
    };
    let listed = if dir.as_os_str().is_empty() {
        Path::new(".")
    } else {
        dir
    };
    let mut files = Vec::new();
    for entry in fs::read_dir(listed).map_err(io_err)? {
        let entry = entry.map_err(io_err)?;
        if entry.file_type().map_err(io_err)?.is_file() {
            files.push(dir.join(entry.file_name()));
        }
    }
    Ok(files)
}

/// The last run of digits in a file stem: its start, its text and its value.
fn last_number(stem: &str) -> Option<(usize, &str, u64)> {
    let end = stem.rfind(|c: char| c.is_ascii_digit())? + 1;
    let start = stem[..end]
        .rfind(|c: char| !c.is_ascii_digit())
        .map_or(0, |i| i + 1);
    let digits = &stem[start..end];
    let value = digits.parse().ok()?;
    Some((start, digits, value))
}

impl FramePattern {
    /// Parses a pattern (`in/%04d.png`) or names a folder. Errors: no `%d` and not an existing
    /// folder, two `%d`, a `%d` in a folder name, or a `%` not followed by `d`, digits or `%`.
    pub fn parse(text: &str) -> Result<FramePattern, VideoError> {
        match split_printf(text)? {
            Some((prefix, pad, suffix)) => {
                // The number picks a file in one folder: list() reads that folder.
                if suffix.contains(std::path::is_separator) {
                    return Err(pattern_err(
                        text,
                        "the frame number must be in the file name, not in a folder name",
                    ));
                }
                Ok(FramePattern {
                    text: text.to_string(),
                    kind: Kind::Printf {
                        prefix,
                        pad,
                        suffix,
                    },
                })
            }
            None if Path::new(text).is_dir() => {
                let dir = PathBuf::from(text);
                let groups = groups_in(&dir)?;
                let ext = match groups.len() {
                    1 => groups.keys().next().map(|g| g.to_string()),
                    _ => None,
                };
                Ok(FramePattern {
                    text: text.to_string(),
                    kind: Kind::Folder { dir, ext },
                })
            }
            None => Err(pattern_err(
                text,
                "is neither a folder nor a frame pattern: give a folder of numbered images or a pattern with one %d, like frames/%04d.png",
            )),
        }
    }

    /// The text the pattern was parsed from.
    pub fn as_str(&self) -> &str {
        &self.text
    }

    /// The file of frame `index`, for output. A folder gives `DIR/NNNN.EXT`, four digits
    /// zero-padded, with the extension of the images found in it (`png` if none were).
    pub fn path(&self, index: u64) -> PathBuf {
        match &self.kind {
            Kind::Printf {
                prefix,
                pad,
                suffix,
            } => PathBuf::from(format!("{prefix}{}{suffix}", format_number(index, *pad))),
            Kind::Folder { dir, ext } => dir.join(format!(
                "{index:0FOLDER_DIGITS$}.{}",
                ext.as_deref().unwrap_or("png")
            )),
        }
    }

    /// Whether this is a folder rather than a printf pattern.
    pub fn is_folder(&self) -> bool {
        matches!(self.kind, Kind::Folder { .. })
    }

    /// The lower-case extension of the pattern's file name (or of a folder's images, when it
    /// held images of one kind when parsed), for choosing an output kind.
    pub fn extension(&self) -> Option<String> {
        match &self.kind {
            // Of a frame's name: the suffix alone (".png") would be a hidden file's name.
            Kind::Printf { .. } => self
                .path(0)
                .extension()
                .and_then(|e| e.to_str())
                .map(|e| e.to_ascii_lowercase()),
            Kind::Folder { ext, .. } => ext.clone(),
        }
    }

    /// The frames on disk, sorted by index: `(index, path)`. Errors: none found (naming the
    /// pattern); a gap in the middle (naming the missing frame, its file and its neighbours);
    /// more than [`MAX_FRAMES`]; in a folder, images of more than one kind, an image without a
    /// number in its name, or two images of one number.
    pub fn list(&self) -> Result<Vec<(u64, PathBuf)>, VideoError> {
        let frames = self.list_sparse()?;
        for pair in frames.windows(2) {
            let ((before, before_path), (after, _)) = (&pair[0], &pair[1]);
            if after - before > 1 {
                let missing = before + 1;
                return Err(VideoError::MissingFrame {
                    frame: missing,
                    path: self.guess_path(missing, before_path),
                    before: *before,
                    after: *after,
                });
            }
        }
        Ok(frames)
    }

    /// The frames on disk, sorted by index, as [`FramePattern::list`] finds them but with
    /// gaps allowed: one shard of a run holds every N-th frame.
    pub fn list_sparse(&self) -> Result<Vec<(u64, PathBuf)>, VideoError> {
        let found = match &self.kind {
            Kind::Printf {
                prefix,
                pad,
                suffix,
            } => self.list_printf(prefix, *pad, suffix)?,
            Kind::Folder { dir, .. } => self.list_folder(dir)?,
        };
        if found.is_empty() {
            return Err(VideoError::NoFrames {
                pattern: self.text.clone(),
            });
        }
        if found.len() > MAX_FRAMES {
            return Err(VideoError::TooManyFrames {
                name: PathBuf::from(&self.text),
                count: found.len(),
            });
        }
        Ok(found.into_iter().collect())
    }

    fn list_printf(
        &self,
        prefix: &str,
        pad: Pad,
        suffix: &str,
    ) -> Result<BTreeMap<u64, PathBuf>, VideoError> {
        // The folder is the pattern's own: the number is in the file name (see parse).
        let head = Path::new(prefix);
        let (dir, name_prefix) = if prefix.ends_with(std::path::is_separator) {
            (head.to_path_buf(), String::new())
        } else {
            let name = head
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default();
            (
                head.parent().map(Path::to_path_buf).unwrap_or_default(),
                name,
            )
        };
        if !dir.as_os_str().is_empty() && !dir.is_dir() {
            return Err(VideoError::NoFrames {
                pattern: self.text.clone(),
            });
        }
        let mut found = BTreeMap::new();
        for path in dir_files(&dir)? {
            let Some(name) = path.file_name().and_then(|n| n.to_str()) else {
                continue;
            };
            let Some(middle) = name
                .strip_prefix(&name_prefix)
                .and_then(|rest| rest.strip_suffix(suffix))
            else {
                continue;
            };
            let digits = middle.trim_start_matches(' ');
            if digits.is_empty()
                || digits.len() > MAX_DIGITS
                || !digits.bytes().all(|b| b.is_ascii_digit())
            {
                continue;
            }
            let Ok(index) = digits.parse::<u64>() else {
                continue;
            };
            // Only the file path(index) names: `%d` does not take `007.png`.
            if format_number(index, pad) == middle {
                found.insert(index, path);
                if found.len() > MAX_FRAMES {
                    break;
                }
            }
        }
        Ok(found)
    }

    fn list_folder(&self, dir: &Path) -> Result<BTreeMap<u64, PathBuf>, VideoError> {
        let groups = groups_in(dir)?;
        if groups.len() > 1 {
            let kinds: Vec<String> = groups.keys().map(|g| format!(".{g}")).collect();
            return Err(pattern_err(
                &self.text,
                format!(
                    "holds images of several kinds ({}): give a pattern such as {}",
                    kinds.join(", "),
                    dir.join("%04d.png").display()
                ),
            ));
        }
        let mut found: BTreeMap<u64, PathBuf> = BTreeMap::new();
        for path in dir_files(dir)? {
            if image_group(&path).is_none() {
                continue;
            }
            let stem = path
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default();
            let Some((_, _, index)) = last_number(&stem) else {
                return Err(pattern_err(
                    &self.text,
                    format!("{} has no frame number in its name", path.display()),
                ));
            };
            if let Some(other) = found.get(&index) {
                return Err(pattern_err(
                    &self.text,
                    format!(
                        "{} and {} both have frame number {index}",
                        other.display(),
                        path.display()
                    ),
                ));
            }
            found.insert(index, path);
            if found.len() > MAX_FRAMES {
                break;
            }
        }
        Ok(found)
    }

    /// The file frame `index` would have: from the pattern, or in a folder the name of the
    /// frame before it with its number replaced (same zero padding).
    fn guess_path(&self, index: u64, before: &Path) -> PathBuf {
        if !self.is_folder() {
            return self.path(index);
        }
        let stem = before
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        match last_number(&stem) {
            Some((start, digits, _)) => {
                let width = if digits.starts_with('0') {
                    digits.len()
                } else {
                    0
                };
                let end = start + digits.len();
                let mut name = format!("{}{index:0width$}{}", &stem[..start], &stem[end..]);
                if let Some(ext) = before.extension() {
                    name.push('.');
                    name.push_str(&ext.to_string_lossy());
                }
                before.with_file_name(name)
            }
            None => self.path(index),
        }
    }
}

/// `index` written as the pattern's `%…d` writes it.
fn format_number(index: u64, pad: Pad) -> String {
    match pad {
        Pad::None => index.to_string(),
        Pad::Zero(w) => format!("{index:0w$}"),
        Pad::Space(w) => format!("{index:>w$}"),
    }
}
