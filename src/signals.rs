//! Interrupts: SIGINT and SIGTERM remove this process's temporary files before it exits
//! (exit codes 130 and 143, as a shell reports a process killed by those signals), so a
//! killed render leaves no `.NAME.PID.tmp` behind and no output half-made.

/// Folders removed when a signal stops the process (a server's uploads).
static FOLDERS: std::sync::Mutex<Vec<std::path::PathBuf>> = std::sync::Mutex::new(Vec::new());

/// Removes `dir` and what it holds if a signal stops the process.
pub fn remove_on_exit(dir: std::path::PathBuf) {
    FOLDERS.lock().unwrap_or_else(|e| e.into_inner()).push(dir);
}

fn remove_folders() {
    for dir in FOLDERS.lock().unwrap_or_else(|e| e.into_inner()).iter() {
        let _ = std::fs::remove_dir_all(dir);
    }
}

/// Exit code after a signal: 128 plus its number.
#[cfg(unix)]
const SIGNAL_EXIT_BASE: i32 = 128;

/// Blocks SIGINT and SIGTERM in every thread and handles them on one thread of their own.
/// Call first thing in `main`, before any thread exists, so that every thread inherits the
/// mask (a handler running on an arbitrary thread could not safely take the registry's lock).
pub fn install() {
    #[cfg(unix)]
    // SAFETY: plain libc calls on a sigset owned here; called before other threads exist, so
    // the mask is inherited by every thread spawned later (rayon's included).
    unsafe {
        let mut set: libc::sigset_t = std::mem::zeroed();
        libc::sigemptyset(&mut set);
        libc::sigaddset(&mut set, libc::SIGINT);
        libc::sigaddset(&mut set, libc::SIGTERM);
        if libc::pthread_sigmask(libc::SIG_BLOCK, &set, std::ptr::null_mut()) != 0 {
            return;
        }
        let waiter = std::thread::Builder::new()
            .name("vsi-signals".into())
            .spawn(move || {
                let mut sig: libc::c_int = 0;
                // SAFETY: `set` is a valid, initialised sigset; `sig` a valid out pointer.
                if libc::sigwait(&set, &mut sig) == 0 {
                    vsi_io::atomic::remove_temporaries();
                    remove_folders();
                    eprintln!("vsi: stopped by signal {sig}; its unfinished outputs were removed");
                    std::process::exit(SIGNAL_EXIT_BASE + sig);
                }
            });
        if waiter.is_err() {
            // No thread to handle them: let the signals act as before.
            libc::pthread_sigmask(libc::SIG_UNBLOCK, &set, std::ptr::null_mut());
        }
    }
}
