//! One module per subcommand.

pub mod eye;
