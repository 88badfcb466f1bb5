//! One module per subcommand.

pub mod acuity;
pub mod animate;
pub mod chart;
pub mod clinic;
pub mod clip;
pub mod correct_args;
pub mod demo;
pub mod demo_night;
pub mod display;
pub mod eye;
pub mod eye_source;
pub mod light;
pub mod output;
pub mod outputs;
pub mod progress;
pub mod psf;
pub mod refract;
pub mod render;
pub mod report;
pub mod scene;
pub mod sim_args;
pub mod sim_cache;
pub mod video;
pub mod video_join;
pub mod view;

/// A count flag's value, from 1 to `max`. Count flags are read as signed numbers so that
/// `--size -1` fails here on its range, in one line naming the flag ("--size: must be 1 to
/// 1023, got -1"), instead of as an unexpected argument.
pub fn count(flag: &str, value: i64, max: usize) -> anyhow::Result<usize> {
    match usize::try_from(value) {
        Ok(n) if (1..=max).contains(&n) => Ok(n),
        _ => anyhow::bail!("{flag}: must be 1 to {max}, got {value}"),
    }
}
