//! `cubist`: cubic stylization of 3D scans, from the command line.
//!
//! The binary is thin: each subcommand in `commands` parses its arguments, calls the library
//! crates, and prints. Errors carry their whole cause chain (file, stage, element) and exit
//! non-zero.
//!
//! The command line lives in this library so that the end-to-end tests in the workspace's
//! `tests/` crate can build a binary from [`main`] and drive it as a real process.

mod commands;
mod interrupt;
mod progress;

use clap::{Parser, Subcommand};

/// Exit statuses, in every command's `--help`.
const EXIT_CODES: &str = "Exit status: 0 success, 1 failure (bad input, a refused path, a suspect result with \
--strict; the message names the file and the line or element), 2 usage error (unknown flag, missing \
or malformed argument), 130 interrupted by Ctrl-C (`run`: at the next stage or iteration, nothing of that stage cached or \
written).";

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
    /// Convert between OBJ, PLY and STL, optionally cleaning and welding.
    Convert(commands::convert::Args),
    /// Quadric edge-collapse decimation, recording every collapse for upsampling.
    Decimate(commands::decimate::Args),
    /// Cubic stylization of a whole mesh at its own resolution.
    Stylize(commands::stylize::Args),
    /// Carry a deformed coarse mesh back to full resolution by affine vertex splits.
    Upsample(commands::upsample::Args),
    /// Draw a flat-shaded PNG preview of a mesh from a named view.
    Render(commands::render::Args),
    /// Run a TOML pipeline (load, clean, decimate, stylize, upsample, write) with cached stages.
    Run(commands::run::Args),
    /// Run every scan of a batch config, several at once within a memory budget, or as a
    /// Slurm array job.
    Batch(commands::batch::Args),
    /// Run a parameter sweep and write cold and warm timings per stage (CSV, JSON, SVG).
    Study(commands::study::Args),
    /// Inspect and prune the pipeline cache: ls, clear, gc.
    Cache(commands::cache::Args),
}

/// Parses the process arguments, runs the subcommand, prints errors with their cause chain.
pub fn main() -> std::process::ExitCode {
    use clap::{CommandFactory, FromArgMatches};
    let command = Cli::command().after_help(EXIT_CODES).mut_subcommands(|c| c.after_help(EXIT_CODES));
    let cli = match Cli::from_arg_matches(&command.get_matches()) {
        Ok(cli) => cli,
        Err(e) => e.exit(),
    };
    let ctx = progress::Context { quiet: cli.quiet };
    let result = match cli.command {
        Command::Info(args) => commands::info::run(args, &ctx),
        Command::Convert(args) => commands::convert::run(args, &ctx),
        Command::Decimate(args) => commands::decimate::run(args, &ctx),
        Command::Stylize(args) => commands::stylize::run(args, &ctx),
        Command::Upsample(args) => commands::upsample::run(args, &ctx),
        Command::Render(args) => commands::render::run(args, &ctx),
        Command::Run(args) => commands::run::run(args, &ctx),
        Command::Batch(args) => commands::batch::run(args, &ctx),
        Command::Study(args) => commands::study::run(args, &ctx),
        Command::Cache(args) => commands::cache::run(args, &ctx),
    };
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {}", error_text(&e));
            match e.downcast_ref::<cubist_pipeline::Error>() {
                Some(cubist_pipeline::Error::Interrupted { .. }) => {
                    std::process::ExitCode::from(interrupt::STATUS)
                }
                _ => std::process::ExitCode::FAILURE,
            }
        }
    }
}

/// An error with its cause chain, leaving out each cause whose text the message before it
/// already holds: the crates' errors print their operating-system cause in their own words
/// ("cannot read: it is a directory") and also hand it on as their source.
pub(crate) fn error_text(e: &anyhow::Error) -> String {
    let plain = |s: &str| {
        let s = s.split(" (os error").next().unwrap_or(s);
        s.trim_end_matches('.').to_lowercase()
    };
    let mut text = e.to_string();
    for cause in e.chain().skip(1) {
        let c = cause.to_string();
        if !plain(&text).contains(&plain(&c)) {
            text.push_str(": ");
            text.push_str(&c);
        }
    }
    text
}
