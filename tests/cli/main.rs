//! The command-line tests of `vsi`, one module per command or concern, built as one test
//! binary (one link instead of one per file; the tests of all modules run in parallel).

mod cli_acuity;
mod cli_bounds;
mod cli_chart_scene;
mod cli_correct;
mod cli_eye;
mod cli_eye_csv;
mod cli_files;
mod cli_messages;
mod cli_night;
mod cli_psf;
mod cli_python;
mod cli_refract;
mod cli_render;
mod cli_report;
mod cli_serve;
mod cli_simulator;
mod cli_tonemap;
mod cli_video;
mod shared_files;
