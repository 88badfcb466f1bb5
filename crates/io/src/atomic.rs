//! Writing output files so that a failure never leaves a half-written file behind, and a
//! command's outputs all-or-nothing.
//!
//! Every writer in this crate goes through [`write_atomic`]: the bytes go to a temporary file
//! `.NAME.PID.tmp` beside the destination, are flushed to disk, and the temporary file is
//! renamed over the destination. While a [`Transaction`] is open the renames wait: each output
//! stays staged as its temporary file until [`Transaction::commit`] renames them all, in the
//! order they were written, and a transaction dropped without commit removes them. A command
//! whose third output fails so leaves its first two destinations as they were. A transaction
//! belongs to the thread that began it (a command writes its outputs from one thread), so
//! writes elsewhere in the process are not caught up in it.
//!
//! Temporary files are registered while they exist, so a signal handler can remove them
//! ([`remove_temporaries`]); those a killed process left behind are found by the pattern and
//! their process id, and removed the next time vsi writes in that folder.

use std::cell::RefCell;
use std::fs::{self, File};
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Mutex;

/// A write that did not complete; the destination is untouched.
#[derive(Debug, thiserror::Error)]
#[error("cannot write {}: {source}", path.display())]
pub struct WriteError {
    /// The destination that was to be written.
    pub path: PathBuf,
    /// What went wrong.
    #[source]
    pub source: io::Error,
}

/// What this process has on disk that is not an output yet.
struct Registry {
    /// Every temporary file this process has created and not yet renamed or removed.
    temporaries: Vec<PathBuf>,
    /// Folders already searched for stale temporary files.
    swept: Vec<PathBuf>,
}

static REGISTRY: Mutex<Registry> = Mutex::new(Registry {
    temporaries: Vec::new(),
    swept: Vec::new(),
});

/// Staged outputs `(temporary, destination)` in order
type Staged = Vec<(PathBuf, PathBuf)>;

thread_local! {
    /// With a transaction open on this thread: its staged outputs.
    static STAGED: RefCell<Option<Staged>> = const { RefCell::new(None) };
}

fn registry() -> std::sync::MutexGuard<'static, Registry> {
    // The registry only lists paths: after a panic elsewhere it is still right.
    REGISTRY.lock().unwrap_or_else(|e| e.into_inner())
}

/// The temporary sibling of `path` that [`write_atomic`] writes first. It lives in the same
/// directory so that the final rename stays on one file system.
fn temp_path(path: &Path) -> PathBuf {
    temp_sibling(path, "")
}

/// `.NAME{tag}.PID.tmp` beside `path`: the PID last, where [`temp_owner`] reads it.
fn temp_sibling(path: &Path, tag: &str) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "output".into());
    path.with_file_name(format!(".{name}{tag}.{}.tmp", std::process::id()))
}

/// Whether [`write_atomic`] could write `path`: a temporary file beside it is created and
/// removed, so that a folder the user may not write in is found before the work, not after it.
///
/// Each call's file has a name of its own (`.NAME-probeN.PID.tmp`): threads of one process
/// (the server's concurrent renders) check the same output name at once, and with one shared
/// name one thread removed the file another had just made, which then failed to remove it
/// ("No such file or directory"). The name keeps the PID last, so the sweep of a dead
/// process's files still recognises it.
pub fn check_writable(path: &Path) -> std::io::Result<()> {
    static PROBES: AtomicU64 = AtomicU64::new(0);
    let n = PROBES.fetch_add(1, Ordering::Relaxed);
    let probe = temp_sibling(path, &format!("-probe{n}"));
    File::options().write(true).create_new(true).open(&probe)?;
    fs::remove_file(&probe)
}

/// The process id in a temporary file's name `.NAME.PID.tmp`, if it is one.
fn temp_owner(file_name: &str) -> Option<u32> {
    let rest = file_name.strip_prefix('.')?.strip_suffix(".tmp")?;
    let (name, pid) = rest.rsplit_once('.')?;
    if name.is_empty() {
        return None;
    }
    pid.parse().ok()
}

/// Whether process `pid` is running.
fn alive(pid: u32) -> bool {
    if pid == std::process::id() {
        return true;
    }
    #[cfg(target_os = "linux")]
    {
        Path::new("/proc").join(pid.to_string()).exists()
    }
    #[cfg(not(target_os = "linux"))]
    {
        // Without a cheap way to ask, assume it runs: a stale file then stays.
        let _ = pid;
        true
    }
}

