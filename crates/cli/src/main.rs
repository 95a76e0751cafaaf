//! `cubist`: cubic stylization of 3D scans, from the command line.
//!
//! The binary is thin: each subcommand in [`commands`] parses its arguments, calls the library
//! crates, and prints. Errors carry their whole cause chain (file, stage, element) and exit
//! non-zero.

mod commands;
mod progress;

use clap::{Parser, Subcommand};

/// Turn 3D scans into cubic sculptures while keeping their detail.
#[derive(Debug, Parser)]
#[command(name = "cubist", version, about, long_about = None)]
struct Cli {
    /// Print nothing but errors and requested output (no progress bars, no summaries).
    #[arg(long, short, global = true)]
    quiet: bool,
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Print counts, bounding box, topology and defects of a mesh.
    Info(commands::info::Args),
}

fn main() -> std::process::ExitCode {
    let cli = Cli::parse();
    let ctx = progress::Context { quiet: cli.quiet };
    let result = match cli.command {
        Command::Info(args) => commands::info::run(args, &ctx),
    };
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}
