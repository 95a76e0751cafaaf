//! `cubist info MESH [--json]`.

use std::path::PathBuf;

use crate::progress::Context;

/// Arguments of `cubist info`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The mesh file (OBJ, PLY or STL).
    pub mesh: PathBuf,
    /// Print a JSON object instead of a table.
    #[arg(long)]
    pub json: bool,
}

/// Runs `cubist info`.
pub fn run(_args: Args, _ctx: &Context) -> anyhow::Result<()> {
    anyhow::bail!("not wired to the reader yet")
}