/// Removes the temporary files of dead vsi processes in `dir` (once per folder and process),
/// saying on stderr what it removed.
fn sweep(dir: &Path) {
    {
        let mut reg = registry();
        if reg.swept.iter().any(|d| d == dir) {
            return;
        }
        reg.swept.push(dir.to_path_buf());
    }
    let Ok(entries) = fs::read_dir(if dir.as_os_str().is_empty() {
        Path::new(".")
    } else {
        dir
    }) else {
        return;
    };
    for entry in entries.flatten() {
        let name = entry.file_name().to_string_lossy().into_owned();
        if let Some(pid) = temp_owner(&name) {
            if !alive(pid) && fs::remove_file(entry.path()).is_ok() {
                eprintln!(
                    "vsi: removed {}, a temporary file left by process {pid}, which has ended",
                    entry.path().display()
                );
            }
        }
    }
}

/// Writes `path` through `fill`: into a temporary file beside it, flushed and then renamed over
/// `path` (or, in a [`Transaction`], staged until it commits). If `fill` or any step fails, the
/// temporary file is removed and `path` is left as it was.
pub fn write_atomic<F>(path: &Path, fill: F) -> Result<(), WriteError>
where
    F: FnOnce(&mut BufWriter<File>) -> io::Result<()>,
{
    if let Some(dir) = path.parent() {
        sweep(dir);
    }
    let tmp = temp_path(path);
    registry().temporaries.push(tmp.clone());
    let written = (|| {
        let mut w = BufWriter::new(File::create(&tmp)?);
        fill(&mut w)?;
        w.flush()?;
        w.into_inner().map_err(|e| e.into_error())?.sync_all()
    })();
    let result = written.and_then(|()| {
        let staged = STAGED.with_borrow_mut(|staged| match staged {
            Some(staged) => {
                // A destination written twice in one transaction keeps its last content.
                if let Some(i) = staged.iter().position(|(_, dest)| dest == path) {
                    // Its temporary file is this one, rewritten.
                    staged.remove(i);
                }
                staged.push((tmp.clone(), path.to_path_buf()));
                true
            }
            None => false,
        });
        if staged {
            Ok(())
        } else {
            fs::rename(&tmp, path).map(|()| forget(&tmp))
        }
    });
    result.map_err(|source| {
        discard(&tmp);
        WriteError {
            path: path.to_path_buf(),
            source,
        }
    })
}

/// [`write_atomic`] for bytes already in memory.
pub fn write_bytes_atomic(path: &Path, bytes: &[u8]) -> Result<(), WriteError> {
    write_atomic(path, |w| w.write_all(bytes))
}

/// Drops `tmp` from the registry (it was renamed).
fn forget(tmp: &Path) {
    registry().temporaries.retain(|t| t != tmp);
}

/// Removes `tmp` and drops it from the registry.
fn discard(tmp: &Path) {
    let _ = fs::remove_file(tmp);
    forget(tmp);
}

/// Removes every temporary file this process has on disk: for a signal handler, before the
/// process exits.
pub fn remove_temporaries() {
    for tmp in registry().temporaries.drain(..) {
        let _ = fs::remove_file(tmp);
    }
}

/// A set of outputs written all-or-nothing: see the module documentation. One transaction is
/// open at a time per thread.
#[derive(Debug)]
#[must_use = "a transaction dropped without commit() removes its outputs"]
pub struct Transaction {
    committed: bool,
}

/// Opens a transaction: until it commits, [`write_atomic`] stages its outputs.
pub fn begin() -> Transaction {
    STAGED.set(Some(Vec::new()));
    Transaction { committed: false }
}

impl Transaction {
    /// Renames every staged output over its destination, in the order they were written.
    /// A failed rename (the destination a folder, say) is reported; outputs renamed before it
    /// stand, those after it are removed.
    pub fn commit(mut self) -> Result<(), WriteError> {
        self.committed = true;
        let staged = STAGED.take().unwrap_or_default();
        let mut result = Ok(());
        for (tmp, dest) in staged {
            if result.is_err() {
                discard(&tmp);
                continue;
            }
            match fs::rename(&tmp, &dest) {
                Ok(()) => forget(&tmp),
                Err(source) => {
                    discard(&tmp);
                    result = Err(WriteError { path: dest, source });
                }
            }
        }
        result
    }
}

impl Drop for Transaction {
    fn drop(&mut self) {
        if self.committed {
            return;
        }
        let staged = STAGED.take().unwrap_or_default();
        for (tmp, _) in staged {
            discard(&tmp);
        }
    }
}

#[cfg(test)]
#[path = "atomic_tests.rs"]
mod tests;
