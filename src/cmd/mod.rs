//! One module per subcommand.

pub mod psf;
