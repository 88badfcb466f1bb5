//! Every file a command will write, resolved before any work: none may be one of its inputs
//! or another of its outputs, and each one's folder must exist.
//!
//! Paths are compared by what they name, not how they are spelt: an existing file by its
//! canonical path (so `./a.png`, `a.png` and a symbolic link to it are one file), a new one by
//! its folder's canonical path and its name.

use std::path::{Path, PathBuf};

use anyhow::{bail, Result};

/// The files one command reads and writes.
#[derive(Debug, Default)]
pub struct Files {
    inputs: Vec<(PathBuf, String)>,
    outputs: Vec<(PathBuf, String)>,
}

/// What `path` names, for comparisons (module docs).
fn identity(path: &Path) -> PathBuf {
    if let Ok(p) = path.canonicalize() {
        return p;
    }
    let parent = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let parent = parent.canonicalize().unwrap_or(parent);
    match path.file_name() {
        Some(name) => parent.join(name),
        None => parent,
    }
}

impl Files {
    /// No files yet.
    pub fn new() -> Files {
        Files::default()
    }

    /// A file the command reads, named by `what` (`--image photo.png`) in messages. Preset
    /// names and other non-files are ignored.
    pub fn input(&mut self, what: &str, path: &Path) -> &mut Files {
        if path.is_file() {
            self.inputs
                .push((identity(path), format!("{what} {}", path.display())));
        }
        self
    }

    /// A file the command will write, named by `what` (`-o seen.png`) in messages: refused
    /// (bad input, exit 2) when it is an input or another output, when its folder does not
    /// exist or cannot be written in, or when it is a folder.
    pub fn output(&mut self, what: &str, path: &Path) -> Result<&mut Files> {
        let shown = format!("{what} {}", path.display());
        let id = identity(path);
        for (other, other_shown) in self.inputs.iter().chain(&self.outputs) {
            if *other == id {
                bail!("{shown} is the same file as {other_shown}: it would be overwritten");
            }
        }
        if path.is_dir() {
            bail!("{shown} is a folder, not a file");
        }
        let folder = match path.parent() {
            Some(p) if !p.as_os_str().is_empty() => p,
            _ => Path::new("."),
        };
        if !folder.is_dir() {
            bail!("{shown}: folder {} does not exist", folder.display());
        }
        // Found at once, not after a render of minutes (or a clip of hours).
        if let Err(e) = vsi_io::atomic::check_writable(path) {
            bail!("{shown}: cannot write in folder {}: {e}", folder.display());
        }
        self.outputs.push((id, shown));
        Ok(self)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spellings_of_one_file_clash() {
        let dir = tempfile::tempdir().unwrap();
        let a = dir.path().join("a.png");
        std::fs::write(&a, "x").unwrap();
        let mut f = Files::new();
        f.input("--image", &a);
        let dotted = dir.path().join(".").join("a.png");
        let err = f.output("-o", &dotted).unwrap_err().to_string();
        assert!(err.contains("--image") && err.contains("-o"), "{err}");
        // Two new files of one name clash too.
        let mut f = Files::new();
        f.output("-o", &dir.path().join("b.png")).unwrap();
        let err = f
            .output("--plot", &dir.path().join("./b.png"))
            .unwrap_err()
            .to_string();
        assert!(err.contains("--plot"), "{err}");
        // A missing folder and a folder as output.
        let err = Files::new()
            .output("-o", &dir.path().join("nodir/c.png"))
            .unwrap_err()
            .to_string();
        assert!(err.contains("does not exist"), "{err}");
        assert!(Files::new().output("-o", dir.path()).is_err());
    }
}
