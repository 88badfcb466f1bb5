//! `vsi`: vision-simulated imaging from the command line.
//!
//! The binary is thin: it parses arguments, calls the libraries and prints. Every failure
//! is one line on stderr; bad input (a file, field or value the user can fix) exits with
//! code 2, anything else with code 1.

mod cmd;
mod exit;
#[cfg(feature = "serve")]
mod serve;
mod signals;

use clap::{Parser, Subcommand};

/// Vision-simulated imaging: from measurements of one person's eye, the picture that person sees.
#[derive(Debug, Parser)]
#[command(name = "vsi", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Eyes: list presets, describe, fit Shack-Hartmann slopes, convert prescriptions.
    #[command(subcommand)]
    Eye(cmd::eye::EyeCommand),
    /// Compute an eye's object-space point spread function.
    Psf(cmd::psf::PsfArgs),
    /// Predicted letter acuity (logMAR) of an eye, optionally through focus.
    Acuity(cmd::acuity::AcuityArgs),
    /// The picture an eye sees of an image with depth.
    Render(Box<cmd::render::RenderArgs>),
    /// Draw an eye chart at its true angular size, with its depth.
    Chart(cmd::chart::ChartArgs),
    /// Render a scene file: colour and exact depth, or what an eye sees (pupil-sampling reference).
    Scene(cmd::scene::SceneArgs),
    /// What an eye sees of a clip with depth, frame by frame (and `vsi video join`).
    Video(Box<cmd::video::VideoArgs>),
    /// Animations of one picture with depth: a focus pull, a pupil, one eye becoming another.
    #[command(subcommand)]
    Animate(cmd::animate::AnimateCommand),
    /// One HTML page about an eye for the clinic: wavefront, PSF, MTF, the chart it sees, day and night.
    Report(cmd::clinic::ReportArgs),
    /// A local web page for the clinic: choose an eye and a scene, move sliders, compare.
    #[cfg(feature = "serve")]
    Serve(serve::ServeArgs),
    /// Write a gallery of charts and a street scene seen by several eyes, with their PSFs.
    Demo(cmd::demo::DemoArgs),
}

/// Restores the default SIGPIPE action, so that `vsi ... | head` ends quietly as other Unix
/// tools do; Rust ignores SIGPIPE and `println!` then panics on the closed pipe.
fn reset_sigpipe() {
    #[cfg(unix)]
    // SAFETY: called first thing in main, before any thread exists; SIG_DFL is a valid action.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}

fn main() {
    reset_sigpipe();
    signals::install();
    let cli = Cli::parse();
    let result: anyhow::Result<()> = match cli.command {
        Command::Eye(c) => cmd::eye::run(c),
        Command::Psf(args) => cmd::psf::run(args),
        Command::Acuity(args) => cmd::acuity::run(&args),
        Command::Render(args) => cmd::render::run(&args),
        Command::Chart(args) => cmd::chart::run(&args),
        Command::Scene(args) => cmd::scene::run(&args),
        Command::Video(args) => cmd::video::run(&args),
        Command::Animate(c) => cmd::animate::run(&c),
        Command::Report(args) => cmd::clinic::run(&args),
        Command::Demo(args) => cmd::demo::run(&args),
        #[cfg(feature = "serve")]
        Command::Serve(args) => serve::run(&args),
    };
    if let Err(err) = result {
        eprintln!("vsi: error: {}", exit::one_line(&err));
        std::process::exit(exit::code(&err));
    }
}
