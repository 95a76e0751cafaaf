//! One module per subcommand: its clap `Args` and its `run`.

pub mod cache;
pub mod convert;
pub mod decimate;
pub mod info;
pub mod render;
pub mod run;
pub mod study;
pub mod stylize;
pub mod upsample;
