//! `vsi serve`: a local web page on the simulator, for the clinic.
//!
//! The page (plain HTML, CSS and JavaScript built into the binary, so it works offline and
//! needs no build step) chooses an eye and a scene and moves sliders for pupil, fixation,
//! age and correction; it calls the JSON API of [`api`], whose every setting is turned into
//! the command line of the CLI command that would do the same ([`request`]) and parsed by
//! that command's own arguments, so the page, the API and the CLI agree to the pixel.
//!
//! Limits: the server listens on 127.0.0.1 unless `--bind` says otherwise (there is no
//! authentication); request bodies are at most `--max-upload-mb`; at most `--max-renders`
//! pieces of work run at once and a request beyond them is answered 503; uploads are kept
//! under the server's own names in a private folder, removed on exit, and no path a client
//! sends is ever opened.

use std::io::Write;
use std::net::{IpAddr, Ipv4Addr, SocketAddr};
use std::path::PathBuf;
use std::sync::Arc;

use anyhow::{anyhow, bail, Context, Result};

mod animate;
mod api;
mod jobs;
mod request;
mod state;
mod upload;

/// Largest upload `--max-upload-mb` allows (MB): beyond the largest picture vsi decodes.
const MAX_UPLOAD_MB: usize = 4096;
/// Most renders `--max-renders` allows at once: each may take a few GB at full size.
const MAX_RENDERS: usize = 64;

/// Arguments of `vsi serve`.
#[derive(Debug, clap::Args)]
pub struct ServeArgs {
    /// Port to listen on; 0 takes any free one (the address is printed).
    #[arg(long, default_value_t = 8080)]
    pub port: u16,
    /// Address to listen on [default: 127.0.0.1, this machine only]. Any other address lets
    /// other machines use the server, which has no authentication.
    #[arg(long, value_name = "ADDR")]
    pub bind: Option<IpAddr>,
    /// Open the page in the default browser.
    #[arg(long)]
    pub open: bool,
    /// Largest upload (or other request body) in MB; larger ones are answered 413.
    #[arg(
        long,
        value_name = "MB",
        default_value_t = 64,
        allow_negative_numbers = true
    )]
    pub max_upload_mb: i64,
    /// Renders (and other computations) run at once; a request beyond them is answered 503.
    #[arg(
        long,
        value_name = "N",
        default_value_t = 2,
        allow_negative_numbers = true
    )]
    pub max_renders: i64,
}

/// A private folder for the uploads: readable by this user only.
fn private_dir() -> Result<PathBuf> {
    let base = std::env::temp_dir();
    for attempt in 0..16u32 {
        let nanos = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.subsec_nanos());
        let dir = base.join(format!(
            "vsi-serve-{}-{nanos:08x}{attempt}",
            std::process::id()
        ));
        let mut b = std::fs::DirBuilder::new();
        #[cfg(unix)]
        std::os::unix::fs::DirBuilderExt::mode(&mut b, 0o700);
        match b.create(&dir) {
            Ok(()) => return Ok(dir),
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => continue,
            Err(e) => {
                return Err(anyhow!(crate::exit::Failure(format!(
                    "cannot make a folder for uploads in {}: {e}",
                    base.display()
                ))))
            }
        }
    }
    Err(anyhow!(crate::exit::Failure(
        "cannot make a folder for uploads".into()
    )))
}

/// Runs `vsi serve` until it is stopped.
pub fn run(args: &ServeArgs) -> Result<()> {
    let mb = crate::cmd::count("--max-upload-mb", args.max_upload_mb, MAX_UPLOAD_MB)?;
    let renders = crate::cmd::count("--max-renders", args.max_renders, MAX_RENDERS)?;
    let ip = args.bind.unwrap_or(IpAddr::V4(Ipv4Addr::LOCALHOST));
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .map_err(|e| {
            anyhow!(crate::exit::Failure(format!(
                "cannot start the server: {e}"
            )))
        })?;
    let listener = runtime
        .block_on(tokio::net::TcpListener::bind(SocketAddr::new(
            ip, args.port,
        )))
        .with_context(|| format!("--port {} --bind {ip}: cannot listen", args.port))?;
    let addr = listener
        .local_addr()
        .map_err(|e| anyhow!(crate::exit::Failure(e.to_string())))?;
    let dir = private_dir()?;
    crate::signals::remove_on_exit(dir.clone());
    let state = Arc::new(state::State::new(dir.clone(), mb << 20, renders));
    let host = if ip.is_unspecified() {
        "127.0.0.1".to_string()
    } else if ip.is_ipv6() {
        format!("[{ip}]")
    } else {
        ip.to_string()
    };
    let url = format!("http://{host}:{}/", addr.port());
    if !ip.is_loopback() {
        eprintln!(
            "vsi: warning: --bind {ip}: other machines can reach this server, and it has no authentication"
        );
    }
    println!("vsi serve: {url} (Ctrl-C stops it)");
    let _ = std::io::stdout().flush();
    if args.open {
        open_browser(&url);
    }
    let served =
        runtime.block_on(async move { axum::serve(listener, api::router(state.clone())).await });
    let _ = std::fs::remove_dir_all(&dir);
    if let Err(e) = served {
        bail!(crate::exit::Failure(format!("the server stopped: {e}")));
    }
    Ok(())
}

/// Opens `url` in the desktop's browser, warning when there is none.
fn open_browser(url: &str) {
    let opener = if cfg!(target_os = "macos") {
        "open"
    } else if cfg!(windows) {
        "explorer"
    } else {
        "xdg-open"
    };
    if let Err(e) = std::process::Command::new(opener)
        .arg(url)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
    {
        eprintln!("vsi: warning: --open: cannot start {opener} ({e}); open {url} yourself");
    }
}
