//! One module per subcommand: its clap `Args` and its `run`.

pub mod convert;
pub mod decimate;
pub mod info;
pub mod render;
