//! One module per subcommand.

pub mod chart;
pub mod output;
pub mod scene;
