//! One module per subcommand.

pub mod eye;
pub mod psf;
pub mod render;
